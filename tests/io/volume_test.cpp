// Volume and Grid basics: sizes, conversion on store, value range, grid comparison.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "idvr/error.hpp"
#include "idvr/volume.hpp"
#include "io_test_helpers.hpp"

namespace idvr {
namespace {

Grid gridOf(int x, int y, int z) {
  Grid grid;
  grid.dims = {x, y, z};
  return grid;
}

TEST(VoxelTypes, SizesAndNames) {
  EXPECT_EQ(voxelSize(VoxelType::UInt8), 1u);
  EXPECT_EQ(voxelSize(VoxelType::Int16), 2u);
  EXPECT_EQ(voxelSize(VoxelType::UInt16), 2u);
  EXPECT_EQ(voxelSize(VoxelType::Float32), 4u);
  EXPECT_STREQ(voxelTypeName(VoxelType::UInt8), "uint8");
  EXPECT_STREQ(voxelTypeName(VoxelType::Int16), "int16");
  EXPECT_STREQ(voxelTypeName(VoxelType::UInt16), "uint16");
  EXPECT_STREQ(voxelTypeName(VoxelType::Float32), "float32");
}

TEST(VolumeConstruction, ZeroFilledWithRawSize) {
  const Volume volume(gridOf(3, 4, 5), VoxelType::Int16);
  EXPECT_EQ(volume.byteCount(), 3u * 4u * 5u * 2u);
  EXPECT_EQ(volume.type(), VoxelType::Int16);
  for (std::size_t n = 0; n < volume.grid().voxelCount(); ++n) ASSERT_EQ(volume.valueAt(n), 0.0f);
  EXPECT_EQ(volume.index(2, 3, 4), 2u + 3u * (3u + 4u * 4u));
}

TEST(VolumeConstruction, RejectsEmptyAndNegativeDimensions) {
  EXPECT_THROW(Volume(gridOf(0, 4, 5), VoxelType::UInt8), InputError);
  EXPECT_THROW(Volume(gridOf(3, -1, 5), VoxelType::UInt8), InputError);
}

TEST(VolumeConstruction, RejectsSizesThatOverflow) {
  const int big = std::numeric_limits<int>::max();
  EXPECT_THROW(Volume(gridOf(big, big, big), VoxelType::Float32), InputError);
}

TEST(SetValue, RoundsHalfAwayFromZeroAndSaturatesIntegers) {
  Volume u8(gridOf(8, 1, 1), VoxelType::UInt8);
  const float in8[] = {2.5f, 2.49f, -0.4f, -3.0f, 254.5f, 300.0f, NAN, 0.5f};
  const float out8[] = {3.0f, 2.0f, 0.0f, 0.0f, 255.0f, 255.0f, 0.0f, 1.0f};
  for (int n = 0; n < 8; ++n) u8.setValueAt(n, in8[n]);
  for (int n = 0; n < 8; ++n) EXPECT_EQ(u8.valueAt(n), out8[n]) << "input " << in8[n];

  Volume s16(gridOf(6, 1, 1), VoxelType::Int16);
  const float in16[] = {-2.5f, -2.4f, 40000.0f, -40000.0f, 1.5f, -32768.4f};
  const float out16[] = {-3.0f, -2.0f, 32767.0f, -32768.0f, 2.0f, -32768.0f};
  for (int n = 0; n < 6; ++n) s16.setValueAt(n, in16[n]);
  for (int n = 0; n < 6; ++n) EXPECT_EQ(s16.valueAt(n), out16[n]) << "input " << in16[n];

  Volume u16(gridOf(4, 1, 1), VoxelType::UInt16);
  const float inU16[] = {65535.4f, 70000.0f, -1.0f, 1000.5f};
  const float outU16[] = {65535.0f, 65535.0f, 0.0f, 1001.0f};
  for (int n = 0; n < 4; ++n) u16.setValueAt(n, inU16[n]);
  for (int n = 0; n < 4; ++n) EXPECT_EQ(u16.valueAt(n), outU16[n]) << "input " << inU16[n];
}

TEST(SetValue, FloatStoresExactly) {
  Volume f(gridOf(3, 1, 1), VoxelType::Float32);
  f.setValueAt(0, 0.1f);
  f.setValueAt(1, -1e30f);
  f.setValueAt(2, INFINITY);
  EXPECT_EQ(f.valueAt(0), 0.1f);
  EXPECT_EQ(f.valueAt(1), -1e30f);
  EXPECT_TRUE(std::isinf(f.valueAt(2)));
}

TEST(ValueRange, IntegerAndFloatIgnoringNonFinite) {
  Volume s16(gridOf(2, 2, 1), VoxelType::Int16);
  s16.setValueAt(0, -1024);
  s16.setValueAt(3, 3071);
  EXPECT_EQ(s16.valueRange(), std::make_pair(-1024.0f, 3071.0f));

  Volume f(gridOf(4, 1, 1), VoxelType::Float32);
  f.setValueAt(0, NAN);
  f.setValueAt(1, 2.5f);
  f.setValueAt(2, -INFINITY);
  f.setValueAt(3, -0.75f);
  EXPECT_EQ(f.valueRange(), std::make_pair(-0.75f, 2.5f));

  Volume allNan(gridOf(2, 1, 1), VoxelType::Float32);
  allNan.setValueAt(0, NAN);
  allNan.setValueAt(1, NAN);
  EXPECT_EQ(allNan.valueRange(), std::make_pair(0.0f, 0.0f));
}

TEST(GridSameAs, ToleratesTinyDifferencesOnly) {
  const Grid a = iotest::placedGrid({10, 20, 30});
  Grid b = a;
  EXPECT_TRUE(a.sameAs(b));
  // 1e-5 of a voxel along x at the origin: still the same.
  b.indexToWorld[3] += 1e-5 * a.indexToWorld[0];
  EXPECT_TRUE(a.sameAs(b));
  // 1e-3 of a voxel: different.
  b = a;
  b.indexToWorld[3] += 1e-3 * a.indexToWorld[1];
  EXPECT_FALSE(a.sameAs(b));
  // A spacing change that moves the far corner by 29 * 1e-5 = 2.9e-4 voxels: different,
  // although the origin agrees.
  b = a;
  b.indexToWorld[2] *= 1.0 + 1e-5;
  EXPECT_FALSE(a.sameAs(b));
  b = a;
  b.dims = {10, 20, 31};
  EXPECT_FALSE(a.sameAs(b));
}

}  // namespace
}  // namespace idvr
