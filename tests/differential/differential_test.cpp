// The fast backend against the reference (docs/fast.md, "Tolerances"): every compositing mode,
// sparseness scheme and local style, three cameras (orthographic, perspective, inside the
// volume), seeded random scenes, the example scenes on the real data; and the fast backend's own
// invariants: skipping on == off, 1 thread == 2 threads and AOVs on == off bit for bit, every
// Highway target within tolerance of the scalar one.
#include <gtest/gtest.h>

#include <hwy/targets.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <random>
#include <sstream>
#include <utility>

#include "idvr/error.hpp"
#include "idvr/fast/renderer.hpp"
#include "idvr/frame.hpp"
#include "idvr/phantom.hpp"
#include "idvr/reference/renderer.hpp"
#include "idvr/scene_io.hpp"
#include "support/scene_builder.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

using test::SceneBuilder;

// Tolerances (docs/fast.md): the fast backend classifies in float with FMAs where the
// reference uses double; membership and the lattice are decided identically.
constexpr double kMaxError = 2.0 / 255.0;
constexpr double kMaxFractionAbove = 0.001;
constexpr double kMaxRmse = 0.5 / 255.0;
// No pixel, however isolated, beyond this: the fraction above lets 2 of a 48x48 image's pixels
// be anything (a pixel left black, or dimmed by a tenth, passed it). The rare discrete flips
// the fraction allows for stay far below it: the largest error over 4 800 seeded random
// comparisons (400 seeds, every mode, Embree proxies included) was 1.94/255 (docs/fast.md).
constexpr double kMaxErrorAnyPixel = 8.0 / 255.0;

bool withinTolerance(const ImageDifference& d) {
  return d.fractionAbove <= kMaxFractionAbove && d.rmse <= kMaxRmse &&
         d.maxAbsError <= kMaxErrorAnyPixel;
}

enum class View { Orthographic, Perspective, Inside };
const char* viewName(View v) {
  return v == View::Orthographic ? "ortho" : v == View::Perspective ? "persp" : "inside";
}

void setView(Scene& scene, View view, int size) {
  const Grid& g = scene.grid();
  const glm::dvec3 centre = gridCentre(g);
  const double radius = gridBoundingRadius(g);
  Camera cam;
  cam.up = glm::dvec3(0.0, 0.0, 1.0);
  switch (view) {
    case View::Orthographic:
      cam.projection = Projection::Orthographic;
      cam.eye = centre + glm::dvec3(-2.0 * radius, -1.1 * radius, 0.7 * radius);
      cam.orthoHeight = 2.1 * radius;
      break;
    case View::Perspective:
      cam.projection = Projection::Perspective;
      cam.eye = centre + glm::dvec3(1.3 * radius, -2.0 * radius, 1.0 * radius);
      cam.fovYDegrees = 35.0;
      break;
    case View::Inside:
      cam.projection = Projection::Perspective;
      cam.eye = centre + glm::dvec3(0.15 * radius, -0.4 * radius, 0.1 * radius);
      cam.fovYDegrees = 70.0;
      break;
  }
  cam.target = centre;
  scene.camera = cam;
  scene.render.width = size;
  scene.render.height = size;
}

std::string describe(const ImageDifference& d) {
  std::ostringstream s;
  s << "max=" << d.maxAbsError * 255 << "/255 rmse=" << d.rmse * 255
    << "/255 fractionAbove2/255=" << d.fractionAbove;
  return s.str();
}

// One scene's renderers, reused across requests (as a program would: per-scene caches included).
struct Backends {
  explicit Backends(const std::shared_ptr<const Scene>& scene)
      : scene(scene),
        reference(reference::makeRenderer(scene)),
        fast(fast::makeRenderer(scene)),
        exact(hasProxy(*scene) ? fast::makeRenderer(scene, bruteForceProxies()) : nullptr) {}
  // Without proxies, brute-force and Embree crossings are the same code path: nothing to compare.
  static bool hasProxy(const Scene& scene) {
    for (const Object& o : scene.objects)
      if (std::holds_alternative<ProxyRegion>(o.region)) return true;
    return false;
  }
  static fast::FastOptions bruteForceProxies() {
    fast::FastOptions options;
    options.embreeProxies = false;
    return options;
  }
  std::shared_ptr<const Scene> scene;
  std::unique_ptr<Renderer> reference, fast, exact;  // exact: brute-force proxy crossings, if any
};

// Renders with both backends and checks the tolerances; leaves pictures on failure.
// `requireContent`: the reference image must show something (random scenes may be nearly empty).
void expectMatch(Backends& backends, const FrameRequest& request, const std::string& name,
                 bool requireContent = true) {
  const RenderResult ref = backends.reference->render(request);
  const RenderResult fast = backends.fast->render(request);
  ASSERT_EQ(fast.stats.backend, "fast");
  // Early termination stops a ray at the sample where the reference's does, so both count the
  // same rays and the same lattice points left unreached. The kernel classifies in float, so a
  // ray whose opacity reaches the threshold within rounding may stop a sample apart: a few such
  // rays in a thousand, a few samples each.
  const long slack = std::max(1L, long(ref.image.pixels().size()) / 1000);
  EXPECT_LE(std::labs(long(ref.stats.raysTerminatedEarly) - long(fast.stats.raysTerminatedEarly)),
            slack)
      << name << ": rays terminated early, reference " << ref.stats.raysTerminatedEarly << ", fast "
      << fast.stats.raysTerminatedEarly;
  // Such a ray may then run on through transparent samples until the next one with opacity
  // stops it, so its lattice points left unreached may differ by up to a ray's length (seeds 155
  // and 229 of SeededRandomScenes: 8 and 10 points, with images equal to 0.002/255).
  const long longestRay = long(std::ceil(2.0 * gridBoundingRadius(backends.scene->grid()) /
                                         backends.scene->effectiveSampleDistance())) +
                          2;
  EXPECT_LE(
      std::labs(long(ref.stats.samplesAfterTermination) - long(fast.stats.samplesAfterTermination)),
      slack * longestRay)
      << name << ": lattice points after termination, reference "
      << ref.stats.samplesAfterTermination << ", fast " << fast.stats.samplesAfterTermination;
  const ImageDifference d = compareImages(ref.image, fast.image, kMaxError);
  const bool ok = withinTolerance(d);
  EXPECT_TRUE(ok) << name << ": " << describe(d);
  if (std::getenv("IDVR_DIFF_VERBOSE")) std::printf("%s: %s\n", name.c_str(), describe(d).c_str());
  if (!ok) writeComparisonImages(name, ref.image, fast.image);
  // Something must be on screen, or the comparison proves nothing.
  double alpha = 0.0;
  for (const glm::vec4& p : ref.image.pixels()) alpha += p.a;
  if (requireContent) {
    EXPECT_GT(alpha, 1.0) << name << ": the reference image is empty";
  }
  if (request.auxiliaryOutputs) {
    // Footprints and everything derived from them are exact with brute-force proxy crossings
    // (same lattice, same owners). Embree's float crossings may move a lattice point that lies
    // within rounding of a proxy surface to the other side (docs/fast.md): a few pixels at most.
    const RenderResult exact = backends.exact ? backends.exact->render(request) : fast;
    const std::size_t pixels = ref.image.pixels().size();
    for (const auto& [result, allowed] :
         {std::pair{&exact, std::size_t(0)}, std::pair{&fast, pixels / 1000}}) {
      ASSERT_EQ(ref.aovs.size(), result->aovs.size()) << name;
      for (std::size_t i = 0; i < ref.aovs.size(); ++i) {
        EXPECT_EQ(ref.aovs[i].name, result->aovs[i].name);
        // Rendered opacities (VPImC's occluding part before and after Eq. 3) differ by rounding:
        // the images' per-channel error bound; every other channel is exact.
        const bool rendered = ref.aovs[i].name.rfind("vpimc.", 0) == 0;
        std::size_t differ = 0;
        for (std::size_t p = 0; p < ref.aovs[i].values.size(); ++p) {
          const float a = ref.aovs[i].values[p], b = result->aovs[i].values[p];
          if (std::isnan(a) && std::isnan(b)) continue;
          if (rendered ? !(std::abs(a - b) <= kMaxError) : a != b) ++differ;
        }
        EXPECT_LE(differ, allowed) << name << ": channel " << ref.aovs[i].name
                                   << (allowed ? " (Embree)" : " (brute force)");
      }
    }
    const ImageDifference d2 = compareImages(ref.image, exact.image, kMaxError);
    EXPECT_TRUE(withinTolerance(d2)) << name << " (brute-force proxies): " << describe(d2);
    // Without AOVs the fast backend computes only the maps the mode reads and walks less of each
    // ray for its footprints (docs/fast.md); the maps it reads are the same, so is the image.
    FrameRequest plain = request;
    plain.auxiliaryOutputs = false;
    const RenderResult withoutAovs = backends.fast->render(plain);
    EXPECT_TRUE(withoutAovs.aovs.empty());
    const ImageDifference d3 = compareImages(fast.image, withoutAovs.image, 0.0);
    EXPECT_EQ(d3.maxAbsError, 0.0) << name << " without AOVs: " << describe(d3);
    if (d3.maxAbsError != 0.0)
      writeComparisonImages(name + "_without_aovs", fast.image, withoutAovs.image);
  }
}

void expectMatch(const std::shared_ptr<const Scene>& scene, const FrameRequest& request,
                 const std::string& name, bool requireContent = true) {
  Backends backends(scene);
  expectMatch(backends, request, name, requireContent);
}

// Nested spheres: a tumour (focus, label 3), the organ (label 2, value range on the field) and
// the shell as the rest.
struct Spheres {
  SpheresPhantom phantom = makeSpheresPhantom(24);
};
const Spheres& spheres() {
  static const Spheres s;
  return s;
}

TransferFunction contextTf(float alpha) {
  return TransferFunction({{0.0f, {0.0f, 0.0f, 0.0f, 0.0f}},
                           {0.2f, {0.9f, 0.5f, 0.3f, 0.0f}},
                           {0.35f, {0.9f, 0.6f, 0.4f, alpha}},
                           {0.7f, {0.3f, 0.8f, 0.5f, alpha * 1.5f}},
                           {1.0f, {1.0f, 1.0f, 1.0f, alpha * 0.5f}}});
}

SceneBuilder spheresBuilder() {
  const SpheresPhantom& p = spheres().phantom;
  SceneBuilder b;
  const int field = b.addField("field", p.field);
  const int labels = b.addLabels("labels", p.labels);
  b.addLabelObject("tumour", 10.0, labels, {3}, field,
                   test::rampTf(0.7f, 1.0f, glm::vec3(1.0f, 0.85f, 0.1f), 0.9f));
  b.addRangeObject("organ", 4.0, field, 0.5f, 0.7f, contextTf(0.25f));
  b.setRest(field, contextTf(0.12f));
  b.scene().render.sampleDistance = 0.5;
  return b;
}

