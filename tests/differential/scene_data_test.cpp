// The fast backend's per-step data (fast/scene_data.hpp): a macrocell whose voxels all have one
// owner is that owner's cell, not "mixed" (mixed cells are walked sample by sample, so a wrong
// "mixed" costs time, not pixels, and no image test notices), in full and partial cells.
#include <gtest/gtest.h>

#include <vector>

#include "fast/lattice_walk.hpp"
#include "fast/scene_data.hpp"
#include "support/scene_builder.hpp"

namespace idvr {
namespace {

TEST(StepCache, CellOwnersNameTheOneOwnerOfUniformCells) {
  // 3 x 2 x 2 macrocells, the last column of cells partial (4 voxels wide): x < 8 is label 1,
  // 8 <= x < 16 is label 1 where y < 4 and nothing (the rest) elsewhere, x >= 16 the rest.
  Grid grid;
  grid.dims = {20, 16, 16};
  Volume labels(grid, VoxelType::UInt8);
  for (int k = 0; k < 16; ++k)
    for (int j = 0; j < 16; ++j)
      for (int i = 0; i < 20; ++i)
        labels.setValueAt(labels.index(i, j, k), (i < 8 || (i < 16 && j % 8 < 4)) ? 1.0f : 0.0f);
  test::SceneBuilder b;
  const int field = b.addField("field", Volume(grid, VoxelType::Float32));
  const int volume = b.addLabels("labels", std::move(labels));
  b.addLabelObject("one", 5.0, volume, {1}, field, test::constantTf({1, 1, 1}, 0.5f));
  b.setRest(field, test::constantTf({1, 1, 1}, 0.1f));
  b.orbit(0, 0);
  const std::shared_ptr<const Scene> scene = b.build();
  fast::StepCache cache(*scene);
  const std::vector<int> priority{0, 1};
  const std::vector<std::uint16_t>& cells = cache.cellOwners(0, priority);
  ASSERT_EQ(cells.size(), 12u);
  for (int cz = 0; cz < 2; ++cz)
    for (int cy = 0; cy < 2; ++cy) {
      const std::size_t row = std::size_t(3 * (cy + 2 * cz));
      EXPECT_EQ(cells[row + 0], 0) << "cell (0, " << cy << ", " << cz << ")";
      EXPECT_EQ(cells[row + 1], fast::kMixedCell) << "cell (1, " << cy << ", " << cz << ")";
      EXPECT_EQ(cells[row + 2], 1) << "cell (2, " << cy << ", " << cz << ")";
    }
  // Counting only the rest: the label's cells have no owner; the half-label cells hold voxels of
  // no kept owner and of the rest, so they stay mixed.
  const std::vector<std::uint16_t>& kept = cache.keptCellOwners(0, priority, {0, 1});
  for (int cz = 0; cz < 2; ++cz)
    for (int cy = 0; cy < 2; ++cy) {
      const std::size_t row = std::size_t(3 * (cy + 2 * cz));
      EXPECT_EQ(kept[row + 0], fast::kNoOwner);
      EXPECT_EQ(kept[row + 1], fast::kMixedCell);
      EXPECT_EQ(kept[row + 2], 1);
    }
}

}  // namespace
}  // namespace idvr
