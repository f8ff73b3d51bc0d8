// One test per class of scene error: each checks the InputError names the scene file and the
// JSON path, and says what is wrong.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>

#include "idvr/scene_io.hpp"
#include "scene_test_helpers.hpp"

namespace idvr::scenetest {
namespace {

using SceneErrors = SceneFileTest;

TEST_F(SceneErrors, BaseSceneIsValid) {
  const Scene s = parse(baseScene());
  EXPECT_EQ(s.objects.size(), 3u);
}

TEST_F(SceneErrors, MalformedJsonGivesLineAndColumn) {
  const std::string text = "{\n  \"version\": 1,\n  \"volumes\" {}\n}";
  expectErrorText(text, "/volumes", {"line 3, column 13", "expected ':'"});
  // End of input is reported just past the last character.
  expectErrorText("{\"version\": 1,", "/", {"line 1, column 15", "unexpected end of input"});
}

// 100 000 levels of nesting, left open, gave a correct error ("unexpected end of input") whose
// JSON path was 200 KB long. Nesting is limited to 100 levels, and the path shown to 8 segments
// with the depth said.
TEST_F(SceneErrors, DeeplyNestedJsonGivesAShortMessage) {
  const std::size_t levels = 100000;
  std::string objects;
  for (std::size_t k = 0; k < levels; ++k) objects += "{\"version\": ";
  const std::vector<std::string> texts = {std::string(levels, '['), objects,
                                          std::string(levels, '[') + std::string(levels, ']')};
  for (const std::string& text : texts) {
    try {
      parseScene(text, scenePath_, {});
      ADD_FAILURE() << "no InputError for " << levels << " levels";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(e.file(), scenePath_.string()) << what.substr(0, 500);
      EXPECT_LT(what.size(), scenePath_.string().size() + 200) << what.substr(0, 500);
      EXPECT_NE(what.find("nested more than 100 levels deep"), std::string::npos)
          << what.substr(0, 500);
    }
  }
  expectErrorText(texts[0], "/0/0/0/0/0/0/0/0/.../(100 levels)", {"nested more than 100"});
  expectErrorText(texts[1],
                  "/version/version/version/version/version/version/version/version/"
                  ".../(100 levels)",
                  {"nested more than 100"});
  // Within the limit: a path of up to 8 segments is kept whole, a longer one is cut.
  expectErrorText("{\"version\": 1, \"volumes\": [[[[[[[1,]]]]]]]}", "/volumes/0/0/0/0/0/0/1",
                  {"line 1"});
  expectErrorText(std::string(50, '['), "/0/0/0/0/0/0/0/0/.../(50 levels)",
                  {"unexpected end of input"});
}

TEST_F(SceneErrors, OverflowingNumberIsRejectedWhereItIs) {
  Json scene = baseScene();
  scene["objects"][1]["importance"] = 12345;
  std::string text = scene.dump(2);
  text.replace(text.find("12345"), 5, "1e999");
  expectErrorText(text, "/objects/1/importance", {"1e999", "out of range", "line "});
  // In arrays the element index names the value.
  Json json = baseScene();
  json["objects"][0]["transfer_function"]["points"][1][0] = 77777;
  text = json.dump();
  text.replace(text.find("77777"), 5, "1e400");
  expectErrorText(text, "/objects/0/transfer_function/points/1/0", {"out of range"});
}

TEST_F(SceneErrors, DuplicateKeyIsRejected) {
  std::string text = baseScene().dump(2);
  text.replace(text.find("\"importance\": 10"), 16, "\"importance\": 10, \"importance\": 3");
  expectErrorText(text, "/objects/0/importance", {"duplicate key 'importance'"});
}

TEST_F(SceneErrors, UnknownKeySuggestsTheNearest) {
  Json scene = baseScene();
  scene["objects"][1]["importanse"] = scene["objects"][1]["importance"];
  scene["objects"][1].erase("importance");
  expectError(scene, "/objects/1/importanse",
              {"unknown key 'importanse'", "did you mean 'importance'?"});

  scene = baseScene();
  scene["render"] = Json{{"widht", 10}};
  expectError(scene, "/render/widht", {"did you mean 'width'?"});

  scene = baseScene();
  scene["volumes"]["t1"]["raw"]["spacnig"] = {1, 1, 1};
  expectError(scene, "/volumes/t1/raw/spacnig", {"did you mean 'spacing'?"});

  scene = baseScene();
  scene["frobnicate"] = true;
  expectError(scene, "/frobnicate", {"unknown key 'frobnicate'", "valid keys are:", "objects"});
}

TEST_F(SceneErrors, WrongTypeSaysWhatWasExpected) {
  Json scene = baseScene();
  scene["objects"][0]["importance"] = "high";
  expectError(scene, "/objects/0/importance", {"expected a number, got a string"});
  scene = baseScene();
  scene["objects"] = Json::object();
  expectError(scene, "/objects", {"expected an array, got an object"});
  scene = baseScene();
  scene["render"] = Json{{"width", 10.5}};
  expectError(scene, "/render/width", {"expected an integer"});
  scene = baseScene();
  scene["objects"][0]["shading"] = 1;
  expectError(scene, "/objects/0/shading", {"expected a boolean, got a number"});
}

TEST_F(SceneErrors, MissingRequiredKey) {
  Json scene = baseScene();
  scene["objects"][0].erase("region");
  expectError(scene, "/objects/0", {"missing required key 'region'"});
  scene = baseScene();
  scene.erase("version");
  expectError(scene, "/", {"missing required key 'version'"});
  scene = baseScene();
  scene["volumes"]["t1"].erase("path");
  expectError(scene, "/volumes/t1", {"'path'"});
}

// A volume under ${data} that is missing says what ${data} was and where that came from: a wrong
// data folder is the likeliest cause. A missing file named without ${data} gets no such note.
TEST_F(SceneErrors, MissingFileUnderDataSaysWhatDataIs) {
  Json scene = baseScene();
  scene["volumes"]["t1"]["path"] = "${data}/absent/t1.raw";
  SceneLoadOptions options;
  options.dataDir = folder_ / "data";
  expectErrorText(scene.dump(2), "/volumes/t1/path",
                  {"absent/t1.raw", "no such file",
                   "${data} is '" + (folder_ / "data").string() + "' (given by --data;"},
                  options);
  scene["volumes"]["t1"]["path"] = "absent.raw";
  const InputError e =
      expectErrorText(scene.dump(2), "/volumes/t1/path", {"no such file"}, options);
  EXPECT_EQ(std::string(e.what()).find("${data}"), std::string::npos) << e.what();
}

// A volume or an image given as the scene is named for what it is, not reported as a JSON syntax
// error about an invalid literal.
TEST_F(SceneErrors, AVolumeGivenAsTheSceneIsNamed) {
  const fs::path gz = folder_ / "t1c.nii.gz";
  writeBytes(gz, {0x1f, 0x8b, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x03});
  try {
    loadScene(gz);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), gz.string());
    EXPECT_NE(std::string(e.what()).find("not a scene file: it is gzip-compressed data"),
              std::string::npos)
        << e.what();
  }
  const fs::path png = folder_ / "slice.png";
  writeBytes(png, {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13});
  try {
    loadScene(png);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a scene file: it holds binary data"),
              std::string::npos)
        << e.what();
  }
}