TEST(FastDifferential, DvrEveryLocalStyleEveryCamera) {
  for (LocalStyle style : {LocalStyle::Dvr, LocalStyle::Mip, LocalStyle::Xray, LocalStyle::Contour})
    for (View view : {View::Orthographic, View::Perspective, View::Inside}) {
      SceneBuilder b = spheresBuilder();
      b.object(1).appearance.style = style;
      b.object(1).appearance.contour.gradientHigh = 0.1f;
      Scene scene = *b.build();
      scene.objects.back().appearance.style =
          style == LocalStyle::Dvr ? LocalStyle::Dvr : LocalStyle::Xray;
      setView(scene, view, 48);
      FrameRequest request;
      request.mode = CompositingMode::Dvr;
      request.auxiliaryOutputs = true;
      expectMatch(std::make_shared<const Scene>(scene), request,
                  std::string("dvr_style") + std::to_string(int(style)) + "_" + viewName(view));
    }
}

TEST(FastDifferential, EveryModeEverySparsenessScheme) {
  const CompositingMode modes[] = {CompositingMode::Dvr,         CompositingMode::MimpCylindrical,
                                   CompositingMode::MimpConical, CompositingMode::AimcImage,
                                   CompositingMode::AimcObject,  CompositingMode::Vpimc};
  const SparsenessScheme schemes[] = {SparsenessScheme::Opacity, SparsenessScheme::ScreenDoor,
                                      SparsenessScheme::Thinning, SparsenessScheme::Style};
  for (CompositingMode mode : modes)
    for (SparsenessScheme scheme : schemes)
      for (View view : {View::Orthographic, View::Perspective}) {
        SceneBuilder b = spheresBuilder();
        Scene scene = *b.build();
        for (Object& o : scene.objects) {
          if (o.name == "tumour") continue;
          o.sparseness.scheme = scheme;
          o.sparseness.saturation = true;
          o.sparseness.sparseStyle = o.isRest() ? LocalStyle::Contour : LocalStyle::Xray;
          o.appearance.contour.gradientHigh = 0.1f;
        }
        scene.compositing.countersinkSlope = 0.8;
        setView(scene, view, 48);
        FrameRequest request;
        request.mode = mode;
        request.auxiliaryOutputs = true;
        expectMatch(std::make_shared<const Scene>(scene), request,
                    std::string(compositingModeName(mode)) + "_scheme" +
                        std::to_string(int(scheme)) + "_" + viewName(view));
      }
}

// The context's own style other than DVR at levels below 1 (AImC gives them; docs/model.md 7
// and 9): MIP, x-ray and contour segments, levelled under the opacity scheme (with saturation)
// and left whole under the screen door, thinning and the style scheme (whose sparse style is
// x-ray or contour). DvrEveryLocalStyleEveryCamera sees these styles at level 1 only, and the
// test above gives the context DVR as its own style. In object space the level changes along a
// ray (S in front of the focus, 1 behind it), but screen-door and thinning samples are
// composited at level 1, so a segment must not end where the ray passes the front depth.
TEST(FastDifferential, EveryLocalStyleUnderEverySparsenessScheme) {
  const SparsenessScheme schemes[] = {SparsenessScheme::Opacity, SparsenessScheme::ScreenDoor,
                                      SparsenessScheme::Thinning, SparsenessScheme::Style};
  for (CompositingMode mode : {CompositingMode::AimcImage, CompositingMode::AimcObject})
    for (LocalStyle style : {LocalStyle::Mip, LocalStyle::Xray, LocalStyle::Contour})
      for (SparsenessScheme scheme : schemes) {
        SceneBuilder b = spheresBuilder();
        Scene scene = *b.build();
        for (Object& o : scene.objects) {
          if (o.name == "tumour") continue;
          o.appearance.style = style;
          o.appearance.contour.gradientHigh = 0.1f;
          o.sparseness.scheme = scheme;
          o.sparseness.saturation = true;
          o.sparseness.sparseStyle =
              style == LocalStyle::Contour ? LocalStyle::Xray : LocalStyle::Contour;
        }
        setView(scene, View::Perspective, 48);
        FrameRequest request;
        request.mode = mode;
        request.auxiliaryOutputs = true;
        expectMatch(std::make_shared<const Scene>(scene), request,
                    std::string(compositingModeName(mode)) + "_style" + std::to_string(int(style)) +
                        "_scheme" + std::to_string(int(scheme)));
      }
}

// Every compositing mode with AOVs, fast against reference; `prefix` + the mode names each.
void expectMatchInEveryMode(const Scene& scene, const std::string& prefix) {
  const auto shared = std::make_shared<const Scene>(scene);
  for (CompositingMode mode :
       {CompositingMode::Dvr, CompositingMode::MimpCylindrical, CompositingMode::MimpConical,
        CompositingMode::AimcImage, CompositingMode::AimcObject, CompositingMode::Vpimc}) {
    FrameRequest request;
    request.mode = mode;
    request.auxiliaryOutputs = true;
    expectMatch(shared, request, prefix + compositingModeName(mode));
  }
}

// A rest more important than the objects still owns only what they leave (docs/model.md
// 4): both backends, every mode, the rest at importance 20 above the tumour's 10 and the
// organ's 4, so the levels, cuts and occluders change with it while ownership does not.
TEST(FastDifferential, ARestAboveTheObjectsOwnsOnlyWhatTheyLeave) {
  SceneBuilder b = spheresBuilder();
  Scene scene = *b.build();
  scene.objects.back().importance = 20.0;
  setView(scene, View::Perspective, 48);
  expectMatchInEveryMode(scene, "rest_above_");
}

// Images wider than high and higher than wide, in every mode and both projections: the
// footprint maps, the countersink's pixel size (2 e_max tan(fov/2) / H at the focus depth, fov
// vertical), its normal's clamped differences and every per-pixel index must keep the two axes
// apart. Every other differential scene is square.
TEST(FastDifferential, NonSquareImagesInEveryMode) {
  for (View view : {View::Perspective, View::Orthographic})
    for (const auto& [width, height] : {std::pair{56, 34}, std::pair{30, 50}}) {
      SceneBuilder b = spheresBuilder();
      Scene scene = *b.build();
      setView(scene, view, width);
      scene.render.height = height;
      scene.compositing.countersinkSlope = 0.8;
      expectMatchInEveryMode(scene, std::string(viewName(view)) + "_" + std::to_string(width) +
                                        "x" + std::to_string(height) + "_");
    }
}

// An eye inside a proxy starts inside it (docs/model.md 4): the crossings behind the ray's
// origin count, in both backends, with Embree crossings and brute-force ones. A sphere proxy
// around the inside view's eye, more important than the tumour, in every mode.
TEST(FastDifferential, AnEyeInsideAProxyStartsInsideIt) {
  SceneBuilder b = spheresBuilder();
  Scene probe = *b.build();
  setView(probe, View::Inside, 40);
  const double radius = gridBoundingRadius(probe.grid());
  b.addProxyObject("bubble", 12.0, tessellateSphere(probe.camera.eye, 0.35 * radius, 0.05), 0,
                   test::constantTf(glm::vec3(0.1f, 0.9f, 0.2f), 0.08f));
  Scene scene = *b.build();
  setView(scene, View::Inside, 40);
  expectMatchInEveryMode(scene, "eye_in_proxy_");
}

// Rays in the plane of a proxy's flat face: a rod at 45 degrees whose cap plane holds the view
// direction, seen from above, orthographic and from an eye in that plane. The pixels on the
// image's anti-diagonal look along the cap. Embree's float test once took such rays as crossing
// the cap at arbitrary depths, and the fast backend then took the rest of each ray as inside the
// rod: a fifth of the pixels apart from the reference in conical MImP (the audit of December 17).
TEST(FastDifferential, RaysAlongAProxysFaceCountItsCrossingsRight) {
  SceneBuilder b = spheresBuilder();
  const Scene probe = *b.build();
  const glm::dvec3 centre = gridCentre(probe.grid());
  const double radius = gridBoundingRadius(probe.grid());
  const double reach = 0.35 * radius;
  b.addProxyObject("rod", 12.0,
                   tessellateCylinder(centre, centre + glm::dvec3(reach, reach, 0.0), 0.12 * radius,
                                      0.12 * radius / 1000.0),
                   0, test::constantTf(glm::vec3(0.9f, 0.2f, 0.2f), 0.6f));
  for (Projection projection : {Projection::Orthographic, Projection::Perspective}) {
    Scene scene = *b.build();
    Camera cam;
    cam.projection = projection;
    cam.eye = centre + glm::dvec3(0.0, 0.0, 2.5 * radius);
    cam.target = centre;
    cam.up = glm::dvec3(0.0, 1.0, 0.0);
    cam.orthoHeight = 2.1 * radius;
    cam.fovYDegrees = 45.0;
    scene.camera = cam;
    scene.render.width = scene.render.height = 48;
    expectMatchInEveryMode(
        scene, projection == Projection::Orthographic ? "cap_plane_ortho_" : "cap_plane_persp_");
  }
}

// A sample that a screen door or thinning leaves out still ends another object's segment
// (docs/model.md 7): the rest in the x-ray style around a screen-doored (or thinned) organ, whose
// undrawn samples split the rest's segments, in every mode and with the ray's own view inside.
TEST(FastDifferential, UndrawnSamplesEndAnotherObjectsSegment) {
  for (SparsenessScheme scheme : {SparsenessScheme::ScreenDoor, SparsenessScheme::Thinning})
    for (View view : {View::Orthographic, View::Perspective}) {
      SceneBuilder b = spheresBuilder();
      b.object(1).sparseness.scheme = scheme;
      b.object(1).sparseness.screenDoorPeriod = 3;
      Scene scene = *b.build();
      scene.objects.back().appearance.style = LocalStyle::Xray;
      setView(scene, view, 48);
      expectMatchInEveryMode(scene, std::string("undrawn_scheme") + std::to_string(int(scheme)) +
                                        "_" + viewName(view) + "_");
    }
}

// VPImC's occluding part stops at the termination threshold (docs/model.md 6) in both backends:
// a context of opacity 0.5 per unit in front of a focus slab, threshold 0.9, so the part stops
// after seven of its 60-odd samples; images and AOVs (vpimc.alpha_before among them) compared.
TEST(FastDifferential, VisibilityPreservingOccluderStopsAtTheThreshold) {
  const auto scene = test::contextBeforeFocusSlabScene();
  for (const int threads : {1, 2}) {
    FrameRequest request;
    request.mode = CompositingMode::Vpimc;
    request.auxiliaryOutputs = true;
    request.threads = threads;
    expectMatch(scene, request, "vpimc_occluder_threshold_threads" + std::to_string(threads));
  }
}

