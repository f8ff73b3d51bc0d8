// Headers that ITK 5.2 would abort on, or read into made-up data, are InputErrors naming the file
// and the field: NIfTI-1 fields checked before ITK sees them (a NaN sform made vnl call abort()),
// truncated NIfTI, NIfTI gzip and MetaImage payloads (which ITK filled with zeros), MetaImage
// fields that MetaIO misreported as a missing file, and NRRD's "nan" spacing (which ITK made 1).
// The files are written by idvr itself, then patched.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <regex>
#include <sstream>

#include <zlib.h>

#include "idvr/error.hpp"
#include "idvr/volume_io.hpp"
#include "io_test_helpers.hpp"

namespace idvr {
namespace {

namespace fs = std::filesystem;
using iotest::contains;
using iotest::writeText;

std::string readAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

class HeaderChecks : public iotest::TempFolderTest {
 protected:
  // An 8x8x8 float32 volume with values 0..511 (so zeros in place of data would show).
  static Volume ramp() {
    Grid grid;
    grid.dims = {8, 8, 8};
    Volume volume(grid, VoxelType::Float32);
    for (std::size_t n = 0; n < grid.voxelCount(); ++n) volume.setValueAt(n, float(n) + 1.0f);
    return volume;
  }
  fs::path written(const std::string& name) {
    const fs::path path = folder_ / name;
    writeVolume(path, ramp());
    return path;
  }
  // Copies `from` to `to` with `value` stored at byte `offset` (little-endian, as written here).
  template <typename T>
  static fs::path patched(const fs::path& from, const fs::path& to,
                          std::initializer_list<std::pair<std::size_t, T>> values) {
    std::string bytes = readAll(from);
    for (const auto& [offset, value] : values)
      std::memcpy(bytes.data() + offset, &value, sizeof(T));
    writeText(to, bytes);
    return to;
  }
  // Runs readVolume, expects an InputError naming `path` and `field`, returns its message.
  std::string errorOf(const fs::path& path, const std::string& field) {
    return iotest::readErrorOf(path, {}, &field);
  }
  // A copy of a MetaImage header with the line starting `key =` replaced (or removed when
  // `line` is empty), or `line` put before ElementType when no line has the key.
  fs::path metaWith(const fs::path& from, const std::string& name, const std::string& key,
                    const std::string& line) {
    const std::string text = readAll(from);
    const bool present = text.rfind(key + " =", 0) == 0 || contains(text, "\n" + key + " =");
    std::istringstream in(text);
    std::string out, l;
    while (std::getline(in, l)) {
      if (l.rfind(key + " =", 0) == 0) {
        if (!line.empty()) out += line + "\n";
        continue;
      }
      if (!present && l.rfind("ElementType =", 0) == 0) out += line + "\n";
      out += l + "\n";
    }
    writeText(folder_ / name, out);
    return folder_ / name;
  }
};

// NIfTI-1 header offsets.
constexpr std::size_t kDim = 40, kPixdim = 76, kVoxOffset = 108, kQformCode = 252, kSformCode = 254,
                      kQuatern = 256, kSrow = 280;
const float kNan = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();

TEST_F(HeaderChecks, NiftiNonFiniteSformIsAnInputErrorNotAnAbort) {
  const fs::path nii = written("v.nii");
  const fs::path coded = patched<std::int16_t>(nii, folder_ / "coded.nii", {{kSformCode, 1}});
  const char* rows[] = {"srow_x", "srow_y", "srow_z"};
  for (int row = 0; row < 3; ++row) {
    for (int column : {0, 3}) {
      const fs::path bad =
          patched<float>(coded, folder_ / "s.nii",
                         {{kSrow + 16 * std::size_t(row) + 4 * std::size_t(column), kNan}});
      const std::string message = errorOf(bad, rows[row]);
      EXPECT_TRUE(
          contains(message, std::string(rows[row]) + "[" + std::to_string(column) + "] = nan"))
          << message;
    }
  }
  const fs::path inf = patched<float>(coded, folder_ / "inf.nii", {{kSrow + 20, -kInf}});
  EXPECT_TRUE(contains(errorOf(inf, "srow_y"), "-inf"));
  // With sform_code 0 the sform is not used, so whatever it holds is no error.
  const fs::path unused = patched<float>(nii, folder_ / "unused.nii", {{kSrow, kNan}});
  patched<std::int16_t>(unused, unused, {{kSformCode, 0}});
  EXPECT_EQ(readVolume(unused).dims(), (std::array<int, 3>{8, 8, 8}));
}

TEST_F(HeaderChecks, NiftiNonFiniteQformIsAnInputErrorNamingTheField) {
  const fs::path nii = written("v.nii");
  const fs::path coded =
      patched<std::int16_t>(nii, folder_ / "coded.nii", {{kQformCode, 1}, {kSformCode, 0}});
  const char* names[] = {"quatern_b", "quatern_c", "quatern_d",
                         "qoffset_x", "qoffset_y", "qoffset_z"};
  for (int n = 0; n < 6; ++n) {
    const fs::path bad =
        patched<float>(coded, folder_ / "q.nii", {{kQuatern + 4 * std::size_t(n), kNan}});
    const std::string message = errorOf(bad, names[n]);
    EXPECT_TRUE(contains(message, "qform (qform_code 1)")) << message;
  }
  const fs::path qfac = patched<float>(coded, folder_ / "qfac.nii", {{kPixdim, kInf}});
  EXPECT_TRUE(contains(errorOf(qfac, "pixdim[0]"), "qfac"));
  // The qform takes all three spacings, even where there is no sform.
  const fs::path dz = patched<float>(coded, folder_ / "dz.nii", {{kPixdim + 12, kNan}});
  EXPECT_TRUE(contains(errorOf(dz, "pixdim[3]"), "spacing of axis 2 is nan"));
}

TEST_F(HeaderChecks, NiftiPixdimMustBePositiveAndFinite) {
  const fs::path nii = written("v.nii");
  // With neither qform nor sform, ITK took a NaN, infinite or zero pixdim as spacing 1.
  const fs::path plain =
      patched<std::int16_t>(nii, folder_ / "plain.nii", {{kQformCode, 0}, {kSformCode, 0}});
  for (int axis = 1; axis <= 3; ++axis) {
    for (float value : {kNan, kInf, 0.0f, -1.0f}) {
      const fs::path bad =
          patched<float>(plain, folder_ / "p.nii", {{kPixdim + 4 * std::size_t(axis), value}});
      const std::string message = errorOf(bad, "pixdim[" + std::to_string(axis) + "]");
      EXPECT_TRUE(contains(message, "must be positive and finite")) << message;
    }
  }
}

TEST_F(HeaderChecks, NiftiDimensionsBelowOneAreRejected) {
  const fs::path nii = written("v.nii");
  // ITK read dim[2] = -8 as one voxel: an 8x1x8 volume from an 8x8x8 file.
  const fs::path negative = patched<std::int16_t>(nii, folder_ / "neg.nii", {{kDim + 4, -8}});
  EXPECT_TRUE(contains(errorOf(negative, "dim[2]"), "axis 1 has -8 voxels"));
  const fs::path zero = patched<std::int16_t>(nii, folder_ / "zero.nii", {{kDim + 6, 0}});
  EXPECT_TRUE(contains(errorOf(zero, "dim[3]"), "axis 2 has 0 voxels"));
  const fs::path count = patched<std::int16_t>(nii, folder_ / "count.nii", {{kDim, 9}});
  EXPECT_TRUE(contains(errorOf(count, "dim[0]"), "NIfTI allows 1 to 7"));
}

TEST_F(HeaderChecks, TruncatedNiftiIsRejected) {
  const fs::path nii = written("v.nii");
  const std::string bytes = readAll(nii);
  ASSERT_EQ(bytes.size(), 352u + 2048u);
  // 48 of the 2048 voxel bytes: ITK read the rest as zeros.
  writeText(folder_ / "short.nii", bytes.substr(0, 400));
  std::string message = errorOf(folder_ / "short.nii", "size");
  EXPECT_TRUE(contains(message,
                       "truncated: expected 2400 bytes (vox_offset 352 + 8 x 8 x 8 "
                       "voxels of 4 bytes), found 400"))
      << message;
  writeText(folder_ / "one_less.nii", bytes.substr(0, bytes.size() - 1));
  EXPECT_TRUE(contains(errorOf(folder_ / "one_less.nii", "size"), "found 2399"));
  // A header that claims more voxels than the file has, or puts them past its end.
  const fs::path bigger = patched<std::int16_t>(nii, folder_ / "big.nii",
                                                {{kDim + 2, 16}, {kDim + 4, 16}, {kDim + 6, 16}});
  EXPECT_TRUE(contains(errorOf(bigger, "size"), "expected 16736 bytes"));
  const fs::path far = patched<float>(nii, folder_ / "far.nii", {{kVoxOffset, 100000.0f}});
  EXPECT_TRUE(contains(errorOf(far, "size"), "vox_offset 100000"));
  const fs::path nan = patched<float>(nii, folder_ / "nan.nii", {{kVoxOffset, kNan}});
  EXPECT_TRUE(contains(errorOf(nan, "vox_offset"), "is nan"));
  // A header cut short is one too.
  writeText(folder_ / "header.nii", bytes.substr(0, 200));
  try {
    readVolume(folder_ / "header.nii");
    ADD_FAILURE() << "no error for a 200-byte .nii";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), (folder_ / "header.nii").string());
  }
  // The untouched file still reads, every voxel.
  const Volume volume = readVolume(nii);
  EXPECT_EQ(volume.valueAt(511), 512.0f);
}

