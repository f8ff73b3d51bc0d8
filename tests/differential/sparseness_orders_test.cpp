// The fast backend's screen-door and thinning orders (fast/sparseness.cpp) against the
// reference's definitions (reference/sparseness.cpp), rank for rank: the images of both backends
// agree only if every voxel is kept at the same levels.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "fast/sparseness.hpp"
#include "reference/sparseness.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

TEST(SparsenessOrders, ScreenDoorRanksMatchTheReference) {
  for (int period = 1; period <= 6; ++period) {
    const std::vector<int> ranks = fast::screenDoorRanks(period);
    for (int c = 0; c < period; ++c)
      for (int b = 0; b < period; ++b)
        for (int a = 0; a < period; ++a)
          ASSERT_EQ(ranks[std::size_t(a + period * (b + period * c))],
                    reference::screenDoorRank({a, b, c}, period))
              << "period " << period << " cell " << a << "," << b << "," << c;
  }
}

// Random fields (few distinct values, so that many voxels tie), a constant one (every voxel
// ties) and odd, non-cubic grids; random object masks; every voxel type (the fast backend reads
// each through its own typed reader); a rotated, sheared grid (world-space keys mix the axes);
// grids large enough that the fast sort partitions them several levels deep (ranges of 8192
// voxels or more are split around a pivot, the sides sorted in parallel); and an axis over 1024
// voxels, where the fast sort's voxels take 64-bit tie keys (33 bits here) instead of 32-bit
// ones.
TEST(SparsenessOrders, ThinningRanksMatchTheReference) {
  const std::uint32_t seed = test::testSeed();
  std::mt19937 rng(seed);
  const std::array<std::array<int, 3>, 6> sizes{
      {{9, 7, 5}, {16, 3, 11}, {8, 8, 8}, {40, 36, 28}, {72, 64, 21}, {1100, 3, 4}}};
  const VoxelType types[] = {VoxelType::Float32, VoxelType::UInt8, VoxelType::Int16,
                             VoxelType::UInt16};
  for (const auto& dims : sizes)
    for (int distinct : {1, 3, 1000})
      for (VoxelType type : types) {
        const bool large = dims[0] >= 40;  // the chunked grids and the long axis
        // The large grids once per voxel type, the small ones with every type and field.
        if (large && distinct != 1000) continue;
        Grid grid;
        grid.dims = dims;
        grid.spacing = {1.0, 0.8, 1.5};
        for (int a = 0; a < 3; ++a) grid.indexToWorld[a][a] = grid.spacing[a];
        if (type != VoxelType::Float32) {
          const double c = std::cos(0.4), s = std::sin(0.4);
          glm::dmat4 turn(1.0);
          turn[0][0] = c;
          turn[0][1] = s;
          turn[1][0] = -s;
          turn[1][1] = c;
          turn[2][0] = 0.3;  // shear: z's column gains an x part
          grid.indexToWorld = turn * grid.indexToWorld;
        }
        Volume field(grid, type);
        const int offset = type == VoxelType::Int16 ? distinct / 2 : 0;
        std::uniform_int_distribution<int> value(0, distinct - 1);
        for (std::size_t v = 0; v < grid.voxelCount(); ++v)
          field.setValueAt(v, float(value(rng) - offset));
        std::vector<std::uint8_t> inside(grid.voxelCount(), 0);
        for (auto& in : inside) in = rng() % 4 != 0;
        for (double fraction : {0.0, 0.25, 1.0}) {
          const std::vector<double> expected = reference::thinningRanks(field, inside, fraction);
          const fast::ThinningOrder order = fast::thinningOrder(field, inside, fraction);
          std::vector<double> actual(expected.size());
          for (std::size_t v = 0; v < actual.size(); ++v) actual[v] = order.rank(v);
          ASSERT_EQ(order.position.size(), expected.size() + 1) << "the slack entry";
          ASSERT_EQ(actual, expected)
              << "seed " << seed << " grid " << dims[0] << "x" << dims[1] << "x" << dims[2]
              << " type " << voxelTypeName(type) << " distinct values " << distinct
              << " surface fraction " << fraction;
        }
      }
}

// The drawn test compares a voxel's position with drawnBelow(level) where the reference compares
// its rank position / count with the level: drawnBelow must count exactly the positions 0 ..
// count whose rank (as double divides it) is below the level. Every count up to 300 at levels
// at, just beside and between the ranks; large counts near the levels' rounding; none, NaN,
// negative and past 1.
TEST(SparsenessOrders, DrawnBelowCountsThePositionsWhoseRankIsBelowTheLevel) {
  auto check = [](std::uint32_t count, double level) {
    fast::ThinningOrder order;
    order.count = count;
    std::uint64_t expected = 0;
    if (count == 0) {
      expected = 1.0 < level ? 1 : 0;
    } else {
      // The ranks grow with the position: count the prefix below the level.
      auto rank = [&](std::uint64_t p) { return double(p) / double(count); };
      std::uint64_t lo = 0, hi = std::uint64_t(count) + 1;  // first p whose rank is not below
      while (lo < hi) {
        const std::uint64_t mid = lo + (hi - lo) / 2;
        (rank(mid) < level ? lo : hi) = rank(mid) < level ? mid + 1 : mid;
      }
      expected = lo;
      if (expected > 0) {
        ASSERT_LT(rank(expected - 1), level);
      }
      if (expected <= count) {
        ASSERT_FALSE(rank(expected) < level);
      }
    }
    ASSERT_EQ(order.drawnBelow(level), expected) << "count " << count << " level " << level;
  };
  for (std::uint32_t count = 0; count <= 300; ++count)
    for (std::uint32_t p = 0; p <= count + 1; ++p) {
      const double at = count ? double(p) / double(count) : double(p);
      for (double level : {at, std::nextafter(at, 0.0), std::nextafter(at, 2.0),
                           at + 0.5 / std::max(1.0, double(count))})
        check(count, level);
    }
  std::mt19937 rng(test::testSeed());
  std::uniform_int_distribution<std::uint32_t> large(1u << 20, 4294967294u);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int n = 0; n < 2000; ++n) {
    const std::uint32_t count = large(rng);
    const std::uint32_t p = std::uniform_int_distribution<std::uint32_t>(0, count)(rng);
    const double at = double(p) / double(count);
    for (double level : {at, std::nextafter(at, 0.0), std::nextafter(at, 2.0), unit(rng)})
      check(count, level);
  }
  for (double level : {std::nan(""), -1.0, 0.0, 1.0, std::nextafter(1.0, 2.0), 7.0})
    for (std::uint32_t count : {0u, 1u, 5u, 4294967294u}) check(count, level);
}

}  // namespace
}  // namespace idvr
