// The fast backend's per-step data (fast/scene_data.hpp): a macrocell whose voxels all have one
// owner is that owner's cell, not "mixed" (mixed cells are walked sample by sample, so a wrong
// "mixed" costs time, not pixels, and no image test notices), in full and partial cells; a
// block of macrocells marked all live in the sample bits holds no sample whose trilinear cell's
// bit is clear (a wrong mark classifies samples of opacity 0: time, not pixels, again).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "fast/lattice_walk.hpp"
#include "fast/scene_data.hpp"
#include "support/scene_builder.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

// The trilinear low corner that the kernel picks (the position rounded to float, clamped,
// floored, at most n - 2) for a random sample whose nearest voxel lies in block `block` of
// `level` along an axis of n voxels: u in [v0 - 1/2, v1 + 1/2), on the block's faces (where the
// float rounding picks the lower cell) a third of the time.
int randomCornerInBlock(std::mt19937& rng, int n, int level, int block) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int v0 = (block << level) * 8;
  const int v1 = std::min(((block + 1) << level) * 8, n) - 1;
  const double r = unit(rng);
  const double u = r < 0.15  ? v0 - 0.5
                   : r < 0.3 ? std::nextafter(v1 + 0.5, 0.0)
                             : v0 - 0.5 + unit(rng) * (v1 - v0 + 1);
  const float f = std::min(std::max(float(u), 0.0f), float(n - 1));
  return int(std::min(std::floor(f), float(std::max(n - 2, 0))));
}

// The sample bits of a scene whose rest renders `field` with `tf`, and what they refer to.
struct RestSampleBits {
  std::shared_ptr<const Scene> scene;
  std::unique_ptr<fast::StepCache> cache;
  fast::FieldData data;
  const fast::SampleBits* bits = nullptr;
  RestSampleBits(const Volume& field, const TransferFunction& tf) {
    test::SceneBuilder b;
    b.setRest(b.addField("field", field), tf);
    b.orbit(0, 0);
    scene = b.build();
    cache = std::make_unique<fast::StepCache>(*scene);
    data = fast::makeFieldData(scene->volumes[0].at(0));
    const std::vector<std::uint8_t>& contributes = cache->contributes(0, 0, data);
    bits = &cache->sampleBits(0, {{0, &data, &contributes}});
  }
};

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

TEST(StepCache, AllLiveBlocksHoldOnlySamplesOfLiveCells) {
  // A tilted wave of values (period about 25 voxels) through partial macrocells, a transfer
  // function that is 0 below 0.45: clear cells rise and fall along every axis, so the cells a
  // block's samples use run into clear ones just past either face of some blocks.
  Grid grid;
  grid.dims = {37, 29, 21};
  Volume field(grid, VoxelType::Float32);
  for (int k = 0; k < 21; ++k)
    for (int j = 0; j < 29; ++j)
      for (int i = 0; i < 37; ++i)
        field.setValueAt(field.index(i, j, k),
                         float(0.5 + 0.5 * std::sin((i + 0.61 * j + 0.37 * k) / 4.0)));
  const RestSampleBits rest(field, test::rampTf(0.45f, 0.9f, {1, 1, 1}, 0.8f));
  const fast::SampleBits& bits = *rest.bits;
  ASSERT_FALSE(bits.allLive.levels.empty());
  const std::uint32_t seed = test::testSeed();
  std::mt19937 rng(seed);
  int marked = 0, unmarked = 0;
  for (std::size_t level = 0; level < bits.allLive.levels.size(); ++level) {
    const auto& d = bits.allLive.levelDims[level];
    for (int bz = 0; bz < d[2]; ++bz)
      for (int by = 0; by < d[1]; ++by)
        for (int bx = 0; bx < d[0]; ++bx) {
          const std::array<int, 3> block{bx, by, bz};
          const std::array<int, 3> cell{bx << level, by << level, bz << level};
          if (!bits.blockAllLive(int(level), cell)) {
            ++unmarked;
            continue;
          }
          ++marked;
          // Samples whose nearest voxel lies in the block: u in [v0 - 1/2, v1 + 1/2) per axis,
          // its faces (where float rounding picks the lower cell) a third of the time.
          for (int s = 0; s < 300; ++s) {
            std::array<int, 3> corner{};
            for (int a = 0; a < 3; ++a) {
              corner[a] = randomCornerInBlock(rng, grid.dims[a], int(level), block[a]);
              ASSERT_GE(corner[a], bits.lo[a]);
              ASSERT_LT(corner[a], bits.lo[a] + bits.cells[a]);
              corner[a] -= bits.lo[a];
            }
            const std::size_t c =
                std::size_t(corner[0]) +
                std::size_t(bits.cells[0]) *
                    (std::size_t(corner[1]) + std::size_t(bits.cells[1]) * corner[2]);
            ASSERT_TRUE((bits.words[c / 64] >> (c % 64)) & 1)
                << "level " << level << " block (" << bx << ", " << by << ", " << bz
                << ") is marked all live, but a sample there uses the clear cell at box offset ("
                << corner[0] << ", " << corner[1] << ", " << corner[2] << "); seed " << seed;
          }
        }
  }
  EXPECT_GT(marked, 0) << "no block is all live: the shortcut never runs";
  EXPECT_GT(unmarked, 0);
}

