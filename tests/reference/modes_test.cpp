// Importance compositing modes of the reference against the paper's definitions (IV-A to IV-C),
// on analytic phantoms seen orthographically along z (pixel (x, y) = voxel column (x, y)).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numbers>

#include "idvr/image_ops.hpp"
#include "idvr/mesh.hpp"
#include "idvr/phantom.hpp"
#include "idvr/reference/renderer.hpp"
#include "reference/frame_context.hpp"
#include "reference/importance.hpp"
#include "support/scene_builder.hpp"

namespace idvr {
namespace {

using test::SceneBuilder;

const Channel& channel(const RenderResult& r, const std::string& name) {
  for (const Channel& c : r.aovs)
    if (c.name == name) return c;
  throw std::runtime_error("no channel " + name);
}

RenderResult renderMode(const std::shared_ptr<const Scene>& scene, CompositingMode mode,
                        bool aovs = true) {
  FrameRequest request;
  request.mode = mode;
  request.auxiliaryOutputs = aovs;
  return reference::makeRenderer(scene)->render(request);
}

struct SpheresScene {
  SpheresPhantom phantom;
  std::shared_ptr<const Scene> scene;
};

SpheresScene spheresScene(int n, Volume labels, double contextOpacity = 0.15,
                          bool removedObject = false) {
  SpheresScene s{makeSpheresPhantom(n), nullptr};
  SceneBuilder b;
  const int field = b.addField("field", s.phantom.field);
  const int lab = b.addLabels("labels", std::move(labels));
  b.addLabelObject("tumour", 10.0, lab, {3}, field,
                   test::rampTf(0.7f, 1.0f, glm::vec3(1.0f, 0.85f, 0.1f), 0.9f));
  if (removedObject)
    b.addLabelObject("removed", 5.0, lab, {4}, field, test::constantTf(glm::vec3(1.0f), 0.0f));
  b.setRest(field, test::rampTf(0.1f, 0.6f, glm::vec3(0.6f, 0.7f, 0.9f), float(contextOpacity)));
  b.orthographicAlongZ();
  b.scene().render.sampleDistance = 0.5;
  s.scene = b.build();
  return s;
}

// Cylindrical MImP: inside the focus footprint the image is the focus over the context behind
// it (built here as a scene whose context in front of the focus's last voxel is relabelled to an
// invisible object); outside the footprint it is plain DVR. The focus is the tumour sphere with
// a slab of context through its middle, so that on most of its columns context lies between
// the focus's first and last voxels: a cut at the first voxel (not the last, docs/model.md 8.3)
// would keep that context and fail.
TEST(ReferenceModes, CylindricalMimpIsFocusOverContextBehind) {
  const int n = 28;
  SpheresPhantom p = makeSpheresPhantom(n);
  int zLo = n, zHi = -1;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        if (p.labels.value(x, y, z) == 3.0f) zLo = std::min(zLo, z), zHi = std::max(zHi, z);
  ASSERT_GE(zHi - zLo, 4);
  const int middle = (zLo + zHi) / 2;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      if (p.labels.value(x, y, middle) == 3.0f)
        p.labels.setValueAt(p.labels.index(x, y, middle), 2.0f);
  const SpheresScene a = spheresScene(n, p.labels);
  Volume cutLabels = p.labels;
  int footprintPixels = 0, contextBetween = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      int first = -1, last = -1;
      for (int z = 0; z < n; ++z)
        if (p.labels.value(x, y, z) == 3.0f) {
          if (first < 0) first = z;
          last = z;
        }
      if (last < 0) continue;
      ++footprintPixels;
      for (int z = first; z < last; ++z)
        if (p.labels.value(x, y, z) != 3.0f) {
          ++contextBetween;
          break;
        }
      for (int z = 0; z < last; ++z)
        if (p.labels.value(x, y, z) != 3.0f) cutLabels.setValueAt(cutLabels.index(x, y, z), 4.0f);
    }
  ASSERT_GT(footprintPixels, 10);
  ASSERT_GT(contextBetween, footprintPixels / 3) << "context between first and last";
  std::printf("%d footprint pixels, %d with context between the focus's first and last voxels\n",
              footprintPixels, contextBetween);
  const SpheresScene b = spheresScene(n, cutLabels, 0.15, /*removedObject=*/true);