TEST_F(HeaderChecks, TruncatedOrShortNiftiGzipIsRejected) {
  const fs::path nii = written("v.nii");
  const std::string bytes = readAll(nii);
  auto gzipped = [&](const std::string& name, const std::string& content) {
    const fs::path path = folder_ / name;
    gzFile out = gzopen(path.c_str(), "wb");
    EXPECT_NE(out, nullptr);
    EXPECT_EQ(gzwrite(out, content.data(), unsigned(content.size())), int(content.size()));
    gzclose(out);
    return path;
  };
  const fs::path whole = gzipped("whole.nii.gz", bytes);
  EXPECT_EQ(readVolume(whole).valueAt(511), 512.0f);
  // The compressed file cut off (gzip -t fails): ITK read it with exit 0.
  const std::string compressed = readAll(whole);
  writeText(folder_ / "cut.nii.gz", compressed.substr(0, compressed.size() / 2));
  std::string message = errorOf(folder_ / "cut.nii.gz", "size");
  EXPECT_TRUE(contains(message, "once decompressed")) << message;
  // A whole gzip stream that holds too few bytes.
  const fs::path shortStream = gzipped("short.nii.gz", bytes.substr(0, bytes.size() - 10));
  message = errorOf(shortStream, "size");
  EXPECT_TRUE(contains(message, "expected 2400 bytes")) << message;
  EXPECT_TRUE(contains(message, "found 2390")) << message;
  // Damaged inside the deflate data.
  std::string damaged = compressed;
  for (std::size_t n = 20; n < damaged.size() - 8; ++n) damaged[n] = char(0xff);
  writeText(folder_ / "damaged.nii.gz", damaged);
  try {
    readVolume(folder_ / "damaged.nii.gz");
    ADD_FAILURE() << "no error for damaged gzip data";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), (folder_ / "damaged.nii.gz").string());
  }
}