// A trilinear cell's sample bit is clear only where the transfer function has opacity 0 over the
// whole range of the eight voxels it interpolates (a clear cell's samples are never classified),
// and clear wherever those eight are one value of opacity 0 (the bits do skip). A tilted wave
// along every axis, so that the slice above a cell differs from the one below; float and 8-bit
// voxels (integer voxels take their span ids from a table).
TEST(StepCache, SampleBitsAreClearExactlyWhereTheCellCannotBeSeen) {
  for (VoxelType type : {VoxelType::Float32, VoxelType::UInt8}) {
    Grid grid;
    grid.dims = {37, 29, 43};
    Volume field(grid, type);
    const float scale = type == VoxelType::UInt8 ? 255.0f : 1.0f;
    for (int k = 0; k < grid.dims[2]; ++k)
      for (int j = 0; j < grid.dims[1]; ++j)
        for (int i = 0; i < grid.dims[0]; ++i) {
          const double wave = 0.5 + 0.5 * std::sin((0.37 * i + 0.61 * j + k) / 3.0);
          // Plateaus of one value below the ramp: cells of eight equal voxels.
          field.setValueAt(field.index(i, j, k), scale * float(wave < 0.3 ? 0.1 : wave));
        }
    const TransferFunction tf = test::rampTf(0.45f * scale, 0.9f * scale, {1, 1, 1}, 0.8f);
    const RestSampleBits rest(field, tf);
    const fast::SampleBits& bits = *rest.bits;
    int clear = 0, set = 0;
    for (int z = 0; z < bits.cells[2]; ++z)
      for (int y = 0; y < bits.cells[1]; ++y)
        for (int x = 0; x < bits.cells[0]; ++x) {
          const int c0[3] = {bits.lo[0] + x, bits.lo[1] + y, bits.lo[2] + z};
          float lo = INFINITY, hi = -INFINITY;
          for (int corner = 0; corner < 8; ++corner) {
            const float v = field.value(std::min(c0[0] + (corner & 1), grid.dims[0] - 1),
                                        std::min(c0[1] + (corner >> 1 & 1), grid.dims[1] - 1),
                                        std::min(c0[2] + (corner >> 2 & 1), grid.dims[2] - 1));
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
          const std::size_t c =
              std::size_t(x) +
              std::size_t(bits.cells[0]) * (std::size_t(y) + std::size_t(bits.cells[1]) * z);
          const bool live = (bits.words[c / 64] >> (c % 64)) & 1;
          (live ? set : clear) += 1;
          if (!live) {
            ASSERT_EQ(tf.maxOpacity(lo, hi), 0.0f)
                << voxelTypeName(type) << " cell " << c0[0] << "," << c0[1] << "," << c0[2]
                << " is clear, but its voxels span " << lo << " .. " << hi;
          }
          if (lo == hi && tf.maxOpacity(lo, hi) == 0.0f) {
            ASSERT_FALSE(live) << voxelTypeName(type) << " cell " << c0[0] << "," << c0[1] << ","
                               << c0[2] << " of one invisible value is live";
          }
        }
    EXPECT_GT(clear, 1000) << voxelTypeName(type);
    EXPECT_GT(set, 1000) << voxelTypeName(type);
  }
}

TEST(StepCache, ZeroBlocksHoldOnlySamplesThatReadZeros) {
  // A zero field with a few nonzero voxels (in float also a -0 and a denormal-sized value, in the
  // integer types a 1 or a -1) through partial macrocells: a block marked zero at any level holds
  // no sample that reads a voxel whose bits are not those of +0. The voxels a sample reads are
  // those of its central differences: x0 - 1 .. x0 + 2 per axis around the kernel's low corner
  // (float position, clamped, floored, at most n - 2), clamped to the grid.
  const std::uint32_t seed = test::testSeed();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (VoxelType type : {VoxelType::Float32, VoxelType::UInt8, VoxelType::Int16}) {
    Grid grid;
    grid.dims = {37, 29, 21};
    Volume field(grid, type);
    const float odd[] = {
        1.0f, type == VoxelType::Float32 ? -0.0f : 1.0f,
        type == VoxelType::Float32 ? 1e-30f : (type == VoxelType::Int16 ? -1.0f : 2.0f)};
    for (int i = 0; i < 12; ++i)
      field.setValueAt(field.index(int(unit(rng) * 37), int(unit(rng) * 29), int(unit(rng) * 21)),
                       odd[i % 3]);
    test::SceneBuilder b;
    b.setRest(b.addField("field", field), test::rampTf(0.5f, 0.9f, {1, 1, 1}, 0.8f));
    b.orbit(0, 0);
    const std::shared_ptr<const Scene> scene = b.build();
    fast::StepCache cache(*scene);
    const Volume& volume = scene->volumes[0].at(0);
    const fast::FieldData data = fast::makeFieldData(volume);
    const fast::ZeroBlocks& zero = cache.zeroBlocks(0, 0, data);
    ASSERT_EQ(&zero, &cache.zeroBlocks(0, 0, data)) << "computed once per field and step";
    auto positiveZero = [&](int x, int y, int z) {
      const std::size_t v = volume.index(x, y, z);
      if (type != VoxelType::Float32) return volume.valueAt(v) == 0.0f;
      const float value = volume.valueAt(v);
      return value == 0.0f && !std::signbit(value);
    };
    int marked = 0, unmarked = 0;
    for (std::size_t level = 0; level < zero.levels.size(); ++level) {
      const auto& d = zero.levelDims[level];
      for (int bz = 0; bz < d[2]; ++bz)
        for (int by = 0; by < d[1]; ++by)
          for (int bx = 0; bx < d[0]; ++bx) {
            const std::array<int, 3> block{bx, by, bz};
            const std::array<int, 3> cell{bx << level, by << level, bz << level};
            if (!zero.marked(int(level), cell)) {
              ++unmarked;
              continue;
            }
            ++marked;
            // Samples whose nearest voxel lies in the block, on its faces a third of the time.
            for (int s = 0; s < 200; ++s) {
              std::array<int, 3> lo{}, hi{};
              for (int a = 0; a < 3; ++a) {
                const int corner = randomCornerInBlock(rng, grid.dims[a], int(level), block[a]);
                lo[a] = std::max(corner - 1, 0);
                hi[a] = std::min(corner + 2, grid.dims[a] - 1);
              }
              for (int z = lo[2]; z <= hi[2]; ++z)
                for (int y = lo[1]; y <= hi[1]; ++y)
                  for (int x = lo[0]; x <= hi[0]; ++x)
                    ASSERT_TRUE(positiveZero(x, y, z))
                        << "level " << level << " block (" << bx << ", " << by << ", " << bz
                        << ") is marked zero, but a sample there reads voxel (" << x << ", " << y
                        << ", " << z << "), which is not +0; seed " << seed;
            }
          }
    }
    EXPECT_GT(marked, 0) << "no block is zero: the test never runs";
    EXPECT_GT(unmarked, 0);
  }
}

// ownerBoxes gives each object the box of macrocells it owns voxels in, by cell coordinates
// (x, y, z): on a grid of 3 x 2 x 1 macrocells, an object in the last x cell only.
TEST(StepCache, OwnerBoxesAreInCellCoordinates) {
  Grid grid;
  grid.dims = {24, 16, 8};
  Volume labels(grid, VoxelType::UInt8);
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 16; i < 24; ++i) labels.setValueAt(labels.index(i, j, k), 1.0f);
  test::SceneBuilder b;
  const int field = b.addField("field", Volume(grid, VoxelType::Float32));
  const int volume = b.addLabels("labels", std::move(labels));
  b.addLabelObject("corner", 5.0, volume, {1}, field, test::constantTf({1, 1, 1}, 0.5f));
  b.orbit(0, 0);
  const std::shared_ptr<const Scene> scene = b.build();
  fast::StepCache cache(*scene);
  ASSERT_EQ(fast::macrocellCounts(grid.dims), (std::array<int, 3>{3, 2, 1}));
  const std::vector<fast::CellBox>& boxes = cache.ownerBoxes(0, {0, 1});
  ASSERT_TRUE(boxes[0].any);
  EXPECT_EQ(boxes[0].lo, (std::array<int, 3>{2, 0, 0}));
  EXPECT_EQ(boxes[0].hi, (std::array<int, 3>{2, 0, 0}));
}

