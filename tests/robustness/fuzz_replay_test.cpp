// Replays every fuzz seed and every crash the fuzzers once found (tests/fuzz/corpus/<target>/,
// tests/fuzz/regressions/<target>/) through the fuzz targets' own bodies, so these inputs are
// checked in every build and not only in the clang fuzz build. A body aborts when a reader breaks
// its promise; any exception but InputError escapes and fails the test.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fuzz/differential_target.hpp"
#include "fuzz/fuzz_targets.hpp"

namespace fs = std::filesystem;

namespace {

using Body = int (*)(const std::uint8_t*, std::size_t);

struct Target {
  const char* name;
  Body body;
};

const Target kTargets[] = {
    {"scene", idvr::fuzz::fuzzScene},
    {"raw", idvr::fuzz::fuzzRaw},
    {"image_stack", idvr::fuzz::fuzzImageStack},
    {"preset", idvr::fuzz::fuzzPreset},
    {"mesh", idvr::fuzz::fuzzMesh},
    {"nhdr", idvr::fuzz::fuzzNhdr},
    {"render", idvr::fuzz::fuzzRender},
#if defined(IDVR_FUZZ_HAVE_FAST)
    {"differential", idvr::fuzz::fuzzDifferential},
#endif
};

std::vector<fs::path> inputsUnder(const fs::path& folder) {
  std::vector<fs::path> files;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return files;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (entry.is_regular_file() && entry.path().filename().string()[0] != '.') {
      files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::uint8_t> readAll(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void replay(const Target& target, const std::vector<fs::path>& files) {
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    const std::vector<std::uint8_t> bytes = readAll(file);
    try {
      EXPECT_EQ(target.body(bytes.data(), bytes.size()), 0);
    } catch (const std::exception& e) {
      ADD_FAILURE() << target.name << ": " << file << " threw " << typeid(e).name() << ": "
                    << e.what();
    }
  }
}

class FuzzReplay : public ::testing::TestWithParam<Target> {};

TEST_P(FuzzReplay, SeedCorpusIsHandled) {
  const auto files = inputsUnder(fs::path(IDVR_SOURCE_DIR) / "tests/fuzz/corpus" / GetParam().name);
  // An empty corpus would make this test, and the fuzzer's start, prove nothing.
  ASSERT_FALSE(files.empty()) << "no seeds for " << GetParam().name;
  replay(GetParam(), files);
}

TEST_P(FuzzReplay, RegressionInputsAreHandled) {
  replay(GetParam(),
         inputsUnder(fs::path(IDVR_SOURCE_DIR) / "tests/fuzz/regressions" / GetParam().name));
}

INSTANTIATE_TEST_SUITE_P(Targets, FuzzReplay, ::testing::ValuesIn(kTargets),
                         [](const auto& info) { return std::string(info.param.name); });

// The bodies must report a broken promise, not swallow it: an input that the reader accepts
// reaches the checks (a valid seed of each kind reads without error).
TEST(FuzzReplay, ValidSeedsReachTheReaders) {
  const fs::path corpus = fs::path(IDVR_SOURCE_DIR) / "tests/fuzz/corpus";
  const auto raw = readAll(corpus / "raw/u8_2x2x2");
  ASSERT_GE(raw.size(), 4u);
  const fs::path file = idvr::fuzz::freshFolder("check") / "v.raw";
  idvr::fuzz::writeBytes(file, raw.data() + 4, raw.size() - 4);
  idvr::VolumeReadOptions options;
  options.raw = idvr::RawLayout{{2, 2, 2}, idvr::VoxelType::UInt8};
  EXPECT_EQ(idvr::readVolume(file, options).dims(), (std::array<int, 3>{2, 2, 2}));

  const auto mesh = readAll(corpus / "mesh/tet.off");
  const fs::path off = idvr::fuzz::freshFolder("check") / "m.off";
  idvr::fuzz::writeBytes(off, mesh.data() + 1, mesh.size() - 1);
  EXPECT_EQ(idvr::readMesh(off).triangles.size(), 4u);
}

#if defined(IDVR_FUZZ_HAVE_FAST)
std::uint64_t fnv1a(const std::uint8_t* bytes, std::size_t size) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < size; ++i) h = (h ^ bytes[i]) * 1099511628211ull;
  return h;
}

std::shared_ptr<const idvr::Scene> differentialScene(const std::string& regression) {
  const auto bytes =
      readAll(fs::path(IDVR_SOURCE_DIR) / "tests/fuzz/regressions/differential" / regression);
  idvr::fuzz::ByteChoices in(bytes.data(), bytes.size());
  return idvr::fuzz::differential::randomScene(in);
}

// The differential target's regression inputs still make the scenes they were found in (by a
// GCC build): choices added to the generator since are off past an input's end, and every choice
// is sequenced, so that neither a new choice nor the compiler's order of evaluating arguments
// changes an old input's scene. The values are those the inputs gave when they were found.
TEST(DifferentialFuzzScenes, RegressionInputsMakeTheScenesTheyWereFoundIn) {
  using idvr::CompositingMode;
  {
    const auto scene = differentialScene("lit-by-a-rounding-gradient-zero-shading-coefficients");
    const idvr::Volume& field = *scene->volumes[0].steps[0];
    EXPECT_EQ(field.dims(), (std::array<int, 3>{3, 6, 8}));
    EXPECT_EQ(field.type(), idvr::VoxelType::UInt8);
    EXPECT_EQ(fnv1a(field.data<std::uint8_t>(), field.byteCount()), 17231429744238038922ull);
    EXPECT_EQ(scene->objects.size(), 3u);
    EXPECT_EQ(scene->compositing.mode, CompositingMode::Dvr);
    EXPECT_EQ(scene->render.shading.ambient + scene->render.shading.diffuse +
                  scene->render.shading.specular,
              0.0f);
    EXPECT_EQ(scene->render.width * 100 + scene->render.height, 303);
    EXPECT_NEAR(scene->camera.eye.x, -1.2205325398641942, 1e-9);
    EXPECT_NEAR(scene->camera.eye.z, 13.695629973663717, 1e-9);
    EXPECT_NEAR(scene->camera.target.y, -1.2753871976806295, 1e-9);
  }
  {
    const auto scene = differentialScene("contour-past-a-conical-cut-in-zero-voxels");
    ASSERT_EQ(scene->volumes[0].steps.size(), 2u);
    const idvr::Volume& later = *scene->volumes[0].steps[1];
    EXPECT_EQ(later.dims(), (std::array<int, 3>{5, 7, 4}));
    EXPECT_EQ(fnv1a(later.data<std::uint8_t>(), later.byteCount()), 11313563269842647955ull);
    EXPECT_EQ(scene->objects.size(), 4u);
    EXPECT_EQ(scene->objects.back().appearance.style, idvr::LocalStyle::Contour);
    EXPECT_EQ(scene->compositing.mode, CompositingMode::MimpConical);
    EXPECT_NEAR(scene->compositing.countersinkSlope, 2.8256809338521403, 1e-12);
    EXPECT_EQ(scene->render.width * 100 + scene->render.height, 1513);
    EXPECT_NEAR(scene->camera.eye.x, -12.020143058873227, 1e-9);
    EXPECT_NEAR(scene->camera.eye.y, 12.425140854144981, 1e-9);
    EXPECT_NEAR(scene->camera.orthoHeight, 2.5783187359247846, 1e-9);
  }
}
#endif

}  // namespace
