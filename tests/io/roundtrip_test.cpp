// writeVolume then readVolume, for every writable format and every voxel type: the values are
// bit-exact and the placement survives.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <tuple>

#include "idvr/error.hpp"
#include "idvr/volume_io.hpp"
#include "io_test_helpers.hpp"

namespace idvr {
namespace {

using iotest::placedGrid;

// A pattern that reaches both ends of each integer type and non-integral float values, and that
// differs along every axis so that transposed axes show up.
Volume patternVolume(VoxelType type, const Grid& grid) {
  Volume volume(grid, type);
  const auto& d = grid.dims;
  for (int k = 0; k < d[2]; ++k) {
    for (int j = 0; j < d[1]; ++j) {
      for (int i = 0; i < d[0]; ++i) {
        const int n = i + 3 * j + 17 * k;
        float v = 0.0f;
        switch (type) {
          case VoxelType::UInt8: v = float((n * 37) % 256); break;
          case VoxelType::Int16: v = float(-32768 + (n * 4099) % 65536); break;
          case VoxelType::UInt16: v = float((n * 4099) % 65536); break;
          case VoxelType::Float32: v = float(std::sin(0.37 * n) * 1000.0 + 0.125 * i); break;
        }
        volume.setValueAt(volume.index(i, j, k), v);
      }
    }
  }
  volume.setValueAt(0, type == VoxelType::Float32 ? -3.5e6f : -1e9f);  // lowest of the type
  volume.setValueAt(1, type == VoxelType::Float32 ? 7.25e-3f : 1e9f);  // highest of the type
  return volume;
}

using Case = std::tuple<std::string, VoxelType>;

class RoundTrip : public iotest::TempFolderTest, public ::testing::WithParamInterface<Case> {};

TEST_P(RoundTrip, ValuesDimensionsAndPlacementSurvive) {
  const auto& [extension, type] = GetParam();
  const Grid grid = placedGrid({5, 7, 3});
  const Volume written = patternVolume(type, grid);
  const auto path = folder_ / ("volume" + extension);
  writeVolume(path, written);

  VolumeReadOptions options;
  if (extension == ".raw") {
    RawLayout layout;
    layout.dims = grid.dims;
    layout.type = type;
    layout.spacing = grid.spacing;
    options.raw = layout;
  }
  const Volume read = readVolume(path, options);
  ASSERT_EQ(read.dims(), grid.dims);
  ASSERT_EQ(read.type(), type);
  ASSERT_EQ(read.byteCount(), written.byteCount());
  std::size_t mismatches = 0;
  for (std::size_t n = 0; n < grid.voxelCount(); ++n) {
    if (read.valueAt(n) != written.valueAt(n) && mismatches++ < 5) {
      ADD_FAILURE() << "voxel " << n << ": wrote " << written.valueAt(n) << ", read "
                    << read.valueAt(n);
    }
  }
  EXPECT_EQ(mismatches, 0u);
  EXPECT_EQ(read.sourcePath, path.string());
  for (int axis = 0; axis < 3; ++axis)
    EXPECT_NEAR(read.grid().spacing[axis], grid.spacing[axis], 1e-6);

  if (extension == ".raw") {
    // A raw file keeps no placement: spacing from the layout, origin at 0, no rotation.
    glm::dmat4 expected(1.0);
    for (int axis = 0; axis < 3; ++axis) expected[axis][axis] = grid.spacing[axis];
    iotest::expectMatricesNear(read.grid().indexToWorld, expected, 0.0);
  } else {
    // NIfTI keeps its transform in float32, hence the tolerance.
    iotest::expectMatricesNear(read.grid().indexToWorld, grid.indexToWorld, 1e-5);
    EXPECT_TRUE(read.grid().sameAs(grid));
  }

  // Only the file itself (and a detached header's data file) is left; no temporary.
  std::set<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(folder_)) {
    names.insert(entry.path().filename().string());
  }
  std::set<std::string> expected{path.filename().string()};
  if (extension == ".nhdr" || extension == ".mhd") expected.insert("volume.raw");
  EXPECT_EQ(names, expected);
}

INSTANTIATE_TEST_SUITE_P(Formats, RoundTrip,
                         ::testing::Combine(::testing::Values(".nii", ".nii.gz", ".nrrd", ".nhdr",
                                                              ".mha", ".mhd", ".raw"),
                                            ::testing::Values(VoxelType::UInt8, VoxelType::Int16,
                                                              VoxelType::UInt16,
                                                              VoxelType::Float32)),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           std::string name = std::get<0>(info.param).substr(1);
                           for (char& c : name) {
                             if (c == '.') c = '_';
                           }
                           return name + "_" + voxelTypeName(std::get<1>(info.param));
                         });

