// Odd but valid input renders sensibly with both backends: non-finite voxels (rejected or
// replaced), objects with no voxels or out of view, a camera inside the volume, flat and
// single-voxel grids, anisotropic spacing and an oblique (rotated, sheared) placement.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "idvr/error.hpp"
#include "idvr/frame.hpp"
#include "idvr/mesh.hpp"
#include "idvr/phantom.hpp"
#include "idvr/scene_io.hpp"
#include "idvr/volume_io.hpp"
#include "robustness/robustness_helpers.hpp"
#include "support/scene_builder.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
using namespace idvr;
using idvr::robustness::backendsAgree;
using idvr::robustness::imageIsSane;
using idvr::robustness::renderWithEveryBackend;
using idvr::robustness::totalAlpha;
using idvr::test::constantTf;
using idvr::test::rampTf;
using idvr::test::SceneBuilder;

namespace {

// A float field with NaN, +Inf and -Inf voxels among ramp values 0..1.
Volume nonFiniteField(int n) {
  Grid g;
  g.dims = {n, n, n};
  Volume v(g, VoxelType::Float32);
  for (std::size_t i = 0; i < g.voxelCount(); ++i) v.setValueAt(i, float(i % 17) / 16.0f);
  float* values = v.data<float>();
  values[v.index(1, 2, 3)] = std::numeric_limits<float>::quiet_NaN();
  values[v.index(4, 4, 4)] = std::numeric_limits<float>::infinity();
  values[v.index(5, 1, 0)] = -std::numeric_limits<float>::infinity();
  return v;
}

TEST(NonFiniteVoxels, RejectNamesTheFileAndTheFirstVoxel) {
  const fs::path file = testOutputDir("robustness/nonfinite") / "nan.raw";
  writeVolume(file, nonFiniteField(8));
  VolumeReadOptions options;
  options.raw = RawLayout{{8, 8, 8}, VoxelType::Float32};
  try {
    (void)readVolume(file, options);
    FAIL() << "a volume with NaN voxels was accepted under the Reject policy";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_EQ(e.field(), "voxels");
    const std::string what = e.what();
    EXPECT_NE(what.find(file.string()), std::string::npos) << what;
    EXPECT_NE(what.find("3 non-finite"), std::string::npos) << what;
    // The first in storage order (x fastest): (5,1,0) has linear index 13, before (1,2,3).
    EXPECT_NE(what.find("(5, 1, 0)"), std::string::npos) << what;
  }
}

TEST(NonFiniteVoxels, SceneRejectNamesTheVolumeFile) {
  const fs::path dir = testOutputDir("robustness/nonfinite-scene");
  writeVolume(dir / "nan.raw", nonFiniteField(8));
  const std::string text = R"({"version": 1,
    "volumes": {"f": {"path": "nan.raw", "raw": {"dims": [8, 8, 8], "type": "float32"}}},
    "rest": {"field": "f", "transfer_function": {"points": [[0, 1, 1, 1, 0.1]]}}})";
  try {
    (void)parseScene(text, dir / "scene.json");
    FAIL() << "NaN voxels accepted by the scene loader";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nan.raw"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos) << e.what();
    // The way out, in the scene's own terms: the field and the volume it goes into.
    EXPECT_EQ(e.field(), "/volumes/f/path");
    EXPECT_NE(std::string(e.what()).find(R"(add "non_finite": "replace" to /volumes/f)"),
              std::string::npos)
        << e.what();
    EXPECT_EQ(std::string(e.what()).find("Replace policy"), std::string::npos) << e.what();
  }
  // The same scene with "non_finite": "replace" loads, and no non-finite value survives.
  const std::string replaced = R"({"version": 1,
    "volumes": {"f": {"path": "nan.raw", "raw": {"dims": [8, 8, 8], "type": "float32"},
                      "non_finite": "replace", "replace_with": 0.5}},
    "rest": {"field": "f", "transfer_function": {"points": [[0, 1, 1, 1, 0.1]]}}})";
  const Scene scene = parseScene(replaced, dir / "scene.json");
  const Volume& v = scene.volumes[0].at(0);
  EXPECT_EQ(v.value(1, 2, 3), 0.5f);
  EXPECT_EQ(v.value(4, 4, 4), 1.0f);  // the largest finite value
  EXPECT_EQ(v.value(5, 1, 0), 0.0f);  // the smallest finite value
}

