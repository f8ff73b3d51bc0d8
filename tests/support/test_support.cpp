#include "support/test_support.hpp"

#include <sys/resource.h>

#include <csignal>
#include <cstdlib>
#include <iostream>
#include <stdexcept>

#include <gtest/gtest.h>
#include <hwy/highway.h>

namespace idvr::test {

namespace {
constexpr std::uint32_t kDefaultSeed = 20240611u;
}

std::filesystem::path dataDir() {
  if (const char* overridden = std::getenv("IDVR_DATA"); overridden && *overridden)
    return std::filesystem::path(overridden);
  return std::filesystem::path(IDVR_DATA_DIR);
}

bool haveData(const std::string& sub) {
  std::error_code ec;
  return std::filesystem::exists(dataDir() / sub, ec);
}

std::filesystem::path testOutputDir(const std::string& testName) {
  std::string safe = testName.empty() ? std::string("unnamed") : testName;
  for (char& c : safe)
    if (c == '/' || c == '\\' || c == ':' || c == ' ') c = '_';
  const std::filesystem::path dir = std::filesystem::path(IDVR_TEST_OUTPUT_DIR) / safe;
  std::filesystem::create_directories(dir);
  return dir;
}

void writeComparisonImages(const std::string& name, const idvr::Image& ref,
                           const idvr::Image& test) {
  const std::filesystem::path dir = testOutputDir(name);
  const std::filesystem::path refPath = dir / "ref.png";
  const std::filesystem::path testPath = dir / "test.png";
  idvr::writeImage(refPath, ref);
  idvr::writeImage(testPath, test);
  std::cout << "comparison images for " << name << ":\n  ref:  " << refPath.string()
            << "\n  test: " << testPath.string() << "\n";
  if (ref.width() == test.width() && ref.height() == test.height()) {
    const std::filesystem::path diffPath = dir / "diff.png";
    idvr::writeImage(diffPath, idvr::differenceImage(ref, test));
    std::cout << "  diff: " << diffPath.string() << "\n";
  } else {
    std::cout << "  (no diff: sizes differ)\n";
  }
}

std::uint32_t testSeed() {
  std::uint32_t seed = kDefaultSeed;
  if (const char* text = std::getenv("IDVR_TEST_SEED"); text && *text) {
    char* end = nullptr;
    const unsigned long long parsed = std::strtoull(text, &end, 10);
    if (*end != '\0' || parsed > 0xffffffffull)
      throw std::invalid_argument(std::string("IDVR_TEST_SEED is not a 32-bit decimal: ") + text);
    seed = std::uint32_t(parsed);
  }
  std::cout << "seed=" << seed << std::endl;
  ::testing::Test::RecordProperty("seed", std::to_string(seed));
  return seed;
}

int forEachHighwayTarget(const std::function<void(std::int64_t target)>& body) {
  int ran = 0;
  for (const std::int64_t target : {std::int64_t(HWY_EMU128), std::int64_t(HWY_SSE4),
                                    std::int64_t(HWY_AVX2), std::int64_t(HWY_AVX3)}) {
    hwy::SetSupportedTargetsForTest(0);
    if (!(hwy::SupportedTargets() & target)) continue;
    hwy::SetSupportedTargetsForTest(target | HWY_EMU128);
    body(target);
    ++ran;
  }
  hwy::SetSupportedTargetsForTest(0);
  return ran;
}

FileSizeLimit::FileSizeLimit(std::uint64_t bytes) {
  rlimit limit{};
  if (getrlimit(RLIMIT_FSIZE, &limit) != 0) return;
  previousCurrent_ = limit.rlim_cur;
  previousMaximum_ = limit.rlim_max;
  previousHandler_ = std::signal(SIGXFSZ, SIG_IGN);  // a failed write, not a signal
  limit.rlim_cur = rlim_t(bytes);
  active_ = setrlimit(RLIMIT_FSIZE, &limit) == 0;
}

FileSizeLimit::~FileSizeLimit() {
  rlimit limit{};
  limit.rlim_cur = rlim_t(previousCurrent_);
  limit.rlim_max = rlim_t(previousMaximum_);
  setrlimit(RLIMIT_FSIZE, &limit);
  std::signal(SIGXFSZ, previousHandler_);
}

}  // namespace idvr::test
