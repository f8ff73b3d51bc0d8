// resampleOnto: a volume onto another grid by world position (idvr resample), against answers
// worked out from the grids' placements.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include <glm/gtc/matrix_transform.hpp>

#include "idvr/error.hpp"
#include "idvr/volume.hpp"
#include "idvr/volume_resample.hpp"

namespace idvr {
namespace {

// A grid with spacing, a rotation about `axis` by `degrees` and an origin.
Grid placedGrid(std::array<int, 3> dims, glm::dvec3 spacing, double degrees, glm::dvec3 axis,
                glm::dvec3 origin) {
  Grid grid;
  grid.dims = dims;
  grid.spacing = spacing;
  const glm::dmat4 rotation = glm::rotate(glm::dmat4(1.0), glm::radians(degrees), axis);
  grid.indexToWorld =
      glm::translate(glm::dmat4(1.0), origin) * rotation * glm::scale(glm::dmat4(1.0), spacing);
  return grid;
}

Grid unitGrid(int x, int y, int z) {
  Grid grid;
  grid.dims = {x, y, z};
  return grid;
}

glm::dvec3 worldOf(const Grid& grid, int i, int j, int k) {
  return glm::dvec3(grid.indexToWorld * glm::dvec4(i, j, k, 1.0));
}

TEST(Resample, OntoItsOwnGridEveryVoxelIsKept) {
  const Grid grid = placedGrid({7, 5, 4}, {0.8, 1.1, 2.5}, 27.0, {1, 2, 3}, {-30, 12, 4});
  Volume source(grid, VoxelType::Int16);
  for (std::size_t n = 0; n < grid.voxelCount(); ++n)
    source.setValueAt(n, float((int(n) * 7919) % 4001 - 2000));
  for (Interpolation interpolation : {Interpolation::Nearest, Interpolation::Linear}) {
    const ResampleResult r = resampleOnto(source, grid, interpolation);
    EXPECT_EQ(r.outsideCount, 0u);
    EXPECT_TRUE(r.volume.grid().sameAs(grid));
    EXPECT_EQ(r.volume.type(), VoxelType::Int16);
    for (std::size_t n = 0; n < grid.voxelCount(); ++n)
      ASSERT_EQ(r.volume.valueAt(n), source.valueAt(n)) << "voxel " << n;
  }
}

// Source voxel (i, j, k) = i + 10 j + 100 k on a unit grid; a target of spacing 2 whose centres
// lie at source index 2m + 1/2: halfway between voxels 2m and 2m + 1, which rounds up.
TEST(Resample, NearestTakesTheVoxelWhoseCellHoldsTheCentreAndRoundsHalfUp) {
  Volume source(unitGrid(8, 8, 8), VoxelType::UInt16);
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i)
        source.setValueAt(source.index(i, j, k), float(i + 10 * j + 100 * k));
  const Grid target = placedGrid({4, 4, 4}, {2, 2, 2}, 0.0, {0, 0, 1}, {0.5, 0.5, 0.5});
  const ResampleResult r = resampleOnto(source, target, Interpolation::Nearest);
  EXPECT_EQ(r.outsideCount, 0u);
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i)
        ASSERT_EQ(r.volume.value(i, j, k),
                  float((2 * i + 1) + 10 * (2 * j + 1) + 100 * (2 * k + 1)))
            << i << " " << j << " " << k;
}

// Trilinear interpolation reproduces a field that is linear in world position, whatever the
// two placements: the target, rotated and finer, lies inside the source's voxel centres.
TEST(Resample, LinearReproducesAFieldLinearInWorldPosition) {
  const Grid sourceGrid = placedGrid({20, 18, 16}, {1.0, 1.2, 1.5}, 15.0, {0, 0, 1}, {0, 0, 0});
  const auto field = [](glm::dvec3 p) { return 3.0 + 0.5 * p.x - 2.0 * p.y + 0.25 * p.z; };
  Volume source(sourceGrid, VoxelType::Float32);
  for (int k = 0; k < 16; ++k)
    for (int j = 0; j < 18; ++j)
      for (int i = 0; i < 20; ++i)
        source.setValueAt(source.index(i, j, k), float(field(worldOf(sourceGrid, i, j, k))));
  // Centred in the source, half its extent, turned 20 degrees about another axis.
  const glm::dvec3 centre =
      worldOf(sourceGrid, 0, 0, 0) * 0.5 + worldOf(sourceGrid, 19, 17, 15) * 0.5;
  const Grid target =
      placedGrid({9, 9, 7}, {0.7, 0.8, 0.9}, 20.0, {1, 0, 0}, centre - glm::dvec3(2.8, 3.2, 2.7));
  const ResampleResult r = resampleOnto(source, target, Interpolation::Linear);
  EXPECT_EQ(r.outsideCount, 0u);
  double largest = 0.0;
  for (int k = 0; k < 7; ++k)
    for (int j = 0; j < 9; ++j)
      for (int i = 0; i < 9; ++i)
        largest =
            std::max(largest, std::abs(r.volume.value(i, j, k) - field(worldOf(target, i, j, k))));
  EXPECT_LT(largest, 1e-4);  // float voxels of values up to ~40
  // Nearest on the same target takes some voxel's value, not an interpolated one: it differs.
  const ResampleResult nearest = resampleOnto(source, target, Interpolation::Nearest);
  EXPECT_NE(nearest.volume.value(4, 4, 3), r.volume.value(4, 4, 3));
}