// The kernel's special cases against the reference: the opacity correction's square-root forms
// (Δt/Δu = 1, 1/4, 1/8; 1/2 is every other test's) and its general form, the specular power by
// squaring (whole shininess) and by exp/log (fractional), and a transfer function of more points
// than a vector holds (evaluated by gathers, not in registers).
TEST(FastDifferential, KernelSpecialCases) {
  struct Case {
    double sampleDistance;
    float shininess;
    bool longTf;
  };
  for (const Case c : {Case{1.0, 32.0f, false}, Case{0.25, 32.0f, false}, Case{0.125, 32.0f, false},
                       Case{0.3, 7.5f, false}, Case{0.5, 20.0f, true}}) {
    SceneBuilder b = spheresBuilder();
    Scene scene = *b.build();
    scene.render.sampleDistance = c.sampleDistance;
    scene.render.opacityUnitDistance = 1.0;
    scene.render.shading.shininess = c.shininess;
    if (c.longTf) {
      std::vector<ControlPoint> points;
      for (int i = 0; i < 20; ++i) {
        const float v = 0.05f * float(i);
        points.push_back({v, {0.5f + 0.5f * v, 0.3f, 1.0f - v, i % 3 == 0 ? 0.0f : 0.3f * v}});
      }
      for (Object& o : scene.objects)
        if (o.name == "organ") o.appearance.transferFunction = TransferFunction(points);
    }
    setView(scene, View::Perspective, 48);
    FrameRequest request;
    request.mode = CompositingMode::Dvr;
    expectMatch(std::make_shared<const Scene>(scene), request,
                "kernel_dt" + std::to_string(c.sampleDistance) + "_shininess" +
                    std::to_string(c.shininess) + (c.longTf ? "_longtf" : ""));
  }
}

// Random transfer functions, importances, styles, schemes and a box proxy (unless withProxy is
// false; then the rest is transparent or has no field half of the time, so that most macrocells
// add nothing).
std::shared_ptr<const Scene> randomScene(std::mt19937& rng, View view, bool withProxy = true) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  auto randomTf = [&] {
    std::vector<ControlPoint> pts;
    const int count = 2 + int(u(rng) * 5);
    float v = -0.1f;
    for (int i = 0; i < count; ++i) {
      v += 0.05f + u(rng) * 0.4f;
      pts.push_back({v, {u(rng), u(rng), u(rng), u(rng) < 0.3f ? 0.0f : u(rng) * 0.6f}});
    }
    return TransferFunction(pts);
  };
  const SpheresPhantom& p = spheres().phantom;
  SceneBuilder b;
  const int field = b.addField("field", p.field);
  const int labels = b.addLabels("labels", p.labels);
  b.addLabelObject("tumour", 1.0 + std::floor(u(rng) * 3) * 4, labels, {3}, field, randomTf());
  b.addRangeObject("organ", 1.0 + std::floor(u(rng) * 3) * 2, field, 0.5f, 0.7f, randomTf());
  const glm::dvec3 c = p.centre + glm::dvec3(u(rng) * 6 - 3, u(rng) * 6 - 3, u(rng) * 6 - 3);
  if (withProxy)
    b.addProxyObject(
        "box", 1.0 + std::floor(u(rng) * 3) * 3,
        tessellateBox(c - glm::dvec3(3.0 + u(rng) * 3), c + glm::dvec3(2.0 + u(rng) * 3)), field,
        randomTf());
  const float restKind = withProxy ? 1.0f : u(rng);
  if (restKind < 0.25f)
    b.setRest(-1, TransferFunction());  // no field: its samples add nothing, not even a zero
  else if (restKind < 0.5f)
    b.setRest(field, test::constantTf(glm::vec3(1.0f), 0.0f));
  else
    b.setRest(field, randomTf());
  Scene scene = *b.build();
  const LocalStyle styles[] = {LocalStyle::Dvr, LocalStyle::Mip, LocalStyle::Xray,
                               LocalStyle::Contour};
  for (Object& o : scene.objects) {
    o.appearance.style = u(rng) < 0.5f ? LocalStyle::Dvr : styles[int(u(rng) * 3.99f)];
    o.appearance.shading = u(rng) < 0.7f;
    o.appearance.contour.gradientHigh = 0.05f + u(rng) * 0.1f;
    o.sparseness.scheme = SparsenessScheme(int(u(rng) * 3.99f));
    o.sparseness.saturation = u(rng) < 0.5f;
    o.sparseness.sparseStyle = styles[1 + int(u(rng) * 2.99f)];
    o.sparseness.minimum = u(rng) < 0.3f ? 0.2f : 0.0f;
  }
  Light directional;
  directional.headlight = false;
  directional.direction = glm::dvec3(u(rng) - 0.5, u(rng) - 0.5, -1.0);
  directional.colour = glm::vec3(0.5f);
  if (u(rng) < 0.5f) scene.lights.push_back(directional);
  scene.render.sampleDistance = 0.4 + u(rng) * 0.4;
  scene.compositing.countersinkSlope = 0.5 + u(rng);
  setView(scene, view, 40);
  validateScene(scene);
  return std::make_shared<const Scene>(scene);
}

TEST(FastDifferential, SeededRandomScenes) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  const CompositingMode modes[] = {CompositingMode::Dvr,         CompositingMode::MimpCylindrical,
                                   CompositingMode::MimpConical, CompositingMode::AimcImage,
                                   CompositingMode::AimcObject,  CompositingMode::Vpimc};
  for (int i = 0; i < 12; ++i) {
    const View view = View(i % 3);
    const auto scene = randomScene(rng, view);
    FrameRequest request;
    request.mode = modes[i % 6];
    request.auxiliaryOutputs = true;
    expectMatch(scene, request,
                "random_seed" + std::to_string(seed) + "_" + std::to_string(i) + "_" +
                    compositingModeName(*request.mode),
                /*requireContent=*/false);
  }
}

void expectBitwiseEqual(const Image& a, const Image& b, const std::string& what) {
  ASSERT_EQ(a.pixels().size(), b.pixels().size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.pixels().size(); ++i)
    if (a.pixels()[i] != b.pixels()[i]) ++differ;
  EXPECT_EQ(differ, 0u) << what;
}

// MImP conical hands the first sample past a cut the countersink normal (docs/model.md 8.5). A
// contour context reads that normal, not the field's gradient, so its intensity there is not 0
// even where every voxel the sample reads is 0. The fast backend's zero blocks (non-DVR
// segments over +0 voxels, known to add nothing) took such samples as zero: the contour's
// rim along the cut went missing with skipping on (found by the differential fuzz target, in a
// time step whose field had zeros). Here the field is 0 in front of a focus box, so the cut's
// cone lies in zero voxels over most of its rim.
TEST(FastDifferential, ContourPastAConicalCutReadsTheCountersinkNormalInZeroBlocks) {
  Grid grid;
  grid.dims = {24, 24, 40};
  Volume field(grid, VoxelType::UInt8), labels(grid, VoxelType::UInt8);
  for (int k = 0; k < 40; ++k)
    for (int j = 0; j < 24; ++j)
      for (int i = 0; i < 24; ++i) {
        const bool focus = i >= 9 && i <= 14 && j >= 9 && j <= 14 && k >= 30 && k <= 34;
        field.setValueAt(field.index(i, j, k), k < 26 ? 0.0f : float(60 + 5 * ((i + j) % 7)));
        labels.setValueAt(labels.index(i, j, k), focus ? 1.0f : 0.0f);
      }
  SceneBuilder b;
  const int f = b.addField("field", std::move(field));
  const int l = b.addLabels("labels", std::move(labels));
  b.addLabelObject("focus", 10.0, l, {1}, f, test::constantTf(glm::vec3(1.0f, 0.8f, 0.2f), 0.8f));
  b.setRest(f, test::rampTf(10.0f, 100.0f, glm::vec3(0.3f, 0.5f, 0.9f), 0.05f));
  b.orthographicAlongZ();
  Scene scene = *b.build();
  Object& rest = scene.objects.back();
  rest.appearance.style = LocalStyle::Contour;
  rest.appearance.contour.sharpness = 1.0f;
  rest.appearance.contour.gradientLow = 0.0f;
  rest.appearance.contour.gradientHigh = 0.5f;
  scene.compositing.countersinkSlope = 1.0;
  scene.render.sampleDistance = 0.5;
  setView(scene, View::Perspective, 40);
  const auto shared = std::make_shared<const Scene>(scene);
  FrameRequest request;
  request.mode = CompositingMode::MimpConical;
  request.threads = 1;
  expectMatch(shared, request, "contour_past_conical_cut_in_zero_blocks");
  fast::FastOptions noSkip;
  noSkip.emptySpaceSkipping = false;
  expectBitwiseEqual(fast::makeRenderer(shared)->render(request).image,
                     fast::makeRenderer(shared, noSkip)->render(request).image,
                     "contour past a conical cut, skipping on vs off");
}

TEST(FastDifferential, SkippingAndThreadCountChangeNoPixel) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed + 17);
  for (int i = 0; i < 6; ++i) {
    const auto scene = randomScene(rng, View(i % 3));
    FrameRequest request;
    request.mode = CompositingMode(i % 6);
    request.threads = 1;
    fast::FastOptions noSkip;
    noSkip.emptySpaceSkipping = false;
    const RenderResult skipped = fast::makeRenderer(scene)->render(request);
    const RenderResult full = fast::makeRenderer(scene, noSkip)->render(request);
    expectBitwiseEqual(skipped.image, full.image, "skipping on vs off, case " + std::to_string(i));
    EXPECT_EQ(full.stats.samplesSkipped, 0u);
    request.threads = 2;
    const RenderResult two = fast::makeRenderer(scene)->render(request);
    expectBitwiseEqual(skipped.image, two.image, "1 vs 2 threads, case " + std::to_string(i));
  }
}

// The benchmarks measure the kernel's cost as the extra time of frames that run every kernel call
// twice (FastOptions::kernelPasses): a repeated call must leave every output as the first left it,
// which fails if the kernel ever reads what it writes (an accumulating output, say). Out-of-range
// pass counts are refused.
TEST(FastDifferential, RepeatedKernelPassesChangeNoPixel) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed + 53);
  for (int i = 0; i < 6; ++i) {
    const auto scene = randomScene(rng, View(i % 3), /*withProxy=*/i % 3 == 2);
    FrameRequest request;
    request.mode = CompositingMode(i);
    request.threads = 1;
    request.auxiliaryOutputs = true;  // the footprint pass's planes, and VPImC's
    fast::FastOptions twice;
    twice.kernelPasses = 2;
    const RenderResult once = fast::makeRenderer(scene)->render(request);
    const RenderResult repeated = fast::makeRenderer(scene, twice)->render(request);
    const std::string what = "case " + std::to_string(i) + ", " +
                             compositingModeName(*request.mode) + ", seed " + std::to_string(seed);
    expectBitwiseEqual(once.image, repeated.image, "one kernel pass vs two, " + what);
    ASSERT_EQ(once.aovs.size(), repeated.aovs.size()) << what;
    for (std::size_t a = 0; a < once.aovs.size(); ++a) {
      EXPECT_EQ(once.aovs[a].name, repeated.aovs[a].name) << what;
      ASSERT_EQ(once.aovs[a].values.size(), repeated.aovs[a].values.size()) << what;
      // Bit for bit: depth planes hold infinities, and NaN where nothing was met.
      EXPECT_EQ(std::memcmp(once.aovs[a].values.data(), repeated.aovs[a].values.data(),
                            once.aovs[a].values.size() * sizeof(float)),
                0)
          << once.aovs[a].name << ", " << what;
    }
    EXPECT_EQ(once.stats.samples, repeated.stats.samples) << what;
    EXPECT_EQ(once.stats.raysTerminatedEarly, repeated.stats.raysTerminatedEarly) << what;
  }
  const auto scene = randomScene(rng, View(0));
  for (int passes : {0, -1, 5}) {
    fast::FastOptions bad;
    bad.kernelPasses = passes;
    EXPECT_THROW(fast::makeRenderer(scene, bad), RenderError) << passes;
  }
}

