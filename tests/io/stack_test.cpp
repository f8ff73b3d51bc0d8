// PNG/TIFF slice stacks (PNG through libpng, TIFF through OpenImageIO): natural order, patterns,
// orientation, bit depths and interlacing, errors, and the engine data set. Most slices are
// written with OpenImageIO, so the PNG reader is checked against another library's writer.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <png.h>

#include <cstdio>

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

// A greyscale (or palette) PNG written by libpng with the given bit depth, interlacing and a tRNS
// chunk; `samples` are the pixel values at that depth, row by row.
void writePng(const fs::path& path, int width, int height, int colourType, int bitDepth,
              bool interlaced, bool transparency, const std::vector<int>& samples) {
  std::FILE* file = std::fopen(path.c_str(), "wb");
  ASSERT_TRUE(file) << path;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  ASSERT_TRUE(png && info);
  if (setjmp(png_jmpbuf(png))) {
    std::fclose(file);
    FAIL() << "libpng could not write " << path;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), bitDepth, colourType,
               interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_color palette[2] = {{0, 0, 0}, {255, 128, 0}};
  if (colourType == PNG_COLOR_TYPE_PALETTE) png_set_PLTE(png, info, palette, 2);
  png_color_16 transparent{};
  if (transparency) png_set_tRNS(png, info, nullptr, 0, &transparent);
  png_write_info(png, info);
  // Pack the samples MSB first, as PNG stores them (16-bit: big-endian).
  const int bytesPerRow = (width * bitDepth + 7) / 8;
  std::vector<png_byte> bytes(std::size_t(bytesPerRow) * height, 0);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int v = samples[std::size_t(y) * width + x];
      png_byte* row = bytes.data() + std::size_t(y) * bytesPerRow;
      if (bitDepth == 16) {
        row[2 * x] = png_byte(v >> 8);
        row[2 * x + 1] = png_byte(v & 0xff);
      } else {
        const int bit = x * bitDepth;
        row[bit / 8] |= png_byte(v << (8 - bitDepth - bit % 8));
      }
    }
  std::vector<png_bytep> rows(static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y)
    rows[std::size_t(y)] = bytes.data() + std::size_t(y) * bytesPerRow;
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(file);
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

// 16-bit PNG stores big-endian; the volume holds host-order values (a swap left out shows as
// 0x0102 <-> 0x0201), and an interlaced (Adam7) slice reads as a plain one.
TEST_F(Stack, SixteenBitInterlacedSlicesKeepTheirValues) {
  const std::vector<int> values{0x0102, 0xfe01, 7, 65535, 0, 258, 4096, 1, 2, 3, 40000, 5};
  writePng(folder_ / "p0.png", 4, 3, PNG_COLOR_TYPE_GRAY, 16, false, false, values);
  writePng(folder_ / "p1.png", 4, 3, PNG_COLOR_TYPE_GRAY, 16, true, false, values);
  const Volume volume = readVolume(folder_);
  ASSERT_EQ(volume.type(), VoxelType::UInt16);
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 4; ++x)
        EXPECT_EQ(volume.value(x, y, z), float(values[std::size_t(y) * 4 + x]))
            << "x " << x << " y " << y << " z " << z;
}