// A setting of another sparseness scheme is accepted but does nothing: the scene says so in its
// warnings (which idvr render prints), naming the field; the scheme's own settings give none.
TEST_F(SceneErrors, SettingsOfAnotherSchemeAreWarnedAbout) {
  Json scene = baseScene();
  scene["objects"][0]["sparseness"] =
      Json{{"scheme", "thinning"}, {"thinning_surface_fraction", 0.5}};
  scene["rest"]["sparseness"] = Json{{"scheme", "opacity"}, {"saturation", true}};
  EXPECT_TRUE(parse(scene).warnings.empty());
  scene["objects"][0]["sparseness"] =
      Json{{"scheme", "screen-door"}, {"saturation", true}, {"period", 3}, {"style", "mip"}};
  scene["rest"]["sparseness"] = Json{{"period", 2}, {"thinning_surface_fraction", 0.1}};
  const std::vector<std::string> warnings = parse(scene).warnings;
  const std::string file = scenePath_.string() + ": ";
  EXPECT_EQ(warnings,
            (std::vector<std::string>{
                file + "/objects/0/sparseness/saturation: has no effect: it belongs to the "
                       "'opacity' scheme, and the scheme is 'screen-door'",
                file + "/objects/0/sparseness/style: has no effect: it belongs to the 'style' "
                       "scheme, and the scheme is 'screen-door'",
                file + "/rest/sparseness/period: has no effect: it belongs to the 'screen-door' "
                       "scheme, and the scheme is 'opacity'",
                file + "/rest/sparseness/thinning_surface_fraction: has no effect: it belongs "
                       "to the 'thinning' scheme, and the scheme is 'opacity'"}));
}

