// Helpers shared by the volume IO tests (kept local so that tests/io does not depend on
// tests/support).
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "idvr/error.hpp"
#include "idvr/volume.hpp"
#include "idvr/volume_io.hpp"

namespace idvr::iotest {

namespace fs = std::filesystem;

// A fresh folder per test, removed afterwards.
class TempFolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "." + info->name();
    for (char& c : name) {
      if (c == '/') c = '_';  // parameterised tests have '/' in their names
    }
    folder_ = fs::path(IDVR_TEST_OUTPUT_DIR) / "io" / name;
    fs::remove_all(folder_);
    fs::create_directories(folder_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(folder_);
  }
  fs::path folder_;
};

inline fs::path dataDir() { return fs::path(IDVR_DATA_DIR); }

// Runs readVolume(path, options) and expects an InputError naming `path` (and `field`, when
// given); returns its message, or "" after a test failure.
inline std::string readErrorOf(const fs::path& path, const VolumeReadOptions& options = {},
                               const std::string* field = nullptr) {
  try {
    readVolume(path, options);
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path.string()) << e.what();
    if (field) {
      EXPECT_EQ(e.field(), *field) << e.what();
    }
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an InputError: " << e.what();
    return "";
  }
  ADD_FAILURE() << "no error for " << path;
  return "";
}

inline bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

#define IDVR_REQUIRE_PATH(p)                                               \
  do {                                                                     \
    if (!std::filesystem::exists(p)) GTEST_SKIP() << "no data at " << (p); \
  } while (0)

inline void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline void writeBytes(const fs::path& path, std::size_t count, char value = 0) {
  std::ofstream out(path, std::ios::binary);
  std::string bytes(count, value);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

// A placement with unequal spacing, a rotation about z and an offset origin, so that a reader
// that drops or transposes any part of it is caught.
inline Grid placedGrid(std::array<int, 3> dims) {
  Grid grid;
  grid.dims = dims;
  grid.spacing = glm::dvec3(0.5, 1.25, 2.0);
  const double angle = 0.5235987755982988;  // 30 degrees
  const glm::dmat3 direction(glm::dvec3(std::cos(angle), std::sin(angle), 0.0),
                             glm::dvec3(-std::sin(angle), std::cos(angle), 0.0),
                             glm::dvec3(0.0, 0.0, 1.0));
  grid.indexToWorld = glm::dmat4(1.0);
  for (int c = 0; c < 3; ++c) {
    for (int r = 0; r < 3; ++r) grid.indexToWorld[c][r] = direction[c][r] * grid.spacing[c];
  }
  grid.indexToWorld[3] = glm::dvec4(-12.5, 7.25, 30.0, 1.0);
  return grid;
}

inline void expectMatricesNear(const glm::dmat4& a, const glm::dmat4& b, double tolerance) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      EXPECT_NEAR(a[c][r], b[c][r], tolerance) << "element [" << c << "][" << r << "]";
    }
  }
}

}  // namespace idvr::iotest
