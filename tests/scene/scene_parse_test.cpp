#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <optional>

#include "idvr/scene_io.hpp"
#include "scene_test_helpers.hpp"

namespace idvr::scenetest {
namespace {

// Sets an environment variable for the scope of a test and restores it afterwards.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value)
      setenv(name, value, 1);
    else
      unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_)
      setenv(name_, old_->c_str(), 1);
    else
      unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

using SceneParse = SceneFileTest;

TEST_F(SceneParse, CompleteSceneParsesIntoTheExpectedStructures) {
  writeText(folder_ / "presets.json", R"([{"Name": "Blue Red",
      "RGBPoints": [0, 0, 0, 1, 1, 1, 0, 0]}])");
  const Json scene = Json::parse(R"({
    "version": 1,
    "volumes": {
      "t1": {"path": "t1.raw",
             "raw": {"dims": [8, 8, 8], "type": "uint8", "spacing": [1, 1, 1],
                     "endian": "little", "header_bytes": 0}},
      "seg": {"path": "seg.raw", "role": "labels", "raw": {"dims": [8, 8, 8], "type": "uint8"}}
    },
    "objects": [
      {"name": "left", "importance": 10,
       "region": {"labels": {"volume": "seg", "values": [1, 3]}},
       "field": "t1",
       "transfer_function": {"points": [[0, 1, 0, 0, 0], [10, 1, 1, 0, 0.5], [28, 1, 1, 1, 1]]},
       "shading": false, "style": "contour",
       "contour": {"sharpness": 4, "gradient_low": 0.5, "gradient_high": 2, "colour": [1, 0.5, 0]},
       "sparseness": {"scheme": "screen-door", "period": 3, "minimum": 0.1}},
      {"name": "bright", "importance": 2.5,
       "region": {"value_range": [{"volume": "t1", "min": 10, "max": 20}]},
       "transfer_function": {"preset": "presets.json", "name": "Blue Red", "range": [0, 100],
                             "opacity": [[0, 0], [100, 1]]},
       "style": "mip",
       "sparseness": {"scheme": "style", "style": "xray", "saturation": true}},
      {"name": "tube", "importance": 3,
       "region": {"proxy": {"cylinder": {"base": [1, 1, 1], "top": [1, 1, 6], "radius": 1.5},
                            "tolerance": 0.05,
                            "keyframes": [{"time": 0}, {"time": 2, "translate": [2, 0, 0],
                                           "rotate": [0, 0, 10], "scale": [1, 1, 2]}]}},
       "transfer_function": {"points": [[0, 0, 1, 0, 1]]},
       "sparseness": {"scheme": "thinning"}},
      {"name": "cube", "region": {"proxy": {"box": {"min": [0, 0, 0], "max": [2, 2, 2]}}},
       "transfer_function": {"points": [[0, 0, 1, 0, 1]]}}
    ],
    "rest": {"field": "t1", "importance": 0.5, "transfer_function": {"points": [[0, 1, 1, 1, 0.1]]},
             "style": "xray", "sparseness": {"scheme": "opacity"}},
    "times": [0, 1, 2],
    "camera": {"projection": "orthographic", "eye": [3.5, -20, 3.5], "target": [3.5, 3.5, 3.5],
               "up": [0, 0, 1], "height": 12},
    "lights": [{"type": "headlight"},
               {"type": "directional", "direction": [0, 0, -2], "colour": [0.5, 0.5, 0.5]}],
    "render": {"width": 320, "height": 200, "sample_distance": 0.25, "opacity_unit_distance": 2,
               "early_termination": 0.95, "background": [0.1, 0.2, 0.3],
               "shading": {"ambient": 0.1, "diffuse": 0.6, "specular": 0.3, "shininess": 16}},
    "compositing": {"mode": "aimc-image", "slope": 2, "chamfer": "3-4", "dilation": 3,
                    "smoothing": 2}
  })");
  const Scene s = parse(scene);

  EXPECT_EQ(s.file, scenePath_);
  ASSERT_EQ(s.volumes.size(), 2u);
  EXPECT_EQ(s.volumes[0].name, "t1");  // file order is kept
  EXPECT_EQ(s.volumes[0].role, VolumeRole::Field);
  EXPECT_EQ(s.volumes[1].name, "seg");
  EXPECT_EQ(s.volumes[1].role, VolumeRole::Labels);
  ASSERT_EQ(s.volumes[0].steps.size(), 1u);
  EXPECT_EQ(s.grid().dims, (std::array<int, 3>{8, 8, 8}));
  EXPECT_EQ(s.volumes[0].at(2).value(1, 2, 3), 1 + 4 + 12);
  EXPECT_EQ(s.volumes[1].at(0).value(5, 0, 0), 2);
  EXPECT_EQ(s.times, (std::vector<double>{0, 1, 2}));
  EXPECT_EQ(s.stepCount(), 3);

  ASSERT_EQ(s.objects.size(), 5u);
  const Object& left = s.objects[0];
  EXPECT_EQ(left.name, "left");
  EXPECT_EQ(left.importance, 10.0);
  const auto& labels = std::get<LabelRegion>(left.region);
  EXPECT_EQ(labels.volume, 1);
  EXPECT_EQ(labels.labels, (std::vector<int>{1, 3}));
  EXPECT_EQ(left.appearance.field, 0);
  ASSERT_EQ(left.appearance.transferFunction.points().size(), 3u);
  EXPECT_FLOAT_EQ(left.appearance.transferFunction.evaluate(5).a, 0.25f);
  EXPECT_FALSE(left.appearance.shading);
  EXPECT_EQ(left.appearance.style, LocalStyle::Contour);
  EXPECT_EQ(left.appearance.contour.sharpness, 4.0f);
  EXPECT_EQ(left.appearance.contour.gradientLow, 0.5f);
  EXPECT_EQ(left.appearance.contour.gradientHigh, 2.0f);
  EXPECT_EQ(left.appearance.contour.colour, glm::vec3(1, 0.5f, 0));
  EXPECT_EQ(left.sparseness.scheme, SparsenessScheme::ScreenDoor);
  EXPECT_EQ(left.sparseness.screenDoorPeriod, 3);
  EXPECT_FLOAT_EQ(left.sparseness.minimum, 0.1f);

  const Object& bright = s.objects[1];
  const auto& ranges = std::get<ValueRangeRegion>(bright.region).ranges;
  ASSERT_EQ(ranges.size(), 1u);
  EXPECT_EQ(ranges[0].volume, 0);
  EXPECT_EQ(ranges[0].lo, 10.0f);
  EXPECT_EQ(ranges[0].hi, 20.0f);
  EXPECT_EQ(bright.appearance.field, 0);  // the default: the first field volume
  const glm::vec4 mid = bright.appearance.transferFunction.evaluate(50.0f);
  EXPECT_NEAR(mid.r, 0.5f, 1e-6f);
  EXPECT_NEAR(mid.b, 0.5f, 1e-6f);
  EXPECT_NEAR(mid.a, 0.5f, 1e-6f);
  EXPECT_EQ(bright.appearance.style, LocalStyle::Mip);
  EXPECT_EQ(bright.sparseness.scheme, SparsenessScheme::Style);
  EXPECT_EQ(bright.sparseness.sparseStyle, LocalStyle::Xray);
  EXPECT_TRUE(bright.sparseness.saturation);

  const auto& tube = std::get<ProxyRegion>(s.objects[2].region);
  EXPECT_FALSE(tube.mesh.empty());
  EXPECT_EQ(tube.description, "cylinder r=1.5");
  ASSERT_EQ(tube.keyframes.size(), 2u);
  EXPECT_EQ(tube.keyframes[1].translate, glm::dvec3(2, 0, 0));
  EXPECT_EQ(tube.keyframes[1].rotateDegrees, glm::dvec3(0, 0, 10));
  EXPECT_EQ(tube.keyframes[1].scale, glm::dvec3(1, 1, 2));
  EXPECT_EQ(tube.keyframes[0].scale, glm::dvec3(1, 1, 1));
  for (const glm::dvec3& v : tube.mesh.vertices) {
    EXPECT_GE(v.z, 1.0 - 1e-9);
    EXPECT_LE(v.z, 6.0 + 1e-9);
    EXPECT_LE(glm::length(glm::dvec2(v.x - 1, v.y - 1)), 1.5 + 1e-9);
  }
  EXPECT_EQ(s.objects[2].sparseness.scheme, SparsenessScheme::Thinning);
  EXPECT_EQ(s.objects[3].importance, 1.0);  // default importance
  EXPECT_EQ(std::get<ProxyRegion>(s.objects[3].region).description, "box");

  const Object& rest = s.objects[4];
  EXPECT_TRUE(rest.isRest());
  EXPECT_EQ(rest.name, "rest");
  EXPECT_EQ(rest.importance, 0.5);
  EXPECT_EQ(rest.appearance.style, LocalStyle::Xray);
  EXPECT_EQ(rest.sparseness.scheme, SparsenessScheme::Opacity);
  EXPECT_EQ(s.findObject("tube"), 2);

  EXPECT_EQ(s.camera.projection, Projection::Orthographic);
  EXPECT_EQ(s.camera.eye, glm::dvec3(3.5, -20, 3.5));
  EXPECT_EQ(s.camera.target, glm::dvec3(3.5, 3.5, 3.5));
  EXPECT_EQ(s.camera.up, glm::dvec3(0, 0, 1));
  EXPECT_EQ(s.camera.orthoHeight, 12.0);
  EXPECT_EQ(s.orbit.distance, 0.0);  // an explicit camera: orbits start from it

  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_TRUE(s.lights[0].headlight);
  EXPECT_FALSE(s.lights[1].headlight);
  EXPECT_EQ(s.lights[1].direction, glm::dvec3(0, 0, -1));
  EXPECT_EQ(s.lights[1].colour, glm::vec3(0.5f));

  EXPECT_EQ(s.render.width, 320);
  EXPECT_EQ(s.render.height, 200);
  EXPECT_EQ(s.render.sampleDistance, 0.25);
  EXPECT_EQ(s.render.opacityUnitDistance, 2.0);
  EXPECT_EQ(s.render.earlyTermination, 0.95);
  EXPECT_EQ(s.render.background, glm::vec3(0.1f, 0.2f, 0.3f));
  EXPECT_EQ(s.render.shading.ambient, 0.1f);
  EXPECT_EQ(s.render.shading.shininess, 16.0f);
  EXPECT_EQ(s.effectiveSampleDistance(), 0.25);

  EXPECT_EQ(s.compositing.mode, CompositingMode::AimcImage);
  EXPECT_EQ(s.compositing.countersinkSlope, 2.0);
  EXPECT_EQ(s.compositing.chamferMask, ChamferMask::ThreeFour);
  EXPECT_EQ(s.compositing.footprintDilationPixels, 3.0);
  EXPECT_EQ(s.compositing.footprintSmoothingPixels, 2.0);
}