// Settings that are valid but can do nothing for what they are given to: "non_finite" on a
// volume of integer voxels, a tessellation tolerance on a box or a mesh, and a tolerance of the
// radius or more (the coarsest mesh whatever its value, likely meant in other units).
TEST_F(SceneErrors, SettingsThatDoNothingAreWarnedAbout) {
  std::vector<float> ramp;
  for (std::uint8_t v : rampVolume(8, 8, 8)) ramp.push_back(float(v));
  std::ofstream(folder_ / "f.raw", std::ios::binary)
      .write(reinterpret_cast<const char*>(ramp.data()), std::streamsize(ramp.size() * 4));
  Json scene = baseScene();
  scene["volumes"]["t1"]["non_finite"] = "reject";
  scene["volumes"]["f"] = Json{{"path", "f.raw"},
                               {"raw", {{"dims", {8, 8, 8}}, {"type", "float32"}}},
                               {"non_finite", "replace"}};
  auto& proxy = scene["objects"][1]["region"]["proxy"];
  proxy["tolerance"] = 1.5;  // below the radius 2: a valid, coarse sphere
  const std::string file = scenePath_.string() + ": ";
  EXPECT_EQ(parse(scene).warnings,
            (std::vector<std::string>{
                file + "/volumes/t1/non_finite: volume 't1' holds uint8 voxels, which are never "
                       "NaN or infinite: \"non_finite\" applies to float volumes only and does "
                       "nothing here"}));
  scene["volumes"]["t1"].erase("non_finite");
  EXPECT_TRUE(parse(scene).warnings.empty());
  // Without reading the volumes the voxel type is unknown, so nothing is said about it.
  scene["volumes"]["t1"]["non_finite"] = "reject";
  SceneLoadOptions headersOnly;
  headersOnly.readVolumes = false;
  EXPECT_TRUE(parse(scene, headersOnly).warnings.empty());
  scene["volumes"]["t1"].erase("non_finite");

  proxy["tolerance"] = 2;
  EXPECT_EQ(parse(scene).warnings,
            (std::vector<std::string>{
                file + "/objects/1/region/proxy/tolerance: tolerance 2 is not below the "
                       "sphere's radius 2, so the proxy is the coarsest sphere mesh there is (an "
                       "icosahedron); the tolerance is the largest distance of the mesh from the "
                       "true surface, in world units"}));
  EXPECT_EQ(std::get<ProxyRegion>(parse(scene).objects[1].region).mesh.triangles.size(), 20u);
  proxy = Json::parse(
      R"({"cylinder": {"base": [1, 1, 1], "top": [6, 6, 6], "radius": 1}, "tolerance": 3})");
  ASSERT_EQ(parse(scene).warnings.size(), 1u);
  EXPECT_NE(parse(scene).warnings[0].find("coarsest cylinder mesh there is (a triangular prism)"),
            std::string::npos);
  // Contour settings where no contour is rendered; a style scheme whose sparse style is the
  // object's own.
  Json styled = baseScene();
  styled["objects"][0]["contour"] = Json{{"sharpness", 4}};
  styled["rest"]["sparseness"] = Json{{"scheme", "style"}, {"style", "dvr"}};
  EXPECT_EQ(parse(styled).warnings,
            (std::vector<std::string>{
                file + "/objects/0/contour: has no effect: the object renders in the 'dvr' style, "
                       "and only the contour style reads these settings",
                file + "/rest/sparseness/style: has no effect: the sparse style 'dvr' is the "
                       "object's own style, so the style scheme's blend is its dense result at "
                       "every level"}));
  styled["objects"][0]["sparseness"] = Json{{"scheme", "style"}};  // sparse style contour
  styled["rest"]["style"] = "mip";
  EXPECT_TRUE(parse(styled).warnings.empty());
  styled["objects"][0]["sparseness"] = Json{{"scheme", "style"}, {"style", "xray"}};
  ASSERT_EQ(parse(styled).warnings.size(), 1u);
  EXPECT_NE(parse(styled).warnings[0].find("renders in the 'dvr' style with the sparse style "
                                           "'xray'"),
            std::string::npos);
  styled["objects"][0]["style"] = "contour";
  EXPECT_TRUE(parse(styled).warnings.empty());

  proxy = Json::parse(R"({"box": {"min": [1, 1, 1], "max": [6, 6, 6]}, "tolerance": 0.1})");
  EXPECT_EQ(parse(scene).warnings,
            (std::vector<std::string>{file + "/objects/1/region/proxy/tolerance: has no effect: "
                                             "a box is used as it is, only cylinders and spheres "
                                             "are tessellated"}));
}