TEST_F(HeaderChecks, MetaImagePayloadMustHoldWhatTheHeaderSays) {
  const fs::path mhd = written("v.mhd");
  ASSERT_TRUE(fs::exists(folder_ / "v.raw"));
  // DimSize larger than the data file: ITK read zeros for the rest.
  std::string message = errorOf(metaWith(mhd, "big.mhd", "DimSize", "DimSize = 16 16 16"), "size");
  EXPECT_TRUE(contains(message,
                       "data file 'v.raw' is too short: the header needs 16384 bytes "
                       "(16 x 16 x 16 voxels of 4 bytes), the file has 2048 bytes"))
      << message;
  // LOCAL with nothing after the header.
  message =
      errorOf(metaWith(mhd, "local.mhd", "ElementDataFile", "ElementDataFile = LOCAL"), "size");
  EXPECT_TRUE(contains(message, "the LOCAL payload is too short")) << message;
  // "Compressed" raw data.
  message = errorOf(metaWith(mhd, "comp.mhd", "CompressedData", "CompressedData = True"),
                    "CompressedData");
  EXPECT_TRUE(contains(message, "data file 'v.raw' is not the zlib-compressed data")) << message;
  // HeaderSize pushes the voxels past the end.
  message = errorOf(metaWith(mhd, "skip.mhd", "HeaderSize", "HeaderSize = 1"), "size");
  EXPECT_TRUE(contains(message, "after 1 byte of header")) << message;
  // A data file that is not there is named, with where it was looked for.
  message = errorOf(metaWith(mhd, "gone.mhd", "ElementDataFile", "ElementDataFile = nothere.raw"),
                    "ElementDataFile");
  EXPECT_TRUE(contains(message, "'nothere.raw' does not exist (looked for " +
                                    (folder_ / "nothere.raw").string() + ")"))
      << message;
  EXPECT_FALSE(contains(message, "No such file")) << message;

  // A compressed .mha (as idvr writes it) cut short.
  const fs::path mha = written("v.mha");
  const std::string bytes = readAll(mha);
  writeText(folder_ / "cut.mha", bytes.substr(0, bytes.size() - 40));
  message = errorOf(folder_ / "cut.mha", "size");
  EXPECT_TRUE(contains(message, "the LOCAL payload (compressed) is too short")) << message;
  EXPECT_EQ(readVolume(mha).valueAt(511), 512.0f);

  // What MetaIO reads correctly still reads.
  // The voxels at the end of the file, after a header of any length.
  const std::string raw = readAll(folder_ / "v.raw");
  writeText(folder_ / "padded.raw", std::string(100, 'x') + raw);
  std::string text = readAll(mhd);
  text = std::regex_replace(text, std::regex("ElementDataFile = v.raw"),
                            "HeaderSize = -1\nElementDataFile = padded.raw");
  writeText(folder_ / "end.mhd", text);
  EXPECT_EQ(readVolume(folder_ / "end.mhd").valueAt(511), 512.0f);
  text = std::regex_replace(text, std::regex("HeaderSize = -1"), "HeaderSize = 100");
  writeText(folder_ / "skip.mhd", text);
  EXPECT_EQ(readVolume(folder_ / "skip.mhd").valueAt(0), 1.0f);
  // Values beyond NDims are ignored by MetaIO, and so here.
  EXPECT_EQ(readVolume(metaWith(mhd, "extra.mhd", "ElementSpacing", "ElementSpacing = 1 2 3 4"))
                .grid()
                .spacing,
            glm::dvec3(1, 2, 3));
  // A 4-D header with one time point.
  std::string four = readAll(mhd);
  for (const auto& [from, to] : std::initializer_list<std::pair<const char*, const char*>>{
           {"NDims = 3", "NDims = 4"},
           {"DimSize = 8 8 8", "DimSize = 8 8 8 1"},
           {"ElementSpacing = 1 1 1", "ElementSpacing = 1 1 1 1"},
           {"Offset = 0 0 0", "Offset = 0 0 0 0"},
           {"CenterOfRotation = 0 0 0", "CenterOfRotation = 0 0 0 0"},
           {"TransformMatrix = 1 0 0 0 1 0 0 0 1",
            "TransformMatrix = 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1"}}) {
    ASSERT_TRUE(contains(four, from)) << from << " in\n" << four;
    four = std::regex_replace(four, std::regex(from), to);
  }
  writeText(folder_ / "four.mhd", four);
  EXPECT_EQ(readVolume(folder_ / "four.mhd").dims(), (std::array<int, 3>{8, 8, 8}));
}