// A target reaching past the source: centres in the source's cells (within half a voxel of an
// edge voxel) take the edge voxel's value; centres beyond get the fill, and are counted.
TEST(Resample, OutsideTheSourcesCellsIsFilledAndCounted) {
  Volume source(unitGrid(4, 3, 2), VoxelType::UInt8);
  for (std::size_t n = 0; n < source.grid().voxelCount(); ++n) source.setValueAt(n, float(n + 1));
  // Target centres at source x = -1.5, -0.5 (the cells' face: inside), 0.5, ..., 4.5; y and z on
  // the source's centres.
  const Grid target = placedGrid({7, 3, 2}, {1, 1, 1}, 0.0, {0, 0, 1}, {-1.5, 0, 0});
  for (Interpolation interpolation : {Interpolation::Nearest, Interpolation::Linear}) {
    const ResampleResult r = resampleOnto(source, target, interpolation, 200.0f);
    // x = -1.5 and 4.5 are outside: 2 columns of 3 x 2.
    EXPECT_EQ(r.outsideCount, 2u * 3u * 2u);
    for (int k = 0; k < 2; ++k)
      for (int j = 0; j < 3; ++j) {
        EXPECT_EQ(r.volume.value(0, j, k), 200.0f);
        EXPECT_EQ(r.volume.value(6, j, k), 200.0f);
        EXPECT_EQ(r.volume.value(1, j, k), source.value(0, j, k));  // x = -0.5: the edge voxel
        EXPECT_EQ(r.volume.value(5, j, k), source.value(3, j, k));  // x = 3.5: the edge voxel
      }
    // x = 0.5: nearest rounds up to voxel 1; linear is the mean of voxels 0 and 1, whose values
    // differ by 1, so it ends in .5 and rounds away from zero: voxel 1's value as well.
    EXPECT_EQ(r.volume.value(2, 1, 1), source.value(1, 1, 1));
  }
}

// A target turned 90 degrees about z: target (i, j, k) lies on source (n - 1 - j, i, k).
TEST(Resample, ARotatedGridReadsThePermutedVoxels) {
  const int n = 5;
  Volume source(unitGrid(n, n, 3), VoxelType::Int16);
  for (std::size_t v = 0; v < source.grid().voxelCount(); ++v) source.setValueAt(v, float(v) - 30);
  const Grid target = placedGrid({n, n, 3}, {1, 1, 1}, 90.0, {0, 0, 1}, {n - 1, 0, 0});
  for (Interpolation interpolation : {Interpolation::Nearest, Interpolation::Linear}) {
    const ResampleResult r = resampleOnto(source, target, interpolation);
    EXPECT_EQ(r.outsideCount, 0u);
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
          ASSERT_EQ(r.volume.value(i, j, k), source.value(n - 1 - j, i, k)) << i << " " << j;
  }
}

TEST(Resample, NearestKeepsLabelsLabels) {
  Volume labels(unitGrid(12, 12, 12), VoxelType::UInt8);
  for (int k = 0; k < 12; ++k)
    for (int j = 0; j < 12; ++j)
      for (int i = 0; i < 12; ++i)
        labels.setValueAt(labels.index(i, j, k), i < 4 ? 0.0f : j < 6 ? 3.0f : 7.0f);
  const Grid target = placedGrid({15, 15, 15}, {0.7, 0.7, 0.7}, 33.0, {1, 1, 0}, {1.3, -0.4, 2.1});
  std::set<float> nearestValues, linearValues;
  const ResampleResult nearest = resampleOnto(labels, target, Interpolation::Nearest, 0.0f);
  const ResampleResult linear = resampleOnto(labels, target, Interpolation::Linear, 0.0f);
  for (std::size_t v = 0; v < target.voxelCount(); ++v) {
    nearestValues.insert(nearest.volume.valueAt(v));
    linearValues.insert(linear.volume.valueAt(v));
  }
  EXPECT_EQ(nearestValues, (std::set<float>{0.0f, 3.0f, 7.0f}));
  // Linear blends labels into values that are none (why labels take nearest).
  EXPECT_GT(linearValues.size(), 3u);
}