TEST_F(SceneErrors, EnumValueSuggestsTheNearest) {
  Json scene = baseScene();
  scene["objects"][0]["style"] = "dvrr";
  expectError(scene, "/objects/0/style", {"unknown style 'dvrr'", "did you mean 'dvr'?"});
  scene = baseScene();
  scene["compositing"] = Json{{"mode", "mimp-conic"}};
  expectError(scene, "/compositing/mode", {"did you mean 'mimp-conical'?"});
  // A word that begins names suggests those (the nearest by edit distance was 'vpimc').
  scene = baseScene();
  scene["compositing"] = Json{{"mode", "mimp"}};
  expectError(scene, "/compositing/mode", {"did you mean 'mimp-cylindrical' or 'mimp-conical'?"});
  scene = baseScene();
  scene["compositing"] = Json{{"mode", "something-else-entirely"}};
  expectError(scene, "/compositing/mode", {"valid values are:", "aimc-object"});
}

TEST_F(SceneErrors, ImportanceMustBePositiveAndFinite) {
  for (double bad : {0.0, -2.0}) {
    Json scene = baseScene();
    scene["objects"][1]["importance"] = bad;
    expectError(scene, "/objects/1/importance", {"importance must be positive"});
  }
  Json scene = baseScene();
  scene["rest"]["importance"] = 0;
  expectError(scene, "/rest/importance", {"importance must be positive"});
  // Eq. 2's sum over the objects must stay finite: 1e308 each made it infinite, and every
  // object's level 0 (the audit of December 17).
  scene = baseScene();
  scene["objects"][0]["importance"] = 1e308;
  expectError(scene, "/objects/0/importance", {"at most 1e300", "got 1e+308"});
  scene["objects"][0]["importance"] = 1e300;
  scene["objects"][1]["importance"] = 1e300;
  scene["rest"]["importance"] = 1e300;
  EXPECT_EQ(parse(scene).objects[0].importance, 1e300);
}

TEST_F(SceneErrors, UnknownVolumeNameSuggestsTheNearest) {
  Json scene = baseScene();
  scene["objects"][0]["field"] = "tl";
  expectError(scene, "/objects/0/field", {"unknown volume 'tl'", "did you mean 't1'?"});
  scene = baseScene();
  scene["objects"][0]["region"]["labels"]["volume"] = "segmentation";
  expectError(scene, "/objects/0/region/labels/volume",
              {"unknown volume 'segmentation'", "volumes are: t1, seg"});
}

TEST_F(SceneErrors, VolumeRolesMustMatchTheirUse) {
  Json scene = baseScene();
  scene["objects"][0]["region"]["labels"]["volume"] = "t1";
  expectError(scene, "/objects/0/region/labels/volume",
              {"'t1' is a field volume", "label region needs a label volume"});
  scene = baseScene();
  scene["objects"][0]["region"] =
      Json::parse(R"({"value_range": [{"volume": "seg", "min": 0, "max": 1}]})");
  expectError(scene, "/objects/0/region/value_range/0/volume",
              {"'seg' is a label volume", "value range needs a field volume"});
  scene = baseScene();
  scene["objects"][0]["field"] = "seg";
  expectError(scene, "/objects/0/field", {"'seg' is a label volume", "'field' needs a field"});
}

TEST_F(SceneErrors, VolumesOnDifferentGrids) {
  writeBytes(folder_ / "seg9.raw", halfLabels(8, 8, 9));
  Json scene = baseScene();
  scene["volumes"]["seg"]["path"] = "seg9.raw";
  scene["volumes"]["seg"]["raw"]["dims"] = {8, 8, 9};
  const std::string seg = (folder_ / "seg9.raw").string(), t1 = (folder_ / "t1.raw").string();
  expectError(scene, "/volumes/seg",
              {"label volume 'seg' (" + seg + ") is on a different grid from 't1' (" + t1 +
               "): dims 8x8x9 vs 8x8x8; every volume of a scene lies on one voxel grid; "
               "to resample it onto the first volume's by world position: idvr resample " +
               seg + " --raw-dims 8 8 9 --raw-type uint8 --like " + t1 +
               " --like-raw-dims 8 8 8 --like-raw-type uint8 --interpolation nearest -o " +
               (folder_ / "seg9_resampled.nii.gz").string() +
               " (then give that file as its path, without the \"raw\" block)"},
              true);

  // Every part of a raw layout that is not at its default reaches the command.
  scene = baseScene();
  scene["volumes"]["seg"]["raw"]["spacing"] = {1, 1, 2.5};
  scene["volumes"]["seg"]["raw"]["type"] = "int16";
  scene["volumes"]["seg"]["raw"]["endian"] = "big";
  scene["volumes"]["seg"]["raw"]["header_bytes"] = 3;
  std::vector<std::uint8_t> bytes(3 + 2 * 512, 0);
  writeBytes(folder_ / "seg16.raw", bytes);
  scene["volumes"]["seg"]["path"] = "seg16.raw";
  expectError(scene, "/volumes/seg",
              {"different grid", "spacing (1, 1, 2.5) vs (1, 1, 1)",
               " --raw-dims 8 8 8 --raw-type int16 --raw-spacing 1 1 2.5 --raw-big-endian "
               "--raw-header-bytes 3 --like "},
              true);

  // Within 1e-4 per axis, yet 3.5e-4 voxel apart at the far corner: named as a spacing
  // difference, with the voxel and the distance (it was "placement (origin (0, 0, 0) vs
  // (0, 0, 0), or direction) differs").
  scene = baseScene();
  scene["volumes"]["seg"]["raw"]["spacing"] = {1, 1, 1.00005};
  expectError(scene, "/volumes/seg",
              {"spacing (1, 1, 1.00005) vs (1, 1, 1) differ: voxel (0, 0, 7) lies 0.00034998",
               "voxels apart in the two (at most 0.0001 allowed)"},
              true);
}

