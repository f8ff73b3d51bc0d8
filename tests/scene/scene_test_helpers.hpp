// Helpers for the scene tests: a fresh folder with small raw volumes, a complete valid scene as
// JSON to mutate, and a check that parsing fails with an InputError naming file and JSON path.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "idvr/error.hpp"
#include "idvr/scene_io.hpp"

namespace idvr::scenetest {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

inline void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline void writeBytes(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

// Voxel value i + 2j + 4k (a ramp, so the value at a voxel is predictable).
inline std::vector<std::uint8_t> rampVolume(int nx, int ny, int nz) {
  std::vector<std::uint8_t> v;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) v.push_back(std::uint8_t(i + 2 * j + 4 * k));
  return v;
}

// Label 1 for i < nx/2, label 2 otherwise.
inline std::vector<std::uint8_t> halfLabels(int nx, int ny, int nz) {
  std::vector<std::uint8_t> v;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) v.push_back(i < nx / 2 ? 1 : 2);
  return v;
}

inline Json rawLayout(int nx, int ny, int nz) {
  return Json{{"dims", {nx, ny, nz}}, {"type", "uint8"}};
}

class SceneFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "." + info->name();
    for (char& c : name)
      if (c == '/') c = '_';
    folder_ = fs::path(IDVR_TEST_OUTPUT_DIR) / "scene" / name;
    fs::remove_all(folder_);
    fs::create_directories(folder_);
    writeBytes(folder_ / "t1.raw", rampVolume(8, 8, 8));
    writeBytes(folder_ / "seg.raw", halfLabels(8, 8, 8));
    scenePath_ = folder_ / "scene.json";
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(folder_);
  }

  // A small valid scene over t1.raw and seg.raw (8x8x8 uint8, spacing 1).
  static Json baseScene() {
    return Json::parse(R"({
      "version": 1,
      "volumes": {
        "t1": {"path": "t1.raw", "raw": {"dims": [8, 8, 8], "type": "uint8"}},
        "seg": {"path": "seg.raw", "role": "labels", "raw": {"dims": [8, 8, 8], "type": "uint8"}}
      },
      "objects": [
        {"name": "left", "importance": 10,
         "region": {"labels": {"volume": "seg", "values": [1]}},
         "field": "t1",
         "transfer_function": {"points": [[0, 1, 0, 0, 0], [28, 1, 1, 0, 1]]}},
        {"name": "ball", "importance": 5,
         "region": {"proxy": {"sphere": {"centre": [3.5, 3.5, 3.5], "radius": 2}}},
         "transfer_function": {"points": [[0, 0, 0, 1, 0.5]]}}
      ],
      "rest": {"field": "t1", "transfer_function": {"points": [[0, 1, 1, 1, 0.1]]}}
    })");
  }

  Scene parse(const Json& scene, SceneLoadOptions options = {}) const {
    return parseScene(scene.dump(2), scenePath_, options);
  }

  // Parses and expects an InputError at `jsonPath` whose message contains every piece.
  InputError expectError(const Json& scene, const std::string& jsonPath,
                         const std::vector<std::string>& pieces, bool readVolumes = false) const {
    SceneLoadOptions options;
    options.readVolumes = readVolumes;
    return expectErrorText(scene.dump(2), jsonPath, pieces, options);
  }

  InputError expectErrorText(const std::string& text, const std::string& jsonPath,
                             const std::vector<std::string>& pieces,
                             const SceneLoadOptions& options = {}) const {
    try {
      parseScene(text, scenePath_, options);
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(e.file(), scenePath_.string()) << what;
      EXPECT_EQ(e.field(), jsonPath) << what;
      EXPECT_NE(what.find(scenePath_.string()), std::string::npos) << what;
      EXPECT_NE(what.find(jsonPath), std::string::npos) << what;
      for (const std::string& piece : pieces)
        EXPECT_NE(what.find(piece), std::string::npos) << "'" << piece << "' not in: " << what;
      return e;
    }
    ADD_FAILURE() << "no InputError for a scene expected to fail at " << jsonPath;
    return InputError("", "", "");
  }

  fs::path folder_;
  fs::path scenePath_;
};

}  // namespace idvr::scenetest