class WriteVolume : public iotest::TempFolderTest {};

TEST_F(WriteVolume, OverwritesAnExistingFileWhole) {
  Grid grid = placedGrid({4, 4, 4});
  Volume first(grid, VoxelType::UInt8);
  first.setValueAt(5, 200);
  writeVolume(folder_ / "v.nrrd", first);
  Volume second(grid, VoxelType::Int16);
  second.setValueAt(5, -7);
  writeVolume(folder_ / "v.nrrd", second);
  const Volume read = readVolume(folder_ / "v.nrrd");
  EXPECT_EQ(read.type(), VoxelType::Int16);
  EXPECT_EQ(read.valueAt(5), -7.0f);
}

TEST_F(WriteVolume, MissingFolderIsAnInputErrorAndCreatesNothing) {
  const Volume volume(placedGrid({2, 2, 2}), VoxelType::UInt8);
  const auto target = folder_ / "absent" / "v.nii.gz";
  try {
    writeVolume(target, volume);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), target.string());
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(folder_ / "absent"));
}

TEST_F(WriteVolume, UnknownExtensionIsAnInputError) {
  const Volume volume(placedGrid({2, 2, 2}), VoxelType::UInt8);
  EXPECT_THROW(writeVolume(folder_ / "v.png", volume), InputError);
  EXPECT_TRUE(std::filesystem::is_empty(folder_));
}

TEST_F(WriteVolume, InconsistentGridSpacingIsRefused) {
  Grid grid = placedGrid({2, 2, 2});
  grid.spacing.x = 3.0;  // the transform says 0.5
  const Volume volume(grid, VoxelType::UInt8);
  EXPECT_THROW(writeVolume(folder_ / "v.mha", volume), InputError);
  EXPECT_TRUE(std::filesystem::is_empty(folder_));
}

TEST_F(WriteVolume, EmptyVolumeIsRefused) {
  EXPECT_THROW(writeVolume(folder_ / "v.nii", Volume()), InputError);
  EXPECT_TRUE(std::filesystem::is_empty(folder_));
}

TEST_F(WriteVolume, DescribeNamesFormatTypeAndGeometry) {
  Volume volume(placedGrid({5, 7, 3}), VoxelType::Int16);
  volume.setValueAt(0, -1000);
  volume.setValueAt(4, 2000);
  writeVolume(folder_ / "v.nii.gz", volume);
  const std::string text = describeVolume(folder_ / "v.nii.gz", readVolume(folder_ / "v.nii.gz"));
  for (const char* expected : {"format: NIfTI\n", "dimensions: 5 x 7 x 3", "voxel type: int16\n",
                               "spacing: 0.5 x 1.25 x 2\n", "value range: -1000 .. 2000\n",
                               "origin: -12.5 7.25 30\n", "direction row 0: 0.866025 -0.5 0\n",
                               "values present (voxels): 3: -1000 (1) 0 (103) 2000 (1)\n"}) {
    EXPECT_NE(text.find(expected), std::string::npos) << "missing '" << expected << "' in\n"
                                                      << text;
  }
}

}  // namespace
}  // namespace idvr