TEST_F(SceneErrors, VolumeFileProblemsNameTheVolumeFile) {
  Json scene = baseScene();
  scene["volumes"]["t1"]["path"] = "missing.raw";
  const InputError e = expectError(scene, "/volumes/t1/path", {}, true);
  EXPECT_NE(std::string(e.what()).find((folder_ / "missing.raw").string()), std::string::npos)
      << e.what();
}

TEST_F(SceneErrors, TransferFunctionPoints) {
  Json scene = baseScene();
  scene["objects"][0]["transfer_function"]["points"] =
      Json::parse("[[5, 0, 0, 0, 0], [5, 1, 1, 1, 1]]");
  expectError(scene, "/objects/0/transfer_function/points/1/0", {"strictly increasing"});
  scene["objects"][0]["transfer_function"]["points"] = Json::parse("[[0, 0, 1.2, 0, 0]]");
  expectError(scene, "/objects/0/transfer_function/points/0/2", {"colour must be in [0, 1]"});
  scene["objects"][0]["transfer_function"]["points"] = Json::parse("[[0, 0, 0, 0, -0.5]]");
  expectError(scene, "/objects/0/transfer_function/points/0/4", {"opacity must be in [0, 1]"});
  scene["objects"][0]["transfer_function"]["points"] = Json::array();
  expectError(scene, "/objects/0/transfer_function/points", {"at least 1 element"});
  scene["objects"][0]["transfer_function"]["points"] = Json::parse("[[0, 0, 0, 0]]");
  expectError(scene, "/objects/0/transfer_function/points/0", {"array of 5 elements"});
  scene = baseScene();
  scene["objects"][0]["transfer_function"] = Json::parse(R"({"preset": "nowhere.json"})");
  expectError(scene, "/objects/0/transfer_function/preset", {"nowhere.json"});
}

TEST_F(SceneErrors, DegenerateCamera) {
  Json scene = baseScene();
  scene["camera"] = Json::parse(R"({"eye": [1, 2, 3], "target": [1, 2, 3]})");
  expectError(scene, "/camera", {"eye and target coincide"});
  scene["camera"] = Json::parse(R"({"eye": [0, 0, 10], "target": [0, 0, 0], "up": [0, 0, 1]})");
  expectError(scene, "/camera/up", {"parallel"});
  scene["camera"] = Json::parse(R"({"orbit": {"azimuth": 10}, "fov": 180})");
  expectError(scene, "/camera/fov", {"field of view"});
  scene["camera"] = Json::parse(R"({"orbit": {"azimuth": 10}, "eye": [0, 0, 1]})");
  expectError(scene, "/camera/eye", {"cannot be combined with 'orbit'"});
  scene["camera"] = Json::parse(R"({"orbit_axes": {"up": [0, 0, 1], "front": [0, 0, 2]}})");
  expectError(scene, "/camera/orbit_axes/front", {"not parallel to up"});
}

TEST_F(SceneErrors, ImageSizeOutOfRange) {
  for (int bad : {0, -4, 16385}) {
    Json scene = baseScene();
    scene["render"] = Json{{"width", 64}, {"height", bad}};
    expectError(scene, "/render/height", {"height must be in [1, 16384]", std::to_string(bad)});
  }
}

TEST_F(SceneErrors, SampleDistanceAndEarlyTermination) {
  Json scene = baseScene();
  scene["render"] = Json{{"sample_distance", -0.1}};
  expectError(scene, "/render/sample_distance", {"not negative"});
  for (double bad : {0.0, 1.5}) {
    scene["render"] = Json{{"early_termination", bad}};
    expectError(scene, "/render/early_termination", {"(0, 1]"});
  }
  scene["render"] = Json{{"early_termination", 1.0}};
  EXPECT_EQ(parse(scene).render.earlyTermination, 1.0);
  // Read from a file, with the volumes' spacing: a billion samples per voxel is refused.
  scene["render"] = Json{{"sample_distance", 1e-9}};
  expectError(scene, "/render/sample_distance", {"at least 0.001 of the smallest voxel spacing"},
              /*readVolumes=*/true);
}

