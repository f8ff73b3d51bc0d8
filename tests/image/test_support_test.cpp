// The shared test helpers behave as other suites rely on: env overrides, output folders and the
// comparison pictures written for failing image tests.
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include <gtest/gtest.h>

#include "idvr/image.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;

TEST(TestSupport, SeedComesFromTheEnvironmentOrAFixedDefault) {
  ::unsetenv("IDVR_TEST_SEED");
  const std::uint32_t byDefault = testSeed();
  EXPECT_EQ(testSeed(), byDefault);
  ::setenv("IDVR_TEST_SEED", "12345", 1);
  EXPECT_EQ(testSeed(), 12345u);
  ::setenv("IDVR_TEST_SEED", "12x", 1);
  EXPECT_THROW(testSeed(), std::invalid_argument);
  ::unsetenv("IDVR_TEST_SEED");
}

TEST(TestSupport, DataDirCanBeOverridden) {
  ::unsetenv("IDVR_DATA");
  EXPECT_EQ(dataDir(), fs::path(IDVR_DATA_DIR));
  const fs::path elsewhere = testOutputDir("support_data");
  fs::create_directories(elsewhere / "present");
  ::setenv("IDVR_DATA", elsewhere.c_str(), 1);
  EXPECT_EQ(dataDir(), elsewhere);
  EXPECT_TRUE(haveData("present"));
  EXPECT_FALSE(haveData("absent"));
  ::unsetenv("IDVR_DATA");
}

TEST(TestSupport, ComparisonImagesAreWrittenWithTheirDifference) {
  idvr::Image ref(2, 1), test(2, 1);
  ref.at(0, 0) = test.at(0, 0) = glm::vec4(0.5f, 0.5f, 0.5f, 1.0f);
  ref.at(1, 0) = glm::vec4(0.0f, 0.0f, 0.0f, 1.0f);
  test.at(1, 0) = glm::vec4(0.05f, 0.0f, 0.0f, 1.0f);
  const fs::path dir = testOutputDir("support/comparison images");
  EXPECT_EQ(dir.filename(), "support_comparison_images");
  fs::remove_all(dir);
  writeComparisonImages("support/comparison images", ref, test);
  for (const char* name : {"ref.png", "test.png", "diff.png"})
    EXPECT_TRUE(fs::is_regular_file(dir / name)) << name;
  const idvr::Image diff = idvr::readImage(dir / "diff.png");
  // gain 10: 0.05 -> 0.5 linear in red, nothing elsewhere, opaque.
  EXPECT_NEAR(diff.at(1, 0).r, 0.5f, 0.01f);
  EXPECT_EQ(diff.at(1, 0).g, 0.0f);
  EXPECT_EQ(diff.at(0, 0), glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
}
