// The large tables' allocator (common/include/idvr/large_buffer.hpp): large blocks are whole,
// 2 MiB-aligned huge pages and hold what the vector put there; small ones are ordinary; the
// uninitialised variant keeps what its owner wrote when it grows.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "idvr/large_buffer.hpp"
#include "idvr/volume.hpp"

namespace idvr {
namespace {

constexpr std::size_t kHuge = std::size_t(2) << 20;

bool hugeAligned(const void* p) { return reinterpret_cast<std::uintptr_t>(p) % kHuge == 0; }

TEST(LargeBuffer, LargeVectorsAreHugePageAlignedAndFilled) {
  // An odd size, not a whole number of huge pages: the last page is rounded up, not cut.
  const std::size_t n = kHugePageMinBytes + 12345;
  LargeVector<std::uint8_t> flags(n, 7);
  EXPECT_TRUE(hugeAligned(flags.data()));
  EXPECT_TRUE(std::all_of(flags.begin(), flags.end(), [](std::uint8_t f) { return f == 7; }));
  flags.back() = 3;  // the last byte is writable
  EXPECT_EQ(flags.back(), 3);
  // Value-initialised when no value is given.
  LargeVector<std::uint32_t> zeros(n / 4 + 1);
  EXPECT_TRUE(hugeAligned(zeros.data()));
  EXPECT_TRUE(std::all_of(zeros.begin(), zeros.end(), [](std::uint32_t z) { return z == 0; }));
  // Growing past the threshold moves the contents to a huge-page block.
  LargeVector<std::uint16_t> grown(10, 5);
  grown.resize(kHugePageMinBytes, 9);
  EXPECT_TRUE(hugeAligned(grown.data()));
  EXPECT_EQ(grown[9], 5);
  EXPECT_EQ(grown[10], 9);
  EXPECT_EQ(grown.back(), 9);
}

TEST(LargeBuffer, UninitialisedVectorsKeepWhatWasWrittenWhenTheyGrow) {
  std::vector<std::uint32_t, UninitialisedLargeAllocator<std::uint32_t>> table(1000);
  for (std::size_t i = 0; i < table.size(); ++i) table[i] = std::uint32_t(i * 3);
  table.resize(kHugePageMinBytes / 4 + 1);
  EXPECT_TRUE(hugeAligned(table.data()));
  for (std::size_t i = 0; i < 1000; ++i) ASSERT_EQ(table[i], i * 3) << "entry " << i;
  table[table.size() - 1] = 42;
  EXPECT_EQ(table.back(), 42u);
}

TEST(LargeBuffer, AVolumesVoxelsSitOnHugePages) {
  Grid grid;
  grid.dims = {256, 256, 80};  // 5 MiB of voxels, over kHugePageMinBytes
  Volume volume(grid, VoxelType::UInt8);
  EXPECT_TRUE(hugeAligned(volume.data<std::uint8_t>()));
  EXPECT_EQ(volume.valueAt(grid.voxelCount() - 1), 0.0f);
}

}  // namespace
}  // namespace idvr