TEST_F(SceneErrors, LightColourOutOfFloatRange) {
  Json scene = baseScene();
  scene["lights"] = Json::parse(R"([{"type": "headlight", "colour": [1, 1e300, 1]}])");
  expectError(scene, "/lights/0/colour/1", {"out of range for a 32-bit float"});
  scene["lights"] = Json::parse(R"([{"type": "headlight", "colour": [2, 2, 2]}])");
  EXPECT_EQ(parse(scene).lights[0].colour, glm::vec3(2.0f));
}

TEST_F(SceneErrors, TimeSeriesStepCounts) {
  Json scene = baseScene();
  scene["volumes"]["t1"] = Json::parse(R"({"paths": ["a.raw", "b.raw", "c.raw"]})");
  scene["volumes"]["seg"] = Json::parse(R"({"paths": ["a.raw", "b.raw"], "role": "labels"})");
  expectError(scene, "/volumes/seg", {"has 2 steps but 't1' has 3"});
  scene["volumes"]["seg"] = Json::parse(R"({"path": "seg.raw", "role": "labels"})");
  scene["times"] = {0, 1};
  expectError(scene, "/times", {"2 times for 3 steps"});
  scene["times"] = {0, 2, 1};
  expectError(scene, "/times/2", {"strictly increasing"});
  scene["times"] = {0, 1, 2};
  scene["volumes"]["t1"] = Json::parse(R"({"path": "t%d_%d.raw", "steps": 3})");
  expectError(scene, "/volumes/t1/path", {"one %d conversion"});
}

TEST_F(SceneErrors, MemoryBudget) {
  SceneLoadOptions options;
  options.memoryBudgetBytes = 700;  // t1 (512 bytes) fits, seg (another 512) does not
  const InputError e = expectErrorText(baseScene().dump(), "/volumes/seg/path", {}, options);
  EXPECT_NE(std::string(e.what()).find((folder_ / "seg.raw").string()), std::string::npos)
      << e.what();
  options.memoryBudgetBytes = 1024;
  EXPECT_EQ(parseScene(baseScene().dump(), scenePath_, options).volumes.size(), 2u);
}

TEST_F(SceneErrors, ProxyGeometry) {
  Json scene = baseScene();
  auto& proxy = scene["objects"][1]["region"]["proxy"];
  proxy = Json::parse(R"({"sphere": {"centre": [0, 0, 0], "radius": 0}})");
  expectError(scene, "/objects/1/region/proxy/sphere/radius", {"radius must be positive"});
  proxy = Json::parse(R"({"sphere": {"centre": [0, 0, 0], "radius": 1}, "tolerance": -1})");
  expectError(scene, "/objects/1/region/proxy/tolerance", {"tolerance must be positive"});
  proxy = Json::parse(R"({"sphere": {"centre": [0, 0, 0], "radius": 1000}, "tolerance": 1e-9})");
  expectError(scene, "/objects/1/region/proxy/tolerance", {"too small"});
  proxy = Json::parse(R"({"box": {"min": [0, 0, 0], "max": [1, 1, 1]}, "tolerance": 0})");
  expectError(scene, "/objects/1/region/proxy/tolerance", {"tolerance must be positive"});
  proxy = Json::parse(R"({"cylinder": {"base": [1, 1, 1], "top": [1, 1, 1], "radius": 1}})");
  expectError(scene, "/objects/1/region/proxy/cylinder", {"degenerate cylinder"});
  proxy = Json::parse(R"({"box": {"min": [0, 0, 0], "max": [1, 0, 1]}})");
  expectError(scene, "/objects/1/region/proxy/box", {"degenerate box"});
  proxy = Json::parse(R"({"box": {"min": [0, 0, 0], "max": [1, 1, 1]},
                          "sphere": {"centre": [0, 0, 0], "radius": 1}})");
  expectError(scene, "/objects/1/region/proxy", {"exactly one of"});
  proxy = Json::parse(R"({"mesh": "no-such-mesh.obj"})");
  expectError(scene, "/objects/1/region/proxy/mesh", {"no-such-mesh.obj"});
}

