// The fast backend's screen-door and thinning orders (fast/sparseness.cpp) against the
// reference's definitions (reference/sparseness.cpp), rank for rank: the images of both backends
// agree only if every voxel is kept at the same levels.
#include <gtest/gtest.h>

#include <array>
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
// ties) and odd, non-cubic grids; random object masks.
TEST(SparsenessOrders, ThinningRanksMatchTheReference) {
  const std::uint32_t seed = test::testSeed();
  std::mt19937 rng(seed);
  const std::array<std::array<int, 3>, 3> sizes{{{9, 7, 5}, {16, 3, 11}, {8, 8, 8}}};
  for (const auto& dims : sizes)
    for (int distinct : {1, 3, 1000}) {
      Grid grid;
      grid.dims = dims;
      grid.spacing = {1.0, 0.8, 1.5};
      for (int a = 0; a < 3; ++a) grid.indexToWorld[a][a] = grid.spacing[a];
      Volume field(grid, VoxelType::Float32);
      std::uniform_int_distribution<int> value(0, distinct - 1);
      for (std::size_t v = 0; v < grid.voxelCount(); ++v) field.setValueAt(v, float(value(rng)));
      std::vector<std::uint8_t> inside(grid.voxelCount(), 0);
      for (auto& in : inside) in = rng() % 4 != 0;
      for (double fraction : {0.0, 0.25, 1.0}) {
        const std::vector<double> expected = reference::thinningRanks(field, inside, fraction);
        const std::vector<double> actual = fast::thinningRanks(field, inside, fraction);
        ASSERT_EQ(actual, expected)
            << "seed " << seed << " grid " << dims[0] << "x" << dims[1] << "x" << dims[2]
            << " distinct values " << distinct << " surface fraction " << fraction;
      }
    }
}

}  // namespace
}  // namespace idvr