TEST(NonFiniteVoxels, ReplacedVolumeRendersWithBothBackends) {
  const fs::path file = testOutputDir("robustness/nonfinite-render") / "nan.raw";
  writeVolume(file, nonFiniteField(12));
  VolumeReadOptions options;
  options.raw = RawLayout{{12, 12, 12}, VoxelType::Float32};
  options.nonFinite = NonFinitePolicy::Replace;
  Volume field = readVolume(file, options);
  SceneBuilder b;
  const int f = b.addField("f", std::move(field));
  b.setRest(f, rampTf(0.0f, 1.0f, glm::vec3(1.0f, 0.8f, 0.6f), 0.3f));
  b.orbit(30.0, 20.0);
  b.scene().render.width = b.scene().render.height = 24;
  const auto images = renderWithEveryBackend(b.build());
  for (const auto& im : images) {
    EXPECT_TRUE(imageIsSane(im.result.image)) << im.backend;
    EXPECT_GT(totalAlpha(im.result.image), 1.0) << im.backend;
  }
  EXPECT_TRUE(backendsAgree(images, "robustness-nonfinite"));
}

// A spheres phantom scene with the tumour as a label object, seen from an orbit, 32x32.
SceneBuilder spheresScene(int n, CompositingMode mode) {
  SpheresPhantom p = makeSpheresPhantom(n);
  SceneBuilder b;
  const int f = b.addField("field", std::move(p.field));
  const int l = b.addLabels("labels", std::move(p.labels));
  b.addLabelObject("tumour", 8.0, l, {3}, f, rampTf(0.5f, 1.0f, glm::vec3(1, 0.2f, 0.1f), 0.9f));
  b.setRest(f, rampTf(0.1f, 0.7f, glm::vec3(0.8f), 0.08f));
  b.orbit(35.0, 25.0);
  b.scene().compositing.mode = mode;
  b.scene().render.width = b.scene().render.height = 32;
  return b;
}

TEST(EmptyObjects, LabelAbsentFromTheVolumeChangesNothingInDvr) {
  SceneBuilder plain = spheresScene(24, CompositingMode::Dvr);
  SceneBuilder withEmpty = spheresScene(24, CompositingMode::Dvr);
  // Label 9 does not occur: the object owns no voxel.
  withEmpty.addLabelObject("absent", 20.0, 1, {9}, 0, constantTf(glm::vec3(0, 1, 0), 1.0f));
  const auto a = renderWithEveryBackend(plain.build());
  const auto b = renderWithEveryBackend(withEmpty.build());
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t n = 0; n < a.size(); ++n) {
    EXPECT_TRUE(imageIsSane(b[n].result.image)) << b[n].backend;
    const ImageDifference d = compareImages(a[n].result.image, b[n].result.image);
    EXPECT_LE(d.maxAbsError, 1e-6) << b[n].backend;
  }
}

TEST(EmptyObjects, LabelAbsentRendersInEveryImportanceMode) {
  for (CompositingMode mode :
       {CompositingMode::MimpCylindrical, CompositingMode::MimpConical, CompositingMode::AimcImage,
        CompositingMode::AimcObject, CompositingMode::Vpimc}) {
    SCOPED_TRACE(compositingModeName(mode));
    SceneBuilder b = spheresScene(20, mode);
    b.addLabelObject("absent", 20.0, 1, {9}, 0, constantTf(glm::vec3(0, 1, 0), 1.0f));
    FrameRequest request;
    request.auxiliaryOutputs = true;
    const auto images = renderWithEveryBackend(b.build(), request);
    for (const auto& im : images) {
      EXPECT_TRUE(imageIsSane(im.result.image)) << im.backend;
      EXPECT_GT(totalAlpha(im.result.image), 1.0) << im.backend;
    }
    EXPECT_TRUE(
        backendsAgree(images, std::string("robustness-absent-") + compositingModeName(mode)));
  }
}

