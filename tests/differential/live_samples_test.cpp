// liveSamples (fast/walk_kernels.hpp), the SIMD sample-skipping test over a run of lattice
// points, against the rule written out here in scalar code as the renderer and the kernel apply
// it: the position origin + k·Δt·direction in double, rounded to float as phase A hands it to the
// kernel, clamped to [0, n - 1] and floored in float as the kernel's Trilinear does, the low corner
// kept at most n - 2, and that trilinear cell's bit. Seeded random rays (through the grid, outside
// it where the clamp decides, and landing a hair from a voxel plane where only the float rounding
// decides), grids with axes of one voxel, boxes of cells smaller than the grid (cells outside
// read at the box's faces), and random bits, on every Highway target this CPU has. A box of
// more than 2^31 cells takes the kernel's 64-bit cell indices.
#include <gtest/gtest.h>
#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "fast/walk_kernels.hpp"
#include "support/test_support.hpp"

namespace {

using idvr::fast::LiveQuery;

struct Case {
  std::array<int, 3> dims{};
  std::array<int, 3> lo{}, cells{};  // the box of cells the bits cover
  LiveQuery query;
  std::vector<std::uint64_t> bits;
  long k0 = 0;
  int count = 0;
};

std::uint64_t expectedLive(const Case& c) {
  const LiveQuery& q = c.query;
  std::uint64_t live = 0;
  for (int j = 0; j < c.count; ++j) {
    const double t = double(c.k0 + j) * q.dt;
    std::array<std::size_t, 3> corner{};
    for (int a = 0; a < 3; ++a) {
      float u = float(q.origin[a] + t * q.direction[a]);
      u = std::min(std::max(u, 0.0f), float(c.dims[a] - 1));
      const int low = int(std::min(std::floor(u), float(std::max(c.dims[a] - 2, 0))));
      corner[a] = std::size_t(std::clamp(low, c.lo[a], c.lo[a] + c.cells[a] - 1) - c.lo[a]);
    }
    const std::size_t cell =
        corner[0] + std::size_t(c.cells[0]) * (corner[1] + std::size_t(c.cells[1]) * corner[2]);
    if ((q.bits[cell / 64] >> (cell % 64)) & 1) live |= std::uint64_t(1) << j;
  }
  return live;
}

void makeCase(std::mt19937& rng, Case& c) {
  std::uniform_int_distribution<int> side(1, 30);
  std::uniform_real_distribution<double> unit(0.0, 1.0), signed1(-1.0, 1.0);
  LiveQuery& q = c.query;
  q = LiveQuery{};
  for (int a = 0; a < 3; ++a) {
    c.dims[a] = unit(rng) < 0.1 ? 1 : side(rng);
    const int maxBase = std::max(c.dims[a] - 2, 0);
    // Half the boxes are every cell of the grid.
    int lo = 0, hi = maxBase;
    if (unit(rng) < 0.5) {
      lo = std::uniform_int_distribution<int>(0, maxBase)(rng);
      hi = std::uniform_int_distribution<int>(lo, maxBase)(rng);
    }
    c.lo[a] = lo;
    c.cells[a] = hi - lo + 1;
    q.lo[a] = double(lo);
    q.hi[a] = double(hi);
  }
  q.cells[0] = double(c.cells[0]);
  q.cells[1] = double(c.cells[1]);
  const std::size_t cellCount = std::size_t(c.cells[0]) * c.cells[1] * c.cells[2];
  c.bits.assign((cellCount + 63) / 64, 0);
  const double density = unit(rng);
  for (std::size_t i = 0; i < cellCount; ++i)
    if (unit(rng) < density) c.bits[i / 64] |= std::uint64_t(1) << (i % 64);
  q.bits = c.bits.data();
  q.dt = 0.2 + 0.9 * unit(rng);
  c.k0 = std::uniform_int_distribution<long>(0, 300)(rng);
  c.count = std::uniform_int_distribution<int>(1, 64)(rng);
  // Origins from a voxel beyond the grid's faces, so that some points are clamped.
  for (int a = 0; a < 3; ++a) {
    q.origin[a] = -2.0 + unit(rng) * double(c.dims[a] + 3);
    q.direction[a] = signed1(rng);
  }
  if (unit(rng) < 0.2) q.direction[std::uniform_int_distribution<int>(0, 2)(rng)] = 0.0;
  if (unit(rng) < 0.3) {
    // One point of the run lands within a few 1e-9 of a voxel plane: in double its floor is the
    // voxel below, rounded to float it is the plane itself.
    const int a = std::uniform_int_distribution<int>(0, 2)(rng);
    const long k = c.k0 + std::uniform_int_distribution<int>(0, c.count - 1)(rng);
    const double plane = double(std::uniform_int_distribution<int>(0, c.dims[a] - 1)(rng));
    q.origin[a] = plane - double(k) * q.dt * q.direction[a] - 3e-9 * unit(rng);
  }
}

}  // namespace