// makeFieldData's range of every macrocell (its voxels and one more on each side, clamped to the
// grid) is the min and max over exactly those voxels, for every voxel type, with partial cells
// and one-voxel-thin axes; a sample skipped by a too-narrow range would be one of opacity > 0.
TEST(FieldData, CellRangesAreTheMinAndMaxOfTheCellAndItsBorder) {
  const std::uint32_t seed = test::testSeed();
  std::mt19937 rng(seed);
  const std::array<std::array<int, 3>, 3> sizes{{{21, 17, 10}, {1, 9, 16}, {33, 1, 2}}};
  for (VoxelType type : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32})
    for (const auto& dims : sizes) {
      Grid grid;
      grid.dims = dims;
      Volume volume(grid, type);
      std::uniform_real_distribution<float> value(type == VoxelType::Int16 ? -30000.0f : 0.0f,
                                                  type == VoxelType::UInt8 ? 255.0f : 30000.0f);
      for (std::size_t v = 0; v < grid.voxelCount(); ++v) volume.setValueAt(v, value(rng));
      const fast::FieldData f = fast::makeFieldData(volume);
      ASSERT_EQ(f.cells, fast::macrocellCounts(dims));
      for (int cz = 0; cz < f.cells[2]; ++cz)
        for (int cy = 0; cy < f.cells[1]; ++cy)
          for (int cx = 0; cx < f.cells[0]; ++cx) {
            const int c[3] = {cx, cy, cz};
            float mn = INFINITY, mx = -INFINITY;
            for (int k = std::max(0, 8 * c[2] - 1); k <= std::min(dims[2] - 1, 8 * c[2] + 8); ++k)
              for (int j = std::max(0, 8 * c[1] - 1); j <= std::min(dims[1] - 1, 8 * c[1] + 8); ++j)
                for (int i = std::max(0, 8 * c[0] - 1); i <= std::min(dims[0] - 1, 8 * c[0] + 8);
                     ++i) {
                  mn = std::min(mn, volume.value(i, j, k));
                  mx = std::max(mx, volume.value(i, j, k));
                }
            const std::size_t index =
                std::size_t(cx) + std::size_t(f.cells[0]) * (cy + std::size_t(f.cells[1]) * cz);
            ASSERT_EQ(f.cellMin[index], mn) << voxelTypeName(type) << " cell " << cx << "," << cy
                                            << "," << cz << " seed " << seed;
            ASSERT_EQ(f.cellMax[index], mx) << voxelTypeName(type) << " cell " << cx << "," << cy
                                            << "," << cz << " seed " << seed;
          }
    }
}

}  // namespace
}  // namespace idvr