  const RenderResult mimp = renderMode(a.scene, CompositingMode::MimpCylindrical);
  const RenderResult dvr = renderMode(a.scene, CompositingMode::Dvr, false);
  const RenderResult expectedInside = renderMode(b.scene, CompositingMode::Dvr, false);
  const Channel& coverage = channel(mimp, "footprint.tumour.coverage");
  int differsFromDvr = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      if (coverage.at(x, y) != 0.0f) {
        ASSERT_EQ(mimp.image.at(x, y), expectedInside.image.at(x, y)) << x << "," << y;
        differsFromDvr += mimp.image.at(x, y) != dvr.image.at(x, y);
      } else {
        ASSERT_EQ(mimp.image.at(x, y), dvr.image.at(x, y)) << x << "," << y;
      }
    }
  EXPECT_GT(differsFromDvr, footprintPixels / 2) << "the cut should change the footprint";
}

// Conical MImP: the countersink depth follows Eq. 1, e_i = e_max - d_i * s_c (d_i in world units
// at the focus depth: here one pixel is one unit), and a steeper slope narrows the cut.
TEST(ReferenceModes, ConicalCountersinkFollowsEquationOne) {
  const int n = 28;
  const SpheresPhantom p = makeSpheresPhantom(n);
  std::map<double, int> cutPixels;
  for (double slope : {0.5, 2.0}) {
    const SpheresScene s = spheresScene(n, p.labels);
    auto scene = std::make_shared<Scene>(*s.scene);
    scene->compositing.countersinkSlope = slope;
    // Perspective too (a second pass below), on an image wider than it is high: there a pixel
    // spans 2 e_max tan(fov/2) / H world units at the focus depth (fov is vertical), not / W.
    for (const bool perspective : {false, true}) {
      if (perspective) {
        scene->camera.projection = Projection::Perspective;
        scene->camera.fovYDegrees = 24.0;
        scene->render.width = n + 12;
      }
      const int w = scene->render.width, h = scene->render.height;
      ASSERT_EQ(h, n);
      const RenderResult r = renderMode(scene, CompositingMode::MimpConical);
      const Channel& cover = channel(r, "footprint.tumour.coverage");
      const Channel& last = channel(r, "footprint.tumour.last");
      const Channel& depth = channel(r, "countersink.depth");
      const Channel& distance = channel(r, "countersink.distance");
      double eMax = -1e30;
      for (int i = 0; i < w * h; ++i)
        if (cover.values[i] != 0.0f) eMax = std::max(eMax, double(last.values[i]));
      const double pixel =
          perspective
              ? 2.0 * eMax * std::tan(scene->camera.fovYDegrees * std::numbers::pi / 360.0) / h
              : scene->camera.orthoHeight / h;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          ASSERT_NEAR(depth.at(x, y), eMax - distance.at(x, y) * pixel * slope, 1e-4)
              << x << "," << y << " slope " << slope << (perspective ? " perspective" : "");
          // The chamfer distance is 0 on the footprint and within 8% + 1 px of the Euclidean one.
          double euclid = 1e30;
          for (int v = 0; v < h; ++v)
            for (int u = 0; u < w; ++u)
              if (cover.at(u, v) != 0.0f) euclid = std::min(euclid, std::hypot(u - x, v - y));
          ASSERT_NEAR(distance.at(x, y), euclid, 0.08 * euclid + 1.0) << x << "," << y;
          if (!perspective && depth.at(x, y) > eMax - 4.0) ++cutPixels[slope];
        }
    }
  }
  EXPECT_GT(cutPixels[0.5], cutPixels[2.0]) << "a steeper countersink must cut fewer pixels";
}