TEST_F(SceneParse, DefaultsWithoutOptionalSections) {
  Json scene = baseScene();
  scene.erase("rest");
  const Scene s = parse(scene);
  ASSERT_EQ(s.objects.size(), 3u);
  EXPECT_TRUE(s.objects.back().isRest());
  EXPECT_TRUE(s.objects.back().appearance.transferFunction.empty());  // invisible rest
  EXPECT_EQ(s.objects.back().importance, 1.0);
  EXPECT_EQ(s.times, std::vector<double>{0.0});
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_TRUE(s.lights[0].headlight);
  EXPECT_EQ(s.render.width, 512);
  EXPECT_EQ(s.render.height, 512);
  EXPECT_EQ(s.compositing.mode, CompositingMode::Dvr);
  EXPECT_EQ(s.effectiveSampleDistance(), 0.5);
  EXPECT_EQ(s.effectiveOpacityUnitDistance(), 1.0);

  // Default camera: an orbit at azimuth 0, elevation 0 from the front, 2.5 bounding radii away.
  const glm::dvec3 centre(3.5, 3.5, 3.5);
  const double radius = std::sqrt(3.0) * 4.0;
  EXPECT_EQ(s.camera.projection, Projection::Perspective);
  EXPECT_EQ(s.camera.fovYDegrees, 30.0);
  EXPECT_NEAR(glm::length(s.camera.target - centre), 0.0, 1e-12);
  const glm::dvec3 offset = s.camera.eye - centre;
  EXPECT_NEAR(offset.x, 0.0, 1e-9);
  EXPECT_NEAR(offset.y, -2.5 * radius, 1e-9);
  EXPECT_NEAR(offset.z, 0.0, 1e-9);
  EXPECT_NEAR(s.orbit.distance, 2.5 * radius, 1e-9);
  EXPECT_EQ(s.orbit.up, glm::dvec3(0, 0, 1));
  EXPECT_EQ(s.orbit.front, glm::dvec3(0, -1, 0));
}