TEST_F(HeaderChecks, MetaImageFieldsAreNamedNotReportedAsAMissingFile) {
  const fs::path mhd = written("v.mhd");
  struct Case {
    const char* key;
    const char* line;
    const char* field;
    const char* says;
  };
  const Case cases[] = {
      {"ElementSpacing", "ElementSpacing = nan 1 1", "ElementSpacing", "value 1 is nan"},
      {"ElementSpacing", "ElementSpacing = 1 inf 1", "ElementSpacing", "value 2 is inf"},
      {"ElementSpacing", "ElementSpacing = 1 1", "ElementSpacing", "needs 3 values; it has 2"},
      {"ElementSpacing", "ElementSpacing = 1 0 1", "ElementSpacing", "positive and finite"},
      {"ElementSpacing", "ElementSize = 1 1 -2", "ElementSize", "positive and finite"},
      {"Offset", "Offset = nan 0 0", "Offset", "value 1 is nan"},
      {"Offset", "Position = 0 0 x", "Position", "'x' is not a number"},
      {"TransformMatrix", "TransformMatrix = nan 0 0 0 1 0 0 0 1", "TransformMatrix",
       "value 1 is nan"},
      {"TransformMatrix", "TransformMatrix = 1 0 0 0 1 0 0 0", "TransformMatrix",
       "needs 9 values; it has 8"},
      {"NDims", "NDims = 4", "DimSize", "NDims is 4, so DimSize needs 4 values; it has 3"},
      {"NDims", "NDims = three", "NDims", "'three' is not a number of dimensions"},
      {"DimSize", "DimSize = 8 -8 8", "DimSize", "axis 1 has '-8' voxels"},
      {"ElementType", "ElementType = MET_FOO", "ElementType", "unknown element type 'MET_FOO'"},
      {"ElementDataFile", "", "ElementDataFile", "no ElementDataFile line"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.line);
    const std::string message = errorOf(metaWith(mhd, "m.mhd", c.key, c.line), c.field);
    EXPECT_TRUE(contains(message, c.says)) << message;
    EXPECT_FALSE(contains(message, "No such file")) << message;
  }
}

