// Determinism (the same scene renders bit for bit alike across runs and thread counts) and
// limits (absurd sizes fail fast with a message, before any voxel memory is allocated).
#include <chrono>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "idvr/error.hpp"
#include "idvr/frame.hpp"
#include "idvr/phantom.hpp"
#include "idvr/reference/renderer.hpp"
#include "idvr/scene_io.hpp"
#include "idvr/volume_io.hpp"
#include "robustness/robustness_helpers.hpp"
#include "support/scene_builder.hpp"
#include "support/test_support.hpp"
#if __has_include("idvr/fast/renderer.hpp")
#include "idvr/fast/renderer.hpp"
#define IDVR_ROBUSTNESS_HAVE_FAST 1
#endif

namespace fs = std::filesystem;
using namespace idvr;
using idvr::robustness::imagesBitwiseEqual;
using idvr::test::rampTf;
using idvr::test::SceneBuilder;

namespace {

std::shared_ptr<const Scene> determinismScene(CompositingMode mode) {
  SpheresPhantom p = makeSpheresPhantom(28);
  SceneBuilder b;
  const int f = b.addField("field", std::move(p.field));
  const int l = b.addLabels("labels", std::move(p.labels));
  b.addLabelObject("tumour", 8.0, l, {3}, f, rampTf(0.5f, 1.0f, glm::vec3(1, 0.2f, 0.1f), 0.9f));
  b.addLabelObject("organ", 3.0, l, {2}, f, rampTf(0.3f, 0.7f, glm::vec3(0.2f, 0.6f, 1), 0.4f));
  b.setRest(f, rampTf(0.1f, 0.7f, glm::vec3(0.8f), 0.08f));
  b.orbit(40.0, 25.0);
  b.scene().compositing.mode = mode;
  b.scene().render.width = 48;
  b.scene().render.height = 40;
  return b.build();
}

using MakeRenderer = std::unique_ptr<Renderer> (*)(std::shared_ptr<const Scene>);

void expectDeterministic(MakeRenderer make, const char* backend) {
  for (CompositingMode mode :
       {CompositingMode::Dvr, CompositingMode::MimpConical, CompositingMode::AimcImage,
        CompositingMode::AimcObject, CompositingMode::Vpimc}) {
    SCOPED_TRACE(std::string(backend) + " " + compositingModeName(mode));
    const auto scene = determinismScene(mode);
    FrameRequest one, two;
    one.threads = 1;
    two.threads = 2;
    const Image first = make(scene)->render(one).image;
    // A second renderer and a second frame of the same renderer: no state carries over.
    auto renderer = make(scene);
    const Image again = renderer->render(one).image;
    const Image third = renderer->render(one).image;
    const Image twoThreads = make(scene)->render(two).image;
    ASSERT_GT(robustness::totalAlpha(first), 1.0);
    EXPECT_TRUE(imagesBitwiseEqual(first, again));
    EXPECT_TRUE(imagesBitwiseEqual(first, third));
    EXPECT_TRUE(imagesBitwiseEqual(first, twoThreads));
  }
}

TEST(Determinism, ReferenceIsBitwiseRepeatableAcrossRunsAndThreads) {
  expectDeterministic(&reference::makeRenderer, "reference");
}

#ifdef IDVR_ROBUSTNESS_HAVE_FAST
TEST(Determinism, FastIsBitwiseRepeatableAcrossRunsAndThreads) {
  MakeRenderer make = [](std::shared_ptr<const Scene> s) {
    return fast::makeRenderer(std::move(s));
  };
  expectDeterministic(make, "fast");
}
#endif

// Runs `body`, expects an InputError whose message contains every one of `needles`, within 1 s.
template <typename Body>
void expectFastInputError(Body body, std::initializer_list<const char*> needles) {
  const auto start = std::chrono::steady_clock::now();
  try {
    body();
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    for (const char* needle : needles) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
          << "'" << needle << "' missing from: " << e.what();
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 1.0) << "the size check should come before any allocation";
}

TEST(Limits, RawLayoutOfAMillionVoxelsPerSideFailsFast) {
  const fs::path file = testOutputDir("robustness/limits") / "tiny.raw";
  std::ofstream(file, std::ios::binary) << "0123456789";
  VolumeReadOptions options;
  options.raw = RawLayout{{1000000, 1000000, 1000000}, VoxelType::UInt16};
  expectFastInputError([&] { (void)readVolume(file, options); },
                       {"tiny.raw", "dimensions", "1000000", "16384"});
}

TEST(Limits, NhdrClaimingAMillionVoxelsPerSideFailsFast) {
  const fs::path dir = testOutputDir("robustness/limits-nhdr");
  std::ofstream(dir / "tiny.raw", std::ios::binary) << "0123456789";
  std::ofstream(dir / "huge.nhdr") << "NRRD0004\ntype: uchar\ndimension: 3\n"
                                      "sizes: 1000000 1000000 1000000\nencoding: raw\n"
                                      "data file: tiny.raw\n";
  expectFastInputError([&] { (void)readVolume(dir / "huge.nhdr"); },
                       {"huge.nhdr", "dimensions", "1000000"});
}

TEST(Limits, SceneRawDimsOfAMillionAreRejectedAtTheKey) {
  const fs::path dir = testOutputDir("robustness/limits-scene");
  const std::string text = R"({"version": 1,
    "volumes": {"v": {"path": "v.raw", "raw": {"dims": [1000000, 1000000, 1000000],
                                               "type": "uint8"}}},
    "rest": {"field": "v", "transfer_function": {"points": [[0, 1, 1, 1, 0.1]]}}})";
  expectFastInputError([&] { (void)parseScene(text, dir / "scene.json"); },
                       {"scene.json", "/volumes/v/raw/dims"});
}

