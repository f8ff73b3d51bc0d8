// drawnSamples (fast/walk_kernels.hpp), the SIMD screen-door and thinning test over a run of
// lattice points, against the per-sample rule written out here in scalar code: the nearest
// voxel floor(origin + k·Δt·direction + ½), its screen-door cell entry below the level, or its
// thinning position below the bound (32-bit entries, read by 64-bit gathers: the next entry and
// the slack after the last must not count). Seeded random rays, grids, periods (powers of
// two and not, a few above 32 on grids of 100 to 260 voxels) and levels, on every Highway target
// this CPU has.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "fast/walk_kernels.hpp"
#include "support/test_support.hpp"

namespace {

using idvr::fast::DrawnQuery;
using idvr::fast::kDrawnRunCapacity;

struct Case {
  std::array<int, 3> dims{};
  DrawnQuery query;
  bool thinning = false;
  std::vector<double> thresholds;
  std::vector<std::uint32_t> positions;
  long k0 = 0;
  int count = 0;
};

double coordinate(const DrawnQuery& q, long k, int a) {
  const double t = double(k) * q.dt;
  return q.origin[a] + t * q.direction[a];
}

bool insideGrid(const Case& c, long k) {
  for (int a = 0; a < 3; ++a) {
    const double shifted = coordinate(c.query, k, a) + 0.5;
    if (!(shifted >= 0.0 && shifted < double(c.dims[a]))) return false;
  }
  return true;
}

std::vector<std::int64_t> expectedDrawn(const Case& c) {
  std::vector<std::int64_t> out;
  const DrawnQuery& q = c.query;
  const int p = int(q.period);
  for (long k = c.k0; k < c.k0 + c.count; ++k) {
    std::array<int, 3> v{};
    for (int a = 0; a < 3; ++a) v[a] = int(coordinate(q, k, a) + 0.5);
    const std::size_t index =
        c.thinning ? std::size_t(v[0]) + std::size_t(c.dims[0]) *
                                             (std::size_t(v[1]) + std::size_t(c.dims[1]) * v[2])
                   : std::size_t(v[0] % p + p * (v[1] % p + p * (v[2] % p)));
    const bool drawn =
        c.thinning ? std::int64_t(c.positions[index]) < q.bound : c.thresholds[index] < q.level;
    if (drawn) out.push_back(k);
  }
  return out;
}

// A random ray through a random grid and a run of its lattice points inside the grid; false when
// the ray has no such points.
bool makeCase(std::mt19937& rng, Case& c) {
  std::uniform_int_distribution<int> side(1, 40), periods(1, 7);
  std::uniform_real_distribution<double> unit(0.0, 1.0), signed1(-1.0, 1.0);
  for (int a = 0; a < 3; ++a) c.dims[a] = side(rng);
  DrawnQuery& q = c.query;
  q = DrawnQuery{};
  c.thinning = unit(rng) < 0.5;
  q.period = double(periods(rng));
  // Now and then a screen door of a period above the parser's 32 (drawnSamples takes any) on a
  // grid that reaches several of its multiples: at 49, floor(v·(1/P)) without the kernel's half
  // is already wrong at v = 49, 98 and 147 (the smallest period where it is).
  if (!c.thinning && unit(rng) < 0.1) {
    const int large[] = {33, 40, 48, 49};
    q.period = double(large[std::uniform_int_distribution<int>(0, 3)(rng)]);
    for (int a = 0; a < 3; ++a) c.dims[a] = std::uniform_int_distribution<int>(100, 260)(rng);
  }
  q.nx = double(c.dims[0]);
  q.ny = double(c.dims[1]);
  q.dt = 0.2 + 0.9 * unit(rng);
  q.level = unit(rng);
  if (unit(rng) < 0.1) q.level = std::uniform_int_distribution<int>(0, 8)(rng) / 8.0;
  for (int a = 0; a < 3; ++a) {
    q.origin[a] = -0.5 + unit(rng) * double(c.dims[a]);
    q.direction[a] = signed1(rng);
  }
  if (unit(rng) < 0.2) q.direction[std::uniform_int_distribution<int>(0, 2)(rng)] = 0.0;
  if (c.thinning) {
    // Positions of an order of up to 1000 voxels, or of up to 2^32 - 2 (the high bits set), a
    // bound anywhere from below the first to past the last, equal to some positions; the slack
    // entry (0 in ThinningOrder) set here to all ones, which no lane may take for its own.
    const std::uint32_t count =
        unit(rng) < 0.2 ? std::uint32_t(4294967294u - std::uint32_t(unit(rng) * 1000.0)) : 1000u;
    std::uniform_int_distribution<std::uint32_t> position(0, count);
    c.positions.resize(std::size_t(c.dims[0]) * c.dims[1] * c.dims[2]);
    for (std::uint32_t& e : c.positions) e = position(rng);
    c.positions.push_back(0xffffffffu);
    q.bound =
        unit(rng) < 0.5
            ? std::int64_t(
                  c.positions[std::size_t(unit(rng) * 0.999 * double(c.positions.size() - 1))])
            : std::int64_t(position(rng)) + (unit(rng) < 0.1 ? 1 : 0);
    q.positions = c.positions.data();
  } else {
    c.thresholds.resize(std::size_t(q.period * q.period * q.period));
    // Thresholds on a grid of eighths too, so that some equal the level exactly.
    for (double& t : c.thresholds)
      t = unit(rng) < 0.2 ? std::uniform_int_distribution<int>(0, 8)(rng) / 8.0 : unit(rng);
    q.thresholds = c.thresholds.data();
  }
  // Lattice point 0 is the origin, inside; the run is a stretch of the points after it that
  // stay inside (the ray's points inside a convex grid are consecutive).
  long last = 0;
  while (last < 400 && insideGrid(c, last + 1)) ++last;
  const long start = std::uniform_int_distribution<long>(0, last)(rng);
  const long room = last - start + 1;
  c.k0 = start;
  c.count =
      int(std::uniform_int_distribution<long>(1, std::min<long>(room, kDrawnRunCapacity))(rng));
  return insideGrid(c, c.k0);
}

}  // namespace

TEST(DrawnSamples, MatchesThePerSampleScreenDoorAndThinningRule) {
  const std::uint32_t seed = testSeed();
  std::printf("seed=%u\n", seed);
  int targets = forEachHighwayTarget([&](std::int64_t target) {
    std::mt19937 rng(seed);
    int failures = 0, drawnTotal = 0, examined = 0;
    for (int caseIndex = 0; caseIndex < 4000 && failures < 5; ++caseIndex) {
      Case c;
      if (!makeCase(rng, c)) continue;
      const std::vector<std::int64_t> expected = expectedDrawn(c);
      std::vector<std::int64_t> got(std::size_t(kDrawnRunCapacity) + 16, -7);
      const int n = idvr::fast::drawnSamples(c.query, c.k0, c.count, got.data());
      got.resize(std::size_t(std::max(n, 0)));
      ++examined;
      drawnTotal += n;
      if (got != expected) {
        ++failures;
        ADD_FAILURE() << "seed " << seed << ", target " << target << ", case " << caseIndex
                      << (c.thinning ? " (thinning" : " (screen door, period ")
                      << (c.thinning ? 0 : int(c.query.period)) << "), run of " << c.count
                      << " from k = " << c.k0 << ": " << n << " drawn, expected "
                      << expected.size();
      }
    }
    // Levels are uniform: about half the samples are drawn, so both outcomes are exercised.
    EXPECT_GT(examined, 3000);
    EXPECT_GT(drawnTotal, 1000);
  });
  EXPECT_GT(targets, 0);
}