// ElementDataFile = <pattern> <min> <max> <step> <dimension>: with the fifth value ITK 5.2 read
// every voxel as zero (exit 0); refused, naming the field. Without it the slices are read.
TEST_F(HeaderChecks, MetaImagePatternWithASubDimensionIsRefused) {
  const fs::path mhd = written("v.mhd");
  const std::string raw = readAll(folder_ / "v.raw");
  const std::size_t slice = raw.size() / 8;
  char name[32];
  for (int k = 0; k < 8; ++k) {
    std::snprintf(name, sizeof name, "slice%03d.raw", k + 1);
    writeText(folder_ / name, raw.substr(std::size_t(k) * slice, slice));
  }
  for (const char* line :
       {"ElementDataFile = slice%03d.raw 1 8 1 2", "ElementDataFile = slice%03d.raw 1 8 1 3"}) {
    SCOPED_TRACE(line);
    const std::string message =
        errorOf(metaWith(mhd, "sub.mhd", "ElementDataFile", line), "ElementDataFile");
    EXPECT_TRUE(contains(message, "fifth value")) << message;
    EXPECT_TRUE(contains(message, "slice%03d.raw")) << message;
  }
  const Volume slices = readVolume(
      metaWith(mhd, "slices.mhd", "ElementDataFile", "ElementDataFile = slice%03d.raw 1 8 1"));
  EXPECT_EQ(slices.valueAt(0), 1.0f);
  EXPECT_EQ(slices.valueAt(511), 512.0f);
}