// The render pass walks a ray only over the lattice range of the live region (the macrocells
// whose samples may add to a pixel) and not at all where the region's mask rules it out
// (fast/live_region.hpp). Scenes without proxies (which switch the clip off), in every mode,
// from outside, in perspective and from inside the volume:
// the same pixels as without the clip and as without skipping (which walks and classifies every
// lattice point), and the same samples classified as without the clip. Fails when the region's
// box or mask is shrunk by a few voxels, or when MImP conical clips the head of a ray with a cut.
TEST(FastDifferential, LiveRegionClipChangesNoPixel) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed + 29);
  int clippedSomewhere = 0;
  // Every scene in one of the six modes, and every scene again in MImP conical, whose cuts hand
  // a countersink normal across the stretch the clip would leave out.
  for (int i = 0; i < 36; ++i) {
    if (i == 18) rng.seed(seed + 29);
    std::shared_ptr<const Scene> scene = randomScene(rng, View(i % 3), /*withProxy=*/false);
    if (i % 6 == 0) {
      // A plain-DVR rest without a field adds nothing anywhere (live_region.cpp, mayAdd), so the
      // cells it owns alone are dead whatever else the seed drew: every seed has cases where the
      // clip leaves points out.
      Scene fieldless = *scene;
      for (Object& o : fieldless.objects)
        if (o.isRest()) {
          o.appearance.field = -1;
          o.appearance.transferFunction = TransferFunction();
          o.appearance.style = LocalStyle::Dvr;
          o.sparseness.scheme = SparsenessScheme::Opacity;
        }
      validateScene(fieldless);
      scene = std::make_shared<const Scene>(std::move(fieldless));
    }
    FrameRequest request;
    request.mode = i < 18 ? CompositingMode(i % 6) : CompositingMode::MimpConical;
    request.threads = 1;
    fast::FastOptions noClip, noSkip;
    noClip.liveRegionClip = false;
    noSkip.emptySpaceSkipping = false;
    const RenderResult clipped = fast::makeRenderer(scene)->render(request);
    const RenderResult walked = fast::makeRenderer(scene, noClip)->render(request);
    const RenderResult full = fast::makeRenderer(scene, noSkip)->render(request);
    const std::string what = "case " + std::to_string(i) + ", " +
                             compositingModeName(*request.mode) + ", seed " + std::to_string(seed);
    expectBitwiseEqual(clipped.image, walked.image, "live-region clip on vs off, " + what);
    expectBitwiseEqual(clipped.image, full.image, "live-region clip vs no skipping, " + what);
    EXPECT_EQ(clipped.stats.samples, walked.stats.samples) << what;
    EXPECT_EQ(clipped.stats.raysTerminatedEarly, walked.stats.raysTerminatedEarly) << what;
    // The clip counts the lattice points it leaves out as skipped, no-owner ones included.
    EXPECT_GE(clipped.stats.samplesSkipped, walked.stats.samplesSkipped) << what;
    if (clipped.stats.samplesSkipped > walked.stats.samplesSkipped) ++clippedSomewhere;
  }
  EXPECT_GT(clippedSomewhere, 0) << "no case left out a no-owner point: the clip never ran";
}

// randomScene with two importance levels above the rest's or three: the tumour at 9, the organ
// at 9 or 1 (two levels: both, or the tumour alone, above the rest) or at 4 (three levels),
// every other object at 1.
std::shared_ptr<const Scene> randomLevelledScene(std::mt19937& rng, View view, bool withProxy) {
  Scene scene = *randomScene(rng, view, withProxy);
  const float levels = std::uniform_real_distribution<float>(0.0f, 1.0f)(rng);
  for (Object& o : scene.objects)
    o.importance = o.name == "tumour"  ? 9.0
                   : o.name == "organ" ? (levels < 0.33f   ? 9.0
                                          : levels < 0.67f ? 1.0
                                                           : 4.0)
                                       : 1.0;
  validateScene(scene);
  return std::make_shared<const Scene>(std::move(scene));
}

// The frame with the default options and with `other`: the same pixels bit for bit, the same
// samples classified, the same rays terminated early.
void expectSameFrame(const std::shared_ptr<const Scene>& scene, const FrameRequest& request,
                     const fast::FastOptions& other, const std::string& what) {
  const RenderResult byDefault = fast::makeRenderer(scene)->render(request);
  const RenderResult changed = fast::makeRenderer(scene, other)->render(request);
  expectBitwiseEqual(byDefault.image, changed.image, what);
  EXPECT_EQ(byDefault.stats.samples, changed.stats.samples) << what;
  EXPECT_EQ(byDefault.stats.raysTerminatedEarly, changed.stats.raysTerminatedEarly) << what;
}

// Per case of 36 random levelled scenes (the three views in turn, a proxy in every fourth where
// `proxies`), `setUp` adjusts the scene and the request, and the frame with the default options
// must be the one with `other` (expectSameFrame).
void expectSameFramesOnLevelledScenes(
    std::uint32_t seedOffset, bool proxies, const fast::FastOptions& other,
    const std::string& label,
    const std::function<void(int, std::mt19937&, Scene&, FrameRequest&)>& setUp) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed + seedOffset);
  for (int i = 0; i < 36; ++i) {
    Scene scene = *randomLevelledScene(rng, View(i % 3), /*withProxy=*/proxies && i % 4 == 3);
    FrameRequest request;
    setUp(i, rng, scene, request);
    validateScene(scene);
    expectSameFrame(std::make_shared<const Scene>(std::move(scene)), request, other,
                    label + ", case " + std::to_string(i) + ", " +
                        compositingModeName(*request.mode) + ", seed " + std::to_string(seed));
  }
}

// MImP walks the stretch of a ray where every sample of the bottom importance level is cut over
// the grid where that level owns nothing (FastOptions::cutZoneWalk, docs/fast.md, "Cut zones"):
// the same pixels bit for bit as the full walk, the same samples classified, the same rays
// terminated early. Two or three levels; random styles (MIP, x-ray and contour segments, which a
// cut ends), shading, transfer functions; from outside, in perspective and from inside. Fails
// when the walk passes over a sample of a level above the bottom one, when the next sample does
// not get the right cut level for its countersink normal (with three levels, the level that cuts
// the stretch's last sample), or when the cut does not end a pending segment.
TEST(FastDifferential, CutZoneWalkChangesNoPixel) {
  fast::FastOptions fullWalk;
  fullWalk.cutZoneWalk = false;
  expectSameFramesOnLevelledScenes(37, /*proxies=*/false, fullWalk, "cut-zone walk on vs off",
                                   [](int i, std::mt19937&, Scene&, FrameRequest& request) {
                                     request.mode = i % 2 == 0 ? CompositingMode::MimpConical
                                                               : CompositingMode::MimpCylindrical;
                                     request.threads = 1;
                                   });
}

// Conical cuts read an upper level's last depths only through their greatest value (Eq. 1's
// e_max): the footprint pass searches for that value alone instead of walking every pixel's ray
// back from its far end (FastOptions::greatestLastDepthSearch, docs/fast.md, "The greatest last
// depth"). Against the per-pixel walks: the same pixels bit for bit, the same samples
// classified, the same rays terminated early, in AImC object space, VPImC and conical MImP; two
// or three levels; from outside, in perspective and from inside; a proxy in every fourth scene
// (where no ray is walked back). Fails when the search leaves out a ray whose last depth is the
// greatest, walks back from too near an index, stops its batches too early or takes the depth of
// another object's piece.
TEST(FastDifferential, GreatestLastDepthSearchChangesNoPixel) {
  fast::FastOptions everyPixel;
  everyPixel.greatestLastDepthSearch = false;
  expectSameFramesOnLevelledScenes(
      41, /*proxies=*/true, everyPixel, "greatest last depth search vs every pixel",
      [](int i, std::mt19937&, Scene&, FrameRequest& request) {
        const CompositingMode modes[] = {CompositingMode::AimcObject, CompositingMode::Vpimc,
                                         CompositingMode::MimpConical};
        request.mode = modes[i % 3];
        request.threads = 1 + i % 2;
      });
}

// AImC image space reads the footprints only through their dilation: the footprint pass walks
// the even pixels of even rows first and leaves out the others whose dilated coverage those
// settle (FastOptions::settleCoverage, docs/fast.md, "Settled coverage"). Against walking every
// pixel: the same pixels bit for bit, the same samples classified, the same rays terminated
// early; random scenes, two or three levels, three views, proxies in every fourth, dilation
// radii from 1 (too small to settle anything) to 9 and random smoothing.
TEST(FastDifferential, SettledCoverageChangesNoPixel) {
  fast::FastOptions unsettled;
  unsettled.settleCoverage = false;
  expectSameFramesOnLevelledScenes(
      43, /*proxies=*/true, unsettled, "settled coverage vs every pixel",
      [](int i, std::mt19937& rng, Scene& scene, FrameRequest& request) {
        const double dilations[] = {1.0, 1.5, 2.3, 4.0, 6.0, 9.0};
        scene.compositing.footprintDilationPixels = dilations[i % 6];
        scene.compositing.footprintSmoothingPixels =
            double(std::uniform_int_distribution<int>(0, 4)(rng));
        request.mode = CompositingMode::AimcImage;
        request.threads = 1 + i % 2;
      });
}

// The frame with sample skipping (the default) and with every sample classified
// (FastOptions::sampleSkipping = false): the same pixels bit for bit, the same rays terminated
// early, and never more samples classified with skipping.
std::pair<RenderResult, RenderResult> renderWithAndWithoutSampleSkipping(
    const std::shared_ptr<const Scene>& scene, const FrameRequest& request,
    const std::string& what) {
  fast::FastOptions classifyAll;
  classifyAll.sampleSkipping = false;
  RenderResult skipping = fast::makeRenderer(scene)->render(request);
  RenderResult classified = fast::makeRenderer(scene, classifyAll)->render(request);
  expectBitwiseEqual(skipping.image, classified.image, "sample skipping on vs off, " + what);
  EXPECT_EQ(skipping.stats.raysTerminatedEarly, classified.stats.raysTerminatedEarly) << what;
  EXPECT_LE(skipping.stats.samples, classified.stats.samples) << what;
  return {std::move(skipping), std::move(classified)};
}