TEST_F(SceneParse, OrbitCameraTurnsAboutTheGridCentre) {
  Json scene = baseScene();
  scene["camera"] = Json::parse(R"({"orbit": {"azimuth": 90, "elevation": 0, "distance": 40},
                                   "fov": 20})");
  const Scene s = parse(scene);
  const glm::dvec3 offset = s.camera.eye - glm::dvec3(3.5);
  EXPECT_NEAR(offset.x, 40.0, 1e-9);
  EXPECT_NEAR(offset.y, 0.0, 1e-9);
  EXPECT_NEAR(offset.z, 0.0, 1e-9);
  EXPECT_EQ(s.camera.fovYDegrees, 20.0);
  EXPECT_EQ(s.orbit.distance, 40.0);
}

TEST_F(SceneParse, CommentsAreAllowed) {
  const std::string text = "// a scene\n" + baseScene().dump(2);
  const Scene s = parseScene(text, scenePath_);
  EXPECT_EQ(s.objects.size(), 3u);
}

TEST_F(SceneParse, TimeSeriesFromPathsAndPattern) {
  for (int s = 0; s < 3; ++s)
    writeBytes(folder_ / ("step" + std::string(s < 10 ? "0" : "") + std::to_string(s + 1) + ".raw"),
               std::vector<std::uint8_t>(512, std::uint8_t(10 * s)));
  Json scene = baseScene();
  scene["volumes"]["t1"] = Json::parse(R"({"path": "step%02d.raw", "steps": 3, "first": 1,
      "raw": {"dims": [8, 8, 8], "type": "uint8"}})");
  scene["volumes"]["t1b"] = Json::parse(R"({"paths": ["step03.raw", "step02.raw", "step01.raw"],
      "raw": {"dims": [8, 8, 8], "type": "uint8"}})");
  const Scene s = parse(scene);
  ASSERT_EQ(s.volumes[0].steps.size(), 3u);
  EXPECT_EQ(s.stepCount(), 3);
  EXPECT_EQ(s.times, (std::vector<double>{0, 1, 2}));
  EXPECT_EQ(s.volumes[0].at(0).value(0, 0, 0), 0.0f);
  EXPECT_EQ(s.volumes[0].at(2).value(0, 0, 0), 20.0f);
  EXPECT_EQ(s.volumes[2].at(0).value(0, 0, 0), 20.0f);
  EXPECT_EQ(s.volumes[1].steps.size(), 1u);  // the static label volume serves every step
  EXPECT_EQ(&s.volumes[1].at(2), &s.volumes[1].at(0));
}