// A MImP conical frame (countersink slope 2) of a rest object over `field`, seen along z, for
// countersink normals on hand-made distance planes; the context points into the scene.
struct CountersinkFrame {
  std::shared_ptr<const Scene> scene;
  reference::FrameContext context;
};

CountersinkFrame countersinkFrame(const Volume& field) {
  SceneBuilder b;
  b.setRest(b.addField("field", field), test::constantTf(glm::vec3(1.0f), 0.1f));
  b.orthographicAlongZ();
  b.scene().compositing.countersinkSlope = 2.0;
  CountersinkFrame frame{b.build(), {}};
  FrameRequest request;
  request.mode = CompositingMode::MimpConical;
  frame.context = reference::makeFrameContext(*frame.scene, request);
  return frame;
}

// The countersink normal (docs/model.md 8.5): n = f + s_c (dd/dx) r - s_c (dd/dy) u, with the
// distance field's central differences in pixels and image y growing downwards. On hand-made
// distance planes d = y and d = x (slope 2) it is exactly f - 2u and f + 2r; d = 3x - y gives
// f + 6r + 2u. At the image's edge the pixel index is clamped, halving the difference.
TEST(ReferenceModes, CountersinkNormalFollowsTheDistanceField) {
  const int n = 8;
  const CountersinkFrame f = countersinkFrame(makeSpheresPhantom(n).field);
  const reference::FrameContext& context = f.context;
  const Camera& cam = context.frame.camera;
  reference::ImportanceMaps maps;
  maps.distance.assign(2, Plane(n, n));
  auto expectNormal = [&](float (*d)(int, int), glm::dvec3 expected, int x, int y) {
    for (int v = 0; v < n; ++v)
      for (int u = 0; u < n; ++u) maps.distance[1].at(u, v) = d(u, v);
    const glm::dvec3 normal = reference::countersinkNormal(context, maps, 1, x, y);
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(normal[a], expected[a], 1e-12) << a << " at " << x << "," << y;
  };
  expectNormal([](int, int y) { return float(y); }, cam.forward() - 2.0 * cam.trueUp(), 3, 4);
  expectNormal([](int x, int) { return float(x); }, cam.forward() + 2.0 * cam.right(), 3, 4);
  expectNormal([](int x, int y) { return float(3 * x - y); },
               cam.forward() + 6.0 * cam.right() + 2.0 * cam.trueUp(), 5, 2);
  expectNormal([](int x, int) { return float(x); }, cam.forward() + 1.0 * cam.right(), 0, 4);
}

// AImC: the levels of all objects at a pixel sum to 1 where any footprint reaches, and equal
// Eq. 2 computed from the footprints (dilated, averaged) and the importances.
TEST(ReferenceModes, AverageImportanceLevelsFollowEquationTwo) {
  const int n = 28;
  const SpheresPhantom p = makeSpheresPhantom(n);
  const SpheresScene s = spheresScene(n, p.labels);
  const RenderResult r = renderMode(s.scene, CompositingMode::AimcImage);
  const CompositingSettings& cs = s.scene->compositing;
  std::vector<Plane> smoothed;
  std::vector<double> importance;
  for (const Object& o : s.scene->objects) {
    const Channel& cov = channel(r, "footprint." + o.name + ".coverage");
    Plane plane(n, n);
    plane.values = cov.values;
    smoothed.push_back(
        boxAverage(dilate(plane, cs.footprintDilationPixels), cs.footprintSmoothingPixels));
    importance.push_back(o.importance);
  }
  int overlapping = 0;
  for (int i = 0; i < n * n; ++i) {
    double sum = 0.0, weights = 0.0;
    for (std::size_t o = 0; o < smoothed.size(); ++o)
      weights += importance[o] * smoothed[o].values[i];
    for (std::size_t o = 0; o < smoothed.size(); ++o) {
      const double level = channel(r, "sparseness." + s.scene->objects[o].name).values[i];
      sum += level;
      if (weights > 0.0) {
        ASSERT_NEAR(level, importance[o] * smoothed[o].values[i] / weights, 1e-6);
      }
    }
    if (weights > 0.0) {
      ASSERT_NEAR(sum, 1.0, 1e-5) << "pixel " << i;
    }
    overlapping += smoothed[0].values[i] > 0.0f && smoothed[1].values[i] > 0.0f;
  }
  EXPECT_GT(overlapping, 20);
}

