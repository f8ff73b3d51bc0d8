// Detached NRRD headers whose data files are missing, short or not what the encoding says fail
// with an InputError naming the header and the field before any voxel is read. Failures only
// teem's read can find (damaged compressed data, a short attached payload) are InputErrors too,
// from readNrrdVoxels; ITK 5.2's own read leaked on them, which the ASan stage and the nhdr fuzz
// target catch. Every form of "data file" that idvr checks also reads correctly when whole.
#include <gtest/gtest.h>

#include <itkImage.h>
#include <itkImageFileWriter.h>
#include <itkNrrdImageIO.h>

#include "idvr/error.hpp"
#include "idvr/volume_io.hpp"
#include "io_test_helpers.hpp"

namespace idvr {
namespace {

namespace fs = std::filesystem;
using iotest::writeText;

class NrrdDataFile : public iotest::TempFolderTest {
 protected:
  // A 4 x 2 x 2 uchar header (16 values) with the given extra fields, over `dataFile`.
  fs::path header(const std::string& dataFile, const std::string& extraFields = "",
                  const std::string& name = "v.nhdr") {
    const fs::path path = folder_ / name;
    writeText(path,
              "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 2 2\n" + extraFields +
                  (extraFields.find("encoding") == std::string::npos ? "encoding: raw\n" : "") +
                  "data file: " + dataFile + "\n");
    return path;
  }
  // The ramp 0, 3, 6, ... of `count` bytes after `prefix`.
  void writeRamp(const fs::path& path, std::size_t count, const std::string& prefix = "",
                 int start = 0) {
    std::string bytes = prefix;
    for (std::size_t n = 0; n < count; ++n) bytes += char(3 * (start + int(n)));
    writeText(path, bytes);
  }
  static void expectRamp(const Volume& volume) {
    ASSERT_EQ(volume.dims(), (std::array<int, 3>{4, 2, 2}));
    for (int n = 0; n < 16; ++n) EXPECT_EQ(volume.valueAt(n), float(3 * n)) << "voxel " << n;
  }
  // The InputError of reading `path`; fails the test if there is none or it is another error.
  static InputError errorOf(const fs::path& path) {
    try {
      readVolume(path);
    } catch (const InputError& e) {
      return e;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not an InputError: " << e.what();
      return InputError("", "", "");
    }
    ADD_FAILURE() << "no error for " << path;
    return InputError("", "", "");
  }
  static bool contains(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
  }
};

TEST_F(NrrdDataFile, MissingDataFileIsNamed) {
  const auto path = header("gone.raw");
  const InputError e = errorOf(path);
  EXPECT_EQ(e.file(), path.string());
  EXPECT_EQ(e.field(), "data file");
  EXPECT_TRUE(contains(e.what(), "data file: 'gone.raw' does not exist (looked for ")) << e.what();
}

TEST_F(NrrdDataFile, DataFileThatIsAFolderIsRejected) {
  fs::create_directories(folder_ / "sub.raw");
  const InputError e = errorOf(header("sub.raw"));
  EXPECT_EQ(e.field(), "data file");
  EXPECT_TRUE(contains(e.what(), "not a regular file")) << e.what();
}

TEST_F(NrrdDataFile, ShortRawDataFileGivesBothSizes) {
  writeRamp(folder_ / "d.raw", 10);
  const auto path = header("d.raw");
  const InputError e = errorOf(path);
  EXPECT_EQ(e.file(), path.string());
  EXPECT_EQ(e.field(), "size");
  EXPECT_TRUE(contains(e.what(),
                       "data file 'd.raw' is too short: the header needs 16 bytes "
                       "(16 values of 1 byte), the file has 10 bytes"))
      << e.what();
  // One byte short is as wrong as six.
  writeRamp(folder_ / "d.raw", 15);
  EXPECT_EQ(errorOf(path).field(), "size");
  writeRamp(folder_ / "d.raw", 16);
  expectRamp(readVolume(path));
}

TEST_F(NrrdDataFile, SizeCountsTheVoxelTypeAndEveryAxis) {
  // 2 x 2 x 2 x 1 ushort: 16 bytes; 15 is short, 16 reads.
  const fs::path path = folder_ / "u16.nhdr";
  writeText(path,
            "NRRD0004\ntype: ushort\ndimension: 4\nsizes: 2 2 2 1\nencoding: raw\n"
            "endian: little\ndata file: u.raw\n");
  iotest::writeBytes(folder_ / "u.raw", 15, 1);
  const InputError e = errorOf(path);
  EXPECT_EQ(e.field(), "size");
  EXPECT_TRUE(contains(e.what(), "needs 16 bytes (8 values of 2 bytes)")) << e.what();
  iotest::writeBytes(folder_ / "u.raw", 16, 1);
  EXPECT_EQ(readVolume(path).valueAt(7), 257.0f);
}

TEST_F(NrrdDataFile, ByteSkipIsPartOfTheRequiredLength) {
  writeRamp(folder_ / "d.raw", 15, "HEAD5");
  const auto path = header("d.raw", "byte skip: 5\n");
  const InputError e = errorOf(path);
  EXPECT_EQ(e.field(), "size");
  EXPECT_TRUE(contains(e.what(), "after a byte skip of 5), the file has 20 bytes")) << e.what();
  writeRamp(folder_ / "d.raw", 16, "HEAD5");
  expectRamp(readVolume(path));
}

TEST_F(NrrdDataFile, ByteSkipMinusOneTakesTheLastBytes) {
  writeRamp(folder_ / "d.raw", 16, "a preamble of any length");
  const auto path = header("d.raw", "byte skip: -1\n");
  expectRamp(readVolume(path));
  // Too short for the seek from the end: ITK's header read says so (it reads nothing there, so
  // nothing leaks), naming the header.
  writeRamp(folder_ / "d.raw", 15);
  EXPECT_EQ(errorOf(path).file(), path.string());
}

TEST_F(NrrdDataFile, TrailingBlanksBelongToTheFileNameAsInTeem) {
  writeRamp(folder_ / "d.raw", 16);
  const InputError e = errorOf(header("d.raw "));
  EXPECT_EQ(e.field(), "data file");
  EXPECT_TRUE(contains(e.what(), "'d.raw ' does not exist")) << e.what();
  expectRamp(readVolume(header("d.raw", "", "plain.nhdr")));
}

TEST_F(NrrdDataFile, LineSkipNeedsThatManyLines) {
  writeRamp(folder_ / "d.raw", 16, "first line\r\nsecond line\n");
  const auto path = header("d.raw", "line skip: 2\n");
  expectRamp(readVolume(path));

  writeText(folder_ / "few.raw", "only one line\n");
  const InputError e = errorOf(header("few.raw", "line skip: 2\n", "few.nhdr"));
  EXPECT_EQ(e.field(), "line skip");
  EXPECT_TRUE(contains(e.what(), "fewer than the 2 lines")) << e.what();
}

TEST_F(NrrdDataFile, TextEncodingCountsAndChecksValues) {
  std::string values;
  for (int n = 0; n < 16; ++n) values += std::to_string(3 * n) + (n % 4 == 3 ? "\n" : ", ");
  writeText(folder_ / "d.txt", values);
  const auto path = header("d.txt", "encoding: ascii\n");
  expectRamp(readVolume(path));

  writeText(folder_ / "d.txt", "0 3 6\n");
  InputError e = errorOf(path);
  EXPECT_EQ(e.field(), "size");
  EXPECT_TRUE(contains(e.what(), "(text encoding) holds 3 values but the header needs 16"))
      << e.what();

  writeText(folder_ / "d.txt", "0 x 6\n");
  e = errorOf(path);
  EXPECT_EQ(e.field(), "data file");
  EXPECT_TRUE(contains(e.what(), "value 2 'x' is not a number")) << e.what();
}

TEST_F(NrrdDataFile, HexEncodingCountsDigits) {
  std::string hex;
  const char* digits = "0123456789abcdef";
  for (int n = 0; n < 16; ++n) {
    hex += digits[(3 * n) / 16];
    hex += digits[(3 * n) % 16];
    hex += n % 8 == 7 ? "\n" : " ";
  }
  writeText(folder_ / "d.hex", hex);
  const auto path = header("d.hex", "encoding: hex\n");
  expectRamp(readVolume(path));

  writeText(folder_ / "d.hex", hex.substr(0, 20));
  InputError e = errorOf(path);
  EXPECT_EQ(e.field(), "size");
  EXPECT_TRUE(contains(e.what(), "needs 32 hex digits")) << e.what();

  writeText(folder_ / "d.hex", "00 zz" + hex);
  e = errorOf(path);
  EXPECT_EQ(e.field(), "data file");
  EXPECT_TRUE(contains(e.what(), "not a hex digit after 2 digits")) << e.what();

  writeRamp(folder_ / "d.hex", 16);
  EXPECT_EQ(errorOf(header("d.hex", "encoding: text\nbyte skip: -1\n", "t.nhdr")).field(),
            "byte skip");
}

TEST_F(NrrdDataFile, CompressedDataMustStartWithItsMagicNumber) {
  // ITK itself writes a detached header over gzip data; that reads back.
  using ImageType = itk::Image<std::uint8_t, 3>;
  auto image = ImageType::New();
  ImageType::RegionType region;
  region.SetSize({4, 2, 2});
  image->SetRegions(region);
  image->Allocate();
  for (int n = 0; n < 16; ++n) image->GetBufferPointer()[n] = std::uint8_t(3 * n);
  auto writer = itk::ImageFileWriter<ImageType>::New();
  const fs::path written = folder_ / "itk.nhdr";
  writer->SetFileName(written.string());
  writer->SetImageIO(itk::NrrdImageIO::New());
  writer->SetUseCompression(true);
  writer->SetInput(image);
  writer->Update();
  expectRamp(readVolume(written));

  writeRamp(folder_ / "d.raw.gz", 16);
  const auto path = header("d.raw.gz", "encoding: gzip\n");
  const InputError e = errorOf(path);
  EXPECT_EQ(e.field(), "encoding");
  EXPECT_TRUE(contains(e.what(), "data file 'd.raw.gz' is not gzip data")) << e.what();
}

TEST_F(NrrdDataFile, ListFormChecksEveryFile) {
  writeRamp(folder_ / "a.raw", 8);
  writeRamp(folder_ / "b.raw", 8, "", 8);
  fs::path path = folder_ / "list.nhdr";
  writeText(path,
            "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 2 2\nencoding: raw\n"
            "data file: LIST\na.raw\nb.raw\n");
  expectRamp(readVolume(path));

  writeRamp(folder_ / "b.raw", 7);
  const InputError e = errorOf(path);
  EXPECT_EQ(e.field(), "size");
  EXPECT_TRUE(contains(e.what(), "data file 'b.raw' is too short: the header needs 8 bytes"))
      << e.what();
}

TEST_F(NrrdDataFile, PatternFormChecksEveryFile) {
  writeRamp(folder_ / "slice001.raw", 8);
  writeRamp(folder_ / "slice003.raw", 8, "", 8);
  const auto path = header("slice%03d.raw 1 3 2 2");
  expectRamp(readVolume(path));

  fs::remove(folder_ / "slice003.raw");
  const InputError e = errorOf(path);
  EXPECT_EQ(e.field(), "data file");
  EXPECT_TRUE(contains(e.what(), "data file: 'slice003.raw' does not exist")) << e.what();
}

TEST_F(NrrdDataFile, AbsoluteDataFilePathIsFollowed) {
  writeRamp(folder_ / "elsewhere.raw", 16);
  fs::create_directories(folder_ / "headers");
  const fs::path path = folder_ / "headers" / "abs.nhdr";
  writeText(path, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 2 2\nencoding: raw\ndata file: " +
                      (folder_ / "elsewhere.raw").string() + "\n");
  expectRamp(readVolume(path));
}

TEST_F(NrrdDataFile, AttachedNrrdIsNotMistakenForDetached) {
  std::string file = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 2 2\nencoding: raw\n\n";
  for (int n = 0; n < 16; ++n) file += char(3 * n);
  writeText(folder_ / "attached.nrrd", file);
  expectRamp(readVolume(folder_ / "attached.nrrd"));
}

// Past a matching magic number only inflating finds the damage or the shortfall; teem's gzip
// reader leaks its stream state when that fails, so the check inflates first.
TEST_F(NrrdDataFile, GzipDataIsInflatedAndChecked) {
  writeText(folder_ / "d.raw.gz", std::string("\x1f\x8b\x08\x00garbage that is not deflate", 31));
  const auto path = header("d.raw.gz", "encoding: gzip\n");
  InputError e = errorOf(path);
  EXPECT_EQ(e.file(), path.string());
  EXPECT_EQ(e.field(), "data file");
  EXPECT_TRUE(contains(e.what(), "data file: 'd.raw.gz' is damaged gzip data: ")) << e.what();

  // A whole gzip stream of 10 bytes where 16 are needed (Python's gzip, mtime 0, of ten zeros).
  const unsigned char tenZeros[] = {0x1f, 0x8b, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00,
                                    0x02, 0xff, 0x63, 0x60, 0x80, 0x01, 0x00, 0x76,
                                    0x68, 0x8a, 0xe3, 0x0a, 0x00, 0x00, 0x00};
  writeText(folder_ / "ten.gz",
            std::string(reinterpret_cast<const char*>(tenZeros), sizeof tenZeros));
  e = errorOf(header("ten.gz", "encoding: gzip\n", "ten.nhdr"));
  EXPECT_EQ(e.field(), "size");
  EXPECT_TRUE(contains(e.what(),
                       "(gzip encoding) is too short: the header needs 16 bytes once "
                       "inflated, it holds 10 bytes"))
      << e.what();
  // The same stream is enough for 8 values.
  writeText(folder_ / "eight.nhdr",
            "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: gzip\n"
            "data file: ten.gz\n");
  EXPECT_EQ(readVolume(folder_ / "eight.nhdr").dims(), (std::array<int, 3>{2, 2, 2}));

  // Two gzip members one after the other are one stream of 20 bytes, for 16 values.
  writeText(folder_ / "two.gz",
            std::string(reinterpret_cast<const char*>(tenZeros), sizeof tenZeros) +
                std::string(reinterpret_cast<const char*>(tenZeros), sizeof tenZeros));
  EXPECT_EQ(readVolume(header("two.gz", "encoding: gzip\n", "two.nhdr")).dims(),
            (std::array<int, 3>{4, 2, 2}));

  // Attached: the payload after the header's blank line is checked the same way.
  writeText(folder_ / "attached.nrrd",
            std::string("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 2 2\nencoding: gzip\n\n") +
                std::string("\x1f\x8b\x08\x00garbage that is not deflate", 31));
  e = errorOf(folder_ / "attached.nrrd");
  EXPECT_EQ(e.field(), "data file");
  EXPECT_TRUE(contains(e.what(), "the attached payload is damaged gzip data")) << e.what();
}

TEST_F(NrrdDataFile, ShortAttachedPayloadIsAnInputError) {
  std::string file = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 2 2\nencoding: raw\n\n";
  for (int n = 0; n < 10; ++n) file += char(3 * n);
  writeText(folder_ / "short.nrrd", file);
  const InputError e = errorOf(folder_ / "short.nrrd");
  EXPECT_EQ(e.field(), "data");
  EXPECT_TRUE(contains(e.what(), "cannot read the voxels")) << e.what();
  EXPECT_TRUE(contains(e.what(), "not 16")) << e.what();
}

// teem holds header lines as C strings. A long line that starts with a NUL (longer than teem's
// first line buffer, which it then grows piecewise) measures as empty, so it ends the header: the
// "data file" behind the NUL is invisible, and the header's payload is attached and missing. The
// nhdr fuzz target found this; ITK 5.2's NrrdImageIO::Read leaked on it.
TEST_F(NrrdDataFile, LongLineBehindANulEndsTheHeader) {
  writeRamp(folder_ / "d.raw", 16);
  const fs::path path = folder_ / "nul.nhdr";
  writeText(path, std::string("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 2 2\n"
                              "encoding: raw\n") +
                      std::string(1, '\0') + "data file: d.raw" + std::string(28, '\0') + "\n");
  const InputError e = errorOf(path);
  EXPECT_EQ(e.field(), "data");
  EXPECT_TRUE(contains(e.what(), "not 16")) << e.what();
}

}  // namespace
}  // namespace idvr
