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
// grids large enough that the fast sort works in several chunks (4096 voxels each, at most 16)
// and merges them; and an axis over 1024 voxels, where the fast sort's voxels take 64-bit tie
// keys (33 bits here) instead of 32-bit ones.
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
          const std::vector<double> actual = fast::thinningRanks(field, inside, fraction);
          ASSERT_EQ(actual, expected)
              << "seed " << seed << " grid " << dims[0] << "x" << dims[1] << "x" << dims[2]
              << " type " << voxelTypeName(type) << " distinct values " << distinct
              << " surface fraction " << fraction;
        }
      }
}

}  // namespace
}  // namespace idvr