// Two boxes along z, seen along +z: object-space AImC leaves context *behind* the focus dense
// (the image equals DVR), image-space AImC suppresses it; with the context *in front*, both
// suppress it alike inside the footprint.
// Label 1 the focus (importance 10, field values near 1), label 2 the context (importance 1,
// values near 0.5), seen orthographically along +z, unshaded: the comparisons are about
// opacity and levels.
std::shared_ptr<const Scene> focusAndContextScene(const Volume& field, const Volume& labels,
                                                  float focusAlpha) {
  SceneBuilder b;
  const int f = b.addField("field", field);
  const int l = b.addLabels("labels", labels);
  b.addLabelObject("focus", 10.0, l, {1}, f,
                   test::rampTf(0.6f, 1.0f, glm::vec3(1.0f, 0.3f, 0.1f), focusAlpha));
  b.addLabelObject("context", 1.0, l, {2}, f,
                   test::rampTf(0.2f, 0.5f, glm::vec3(0.2f, 0.6f, 1.0f), 0.4f));
  b.orthographicAlongZ();
  b.scene().render.sampleDistance = 0.5;
  b.scene().lights.clear();
  return b.build();
}

struct Boxes {
  std::shared_ptr<const Scene> scene;
  int n;
};
Boxes boxesScene(bool contextInFront) {
  const int n = 24;
  Grid grid;
  grid.dims = {n, n, n};
  Volume field(grid, VoxelType::Float32), labels(grid, VoxelType::UInt8);
  for (int z = 0; z < n; ++z)
    for (int y = 6; y < 18; ++y)
      for (int x = 6; x < 18; ++x) {
        const bool focus = z >= 10 && z < 14;
        const bool context = contextInFront ? (z >= 2 && z < 8) : (z >= 16 && z < 22);
        if (focus) labels.setValueAt(labels.index(x, y, z), 1);
        if (context) labels.setValueAt(labels.index(x, y, z), 2);
        if (focus || context) field.setValueAt(field.index(x, y, z), focus ? 1.0f : 0.5f);
      }
  return {focusAndContextScene(field, labels, 0.5f), n};
}