// Depths below 8 bits are scaled to 0..255 (4-bit 15 -> 255, 5 -> 85; 1-bit 1 -> 255), as
// OpenImageIO's PNG reader (and libpng's expansion) does.
TEST_F(Stack, LowBitDepthSlicesAreScaledToEightBits) {
  writePng(folder_ / "q0.png", 5, 2, PNG_COLOR_TYPE_GRAY, 4, false, false,
           {0, 5, 15, 1, 10, 15, 15, 0, 3, 8});
  writePng(folder_ / "q1.png", 5, 2, PNG_COLOR_TYPE_GRAY, 4, true, false,
           {0, 5, 15, 1, 10, 15, 15, 0, 3, 8});
  const Volume volume = readVolume(folder_);
  ASSERT_EQ(volume.type(), VoxelType::UInt8);
  const int expected[10] = {0, 85, 255, 17, 170, 255, 255, 0, 51, 136};
  for (int z = 0; z < 2; ++z)
    for (int n = 0; n < 10; ++n)
      EXPECT_EQ(volume.value(n % 5, n / 5, z), float(expected[n])) << "pixel " << n << " z " << z;
  fs::create_directory(folder_ / "bits");
  writePng(folder_ / "bits" / "b.png", 3, 1, PNG_COLOR_TYPE_GRAY, 1, false, false, {1, 0, 1});
  const Volume bits = readVolume(folder_ / "bits");
  EXPECT_EQ(bits.value(0, 0, 0), 255.0f);
  EXPECT_EQ(bits.value(1, 0, 0), 0.0f);
}

// Palettes count as RGB and a tRNS chunk as alpha, as OpenImageIO counts them: neither is a
// greyscale slice.
TEST_F(Stack, PaletteAndTransparentSlicesAreRejected) {
  writePng(folder_ / "pal.png", 2, 2, PNG_COLOR_TYPE_PALETTE, 8, false, false, {0, 1, 1, 0});
  EXPECT_NE(errorOf(folder_).find("slice 1 has 3 channels"), std::string::npos);
  fs::remove(folder_ / "pal.png");
  writePng(folder_ / "t.png", 2, 2, PNG_COLOR_TYPE_GRAY, 8, false, true, {0, 1, 1, 0});
  EXPECT_NE(errorOf(folder_).find("slice 1 has 2 channels"), std::string::npos);
}

// A PNG cut inside its image data: an InputError naming the slice, never a crash or a volume.
TEST_F(Stack, TruncatedPngNamesTheSlice) {
  std::vector<int> values(64 * 64);
  for (std::size_t n = 0; n < values.size(); ++n) values[n] = int((n * 7919) % 251);
  writePng(folder_ / "s1.png", 64, 64, PNG_COLOR_TYPE_GRAY, 8, false, false, values);
  writePng(folder_ / "s2.png", 64, 64, PNG_COLOR_TYPE_GRAY, 8, false, false, values);
  const auto size = fs::file_size(folder_ / "s2.png");
  fs::resize_file(folder_ / "s2.png", size / 2);
  const std::string message = errorOf(folder_);
  EXPECT_NE(message.find("s2.png"), std::string::npos) << message;
  EXPECT_NE(message.find("cannot read the pixels"), std::string::npos) << message;
}

// A ".png" whose content is another format goes to OpenImageIO, which reads it by content.
TEST_F(Stack, NonPngContentUnderPngNameIsReadByContent) {
  writeMarkedSlice(folder_ / "real.tif", 7);
  fs::rename(folder_ / "real.tif", folder_ / "s1.png");
  const Volume volume = readVolume(folder_);
  EXPECT_EQ(volume.value(0, 0, 0), 7.0f);
  EXPECT_EQ(volume.value(3, 0, 0), 200.0f);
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
  // libpng's pixels are OpenImageIO's (slice0128.png is z = 127).
  {
    const fs::path slice = folder / "slice0128.png";
    auto in = OIIO::ImageInput::open(slice.string());
    ASSERT_TRUE(in) << OIIO::geterror();
    std::vector<std::uint8_t> pixels(sliceSize);
    ASSERT_TRUE(in->read_image(0, 0, 0, 1, OIIO::TypeDesc::UINT8, pixels.data())) << in->geterror();
    EXPECT_EQ(std::memcmp(pixels.data(), voxels + 127 * sliceSize, sliceSize), 0);
  }
  // The same stack through its printf pattern.
  const Volume byPattern = readVolume(folder / "slice%04d.png");
  ASSERT_EQ(byPattern.byteCount(), volume.byteCount());
  EXPECT_EQ(std::memcmp(byPattern.data<std::uint8_t>(), voxels, volume.byteCount()), 0);
}

}  // namespace
}  // namespace idvr