// Inside a macrocell that may contribute, a plain-DVR sample whose trilinear cell interpolates
// only voxel values where the transfer functions are 0 is not classified (StepCache::sampleBits,
// liveSamples). Random scenes, proxies too, in every mode, from outside, in perspective and from
// inside: the same pixels as without the test, the same rays terminated early, never more samples
// classified, fewer somewhere, and the same lattice points classified or skipped. Fails when a
// cell's bit ignores one of its eight voxels, when the skipped stretch does not keep its place
// for the termination test, or when skipped points past the ray's end are counted. Every other
// case gives each object the DVR style and a ramp that is 0 below a random value, so that every
// seed has cells to skip (random transfer functions alone left some seeds without one).
TEST(FastDifferential, SampleSkippingChangesNoPixel) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed + 31);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  int fewerSomewhere = 0;
  for (int i = 0; i < 24; ++i) {
    std::shared_ptr<const Scene> scene = randomScene(rng, View(i % 3), /*withProxy=*/i % 4 == 3);
    if (i % 2 == 0) {
      Scene zeroBelow = *scene;
      for (Object& o : zeroBelow.objects) {
        if (o.appearance.field < 0) continue;
        o.appearance.style = LocalStyle::Dvr;
        const float from = 0.2f + 0.4f * unit(rng);
        o.appearance.transferFunction =
            test::rampTf(from, from + 0.3f, glm::vec3(unit(rng), unit(rng), unit(rng)), 0.6f);
      }
      validateScene(zeroBelow);
      scene = std::make_shared<const Scene>(std::move(zeroBelow));
    }
    FrameRequest request;
    request.mode = CompositingMode(i % 6);
    request.threads = 1;
    const std::string what = "case " + std::to_string(i) + ", " +
                             compositingModeName(*request.mode) + ", seed " + std::to_string(seed);
    const auto [skipped, classified] = renderWithAndWithoutSampleSkipping(scene, request, what);
    // Every lattice point up to where the ray ends is either classified or skipped. Only VPImC
    // can end a ray inside a run that adds nothing (opaque before the front depth, which the
    // run then passes): that run counts whole, where classified its points would count up to
    // the first one past the front depth.
    const std::uint64_t pointsSkipping = skipped.stats.samples + skipped.stats.samplesSkipped;
    const std::uint64_t pointsClassifying =
        classified.stats.samples + classified.stats.samplesSkipped;
    if (*request.mode == CompositingMode::Vpimc)
      EXPECT_GE(pointsSkipping, pointsClassifying) << what;
    else
      EXPECT_EQ(pointsSkipping, pointsClassifying) << what;
    if (skipped.stats.samples < classified.stats.samples) ++fewerSomewhere;
  }
  EXPECT_GT(fewerSomewhere, 0) << "no case skipped a sample: the test never ran";
}

// A sample of a non-DVR segment (a MIP, x-ray or contour style, or the style scheme's blend) that
// reads only +0 voxels, of a transfer function of opacity 0 at 0, is not classified
// (StepCache::zeroBlocks): it only joins its segment. Random scenes whose field is zeroed on one
// side of a plane, where a macrocell's neighbourhood just ends or just begins (the first voxel
// beyond it, 8c + 9 or 8c - 2, is the plane's first nonzero one), and in every other case below
// a random value too; every object in a non-DVR style or the style scheme, in every mode, from
// outside, in perspective and from inside: the same pixels as when every sample is classified,
// the same rays terminated early, fewer samples classified somewhere and never more. A third of
// the objects get a transfer function of opacity > 0 at 0, whose samples must still be
// classified. Fails when a zero sample does not count in its segment (x-ray's mean), when the
// transfer function at 0 is not checked, when the neighbourhood ends a voxel short on either
// side, or when a small nonzero voxel passes for zero.
TEST(FastDifferential, ZeroSamplesOfNonDvrSegmentsChangeNoPixel) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed + 47);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const LocalStyle styles[] = {LocalStyle::Mip, LocalStyle::Xray, LocalStyle::Contour};
  // Zero where the axis coordinate is <= 8 or <= 16 (the next voxel is 8c + 9 of cell 0 or 1),
  // or >= 7 or >= 15 (the voxel before is 8c - 2 of cell 1 or 2).
  const struct {
    bool zeroBelow;
    int bound;
  } planes[] = {{true, 8}, {true, 16}, {false, 7}, {false, 15}};
  int fewerSomewhere = 0;
  for (int i = 0; i < 32; ++i) {
    Scene scene = *randomScene(rng, View(i % 3), /*withProxy=*/i % 4 == 3);
    const auto plane = planes[i % 4];
    const int axis = int(unit(rng) * 2.99f);
    const float below = i % 2 ? 0.05f + 0.3f * unit(rng) : 0.0f;
    for (VolumeSeries& set : scene.volumes) {
      if (set.name != "field") continue;
      for (auto& step : set.steps) {
        auto zeroed = std::make_shared<Volume>(*step);
        const auto& n = zeroed->dims();
        for (int z = 0; z < n[2]; ++z)
          for (int y = 0; y < n[1]; ++y)
            for (int x = 0; x < n[0]; ++x) {
              const int q = std::array<int, 3>{x, y, z}[axis];
              const std::size_t v = zeroed->index(x, y, z);
              if ((plane.zeroBelow ? q <= plane.bound : q >= plane.bound) ||
                  zeroed->valueAt(v) < below)
                zeroed->setValueAt(v, 0.0f);
              else if (zeroed->valueAt(v) == 0.0f)
                zeroed->setValueAt(v, 0.01f);  // nonzero, small: the plane's side stays live
            }
        step = zeroed;
      }
    }
    for (Object& o : scene.objects) {
      if (o.appearance.field < 0) continue;
      const glm::vec3 colour(unit(rng), unit(rng), unit(rng));
      const float from = 0.005f + 0.3f * unit(rng);
      o.appearance.transferFunction = unit(rng) < 0.33f
                                          ? test::constantTf(colour, 0.05f + 0.3f * unit(rng))
                                          : test::rampTf(from, from + 0.3f, colour, 0.6f);
      if (unit(rng) < 0.6f) {
        o.appearance.style = styles[int(unit(rng) * 2.99f)];
      } else {
        o.appearance.style = LocalStyle::Dvr;
        o.sparseness.scheme = SparsenessScheme::Style;
      }
      o.sparseness.sparseStyle = styles[int(unit(rng) * 2.99f)];
      o.appearance.contour.gradientLow = 0.0f;
    }
    validateScene(scene);
    const auto shared = std::make_shared<const Scene>(std::move(scene));
    FrameRequest request;
    request.mode = CompositingMode(i % 6);
    request.threads = 1;
    const std::string what = "case " + std::to_string(i) + ", " +
                             compositingModeName(*request.mode) + ", seed " + std::to_string(seed);
    const auto [skipping, classified] = renderWithAndWithoutSampleSkipping(shared, request, what);
    EXPECT_GE(skipping.stats.samplesSkipped, classified.stats.samplesSkipped) << what;
    if (skipping.stats.samples < classified.stats.samples) ++fewerSomewhere;
  }
  EXPECT_GT(fewerSomewhere, 8) << "few cases skipped a zero sample: the test hardly ran";
}

// Early termination's counters, on scenes where the answer is known. A uniform slab of opacity
// 1/2 per sample stops every ray at its fourth sample, the rest of its lattice points unreached.
// Under VPImC a ray that is opaque in front of the focus goes on to the focus' front depth: here
// the last cell that may add lies before it (the focus is invisible), so the fast backend's walk,
// clipped to those cells, must still find where the reference stops.
TEST(FastDifferential, EarlyTerminationCountsMatchTheReference) {
  {
    const int n = 16;
    const auto whole = test::uniformSlabScene(n, 0.5f, 1.0);    // 1 - 2^-k < 1 for every ray
    const auto stopped = test::uniformSlabScene(n, 0.5f, 0.9);  // first reaches 0.9 at k = 4
    const std::uint64_t rays = std::uint64_t(n) * n;
    const RenderResult all = reference::makeRenderer(whole)->render({});
    ASSERT_EQ(all.stats.raysTerminatedEarly, 0u);
    ASSERT_EQ(all.stats.samples % rays, 0u);
    const std::uint64_t perRay = all.stats.samples / rays;
    ASSERT_GT(perRay, 4u);
    for (const RenderResult& r :
         {reference::makeRenderer(stopped)->render({}), fast::makeRenderer(stopped)->render({})}) {
      EXPECT_EQ(r.stats.raysTerminatedEarly, rays) << r.stats.backend;
      EXPECT_EQ(r.stats.samples, rays * 4) << r.stats.backend;
      EXPECT_EQ(r.stats.samplesAfterTermination, rays * (perRay - 4)) << r.stats.backend;
    }
    EXPECT_EQ(fast::makeRenderer(whole)->render({}).stats.samplesAfterTermination, 0u);
  }
  {
    // Along z: the focus' front part (z 2..4, opaque), empty space, then an invisible object of
    // lower importance filling whole macrocells (z 16..23), whose front depth VPImC waits for.
    const int n = 24;
    Volume field = makeSlabPhantom(n, n, n, 2, 4);
    Volume labels(field.grid(), VoxelType::UInt8);
    for (int z = 0; z < n; ++z)
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x)
          labels.setValueAt(labels.index(x, y, z), z >= 2 && z <= 4 ? 1.0f : z >= 16 ? 2.0f : 0.0f);
    SceneBuilder b;
    const int f = b.addField("field", std::move(field));
    const int l = b.addLabels("labels", std::move(labels));
    b.addLabelObject("front", 10.0, l, {1}, f, test::constantTf(glm::vec3(1.0f, 0.5f, 0.2f), 0.9f));
    b.addLabelObject("behind", 5.0, l, {2}, f, test::constantTf(glm::vec3(1.0f), 0.0f));
    b.orthographicAlongZ();
    const auto scene = b.build();
    FrameRequest request;
    request.mode = CompositingMode::Vpimc;
    const RenderResult ref = reference::makeRenderer(scene)->render(request);
    EXPECT_EQ(ref.stats.raysTerminatedEarly, std::uint64_t(n) * n);
    EXPECT_GT(ref.stats.samplesAfterTermination, 0u);
    fast::FastOptions unclipped;
    unclipped.liveRegionClip = false;
    for (const RenderResult& r : {fast::makeRenderer(scene)->render(request),
                                  fast::makeRenderer(scene, unclipped)->render(request)}) {
      EXPECT_EQ(r.stats.raysTerminatedEarly, ref.stats.raysTerminatedEarly);
      EXPECT_EQ(r.stats.samplesAfterTermination, ref.stats.samplesAfterTermination);
      expectBitwiseEqual(r.image, fast::makeRenderer(scene)->render(request).image, "clip");
    }
    expectMatch(scene, request, "termination_past_the_live_region");
  }
}

TEST(FastDifferential, SkippingSkipsEmptySpace) {
  // A small tumour in an invisible volume: most lattice points lie in macrocells where no
  // transfer function has opacity, and skipping them must change no pixel.
  const SpheresPhantom p = makeSpheresPhantom(48);
  SceneBuilder b;
  const int field = b.addField("field", p.field);
  const int labels = b.addLabels("labels", p.labels);
  b.addLabelObject("tumour", 10.0, labels, {3}, field,
                   test::rampTf(0.7f, 1.0f, glm::vec3(1.0f, 0.85f, 0.1f), 0.9f));
  b.setRest(field, test::constantTf(glm::vec3(1.0f), 0.0f));
  Scene scene = *b.build();
  setView(scene, View::Perspective, 32);
  const auto shared = std::make_shared<const Scene>(scene);
  const RenderResult r = fast::makeRenderer(shared)->render({});
  EXPECT_GT(r.stats.samplesSkipped, 3 * r.stats.samples);
  EXPECT_GT(r.stats.samples, 0u);
  fast::FastOptions noSkip;
  noSkip.emptySpaceSkipping = false;
  const RenderResult full = fast::makeRenderer(shared, noSkip)->render({});
  EXPECT_EQ(full.stats.samplesSkipped, 0u);
  expectBitwiseEqual(r.image, full.image, "skip");
  FrameRequest request;
  expectMatch(shared, request, "skipping_tumour_only");
}