TEST(ReferenceModes, ObjectSpaceAimcLeavesContextBehindFocusDense) {
  const Boxes behind = boxesScene(false);
  const RenderResult dvr = renderMode(behind.scene, CompositingMode::Dvr, false);
  const RenderResult object = renderMode(behind.scene, CompositingMode::AimcObject, false);
  const RenderResult image = renderMode(behind.scene, CompositingMode::AimcImage, false);
  EXPECT_EQ(object.image.pixels(), dvr.image.pixels());
  // Image space suppresses the context behind the focus too: the centre pixel loses opacity.
  EXPECT_LT(image.image.at(12, 12).a, dvr.image.at(12, 12).a - 0.01);

  const Boxes front = boxesScene(true);
  const RenderResult objectFront = renderMode(front.scene, CompositingMode::AimcObject, false);
  const RenderResult imageFront = renderMode(front.scene, CompositingMode::AimcImage, false);
  const RenderResult dvrFront = renderMode(front.scene, CompositingMode::Dvr, false);
  EXPECT_LT(objectFront.image.at(12, 12).a, dvrFront.image.at(12, 12).a - 0.01);
  // Both give the occluding context the same S; image space also thins the focus (S = 10/11).
  EXPECT_LT(imageFront.image.at(12, 12).a, objectFront.image.at(12, 12).a);

  // Exactly: where the footprints are whole, Eq. 2 gives the context S = 1 / (1 + 10 + 1) (the
  // invisible rest, importance 1, covers every pixel: docs/model.md 8.4), and
  // object-space AImC is DVR of the same scene with the context's opacity scaled by that S (the
  // opacity scheme scales alpha_0 before the step correction) and the focus dense.
  const RenderResult levels = renderMode(front.scene, CompositingMode::AimcObject);
  const Channel& contextLevel = channel(levels, "sparseness.context");
  ASSERT_NEAR(contextLevel.at(12, 12), 1.0 / 12.0, 1e-7);
  auto scaled = std::make_shared<Scene>(*front.scene);
  scaled->objects[1].appearance.transferFunction =
      test::rampTf(0.2f, 0.5f, glm::vec3(0.2f, 0.6f, 1.0f), float(0.4 / 12.0));
  const RenderResult expected = renderMode(scaled, CompositingMode::Dvr, false);
  int whole = 0;
  for (int y = 0; y < front.n; ++y)
    for (int x = 0; x < front.n; ++x) {
      if (std::abs(contextLevel.at(x, y) - 1.0 / 12.0) > 1e-7) continue;
      ++whole;
      for (int c = 0; c < 4; ++c)
        ASSERT_NEAR(objectFront.image.at(x, y)[c], expected.image.at(x, y)[c], 1e-5)
            << x << "," << y << " channel " << c;
    }
  EXPECT_GE(whole, 16);

  // The level floor (docs/model.md 8.4): sparseness.minimum raises that S to 0.3.
  auto floored = std::make_shared<Scene>(*front.scene);
  floored->objects[1].sparseness.minimum = 0.3f;
  const RenderResult flooredImage = renderMode(floored, CompositingMode::AimcObject, false);
  auto scaledToFloor = std::make_shared<Scene>(*front.scene);
  scaledToFloor->objects[1].appearance.transferFunction =
      test::rampTf(0.2f, 0.5f, glm::vec3(0.2f, 0.6f, 1.0f), float(0.4 * double(0.3f)));
  const RenderResult expectedFloor = renderMode(scaledToFloor, CompositingMode::Dvr, false);
  for (int c = 0; c < 4; ++c)
    EXPECT_NEAR(flooredImage.image.at(12, 12)[c], expectedFloor.image.at(12, 12)[c], 1e-5) << c;
  EXPECT_GT(flooredImage.image.at(12, 12).a, objectFront.image.at(12, 12).a + 0.01);
  // With saturation (docs/model.md 9) the colour moves towards its luminance by S as well:
  // c' = grey + S (c - grey), grey = 0.2126 r + 0.7152 g + 0.0722 b.
  auto desaturated = std::make_shared<Scene>(*front.scene);
  desaturated->objects[1].sparseness.saturation = true;
  const RenderResult desaturatedImage = renderMode(desaturated, CompositingMode::AimcObject, false);
  const glm::vec3 blue(0.2f, 0.6f, 1.0f);
  const float grey = 0.2126f * blue.r + 0.7152f * blue.g + 0.0722f * blue.b;
  auto greyer = std::make_shared<Scene>(*front.scene);
  greyer->objects[1].appearance.transferFunction = test::rampTf(
      0.2f, 0.5f, glm::vec3(grey) + (blue - glm::vec3(grey)) / 12.0f, float(0.4 / 12.0));
  const RenderResult expectedGreyer = renderMode(greyer, CompositingMode::Dvr, false);
  for (int c = 0; c < 4; ++c)
    EXPECT_NEAR(desaturatedImage.image.at(12, 12)[c], expectedGreyer.image.at(12, 12)[c], 1e-5)
        << c;
  // Image space floors every sample's S: the context at 0.3, the focus at its own 10/12.
  const RenderResult flooredImageSpace = renderMode(floored, CompositingMode::AimcImage, false);
  scaledToFloor->objects[0].appearance.transferFunction =
      test::rampTf(0.6f, 1.0f, glm::vec3(1.0f, 0.3f, 0.1f), float(0.5 * 10.0 / 12.0));
  const RenderResult expectedImageSpace = renderMode(scaledToFloor, CompositingMode::Dvr, false);
  for (int c = 0; c < 4; ++c)
    EXPECT_NEAR(flooredImageSpace.image.at(12, 12)[c], expectedImageSpace.image.at(12, 12)[c], 1e-5)
        << c;
}

