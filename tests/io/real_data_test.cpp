// The real volumes of shared/data and Debian's mricron templates: dimensions, voxel types,
// spacing, value ranges, and which label volumes share a grid with their images.
#include <gtest/gtest.h>

#include <cstring>
#include <map>

#include "idvr/volume_io.hpp"
#include "io_test_helpers.hpp"

namespace idvr {
namespace {

namespace fs = std::filesystem;
using Dims = std::array<int, 3>;

std::map<int, std::size_t> labelCounts(const Volume& labels) {
  std::map<int, std::size_t> counts;
  for (std::size_t n = 0; n < labels.grid().voxelCount(); ++n) ++counts[int(labels.valueAt(n))];
  return counts;
}

TEST(RealData, BratsImageAndSegmentationShareAGrid) {
  const fs::path t1cPath = iotest::dataDir() / "brats" / "t1c.nii.gz";
  const fs::path segPath = iotest::dataDir() / "brats" / "segmentation.nii.gz";
  IDVR_REQUIRE_PATH(t1cPath);
  const Volume t1c = readVolume(t1cPath);
  EXPECT_EQ(t1c.dims(), (Dims{240, 240, 155}));
  EXPECT_EQ(t1c.type(), VoxelType::Float32);
  for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(t1c.grid().spacing[axis], 1.0, 1e-4);
  const auto [lo, hi] = t1c.valueRange();
  EXPECT_LT(lo, hi);

  const Volume seg = readVolume(segPath);
  EXPECT_EQ(seg.type(), VoxelType::UInt8);
  EXPECT_TRUE(seg.grid().sameAs(t1c.grid()));
  const auto counts = labelCounts(seg);
  for (const auto& [label, count] : counts) EXPECT_LE(label, 3) << count << " voxels";
  // README: necrotic core about 14k voxels, edema 109k, enhancing tumour 22k.
  EXPECT_NEAR(double(counts.at(1)), 14000.0, 1000.0);
  EXPECT_NEAR(double(counts.at(2)), 109000.0, 1000.0);
  EXPECT_NEAR(double(counts.at(3)), 22000.0, 1000.0);
}

TEST(RealData, AbdomenCtAndSegmentationShareAGrid) {
  const fs::path ctPath = iotest::dataDir() / "abdomen-ct" / "ct.nii.gz";
  IDVR_REQUIRE_PATH(ctPath);
  const Volume ct = readVolume(ctPath);
  EXPECT_EQ(ct.dims(), (Dims{122, 101, 30}));
  EXPECT_EQ(ct.type(), VoxelType::Int16);
  for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(ct.grid().spacing[axis], 3.0, 0.05);
  const auto [lo, hi] = ct.valueRange();
  EXPECT_LE(lo, -900.0f);  // air in Hounsfield units
  EXPECT_GE(hi, 300.0f);   // bone

  const Volume seg = readVolume(iotest::dataDir() / "abdomen-ct" / "segmentation.nii.gz");
  EXPECT_EQ(seg.type(), VoxelType::UInt8);
  EXPECT_TRUE(seg.grid().sameAs(ct.grid()));
  const auto counts = labelCounts(seg);
  EXPECT_GT(counts.count(5), 0u) << "liver";
  EXPECT_GT(counts.count(1), 0u) << "spleen";
}

TEST(RealData, CtHead) {
  const fs::path path = iotest::dataDir() / "ct-head" / "ct_head.nii.gz";
  IDVR_REQUIRE_PATH(path);
  const Volume ct = readVolume(path);
  EXPECT_EQ(ct.dims(), (Dims{256, 256, 108}));
  EXPECT_EQ(ct.type(), VoxelType::Int16);
  EXPECT_NEAR(ct.grid().spacing.x, 0.957, 0.001);
  EXPECT_NEAR(ct.grid().spacing.y, 0.957, 0.001);
  EXPECT_NEAR(ct.grid().spacing.z, 1.5, 0.001);
  EXPECT_GE(ct.valueRange().second, 226.0f);  // bone is present
}

TEST(RealData, IsabelDetachedNrrd) {
  const fs::path path = iotest::dataDir() / "isabel" / "pressure.nhdr";
  IDVR_REQUIRE_PATH(path);
  const Volume pressure = readVolume(path);
  EXPECT_EQ(pressure.dims(), (Dims{100, 100, 100}));
  EXPECT_EQ(pressure.type(), VoxelType::Float32);
  const auto [lo, hi] = pressure.valueRange();
  EXPECT_NEAR(lo, -4655.0f, 1.0f);
  EXPECT_NEAR(hi, 465.0f, 1.0f);
  iotest::expectMatricesNear(pressure.grid().indexToWorld, glm::dmat4(1.0), 0.0);
  // The eye: the low-pressure column near (50, 40) is far below the block's far corner at z = 0.
  EXPECT_LT(pressure.value(50, 40, 0), pressure.value(99, 99, 0) - 1000.0f);

  // The same bytes through the raw reader.
  VolumeReadOptions options;
  options.raw = RawLayout{{100, 100, 100}, VoxelType::Float32, {1, 1, 1}, false, 0};
  const Volume raw = readVolume(iotest::dataDir() / "isabel" / "pressure.raw", options);
  ASSERT_EQ(raw.byteCount(), pressure.byteCount());
  EXPECT_EQ(std::memcmp(raw.data<float>(), pressure.data<float>(), raw.byteCount()), 0);
}

TEST(RealData, MricronColinAndAalShareAGrid) {
  const fs::path ch2Path = "/usr/share/mricron/templates/ch2.nii.gz";
  const fs::path aalPath = "/usr/share/mricron/templates/aal.nii.gz";
  IDVR_REQUIRE_PATH(ch2Path);
  IDVR_REQUIRE_PATH(aalPath);
  const Volume ch2 = readVolume(ch2Path);
  EXPECT_EQ(ch2.dims(), (Dims{181, 217, 181}));
  EXPECT_EQ(ch2.type(), VoxelType::UInt8);
  for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(ch2.grid().spacing[axis], 1.0, 1e-4);
  const Volume aal = readVolume(aalPath);
  EXPECT_TRUE(aal.grid().sameAs(ch2.grid()));
  const auto counts = labelCounts(aal);
  EXPECT_GT(counts.count(37), 0u) << "left hippocampus";
  EXPECT_GT(counts.count(78), 0u) << "right thalamus";
  EXPECT_EQ(aal.type(), VoxelType::UInt8);
  EXPECT_EQ(counts.rbegin()->first, 116);  // 116 regions
  // MNI's corner voxel is at RAS (-90, -126, -72) give or take the template's half-voxel
  // convention; ITK reports LPS, so x and y change sign.
  const glm::dvec4 corner = ch2.grid().indexToWorld * glm::dvec4(0, 0, 0, 1);
  EXPECT_NEAR(corner.x, 90.0, 1.0);
  EXPECT_NEAR(corner.y, 126.0, 1.5);
  EXPECT_NEAR(corner.z, -72.0, 1.5);
}

}  // namespace
}  // namespace idvr
