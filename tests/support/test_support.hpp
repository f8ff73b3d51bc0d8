// Helpers shared by the test executables: where the real data is, where a test may write, a
// printed seed for randomised tests, and reference/test/difference pictures for failures.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "idvr/image.hpp"

namespace idvr::test {

// The folder of real volumes: $IDVR_DATA when set, otherwise the IDVR_DATA_DIR the build chose.
std::filesystem::path dataDir();

// True when dataDir()/sub exists, so tests that need a data set can GTEST_SKIP without it.
bool haveData(const std::string& sub);

// A folder for this test's output files under IDVR_TEST_OUTPUT_DIR, created if missing.
// `testName` may contain '/' or other separators; they are replaced.
std::filesystem::path testOutputDir(const std::string& testName);

// Writes <testOutputDir(name)>/ref.png, test.png and diff.png (differenceImage, gain 10) and
// prints their paths, so a failing comparison leaves something to look at.
void writeComparisonImages(const std::string& name, const idvr::Image& ref,
                           const idvr::Image& test);

// The seed for randomised tests: $IDVR_TEST_SEED when set (decimal), otherwise a fixed default.
// Prints "seed=N" and records it as the test property "seed", so a failure can be replayed.
std::uint32_t testSeed();

// Runs body(target) once for each Highway target of EMU128, SSE4, AVX2 and AVX3 that this CPU
// has, with dispatch restricted to that target (EMU128 kept as the fallback), then restores
// normal dispatch. Returns how many ran.
int forEachHighwayTarget(const std::function<void(std::int64_t target)>& body);

// While it lives, files this process writes are cut short at `bytes` (RLIMIT_FSIZE) and SIGXFSZ
// is ignored, so a write past the limit fails as on a full disk instead of killing the test;
// restores both when it goes. `active()` is false when the limit could not be set.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(std::uint64_t bytes);
  ~FileSizeLimit();
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;
  bool active() const { return active_; }

 private:
  std::uint64_t previousCurrent_ = 0, previousMaximum_ = 0;
  void (*previousHandler_)(int) = nullptr;
  bool active_ = false;
};

}  // namespace idvr::test

// The helpers are also reachable unqualified, as the test briefs name them.
using idvr::test::dataDir;
using idvr::test::forEachHighwayTarget;
using idvr::test::haveData;
using idvr::test::testOutputDir;
using idvr::test::testSeed;
using idvr::test::writeComparisonImages;