// The front depth of the object-space modes is min(cut, first hit) (docs/model.md 8.3): a ball
// focus with a context slab behind its centre plane. At the ball's rim its last depth lies far
// in front of e_max (the centre's last depth), and the context there, between the two, is behind
// the focus: on the footprint object-space AImC draws it dense, as DVR does. A front depth of
// the cut alone (e_max on the footprint) would take it as occluding and thin it.
TEST(ReferenceModes, ContextBehindTheFocusRimIsNotOccluding) {
  const int n = 24;
  Grid grid;
  grid.dims = {n, n, n};
  Volume field(grid, VoxelType::Float32), labels(grid, VoxelType::UInt8);
  int behindRim = 0;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const double r =
            std::sqrt((x - 12.0) * (x - 12.0) + (y - 12.0) * (y - 12.0) + (z - 10.0) * (z - 10.0));
        const bool focus = r <= 5.0;
        const bool context =
            !focus && z >= 10 && z < 17 && std::abs(x - 12) <= 7 && std::abs(y - 12) <= 7;
        if (focus) labels.setValueAt(labels.index(x, y, z), 1);
        if (context) labels.setValueAt(labels.index(x, y, z), 2);
        if (focus || context) field.setValueAt(field.index(x, y, z), focus ? 1.0f : 0.5f);
        behindRim += context && z < 15 && std::hypot(x - 12.0, y - 12.0) > 3.0 &&
                     std::hypot(x - 12.0, y - 12.0) < 5.0;
      }
  ASSERT_GT(behindRim, 20) << "context voxels behind the rim, in front of e_max";
  const auto scene = focusAndContextScene(field, labels, 0.3f);
  const RenderResult dvr = renderMode(scene, CompositingMode::Dvr, false);
  const RenderResult object = renderMode(scene, CompositingMode::AimcObject);
  // On the footprint; beside it the countersink around the focus (its cut) thins the context.
  const Channel& cover = channel(object, "footprint.focus.coverage");
  int covered = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      if (cover.at(x, y) != 0.0f) {
        ++covered;
        ASSERT_EQ(object.image.at(x, y), dvr.image.at(x, y)) << x << "," << y;
      }
  EXPECT_GT(covered, 40);
  // The case happens: image-space AImC, which thins the context wherever the footprints
  // overlap, differs at the rim.
  const RenderResult image = renderMode(scene, CompositingMode::AimcImage, false);
  EXPECT_LT(image.image.at(12 + 4, 12).a, dvr.image.at(12 + 4, 12).a - 0.01);
}

