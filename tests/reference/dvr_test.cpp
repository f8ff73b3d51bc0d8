// Plain DVR of the reference against analytic answers, and the invariants every mode keeps
// for scenes without importance differences.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "idvr/frame.hpp"
#include "idvr/mesh.hpp"
#include "idvr/phantom.hpp"
#include "idvr/reference/renderer.hpp"
#include "reference/frame_context.hpp"
#include "reference/sampling.hpp"
#include "support/scene_builder.hpp"

namespace idvr {
namespace {

using test::SceneBuilder;

// The gradient is taken in index space and mapped to world space by the inverse transpose of the
// grid's linear part (docs/model.md 3): on a sheared, anisotropic grid holding a field linear in
// world coordinates, f = a . p, the world gradient is a at every interior point. The inverse
// alone (right for rotations and scalings only) gives another vector here.
TEST(ReferenceDvr, WorldGradientOfALinearFieldOnAShearedGrid) {
  Grid grid;
  grid.dims = {10, 10, 10};
  glm::dmat4 m(1.0);
  m[0] = glm::dvec4(1.0, 0.0, 0.0, 0.0);  // columns: where index steps go in world space
  m[1] = glm::dvec4(0.5, 1.2, 0.0, 0.0);
  m[2] = glm::dvec4(0.3, 0.2, 2.0, 0.0);
  m[3] = glm::dvec4(-4.0, 1.0, 7.0, 1.0);
  grid.indexToWorld = m;
  grid.spacing = {1.0, glm::length(glm::dvec3(m[1])), glm::length(glm::dvec3(m[2]))};
  const glm::dvec3 a(0.3, -0.7, 0.5);
  Volume field(grid, VoxelType::Float32);
  for (int k = 0; k < 10; ++k)
    for (int j = 0; j < 10; ++j)
      for (int i = 0; i < 10; ++i)
        field.setValueAt(field.index(i, j, k),
                         float(glm::dot(a, glm::dvec3(m * glm::dvec4(i, j, k, 1.0)))));
  for (const glm::dvec3 at : {glm::dvec3(4.5, 4.5, 4.5), glm::dvec3(2.25, 6.5, 3.75)}) {
    const glm::dvec3 g = reference::worldGradient(field, at);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(g[c], a[c], 1e-5) << c;
  }
}

// A 9 x 9 x 16 float field of value(voxel index).
Volume floatField9x9x16(const std::function<double(const glm::dvec3&)>& value) {
  Grid grid;
  grid.dims = {9, 9, 16};
  Volume field(grid, VoxelType::Float32);
  for (int k = 0; k < 16; ++k)
    for (int j = 0; j < 9; ++j)
      for (int i = 0; i < 9; ++i)
        field.setValueAt(field.index(i, j, k), float(value(glm::dvec3(i, j, k))));
  return field;
}

// Two-sided Blinn-Phong (docs/model.md 5), on fields whose gradient is known: with the headlight
// (l = v = h) a gradient along the view gives c (k_a + k_d) + k_s whether it points towards the
// eye or away, one across the view gives c k_a, and one at 60 degrees c (k_a + k_d / 2) +
// k_s / 2^p. Every sample of such a field has one colour, so the pixel's colour over its
// opacity is that colour.
TEST(ReferenceDvr, ShadingIsTwoSidedBlinnPhong) {
  const glm::vec3 c(0.5f, 0.3f, 0.1f);
  // Opaque only where the samples' central differences stay inside the grid (a face clamps
  // them, which turns an oblique gradient): values 0.44 .. 0.545, k = 2.4 .. 12.9 on the
  // oblique field's ray below, and everywhere on the others.
  auto shadedColour = [&](glm::dvec3 gradientDirection, bool oblique = false) {
    const Volume field = floatField9x9x16(
        [&](const glm::dvec3& p) { return 0.5 + 0.02 * glm::dot(gradientDirection, p); });
    SceneBuilder b;
    b.setRest(b.addField("f", field), oblique ? TransferFunction({{0.43f, glm::vec4(c, 0.0f)},
                                                                  {0.44f, glm::vec4(c, 0.05f)},
                                                                  {0.545f, glm::vec4(c, 0.05f)},
                                                                  {0.555f, glm::vec4(c, 0.0f)}})
                                              : test::constantTf(c, 0.05f));
    b.orthographicAlongZ();
    const auto scene = b.build();
    const glm::vec4 p = reference::makeRenderer(scene)->render({}).image.at(4, 4);
    return std::pair{glm::dvec3(p) / double(p.a), scene->render.shading};
  };
  for (const double towards : {1.0, -1.0}) {
    const auto [colour, s] = shadedColour({0.0, 0.0, towards});
    for (int ch = 0; ch < 3; ++ch)
      EXPECT_NEAR(colour[ch], std::min(1.0, double(c[ch] * (s.ambient + s.diffuse) + s.specular)),
                  1e-5)
          << "towards " << towards << " channel " << ch;
  }
  const auto [across, s] = shadedColour({1.0, 0.0, 0.0});
  for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(across[ch], c[ch] * s.ambient, 1e-5) << ch;
  const auto [oblique, t] = shadedColour({std::sqrt(3.0) / 2.0, 0.0, -0.5}, true);
  for (int ch = 0; ch < 3; ++ch)
    EXPECT_NEAR(oblique[ch],
                c[ch] * (t.ambient + t.diffuse * 0.5) + t.specular * std::pow(0.5, t.shininess),
                1e-5)
        << ch;
}

// Shading fades in over gradient lengths 0 .. g_flat = 1e-4 × the field's largest magnitude per
// voxel spacing (docs/model.md 5): on 1000 + s·z seen along z with the headlight, the colour is
// c + w (c (k_a + k_d) + k_s - c) with w = s / g_flat below g_flat and 1 above. Opaque only
// where the central differences stay inside the grid (a face halves the gradient).
TEST(ReferenceDvr, ShadingFadesInBelowTheFlatGradient) {
  const glm::vec3 c(0.5f, 0.3f, 0.1f);
  for (const double slope : {0.02, 0.05, 0.08, 0.3}) {
    const Volume field =
        floatField9x9x16([&](const glm::dvec3& p) { return 1000.0 + slope * p.z; });
    const float lo = float(1000.0 + slope * 2), hi = float(1000.0 + slope * 13);
    const float ramp = float(slope * 0.5);
    SceneBuilder b;
    b.setRest(b.addField("f", field), TransferFunction({{lo - ramp, glm::vec4(c, 0.0f)},
                                                        {lo, glm::vec4(c, 0.05f)},
                                                        {hi, glm::vec4(c, 0.05f)},
                                                        {hi + ramp, glm::vec4(c, 0.0f)}}));
    b.orthographicAlongZ();
    const auto scene = b.build();
    const glm::vec4 p = reference::makeRenderer(scene)->render({}).image.at(4, 4);
    ASSERT_GT(p.a, 0.1f) << slope;
    const ShadingSettings& s = scene->render.shading;
    const double flat = 1e-4 * (1000.0 + slope * 15);
    const double weight = std::min(1.0, slope / flat);
    for (int ch = 0; ch < 3; ++ch) {
      const double lit = std::min(1.0, double(c[ch] * (s.ambient + s.diffuse) + s.specular));
      EXPECT_NEAR(double(p[ch]) / double(p.a), c[ch] + weight * (lit - c[ch]), 1e-3)
          << "slope " << slope << " channel " << ch;
    }
  }
}

// A grid filled with the constant 1: every lattice sample inside has the same opacity, so the
// accumulated opacity is exactly 1 - (1 - a0)^(N dt/du) with N the number of samples.
TEST(ReferenceDvr, ConstantSlabFollowsBeerLambert) {
  const int n = 16;
  for (double alpha0 : {0.02, 0.1, 0.3}) {
    SceneBuilder b;
    const int field = b.addField("slab", makeSlabPhantom(n, n, n, 0, n - 1));
    b.setRest(field, test::constantTf(glm::vec3(1.0f, 0.5f, 0.25f), float(alpha0)));
    b.orthographicAlongZ();
    b.scene().render.earlyTermination = 1.0;
    b.scene().render.sampleDistance = 0.37;  // not a divisor of the voxel size
    b.scene().render.opacityUnitDistance = 1.0;
    auto scene = [&] {
      auto s = b.build();
      auto copy = std::make_shared<Scene>(*s);
      copy->objects.back().appearance.shading = false;
      return std::shared_ptr<const Scene>(copy);
    }();
    auto renderer = reference::makeRenderer(scene);
    const RenderResult r = renderer->render({});
    // Every ray runs along z through [-0.5, n - 0.5]; count its lattice points.
    const reference::FrameContext c = reference::makeFrameContext(*scene, {});
    const Ray ray = c.frame.camera.ray(3, 5, n, n);
    const long samples = long(reference::marchRay(c, ray).size());
    const double thickness = double(n);  // world units (unit spacing)
    EXPECT_NEAR(double(samples) * 0.37, thickness, 0.37 + 1e-9);
    const double expected = 1.0 - std::pow(1.0 - alpha0, samples * 0.37 / 1.0);
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const glm::vec4 p = r.image.at(x, y);
        ASSERT_NEAR(p.a, expected, 1e-6) << "pixel " << x << "," << y << " alpha0 " << alpha0;
        EXPECT_NEAR(p.r, expected * 1.0, 1e-6);
        EXPECT_NEAR(p.g, expected * 0.5, 1e-6);
        EXPECT_NEAR(p.b, expected * 0.25, 1e-6);
      }
    // The continuous Beer–Lambert law differs only by the lattice's rounding of the thickness.
    const double sigma = -std::log(1.0 - alpha0);
    EXPECT_NEAR(r.image.at(0, 0).a, 1.0 - std::exp(-sigma * thickness),
                sigma * 0.37 * std::exp(-sigma * (thickness - 0.37)) + 1e-9);
  }
}

TEST(ReferenceDvr, EarlyTerminationStopsAtThreshold) {
  const int n = 16;
  auto renderer = reference::makeRenderer(test::uniformSlabScene(n, 0.5f, 0.9));
  const RenderResult r = renderer->render({});
  // 1 - 0.5^k first reaches 0.9 at k = 4: 0.9375.
  EXPECT_NEAR(r.image.at(4, 4).a, 0.9375, 1e-6);
  EXPECT_EQ(r.stats.raysTerminatedEarly, std::uint64_t(n) * n);
  EXPECT_EQ(r.stats.samples, std::uint64_t(n) * n * 4);
  // One sample per voxel along z: each ray leaves n - 4 of them unreached.
  EXPECT_EQ(r.stats.samplesAfterTermination, std::uint64_t(n) * n * (n - 4));
}

// A scene with one visible object, or with objects of equal importance, renders the same in
// every compositing mode: nothing is more important than anything else.
TEST(ReferenceDvr, NoImportanceDifferenceMeansPlainDvrInEveryMode) {
  const SpheresPhantom p = makeSpheresPhantom(24);
  for (bool equalObjects : {false, true}) {
    SceneBuilder b;
    const int field = b.addField("field", p.field);
    const int labels = b.addLabels("labels", p.labels);
    if (equalObjects) {
      b.addLabelObject("tumour", 1.0, labels, {3}, field,
                       test::rampTf(0.5f, 1.0f, glm::vec3(1, 0.8f, 0.2f), 0.8f));
      b.addLabelObject("organ", 1.0, labels, {2}, field,
                       test::rampTf(0.4f, 0.6f, glm::vec3(0.8f, 0.2f, 0.2f), 0.3f));
    }
    b.setRest(field, test::rampTf(0.1f, 0.3f, glm::vec3(0.9f), 0.2f));
    b.orbit(30, 20);
    b.scene().render.width = b.scene().render.height = 32;
    auto renderer = reference::makeRenderer(b.build());
    const Image dvr = renderer->render({}).image;
    // Image-space AImC is the exception for overlapping equal objects: Eq. 2 gives each S = 1/2
    // where their footprints overlap, so it is checked only for the single object.
    std::vector<CompositingMode> modes = {CompositingMode::MimpCylindrical,
                                          CompositingMode::MimpConical, CompositingMode::AimcObject,
                                          CompositingMode::Vpimc};
    if (!equalObjects) modes.push_back(CompositingMode::AimcImage);
    for (CompositingMode mode : modes) {
      FrameRequest request;
      request.mode = mode;
      const Image image = renderer->render(request).image;
      ASSERT_EQ(image.pixels().size(), dvr.pixels().size());
      for (std::size_t i = 0; i < dvr.pixels().size(); ++i)
        ASSERT_EQ(image.pixels()[i], dvr.pixels()[i])
            << compositingModeName(mode) << " pixel " << i << " equal objects " << equalObjects;
    }
  }
}

// The rest owns what no other object claims, whatever its importance (docs/model.md 4):
// plain DVR gives importance no other role, so raising the rest above the objects changes no
// pixel. Ranked by importance like an object, the rest (which contains everything) used to
// claim every sample of the less important objects, and they vanished.
TEST(ReferenceDvr, TheRestOwnsOnlyWhatNoObjectClaimsWhateverItsImportance) {
  const SpheresPhantom p = makeSpheresPhantom(24);
  std::vector<Image> images;
  for (double restImportance : {0.5, 1.0, 5.0}) {
    SceneBuilder b;
    const int field = b.addField("field", p.field);
    const int labels = b.addLabels("labels", p.labels);
    b.addLabelObject("tumour", 1.0, labels, {3}, field,
                     test::rampTf(0.5f, 1.0f, glm::vec3(1, 0.8f, 0.2f), 0.8f));
    b.addRangeObject("organ", 2.0, field, 0.4f, 0.6f,
                     test::rampTf(0.4f, 0.6f, glm::vec3(0.8f, 0.2f, 0.2f), 0.3f));
    b.setRest(field, test::rampTf(0.1f, 0.3f, glm::vec3(0.2f, 0.3f, 0.9f), 0.05f), restImportance);
    b.orbit(30, 20);
    b.scene().render.width = b.scene().render.height = 32;
    images.push_back(reference::makeRenderer(b.build())->render({}).image);
  }
  // The tumour's warm colour reaches the image at all (the rest's is blue).
  double red = 0.0;
  for (const auto& px : images[0].pixels()) red = std::max(red, double(px.r) - double(px.b));
  EXPECT_GT(red, 0.1);
  for (std::size_t i = 1; i < images.size(); ++i)
    for (std::size_t j = 0; j < images[0].pixels().size(); ++j)
      ASSERT_EQ(images[i].pixels()[j], images[0].pixels()[j]) << "rest " << i << " pixel " << j;
}

// A ray that starts inside a proxy starts inside it (docs/model.md 4): from the centre
// of a sphere proxy of radius 6 (constant green, opacity 0.1 per unit; the rest invisible), every
// ray composites the proxy over its 6 units to the surface and nothing after it:
// 1 - 0.9^6 = 0.47, within one sample of Δt = 0.5. Counting only crossings ahead of the eye made
// the inside outside and the 10 units beyond the sphere inside (1 - 0.9^10 = 0.65).
TEST(ReferenceDvr, ARayFromInsideAProxyStartsInsideIt) {
  const SpheresPhantom p = makeSpheresPhantom(32);
  SceneBuilder b;
  const int field = b.addField("field", p.field);
  const Grid& grid = b.scene().volumes.front().steps.front()->grid();
  const glm::dvec3 centre = gridCentre(grid);
  b.addProxyObject("bubble", 2.0, tessellateSphere(centre, 6.0, 1e-3), field,
                   test::constantTf(glm::vec3(0.1f, 0.9f, 0.2f), 0.1f));
  b.setRest(field, test::constantTf(glm::vec3(0.9f, 0.1f, 0.1f), 0.0f));
  b.scene().render.sampleDistance = 0.5;
  b.scene().render.opacityUnitDistance = 1.0;
  Camera cam;
  cam.projection = Projection::Perspective;
  cam.eye = centre;
  cam.target = centre + glm::dvec3(1.0, 0.0, 0.0);
  cam.up = glm::dvec3(0.0, 0.0, 1.0);
  cam.fovYDegrees = 20.0;
  b.scene().camera = cam;
  b.scene().render.width = b.scene().render.height = 5;
  const Image image = reference::makeRenderer(b.build())->render({}).image;
  const double perSample = 1.0 - std::pow(0.9, 0.5);
  for (const glm::vec4& px : image.pixels()) {
    EXPECT_NEAR(px.a, 1.0 - std::pow(0.9, 6.0), perSample);
    EXPECT_GT(px.g, 4.0f * px.r);
  }
}

TEST(ReferenceDvr, ImageDoesNotDependOnThreadCount) {
  const SpheresPhantom p = makeSpheresPhantom(20);
  SceneBuilder b;
  const int field = b.addField("field", p.field);
  b.setRest(field, test::rampTf(0.1f, 1.0f, glm::vec3(0.9f, 0.7f, 0.5f), 0.4f));
  b.orbit(45, 30);
  b.scene().render.width = b.scene().render.height = 24;
  auto renderer = reference::makeRenderer(b.build());
  FrameRequest one, two;
  one.threads = 1;
  two.threads = 2;
  EXPECT_EQ(renderer->render(one).image.pixels(), renderer->render(two).image.pixels());
}

}  // namespace
}  // namespace idvr