TEST(FastDifferential, EveryHighwayTargetMatchesScalar) {
  std::mt19937 rng(testSeed() + 5);
  const auto scene = randomScene(rng, View::Perspective);
  FrameRequest request;
  request.mode = CompositingMode::AimcObject;
  hwy::SetSupportedTargetsForTest(HWY_EMU128);
  const Image scalar = fast::makeRenderer(scene)->render(request).image;
  int tested = 0;
  for (std::int64_t target :
       {std::int64_t(HWY_SSE4), std::int64_t(HWY_AVX2), std::int64_t(HWY_AVX3)}) {
    hwy::SetSupportedTargetsForTest(0);
    if (!(hwy::SupportedTargets() & target)) continue;
    hwy::SetSupportedTargetsForTest(target | HWY_EMU128);
    const Image simd = fast::makeRenderer(scene)->render(request).image;
    const ImageDifference d = compareImages(scalar, simd, kMaxError);
    if (std::getenv("IDVR_DIFF_VERBOSE"))
      std::printf("%s vs EMU128: %s\n", hwy::TargetName(target), describe(d).c_str());
    EXPECT_LE(d.fractionAbove, kMaxFractionAbove) << hwy::TargetName(target) << " " << describe(d);
    EXPECT_LE(d.rmse, kMaxRmse) << hwy::TargetName(target);
    EXPECT_LE(d.maxAbsError, kMaxErrorAnyPixel) << hwy::TargetName(target) << " " << describe(d);
    ++tested;
  }
  hwy::SetSupportedTargetsForTest(0);
  EXPECT_GE(tested, 1);
}

}  // namespace
}  // namespace idvr

namespace idvr {
namespace {

// A label object that moves between two time steps, rendered by one renderer at times 0, 1, 0:
// the footprint pass's Embree hulls (RegionHulls, built per step) must be the step's. With the
// first step's hulls kept, MImP's footprint and AImC's levels followed the old position at time 1
// (7.6% and 42% of the pixels wrong, up to 179/255).
TEST(FastDifferential, RegionHullsFollowTheTimeStep) {
  const int n = 24;
  Grid grid;
  grid.dims = {n, n, n};
  Volume field(grid, VoxelType::Float32);
  std::vector<Volume> labels(2, Volume(grid, VoxelType::UInt8));
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        field.setValueAt(field.index(i, j, k), 0.5f + 0.4f * float(std::sin(0.3 * (i + j + k))));
        for (int s = 0; s < 2; ++s) {
          const double d = std::hypot(i - (s == 0 ? 6.0 : 17.0), j - 12.0, k - 12.0);
          labels[s].setValueAt(labels[s].index(i, j, k), d <= 4.0 ? 1.0f : 0.0f);
        }
      }
  SceneBuilder b;
  const int f = b.addField("field", field);
  const int l = b.addLabels("labels", labels[0]);
  b.addLabelObject("focus", 10.0, l, {1}, f, test::constantTf({1.0f, 0.8f, 0.1f}, 0.6f));
  b.setRest(f, test::constantTf({0.3f, 0.5f, 0.9f}, 0.15f));
  b.orbit(20, 15);
  Scene scene = *b.build();
  scene.volumes[l].steps.push_back(std::make_shared<const Volume>(labels[1]));
  scene.volumes[f].steps.push_back(scene.volumes[f].steps[0]);
  scene.times = {0.0, 1.0};
  scene.render.width = scene.render.height = 48;
  validateScene(scene);
  Backends backends(std::make_shared<const Scene>(scene));
  for (double time : {0.0, 1.0, 0.0})
    for (CompositingMode mode :
         {CompositingMode::MimpCylindrical, CompositingMode::MimpConical,
          CompositingMode::AimcImage, CompositingMode::AimcObject, CompositingMode::Vpimc}) {
      FrameRequest request;
      request.mode = mode;
      request.time = time;
      request.auxiliaryOutputs = true;
      expectMatch(backends, request,
                  std::string("moving_label_t") + std::to_string(int(time)) + "_" +
                      compositingModeName(mode));
    }
}

// The swirl phantom's first `steps` steps (times 0, 1, ...): a probe (a proxy box over moisture
// whose keyframes move it from time 0 to `lastKey`), a core (a moisture range) and the rest
// (pressure), seen in perspective. Objects in that order.
Scene swirlProbeScene(int steps, double lastKey) {
  const SwirlPhantom swirl = makeSwirlPhantom(24, steps);
  SceneBuilder b;
  const int pressure = b.addField("pressure", swirl.pressure[0]);
  const int moisture = b.addField("moisture", swirl.moisture[0]);
  const glm::dvec3 c(11.5);
  b.addProxyObject("probe", 8.0, tessellateBox(c - glm::dvec3(3.0), c + glm::dvec3(3.0)), moisture,
                   test::rampTf(0.3f, 0.9f, glm::vec3(0.2f, 0.5f, 1.0f), 0.6f));
  b.addRangeObject("core", 4.0, moisture, 0.6f, 1.0f, contextTf(0.3f));
  b.setRest(pressure, test::rampTf(0.2f, 0.8f, glm::vec3(0.9f, 0.7f, 0.5f), 0.08f));
  Scene scene = *b.build();
  for (int s = 1; s < steps; ++s) {
    scene.volumes[pressure].steps.push_back(std::make_shared<const Volume>(swirl.pressure[s]));
    scene.volumes[moisture].steps.push_back(std::make_shared<const Volume>(swirl.moisture[s]));
    scene.times.push_back(double(s));
  }
  auto& proxy = std::get<ProxyRegion>(scene.objects[0].region);
  proxy.keyframes = {
      {0.0, glm::dvec3(-5.0, 0.0, 0.0), glm::dvec3(0.0), glm::dvec3(1.0)},
      {lastKey, glm::dvec3(5.0, 2.0, 0.0), glm::dvec3(0.0, 0.0, 40.0), glm::dvec3(1.2)}};
  setView(scene, View::Perspective, 40);
  return scene;
}

// One frame of two long-lived renderers (the reference's, the fast one's), which must agree;
// the fast result, for the caller's checks of its statistics.
RenderResult expectSameFrame(Renderer& reference, Renderer& fast, double time, CompositingMode mode,
                             const std::string& prefix) {
  FrameRequest request;
  request.time = time;
  request.mode = mode;
  const RenderResult ref = reference.render(request);
  RenderResult result = fast.render(request);
  EXPECT_EQ(ref.stats.cachedSteps, 0u) << "the reference keeps nothing";
  const ImageDifference d = compareImages(ref.image, result.image, kMaxError);
  const std::string name = prefix + std::to_string(time) + "_" + compositingModeName(mode);
  const bool ok = withinTolerance(d);
  EXPECT_TRUE(ok) << name << ": " << describe(d);
  if (!ok) writeComparisonImages(name, ref.image, result.image);
  return result;
}

// Time series and a keyframed proxy: the step and the proxy's transform follow the frame's time,
// and the fast renderer's per-step caches and Embree scene must follow them too (one renderer
// renders every time, in an order that returns to an earlier time).
TEST(FastDifferential, TimeStepsAndMovingProxy) {
  Scene scene = swirlProbeScene(3, 2.0);
  scene.objects[0].sparseness.scheme = SparsenessScheme::Opacity;
  scene.objects[2].sparseness.scheme = SparsenessScheme::Thinning;
  validateScene(scene);
  const auto shared = std::make_shared<const Scene>(scene);
  const auto fastRenderer = fast::makeRenderer(shared);
  const auto referenceRenderer = reference::makeRenderer(shared);
  for (double time : {0.0, 1.5, 2.0, 0.5})
    for (CompositingMode mode : {CompositingMode::Dvr, CompositingMode::AimcObject})
      expectSameFrame(*referenceRenderer, *fastRenderer, time, mode, "time_");
  // The frames differ over time (the proxy moved, the step changed), or the test shows nothing.
  FrameRequest early, late;
  late.time = 2.0;
  const ImageDifference change =
      compareImages(fastRenderer->render(early).image, fastRenderer->render(late).image);
  EXPECT_GT(change.maxAbsError, 0.05);
}

// A time sequence through more steps than the fast renderer keeps: it holds the per-step data
// (owners, sample bits, thinning orders, region hulls) of the last two frames' steps and step 0
// only, builds a dropped step's again when a frame returns to it, and renders every frame as the
// reference does. Keeping every step (as before December 18) holds 4 steps after the fourth
// frame here.
TEST(FastDifferential, TimeSequenceKeepsAFewStepsCaches) {
  Scene scene = swirlProbeScene(5, 4.0);
  scene.objects[2].sparseness.scheme = SparsenessScheme::Thinning;  // the rest
  validateScene(scene);
  const auto shared = std::make_shared<const Scene>(scene);
  const auto fastRenderer = fast::makeRenderer(shared);
  const auto referenceRenderer = reference::makeRenderer(shared);
  std::uint64_t mostHeld = 0;
  for (double time : {1.0, 2.0, 3.0, 4.0, 1.0, 0.0, 4.0})
    for (CompositingMode mode : {CompositingMode::AimcObject, CompositingMode::Dvr}) {
      const RenderResult fast =
          expectSameFrame(*referenceRenderer, *fastRenderer, time, mode, "sequence_");
      EXPECT_GE(fast.stats.cachedSteps, 1u) << "the frame's own step is kept";
      EXPECT_LE(fast.stats.cachedSteps, 3u) << "time " << time;
      mostHeld = std::max(mostHeld, fast.stats.cachedSteps);
    }
  EXPECT_GE(mostHeld, 2u) << "a step before the current one is kept";
}

// Renders every time of the scene (AImC object space and VPImC) with one renderer per backend,
// every frame the reference's; the most time steps the fast renderer held after a frame.
std::uint64_t mostStepsHeldOverTime(Scene scene, const std::string& prefix) {
  validateScene(scene);
  const auto shared = std::make_shared<const Scene>(scene);
  const auto fastRenderer = fast::makeRenderer(shared);
  const auto referenceRenderer = reference::makeRenderer(shared);
  std::uint64_t most = 0;
  for (double time : scene.times)
    for (CompositingMode mode : {CompositingMode::AimcObject, CompositingMode::Vpimc})
      most = std::max(
          most,
          expectSameFrame(*referenceRenderer, *fastRenderer, time, mode, prefix).stats.cachedSteps);
  return most;
}

// Static volumes under a moving proxy: the scene has six times, but the voxel owners (labels and
// value ranges read volumes of one step) and what derives from them are step 0's at every time,
// so the renderer keeps one step's data however many times it draws, and every frame is the
// reference's. Keyed by the frame's step (as before December 18) it holds three.
TEST(FastDifferential, StaticVolumesKeepOneStepsCachesUnderAMovingProxy) {
  Scene scene = swirlProbeScene(1, 5.0);
  scene.times = {0.0, 1.0, 2.0, 3.0, 4.0, 5.0};
  EXPECT_EQ(mostStepsHeldOverTime(scene, "static_"), 1u);
}

// Static volumes and the rest thinned: its thinning order reads the rest's field (one step) and
// the voxels the rest owns, which a proxy that does not move (one keyframe) leaves the same at
// every time, so the order is step 0's at every time, as is every other per-step table: one
// step held over six times (three when the order is keyed by the frame's step, as before
// December 18). With the proxy moving, the rest's voxels move with it, so each time builds its
// own order; every frame is the reference's either way.
TEST(FastDifferential, StaticThinnedScenesKeepOneStepsCaches) {
  for (const bool moving : {false, true}) {
    Scene scene = swirlProbeScene(1, 5.0);
    scene.times = {0.0, 1.0, 2.0, 3.0, 4.0, 5.0};
    scene.objects[2].sparseness.scheme = SparsenessScheme::Thinning;  // the rest
    if (!moving) std::get<ProxyRegion>(scene.objects[0].region).keyframes.resize(1);
    const std::uint64_t held =
        mostStepsHeldOverTime(scene, moving ? "thinned_moving_" : "thinned_");
    if (moving)
      EXPECT_GE(held, 2u) << "the moving proxy's times have orders of their own";
    else
      EXPECT_EQ(held, 1u);
  }
}

// Screen-door periods other than the default 4: a power of two takes the cell position by masks,
// any other period by division (fast/renderer.cpp, ScreenDoorTable); both against the reference.
TEST(FastDifferential, ScreenDoorPeriods) {
  for (int period : {1, 2, 3, 5, 8})
    for (CompositingMode mode : {CompositingMode::AimcImage, CompositingMode::Vpimc}) {
      SceneBuilder b = spheresBuilder();
      Scene scene = *b.build();
      for (Object& o : scene.objects) {
        if (o.name == "tumour") continue;
        o.sparseness.scheme = SparsenessScheme::ScreenDoor;
        o.sparseness.screenDoorPeriod = period;
      }
      setView(scene, View::Perspective, 48);
      FrameRequest request;
      request.mode = mode;
      request.auxiliaryOutputs = true;
      expectMatch(std::make_shared<const Scene>(scene), request,
                  std::string("screen_door_period") + std::to_string(period) + "_" +
                      compositingModeName(mode));
    }
}

// The users' case: the example scenes on their real volumes (../shared/data: CT, MRI with
// segmentations, a PNG stack, a detached NRRD; default.json: Debian's mricron Colin27 head and
// AAL atlas), every mode, three cameras (the scene's own, an orthographic one from outside, a
// perspective one inside the volume), small images. A scene whose volume files are not on this
// machine is skipped by name; any other error in loading it fails the test.
TEST(FastDifferential, ExampleScenesOnRealData) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dataDir())) GTEST_SKIP() << "no data folder " << dataDir();
  std::vector<fs::path> scenes;
  for (const auto& entry : fs::directory_iterator(fs::path(IDVR_SOURCE_DIR) / "examples"))
    if (entry.path().extension() == ".json") scenes.push_back(entry.path());
  std::sort(scenes.begin(), scenes.end());
  ASSERT_GE(scenes.size(), 5u);
  SceneLoadOptions options;
  options.dataDir = dataDir();
  const CompositingMode modes[] = {CompositingMode::Dvr,         CompositingMode::MimpCylindrical,
                                   CompositingMode::MimpConical, CompositingMode::AimcImage,
                                   CompositingMode::AimcObject,  CompositingMode::Vpimc};
  constexpr int kSize = 40;
  int compared = 0;
  for (const fs::path& path : scenes) {
    std::shared_ptr<const Scene> scene;
    try {
      scene = std::make_shared<const Scene>(loadScene(path, options));
    } catch (const InputError& e) {
      if (std::string(e.what()).find("no such file") == std::string::npos) throw;
      std::printf("skipping %s: %s\n", path.filename().c_str(), e.what());
      continue;
    }
    ++compared;
    Backends backends(scene);
    for (int camera = 0; camera < 3; ++camera) {
      FrameRequest request;
      request.width = kSize;
      request.height = kSize;
      if (camera > 0) {
        Scene placed = *scene;
        setView(placed, camera == 1 ? View::Orthographic : View::Inside, kSize);
        request.camera = placed.camera;
      }
      for (CompositingMode mode : modes) {
        request.mode = mode;
        request.auxiliaryOutputs = true;
        const std::string name = path.stem().string() + "_camera" + std::to_string(camera) + "_" +
                                 compositingModeName(mode);
        // From inside, a view may face only transparent tissue.
        expectMatch(backends, request, name, /*requireContent=*/camera != 2);
      }
    }
  }
  if (compared == 0) GTEST_SKIP() << "no example scene's volumes are on this machine";
}

