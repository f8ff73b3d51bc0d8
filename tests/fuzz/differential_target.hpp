// The differential fuzz target: the input bytes choose a small scene (grid, field and labels,
// objects with their regions, importances, transfer functions, styles and sparseness schemes,
// lights, sampling, compositing mode, camera, image size; a second field, up to four time steps
// with a moving proxy, more lights, labels other than 0..3, non-convex proxies), which both
// backends render. What must hold, as the differential suite demands it of its hand-made and
// seeded scenes (tests/differential, docs/fast.md "Tolerances and why"):
//
//   * every pixel of the fast image (brute-force proxy crossings, so that membership is decided
//     in the reference's double arithmetic) within 8/255 of the reference's (below an
//     early-termination threshold of 0.99 all but one, and VPImC's unbounded:
//     lowerThresholdSince23dc0be);
//   * the rays terminated early the same, up to one ray (a ray whose opacity reaches the
//     threshold within float rounding may stop a sample apart);
//   * every footprint and importance AOV the same bit for bit, VPImC's rendered opacities within
//     2/255;
//   * the fast image the same bit for bit with AOVs off, with two threads, and with empty-space
//     skipping off; image, AOVs and rays terminated early the same with every shortcut off;
//   * a second frame of the same fast renderer (another view, mode, size or step, when the input
//     asks for one) the same bit for bit, AOVs included, as a fresh renderer's, and within the
//     bounds above of the reference's;
//   * the fast backend with Embree proxies gives a finite image in [0, 1].
//
// A broken promise prints what differs to stderr and aborts: libFuzzer keeps the input, and
// tests/robustness replays tests/fuzz/corpus/differential/ and tests/fuzz/regressions/differential/
// through this body in every build.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "fuzz/fuzz_targets.hpp"
#include "idvr/camera.hpp"
#include "idvr/frame.hpp"
#include "idvr/image.hpp"
#include "idvr/mesh.hpp"
#include "idvr/render.hpp"
#include "idvr/scene.hpp"
#include "idvr/scene_io.hpp"
#include "idvr/volume.hpp"

#if defined(IDVR_FUZZ_HAVE_FAST)