// Objects that can own nothing render as if absent (above), so the command line warns about
// them (emptyRegionWarnings): a label that does not occur, a value range no voxel meets, a proxy
// off the grid; each warning names the object, its field and what the volume holds. The
// spheres' own objects, which own voxels, give none.
TEST(EmptyObjects, ObjectsThatOwnNothingAreNamedInWarnings) {
  SceneBuilder b = spheresScene(20, CompositingMode::Dvr);
  EXPECT_TRUE(emptyRegionWarnings(*b.build()).empty());
  b.addLabelObject("absent", 20.0, 1, {9, 12}, 0, constantTf(glm::vec3(0, 1, 0), 1.0f));
  b.addRangeObject("too-bright", 5.0, 0, 5.0f, 6.0f, constantTf(glm::vec3(1, 0, 0), 1.0f));
  b.addProxyObject("far", 50.0, tessellateSphere(glm::dvec3(-500, 900, -700), 3.0, 0.1), 0,
                   constantTf(glm::vec3(0, 0, 1), 1.0f));
  b.addProxyObject("near", 50.0, tessellateSphere(glm::dvec3(0.0), 3.0, 0.1), 0,
                   constantTf(glm::vec3(0, 0, 1), 1.0f));
  // Some labels present, some absent (a typo among several): the absent ones are named.
  b.addLabelObject("partly", 20.0, 1, {2, 9, 3, 12}, 0, constantTf(glm::vec3(0, 1, 0), 1.0f));
  b.addLabelObject("all-present", 20.0, 1, {3, 2}, 0, constantTf(glm::vec3(0, 1, 0), 1.0f));
  const std::vector<std::string> warnings = emptyRegionWarnings(*b.build());
  ASSERT_EQ(warnings.size(), 4u);
  EXPECT_NE(warnings[3].find("/objects/5/region/labels/values: object 'partly' has labels 9, 12, "
                             "which occur nowhere in volume 'labels' (its values lie in 0..3); it "
                             "is only its other labels"),
            std::string::npos)
      << warnings[3];
  EXPECT_NE(warnings[0].find("/region/labels/values: object 'absent' has no voxels: labels 9, 12 "
                             "occur nowhere in volume 'labels' (its values lie in 0..3)"),
            std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[1].find("/region/value_range: object 'too-bright' has no voxels"),
            std::string::npos)
      << warnings[1];
  EXPECT_NE(warnings[1].find("'field' 5..6: its values lie in"), std::string::npos) << warnings[1];
  EXPECT_NE(warnings[2].find("/region/proxy: object 'far'"), std::string::npos) << warnings[2];
  EXPECT_NE(warnings[2].find("outside the volume's box"), std::string::npos) << warnings[2];
}

// An object of two labels, one of them a typo, is warned about like one of four.
TEST(EmptyObjects, ATypoAmongTwoLabelsIsNamed) {
  SceneBuilder b = spheresScene(20, CompositingMode::Dvr);
  b.addLabelObject("pair", 20.0, 1, {3, 9}, 0, constantTf(glm::vec3(0, 1, 0), 1.0f));
  const std::vector<std::string> warnings = emptyRegionWarnings(*b.build());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("object 'pair' has label 9, which occurs nowhere in volume "
                             "'labels' (its values lie in 0..3); it is only its other labels"),
            std::string::npos)
      << warnings[0];
}

TEST(EmptyObjects, ProxyOutsideTheViewRendersLikeNoProxy) {
  for (CompositingMode mode :
       {CompositingMode::Dvr, CompositingMode::MimpConical, CompositingMode::AimcObject}) {
    SCOPED_TRACE(compositingModeName(mode));
    SceneBuilder plain = spheresScene(20, mode);
    SceneBuilder withFar = spheresScene(20, mode);
    // Far behind the camera and off the grid: no ray meets it.
    withFar.addProxyObject("far", 50.0, tessellateSphere(glm::dvec3(-500, 900, -700), 3.0, 0.1), 0,
                           constantTf(glm::vec3(0, 0, 1), 1.0f));
    const auto a = renderWithEveryBackend(plain.build());
    const auto b = renderWithEveryBackend(withFar.build());
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t n = 0; n < a.size(); ++n) {
      EXPECT_TRUE(imageIsSane(b[n].result.image)) << b[n].backend;
      const ImageDifference d = compareImages(a[n].result.image, b[n].result.image);
      EXPECT_LE(d.maxAbsError, 1e-6) << b[n].backend;
    }
  }
}