// printf's rules: %3d pads with spaces, %03d with zeros, %d not at all; %% is a percent sign.
TEST_F(SceneParse, TimeSeriesPatternsPadAsPrintfDoes) {
  for (const std::string name :
       {"a  1%.raw", "a  2%.raw", "b001.raw", "b002.raw", "c1.raw", "c2.raw"})
    writeBytes(folder_ / name, std::vector<std::uint8_t>(512, std::uint8_t(name[0])));
  Json scene = baseScene();
  scene["volumes"]["t1"] = Json::parse(R"({"path": "a%3d%%.raw", "steps": 2, "first": 1,
      "raw": {"dims": [8, 8, 8], "type": "uint8"}})");
  scene["volumes"]["t1b"] = Json::parse(R"({"path": "b%03d.raw", "steps": 2, "first": 1,
      "raw": {"dims": [8, 8, 8], "type": "uint8"}})");
  scene["volumes"]["t1c"] = Json::parse(R"({"path": "c%d.raw", "steps": 2, "first": 1,
      "raw": {"dims": [8, 8, 8], "type": "uint8"}})");
  const Scene s = parse(scene);
  ASSERT_EQ(s.volumes.size(), 4u);
  for (std::size_t v : {0u, 2u, 3u}) {
    ASSERT_EQ(s.volumes[v].steps.size(), 2u) << s.volumes[v].name;
    EXPECT_EQ(fs::path(s.volumes[v].steps[1]->sourcePath).filename().string(),
              std::string(v == 0   ? "a  2%.raw"
                          : v == 2 ? "b002.raw"
                                   : "c2.raw"));
  }
}