// VPImC (Eq. 3): whatever the occluder's thickness, its average accumulated opacity over the
// focus footprint becomes S_o; here S_o = 1 / (1 + 10).
TEST(ReferenceModes, VisibilityPreservingKeepsAverageOccluderOpacity) {
  const int n = 40;
  const SpheresPhantom p = makeSpheresPhantom(n);
  std::vector<double> before;
  for (double azimuth : {0.0, 70.0, 200.0}) {
    SceneBuilder b;
    const int field = b.addField("field", p.field);
    const int lab = b.addLabels("labels", p.labels);
    b.addLabelObject("tumour", 10.0, lab, {3}, field,
                     test::rampTf(0.7f, 1.0f, glm::vec3(1.0f, 0.85f, 0.1f), 0.9f));
    b.setRest(field, test::rampTf(0.1f, 0.6f, glm::vec3(0.6f, 0.7f, 0.9f), 0.04f));
    b.orbit(azimuth, 25.0, 2.5, Projection::Orthographic);
    b.scene().render.width = b.scene().render.height = 96;
    const RenderResult r = renderMode(b.build(), CompositingMode::Vpimc);
    const Channel& cover = channel(r, "footprint.tumour.coverage");
    const Channel& a0 = channel(r, "vpimc.alpha_before");
    const Channel& a1 = channel(r, "vpimc.alpha_after");
    const Channel& s = channel(r, "sparseness.rest");
    double sum0 = 0.0, sum1 = 0.0, level = 0.0;
    int count = 0;
    for (std::size_t i = 0; i < cover.values.size(); ++i) {
      if (cover.values[i] == 0.0f) continue;
      sum0 += a0.values[i];
      sum1 += a1.values[i];
      level += s.values[i];
      ++count;
      ASSERT_LT(a1.values[i], 1.0f) << "no ray may clamp in this scene";
    }
    ASSERT_GT(count, 30);
    EXPECT_NEAR(level / count, 1.0 / 11.0, 1e-6);
    EXPECT_NEAR(sum1 / count, 1.0 / 11.0, 1e-3) << "azimuth " << azimuth;
    before.push_back(sum0 / count);
    // Each pixel, with kappa = S_bar / mean(alpha_before) over F_T: alpha' = min(1, alpha (1 +
    // (kappa - 1) w)), w = 1 on F_T and min(1, f~_T) (the smoothed, dilated footprint) outside
    // it, so the correction fades out over the transition band (docs/model.md 8.5).
    const double kappa = (level / count) / (sum0 / count);
    const CompositingSettings& cs = b.scene().compositing;
    Plane coverPlane(cover.width, cover.height);
    coverPlane.values = cover.values;
    const Plane smoothed =
        boxAverage(dilate(coverPlane, cs.footprintDilationPixels), cs.footprintSmoothingPixels);
    int band = 0;
    for (std::size_t i = 0; i < cover.values.size(); ++i) {
      const double w = cover.values[i] != 0.0f ? 1.0 : std::min(1.0, double(smoothed.values[i]));
      const double expected = std::min(1.0, a0.values[i] * (1.0 + (kappa - 1.0) * w));
      ASSERT_NEAR(a1.values[i], expected, 1e-5) << "pixel " << i << " azimuth " << azimuth;
      band += cover.values[i] == 0.0f && w > 0.0 && w < 1.0 && a0.values[i] > 0.01f;
    }
    EXPECT_GT(band, 20) << "pixels of the transition band with occluders";
  }
  // The views differ in occluder thickness, so the uncorrected opacities differ.
  const auto [lo, hi] = std::minmax_element(before.begin(), before.end());
  EXPECT_GT(*hi - *lo, 0.01);
}