// A 4x4x4 slab seen head-on: the smallest scene a frame request can be checked against.
std::shared_ptr<const Scene> smallSlabScene() {
  SceneBuilder b;
  b.addField("f", makeSlabPhantom(4, 4, 4, 1, 2));
  b.setRest(0, rampTf(0.0f, 1.0f, glm::vec3(1.0f), 0.5f));
  b.orbit(0.0, 0.0);
  return b.build();
}

TEST(Limits, ImageSidesOutsideTheRangeAreRejected) {
  const auto scene = smallSlabScene();
  for (const auto& [width, height, field] :
       {std::tuple{0, 16, "width"}, std::tuple{16, 0, "height"}, std::tuple{16385, 16, "width"},
        std::tuple{16, 16385, "height"}, std::tuple{-3, 16, "width"}}) {
    FrameRequest request;
    request.width = width;
    request.height = height;
    try {
      (void)resolveFrame(*scene, request);
      ADD_FAILURE() << width << " x " << height << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), field) << e.what();
      EXPECT_NE(std::string(e.what()).find("16384"), std::string::npos) << e.what();
    }
    // The renderers refuse it too, before allocating an image.
    EXPECT_THROW((void)reference::makeRenderer(scene)->render(request), InputError);
#ifdef IDVR_ROBUSTNESS_HAVE_FAST
    EXPECT_THROW((void)fast::makeRenderer(scene)->render(request), InputError);
#endif
  }
  FrameRequest largest;
  largest.width = kMaxImageSide;
  largest.height = 1;
  EXPECT_EQ(resolveFrame(*scene, largest).width, kMaxImageSide);
}

TEST(Limits, ARequestedCameraThatIsUnusableNamesItsFieldOnce) {
  const auto scene = smallSlabScene();
  FrameRequest request;
  request.camera = scene->camera;
  request.camera->up = glm::normalize(request.camera->target - request.camera->eye);
  try {
    (void)resolveFrame(*scene, request);
    ADD_FAILURE() << "an up vector along the view was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "camera/up");
    EXPECT_EQ(e.message(), "up vector is parallel to the view direction");
    const std::string what = e.what();
    EXPECT_EQ(what.find("camera/up"), what.rfind("camera/up")) << what;
  }
}

TEST(Limits, MemoryBudgetIsCheckedAcrossTheScenesVolumes) {
  const fs::path dir = testOutputDir("robustness/budget");
  {
    std::ofstream out(dir / "a.raw", std::ios::binary);
    for (int n = 0; n < 4096; ++n) out.put(char(n));
  }
  const std::string text = R"({"version": 1,
    "volumes": {"a": {"path": "a.raw", "raw": {"dims": [16, 16, 16], "type": "uint8"}},
                "b": {"path": "a.raw", "raw": {"dims": [16, 16, 16], "type": "uint8"}}},
    "rest": {"field": "a", "transfer_function": {"points": [[0, 1, 1, 1, 0.1]]}}})";
  SceneLoadOptions options;
  options.memoryBudgetBytes = 6000;  // one volume fits, two do not: the second is named,
  // with what is left of the budget after the first (6000 - 4096)
  expectFastInputError([&] { (void)parseScene(text, dir / "scene.json", options); },
                       {"/volumes/b/path", "a.raw", "4096", "1904"});
  options.memoryBudgetBytes = 1000;  // not even the first
  expectFastInputError([&] { (void)parseScene(text, dir / "scene.json", options); },
                       {"/volumes/a/path", "a.raw", "1000"});
  options.memoryBudgetBytes = 8192;
  EXPECT_EQ(parseScene(text, dir / "scene.json", options).volumes.size(), 2u);
}

}  // namespace
