// Every class of bad input is an InputError that names the file, and none of them allocates what
// a lying header claims. Also the conversions of foreign voxel types and the raw reader.
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstring>

#include "idvr/error.hpp"
#include "idvr/volume_io.hpp"
#include "io_test_helpers.hpp"

namespace idvr {
namespace {

namespace fs = std::filesystem;
using iotest::contains;
using iotest::writeBytes;
using iotest::writeText;

class ReadErrors : public iotest::TempFolderTest {
 protected:
  // Runs readVolume, expects an InputError naming `file`, returns its message.
  std::string errorOf(const fs::path& path, const VolumeReadOptions& options = {}) {
    return iotest::readErrorOf(path, options);
  }
  // A detached NRRD header over `dataFile` (written separately).
  fs::path nhdr(const std::string& name, const std::string& type, const std::string& sizes,
                int dimension, const std::string& dataFile) {
    const auto path = folder_ / name;
    writeText(path, "NRRD0004\ntype: " + type + "\ndimension: " + std::to_string(dimension) +
                        "\nsizes: " + sizes +
                        "\nencoding: raw\nendian: little\ndata file: " + dataFile + "\n");
    return path;
  }
};

TEST_F(ReadErrors, MissingFileSaysNoSuchFile) {
  const std::string message = errorOf(folder_ / "absent.nii.gz");
  EXPECT_TRUE(contains(message, "no such file")) << message;
}

TEST_F(ReadErrors, UnknownFormatListsTheSupportedOnes) {
  writeText(folder_ / "notes.xyz", "this is not a volume at all\n");
  const std::string message = errorOf(folder_ / "notes.xyz");
  EXPECT_TRUE(contains(message, "supported: NIfTI")) << message;
}

TEST_F(ReadErrors, CorruptNiftiIsAnInputError) {
  writeBytes(folder_ / "broken.nii", 400, 'x');
  const std::string message = errorOf(folder_ / "broken.nii");
  EXPECT_TRUE(contains(message, "not a valid .nii file")) << message;
}

TEST_F(ReadErrors, FolderWithoutSlicesOrDicom) {
  writeText(folder_ / "readme.txt", "nothing here\n");
  const std::string message = errorOf(folder_);
  EXPECT_TRUE(contains(message, "neither PNG/TIFF slices nor a DICOM series")) << message;
}

TEST_F(ReadErrors, RawWithoutLayout) {
  writeBytes(folder_ / "v.raw", 8);
  const std::string message = errorOf(folder_ / "v.raw");
  EXPECT_TRUE(contains(message, "raw layout")) << message;
}

TEST_F(ReadErrors, TruncatedAndOverlongRaw) {
  VolumeReadOptions options;
  options.raw = RawLayout{{10, 10, 10}, VoxelType::Int16, {1, 1, 1}, false, 16};
  writeBytes(folder_ / "short.raw", 2015);
  std::string message = errorOf(folder_ / "short.raw", options);
  EXPECT_TRUE(contains(message, "truncated: expected 2016 bytes")) << message;
  EXPECT_TRUE(contains(message, "found 2015")) << message;
  writeBytes(folder_ / "long.raw", 2017);
  message = errorOf(folder_ / "long.raw", options);
  EXPECT_TRUE(contains(message, "needs exactly 2016 bytes, the file has 2017")) << message;
  EXPECT_TRUE(contains(message, "the dimensions or the voxel type are wrong")) << message;
}

TEST_F(ReadErrors, RawLayoutWithZeroDimension) {
  VolumeReadOptions options;
  options.raw = RawLayout{{10, 0, 10}, VoxelType::UInt8, {1, 1, 1}, false, 0};
  writeBytes(folder_ / "v.raw", 0);
  EXPECT_TRUE(contains(errorOf(folder_ / "v.raw", options), "dimensions"));
}

TEST_F(ReadErrors, RawBigEndianWithHeaderBytes) {
  // Two int16 voxels, big-endian, after a 3-byte header: 0x0102 = 258 and 0xFFFE = -2.
  const unsigned char bytes[] = {9, 9, 9, 0x01, 0x02, 0xFF, 0xFE};
  {
    std::ofstream out(folder_ / "be.raw", std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes), sizeof bytes);
  }
  VolumeReadOptions options;
  options.raw = RawLayout{{2, 1, 1}, VoxelType::Int16, {0.5, 2, 3}, true, 3};
  const Volume volume = readVolume(folder_ / "be.raw", options);
  EXPECT_EQ(volume.valueAt(0), 258.0f);
  EXPECT_EQ(volume.valueAt(1), -2.0f);
  EXPECT_EQ(volume.grid().indexToWorld[1][1], 2.0);
  EXPECT_EQ(volume.grid().spacing, glm::dvec3(0.5, 2, 3));
}

TEST_F(ReadErrors, HeaderClaimingAMillionVoxelsPerSideFailsFast) {
  writeBytes(folder_ / "tiny.raw", 64);
  const auto path = nhdr("huge.nhdr", "float", "1000000 1000000 1000000", 3, "tiny.raw");
  const auto start = std::chrono::steady_clock::now();
  const std::string message = errorOf(path);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(contains(message, "1000000 x 1000000 x 1000000")) << message;
  EXPECT_TRUE(contains(message, "limit is 16384 per axis")) << message;
  EXPECT_LT(seconds, 2.0);
}

TEST_F(ReadErrors, HeaderOverTheMemoryBudgetFailsBeforeAllocating) {
  // 10000^3 float32 is 4 TB: an attempt to allocate it would be bad_alloc, not this message.
  writeBytes(folder_ / "tiny.raw", 64);
  const auto path = nhdr("big.nhdr", "float", "10000 10000 10000", 3, "tiny.raw");
  std::string message = errorOf(path);
  EXPECT_TRUE(contains(message, "4000000000000 bytes")) << message;
  EXPECT_TRUE(contains(message, "memory budget")) << message;

  // The budget is the caller's: a 4x4x4 uint8 file under a 63-byte budget is refused too.
  const auto small = nhdr("small.nhdr", "uchar", "4 4 4", 3, "tiny.raw");
  VolumeReadOptions options;
  options.memoryBudgetBytes = 63;
  message = errorOf(small, options);
  EXPECT_TRUE(contains(message, "memory budget is 63 bytes")) << message;
  options.memoryBudgetBytes = 64;
  EXPECT_EQ(readVolume(small, options).dims(), (std::array<int, 3>{4, 4, 4}));
}

TEST_F(ReadErrors, MaxDimensionIsTheCallers) {
  writeBytes(folder_ / "tiny.raw", 64);
  const auto path = nhdr("v.nhdr", "uchar", "16 2 2", 3, "tiny.raw");
  VolumeReadOptions options;
  options.maxDimension = 15;
  EXPECT_TRUE(contains(errorOf(path, options), "limit is 15 per axis"));
  options.maxDimension = 16;
  EXPECT_EQ(readVolume(path, options).dims()[0], 16);
}

TEST_F(ReadErrors, DetachedHeaderWithMissingDataFile) {
  const auto path = nhdr("v.nhdr", "uchar", "4 4 4", 3, "gone.raw");
  const std::string message = errorOf(path);
  EXPECT_TRUE(contains(message, "v.nhdr: data file: 'gone.raw' does not exist")) << message;
}

TEST_F(ReadErrors, DetachedHeaderWithShortDataFile) {
  writeBytes(folder_ / "short.raw", 10);
  const auto path = nhdr("v.nhdr", "uchar", "4 4 4", 3, "short.raw");
  const std::string message = errorOf(path);
  EXPECT_TRUE(contains(message,
                       "size: data file 'short.raw' is too short: the header needs 64 "
                       "bytes (64 values of 1 byte), the file has 10 bytes"))
      << message;
}

TEST_F(ReadErrors, Int32AndMultiComponentAreRejectedByName) {
  writeBytes(folder_ / "d.raw", 4 * 8 * 3);
  std::string message = errorOf(nhdr("int.nhdr", "int", "2 2 2", 3, "d.raw"));
  EXPECT_TRUE(contains(message, "voxel type int")) << message;
  EXPECT_TRUE(contains(message, "not supported")) << message;

  writeText(folder_ / "rgb.mhd",
            "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
            "ElementNumberOfChannels = 3\nElementDataFile = d.raw\n");
  message = errorOf(folder_ / "rgb.mhd");
  EXPECT_TRUE(contains(message, "3 components")) << message;
}

TEST_F(ReadErrors, FourDimensionalImagesAreRejectedUnlessTheExtraAxisIsOne) {
  writeBytes(folder_ / "d.raw", 16, 7);
  const std::string message = errorOf(nhdr("t2.nhdr", "uchar", "2 2 2 2", 4, "d.raw"));
  EXPECT_TRUE(contains(message, "only 3-D volumes")) << message;
  writeBytes(folder_ / "d8.raw", 8, 7);
  const Volume volume = readVolume(nhdr("t1.nhdr", "uchar", "2 2 2 1", 4, "d8.raw"));
  EXPECT_EQ(volume.dims(), (std::array<int, 3>{2, 2, 2}));
  EXPECT_EQ(volume.valueAt(7), 7.0f);
}

TEST_F(ReadErrors, TwoDimensionalImageBecomesOneSlice) {
  const unsigned char pixels[] = {1, 2, 3, 4, 5, 6};
  {
    std::ofstream out(folder_ / "d.raw", std::ios::binary);
    out.write(reinterpret_cast<const char*>(pixels), sizeof pixels);
  }
  const Volume volume = readVolume(nhdr("flat.nhdr", "uchar", "3 2", 2, "d.raw"));
  EXPECT_EQ(volume.dims(), (std::array<int, 3>{3, 2, 1}));
  EXPECT_EQ(volume.value(2, 1, 0), 6.0f);
  EXPECT_EQ(volume.grid().indexToWorld[2][2], 1.0);
}

TEST_F(ReadErrors, Int8WidensAndFloat64Narrows) {
  const signed char small[] = {-128, -1, 0, 127};
  {
    std::ofstream out(folder_ / "i8.raw", std::ios::binary);
    out.write(reinterpret_cast<const char*>(small), sizeof small);
  }
  const Volume widened = readVolume(nhdr("i8.nhdr", "signed char", "4 1 1", 3, "i8.raw"));
  EXPECT_EQ(widened.type(), VoxelType::Int16);
  EXPECT_EQ(widened.valueAt(0), -128.0f);
  EXPECT_EQ(widened.valueAt(1), -1.0f);
  EXPECT_EQ(widened.valueAt(3), 127.0f);

  const double wide[] = {0.1, -2.5e10, 1.0 / 3.0};
  {
    std::ofstream out(folder_ / "f64.raw", std::ios::binary);
    out.write(reinterpret_cast<const char*>(wide), sizeof wide);
  }
  const Volume narrowed = readVolume(nhdr("f64.nhdr", "double", "3 1 1", 3, "f64.raw"));
  EXPECT_EQ(narrowed.type(), VoxelType::Float32);
  EXPECT_EQ(narrowed.valueAt(0), 0.1f);
  EXPECT_EQ(narrowed.valueAt(1), -2.5e10f);
  EXPECT_EQ(narrowed.valueAt(2), float(1.0 / 3.0));
}

class NonFinite : public iotest::TempFolderTest {
 protected:
  fs::path writeWithNonFinite() {
    Grid grid;
    grid.dims = {4, 3, 2};  // x and y differ, so (i, j, k) cannot come out of the wrong divisor
    Volume volume(grid, VoxelType::Float32);
    for (std::size_t n = 0; n < grid.voxelCount(); ++n) volume.setValueAt(n, float(n) - 4.0f);
    volume.setValueAt(volume.index(1, 2, 0), NAN);
    volume.setValueAt(volume.index(0, 0, 1), INFINITY);
    volume.setValueAt(volume.index(2, 2, 1), -INFINITY);
    const auto path = folder_ / "nan.nrrd";
    writeVolume(path, volume);
    return path;
  }
};

TEST_F(NonFinite, RejectNamesCountAndFirstVoxel) {
  const auto path = writeWithNonFinite();
  try {
    readVolume(path);
    FAIL() << "expected NonFiniteVoxelsError";
  } catch (const NonFiniteVoxelsError& e) {
    const std::string message = e.what();
    EXPECT_EQ(e.file(), path.string());
    EXPECT_EQ(e.field(), "voxels");
    EXPECT_NE(message.find("3 non-finite voxels"), std::string::npos) << message;
    EXPECT_NE(message.find("(i,j,k) = (1, 2, 0)"), std::string::npos) << message;
    // What the scene loader and `idvr resample` put before their own spelling of the policy.
    EXPECT_EQ(e.count(), 3u);
    EXPECT_EQ(e.first(), (std::array<std::size_t, 3>{1, 2, 0}));
    EXPECT_EQ(e.describe(), "3 non-finite voxels (NaN or Inf), the first at (i,j,k) = (1, 2, 0)");
  }
}

TEST_F(NonFinite, ReplaceSubstitutesNanAndClampsInfinities) {
  const auto path = writeWithNonFinite();
  VolumeReadOptions options;
  options.nonFinite = NonFinitePolicy::Replace;
  options.replaceWith = -100.0f;
  const Volume volume = readVolume(path, options);
  EXPECT_EQ(volume.value(1, 2, 0), -100.0f);
  // Finite values run from -4 (voxel 0) to 19 (voxel 23).
  EXPECT_EQ(volume.value(0, 0, 1), 19.0f);
  EXPECT_EQ(volume.value(2, 2, 1), -4.0f);
  EXPECT_EQ(volume.value(1, 1, 1), 13.0f);
  for (std::size_t n = 0; n < volume.grid().voxelCount(); ++n) {
    ASSERT_TRUE(std::isfinite(volume.valueAt(n))) << n;
  }
}

}  // namespace
}  // namespace idvr