namespace idvr::fuzz {

// The input as a stream of choices; past its end every byte is 0: the first option, and
// chance() true, extra() false. Each choice is a statement of its own, or one of the sequenced
// helpers below: the order in which a function's arguments are evaluated is unspecified (GCC goes
// from the last, Clang from the first), and the scene must not depend on the compiler.
class ByteChoices {
 public:
  ByteChoices(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  std::uint8_t byte() { return at_ < size_ ? data_[at_++] : 0; }
  int pick(int n) { return int(byte() % unsigned(n)); }           // 0 .. n-1, n <= 256
  bool chance(int percent) { return pick(100) < percent; }        // true past the end
  bool extra(int percent) { return pick(100) >= 100 - percent; }  // false past the end
  double unit() {                                                 // [0, 1]
    const int high = byte();
    return double(high << 8 | byte()) / 65535.0;
  }
  double range(double lo, double hi) { return lo + (hi - lo) * unit(); }
  std::uint32_t seed() {  // 16 bits
    const std::uint32_t high = byte();
    return high << 8 | byte();
  }
  // A vector of three ranges, z drawn first: the order of the constructor calls that GCC compiled
  // when the first inputs were found, kept so that they still make their scenes.
  glm::dvec3 vector(const glm::dvec3& lo, const glm::dvec3& hi) {
    const double z = range(lo.z, hi.z), y = range(lo.y, hi.y), x = range(lo.x, hi.x);
    return {x, y, z};
  }
  glm::dvec3 vector(double lo, double hi) { return vector(glm::dvec3(lo), glm::dvec3(hi)); }
  glm::vec3 colour() { return glm::vec3(vector(0.0, 1.0)); }  // float(unit()) per channel

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t at_ = 0;
};

namespace differential {

// Where a shape holds voxel index point p (index space).
struct Shape {
  int kind = 0;  // 0 box, 1 ball
  glm::dvec3 lo{0.0}, hi{0.0};
  bool holds(const glm::dvec3& p) const {
    if (kind == 0)
      return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
    const glm::dvec3 c = 0.5 * (lo + hi), r = glm::max(0.5 * (hi - lo), glm::dvec3(0.5));
    const glm::dvec3 q = (p - c) / r;
    return glm::dot(q, q) <= 1.0;
  }
};

inline Shape randomShape(ByteChoices& in, const std::array<int, 3>& dims) {
  Shape s;
  s.kind = in.pick(2);
  for (int a = 0; a < 3; ++a) {
    const double n = dims[a] - 1;
    double x0 = in.range(-0.5, n + 0.5), x1 = in.range(-0.5, n + 0.5);
    if (x1 < x0) std::swap(x0, x1);
    s.lo[a] = x0;
    s.hi[a] = x1;
  }
  return s;
}

// The field: noise, smooth blobs over a ramp, or plateaus (exact equalities, zero gradients).
inline Volume randomField(ByteChoices& in, const Grid& grid,
                          std::optional<VoxelType> sameType = std::nullopt) {
  const VoxelType types[] = {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16,
                             VoxelType::Float32};
  const VoxelType type = sameType ? *sameType : types[in.pick(4)];
  Volume v(grid, type);
  const double scale = type == VoxelType::UInt8     ? 255.0
                       : type == VoxelType::Float32 ? in.range(0.01, 1000.0)
                                                    : in.range(10.0, 4000.0);
  const double offset =
      type == VoxelType::Int16 || type == VoxelType::Float32 ? -in.range(0.0, 0.5) * scale : 0.0;
  const int kind = in.pick(3);
  // Noise from a seed the input gives: one choice per voxel would use up the input.
  std::uint32_t noise = in.seed();
  Shape plateaus[3];
  double plateauValue[4];
  for (int i = 0; i < 3; ++i) plateaus[i] = randomShape(in, grid.dims);
  for (double& p : plateauValue) p = in.unit();
  glm::dvec3 centre[2], ramp;
  double width[2], weight[2];
  for (int i = 0; i < 2; ++i) {
    for (int a = 0; a < 3; ++a) centre[i][a] = in.range(0.0, grid.dims[a] - 1);
    width[i] = in.range(0.7, 6.0);
    weight[i] = in.range(-0.6, 1.0);
  }
  for (int a = 0; a < 3; ++a) ramp[a] = in.range(-0.1, 0.1);
  for (int k = 0; k < grid.dims[2]; ++k)
    for (int j = 0; j < grid.dims[1]; ++j)
      for (int i = 0; i < grid.dims[0]; ++i) {
        const glm::dvec3 p(i, j, k);
        double u = 0.0;
        if (kind == 0) {
          noise = noise * 1664525u + 1013904223u;
          u = double(noise >> 24) / 255.0;
        } else if (kind == 1) {
          u = 0.3 + glm::dot(ramp, p);
          for (int b = 0; b < 2; ++b) {
            const glm::dvec3 d = (p - centre[b]) / width[b];
            u += weight[b] * std::exp(-glm::dot(d, d));
          }
        } else {
          u = plateauValue[3];
          for (int s = 2; s >= 0; --s)
            if (plateaus[s].holds(p)) u = plateauValue[s];
        }
        v.setValueAt(v.index(i, j, k), float(offset + scale * std::clamp(u, 0.0, 1.0)));
      }
  return v;
}

// Labels 0..3: the first of three shapes that holds the voxel, or noise.
inline Volume randomLabels(ByteChoices& in, const Grid& grid) {
  Volume v(grid, VoxelType::UInt8);
  const bool noise = in.chance(20);
  std::uint32_t state = in.seed();
  Shape shapes[3];
  for (Shape& s : shapes) s = randomShape(in, grid.dims);
  for (int k = 0; k < grid.dims[2]; ++k)
    for (int j = 0; j < grid.dims[1]; ++j)
      for (int i = 0; i < grid.dims[0]; ++i) {
        int label = 0;
        if (noise) {
          state = state * 1664525u + 1013904223u;
          label = int(state >> 30);
        } else {
          for (int s = 2; s >= 0; --s)
            if (shapes[s].holds(glm::dvec3(i, j, k))) label = s + 1;
        }
        v.setValueAt(v.index(i, j, k), float(label));
      }
  return v;
}

// 2 to 6 points over the field's values and a little beyond, at least 4% of the span apart (a
// steeper function would turn the kernel's float rounding of the value into more than the
// images' bound); or `count` points, closer together when there are more than 6.
inline TransferFunction randomTf(ByteChoices& in, float lo, float hi, int count = 0) {
  // A floor of 1e-3 of the values' magnitude keeps the points apart in float.
  const float span = std::max(hi - lo, 1e-3f * std::max({1.0f, std::abs(lo), std::abs(hi)}));
  std::vector<ControlPoint> points;
  if (count == 0) count = 2 + in.pick(5);
  const double widest = count > 6 ? 0.07 : 0.5;
  float v = lo - 0.1f * span + float(in.range(0.0, 0.3)) * span;
  for (int i = 0; i < count; ++i) {
    const float alpha = in.chance(30) ? 0.0f : float(in.unit());
    points.push_back({v, {float(in.unit()), float(in.unit()), float(in.unit()), alpha}});
    v += span * float(in.range(0.04, widest));
  }
  return TransferFunction(points);
}

inline LocalStyle randomStyle(ByteChoices& in, bool dvrAllowed) {
  const LocalStyle styles[] = {LocalStyle::Mip, LocalStyle::Xray, LocalStyle::Contour};
  if (dvrAllowed && in.chance(50)) return LocalStyle::Dvr;
  return styles[in.pick(3)];
}

inline void randomAppearance(ByteChoices& in, Object& o, int field, float lo, float hi,
                             double gradientScale) {
  o.appearance.field = field;
  o.appearance.transferFunction = randomTf(in, lo, hi);
  if (field < 0) o.appearance.transferFunction = TransferFunction();  // nothing to classify
  o.appearance.shading = in.chance(70);
  o.appearance.style = randomStyle(in, true);
  ContourSettings& c = o.appearance.contour;
  c.sharpness = float(in.range(1.0, 16.0));
  c.gradientHigh = float(gradientScale * in.range(0.02, 0.6));
  c.gradientLow = float(double(c.gradientHigh) * in.range(0.0, 0.9));
  Sparseness& s = o.sparseness;
  s.scheme = SparsenessScheme(in.pick(4));
  s.saturation = in.chance(50);
  s.sparseStyle = randomStyle(in, false);
  s.screenDoorPeriod = 1 + in.pick(6);
  s.minimum = in.chance(30) ? float(in.range(0.0, 0.6)) : 0.0f;
  s.thinningSurfaceFraction = in.range(0.05, 0.9);
}

// A value range over the span lo .. hi of a field's values.
inline ValueRange randomRange(ByteChoices& in, int field, float lo, float hi) {
  float a = lo + float(in.unit()) * (hi - lo), b = lo + float(in.unit()) * (hi - lo);
  if (b < a) std::swap(a, b);
  return ValueRange{field, a, b};
}

// Volume v on a grid m times as fine: the same world box, (n - 1)·m + 1 voxels per axis. A field
// is interpolated trilinearly (its new voxels lie on the old trilinear field), labels take the
// nearest old voxel; so the objects, proxies and camera of the scene stay where they were, and
// the walk gets several macrocells per axis and blocks of agreeing macrocells.
inline Volume refined(const Volume& v, int m, bool labels) {
  Grid grid = v.grid();
  for (int a = 0; a < 3; ++a) {
    grid.dims[a] = (v.dims()[a] - 1) * m + 1;
    grid.spacing[a] /= m;
    grid.indexToWorld[a] /= double(m);
  }
  Volume out(grid, v.type());
  for (int k = 0; k < grid.dims[2]; ++k)
    for (int j = 0; j < grid.dims[1]; ++j)
      for (int i = 0; i < grid.dims[0]; ++i) {
        const int ijk[3] = {i, j, k};
        int low[3], high[3];
        double w[3];
        for (int a = 0; a < 3; ++a) {
          low[a] = ijk[a] / m;
          high[a] = std::min(low[a] + 1, v.dims()[a] - 1);
          w[a] = double(ijk[a] % m) / m;
          if (labels && w[a] >= 0.5) low[a] = high[a];
        }
        double value = 0.0;
        if (labels) {
          value = v.value(low[0], low[1], low[2]);
        } else {
          for (int c = 0; c < 8; ++c) {
            const int x = c & 1 ? high[0] : low[0], y = c & 2 ? high[1] : low[1],
                      z = c & 4 ? high[2] : low[2];
            const double weight = (c & 1 ? w[0] : 1.0 - w[0]) * (c & 2 ? w[1] : 1.0 - w[1]) *
                                  (c & 4 ? w[2] : 1.0 - w[2]);
            value += weight * v.value(x, y, z);
          }
        }
        out.setValueAt(out.index(i, j, k), float(value));
      }
  return out;
}

// The slice `index` of axis `axis` of v: one voxel along that axis (its step is 0 in the kernel,
// and the grid's slab one voxel thin), where it was.
inline Volume slice(const Volume& v, int axis, int index) {
  Grid grid = v.grid();
  grid.dims[axis] = 1;
  grid.indexToWorld[3] += double(index) * grid.indexToWorld[axis];
  Volume out(grid, v.type());
  for (int k = 0; k < grid.dims[2]; ++k)
    for (int j = 0; j < grid.dims[1]; ++j)
      for (int i = 0; i < grid.dims[0]; ++i) {
        int from[3] = {i, j, k};
        from[axis] = index;
        out.setValueAt(out.index(i, j, k), v.value(from[0], from[1], from[2]));
      }
  return out;
}

// Choices added after the zero-block fix (251e1b9), off past the input's end like the ones
// before them: more objects than a chunk has kernel slots (and more levels of importance),
// value-range regions of several ranges and fields, a finer grid (several macrocells per axis,
// coarser blocks of the walk's pyramid), a grid one voxel thin along an axis, larger images, a
// background colour, proxies of two parts, transfer functions of one point or of more points
// than a vector has lanes (the kernel's table search, not its register-held function), the
// default sample distance and its power-of-two fractions, and an orthographic camera inside the
// grid.
inline void addedSince251e1b9(ByteChoices& in, Scene& scene, int labels, int field, float lo,
                              float hi, int field2, float lo2, float hi2, double gradientScale) {
  if (in.extra(25)) {
    const int more = 1 + in.pick(3);
    for (int i = 0; i < more; ++i) {
      Object o;
      o.name = "more" + std::to_string(i);
      const double importances[] = {1.0, 2.0, 3.0, 5.0, 10.0, 20.0};
      o.importance = importances[in.pick(6)];
      const bool second = field2 >= 0 && in.chance(40);
      const int f = second ? field2 : field;
      const float flo = second ? lo2 : lo, fhi = second ? hi2 : hi;
      if (in.chance(50)) {
        std::vector<int> chosen;
        for (int label = 1; label <= 3; ++label)
          if (in.chance(40)) chosen.push_back(label);
        if (chosen.empty()) chosen.push_back(1 + in.pick(3));
        o.region = LabelRegion{labels, chosen};
      } else {
        o.region = ValueRangeRegion{{randomRange(in, f, flo, fhi)}};
      }
      randomAppearance(in, o, f, flo, fhi, gradientScale);
      scene.objects.insert(scene.objects.end() - 1, std::move(o));  // the rest stays last
    }
  }
  for (Object& o : scene.objects)
    if (auto* region = std::get_if<ValueRangeRegion>(&o.region))
      for (int extraRanges = 0; extraRanges < 2 && in.extra(30); ++extraRanges) {
        const bool second = field2 >= 0 && in.chance(50);
        region->ranges.push_back(
            randomRange(in, second ? field2 : field, second ? lo2 : lo, second ? hi2 : hi));
      }
  if (in.extra(15)) {
    const int m = 2 + in.pick(2);
    for (VolumeSeries& series : scene.volumes)
      for (auto& step : series.steps)
        step = std::make_shared<const Volume>(refined(*step, m, series.role == VolumeRole::Labels));
    if (in.chance(50)) {  // the same samples per voxel as before, or per world unit
      scene.render.sampleDistance /= m;
      scene.render.opacityUnitDistance /= m;
    }
  }
  if (in.extra(10)) {
    const int axis = in.pick(3);
    const int index = in.pick(scene.volumes[0].steps[0]->dims()[axis]);
    for (VolumeSeries& series : scene.volumes)
      for (auto& step : series.steps)
        step = std::make_shared<const Volume>(slice(*step, axis, index));
  }
  if (in.extra(10)) {
    scene.render.width = 17 + in.pick(32);
    scene.render.height = 17 + in.pick(32);
  }
  if (in.extra(20)) scene.render.background = in.colour();
  // A proxy of two closed parts, apart or overlapping (where they overlap, the crossings' parity
  // says outside): a ray crosses it four times, as it would a mesh read from a file.
  const Grid& grid = scene.volumes[0].steps[0]->grid();
  const glm::dvec3 centre = gridCentre(grid);
  const double radius = gridBoundingRadius(grid);
  for (Object& o : scene.objects)
    if (auto* proxy = std::get_if<ProxyRegion>(&o.region); proxy && in.extra(30)) {
      const glm::dvec3 c = centre + radius * in.vector(-0.6, 0.6);
      const double r = radius * in.range(0.1, 0.5);
      proxy->mesh.append(in.chance(50) ? tessellateSphere(c, r, 0.05 * r)
                                       : tessellateBox(c - r, c + r * in.range(0.3, 1.5)));
    }
  for (Object& o : scene.objects)
    if (o.appearance.field >= 0 && !o.appearance.transferFunction.empty() && in.extra(15)) {
      const auto [flo, fhi] = scene.volumes[std::size_t(o.appearance.field)].steps[0]->valueRange();
      if (in.chance(20)) {
        const float alpha = float(in.unit());
        const glm::vec3 rgb = in.colour();
        o.appearance.transferFunction =
            TransferFunction({ControlPoint{flo + float(in.unit()) * (fhi - flo), {rgb, alpha}}});
      } else {
        o.appearance.transferFunction = randomTf(in, flo, fhi, 9 + in.pick(24));
      }
    }
  // The sample distance the scene format defaults to (half the smallest spacing) or another
  // power-of-two fraction of it, over the default opacity unit (the smallest spacing) or that
  // spacing given: Δt/Δu = 1, 1/2, 1/4 or 1/8 exactly, the kernel's square-root opacity
  // correction, which random distances never reach.
  if (in.extra(40)) {
    const glm::dvec3 spacing = scene.volumes[0].steps[0]->grid().spacing;
    const double smallest = std::min({spacing.x, spacing.y, spacing.z});
    const double fractions[] = {0.0, 1.0, 0.5, 0.25, 0.125};
    scene.render.sampleDistance = smallest * fractions[in.pick(5)];
    scene.render.opacityUnitDistance = in.chance(50) ? 0.0 : smallest;
  }
  if (in.extra(10)) {
    Camera cam;
    cam.projection = Projection::Orthographic;
    cam.eye = centre + radius * in.vector(-0.5, 0.5);
    cam.target = cam.eye + in.vector({-1.0, -1.0, 0.2}, {1.0, 1.0, 1.0});
    cam.up = glm::dvec3(0.0, 0.0, 1.0);
    cam.orthoHeight = radius * in.range(0.2, 2.0);
    scene.camera = cam;
  }
}

// A proxy's pose at `time`: moved by up to 0.3 of the grid's radius, turned up to 40 degrees
// about z and x, scaled by 0.7 to 1.3 (choices in this order).
inline ProxyKeyframe randomKeyframe(ByteChoices& in, double time, double radius) {
  ProxyKeyframe moved;
  moved.time = time;
  moved.translate = radius * in.vector(-0.3, 0.3);
  const double turnZ = in.range(-40.0, 40.0), turnX = in.range(-40.0, 40.0);
  moved.rotateDegrees = glm::dvec3(turnX, 0.0, turnZ);
  moved.scale = glm::dvec3(in.range(0.7, 1.3));
  return moved;
}

// Choices added after 6aacc2b (December 17), drawn after every earlier one and off past an
// input's end: a scene of two time steps gets one or two more (new field values, new labels
// where the labels vary, a proxy keyframe at the new time), so that a step's caches are looked
// up among more than two and the renderer steps through a middle one; the second frame, if
// any, may then ask for any time over the longer series.
inline void addedSince6aacc2b(ByteChoices& in, Scene& scene, std::optional<FrameRequest>& second) {
  if (scene.times.size() == 2 && in.extra(25)) {
    const int more = 1 + in.pick(2);
    for (int step = 0; step < more; ++step) {
      const double time = scene.times.back() + in.range(0.25, 2.0);
      scene.times.push_back(time);
      for (VolumeSeries& series : scene.volumes) {
        if (series.steps.size() < 2) continue;  // one step: the same volume at every time
        const Volume& first = *series.steps.front();
        series.steps.push_back(std::make_shared<const Volume>(
            series.role == VolumeRole::Field ? randomField(in, first.grid(), first.type())
                                             : randomLabels(in, first.grid())));
      }
      const Grid& grid = scene.volumes[0].steps[0]->grid();
      const double radius = gridBoundingRadius(grid);
      for (Object& o : scene.objects)
        if (auto* proxy = std::get_if<ProxyRegion>(&o.region); proxy && in.extra(60)) {
          if (proxy->keyframes.empty()) proxy->keyframes.push_back(ProxyKeyframe{});
          proxy->keyframes.push_back(randomKeyframe(in, time, radius));
        }
    }
    if (second && in.chance(50)) {
      const int when = in.pick(3);
      second->time = when == 0 ? scene.times[std::size_t(1 + in.pick(int(scene.times.size()) - 1))]
                     : when == 1 ? scene.times.back()
                                 : in.range(scene.times.front() - 0.5, scene.times.back() + 0.5);
    }
  }
}

// Choices added after 23dc0be (December 18), drawn after every earlier one and off past an
// input's end: the label volume's labels 0..3 become four other distinct labels, in an 8-bit,
// 16-bit (signed or not) or float volume, and every label region's labels with them, so that
// the label test (the reference's lround of the voxel; the fast backend's regionVoxels, each its
// own code) sees large, negative and, in floats, fractional values: up to 0.49 off the label, or
// exactly half-way to the next integer, which lround takes away from zero (mostly to a value
// that no object holds).
inline void relabelSince23dc0be(ByteChoices& in, Scene& scene) {
  int labels = -1;
  for (const Object& o : scene.objects)
    if (const auto* region = std::get_if<LabelRegion>(&o.region)) labels = region->volume;
  if (labels < 0 || !in.extra(20)) return;  // no object has labels to move
  const VoxelType types[4] = {VoxelType::UInt8, VoxelType::UInt16, VoxelType::Int16,
                              VoxelType::Float32};
  const VoxelType type = types[in.pick(4)];
  const double lo = type == VoxelType::Int16     ? -32768.0
                    : type == VoxelType::Float32 ? -100000.0
                                                 : 0.0;
  const double hi = type == VoxelType::UInt8    ? 255.0
                    : type == VoxelType::UInt16 ? 65535.0
                    : type == VoxelType::Int16  ? 32767.0
                                                : 100000.0;
  int relabel[4];
  for (int l = 0; l < 4; ++l) {
    relabel[l] = int(std::floor(in.range(lo, hi)));
    while (std::find(relabel, relabel + l, relabel[l]) != relabel + l)
      relabel[l] = relabel[l] < int(hi) ? relabel[l] + 1 : int(lo);
  }
  const int offsets = type == VoxelType::Float32 ? in.pick(3) : 0;  // none, within 0.49, halves
  std::uint32_t state = in.seed();
  for (std::shared_ptr<const Volume>& step : scene.volumes[std::size_t(labels)].steps) {
    Volume moved(step->grid(), type);
    for (std::size_t v = 0; v < moved.grid().voxelCount(); ++v) {
      double value = relabel[std::clamp(int(std::lround(step->valueAt(v))), 0, 3)];
      state = state * 1664525u + 1013904223u;
      const double u = double(state >> 8) / double(1u << 24);  // [0, 1)
      if (offsets == 1) value += 0.98 * u - 0.49;
      if (offsets == 2 && u < 0.3) value += u < 0.15 ? 0.5 : -0.5;
      moved.setValueAt(v, float(value));
    }
    step = std::make_shared<const Volume>(std::move(moved));
  }
  for (Object& o : scene.objects)
    if (auto* region = std::get_if<LabelRegion>(&o.region); region && region->volume == labels)
      for (int& label : region->labels) label = relabel[std::clamp(label, 0, 3)];
}

// Also since 23dc0be: an early-termination threshold from 0.3 to 0.99. A ray whose opacity
// reaches such a threshold within float rounding may stop a sample apart in the two backends and
// move its pixel by far more than the images' bound, so fuzzDifferential then lets one pixel
// exceed it, and under VPImC (whose Eq. 3 spreads that ray's occluding opacity over its
// footprint) does not bound the image nor the rendered AOVs; every other promise holds at any
// threshold: the fast backend's own shortcuts, threads and second frames bit for bit, the
// footprint AOVs bit for bit, the rays terminated early within one.
inline void lowerThresholdSince23dc0be(ByteChoices& in, Scene& scene) {
  if (in.extra(15)) scene.render.earlyTermination = in.range(0.3, 0.99);
}

// Since 89c45ba, drawn after everything else and off past the input's end: a proxy becomes a
// star-shaped closed mesh with lobes and dents, a sphere whose vertices move along their
// directions from the centre by a smooth function of that direction (so shared vertices stay
// shared and the mesh stays closed). Such a mesh is not convex, as a segmentation's surface read
// from a file is not: one ray may cross it four, six or more times, in and out of one part, where
// the generator's spheres, boxes and cylinders give two (and its two-part proxies four, from
// separate parts).
inline void lobedProxySince89c45ba(ByteChoices& in, Scene& scene) {
  const Grid& grid = scene.volumes[0].steps[0]->grid();
  const glm::dvec3 centre = gridCentre(grid);
  const double radius = gridBoundingRadius(grid);
  for (Object& o : scene.objects) {
    auto* proxy = std::get_if<ProxyRegion>(&o.region);
    if (!proxy || !in.extra(25)) continue;
    const glm::dvec3 c = centre + radius * in.vector(-0.4, 0.4);
    const double r = radius * in.range(0.2, 0.7);
    const double amplitude = in.range(0.2, 0.6);
    const glm::dvec3 frequency = in.vector(1.0, 7.0), phase = in.vector(0.0, 6.2832);
    TriangleMesh mesh = tessellateSphere(c, r, r * in.range(0.01, 0.08));
    for (glm::dvec3& v : mesh.vertices) {
      const glm::dvec3 u = glm::normalize(v - c);
      const double bump = std::sin(frequency.x * u.x + phase.x) *
                          std::sin(frequency.y * u.y + phase.y) *
                          std::sin(frequency.z * u.z + phase.z);
      v = c + (v - c) * (1.0 + amplitude * bump);  // radius in [0.4 r, 1.6 r]: star-shaped
    }
    proxy->mesh = std::move(mesh);
    proxy->description = "fuzz lobed proxy";
  }
}

// Since 12216bb, drawn after everything else and off past the input's end: a scene of two or
// more time steps gets two to four more, each step's volumes those of an earlier step (another
// than the step before, so that neighbouring steps differ wherever the series does), and a
// sequence of three to six frame times, mostly the steps' own, for one renderer to step through.
// The fast renderer keeps the per-step caches of the last two frames' steps and step 0 only
// (docs/fast.md, "Per-step caches"), so the sequence drops steps and comes back to some.
inline void sequenceSince12216bb(ByteChoices& in, Scene& scene, std::vector<double>& sequence) {
  if (scene.times.size() < 2 || !in.extra(25)) return;
  const int more = 2 + in.pick(3);
  for (int step = 0; step < more; ++step) {
    const std::size_t count = scene.times.size();
    scene.times.push_back(scene.times.back() + in.range(0.25, 2.0));
    // One earlier step for every series, not the last one.
    const std::size_t from = std::size_t(in.pick(int(count) - 1));
    for (VolumeSeries& series : scene.volumes)
      if (series.steps.size() == count) series.steps.push_back(series.steps[from]);
  }
  const int frames = 3 + in.pick(4);
  for (int f = 0; f < frames; ++f)
    sequence.push_back(in.chance(75) ? scene.times[std::size_t(in.pick(int(scene.times.size())))]
                                     : in.range(scene.times.front(), scene.times.back()));
}

// `another`: a second frame for the same renderer (another view, mode, size or step), when the
// input asks for one; its choices are drawn whether or not the caller wants it. `sequence`: the
// times of more frames for it (sequenceSince12216bb), drawn likewise.
inline std::shared_ptr<const Scene> randomScene(ByteChoices& in,
                                                std::optional<FrameRequest>* another = nullptr,
                                                std::vector<double>* sequence = nullptr) {
  Grid grid;
  for (int a = 0; a < 3; ++a) {
    grid.dims[a] = 2 + in.pick(11);
    grid.spacing[a] = in.chance(50) ? 1.0 : in.range(0.4, 2.5);
  }
  glm::dmat4 placement(1.0);
  for (int a = 0; a < 3; ++a) placement[a][a] = grid.spacing[a];
  placement[3] = glm::dvec4(in.vector(-20.0, 20.0), 1.0);
  if (in.chance(25)) {  // an oblique grid: turned about a random axis
    const double angle = in.range(-3.14159, 3.14159);
    glm::dvec3 axis = in.vector(-1.0, 1.0);
    if (glm::length(axis) < 1e-3) axis = glm::dvec3(0.0, 0.0, 1.0);
    axis = glm::normalize(axis);
    const double c = std::cos(angle), s = std::sin(angle), t = 1.0 - c;
    glm::dmat4 turn(1.0);
    turn[0] = glm::dvec4(t * axis.x * axis.x + c, t * axis.x * axis.y + s * axis.z,
                         t * axis.x * axis.z - s * axis.y, 0.0);
    turn[1] = glm::dvec4(t * axis.x * axis.y - s * axis.z, t * axis.y * axis.y + c,
                         t * axis.y * axis.z + s * axis.x, 0.0);
    turn[2] = glm::dvec4(t * axis.x * axis.z + s * axis.y, t * axis.y * axis.z - s * axis.x,
                         t * axis.z * axis.z + c, 0.0);
    const glm::dvec4 origin = placement[3];
    placement[3] = glm::dvec4(0.0, 0.0, 0.0, 1.0);
    placement = turn * placement;
    placement[3] = origin;
  }
  grid.indexToWorld = placement;

  Scene scene;
  scene.file = "fuzz-differential";
  scene.times = {0.0};
  Volume fieldVolume = randomField(in, grid);
  const auto [lo, hi] = fieldVolume.valueRange();
  const double minSpacing = std::min({grid.spacing.x, grid.spacing.y, grid.spacing.z});
  const double gradientScale = double(std::max(hi - lo, 1e-3f)) / minSpacing;
  const int field = scene.addVolume("field", std::move(fieldVolume), VolumeRole::Field);
  const int labels = scene.addVolume("labels", randomLabels(in, grid), VolumeRole::Labels);

  const glm::dvec3 centre = gridCentre(grid);
  const double radius = gridBoundingRadius(grid);
  const int objectCount = 1 + in.pick(3);
  bool proxyTaken = false;
  for (int i = 0; i < objectCount; ++i) {
    Object o;
    o.name = "object" + std::to_string(i);
    const double importances[] = {1.0, 2.0, 5.0, 10.0};
    o.importance = importances[in.pick(4)];
    const int region = in.pick(proxyTaken ? 2 : 3);
    if (region == 0) {
      std::vector<int> chosen;
      for (int label = 1; label <= 3; ++label)
        if (in.chance(50)) chosen.push_back(label);
      if (chosen.empty()) chosen.push_back(1 + in.pick(3));
      o.region = LabelRegion{labels, chosen};
    } else if (region == 1) {
      o.region = ValueRangeRegion{{randomRange(in, field, lo, hi)}};
    } else {
      proxyTaken = true;
      ProxyRegion proxy;
      const glm::dvec3 c = centre + radius * in.vector(-0.6, 0.6);
      const double r = radius * in.range(0.1, 0.6);
      const int shape = in.pick(3);
      if (shape == 0) {
        const glm::dvec3 above = in.vector(0.3, 1.0), below = in.vector(0.3, 1.0);  // as GCC did
        proxy.mesh = tessellateBox(c - r * below, c + r * above);
      } else if (shape == 1) {
        proxy.mesh = tessellateSphere(c, r, 0.05 * r);
      } else {
        const glm::dvec3 axis = in.vector({-1.0, -1.0, 0.1}, {1.0, 1.0, 1.0});
        proxy.mesh = tessellateCylinder(c - radius * axis, c + radius * axis, r, 0.05 * r);
      }
      proxy.description = "fuzz proxy";
      o.region = std::move(proxy);
    }
    randomAppearance(in, o, field, lo, hi, gradientScale);  // only the rest may go without
    scene.objects.push_back(std::move(o));
  }
  Object rest;
  rest.name = "rest";
  rest.region = RestRegion{};
  rest.importance = in.chance(80) ? 1.0 : 2.0;
  const int restKind = in.pick(4);
  randomAppearance(in, rest, field, lo, hi, gradientScale);
  if (restKind == 0) {
    rest.appearance.field = -1;
    rest.appearance.transferFunction = TransferFunction();
  } else if (restKind == 1) {
    const float below = lo - 0.01f * std::max(1.0f, std::abs(lo)),
                above = hi + 0.01f * std::max(1.0f, std::abs(hi));
    rest.appearance.transferFunction = TransferFunction(std::vector<ControlPoint>{
        {below, {1.0f, 1.0f, 1.0f, 0.0f}}, {above, {1.0f, 1.0f, 1.0f, 0.0f}}});
  }
  scene.objects.push_back(std::move(rest));

  scene.lights = {Light{}};
  if (in.chance(50)) {
    Light directional;
    directional.headlight = false;
    const double y = in.range(-1.0, 1.0), x = in.range(-1.0, 1.0);
    directional.direction = glm::dvec3(x, y, -1.0);
    directional.colour = glm::vec3(float(in.range(0.2, 1.0)));
    if (in.chance(30)) scene.lights.clear();
    scene.lights.push_back(directional);
  }
  ShadingSettings& sh = scene.render.shading;
  sh.ambient = float(in.unit());
  sh.diffuse = float(in.unit());
  sh.specular = float(in.unit());
  const float shininess[] = {1.0f, 8.0f, 32.0f, 100.0f};
  sh.shininess = in.chance(75) ? shininess[in.pick(4)] : float(in.range(0.5, 64.0));
  scene.render.sampleDistance = minSpacing * in.range(0.3, 1.2);
  scene.render.opacityUnitDistance = in.chance(50) ? 0.0 : minSpacing * in.range(0.5, 2.0);
  // At most 1% of a pixel left for a ray that stops a sample apart: within the bound.
  scene.render.earlyTermination = in.chance(80) ? 0.99 : 1.0;

  CompositingSettings& comp = scene.compositing;
  comp.mode = CompositingMode(in.pick(6));
  comp.countersinkSlope = in.range(0.2, 3.0);
  comp.chamferMask = in.chance(50) ? ChamferMask::ThreeFour : ChamferMask::FiveSevenEleven;
  comp.footprintDilationPixels = in.range(1.5, 8.0);
  comp.footprintSmoothingPixels = in.range(0.0, comp.footprintDilationPixels / std::sqrt(2.0));

  scene.render.width = 3 + in.pick(14);
  scene.render.height = 3 + in.pick(14);
  const int view = in.pick(3);
  if (view < 2) {
    // Drawn from the last argument to the first, as GCC did.
    const double orthoHeight = radius * in.range(0.5, 2.5), fov = in.range(10.0, 90.0);
    const double elevation = in.range(-89.0, 89.0), azimuth = in.range(0.0, 360.0);
    const double distance = radius * in.range(1.2, 4.0);
    scene.camera = orbitCamera(
        centre, distance, azimuth, elevation, glm::dvec3(0.0, 0.0, 1.0), glm::dvec3(0.0, -1.0, 0.0),
        view == 0 ? Projection::Orthographic : Projection::Perspective, fov, orthoHeight);
  } else {  // from inside the grid
    Camera cam;
    cam.projection = Projection::Perspective;
    cam.eye = centre + radius * in.vector(-0.5, 0.5);
    const double y = in.range(-1.0, 1.0), x = in.range(-1.0, 1.0);
    cam.target = cam.eye + glm::dvec3(x, y, 0.5);
    cam.up = glm::dvec3(0.0, 0.0, 1.0);
    cam.fovYDegrees = in.range(20.0, 120.0);
    scene.camera = cam;
  }
  // Choices added since the first regression input come last and are off past the input's end,
  // so that every earlier input keeps its scene.
  int field2 = -1;
  float lo2 = 0.0f, hi2 = 0.0f;
  if (in.extra(30)) {  // a second field, for some objects
    Volume second = randomField(in, grid);
    std::tie(lo2, hi2) = second.valueRange();
    field2 = scene.addVolume("field2", std::move(second), VolumeRole::Field);
    for (Object& o : scene.objects)
      if (o.appearance.field >= 0 && in.extra(50)) {
        o.appearance.field = field2;
        o.appearance.transferFunction = randomTf(in, lo2, hi2);
      }
  }
  if (in.extra(30)) {  // a second time step: new field values and labels, a moving proxy
    scene.times = {0.0, 1.0};
    for (VolumeSeries& series : scene.volumes) {
      const Volume& first = *series.steps.front();
      if (series.role == VolumeRole::Field)
        series.steps.push_back(std::make_shared<const Volume>(randomField(in, grid, first.type())));
      else if (in.extra(50))
        series.steps.push_back(std::make_shared<const Volume>(randomLabels(in, grid)));
    }
    for (Object& o : scene.objects)
      if (auto* proxy = std::get_if<ProxyRegion>(&o.region); proxy && in.extra(70)) {
        proxy->keyframes = {ProxyKeyframe{}, randomKeyframe(in, 1.0, radius)};
      }
  }
  for (int extraLights = 0; extraLights < 2 && in.extra(30); ++extraLights) {
    Light directional;
    directional.headlight = false;
    directional.direction = in.vector(-1.0, 1.0);
    if (glm::length(directional.direction) < 1e-3)
      directional.direction = glm::dvec3(0.0, 0.0, 1.0);
    directional.colour = in.colour();
    scene.lights.push_back(directional);
  }
  for (Object& o : scene.objects)
    if (in.extra(20)) o.appearance.contour.colour = in.colour();
  addedSince251e1b9(in, scene, labels, field, lo, hi, field2, lo2, hi2, gradientScale);
  validateScene(scene);
  std::optional<FrameRequest> secondFrame;
  if (in.extra(30)) {
    FrameRequest second;
    const double orthoHeight = radius * in.range(0.5, 2.5), fov = in.range(10.0, 90.0);
    const double elevation = in.range(-89.0, 89.0), azimuth = in.range(0.0, 360.0);
    const double distance = radius * in.range(1.2, 4.0);
    const bool orthographic = in.chance(50);
    second.camera = orbitCamera(
        centre, distance, azimuth, elevation, glm::dvec3(0.0, 0.0, 1.0), glm::dvec3(0.0, -1.0, 0.0),
        orthographic ? Projection::Orthographic : Projection::Perspective, fov, orthoHeight);
    second.camera->validate();
    if (in.chance(50)) second.mode = CompositingMode(in.pick(6));
    if (in.chance(30)) {
      second.width = 3 + in.pick(20);
      second.height = 3 + in.pick(20);
    }
    // A step's own time, or any time from before the first to after the last (the step that
    // holds it, the proxies' keyframes interpolated or held).
    const int when = in.pick(3);
    second.time = when == 0   ? scene.times.front()
                  : when == 1 ? scene.times.back()
                              : in.range(scene.times.front() - 0.5, scene.times.back() + 0.5);
    secondFrame = second;
  }
  addedSince6aacc2b(in, scene, secondFrame);
  relabelSince23dc0be(in, scene);
  lowerThresholdSince23dc0be(in, scene);
  lobedProxySince89c45ba(in, scene);
  std::vector<double> times;
  sequenceSince12216bb(in, scene, times);
  validateScene(scene);
  if (another) *another = secondFrame;
  if (sequence) *sequence = times;
  return std::make_shared<const Scene>(std::move(scene));
}

[[noreturn]] inline void fail(const std::string& what) {
  std::fprintf(stderr, "differential: %s\n", what.c_str());
  std::abort();
}

inline void expectSameImage(const Image& a, const Image& b, const std::string& what) {
  if (a.pixels() != b.pixels()) {
    const ImageDifference d = compareImages(a, b, 0.0);
    fail(what + " changed the image (max " + std::to_string(d.maxAbsError * 255.0) + "/255)");
  }
}

// Every pixel within the differential suite's bound for any single pixel, and the rays
// terminated early the same up to one.
// `outliers`: how many pixels may exceed the bound (0; 1 where a ray may stop a sample apart and
// its pixel is its own; -1: no bound, where that ray's opacity enters other pixels too).
inline void expectAgreement(const RenderResult& ref, const RenderResult& fast,
                            const std::string& what, int outliers = 0) {
  const ImageDifference d = compareImages(ref.image, fast.image, 2.0 / 255.0);
  const double pixels = double(ref.image.width()) * double(ref.image.height());
  const double above = compareImages(ref.image, fast.image, 8.0 / 255.0).fractionAbove * pixels;
  if (outliers >= 0 && !(std::lround(above) <= outliers))
    fail(what + ": fast vs reference, max " + std::to_string(d.maxAbsError * 255.0) + "/255 on " +
         std::to_string(d.fractionAbove * 100.0) + "% of the pixels above 2/255, " +
         std::to_string(std::lround(above)) + " above 8/255");
  if (std::labs(long(ref.stats.raysTerminatedEarly) - long(fast.stats.raysTerminatedEarly)) > 1)
    fail(what + ": rays terminated early, reference " +
         std::to_string(ref.stats.raysTerminatedEarly) + ", fast " +
         std::to_string(fast.stats.raysTerminatedEarly));
}

inline void expectSameAovs(const RenderResult& a, const RenderResult& b, const std::string& what) {
  if (a.aovs.size() != b.aovs.size()) fail(what + " changed the number of AOVs");
  for (std::size_t i = 0; i < a.aovs.size(); ++i)
    for (std::size_t p = 0; p < a.aovs[i].values.size(); ++p) {
      const float x = a.aovs[i].values[p], y = b.aovs[i].values[p];
      if (!(x == y || (std::isnan(x) && std::isnan(y))))
        fail(what + " changed AOV " + a.aovs[i].name + " pixel " + std::to_string(p));
    }
}

inline void expectUnitImage(const Image& image, const std::string& what) {
  for (const glm::vec4& p : image.pixels())
    for (int c = 0; c < 4; ++c)
      if (!(p[c] >= -1e-4f && p[c] <= 1.0f + 1e-4f))
        fail(what + ": a channel outside [0, 1]: " + std::to_string(p[c]));
}

}  // namespace differential

inline int fuzzDifferential(const std::uint8_t* data, std::size_t size) {
  using namespace differential;
  ByteChoices in(data, size);
  std::shared_ptr<const Scene> scene;
  std::optional<FrameRequest> another;
  std::vector<double> sequence;
  try {
    scene = randomScene(in, &another, &sequence);
  } catch (const InputError& e) {
    // A scene the generator should not have made: nothing to compare. IDVR_FUZZ_VERBOSE says why.
    if (std::getenv("IDVR_FUZZ_VERBOSE")) std::fprintf(stderr, "differential: %s\n", e.what());
    return 0;
  }
  if (std::getenv("IDVR_FUZZ_VERBOSE"))
    std::fprintf(stderr, "differential: %s, %zu objects, %dx%d, grid %dx%dx%d\n",
                 compositingModeName(scene->compositing.mode), scene->objects.size(),
                 scene->render.width, scene->render.height, scene->volumes[0].steps[0]->dims()[0],
                 scene->volumes[0].steps[0]->dims()[1], scene->volumes[0].steps[0]->dims()[2]);
  {
    FrameRequest request;
    request.threads = 1;
    request.auxiliaryOutputs = true;
    request.time = scene->times.back();
    fast::FastOptions exactProxies;
    exactProxies.embreeProxies = false;
    const RenderResult ref = reference::makeRenderer(scene)->render(request);
    const auto fastRenderer = fast::makeRenderer(scene, exactProxies);
    if (scene->times.size() > 1) {  // the first step's caches first, as a player would
      FrameRequest first = request;
      first.time = scene->times.front();
      fastRenderer->render(first);
    }
    const RenderResult fastResult = fastRenderer->render(request);
    const std::string mode = compositingModeName(scene->compositing.mode);

    // Below 0.99 a ray may stop a sample apart by rounding (lowerThresholdSince23dc0be): its
    // pixel may be off, and under VPImC its occluding opacity enters Eq. 3 for every pixel.
    const bool bounded = scene->render.earlyTermination >= 0.99;
    auto outliersFor = [&](CompositingMode m) {
      return bounded ? 0 : m == CompositingMode::Vpimc ? -1 : 1;
    };
    expectAgreement(ref, fastResult, mode, outliersFor(scene->compositing.mode));

    // The AOVs: footprints and the maps derived from them are exact.
    if (ref.aovs.size() != fastResult.aovs.size())
      fail(mode + ": " + std::to_string(ref.aovs.size()) + " AOVs vs " +
           std::to_string(fastResult.aovs.size()));
    for (std::size_t i = 0; i < ref.aovs.size(); ++i) {
      const Channel &a = ref.aovs[i], &b = fastResult.aovs[i];
      if (a.name != b.name || a.values.size() != b.values.size())
        fail(mode + ": AOV " + a.name + " vs " + b.name);
      const bool rendered = a.name.rfind("vpimc.", 0) == 0;
      for (std::size_t p = 0; p < a.values.size(); ++p) {
        const float x = a.values[p], y = b.values[p];
        if (std::isnan(x) && std::isnan(y)) continue;
        if (rendered && !bounded) continue;
        if (rendered ? !(std::abs(x - y) <= 2.0f / 255.0f) : x != y)
          fail(mode + ": AOV " + a.name + " pixel " + std::to_string(p) + ": reference " +
               std::to_string(x) + ", fast " + std::to_string(y));
      }
    }

    // The fast backend's own shortcuts change no pixel.
    FrameRequest plain = request;
    plain.auxiliaryOutputs = false;
    expectSameImage(fastResult.image, fastRenderer->render(plain).image, mode + ": AOVs off");
    FrameRequest twoThreads = plain;
    twoThreads.threads = 2;
    expectSameImage(fastResult.image, fastRenderer->render(twoThreads).image,
                    mode + ": two threads");
    fast::FastOptions dense = exactProxies;
    dense.emptySpaceSkipping = false;
    expectSameImage(fastResult.image, fast::makeRenderer(scene, dense)->render(plain).image,
                    mode + ": empty-space skipping off");
    // Every shortcut off (skipping, the live-region clip, sample skipping, region hulls, the
    // cut-zone walk, the greatest-last-depth search, settled coverage): the same image, AOVs and
    // rays terminated early, bit for bit, as each shortcut claims (docs/fast.md).
    fast::FastOptions plainest = dense;
    plainest.liveRegionClip = false;
    plainest.sampleSkipping = false;
    plainest.embreeRegionHulls = false;
    plainest.cutZoneWalk = false;
    plainest.greatestLastDepthSearch = false;
    plainest.settleCoverage = false;
    const RenderResult everyStep = fast::makeRenderer(scene, plainest)->render(request);
    expectSameImage(fastResult.image, everyStep.image, mode + ": every shortcut off");
    if (everyStep.stats.raysTerminatedEarly != fastResult.stats.raysTerminatedEarly)
      fail(mode + ": every shortcut off changed the rays terminated early");
    expectSameAovs(fastResult, everyStep, mode + ": every shortcut off");
    expectUnitImage(fast::makeRenderer(scene)->render(plain).image, mode + ": Embree proxies");

    // A second frame of the same renderer (another view, mode, size or step) is the frame a fresh
    // renderer draws, bit for bit, AOVs included: nothing of the first frame's caches is stale.
    // And it agrees with the reference as the first one does.
    if (another) {
      FrameRequest next = *another;
      next.threads = 1;
      next.auxiliaryOutputs = true;
      const RenderResult again = fastRenderer->render(next);
      const RenderResult fresh = fast::makeRenderer(scene, exactProxies)->render(next);
      const std::string what =
          mode + ", then " + compositingModeName(next.mode.value_or(scene->compositing.mode));
      expectSameImage(fresh.image, again.image, what + ": the renderer's earlier frames");
      expectSameAovs(fresh, again, what + ": the renderer's earlier frames");
      expectAgreement(reference::makeRenderer(scene)->render(next), again,
                      what + " (the second frame)",
                      outliersFor(next.mode.value_or(scene->compositing.mode)));
    }

    // A time sequence through more steps than the renderer keeps caches for: every frame is a
    // fresh renderer's, bit for bit, AOVs included, at most three steps stay cached, and the
    // first frame's time, drawn again after its step's caches were dropped, gives that frame.
    for (double time : sequence) {
      FrameRequest at = request;
      at.time = time;
      const RenderResult again = fastRenderer->render(at);
      const RenderResult fresh = fast::makeRenderer(scene, exactProxies)->render(at);
      const std::string what = mode + ", sequence frame at time " + std::to_string(time);
      expectSameImage(fresh.image, again.image, what + ": the renderer's earlier frames");
      expectSameAovs(fresh, again, what + ": the renderer's earlier frames");
      if (again.stats.cachedSteps > 3)
        fail(what + ": " + std::to_string(again.stats.cachedSteps) + " steps cached");
    }
    if (!sequence.empty()) {
      const RenderResult back = fastRenderer->render(request);
      expectSameImage(fastResult.image, back.image, mode + ": the first frame after a sequence");
      expectSameAovs(fastResult, back, mode + ": the first frame after a sequence");
    }
  }
  return 0;
}

}  // namespace idvr::fuzz

#endif  // IDVR_FUZZ_HAVE_FAST