// The footprint pass's two shortcuts where they leave out most rays: the example scenes on their
// real volumes, without AOVs (which read every footprint), 128², the scene's camera and an
// orthographic one. The greatest last depth search (GreatestLastDepthSearchChangesNoPixel) in
// AImC object space, VPImC and conical MImP, where it runs several batches (fails when the
// search stops after its first one); settled coverage (SettledCoverageChangesNoPixel) in AImC
// image space, where whole footprint interiors are left out.
TEST(FastDifferential, FootprintShortcutsOnRealData) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dataDir())) GTEST_SKIP() << "no data folder " << dataDir();
  SceneLoadOptions options;
  options.dataDir = dataDir();
  fast::FastOptions everyPixel;
  everyPixel.greatestLastDepthSearch = false;
  fast::FastOptions unsettled;
  unsettled.settleCoverage = false;
  int compared = 0;
  for (const char* name : {"ct-head", "engine", "brats", "abdomen-ct"}) {
    const fs::path path = fs::path(IDVR_SOURCE_DIR) / "examples" / (std::string(name) + ".json");
    std::shared_ptr<const Scene> scene;
    try {
      scene = std::make_shared<const Scene>(loadScene(path, options));
    } catch (const InputError& e) {
      if (std::string(e.what()).find("no such file") == std::string::npos) throw;
      std::printf("skipping %s: %s\n", name, e.what());
      continue;
    }
    ++compared;
    const auto byDefault = fast::makeRenderer(scene);
    const auto walking = fast::makeRenderer(scene, everyPixel);
    const auto walkingAll = fast::makeRenderer(scene, unsettled);
    for (int camera = 0; camera < 2; ++camera) {
      FrameRequest request;
      request.width = 128;
      request.height = 128;
      if (camera == 1) {
        Scene placed = *scene;
        setView(placed, View::Orthographic, 128);
        request.camera = placed.camera;
      }
      for (CompositingMode mode : {CompositingMode::AimcObject, CompositingMode::Vpimc,
                                   CompositingMode::MimpConical, CompositingMode::AimcImage}) {
        request.mode = mode;
        const bool settling = mode == CompositingMode::AimcImage;
        const std::string what =
            std::string(settling ? "settled coverage vs every pixel, "
                                 : "greatest last depth search vs every pixel, ") +
            name + ", camera " + std::to_string(camera) + ", " + compositingModeName(mode);
        const RenderResult shortcut = byDefault->render(request);
        const RenderResult walked = (settling ? walkingAll : walking)->render(request);
        expectBitwiseEqual(shortcut.image, walked.image, what);
        EXPECT_EQ(shortcut.stats.samples, walked.stats.samples) << what;
      }
    }
  }
  if (compared == 0) GTEST_SKIP() << "no example scene's volumes are on this machine";
}

// Shading fades in over gradient lengths 0 .. g_flat (docs/model.md 5): on 1000 + s·(z + 0.3 x),
// |g| ≈ 1.04 s ≈ g_flat / 2, seen in perspective with a directional light besides the headlight,
// every shaded sample takes about half its shading in both backends.
TEST(FastDifferential, ShadingFadesInBelowTheFlatGradient) {
  Grid grid;
  grid.dims = {12, 12, 16};
  grid.spacing = glm::dvec3(1.0, 1.5, 1.0);
  grid.indexToWorld[1][1] = 1.5;
  Volume field(grid, VoxelType::Float32);
  const double slope = 0.5 * 1e-4 * 1001.0;  // the largest value is about 1000 + 18 s
  for (int k = 0; k < 16; ++k)
    for (int j = 0; j < 12; ++j)
      for (int i = 0; i < 12; ++i)
        field.setValueAt(field.index(i, j, k), float(1000.0 + slope * (k + 0.3 * i)));
  SceneBuilder b;
  b.setRest(b.addField("f", field),
            TransferFunction({{1000.0f, glm::vec4(0.9f, 0.5f, 0.2f, 0.0f)},
                              {1000.4f, glm::vec4(0.9f, 0.5f, 0.2f, 0.3f)},
                              {1001.0f, glm::vec4(0.2f, 0.6f, 0.9f, 0.3f)}}));
  Scene scene = *b.build();
  Light light;
  light.headlight = false;
  light.direction = glm::dvec3(0.4, -0.3, -1.0);
  scene.lights.push_back(light);
  setView(scene, View::Perspective, 32);
  FrameRequest request;
  request.mode = CompositingMode::Dvr;
  expectMatch(std::make_shared<const Scene>(scene), request, "shading_fade");
}

// Thick steps through a nearly opaque material, with early termination at exactly 1: each
// sample's α is 1 - 2.8e-8 in double, which float rounds to 1. The reference's ray becomes
// exactly opaque only at its third sample (1 - A: 2.8e-8, 7.8e-16, then below half an ulp of 1);
// a fast backend that took its float 1 - α for the sample's transmittance instead of the
// kernel's τ would stop every ray at its first sample, two samples early (the differential
// fuzz target found this in single samples, tests/fuzz/regressions/differential; here the rays'
// samples come as runs of plain DVR, which the compositor takes in a loop of their own).
TEST(FastDifferential, NearlyOpaqueThickStepsStopWhereTheReferenceStops) {
  Scene scene = *test::uniformSlabScene(12, 0.99988f, 1.0);
  scene.render.sampleDistance = 1.93;  // at opacity unit distance 1
  FrameRequest request;
  request.mode = CompositingMode::Dvr;
  expectMatch(std::make_shared<const Scene>(scene), request, "nearly_opaque_thick_steps");
}

// ---- gaps that the December 17 mutation audit of fast/ found (docs/fast.md, "Tests") ----