TEST(LiveSamples, MatchesTheKernelsTrilinearCellRule) {
  const std::uint32_t seed = testSeed();
  std::printf("seed=%u\n", seed);
  int targets = forEachHighwayTarget([&](std::int64_t target) {
    std::mt19937 rng(seed);
    int failures = 0, liveTotal = 0, deadTotal = 0, roundedOnly = 0;
    for (int caseIndex = 0; caseIndex < 4000 && failures < 5; ++caseIndex) {
      Case c;
      makeCase(rng, c);
      const std::uint64_t expected = expectedLive(c);
      const std::uint64_t got = idvr::fast::liveSamples(c.query, c.k0, c.count);
      const int live = __builtin_popcountll(expected);
      liveTotal += live;
      deadTotal += c.count - live;
      // Cases where rounding to float moves some point to another cell than double would.
      for (int j = 0; j < c.count; ++j)
        for (int a = 0; a < 3; ++a) {
          const double u = c.query.origin[a] + double(c.k0 + j) * c.query.dt * c.query.direction[a];
          if (u > 0.0 && u < double(c.dims[a] - 1) && std::floor(u) != std::floor(float(u)))
            ++roundedOnly;
        }
      if (got != expected) {
        ++failures;
        ADD_FAILURE() << "seed " << seed << ", target " << target << ", case " << caseIndex
                      << ", run of " << c.count << " from k = " << c.k0 << ": got 0x" << std::hex
                      << got << ", expected 0x" << expected << std::dec;
      }
    }
    EXPECT_GT(liveTotal, 10000);
    EXPECT_GT(deadTotal, 10000);
    // The float rounding is exercised, not only the cells' interiors.
    EXPECT_GT(roundedOnly, 100);
  });
  EXPECT_GT(targets, 0);
}

// Cell indices of 2^31 and more do not fit the 32-bit indices that smaller boxes use. The box is
// 65536 x 65536 x 1 cells, its bits 512 MiB of zero pages that only the words a ray reads touch.
TEST(LiveSamples, BoxesOfMoreThan2To31CellsIndexTheirBitsIn64Bits) {
  const std::uint32_t seed = testSeed();
  std::printf("seed=%u\n", seed);
  constexpr int kCellsPerSide = 65536;
  const std::size_t words = std::size_t(kCellsPerSide) * kCellsPerSide / 64;
  void* mapped = mmap(nullptr, words * 8, PROT_READ | PROT_WRITE,
                      MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  ASSERT_NE(mapped, MAP_FAILED);
  auto* bits = static_cast<std::uint64_t*>(mapped);
  int targets = forEachHighwayTarget([&](std::int64_t target) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    int failures = 0, liveTotal = 0, deadTotal = 0;
    for (int caseIndex = 0; caseIndex < 200 && failures < 5; ++caseIndex) {
      Case c;
      c.dims = {kCellsPerSide + 1, kCellsPerSide + 1, 2};
      c.lo = {0, 0, 0};
      c.cells = {kCellsPerSide, kCellsPerSide, 1};
      LiveQuery& q = c.query;
      for (int a = 0; a < 3; ++a) {
        q.lo[a] = 0.0;
        q.hi[a] = double(c.cells[a] - 1);
      }
      q.cells[0] = q.cells[1] = double(kCellsPerSide);
      // Rows above y = 32768 have cell indices of 2^31 and more.
      const double y = 32768.0 + unit(rng) * 30000.0;
      q.origin[0] = unit(rng) * 60000.0;
      q.origin[1] = y;
      q.origin[2] = unit(rng);
      q.direction[0] = 0.8 + 0.2 * unit(rng);
      q.direction[1] = 0.01 * (unit(rng) - 0.5);
      q.direction[2] = 0.0;
      q.dt = 0.3 + 0.7 * unit(rng);
      c.k0 = std::uniform_int_distribution<long>(0, 300)(rng);
      c.count = std::uniform_int_distribution<int>(1, 64)(rng);
      // Random bits over the rows the run can reach (and their neighbours).
      const std::size_t row = std::size_t(y), x0 = std::size_t(q.origin[0]);
      for (std::size_t r = row - 3; r <= row + 3; ++r)
        for (std::size_t w = (r * kCellsPerSide + x0) / 64, n = 0; n < 8; ++w, ++n)
          bits[w] = (std::uint64_t(rng()) << 32) ^ rng();
      q.bits = bits;
      const std::uint64_t expected = expectedLive(c);
      const std::uint64_t got = idvr::fast::liveSamples(q, c.k0, c.count);
      liveTotal += __builtin_popcountll(expected);
      deadTotal += c.count - __builtin_popcountll(expected);
      if (got != expected) {
        ++failures;
        ADD_FAILURE() << "seed " << seed << ", target " << target << ", case " << caseIndex
                      << ": got 0x" << std::hex << got << ", expected 0x" << expected << std::dec;
      }
    }
    EXPECT_GT(liveTotal, 1000);
    EXPECT_GT(deadTotal, 1000);
  });
  munmap(mapped, words * 8);
  EXPECT_GT(targets, 0);
}
