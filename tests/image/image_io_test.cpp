// Round trips through PNG, TIFF and EXR, the AOV file, and every error path of the writers.
// Stored bytes are checked with OpenImageIO directly, against an sRGB curve written here in
// double precision, so the reader and the writer cannot hide each other's mistakes.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include "idvr/error.hpp"
#include "idvr/image.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
using idvr::Image;
using idvr::InputError;

namespace {

double srgbFromLinear(double v) {
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

double clampUnit(double v) { return v > 0.0 ? (v < 1.0 ? v : 1.0) : 0.0; }

// A picture that exercises the encoder: a grey ramp, half-transparent and empty pixels, values
// outside [0, 1] (emission can exceed 1) and colour under zero alpha.
Image testPattern() {
  Image image(9, 5);
  for (int y = 0; y < image.height(); ++y)
    for (int x = 0; x < image.width(); ++x) {
      const float t = float(x + y * image.width()) / float(image.width() * image.height() - 1);
      image.at(x, y) = glm::vec4(t, t * t, 1.0f - t, 0.25f + 0.75f * t);
    }
  image.at(0, 0) = glm::vec4(0.0f);
  image.at(1, 0) = glm::vec4(0.25f, 0.125f, 0.0625f, 0.5f);
  image.at(2, 0) = glm::vec4(1.5f, -0.25f, 0.001f, 1.0f);
  image.at(3, 0) = glm::vec4(0.2f, 0.3f, 0.4f, 0.0f);
  image.at(4, 0) = glm::vec4(0.002f, 0.0031f, 0.004f, 1.0f);  // the curve's linear segment
  return image;
}

// What an 8- or 16-bit file should hold for channel c of pixel p: composited, clamped, sRGB.
double expectedEncoded(const glm::vec4& p, int c, const glm::vec3& background) {
  if (c == 3) return 1.0;  // opaque: the colour is already composited
  const double alpha = clampUnit(p.a);
  return srgbFromLinear(clampUnit(double(p[c]) + (1.0 - alpha) * double(background[c])));
}

template <typename T>
std::vector<T> readRaw(const fs::path& path, OIIO::TypeDesc type, OIIO::ImageSpec* specOut) {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(path.string(), &config);
  EXPECT_TRUE(in) << OIIO::geterror();
  if (!in) return {};
  *specOut = in->spec();
  std::vector<T> data(std::size_t(specOut->width) * specOut->height * specOut->nchannels);
  EXPECT_TRUE(in->read_image(0, 0, 0, specOut->nchannels, type, data.data())) << in->geterror();
  return data;
}

std::vector<std::string> folderEntries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename());
  std::sort(names.begin(), names.end());
  return names;
}