// A grid turned in world space (an oblique acquisition): the kernel takes the gradient to
// world space by the inverse transpose of the grid's linear part, which every other test has
// diagonal, so a transposed matrix went unseen. Shading under a directional light and the
// contour style read the world gradient.
TEST(FastDifferential, ObliqueGridsShadeByTheWorldGradient) {
  const SpheresPhantom& p = spheres().phantom;
  const double c = std::cos(0.6), s = std::sin(0.6);
  glm::dmat4 turn(1.0);  // 0.6 rad about z
  turn[0][0] = c, turn[0][1] = s, turn[1][0] = -s, turn[1][1] = c;
  Volume field = p.field, labels = p.labels;
  field.grid().indexToWorld = turn * field.grid().indexToWorld;
  labels.grid().indexToWorld = field.grid().indexToWorld;
  SceneBuilder b;
  const int f = b.addField("field", std::move(field));
  const int l = b.addLabels("labels", std::move(labels));
  b.addLabelObject("tumour", 10.0, l, {3}, f,
                   test::rampTf(0.7f, 1.0f, glm::vec3(1.0f, 0.85f, 0.1f), 0.9f));
  b.addRangeObject("organ", 4.0, f, 0.5f, 0.7f, contextTf(0.25f));
  b.setRest(f, contextTf(0.12f));
  b.scene().render.sampleDistance = 0.5;
  Scene scene = *b.build();
  Light light;
  light.headlight = false;
  light.direction = glm::dvec3(0.3, -0.5, -1.0);
  scene.lights.push_back(light);
  scene.objects[1].appearance.style = LocalStyle::Contour;
  scene.objects[1].appearance.contour.gradientHigh = 0.1f;
  setView(scene, View::Perspective, 48);
  FrameRequest request;
  request.mode = CompositingMode::Dvr;
  expectMatch(std::make_shared<const Scene>(scene), request, "oblique_grid");
}

// VPImC's termination test at the front depth itself. Orthographic along z with Δt = 1/2,
// every depth is exact in float, so the focus' first sample lies exactly at the front depth; an
// opaque focus (alpha 1) makes that sample the one that stops the ray, in the reference and so in
// the fast backend. The images cannot tell (nothing is added past opacity 1): the counters must.
TEST(FastDifferential, VisibilityPreservingRayStopsAtTheFrontDepthItself) {
  SceneBuilder b;
  const int field = b.addField("field", makeSlabPhantom(8, 8, 40, 30, 34));
  b.addRangeObject("focus", 10.0, field, 0.9f, 1.1f,
                   test::constantTf(glm::vec3(1.0f, 0.8f, 0.2f), 1.0f));
  b.setRest(field, test::constantTf(glm::vec3(0.5f), 0.5f));
  b.orthographicAlongZ();
  b.scene().render.sampleDistance = 0.5;
  b.scene().render.opacityUnitDistance = 1.0;
  b.scene().render.earlyTermination = 0.9;
  const auto scene = b.build();
  FrameRequest request;
  request.mode = CompositingMode::Vpimc;
  const RenderResult ref = reference::makeRenderer(scene)->render(request);
  const RenderResult fast = fast::makeRenderer(scene)->render(request);
  ASSERT_EQ(ref.stats.raysTerminatedEarly, 64u);
  EXPECT_EQ(fast.stats.raysTerminatedEarly, ref.stats.raysTerminatedEarly);
  EXPECT_EQ(fast.stats.samples, ref.stats.samples);
  EXPECT_EQ(fast.stats.samplesAfterTermination, ref.stats.samplesAfterTermination);
}

// A conical cut that ends in skipped space (a macrocell where the rest's transfer function
// is 0 throughout) hands its countersink normal to nothing: the first sample past the cut, drawn
// or not, consumes it. Air in front (z <= 8), the rest's context from z = 9, a cube of focus deep
// inside; Δt = 1 with the samples at z = 8.25, 9.25, ..., so that the first sample of the
// macrocell after the air already shows the context. A steep countersink puts the cut into the
// air on a ring of pixels around the focus' footprint.
TEST(FastDifferential, ACutEndingInSkippedSpaceLeavesNoNormalForLaterSamples) {
  const int n = 32;
  Grid grid;
  grid.dims = {n, n, n};
  Volume field(grid, VoxelType::Float32);
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const bool cube = x >= 12 && x < 20 && y >= 12 && y < 20 && z >= 20 && z < 26;
        field.setValueAt(field.index(x, y, z), cube ? 1.0f : z >= 9 ? 0.5f : 0.0f);
      }
  SceneBuilder b;
  const int f = b.addField("field", std::move(field));
  b.addRangeObject("focus", 10.0, f, 0.9f, 1.1f,
                   test::constantTf(glm::vec3(1.0f, 0.8f, 0.2f), 0.8f));
  b.setRest(f, test::rampTf(0.05f, 0.5f, glm::vec3(0.6f, 0.7f, 0.9f), 0.6f));
  b.orthographicAlongZ();
  b.scene().camera.eye.z += 0.75;  // samples at z = k + 1/4
  b.scene().camera.target.z += 0.75;
  b.scene().render.sampleDistance = 1.0;
  b.scene().render.opacityUnitDistance = 1.0;
  b.scene().compositing.countersinkSlope = 3.0;
  FrameRequest request;
  request.mode = CompositingMode::MimpConical;
  request.auxiliaryOutputs = true;
  expectMatch(b.build(), request, "cut_ending_in_skipped_space");
}

// Eq. 3's weight is 1 on the focus' footprint, whatever the smoothed footprint there: with
// the defaults (dilation 6 >= smoothing 4 · √2) the smoothed footprint is 1 on the footprint
// anyway, so no test could see the rule. A dilation smaller than the smoothing radius leaves the
// smoothed footprint below 1 near the footprint's edge.
TEST(FastDifferential, VisibilityCorrectionIsWholeOnTheFootprintWhateverTheSmoothing) {
  for (View view : {View::Orthographic, View::Perspective}) {
    SceneBuilder b = spheresBuilder();
    Scene scene = *b.build();
    scene.compositing.footprintDilationPixels = 1.0;
    scene.compositing.footprintSmoothingPixels = 4.0;
    setView(scene, view, 48);
    FrameRequest request;
    request.mode = CompositingMode::Vpimc;
    request.auxiliaryOutputs = true;
    expectMatch(std::make_shared<const Scene>(scene), request,
                std::string("vpimc_small_dilation_") + viewName(view));
  }
}

// A MIP rest of `opacity` (at level 1: its floor) in front of the spheres' organ, invisible and
// screen-doored at `period`, in perspective at 48²: where the rest's segment ends at the organ,
// the ray may be opaque, and the reference stops it at the organ's next drawn sample.
Scene opaqueAfterSegmentScene(int period, const glm::vec3& colour, float opacity,
                              double earlyTermination) {
  SceneBuilder b = spheresBuilder();
  b.object(1).sparseness.scheme = SparsenessScheme::ScreenDoor;
  b.object(1).sparseness.screenDoorPeriod = period;
  b.object(1).appearance.transferFunction = test::constantTf(glm::vec3(1.0f), 0.0f);
  Scene scene = *b.build();
  Object& rest = scene.objects.back();
  rest.appearance.style = LocalStyle::Mip;
  rest.appearance.transferFunction = test::constantTf(colour, opacity);
  rest.sparseness.minimum = 1.0f;
  scene.render.earlyTermination = earlyTermination;
  validateScene(scene);
  setView(scene, View::Perspective, 48);
  return scene;
}

// The organ's samples add nothing (every macrocell skipped), so its drawn samples alone decide
// where the ray stops: with a rest of opacity 1 and power-of-two periods (the screen-door
// table's mask path), AImC image space, the termination counters must be the reference's.
TEST(FastDifferential, ARayMadeOpaqueByASegmentStopsAtTheNextDrawnSample) {
  for (int period : {2, 4}) {
    const auto shared = std::make_shared<const Scene>(
        opaqueAfterSegmentScene(period, glm::vec3(0.5f), 1.0f, Scene().render.earlyTermination));
    FrameRequest request;
    request.mode = CompositingMode::AimcImage;
    const RenderResult ref = reference::makeRenderer(shared)->render(request);
    const RenderResult fast = fast::makeRenderer(shared)->render(request);
    ASSERT_GT(ref.stats.raysTerminatedEarly, 0u);
    EXPECT_EQ(fast.stats.raysTerminatedEarly, ref.stats.raysTerminatedEarly) << period;
    EXPECT_EQ(fast.stats.samplesAfterTermination, ref.stats.samplesAfterTermination) << period;
  }
}

// With early termination at 0.5 and a rest of opacity 0.6 the image shows what lies behind only
// if the fast backend walks on. Before December 17 it did, where the organ's first piece held no
// drawn sample (up to 61/255 on 2.5-4.3% of the pixels; at the default threshold of 0.99, under
// 1%, within the other tests' tolerances).
TEST(FastDifferential, ARayMadeOpaqueByASegmentEndShowsNothingBehindIt) {
  for (int period : {3, 4}) {
    const Scene scene = opaqueAfterSegmentScene(period, glm::vec3(0.2f, 0.2f, 0.9f), 0.6f, 0.5);
    FrameRequest request;
    request.mode = CompositingMode::AimcImage;
    expectMatch(std::make_shared<const Scene>(scene), request,
                "opaque_after_segment_p" + std::to_string(period));
  }
}

// The live region keeps a style-scheme object's macrocells where its transfer function is
// 0: below level 1 its samples blend in the sparse style (contour, which reads the gradient, not
// the opacity). A field ramp along x; a focus filling macrocell (2, 2, 2) and a side object
// filling macrocell (0, 0, 0), both single-owner cells, the side object of opacity 0 in the
// style scheme with the contour as its sparse style; a rest without a field. Without the side
// object's cell the live region's box would be the focus' cell alone.
TEST(FastDifferential, StyleSchemeCellsOfZeroOpacityStayInTheLiveRegion) {
  const int n = 32;
  Grid grid;
  grid.dims = {n, n, n};
  Volume field(grid, VoxelType::Float32), labels(grid, VoxelType::UInt8);
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        field.setValueAt(field.index(x, y, z), float(x) / float(n - 1));
        const bool side = x < 8 && y < 8 && z < 8;
        const bool focus = x >= 16 && x < 24 && y >= 16 && y < 24 && z >= 16 && z < 24;
        labels.setValueAt(labels.index(x, y, z), side ? 1.0f : focus ? 2.0f : 0.0f);
      }
  SceneBuilder b;
  const int f = b.addField("field", std::move(field));
  const int l = b.addLabels("labels", std::move(labels));
  b.addLabelObject("focus", 10.0, l, {2}, f, test::constantTf(glm::vec3(1.0f, 0.8f, 0.2f), 0.5f));
  b.addLabelObject("side", 4.0, l, {1}, f, test::constantTf(glm::vec3(1.0f), 0.0f));
  b.object(1).sparseness.scheme = SparsenessScheme::Style;
  b.object(1).sparseness.sparseStyle = LocalStyle::Contour;
  b.object(1).appearance.contour.gradientHigh = 0.01f;
  b.object(1).appearance.contour.sharpness = 1.0f;
  b.setRest(-1, TransferFunction());
  Scene scene = *b.build();
  for (View view : {View::Orthographic, View::Perspective}) {
    setView(scene, view, 48);
    FrameRequest request;
    request.mode = CompositingMode::AimcImage;
    request.auxiliaryOutputs = true;
    expectMatch(std::make_shared<const Scene>(scene), request,
                std::string("style_scheme_cell_live_") + viewName(view));
  }
}

}  // namespace
}  // namespace idvr
