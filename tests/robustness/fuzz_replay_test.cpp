// Replays every fuzz seed and every crash the fuzzers once found (tests/fuzz/corpus/<target>/,
// tests/fuzz/regressions/<target>/) through the fuzz targets' own bodies, so these inputs are
// checked in every build and not only in the clang fuzz build. A body aborts when a reader breaks
// its promise; any exception but InputError escapes and fails the test.
#include <filesystem>
#include <fstream>
#include <iterator>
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

}  // namespace