// A fresh, empty folder per test so that "no other file was left" can be checked exactly.
fs::path freshDir(const std::string& name) {
  const fs::path dir = testOutputDir("image_io/" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void expectIntegerRoundTrip(const std::string& name, const std::string& extension,
                            OIIO::TypeDesc type, double levels) {
  const fs::path dir = freshDir(name);
  const fs::path path = dir / ("pattern" + extension);
  const Image image = testPattern();
  const glm::vec3 background(0.2f, 0.4f, 0.6f);
  idvr::writeImage(path, image, background);
  EXPECT_EQ(folderEntries(dir), std::vector<std::string>{"pattern" + extension});

  // The stored integers are the rounded encoding: within half a level of the exact value.
  OIIO::ImageSpec spec;
  const auto stored = readRaw<float>(path, OIIO::TypeDesc::FLOAT, &spec);
  ASSERT_EQ(spec.width, image.width());
  ASSERT_EQ(spec.height, image.height());
  ASSERT_EQ(spec.nchannels, 4);
  EXPECT_EQ(spec.format, type);
  const double halfLevel = 0.5 / levels + 1e-7;
  for (std::size_t i = 0; i < image.pixels().size(); ++i)
    for (int c = 0; c < 4; ++c)
      EXPECT_NEAR(stored[i * 4 + c], expectedEncoded(image.pixels()[i], c, background), halfLevel)
          << "pixel " << i << " channel " << c;

  // readImage returns linear composited colour and the alpha; re-encoding it must land within
  // half a level of the exact encoding.
  const Image back = idvr::readImage(path);
  ASSERT_EQ(back.width(), image.width());
  ASSERT_EQ(back.height(), image.height());
  for (std::size_t i = 0; i < image.pixels().size(); ++i) {
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(srgbFromLinear(back.pixels()[i][c]),
                  expectedEncoded(image.pixels()[i], c, background), halfLevel)
          << "pixel " << i << " channel " << c;
    EXPECT_EQ(back.pixels()[i].a, 1.0f) << "pixel " << i;
  }
}

}  // namespace

TEST(ImageIo, PngStoresCompositedSrgbWithinHalfALevel) {
  expectIntegerRoundTrip("png", ".png", OIIO::TypeDesc::UINT8, 255.0);
}

TEST(ImageIo, TiffStoresCompositedSrgbIn16Bits) {
  expectIntegerRoundTrip("tif", ".tif", OIIO::TypeDesc::UINT16, 65535.0);
  expectIntegerRoundTrip("tiff", ".tiff", OIIO::TypeDesc::UINT16, 65535.0);
}

// A PNG is the picture a viewer shows: the colour over the scene's background, opaque. Before,
// the file kept the pixel's alpha beside the composited colour, so that every viewer blended it
// with its own background again: a half-covered grey over white came out at 0.25 + 0.5 = 0.75
// in the file but was shown at half of that over black, and the background was never seen.
TEST(ImageIo, PngIsTheOpaquePictureOverTheBackground) {
  const fs::path dir = freshDir("png_alpha");
  Image image(2, 1);
  image.at(0, 0) = glm::vec4(0.25f, 0.25f, 0.25f, 0.5f);  // premultiplied: a grey of 0.5, half
  image.at(1, 0) = glm::vec4(0.0f);                       // empty: the background alone
  for (const glm::vec3 background : {glm::vec3(0.0f), glm::vec3(1.0f, 0.5f, 0.0f)}) {
    const fs::path path = dir / "half.png";
    idvr::writeImage(path, image, background);
    OIIO::ImageSpec spec;
    const auto bytes = readRaw<std::uint8_t>(path, OIIO::TypeDesc::UINT8, &spec);
    ASSERT_EQ(bytes.size(), 8u);
    for (int c = 0; c < 3; ++c) {
      // Were the colour divided by alpha (straight alpha), 0.25 at alpha 0.5 would be stored
      // as sRGB(0.5) = 188 over black.
      const double over = 0.25 + 0.5 * background[c];
      EXPECT_EQ(int(bytes[std::size_t(c)]), int(std::lround(srgbFromLinear(over) * 255.0))) << c;
      EXPECT_EQ(int(bytes[4 + std::size_t(c)]),
                int(std::lround(srgbFromLinear(background[c]) * 255.0)))
          << c;
    }
    EXPECT_EQ(bytes[3], 255);
    EXPECT_EQ(bytes[7], 255);
  }
}

TEST(ImageIo, ExrRoundTripIsBitExact) {
  const fs::path dir = freshDir("exr");
  const fs::path path = dir / "pattern.exr";
  Image image = testPattern();
  image.at(5, 0) = glm::vec4(1e-30f, 3.0e5f, -7.5f, 0.123456789f);
  idvr::writeImage(path, image, glm::vec3(1.0f));  // the background must not touch EXR
  EXPECT_EQ(folderEntries(dir), std::vector<std::string>{"pattern.exr"});

  OIIO::ImageSpec spec;
  readRaw<float>(path, OIIO::TypeDesc::FLOAT, &spec);
  EXPECT_EQ(spec.format, OIIO::TypeDesc::FLOAT);
  EXPECT_EQ(spec.channelnames, (std::vector<std::string>{"R", "G", "B", "A"}));
  EXPECT_EQ(spec.get_string_attribute("compression"), "zip");

  const Image back = idvr::readImage(path);
  ASSERT_EQ(back.width(), image.width());
  ASSERT_EQ(back.height(), image.height());
  EXPECT_EQ(std::memcmp(back.pixels().data(), image.pixels().data(),
                        image.pixels().size() * sizeof(glm::vec4)),
            0);
}

// ZIP compression works on blocks of 16 scanlines, which OpenEXR compresses on its own threads:
// an image of several blocks, with a last block that is not full, and AOVs beside the colour.
TEST(ImageIo, ExrOfManyScanlineBlocksRoundTripsBitExact) {
  const fs::path dir = freshDir("exr_blocks");
  const int width = 67, height = 53;
  Image image(width, height);
  std::uint32_t state = 2024u;
  auto next = [&] {
    state = state * 1664525u + 1013904223u;
    return float(state >> 8) / float(1u << 24) * 4.0f - 1.0f;
  };
  for (glm::vec4& p : image.pixels()) p = glm::vec4(next(), next(), next(), next());
  std::vector<idvr::Channel> channels{{"depth", width, height, {}}, {"level", width, height, {}}};
  for (idvr::Channel& channel : channels)
    for (int i = 0; i < width * height; ++i) channel.values.push_back(next() * 1e3f);
  idvr::writeImage(dir / "image.exr", image);
  idvr::writeAovs(dir / "aovs.exr", image, channels);
  EXPECT_EQ(folderEntries(dir), (std::vector<std::string>{"aovs.exr", "image.exr"}));
  for (const char* name : {"image.exr", "aovs.exr"}) {
    const Image back = idvr::readImage(dir / name);
    ASSERT_EQ(back.width(), width) << name;
    ASSERT_EQ(back.height(), height) << name;
    EXPECT_EQ(std::memcmp(back.pixels().data(), image.pixels().data(),
                          image.pixels().size() * sizeof(glm::vec4)),
              0)
        << name;
  }
  OIIO::ImageSpec spec;
  const auto data = readRaw<float>(dir / "aovs.exr", OIIO::TypeDesc::FLOAT, &spec);
  ASSERT_EQ(spec.nchannels, 6);
  for (std::size_t k = 0; k < channels.size(); ++k) {
    int c = 0;
    while (c < spec.nchannels && spec.channelnames[std::size_t(c)] != channels[k].name) ++c;
    ASSERT_LT(c, spec.nchannels) << channels[k].name;
    for (int i = 0; i < width * height; ++i)
      ASSERT_EQ(data[std::size_t(i) * 6 + std::size_t(c)], channels[k].values[std::size_t(i)])
          << channels[k].name << " pixel " << i;
  }
}

TEST(ImageIo, RowZeroIsTheTopOfTheFile) {
  const fs::path path = freshDir("orientation") / "rows.png";
  Image image(2, 3);
  image.at(1, 0) = glm::vec4(1.0f);  // top right white, rest transparent black
  idvr::writeImage(path, image);
  OIIO::ImageSpec spec;
  const auto bytes = readRaw<std::uint8_t>(path, OIIO::TypeDesc::UINT8, &spec);
  ASSERT_EQ(bytes.size(), 24u);
  for (int i = 0; i < 6; ++i)
    EXPECT_EQ(bytes[i * 4], i == 1 ? 255 : 0) << "pixel " << i;  // scanline order, top first
}

TEST(ImageIo, OverwritesAnExistingFileAndLeavesNoTemporary) {
  const fs::path dir = freshDir("overwrite");
  const fs::path path = dir / "out.png";
  Image image(2, 2);
  for (auto& p : image.pixels()) p = glm::vec4(1.0f);
  idvr::writeImage(path, image);
  for (auto& p : image.pixels()) p = glm::vec4(0.0f, 0.0f, 0.0f, 1.0f);
  idvr::writeImage(path, image);
  EXPECT_EQ(folderEntries(dir), std::vector<std::string>{"out.png"});
  EXPECT_EQ(idvr::readImage(path).at(1, 1), glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
}

TEST(ImageIo, UnknownExtensionIsAnInputErrorNamingTheFile) {
  const fs::path dir = freshDir("unknown_extension");
  const fs::path path = dir / "picture.xyz";
  try {
    idvr::writeImage(path, testPattern());
    FAIL() << "writeImage accepted .xyz";
  } catch (const InputError& error) {
    EXPECT_EQ(error.file(), path.string());
    EXPECT_NE(
        std::string(error.what()).find("unsupported image format '.xyz' (use .png, .exr, .tif)"),
        std::string::npos)
        << error.what();
  }
  EXPECT_THROW(idvr::writeImage(dir / "no_extension", testPattern()), InputError);
  EXPECT_TRUE(folderEntries(dir).empty());
}

TEST(ImageIo, EmptyImageIsAnInputError) {
  const fs::path dir = freshDir("empty");
  for (const char* name : {"empty.png", "empty.exr", "empty.tif"})
    EXPECT_THROW(idvr::writeImage(dir / name, Image()), InputError) << name;
  EXPECT_THROW(idvr::writeAovs(dir / "empty_aovs.exr", Image(), {}), InputError);
  EXPECT_TRUE(folderEntries(dir).empty());
}

TEST(ImageIo, UnwritableDestinationLeavesNoFile) {
  const fs::path dir = freshDir("unwritable");
  // A folder that does not exist.
  const fs::path missing = dir / "missing" / "out.png";
  try {
    idvr::writeImage(missing, testPattern());
    FAIL() << "wrote into a missing folder";
  } catch (const InputError& error) {
    EXPECT_EQ(error.file(), missing.string());
  }
  EXPECT_FALSE(fs::exists(dir / "missing"));
  // A destination that is a folder: the file is written completely and the rename fails; the
  // temporary must be removed.
  // (EXR through OpenImageIO, PNG through libpng.)
  for (const char* name : {"taken.exr", "taken.png"}) {
    fs::create_directories(dir / name);
    try {
      idvr::writeImage(dir / name, testPattern());
      FAIL() << "replaced a folder with a file: " << name;
    } catch (const InputError& error) {
      EXPECT_EQ(error.file(), (dir / name).string());
    }
    EXPECT_TRUE(fs::is_directory(dir / name));
    EXPECT_TRUE(fs::is_empty(dir / name));
  }
  EXPECT_EQ(folderEntries(dir), (std::vector<std::string>{"taken.exr", "taken.png"}));
}

// OpenImageIO's EXR and TIFF writers report success when only the final flush fails; under a
// file size limit of 1 KiB a 32x32 image (4-16 KiB) cannot be written whole, and nothing may be
// left behind, in every format and for the AOVs.
TEST(ImageIo, AWriteCutShortIsAnErrorAndLeavesNoFile) {
  const fs::path dir = freshDir("cut_short");
  // Noise, so that no format compresses it below the limit.
  Image image(32, 32);
  std::uint32_t state = 12345u;
  auto next = [&] {
    state = state * 1664525u + 1013904223u;
    return float(state >> 8) / float(1u << 24);
  };
  for (glm::vec4& p : image.pixels()) p = glm::vec4(next(), next(), next(), next());
  std::vector<idvr::Channel> channels{{"depth", 32, 32, std::vector<float>(32 * 32, 0.0f)}};
  for (std::size_t i = 0; i < channels[0].values.size(); ++i)
    channels[0].values[i] = std::sin(float(i));
  std::optional<idvr::test::FileSizeLimit> limit(std::in_place, 1024);
  ASSERT_TRUE(limit->active());
  std::vector<std::string> accepted;
  for (const char* name : {"cut.exr", "cut.tif", "cut.png", "aovs.exr"}) {
    try {
      if (std::string(name) == "aovs.exr")
        idvr::writeAovs(dir / name, image, channels);
      else
        idvr::writeImage(dir / name, image);
      accepted.push_back(name);
    } catch (const InputError& error) {
      EXPECT_EQ(error.file(), (dir / name).string()) << error.what();
    }
  }
  limit.reset();
  EXPECT_TRUE(accepted.empty()) << "written under a 1 KiB limit: " << accepted.front();
  EXPECT_TRUE(folderEntries(dir).empty()) << folderEntries(dir).front();
  // Without the limit the same writes succeed.
  idvr::writeImage(dir / "whole.exr", image);
  EXPECT_EQ(folderEntries(dir), std::vector<std::string>{"whole.exr"});
}

TEST(ImageIo, AovsAreNamedFloatChannelsAfterRgba) {
  const fs::path dir = freshDir("aovs");
  const fs::path path = dir / "aovs.exr";
  Image image(3, 2);
  for (int i = 0; i < 6; ++i) image.pixels()[i] = glm::vec4(0.1f * i, 0.2f, -0.3f, 0.5f + i);
  std::vector<idvr::Channel> channels(2);
  channels[0] = {"footprint.tumour.coverage", 3, 2, {0.0f, 0.25f, 0.5f, 0.75f, 1.0f, 1e-20f}};
  channels[1] = {"depth", 3, 2, {10.0f, 11.0f, 12.0f, -1.0f, 1e6f, 0.333f}};
  idvr::writeAovs(path, image, channels);
  EXPECT_EQ(folderEntries(dir), std::vector<std::string>{"aovs.exr"});

  OIIO::ImageSpec spec;
  const auto data = readRaw<float>(path, OIIO::TypeDesc::FLOAT, &spec);
  ASSERT_EQ(spec.nchannels, 6);
  EXPECT_EQ(spec.format, OIIO::TypeDesc::FLOAT);
  // OpenEXR keeps channels sorted by name, so look each one up by name.
  std::map<std::string, int> index;
  for (int c = 0; c < spec.nchannels; ++c) index[spec.channelnames[c]] = c;
  ASSERT_EQ(index.size(), 6u);
  for (const char* name : {"R", "G", "B", "A", "footprint.tumour.coverage", "depth"})
    ASSERT_TRUE(index.count(name)) << name;
  const char* rgba[4] = {"R", "G", "B", "A"};
  for (int i = 0; i < 6; ++i) {
    for (int c = 0; c < 4; ++c)
      EXPECT_EQ(data[i * 6 + index[rgba[c]]], image.pixels()[i][c]) << "pixel " << i << rgba[c];
    for (const auto& channel : channels)
      EXPECT_EQ(data[i * 6 + index[channel.name]], channel.values[i]) << channel.name << " " << i;
  }
  // readImage picks the colour channels by name out of the multi-channel file.
  const Image back = idvr::readImage(path);
  EXPECT_EQ(std::memcmp(back.pixels().data(), image.pixels().data(), 6 * sizeof(glm::vec4)), 0);
}

TEST(ImageIo, AovErrorsNameTheChannelAndWriteNothing) {
  const fs::path dir = freshDir("aov_errors");
  const Image image(3, 2);
  const idvr::Channel good{"good", 3, 2, std::vector<float>(6, 1.0f)};
  const idvr::Channel wrongSize{"coverage", 2, 2, std::vector<float>(4, 1.0f)};
  const idvr::Channel shortValues{"coverage", 3, 2, std::vector<float>(5, 1.0f)};
  try {
    idvr::writeAovs(dir / "a.exr", image, {good, wrongSize});
    FAIL() << "accepted a 2x2 channel for a 3x2 image";
  } catch (const InputError& error) {
    EXPECT_EQ(error.file(), (dir / "a.exr").string());
    EXPECT_EQ(error.field(), "coverage");
  }
  EXPECT_THROW(idvr::writeAovs(dir / "b.exr", image, {shortValues}), InputError);
  EXPECT_THROW(idvr::writeAovs(dir / "c.exr", image, {good, good}), InputError);
  EXPECT_THROW(idvr::writeAovs(dir / "d.exr", image, {{"A", 3, 2, std::vector<float>(6)}}),
               InputError);
  EXPECT_THROW(idvr::writeAovs(dir / "e.exr", image, {{"", 3, 2, std::vector<float>(6)}}),
               InputError);
  EXPECT_THROW(idvr::writeAovs(dir / "f.png", image, {good}), InputError);
  EXPECT_THROW(idvr::writeAovs(dir / "missing" / "g.exr", image, {good}), InputError);
  EXPECT_TRUE(folderEntries(dir).empty());
}

TEST(ImageIo, GreyImagesReadAsEqualChannels) {
  const fs::path dir = freshDir("grey");
  for (int channelCount : {1, 2}) {
    const fs::path path = dir / ("grey" + std::to_string(channelCount) + ".png");
    const std::vector<std::uint8_t> bytes =
        channelCount == 1 ? std::vector<std::uint8_t>{0, 128, 255}
                          : std::vector<std::uint8_t>{0, 255, 128, 51, 255, 0};
    {
      auto out = OIIO::ImageOutput::create(path.string());
      ASSERT_TRUE(out);
      OIIO::ImageSpec spec(3, 1, channelCount, OIIO::TypeDesc::UINT8);
      if (channelCount == 2) {
        spec.alpha_channel = 1;
        spec.attribute("oiio:UnassociatedAlpha", 1);
      }
      ASSERT_TRUE(out->open(path.string(), spec));
      ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, bytes.data()));
      ASSERT_TRUE(out->close());
    }
    const Image back = idvr::readImage(path);
    ASSERT_EQ(back.width(), 3);
    ASSERT_EQ(back.height(), 1);
    for (int x = 0; x < 3; ++x) {
      const glm::vec4 p = back.at(x, 0);
      const double grey = bytes[x * channelCount] / 255.0;
      EXPECT_NEAR(srgbFromLinear(p.r), grey, 1e-5) << x;
      EXPECT_EQ(p.r, p.g);
      EXPECT_EQ(p.r, p.b);
      EXPECT_FLOAT_EQ(p.a, channelCount == 1 ? 1.0f : bytes[x * 2 + 1] / 255.0f) << x;
    }
  }
}