TEST_F(SceneErrors, KeyframeTimesMustIncrease) {
  Json scene = baseScene();
  scene["objects"][1]["region"]["proxy"]["keyframes"] =
      Json::parse(R"([{"time": 0}, {"time": 2}, {"time": 2, "translate": [1, 0, 0]}])");
  expectError(scene, "/objects/1/region/proxy/keyframes/2/time", {"strictly increasing"});
  scene["objects"][1]["region"]["proxy"]["keyframes"] =
      Json::parse(R"([{"time": 0, "scale": [1, 0, 1]}])");
  expectError(scene, "/objects/1/region/proxy/keyframes/0/scale", {"positive"});
}

TEST_F(SceneErrors, DuplicateObjectNames) {
  Json scene = baseScene();
  scene["objects"][1]["name"] = "left";
  expectError(scene, "/objects/1/name", {"duplicate object name 'left'"});
  // The rest is always named 'rest' (a file cannot name it): the clash is the object's name.
  scene["objects"][1]["name"] = "rest";
  expectError(scene, "/objects/1/name",
              {"duplicate object name 'rest'", "the rest object is named 'rest'"});
}

TEST_F(SceneErrors, NoObjectsAndNoRest) {
  Json scene = baseScene();
  scene["objects"] = Json::array();
  scene.erase("rest");
  expectError(scene, "/objects", {"no objects and no rest"});
  scene = baseScene();
  scene["objects"] = Json::array();
  EXPECT_EQ(parse(scene).objects.size(), 1u);  // the rest alone is a valid scene
}

// Scenes built in code get the same cross-field checks as scene files.
TEST_F(SceneErrors, ValidateSceneChecksAssembledScenes) {
  const Scene good = parse(baseScene());
  EXPECT_NO_THROW(validateScene(good));

  auto expectInvalid = [&](Scene scene, const std::string& path, const std::string& piece) {
    try {
      validateScene(scene);
      ADD_FAILURE() << "no error for " << path;
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), scenePath_.string());
      EXPECT_EQ(e.field(), path) << e.what();
      EXPECT_NE(std::string(e.what()).find(piece), std::string::npos) << e.what();
    }
  };
  Scene s = good;
  s.objects[0].importance = std::numeric_limits<double>::quiet_NaN();
  expectInvalid(s, "/objects/0/importance", "positive and finite");
  s = good;
  s.objects[1].importance = std::numeric_limits<double>::infinity();
  expectInvalid(s, "/objects/1/importance", "positive and finite");
  s = good;
  s.render.sampleDistance = std::nan("");
  expectInvalid(s, "/render/sample_distance", "sample distance");
  // A thousand samples per voxel is the finest lattice taken; a billion would never finish.
  const glm::dvec3 spacing = good.grid().spacing;
  const double smallest = std::min({spacing.x, spacing.y, spacing.z});
  s = good;
  s.render.sampleDistance = 1e-9;
  expectInvalid(s, "/render/sample_distance", "at least 0.001 of the smallest voxel spacing");
  s.render.sampleDistance = 0.999 * kMinSampleDistanceFraction * smallest;
  expectInvalid(s, "/render/sample_distance", "at least 0.001");
  s.render.sampleDistance = kMinSampleDistanceFraction * smallest;
  EXPECT_NO_THROW(validateScene(s));
  s = good;
  s.objects[0].appearance.field = 1;
  expectInvalid(s, "/objects/0/field", "'seg' is a label volume");
  s = good;
  std::get<LabelRegion>(s.objects[0].region).volume = 0;
  expectInvalid(s, "/objects/0/region/labels/volume", "'t1' is a field volume");
  s = good;
  Grid other = s.volumes[1].steps[0]->grid();
  other.dims[2] = 5;
  auto moved = std::make_shared<Volume>(other, VoxelType::UInt8);
  moved->sourcePath = "in-memory";
  s.volumes[1].steps[0] = moved;
  expectInvalid(s, "/volumes/seg", "dims 8x8x5 vs 8x8x8");
  s = good;
  s.camera.target = s.camera.eye;
  expectInvalid(s, "/camera", "coincide");
  s = good;
  s.render.width = 20000;
  expectInvalid(s, "/render/width", "16384");
  s = good;
  std::swap(s.objects[0], s.objects.back());
  expectInvalid(s, "/objects", "rest object");
  s = good;
  s.times = {0.0, 1.0};
  s.volumes[0].steps.push_back(s.volumes[0].steps[0]);
  s.volumes[0].steps.push_back(s.volumes[0].steps[0]);
  expectInvalid(s, "/volumes/t1", "3 steps but the scene has 2");
  // Non-finite voxels, which the readers refuse or replace, in a volume built in code: any
  // role, any step, NaN or infinite.
  auto withVoxel = [&](const Volume& from, std::array<int, 3> at, float value) {
    Volume v(from.grid(), VoxelType::Float32);
    for (std::size_t n = 0; n < v.grid().voxelCount(); ++n) v.data<float>()[n] = from.valueAt(n);
    v.data<float>()[v.index(at[0], at[1], at[2])] = value;
    return std::make_shared<const Volume>(std::move(v));
  };
  s = good;
  s.volumes[0].steps[0] = withVoxel(*good.volumes[0].steps[0], {3, 1, 2}, std::nanf(""));
  expectInvalid(s, "/volumes/t1",
                "1 non-finite voxel (NaN or Inf), the first at (i,j,k) = (3, 1, 2)");
  s = good;
  s.volumes[1].steps[0] =
      withVoxel(*good.volumes[1].steps[0], {0, 7, 5}, -std::numeric_limits<float>::infinity());
  expectInvalid(s, "/volumes/seg", "volume 'seg' has 1 non-finite voxel");
  s = good;
  s.times = {0.0, 1.0};
  s.volumes[0].steps.push_back(
      withVoxel(*good.volumes[0].steps[0], {1, 1, 1}, std::numeric_limits<float>::infinity()));
  expectInvalid(s, "/volumes/t1", "volume 't1' step 1 has 1 non-finite voxel");
  // A float volume of finite values passes.
  s = good;
  s.volumes[0].steps[0] = withVoxel(*good.volumes[0].steps[0], {3, 1, 2}, 1e30f);
  EXPECT_NO_THROW(validateScene(s));
}

}  // namespace
}  // namespace idvr::scenetest