// BinaryData = False: the values are text. ITK read too few values, or a value that is not a
// number, as zeros for the rest of the voxels (exit 0); the count and each value are checked.
TEST_F(HeaderChecks, MetaImageTextValuesAreCountedAndChecked) {
  const fs::path mhd = written("v.mhd");
  std::string header;
  {
    std::istringstream in(readAll(mhd));
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("ElementDataFile", 0) == 0 || line.rfind("BinaryData", 0) == 0 ||
          line.rfind("CompressedData", 0) == 0)
        continue;
      header += line + "\n";
    }
  }
  header += "BinaryData = False\nCompressedData = False\n";
  auto values = [](int count, const std::string& sep) {
    std::string text;
    for (int n = 0; n < count; ++n) text += std::to_string(n + 1) + sep;
    return text;
  };
  auto local = [&](const std::string& name, const std::string& payload) {
    writeText(folder_ / name, header + "ElementDataFile = LOCAL\n" + payload);
    return folder_ / name;
  };
  // All 512 values, as MetaIO reads them (one separator after each: a newline or a comma).
  Volume volume = readVolume(local("all.mha", values(512, "\n")));
  EXPECT_EQ(volume.valueAt(0), 1.0f);
  EXPECT_EQ(volume.valueAt(511), 512.0f);
  EXPECT_EQ(readVolume(local("commas.mha", values(512, ","))).valueAt(511), 512.0f);
  // Too few.
  std::string message = errorOf(local("few.mha", values(10, " ")), "size");
  EXPECT_TRUE(contains(message,
                       "the LOCAL payload (text values, BinaryData = False) holds 10 "
                       "values but the header needs 512 (8 x 8 x 8 voxels)"))
      << message;
  // A value that is not a number.
  message =
      errorOf(local("word.mha", values(10, " ") + "x " + values(501, " ")), "ElementDataFile");
  EXPECT_TRUE(contains(message, "value 11 'x' is not a number")) << message;
  message = errorOf(local("nan.mha", "nan " + values(511, " ")), "ElementDataFile");
  EXPECT_TRUE(contains(message, "value 1 'nan' is not a number")) << message;
  // A detached text file, too short.
  writeText(folder_ / "few.txt", values(100, "\n"));
  writeText(folder_ / "few.mhd", header + "ElementDataFile = few.txt\n");
  message = errorOf(folder_ / "few.mhd", "size");
  EXPECT_TRUE(contains(message,
                       "data file 'few.txt' (text values, BinaryData = False) holds 100 "
                       "values but the header needs 512"))
      << message;
}

TEST_F(HeaderChecks, NrrdNanSpacingIsRejected) {
  const Volume volume = ramp();
  {
    std::ofstream out(folder_ / "d.raw", std::ios::binary);
    out.write(reinterpret_cast<const char*>(volume.data<float>()),
              std::streamsize(volume.byteCount()));
  }
  auto header = [&](const std::string& name, const std::string& sizes, int dimension,
                    const std::string& spacings) {
    writeText(folder_ / name, "NRRD0004\ntype: float\ndimension: " + std::to_string(dimension) +
                                  "\nsizes: " + sizes + "\nspacings: " + spacings +
                                  "\nencoding: raw\nendian: little\ndata file: d.raw\n");
    return folder_ / name;
  };
  // ITK read "nan" (teem's "unknown") as spacing 1.
  std::string message = errorOf(header("a.nhdr", "8 8 8", 3, "nan 1 1"), "spacings");
  EXPECT_TRUE(contains(message, "axis 0 has spacing 'nan'")) << message;
  message = errorOf(header("c.nhdr", "8 8 8", 3, "1 1 NaN"), "spacings");
  EXPECT_TRUE(contains(message, "axis 2")) << message;
  // A fourth axis of one sample is dropped, and its spacing with it.
  EXPECT_EQ(readVolume(header("t.nhdr", "8 8 8 1", 4, "1 2 3 nan")).grid().spacing,
            glm::dvec3(1, 2, 3));
}

}  // namespace
}  // namespace idvr