TEST(Cameras, InsideTheVolumeRendersWhatIsAhead) {
  for (CompositingMode mode : {CompositingMode::Dvr, CompositingMode::MimpConical,
                               CompositingMode::AimcImage, CompositingMode::Vpimc}) {
    SCOPED_TRACE(compositingModeName(mode));
    SceneBuilder b = spheresScene(24, mode);
    const Grid& g = b.scene().grid();
    Camera cam;
    cam.projection = Projection::Perspective;
    cam.eye = gridCentre(g) + glm::dvec3(0.0, -3.0, 0.5);
    cam.target = gridCentre(g) + glm::dvec3(0.0, 5.0, 0.0);
    cam.up = glm::dvec3(0, 0, 1);
    cam.fovYDegrees = 80.0;
    b.scene().camera = cam;
    const auto images = renderWithEveryBackend(b.build());
    for (const auto& im : images) {
      EXPECT_TRUE(imageIsSane(im.result.image)) << im.backend;
      // Every ray starts inside the shell and crosses tissue.
      EXPECT_GT(totalAlpha(im.result.image), 0.15 * 32 * 32) << im.backend;
    }
    EXPECT_TRUE(
        backendsAgree(images, std::string("robustness-inside-") + compositingModeName(mode)));
  }
}

// Beer–Lambert through a slab of `thickness` world units with opacity `alpha` per unit distance.
double beerLambert(double alpha, double thickness, double unit) {
  return 1.0 - std::pow(1.0 - alpha, thickness / unit);
}

TEST(FlatGrids, OneSliceVolumeIsOneVoxelThick) {
  Grid g;
  g.dims = {16, 16, 1};
  Volume v(g, VoxelType::Float32);
  for (std::size_t i = 0; i < g.voxelCount(); ++i) v.setValueAt(i, 1.0f);
  SceneBuilder b;
  const int f = b.addField("slice", std::move(v));
  const float alpha = 0.2f;
  b.setRest(f, constantTf(glm::vec3(1.0f), alpha));
  b.orthographicAlongZ();
  const auto images = renderWithEveryBackend(b.build());
  for (const auto& im : images) {
    ASSERT_TRUE(imageIsSane(im.result.image)) << im.backend;
    ASSERT_EQ(im.result.image.width(), 16);
    // The slice covers index z in [-0.5, 0.5]: one unit of travel at unit opacity distance.
    // The sample lattice may put one sample more or less inside: half a unit of slack.
    const double a = im.result.image.at(8, 8).a;
    EXPECT_NEAR(a, beerLambert(alpha, 1.0, 1.0), beerLambert(alpha, 0.5, 1.0) + 1e-6) << im.backend;
    EXPECT_GT(a, 0.0) << im.backend;
  }
  EXPECT_TRUE(backendsAgree(images, "robustness-16x16x1"));
}

TEST(FlatGrids, SingleVoxelVolumeShowsOneSpot) {
  Grid g;
  g.dims = {1, 1, 1};
  Volume v(g, VoxelType::UInt8);
  v.setValueAt(0, 200.0f);
  SceneBuilder b;
  const int f = b.addField("voxel", std::move(v));
  b.setRest(f, rampTf(100.0f, 200.0f, glm::vec3(1.0f, 0.5f, 0.0f), 0.9f));
  b.orbit(20.0, 30.0, 5.0);
  b.scene().render.width = b.scene().render.height = 15;
  const auto images = renderWithEveryBackend(b.build());
  for (const auto& im : images) {
    ASSERT_TRUE(imageIsSane(im.result.image)) << im.backend;
    // The centre pixel looks through the voxel's cube; the corners miss it.
    EXPECT_GT(im.result.image.at(7, 7).a, 0.3) << im.backend;
    EXPECT_EQ(im.result.image.at(0, 0).a, 0.0f) << im.backend;
    EXPECT_EQ(im.result.image.at(14, 14).a, 0.0f) << im.backend;
  }
  EXPECT_TRUE(backendsAgree(images, "robustness-1x1x1"));
}