namespace idvr::scenetest {
namespace {

TEST_F(SceneErrors, SparsenessParametersOutOfRange) {
  Json scene = baseScene();
  scene["objects"][0]["sparseness"] = {{"scheme", "thinning"}, {"thinning_surface_fraction", 1.5}};
  expectError(scene, "/objects/0/sparseness/thinning_surface_fraction", {"in [0, 1]", "1.5"});
  scene["objects"][0]["sparseness"] = {{"scheme", "screen-door"}, {"period", 33}};
  expectError(scene, "/objects/0/sparseness/period", {"33"});
  // The floor of the level of sparseness is a level: above 1 it would make a sparse object
  // denser than a dense one.
  for (double minimum : {-0.25, 1.5}) {
    scene["objects"][0]["sparseness"] = {{"scheme", "opacity"}, {"minimum", minimum}};
    expectError(scene, "/objects/0/sparseness/minimum", {"minimum must be in [0, 1]"});
  }
  scene["objects"][0]["sparseness"] = {{"scheme", "opacity"}, {"minimum", 1}};
  EXPECT_EQ(parse(scene).objects[0].sparseness.minimum, 1.0f);
}

TEST_F(SceneErrors, LightColourMustNotBeNegative) {
  Json scene = baseScene();
  scene["lights"] = Json::parse(R"([{"type": "headlight", "colour": [1, -0.5, 1]}])");
  expectError(scene, "/lights/0/colour", {"light colour must be finite and non-negative"});
  scene["lights"] = Json::parse(R"([{"type": "headlight", "colour": [0, 0, 0]}])");
  EXPECT_EQ(parse(scene).lights[0].colour, glm::vec3(0.0f));
}

// The file's parser refuses equal keyframe times where it reads them; a scene built in code
// meets the same rule in validateScene.
TEST_F(SceneErrors, AssembledKeyframeTimesMustIncrease) {
  const Scene good = parse(baseScene());
  Scene s = good;
  auto& proxy = std::get<ProxyRegion>(s.objects[1].region);
  proxy.keyframes = {{0.0, glm::dvec3(0.0), glm::dvec3(0.0), glm::dvec3(1.0)},
                     {2.0, glm::dvec3(1.0, 0.0, 0.0), glm::dvec3(0.0), glm::dvec3(1.0)},
                     {2.0, glm::dvec3(2.0, 0.0, 0.0), glm::dvec3(0.0), glm::dvec3(1.0)}};
  try {
    validateScene(s);
    ADD_FAILURE() << "equal keyframe times accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "/objects/1/region/proxy/keyframes/2/time") << e.what();
  }
  proxy.keyframes[2].time = 3.0;
  EXPECT_NO_THROW(validateScene(s));
}

TEST_F(SceneErrors, ThinningSurfaceFractionIsRead) {
  Json scene = baseScene();
  scene["objects"][0]["sparseness"] = {{"scheme", "thinning"}, {"thinning_surface_fraction", 0.4}};
  const Scene parsed = parse(scene);
  EXPECT_DOUBLE_EQ(parsed.objects[0].sparseness.thinningSurfaceFraction, 0.4);
  EXPECT_EQ(parsed.objects[0].sparseness.scheme, SparsenessScheme::Thinning);
}

}  // namespace
}  // namespace idvr::scenetest