TEST(ImageIo, UnreadableFilesAreInputErrors) {
  const fs::path dir = freshDir("unreadable");
  EXPECT_THROW(idvr::readImage(dir / "absent.png"), InputError);
  const fs::path garbage = dir / "garbage.png";
  std::ofstream(garbage) << "this is not a PNG file";
  try {
    idvr::readImage(garbage);
    FAIL() << "read garbage as an image";
  } catch (const InputError& error) {
    EXPECT_EQ(error.file(), garbage.string());
  }
  EXPECT_THROW(idvr::readImage(dir), InputError);  // a folder
}

// A PNG cut short inside the CRC of its last chunk (IEND) is truncated, and said so, in
// one line, before OpenImageIO's reader sees it.
TEST(ImageIo, APngCutInsideItsLastCrcIsTruncated) {
  const fs::path dir = testOutputDir("image_io/cut_crc");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path path = dir / "cut.png";
  idvr::Image image(3, 2);
  for (auto& p : image.pixels()) p = glm::vec4(0.5f, 0.25f, 0.125f, 1.0f);
  idvr::writeImage(path, image);
  fs::resize_file(path, fs::file_size(path) - 2);  // two of IEND's four CRC bytes gone
  try {
    idvr::readImage(path);
    FAIL() << "read a PNG whose IEND chunk is cut short";
  } catch (const idvr::InputError& e) {
    EXPECT_EQ(e.file(), path.string());
    EXPECT_NE(std::string(e.what()).find("truncated: its chunk 'IEND'"), std::string::npos)
        << e.what();
  }
}