TEST_F(SceneParse, DataPrefixUsesOptionsThenEnvironmentThenSceneKey) {
  const fs::path data = folder_ / "data";
  fs::create_directories(data / "sub");
  writeBytes(data / "t1.raw", rampVolume(8, 8, 8));
  writeBytes(data / "sub" / "seg.raw", halfLabels(8, 8, 8));
  Json scene = baseScene();
  scene["volumes"]["t1"]["path"] = "${data}/t1.raw";
  scene["volumes"]["seg"]["path"] = "${data}/sub/seg.raw";

  {  // the scene's own "data", relative to the scene's folder
    ScopedEnv env("IDVR_DATA", nullptr);
    Json local = scene;
    local["data"] = "data";
    const Scene s = parse(local);
    EXPECT_EQ(fs::path(s.volumes[0].steps[0]->sourcePath), folder_ / "data" / "t1.raw");
  }
  {  // IDVR_DATA overrides the scene's "data"
    ScopedEnv env("IDVR_DATA", data.string().c_str());
    Json local = scene;
    local["data"] = "no-such-folder";
    const Scene s = parse(local);
    EXPECT_EQ(fs::path(s.volumes[1].steps[0]->sourcePath), data / "sub" / "seg.raw");
  }
  {  // SceneLoadOptions::dataDir overrides IDVR_DATA
    ScopedEnv env("IDVR_DATA", "/no/such/folder");
    SceneLoadOptions options;
    options.dataDir = data;
    const Scene s = parse(scene, options);
    EXPECT_EQ(fs::path(s.volumes[0].steps[0]->sourcePath), data / "t1.raw");
  }
  {  // and a wrong data folder fails naming the resolved file and the JSON path
    ScopedEnv env("IDVR_DATA", "/no/such/folder");
    try {
      parse(scene);
      FAIL() << "no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "/volumes/t1/path");
      EXPECT_NE(std::string(e.what()).find("/no/such/folder/t1.raw"), std::string::npos)
          << e.what();
    }
  }
}

TEST_F(SceneParse, ReadVolumesFalseValidatesWithoutReading) {
  Json scene = baseScene();
  scene["volumes"]["t1"]["path"] = "does-not-exist.raw";
  SceneLoadOptions options;
  options.readVolumes = false;
  const Scene s = parse(scene, options);
  EXPECT_TRUE(s.volumes[0].steps.empty());
  EXPECT_EQ(s.objects.size(), 3u);
  EXPECT_THROW(parse(scene), InputError);
}

TEST_F(SceneParse, LoadSceneReadsTheFile) {
  writeText(scenePath_, baseScene().dump(2));
  const Scene s = loadScene(scenePath_);
  EXPECT_EQ(s.objects.size(), 3u);
  try {
    loadScene(folder_ / "missing.json");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), (folder_ / "missing.json").string());
  }
}

TEST_F(SceneParse, CheckedInTestScenesLoad) {
  const fs::path scenes = fs::path(IDVR_SOURCE_DIR) / "tests/data/scenes";
  writeBytes(folder_ / "ramp.raw", rampVolume(8, 8, 8));
  SceneLoadOptions options;
  options.dataDir = folder_;
  const Scene s = loadScene(scenes / "minimal.json", options);
  ASSERT_EQ(s.objects.size(), 2u);
  EXPECT_EQ(s.objects[0].name, "bright");
  EXPECT_EQ(s.compositing.mode, CompositingMode::MimpCylindrical);
  try {
    loadScene(scenes / "typo.json", options);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "/objects/0/importanse");
    EXPECT_NE(std::string(e.what()).find("did you mean 'importance'?"), std::string::npos);
  }
}

TEST(DefaultExample, LoadsOnDebianMricronData) {
  const fs::path t1 = "/usr/share/mricron/templates/ch2.nii.gz";
  const fs::path aal = "/usr/share/mricron/templates/aal.nii.gz";
  if (!fs::exists(t1) || !fs::exists(aal)) GTEST_SKIP() << "mricron-data is not installed";
  const Scene s = loadScene(fs::path(IDVR_SOURCE_DIR) / "examples/default.json");
  EXPECT_EQ(s.grid().dims, (std::array<int, 3>{181, 217, 181}));
  ASSERT_EQ(s.objects.size(), 2u);
  EXPECT_EQ(s.objects[0].name, "hippocampus-amygdala");
  EXPECT_EQ(s.objects[0].importance, 10.0);
  EXPECT_EQ(std::get<LabelRegion>(s.objects[0].region).labels, (std::vector<int>{37, 38, 41, 42}));
  EXPECT_TRUE(s.objects[1].isRest());
  EXPECT_EQ(s.compositing.mode, CompositingMode::MimpConical);
  EXPECT_EQ(s.render.width, 512);
  // The regions' T1 values (25..120 in Colin27) are visible under the object's function.
  EXPECT_GT(s.objects[0].appearance.transferFunction.maxOpacity(40.0f, 120.0f), 0.5f);
}

}  // namespace
}  // namespace idvr::scenetest