// VPImC: the occluding part takes no more samples once its own opacity reaches the termination
// threshold (docs/model.md 6). A context of opacity 0.5 per unit (1 - 0.5^(1/2) per sample at
// Δt = 1/2) lies in front of a focus slab across the whole image, about 60 samples deep: six
// samples bring the occluding part to 0.875, the seventh to 1 - 0.5^3.5 = 0.912, past the
// threshold 0.9, and there it stays. Fails when the part goes on taking samples (then 1 - 2^-30).
// VPImC with three levels keeps the ray's order (docs/model.md 8.3): the occluding part is what
// lies in front of the top level's front depth, not of any level's. An opaque top slab at the
// front of an 8 x 8 x 40 volume, a middle slab at z 20..24 behind it, a translucent context
// everywhere: nothing lies in front of the top slab, so the occluding part is empty and VPImC
// gives the DVR image. Counting the middle level's front too made the context between the two
// slabs (behind the top one, hidden by it) occluding, and composited it in front of the top.
TEST(ReferenceModes, VisibilityPreservingWithThreeLevelsKeepsTheRayOrder) {
  SceneBuilder b;
  const int field = b.addField("field", makeSlabPhantom(8, 8, 40, 30, 34));
  b.addProxyObject("top", 10.0, tessellateBox({-1, -1, -1}, {8, 8, 4.5}), field,
                   test::constantTf(glm::vec3(1.0f, 0.1f, 0.1f), 1.0f));
  b.addProxyObject("middle", 5.0, tessellateBox({-1, -1, 19.5}, {8, 8, 24.5}), field,
                   test::constantTf(glm::vec3(0.1f, 1.0f, 0.1f), 0.5f));
  b.setRest(field, test::constantTf(glm::vec3(0.1f, 0.1f, 1.0f), 0.2f));
  b.orthographicAlongZ();
  b.scene().render.sampleDistance = 0.5;
  b.scene().render.opacityUnitDistance = 1.0;
  const auto scene = b.build();
  const RenderResult dvr = renderMode(scene, CompositingMode::Dvr, false);
  const RenderResult vpimc = renderMode(scene, CompositingMode::Vpimc);
  const Channel& before = channel(vpimc, "vpimc.alpha_before");
  for (std::size_t i = 0; i < dvr.image.pixels().size(); ++i) {
    EXPECT_EQ(before.values[i], 0.0f) << "pixel " << i;
    for (int c = 0; c < 4; ++c)
      ASSERT_NEAR(vpimc.image.pixels()[i][c], dvr.image.pixels()[i][c], 1e-6)
          << "pixel " << i << " channel " << c;
  }
}

TEST(ReferenceModes, VisibilityPreservingOccluderStopsAtTheThreshold) {
  const RenderResult r = renderMode(test::contextBeforeFocusSlabScene(), CompositingMode::Vpimc);
  const Channel& before = channel(r, "vpimc.alpha_before");
  ASSERT_EQ(before.values.size(), 64u);
  for (std::size_t i = 0; i < before.values.size(); ++i)
    EXPECT_NEAR(before.values[i], 1.0 - std::pow(0.5, 3.5), 1e-6) << "pixel " << i;
}

// The countersink normal's central differences clamp the pixel index to the image on each axis
// (docs/model.md 8.5): on a tall 4 x 8 image with d = y, the normal is f - 2u (slope 2) on every
// row inside and f - u on the top and bottom rows, where the clamped difference is halved.
TEST(ReferenceModes, CountersinkNormalClampsEachAxisOfANonSquareImage) {
  const int w = 4, h = 8;
  Grid grid;
  grid.dims = {w, h, 4};
  const CountersinkFrame f = countersinkFrame(Volume(grid, VoxelType::Float32));
  const reference::FrameContext& context = f.context;
  ASSERT_EQ(context.frame.width, w);
  ASSERT_EQ(context.frame.height, h);
  const Camera& cam = context.frame.camera;
  reference::ImportanceMaps maps;
  maps.distance.assign(2, Plane(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) maps.distance[1].at(x, y) = float(y);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double dy = (y == 0 || y == h - 1) ? 0.5 : 1.0;
      const glm::dvec3 expected = cam.forward() - 2.0 * dy * cam.trueUp();
      const glm::dvec3 normal = reference::countersinkNormal(context, maps, 1, x, y);
      for (int a = 0; a < 3; ++a)
        ASSERT_NEAR(normal[a], expected[a], 1e-12) << a << " at " << x << "," << y;
    }
}

}  // namespace
}  // namespace idvr
