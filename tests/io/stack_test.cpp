// PNG/TIFF slice stacks through OpenImageIO: natural order, patterns, orientation, errors, and
// the engine data set.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <cstring>
#include <vector>

#include "idvr/error.hpp"
#include "idvr/volume_io.hpp"
#include "io_test_helpers.hpp"

namespace idvr {
namespace {

namespace fs = std::filesystem;

template <typename T>
void writeSlice(const fs::path& path, int width, int height, int channels,
                const std::vector<T>& pixels) {
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out) << OIIO::geterror();
  const OIIO::TypeDesc type = sizeof(T) == 1 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::UINT16;
  const OIIO::ImageSpec spec(width, height, channels, type);
  ASSERT_TRUE(out->open(path.string(), spec)) << out->geterror();
  ASSERT_TRUE(out->write_image(type, pixels.data())) << out->geterror();
  out->close();
}

// Slice with every pixel `fill`, except pixel (column 3, row 0) = 200 and (column 0, row 2) = 100,
// which pin down which image row is y = 0.
void writeMarkedSlice(const fs::path& path, std::uint8_t fill, int width = 5, int height = 4) {
  ASSERT_TRUE(width >= 4 && height >= 3) << "too small for the marks";
  std::vector<std::uint8_t> pixels(std::size_t(width) * height, fill);
  pixels[3] = 200;
  pixels[2 * width + 0] = 100;
  writeSlice(path, width, height, 1, pixels);
}

class Stack : public iotest::TempFolderTest {
 protected:
  std::string errorOf(const fs::path& path, const VolumeReadOptions& options = {}) {
    try {
      readVolume(path, options);
    } catch (const InputError& e) {
      return e.what();
    }
    ADD_FAILURE() << "no InputError for " << path;
    return "";
  }
};

TEST_F(Stack, FolderInNaturalOrderWithRowZeroAsYZero) {
  // Created out of order; "s10" must come after "s2" (plain string order would put it first).
  writeMarkedSlice(folder_ / "s10.png", 30);
  writeMarkedSlice(folder_ / "s1.png", 10);
  writeMarkedSlice(folder_ / "s2.png", 20);
  iotest::writeText(folder_ / "notes.txt", "ignored");
  const Volume volume = readVolume(folder_);
  ASSERT_EQ(volume.dims(), (std::array<int, 3>{5, 4, 3}));
  EXPECT_EQ(volume.type(), VoxelType::UInt8);
  for (int z = 0; z < 3; ++z) {
    EXPECT_EQ(volume.value(1, 1, z), 10.0f * (z + 1)) << "z " << z;
    EXPECT_EQ(volume.value(3, 0, z), 200.0f);
    EXPECT_EQ(volume.value(0, 2, z), 100.0f);
  }
  iotest::expectMatricesNear(volume.grid().indexToWorld, glm::dmat4(1.0), 0.0);
  EXPECT_NE(describeVolume(folder_, volume).find("format: image stack (folder)"),
            std::string::npos);
}

TEST_F(Stack, PatternStartsAtTheFirstNumberAndStopsAtAGap) {
  writeMarkedSlice(folder_ / "img005.png", 5);
  writeMarkedSlice(folder_ / "img006.png", 6);
  writeMarkedSlice(folder_ / "img007.png", 7);
  writeMarkedSlice(folder_ / "img009.png", 9);  // after the gap at 8: not part of the stack
  writeMarkedSlice(folder_ / "img4.png", 4);    // not what %03d produces
  const Volume volume = readVolume(folder_ / "img%03d.png");
  ASSERT_EQ(volume.dims(), (std::array<int, 3>{5, 4, 3}));
  for (int z = 0; z < 3; ++z) EXPECT_EQ(volume.value(4, 3, z), float(5 + z));
}

TEST_F(Stack, SixteenBitSlicesAreUInt16) {
  std::vector<std::uint16_t> pixels(6, 1000);
  pixels[5] = 60000;
  writeSlice(folder_ / "a0.png", 3, 2, 1, pixels);
  writeSlice(folder_ / "a1.png", 3, 2, 1, pixels);
  const Volume volume = readVolume(folder_);
  EXPECT_EQ(volume.type(), VoxelType::UInt16);
  EXPECT_EQ(volume.value(2, 1, 1), 60000.0f);
  EXPECT_EQ(volume.value(0, 0, 0), 1000.0f);
}

TEST_F(Stack, TiffSlices) {
  writeMarkedSlice(folder_ / "t0.tif", 1);
  writeMarkedSlice(folder_ / "t1.tiff", 2);
  const Volume volume = readVolume(folder_);
  ASSERT_EQ(volume.dims(), (std::array<int, 3>{5, 4, 2}));
  EXPECT_EQ(volume.value(0, 0, 1), 2.0f);
  EXPECT_EQ(volume.value(3, 0, 0), 200.0f);
}

TEST_F(Stack, MismatchedSliceSizeNamesTheSlice) {
  writeMarkedSlice(folder_ / "s1.png", 1);
  writeMarkedSlice(folder_ / "s2.png", 1);
  writeMarkedSlice(folder_ / "s3.png", 1, 5, 5);
  const std::string message = errorOf(folder_);
  EXPECT_NE(message.find("s3.png"), std::string::npos) << message;
  EXPECT_NE(message.find("slice 3 is 5 x 5 but slice 1 is 5 x 4"), std::string::npos) << message;
}

TEST_F(Stack, ColourSlicesAreRejected) {
  writeSlice(folder_ / "c1.png", 2, 2, 3, std::vector<std::uint8_t>(12, 9));
  const std::string message = errorOf(folder_);
  EXPECT_NE(message.find("slice 1 has 3 channels"), std::string::npos) << message;
}

TEST_F(Stack, ColourSliceAfterGreyOnesIsRejected) {
  writeMarkedSlice(folder_ / "s1.png", 1);
  writeSlice(folder_ / "s2.png", 5, 4, 3, std::vector<std::uint8_t>(60, 9));
  const std::string message = errorOf(folder_);
  EXPECT_NE(message.find("slice 2 has 3 channels"), std::string::npos) << message;
}

TEST_F(Stack, PatternErrors) {
  writeMarkedSlice(folder_ / "s1.png", 1);
  EXPECT_NE(errorOf(folder_ / "s%s.png").find("exactly one %d"), std::string::npos);
  EXPECT_NE(errorOf(folder_ / "q%d.png").find("matches the pattern"), std::string::npos);
  EXPECT_NE(errorOf(folder_ / "absent" / "s%d.png").find("no such folder"), std::string::npos);
}

TEST_F(Stack, CorruptSliceIsAnInputError) {
  writeMarkedSlice(folder_ / "s1.png", 1);
  iotest::writeText(folder_ / "s2.png", "not a png");
  const std::string message = errorOf(folder_);
  EXPECT_NE(message.find("s2.png"), std::string::npos) << message;
}

TEST_F(Stack, BudgetCoversTheWholeStack) {
  for (char name[] = "s0.png"; name[1] < '4'; ++name[1]) writeMarkedSlice(folder_ / name, 1);
  VolumeReadOptions options;
  options.memoryBudgetBytes = 5 * 4 * 4 - 1;
  EXPECT_NE(errorOf(folder_, options).find("memory budget"), std::string::npos);
  options.memoryBudgetBytes = 5 * 4 * 4;
  EXPECT_EQ(readVolume(folder_, options).dims()[2], 4);
}

TEST(StackData, EngineIs256CubedWithEmptyEndSlices) {
  const auto folder = iotest::dataDir() / "engine";
  IDVR_REQUIRE_PATH(folder);
  const Volume volume = readVolume(folder);
  ASSERT_EQ(volume.dims(), (std::array<int, 3>{256, 256, 256}));
  ASSERT_EQ(volume.type(), VoxelType::UInt8);
  const std::uint8_t* voxels = volume.data<std::uint8_t>();
  const std::size_t sliceSize = 256 * 256;
  for (int z = 0; z < 256; ++z) {
    std::size_t nonZero = 0;
    for (std::size_t n = 0; n < sliceSize; ++n) nonZero += voxels[z * sliceSize + n] != 0;
    // z = 73..180 (0-based; files slice0074..slice0181) hold the engine, the others are empty:
    // the empty files are the 141-byte PNGs, which confirms the ordering independently.
    if (z >= 73 && z <= 180) {
      EXPECT_GT(nonZero, 0u) << "z " << z;
    } else {
      EXPECT_EQ(nonZero, 0u) << "z " << z;
    }
  }
  // The same stack through its printf pattern.
  const Volume byPattern = readVolume(folder / "slice%04d.png");
  ASSERT_EQ(byPattern.byteCount(), volume.byteCount());
  EXPECT_EQ(std::memcmp(byPattern.data<std::uint8_t>(), voxels, volume.byteCount()), 0);
}

}  // namespace
}  // namespace idvr