TEST(Resample, ANaNVoxelReachesOnlyThePointsItWeighs) {
  Volume source(unitGrid(3, 1, 1), VoxelType::Float32);
  source.setValueAt(0, 1.0f);
  source.setValueAt(1, std::numeric_limits<float>::quiet_NaN());
  source.setValueAt(2, 5.0f);
  // Centres at source x = 0 and 2, on voxels beside the NaN; then one at x = 0.5, beside it.
  Grid target = unitGrid(2, 1, 1);
  target.indexToWorld = glm::scale(glm::dmat4(1.0), glm::dvec3(2, 1, 1));
  const ResampleResult r = resampleOnto(source, target, Interpolation::Linear);
  EXPECT_EQ(r.volume.value(0, 0, 0), 1.0f);  // weight 0 on the NaN neighbour
  EXPECT_EQ(r.volume.value(1, 0, 0), 5.0f);
  Grid half = unitGrid(1, 1, 1);
  half.indexToWorld = glm::translate(glm::dmat4(1.0), glm::dvec3(0.5, 0, 0));
  EXPECT_TRUE(std::isnan(resampleOnto(source, half, Interpolation::Linear).volume.value(0, 0, 0)));
}

TEST(Resample, AFillTheVoxelTypeCannotHoldIsRefused) {
  const Volume u8(unitGrid(2, 2, 2), VoxelType::UInt8);
  for (float fill : {-1.0f, 0.5f, 256.0f, std::numeric_limits<float>::quiet_NaN()}) {
    try {
      resampleOnto(u8, unitGrid(3, 3, 3), Interpolation::Nearest, fill);
      ADD_FAILURE() << "fill " << fill << " accepted for uint8";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "fill");
      EXPECT_NE(e.message().find("uint8"), std::string::npos) << e.what();
    }
  }
  const Volume f32(unitGrid(2, 2, 2), VoxelType::Float32);
  const ResampleResult r = resampleOnto(f32, unitGrid(3, 3, 3), Interpolation::Linear,
                                        std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(r.outsideCount, 27u - 8u);
  EXPECT_TRUE(std::isnan(r.volume.value(2, 2, 2)));
  EXPECT_FALSE(std::isnan(r.volume.value(1, 1, 1)));
}

// Linear: within the outer half voxel (between an edge voxel's centre and its cell's face) the
// value is the edge voxel's: trilinear on the coordinates clamped to [0, n - 1], not an
// extrapolation. A float field linear in the index, f = 1 + 2i + 7j - 5k, is reproduced at every
// point as f at the clamped index, on each axis's low and high side.
TEST(Resample, LinearIsClampedToTheEdgeVoxelsWithinTheOuterHalfVoxel) {
  Volume source(unitGrid(4, 3, 2), VoxelType::Float32);
  const auto field = [](double i, double j, double k) { return 1.0 + 2.0 * i + 7.0 * j - 5.0 * k; };
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 4; ++i) source.setValueAt(source.index(i, j, k), float(field(i, j, k)));
  // Centres at x = -0.4, -0.2, ..., 3.4; y = -0.3, 0.2, ..., 2.2; z = -0.45, 0, ..., 1.35: all in
  // the source's cells, many in an outer half voxel.
  const Grid target = placedGrid({20, 6, 5}, {0.2, 0.5, 0.45}, 0.0, {0, 0, 1}, {-0.4, -0.3, -0.45});
  const ResampleResult r = resampleOnto(source, target, Interpolation::Linear);
  EXPECT_EQ(r.outsideCount, 0u);
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 20; ++i) {
        const glm::dvec3 u = worldOf(target, i, j, k);
        const double expected =
            field(std::clamp(u.x, 0.0, 3.0), std::clamp(u.y, 0.0, 2.0), std::clamp(u.z, 0.0, 1.0));
        ASSERT_NEAR(r.volume.value(i, j, k), expected, 1e-5)
            << "at source index " << u.x << "," << u.y << "," << u.z;
      }
}

}  // namespace
}  // namespace idvr