TEST(Placement, AnisotropicSpacingFollowsBeerLambert) {
  // A slab filling index z in [4, 7] (4 voxels) of spacing 3 along z: 12 world units thick.
  Volume slab = makeSlabPhantom(12, 12, 12, 4, 7);
  const glm::dvec3 spacing(1.0, 1.0, 3.0);
  slab.grid().spacing = spacing;
  slab.grid().indexToWorld = glm::scale(glm::dmat4(1.0), spacing);
  SceneBuilder b;
  const int f = b.addField("slab", std::move(slab));
  const float alpha = 0.05f;
  // A step at 0.5: the interpolated field crosses it half a voxel outside the slab's voxels.
  b.setRest(f, TransferFunction({{0.49f, glm::vec4(1.0f, 1.0f, 1.0f, 0.0f)},
                                 {0.51f, glm::vec4(1.0f, 1.0f, 1.0f, alpha)}}));
  b.orthographicAlongZ();
  const auto scene = b.build();
  ASSERT_DOUBLE_EQ(scene->effectiveOpacityUnitDistance(), 1.0);
  ASSERT_DOUBLE_EQ(scene->effectiveSampleDistance(), 0.5);
  const auto images = renderWithEveryBackend(scene);
  for (const auto& im : images) {
    ASSERT_TRUE(imageIsSane(im.result.image)) << im.backend;
    const double a = im.result.image.at(6, 6).a;
    // 12 world units; one sample (0.5 units) of lattice slack either way.
    EXPECT_NEAR(a, beerLambert(alpha, 12.0, 1.0), 0.02) << im.backend;
  }
  EXPECT_TRUE(backendsAgree(images, "robustness-anisotropic"));
}

TEST(Placement, ObliqueIndexToWorldRendersTheSameObject) {
  // The phantom placed by a rotation about a skew axis, a shear and a translation.
  SpheresPhantom p = makeSpheresPhantom(20);
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), glm::dvec3(40.0, -15.0, 7.0));
  m = glm::rotate(m, glm::radians(37.0), glm::normalize(glm::dvec3(1.0, 2.0, 0.5)));
  glm::dmat4 shear(1.0);
  shear[1][0] = 0.3;   // x += 0.3 y
  shear[2][1] = -0.2;  // y -= 0.2 z
  m = m * shear * glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 1.2, 0.8));
  for (Volume* v : {&p.field, &p.labels}) {
    v->grid().indexToWorld = m;
    // Spacing is the length of each index axis in world, as ITK would report it.
    v->grid().spacing = glm::dvec3(glm::length(glm::dvec3(m[0])), glm::length(glm::dvec3(m[1])),
                                   glm::length(glm::dvec3(m[2])));
  }
  for (CompositingMode mode :
       {CompositingMode::Dvr, CompositingMode::MimpCylindrical, CompositingMode::AimcObject}) {
    SCOPED_TRACE(compositingModeName(mode));
    SceneBuilder b;
    const int f = b.addField("field", Volume(p.field));
    const int l = b.addLabels("labels", Volume(p.labels));
    b.addLabelObject("tumour", 8.0, l, {3}, f, rampTf(0.5f, 1.0f, glm::vec3(1, 0.2f, 0.1f), 0.9f));
    b.setRest(f, rampTf(0.1f, 0.7f, glm::vec3(0.8f), 0.08f));
    b.orbit(10.0, 15.0);
    b.scene().compositing.mode = mode;
    b.scene().render.width = b.scene().render.height = 32;
    FrameRequest request;
    request.auxiliaryOutputs = true;
    const auto images = renderWithEveryBackend(b.build(), request);
    for (const auto& im : images) {
      ASSERT_TRUE(imageIsSane(im.result.image)) << im.backend;
      // The shell is centred on the grid centre, where the orbit looks.
      EXPECT_GT(im.result.image.at(16, 16).a, 0.2) << im.backend;
      EXPECT_LT(im.result.image.at(0, 0).a, im.result.image.at(16, 16).a) << im.backend;
    }
    EXPECT_TRUE(
        backendsAgree(images, std::string("robustness-oblique-") + compositingModeName(mode)));
  }
}

}  // namespace
