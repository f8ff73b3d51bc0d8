// The fast renderer: the reference's model (docs/model.md) with a different execution plan
// (docs/fast.md). Each ray walks the same lattice t_k = k·Δt in double precision (so positions,
// nearest voxels and owners are the reference's), collects a chunk of samples, classifies them
// per object with the SIMD kernel (kernels.cpp), then composites them in order. Tiles of pixels
// run in parallel under TBB; every pixel depends on nothing but its own ray.
#include "idvr/fast/renderer.hpp"
#include "idvr/parallel.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "footprints.hpp"
#include "frame.hpp"
#include "idvr/error.hpp"
#include "idvr/frame.hpp"
#include "idvr/scene_io.hpp"
#include "importance.hpp"
#include "kernels.hpp"
#include "lattice_walk.hpp"
#include "proxy_tracer.hpp"
#include "scene_data.hpp"
#include "sparseness.hpp"
#include "walk_kernels.hpp"

namespace idvr::fast {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxChunk = 256;

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

ScreenDoorTable makeScreenDoorTable(int period) {
  ScreenDoorTable table;
  table.period = period;
  if ((period & (period - 1)) == 0) table.mask = period - 1;
  const std::vector<int> ranks = screenDoorRanks(period);
  table.threshold.resize(ranks.size());
  const int p = period;
  for (std::size_t i = 0; i < ranks.size(); ++i)
    table.threshold[i] = (ranks[i] + 0.5) / (double(p) * p * p);
  return table;
}

// What the samples of an event need from the kernel.
enum Need : std::uint8_t { kNeedValue = 1, kNeedClassify = 2, kNeedGradient = 4 };

// The samples of one object in a chunk, structure-of-arrays, classified in one kernel call.
struct Slot {
  int object = -1;
  std::uint8_t needs = 0;
  std::size_t count = 0;
  std::vector<float> pos[3], level, normal[3], value, tf[4], pre[4], grad[3];
  std::vector<std::int32_t> hasNormal;

  void allocate(std::size_t lanes) {
    for (auto* v :
         {&pos[0], &pos[1], &pos[2], &level, &normal[0], &normal[1], &normal[2], &value, &tf[0],
          &tf[1], &tf[2], &tf[3], &pre[0], &pre[1], &pre[2], &pre[3], &grad[0], &grad[1], &grad[2]})
      v->assign(lanes, 0.0f);
    hasNormal.assign(lanes, 0);
  }
  int push(const glm::dvec3& p, float lvl) {
    const std::size_t lane = count++;
    for (int a = 0; a < 3; ++a) pos[a][lane] = float(p[a]);
    level[lane] = lvl;
    hasNormal[lane] = 0;
    return int(lane);
  }
};
constexpr int kSlots = 4;

struct Event {
  enum Kind : std::uint8_t { kCut, kEmpty, kSamples };
  Kind kind = kSamples;
  bool plain = false;      // composited alone as DVR (not part of a segment)
  bool occluding = false;  // VPImC: into the occluder accumulator
  std::uint8_t needs = 0;  // 0: contributes nothing (invisible, or skipped)
  int owner = -1;
  double level = 1.0;
  // kSamples: samples k, k+1, ..., k+count-1, in lanes lane.. of slot (slot < 0: none needed).
  // kEmpty: k is the last of a run of samples that add nothing (its depth decides termination),
  // `first` its first: the run's samples from `first` on where the reference tests termination
  // (every one, except that a `single` run is one drawn sample of a screen door or thinning).
  long k = 0, first = 0;
  bool single = false;
  // kSamples of a non-DVR segment that read only +0 voxels (Frame::zeroBlocks): not classified,
  // no slot; each still counts in its segment (x-ray's mean) and gives MIP the value 0.
  bool zero = false;
  int count = 1, lane = 0, slot = -1;
  // Lattice points before this event (since the one before it) or in it that skipping left
  // unclassified: counted when phase C reaches the event, so that points past the sample that
  // ends the ray are never counted, however far ahead phase A walked.
  std::uint32_t skipped = 0;
};

// Whether samples from lattice index k on, of the object and level of `proto`, continue event
// `previous` (its kind, slot and lanes aside): the same segment, the next index.
bool continuesEvent(const Event& previous, long k, const Event& proto) {
  return previous.k + previous.count == k && previous.owner == proto.owner &&
         previous.level == proto.level && previous.occluding == proto.occluding;
}

// Counts of one worker's rays, summed after the frame (integer sums: any order gives the same).
struct RayCounts {
  std::uint64_t classified = 0, skipped = 0, terminated = 0, afterTermination = 0;
};

struct Scratch {
  std::vector<Event> events;
  Slot slots[kSlots];
  int slotCount = 0;
  RayLights lights;
  bool allocated = false;
  RayCounts counts;
};

struct PixelResult {
  glm::dvec4 colour{0.0}, occluder{0.0};
  std::uint64_t classified = 0, skipped = 0;
  bool terminated = false;
  std::uint64_t afterTermination = 0;  // the ray's samples after the one that ended it
};

// The first lattice index of from .. to whose depth is at least `depth` (depth grows along the
// ray), or to + 1.
long firstAtDepth(const LatticeRay& r, long from, long to, double depth) {
  if (!(r.depth(to) >= depth)) return to + 1;
  while (from < to) {
    const long mid = from + (to - from) / 2;
    (r.depth(mid) >= depth ? to : from) = mid + (r.depth(mid) >= depth ? 0 : 1);
  }
  return from;
}

// max(current, I) for the contour intensity I = g(|∇f|)·(1 − |n·v|)^k of a sample (the
// reference's contourIntensity, the same arithmetic), without the power where it cannot raise
// `current` (current >= 0): the power of a base in [0, 1] is at most 1, and for k >= 1 at most the
// base (the exact value is, and pow's error of less than an ulp cannot round past a float it
// lies below), and rounded products keep that order; so the result is always the same double.
double raiseContour(double current, const ContourSettings& settings, const glm::dvec3& gradient,
                    const glm::dvec3& viewDirection) {
  const double magnitude = glm::length(gradient);
  if (magnitude <= 0.0) return current;
  double window;
  if (settings.gradientHigh <= settings.gradientLow)
    window = magnitude >= settings.gradientHigh ? 1.0 : 0.0;
  else
    window = std::clamp(
        (magnitude - settings.gradientLow) / double(settings.gradientHigh - settings.gradientLow),
        0.0, 1.0);
  if (window <= current) return current;
  const double facing = std::abs(glm::dot(gradient / magnitude, viewDirection));
  const double base = 1.0 - facing;
  if (base >= 0.0 && settings.sharpness >= 1.0f && window * base <= current) return current;
  return std::max(current, window * std::pow(base, double(settings.sharpness)));
}

glm::dvec4 modulate(const glm::dvec4& rgba, double level, bool saturation) {
  glm::dvec4 out = rgba;
  out.a = rgba.a * level;
  if (saturation) {
    const double grey = 0.2126 * rgba.r + 0.7152 * rgba.g + 0.0722 * rgba.b;
    for (int ch = 0; ch < 3; ++ch) out[ch] = grey + level * (rgba[ch] - grey);
  }
  return out;
}

void over(glm::dvec4& acc, const glm::dvec4& s) { acc += (1.0 - acc.a) * s; }

// The accumulators of one ray, with the pending segment of a non-DVR style reduced as its
// samples arrive (each style's reduction in sample order, as the reference's loops).
class Compositor {
 public:
  Compositor(const Frame& f, const Ray& ray) : f_(f), ray_(ray) {}

  // One sample of event e; its kernel results are lane i of slot r (null when e.needs is 0).
  void add(const Event& e, const Slot* r, int i) {
    const Object& obj = f_.object(e.owner);
    const bool blended = obj.sparseness.scheme == SparsenessScheme::Style && e.level < 1.0;
    if (obj.appearance.style == LocalStyle::Dvr && !blended) {
      flush();
      if (!e.needs) return;  // skipped or invisible: adds exactly zero, is not classified
      ++result.classified;
      over(target(e.occluding), glm::dvec4(r->pre[0][i], r->pre[1][i], r->pre[2][i], r->pre[3][i]));
      return;
    }
    if (count_ > 0 && (e.owner != object_ || e.level != level_ || e.occluding != occluding_))
      flush();
    if (count_ == 0) {
      object_ = e.owner;
      level_ = e.level;
      occluding_ = e.occluding;
      seg_ = Segment{};
    }
    ++count_;
    if (e.zero) {  // what classifying it would add to each reduction: +0, and MIP's value 0
      ++zeros_;
      ++result.skipped;
      seg_.maxValue = std::max(seg_.maxValue, 0.0f);
      return;
    }
    if (!(e.needs & kNeedValue)) return;  // no field: every style gives zero
    over(seg_.dvr, glm::dvec4(r->pre[0][i], r->pre[1][i], r->pre[2][i], r->pre[3][i]));
    seg_.maxValue = std::max(seg_.maxValue, r->value[i]);
    const double a = r->tf[3][i];
    seg_.weighted += glm::dvec3(r->tf[0][i], r->tf[1][i], r->tf[2][i]) * a;
    seg_.alphaSum += a;
    if (e.needs & kNeedGradient)
      seg_.contour =
          raiseContour(seg_.contour, obj.appearance.contour,
                       glm::dvec3(r->grad[0][i], r->grad[1][i], r->grad[2][i]), ray_.direction);
  }

  // A run of plain-DVR samples (lanes e.lane.. of slot r, samples e.k..): add(e, r, i) for
  // each, with the termination test after each. Returns the sample index at which the ray
  // terminated (result.terminated set), or -1.
  long addPlainRun(const Event& e, const Slot& r, const LatticeRay& ray, double occludingUntil) {
    if (e.occluding) {
      addOccludingRun(e, r);
      return -1;  // an occluding sample lies before the front depth: it never ends the ray
    }
    flush();
    glm::dvec4& acc = result.colour;
    const double threshold = f_.scene->render.earlyTermination;
    for (int i = 0; i < e.count; ++i) {
      const int lane = e.lane + i;
      ++result.classified;
      over(acc, glm::dvec4(r.pre[0][lane], r.pre[1][lane], r.pre[2][lane], r.pre[3][lane]));
      if (result.colour.a >= threshold && ray.depth(e.k + i) >= occludingUntil) {
        result.terminated = true;
        return e.k + i;
      }
    }
    return -1;
  }

  // VPImC: a run of plain-DVR samples of the occluding part, up to the one that brings the
  // part's opacity to the termination threshold; the part takes no more samples after it.
  void addOccludingRun(const Event& e, const Slot& r) {
    if (occluderOpaque()) return;
    flush();
    const double threshold = f_.scene->render.earlyTermination;
    glm::dvec4& acc = result.occluder;
    for (int i = 0; i < e.count; ++i) {
      const int lane = e.lane + i;
      ++result.classified;
      over(acc, glm::dvec4(r.pre[0][lane], r.pre[1][lane], r.pre[2][lane], r.pre[3][lane]));
      if (acc.a >= threshold) return;
    }
  }

  void flush() {
    if (count_ == 0) return;
    const Object& obj = f_.object(object_);
    glm::dvec4 seg;
    if (obj.sparseness.scheme == SparsenessScheme::Style && level_ < 1.0) {
      const glm::dvec4 dense = style(obj.appearance.style, obj, 1.0);
      const glm::dvec4 sparse = style(obj.sparseness.sparseStyle, obj, 1.0);
      seg = level_ * dense + (1.0 - level_) * sparse;
    } else {
      seg = style(obj.appearance.style, obj, level_);
    }
    over(target(occluding_), seg);
    count_ = 0;
    zeros_ = 0;
  }

  bool opaque() const { return result.colour.a >= f_.scene->render.earlyTermination; }
  // VPImC: the occluding part takes no more samples once its own opacity reaches the threshold.
  bool occluderOpaque() const { return result.occluder.a >= f_.scene->render.earlyTermination; }
  bool segmentPending() const { return count_ > 0; }

  PixelResult result;

 private:
  struct Segment {
    glm::dvec4 dvr{0.0};
    float maxValue = -INFINITY;
    glm::dvec3 weighted{0.0};
    double alphaSum = 0.0;
    double contour = 0.0;
  };

  glm::dvec4 style(LocalStyle s, const Object& obj, double level) {
    const Appearance& look = obj.appearance;
    const bool hasField = look.field >= 0;
    const bool visible = hasField && !look.transferFunction.empty();
    const double n = double(count_);
    switch (s) {
      case LocalStyle::Dvr: result.classified += count_ - zeros_; return seg_.dvr;
      case LocalStyle::Mip: {
        if (!visible) return glm::dvec4(0.0);
        result.classified += count_ - zeros_;
        glm::dvec4 rgba(look.transferFunction.evaluate(seg_.maxValue));
        if (obj.sparseness.scheme == SparsenessScheme::Opacity)
          rgba = modulate(rgba, level, obj.sparseness.saturation);
        return glm::dvec4(glm::dvec3(rgba) * rgba.a, rgba.a);
      }
      case LocalStyle::Xray:
        if (!visible) return glm::dvec4(0.0);
        result.classified += count_ - zeros_;
        return glm::dvec4(seg_.weighted / n, seg_.alphaSum / n);
      case LocalStyle::Contour: {
        if (!hasField) return glm::dvec4(0.0);
        result.classified += count_ - zeros_;
        const bool scaled = obj.sparseness.scheme == SparsenessScheme::Opacity;
        const double alpha = std::clamp(seg_.contour * (scaled ? level : 1.0), 0.0, 1.0);
        return glm::dvec4(glm::dvec3(look.contour.colour) * alpha, alpha);
      }
    }
    return glm::dvec4(0.0);
  }

  glm::dvec4& target(bool occluding) { return occluding ? result.occluder : result.colour; }

  const Frame& f_;
  const Ray& ray_;
  Segment seg_;
  std::size_t count_ = 0;
  std::size_t zeros_ = 0;  // of count_, the samples that were not classified (Event::zero)
  int object_ = -1;
  double level_ = 1.0;
  bool occluding_ = false;
};

struct Rule {
  bool skip = false;
  double level = 1.0;
  bool occluding = false;
  int cutBy = -1;
};

// The rule of a sample of object o at `depth` on pixel (x, y) (docs/model.md 8).
Rule sampleRule(const Frame& f, int x, int y, int o, double depth) {
  Rule rule;
  if (!f.maps) return rule;
  const ImportanceMaps& m = *f.maps;
  const int own = f.levelOf[o];
  const double floor = f.object(o).sparseness.minimum;
  switch (f.frame.mode) {
    case CompositingMode::Dvr: break;
    case CompositingMode::MimpCylindrical:
    case CompositingMode::MimpConical:
      for (int l = int(f.levels.size()) - 1; l > own; --l)
        if (depth < m.cut[l].at(x, y)) {
          rule.skip = true;
          rule.cutBy = l;
          break;
        }
      break;
    case CompositingMode::AimcImage:
      rule.level = std::max(double(m.level[o].at(x, y)), floor);
      break;
    case CompositingMode::AimcObject:
      for (int l = int(f.levels.size()) - 1; l > own; --l)
        if (depth < m.front[l].at(x, y)) {
          rule.occluding = true;
          break;
        }
      if (rule.occluding) rule.level = std::max(double(m.level[o].at(x, y)), floor);
      break;
    case CompositingMode::Vpimc:  // only the top level's front (docs/model.md 8.3)
      rule.occluding = own < m.topLevel && depth < m.front[m.topLevel].at(x, y);
      break;
  }
  return rule;
}

// sampleRule changes along a ray only where the depth passes this value (the deepest cut or
// front depth of a level above the object's; under VPImC the top level's front): before it the
// sample is cut or occluding.
double ruleThreshold(const Frame& f, int x, int y, int o) {
  double threshold = -kInf;
  if (!f.maps) return threshold;
  const ImportanceMaps& m = *f.maps;
  const bool mimp = f.frame.mode == CompositingMode::MimpCylindrical ||
                    f.frame.mode == CompositingMode::MimpConical;
  const bool front =
      f.frame.mode == CompositingMode::AimcObject || f.frame.mode == CompositingMode::Vpimc;
  if (!mimp && !front) return threshold;
  if (f.frame.mode == CompositingMode::Vpimc)
    return f.levelOf[o] < m.topLevel ? double(m.front[m.topLevel].at(x, y)) : threshold;
  for (int l = int(f.levels.size()) - 1; l > f.levelOf[o]; --l)
    threshold = std::max(threshold, double((mimp ? m.cut : m.front)[l].at(x, y)));
  return threshold;
}

inline bool drawn(const Frame& f, int o, const std::array<int, 3>& ijk, std::size_t voxel,
                  double level) {
  if (level >= 1.0) return true;
  const Sparseness& sp = f.object(o).sparseness;
  if (sp.scheme == SparsenessScheme::ScreenDoor) {
    const ScreenDoorTable& table = *f.screenDoor[o];
    const int p = table.period, m = table.mask;
    // Voxel indices inside the grid are non-negative, so % is the lattice's modulo.
    const int i = m >= 0 ? (ijk[0] & m) + p * ((ijk[1] & m) + p * (ijk[2] & m))
                         : ijk[0] % p + p * (ijk[1] % p + p * (ijk[2] % p));
    return table.threshold[std::size_t(i)] < level;
  }
  if (sp.scheme == SparsenessScheme::Thinning) {
    const std::vector<double>& ranks = *f.thinning[o];
    return !ranks.empty() && ranks[voxel] < level;
  }
  return true;
}

// The sample bits' test for the samples of a ray, for liveSamples.
LiveQuery liveQuery(const Frame& f, const LatticeRay& r) {
  LiveQuery q;
  const SampleBits& bits = *f.sampleBits;
  for (int a = 0; a < 3; ++a) {
    q.origin[a] = r.origin[a];
    q.direction[a] = r.direction[a];
    q.lo[a] = double(bits.lo[a]);
    q.hi[a] = double(bits.lo[a] + bits.cells[a] - 1);
  }
  q.dt = r.dt;
  q.cells[0] = double(bits.cells[0]);
  q.cells[1] = double(bits.cells[1]);
  q.bits = bits.words.data();
  return q;
}

// `drawn`'s test for the samples of a ray at sparseness level `level` < 1 of object o, for
// drawnSamples; thresholds stays null when no sample is drawn (thinning without an order).
DrawnQuery drawnQuery(const Frame& f, int o, const LatticeRay& r, const std::array<int, 3>& dims,
                      double level) {
  DrawnQuery q;
  for (int a = 0; a < 3; ++a) {
    q.origin[a] = r.origin[a];
    q.direction[a] = r.direction[a];
  }
  q.dt = r.dt;
  q.level = level;
  if (f.object(o).sparseness.scheme == SparsenessScheme::ScreenDoor) {
    const ScreenDoorTable& table = *f.screenDoor[o];
    q.thresholds = table.threshold.data();
    q.period = double(table.period);
  } else {
    const std::vector<double>& ranks = *f.thinning[o];
    q.thinning = true;
    q.thresholds = ranks.empty() ? nullptr : ranks.data();
    q.nx = double(dims[0]);
    q.ny = double(dims[1]);
  }
  return q;
}

// Which kernel outputs a drawn sample of object o at add-level `level` needs.
std::uint8_t needsOf(const Frame& f, int o, double level) {
  const Object& obj = f.object(o);
  const Appearance& look = obj.appearance;
  if (look.field < 0) return 0;
  const bool visible = !look.transferFunction.empty();
  const bool blended = obj.sparseness.scheme == SparsenessScheme::Style && level < 1.0;
  std::uint8_t needs = kNeedValue;
  auto addStyle = [&](LocalStyle s) {
    if (s == LocalStyle::Dvr && visible) needs |= kNeedClassify;  // shading: the kernel's own
    if (s == LocalStyle::Xray && visible) needs |= kNeedClassify;
    if (s == LocalStyle::Contour) needs |= kNeedGradient;
  };
  addStyle(look.style);
  if (blended) addStyle(obj.sparseness.sparseStyle);
  return needs;
}

// Phase B: each slot's samples through the SIMD kernel.
void runKernels(const Frame& f, Scratch& sc) {
  for (int si = 0; si < sc.slotCount; ++si) {
    Slot& slot = sc.slots[si];
    const std::size_t n = slot.count;
    if (n == 0) continue;
    const std::size_t padded = (n + kMaxLanes - 1) / kMaxLanes * kMaxLanes;
    // Padding lanes repeat the last sample's position, so that they keep a vector in the
    // interior (the kernel's row gathers) and need the gradient only where the last sample
    // does; their other inputs are whatever earlier lanes left there (finite: the arrays start
    // zeroed and only ever hold levels, flags and normals), and their outputs are never read.
    for (std::size_t j = n; j < padded; ++j)
      for (int a = 0; a < 3; ++a) slot.pos[a][j] = slot.pos[a][n - 1];
    ClassifyParams p = f.params[slot.object];
    p.classify = (slot.needs & kNeedClassify) != 0;
    p.gradient = (slot.needs & kNeedGradient) != 0;
    p.shading = p.classify && f.object(slot.object).appearance.shading;
    p.lights = &sc.lights;
    ClassifyBatch io;
    for (int a = 0; a < 3; ++a) {
      io.position[a] = slot.pos[a].data();
      io.normal[a] = slot.normal[a].data();
      io.gradient[a] = slot.grad[a].data();
    }
    io.level = slot.level.data();
    io.hasNormal = slot.hasNormal.data();
    io.value = slot.value.data();
    for (int c = 0; c < 4; ++c) {
      io.tf[c] = slot.tf[c].data();
      io.premultiplied[c] = slot.pre[c].data();
    }
    classifyBatch(p, io, padded);
    for (int pass = 1; pass < f.kernelPasses; ++pass) classifyBatch(p, io, padded);  // to price it
    // Colours the kernel did not write are zero, as the styles expect of samples that need
    // only the value. Gradients it did not write are never read: an event whose samples need
    // the gradient has put kNeedGradient into its slot's needs.
    if (!p.classify)
      for (int c = 0; c < 4; ++c) {
        std::fill_n(slot.tf[c].begin(), n, 0.0f);
        std::fill_n(slot.pre[c].begin(), n, 0.0f);
      }
  }
}

// Phase A's state that outlives a chunk.
struct WalkState {
  int pendingCut = -1;       // the cut level whose countersink normal the next sample takes
  bool segmentOpen = false;  // the last event was part of a non-DVR segment (not yet flushed)
  double occludingUntil = -kInf;
  // The sample bits of lattice points liveFrom .. liveFrom + 63 (liveSamples), kept across
  // pieces and chunks of the ray: a point's bit depends on its position only.
  bool liveKnown = false;
  long liveFrom = 0;
  std::uint64_t live = 0;
  // Points skipped since the last event, for the next one (Event::skipped).
  std::uint32_t pendingSkipped = 0;
  // ruleThreshold of the last owner asked for: a ray's pieces mostly repeat their owner.
  int thresholdOwner = -1;
  double threshold = 0.0;
  // VPImC: the occluding part reached the termination threshold in an earlier chunk, so its
  // later samples are not drawn and need no events.
  bool occluderDone = false;
};

// Appends event e, which carries the points skipped since the last one.
void pushEvent(WalkState& state, Scratch& sc, Event e) {
  e.skipped = state.pendingSkipped;
  state.pendingSkipped = 0;
  sc.events.push_back(e);
}

long emitEvents(const Frame& f, int x, int y, const LatticeWalker& walker, const Piece& piece,
                long k, std::size_t budget, WalkState& state, Scratch& sc, std::size_t& work) {
  int& pendingCut = state.pendingCut;
  const LatticeRay& r = walker.ray();
  const int o = piece.owner;
  const CompositingMode mode = f.frame.mode;
  // Depth is monotone along the ray, so "before the threshold" holds on a prefix or a suffix of
  // the piece: binary search finds where it flips.
  long end = piece.k1;
  if (state.thresholdOwner != o) {
    state.threshold = ruleThreshold(f, x, y, o);
    state.thresholdOwner = o;
  }
  const double threshold = state.threshold;
  if (threshold > -kInf) {
    auto before = [&](long j) { return r.depth(j) < threshold; };
    const bool atStart = before(k);
    if (before(end) != atStart) {
      long lo = k, hi = end;
      while (hi - lo > 1) {
        const long mid = lo + (hi - lo) / 2;
        (before(mid) == atStart ? lo : hi) = mid;
      }
      end = lo;
    }
  }
  const Rule rule = sampleRule(f, x, y, o, r.depth(k));
  if (state.occluderDone && rule.occluding && mode == CompositingMode::Vpimc) return end + 1;
  if (rule.skip) {
    // Consecutive cut samples only end the pending segment; the last one's level is the cut
    // that the next sample's countersink normal refers to.
    Event e;
    e.kind = Event::kCut;
    pushEvent(state, sc, e);
    state.segmentOpen = false;
    pendingCut = sampleRule(f, x, y, o, r.depth(end)).cutBy;
    return end + 1;
  }
  const Object& obj = f.object(o);
  const Sparseness& sp = obj.sparseness;
  Event proto;
  proto.owner = o;
  proto.level =
      (sp.scheme == SparsenessScheme::ScreenDoor || sp.scheme == SparsenessScheme::Thinning)
          ? 1.0
          : rule.level;
  proto.occluding = rule.occluding && mode == CompositingMode::Vpimc;
  proto.needs = needsOf(f, o, proto.level);
  proto.plain = obj.appearance.style == LocalStyle::Dvr &&
                !(sp.scheme == SparsenessScheme::Style && proto.level < 1.0);
  const float kernelLevel = sp.scheme == SparsenessScheme::Style ? 1.0f : float(proto.level);
  const bool perSampleDrawn = rule.level < 1.0 && (sp.scheme == SparsenessScheme::ScreenDoor ||
                                                   sp.scheme == SparsenessScheme::Thinning);
  // Empty-space skipping: a plain-DVR sample in a macrocell where the object's transfer function
  // is zero over the cell's value range has opacity exactly 0; it still ends the pending segment
  // and still counts for early termination, it is only not classified.
  const bool skipped = f.skipping && proto.needs && f.contributes[o] && proto.plain &&
                       !(*f.contributes[o])[piece.cell];
  // Plain samples first .. last that add nothing extend the previous such run: each would only
  // end the pending segment (a no-op after the first) and be tested for termination, which the
  // run's last depth decides identically (nothing is added in between, depth grows along the
  // ray). Where the test stops the ray is the joined run's first sample at or past the front
  // depth: between two runs that one event joins lie only samples where the test fails (no
  // event needed them: no segment was open, and the ray was not opaque or they lay before
  // VPImC's front depth).
  auto addNothing = [&](long first, long last, bool single = false) {
    state.segmentOpen = false;
    // Not across the occluding part's end: its samples stop counting once it has terminated.
    if (!single && !sc.events.empty() && sc.events.back().kind == Event::kEmpty &&
        !sc.events.back().single && sc.events.back().occluding == proto.occluding) {
      sc.events.back().k = last;
      sc.events.back().skipped += state.pendingSkipped;
      state.pendingSkipped = 0;
      return;
    }
    Event e = proto;
    e.kind = Event::kEmpty;
    e.needs = 0;
    e.k = last;
    e.first = first;
    e.single = single;
    pushEvent(state, sc, e);
  };
  if (proto.plain && (skipped || !proto.needs)) {
    if (skipped) state.pendingSkipped += std::uint32_t(end - k + 1);
    pendingCut = -1;  // consumed by the first sample, drawn or not; none needs the normal
    if (!perSampleDrawn) {
      addNothing(k, end);
      return end + 1;
    }
    // Some of them are drawn (screen door, thinning). If no segment is open and the run ends
    // before VPImC's front depth, whichever are drawn can neither end a segment nor newly stop
    // the ray (opacity does not change within the run), so they need no event at all.
    if (!state.segmentOpen &&
        (state.occludingUntil == -kInf || r.depth(end) < state.occludingUntil))
      return end + 1;
    // One of them is enough: the reference tests termination at drawn samples only, so the
    // first one at or past the front depth is where it would stop the ray; without one, any
    // drawn one ends the open segment.
    std::array<int, 3> ijk{};
    auto drawnAt = [&](long j) {
      walker.voxelOf(j, ijk);
      return drawn(f, o, ijk, walker.voxelIndex(ijk), rule.level);
    };
    const long atDepth = firstAtDepth(r, k, end, state.occludingUntil);
    for (long j = atDepth; j <= end; ++j)
      if (drawnAt(j)) {
        addNothing(j, j, true);
        return end + 1;
      }
    for (long j = atDepth - 1; j >= k; --j)
      if (drawnAt(j)) {
        addNothing(j, j, true);
        break;
      }
    return end + 1;
  }
  // Samples of a non-DVR segment in a block where they read only +0 voxels: what the kernel
  // would give them is known exactly (ZeroBlocks), so they only join their segment. Not under a
  // screen door or thinning, whose drawn samples alone belong to a segment.
  if (!proto.plain && proto.needs && !perSampleDrawn && f.zeroBlocks[o] &&
      f.zeroBlocks[o]->marked(piece.blockLevel, piece.cellCoordinate)) {
    pendingCut = -1;  // consumed by the first sample; its normal would shade opacity 0
    state.segmentOpen = true;
    const int count = int(end - k + 1);
    Event* previous = sc.events.empty() ? nullptr : &sc.events.back();
    if (previous && previous->zero && continuesEvent(*previous, k, proto)) {
      previous->count += count;
    } else {
      Event e = proto;
      e.k = k;
      e.count = count;
      e.zero = true;
      pushEvent(state, sc, e);
    }
    return end + 1;
  }
  int slotIndex = -1;
  if (proto.needs) {
    for (int si = 0; si < sc.slotCount; ++si)
      if (sc.slots[si].object == o) slotIndex = si;
    if (slotIndex < 0) {
      if (sc.slotCount == kSlots) return k;  // the chunk is full of objects: classify it first
      slotIndex = sc.slotCount++;
      Slot& fresh = sc.slots[slotIndex];
      fresh.object = o;
      fresh.needs = 0;
      fresh.count = 0;
    }
    sc.slots[slotIndex].needs |= proto.needs;
  }
  Slot* slot = slotIndex >= 0 ? &sc.slots[slotIndex] : nullptr;
  long j = k;
  // Samples from .. to, all drawn: their positions go into consecutive lanes at once, as one
  // event (or the continuation of the last one).
  auto pushRun = [&](long from, long to) {
    const int first = int(slot->count);
    for (long q = from; q <= to; ++q) {
      const std::size_t lane = slot->count++;
      const glm::dvec3 p = r.position(q);
      for (int a = 0; a < 3; ++a) slot->pos[a][lane] = float(p[a]);
      slot->level[lane] = kernelLevel;
      slot->hasNormal[lane] = 0;
    }
    const int count = int(to - from + 1);
    work += std::size_t(count);
    state.segmentOpen = !proto.plain;
    Event* previous = sc.events.empty() ? nullptr : &sc.events.back();
    if (previous && previous->kind == Event::kSamples && previous->slot == slotIndex &&
        previous->lane + previous->count == first && continuesEvent(*previous, from, proto)) {
      previous->count += count;
    } else {
      Event e = proto;
      e.k = from;
      e.slot = slotIndex;
      e.lane = first;
      e.count = count;
      pushEvent(state, sc, e);
    }
  };
  const bool bulk = slot && !perSampleDrawn && pendingCut < 0 && j <= end && work < budget;
  // Inside a contributing macrocell, a sample whose trilinear cell interpolates only values
  // where the transfer function is zero has opacity exactly 0 (StepCache::sampleBits): like a
  // skipped cell's, it adds nothing and is not classified (addNothing keeps its place for the
  // termination test). The others go to the kernel, a run of consecutive ones at a time. In a
  // block whose cells are all live the test would find one run: the piece goes as a whole.
  if (bulk && proto.plain && f.sampleBits && f.sampleSkippable[o] &&
      !f.sampleBits->blockAllLive(piece.blockLevel, piece.cellCoordinate)) {
    while (j <= end && work < budget) {
      if (!state.liveKnown || j < state.liveFrom || j - state.liveFrom >= 64) {
        // Points past the piece (or the ray) have positions too: the kernel would clamp them.
        state.live = liveSamples(liveQuery(f, r), j, 64);
        state.liveFrom = j;
        state.liveKnown = true;
      }
      const int offset = int(j - state.liveFrom);
      const int count = int(std::min<long>(end - j + 1, 64 - offset));
      std::uint64_t live = state.live >> offset;
      if (count < 64) live &= (std::uint64_t(1) << count) - 1;
      long next = j;  // the first sample of the run not yet accounted for
      while (live != 0) {
        // The next run of consecutive live samples: from bit `first`, `length` of them.
        const int first = __builtin_ctzll(live);
        const std::uint64_t fromFirst = live >> first;
        const int length = ~fromFirst == 0 ? 64 - first : __builtin_ctzll(~fromFirst);
        const long from = j + first;
        const long to = std::min(from + length - 1, from + long(budget - work) - 1);
        if (from > next) {
          state.pendingSkipped += std::uint32_t(from - next);
          addNothing(next, from - 1);
        }
        pushRun(from, to);
        next = to + 1;
        if (work >= budget) return next;
        live = first + length >= 64 ? 0 : live & (~std::uint64_t(0) << (first + length));
      }
      const long runEnd = j + count - 1;
      if (runEnd >= next) {
        state.pendingSkipped += std::uint32_t(runEnd - next + 1);
        addNothing(next, runEnd);
      }
      j = runEnd + 1;
    }
    return j;
  }
  if (bulk) {
    const long last = std::min(end, j + long(budget - work) - 1);
    pushRun(j, last);
    return last + 1;
  }
  // Sample q is drawn: its event (or the continuation of the last one) and its lane.
  auto emitSample = [&](long q, bool hasNormal, const glm::vec3& normal) {
    state.segmentOpen = !proto.plain;
    Event* previous = sc.events.empty() ? nullptr : &sc.events.back();
    if (!slot) {
      Event e = proto;
      e.k = q;
      pushEvent(state, sc, e);
      return;
    }
    const int lane = slot->push(r.position(q), kernelLevel);
    if (hasNormal) {
      for (int a = 0; a < 3; ++a) slot->normal[a][lane] = normal[a];
      slot->hasNormal[lane] = 1;
    }
    ++work;
    if (previous && previous->kind == Event::kSamples && previous->slot == slotIndex &&
        previous->lane + previous->count == lane && continuesEvent(*previous, q, proto)) {
      ++previous->count;
      return;
    }
    Event e = proto;
    e.k = q;
    e.slot = slotIndex;
    e.lane = lane;
    pushEvent(state, sc, e);
  };
  // The first sample looked at consumes a pending cut, drawn or not; only a drawn one takes
  // its countersink normal.
  glm::vec3 normal(0.0f);
  bool hasNormal = false;
  const long firstK = j;
  if (pendingCut >= 0 && j <= end && work < budget) {
    if (mode == CompositingMode::MimpConical && f.levelOf[o] < pendingCut) {
      normal = glm::vec3(countersinkNormal(*f.scene, f.frame, *f.maps, pendingCut, x, y));
      hasNormal = true;
    }
    pendingCut = -1;
  }
  if (!perSampleDrawn) {
    for (; j <= end && work < budget; ++j) emitSample(j, hasNormal && j == firstK, normal);
    return j;
  }
  // Screen door, thinning: which samples are drawn, a run of them at a time (drawnSamples is
  // `drawn` for every sample; every sample of a piece has its nearest voxel in the piece's cell,
  // so inside the grid).
  const DrawnQuery query = drawnQuery(f, o, r, walker.dims(), rule.level);
  std::int64_t drawnK[kDrawnRunCapacity + 16];
  while (j <= end && work < budget) {
    const int count = int(std::min<long>(end - j + 1, kDrawnRunCapacity));
    const int n = query.thresholds ? drawnSamples(query, j, count, drawnK) : 0;
    j += count;
    for (int i = 0; i < n; ++i) {
      const long q = long(drawnK[i]);
      emitSample(q, hasNormal && q == firstK, normal);
      if (work >= budget) return q + 1;
    }
  }
  return j;
}

// From a piece of a bottom-level object inside the cut zone (the ray's lattice indices before
// `zoneEnd`, where every bottom-level sample is cut), the walk goes on over the upper grid, where
// the bottom level owns nothing, until the next sample of a level above it or the zone's end, and
// then on the frame's grid from there. Returns where it goes on. Every sample it passes is cut or
// has no owner: in the full walk they give cut events only, which end the pending segment and
// leave the cut level for the next sample's countersink normal, what the caller's one cut event
// does (docs/fast.md, "Cut zones").
long walkPastCutZoneGap(const Frame& f, LatticeWalker& walker, long zoneEnd) {
  walker.switchContext(f.upperWalk);
  long resume = zoneEnd;
  Piece p;
  while (walker.next(p) && p.k0 < zoneEnd)
    if (f.levelOf[p.owner] != 0) {
      resume = p.k0;
      break;
    }
  walker.switchContext(f.walk);
  walker.restartAt(resume);
  return resume;
}

void setRayLights(const Frame& f, const Ray& ray, RayLights& out) {
  const glm::dvec3 v = -ray.direction;
  const auto& lights = f.scene->lights;
  out.count = int(lights.size());
  for (int l = 0; l < out.count; ++l) {
    const glm::dvec3 dir = lights[l].headlight ? v : -glm::normalize(lights[l].direction);
    const glm::dvec3 half = glm::normalize(dir + v);
    for (int c = 0; c < 3; ++c) {
      out.direction[l][c] = float(dir[c]);
      out.halfway[l][c] = float(half[c]);
      out.colour[l][c] = lights[l].colour[c];
    }
  }
}

// The kernel work of the next chunk. Samples classified past early termination are wasted, and
// so are lanes padded up to a vector: where the last chunk's `work` samples took the
// transmittance from `before` to `after`, assume the same loss per sample and ask for what
// should reach the threshold (a quarter more, in whole vectors), but never more than double
// (opacity tends to rise faster as a ray goes in); where nothing was lost yet, double. Only how
// much is classified ahead depends on this, never what is composited.
std::size_t nextChunk(std::size_t chunk, std::size_t work, double before, double after,
                      double threshold) {
  const double stopAt = 1.0 - threshold;
  if (work == 0 || !(after < before) || !(after > stopAt) || !(before > 0.0))
    return std::min<std::size_t>(chunk * 2, kMaxChunk);
  const double perSample = std::log(after / before) / double(work);  // < 0
  const double wanted = std::log(stopAt / after) / perSample * 1.25;
  const std::size_t doubled = std::min<std::size_t>(chunk * 2, kMaxChunk);
  if (!(wanted < double(doubled))) return doubled;
  const std::size_t lanes = std::size_t(wanted) + kMaxLanes;
  return std::max<std::size_t>(lanes / kMaxLanes * kMaxLanes, kMaxLanes);
}

PixelResult renderPixel(const Frame& f, int x, int y, const TileCrossings& crossings, Scratch& sc) {
  PixelResult none;
  const Ray ray = f.rays(x, y);
  LatticeWalker walker(f.walk, ray, false, crossings.at(x, y));
  if (walker.empty()) return none;
  // Outside the live region every sample adds nothing: a ray that cannot meet it is left out,
  // and the others are walked over its lattice range only (the skipped count takes the rest).
  long clipEnd = walker.ray().last;
  if (f.live.active) {
    const LatticeRay& r = walker.ray();
    long k0 = 0, k1 = -1;
    if (!f.live.any || !(f.live.mask.empty() || f.live.mask[std::size_t(y) * f.frame.width + x]) ||
        !latticeRangeInBox(r, f.live.lo, f.live.hi, k0, k1)) {
      none.skipped = std::uint64_t(r.last - r.first + 1);
      return none;
    }
    none.skipped = std::uint64_t(k0 - r.first);
    walker.skipTo(k0);
    clipEnd = k1;
  }
  if (!sc.allocated) {
    for (Slot& slot : sc.slots) slot.allocate(kMaxChunk + kMaxLanes);
    sc.allocated = true;
  }
  setRayLights(f, ray, sc.lights);
  const LatticeRay& lr = walker.ray();
  Compositor comp(f, ray);
  comp.result.skipped = none.skipped;
  WalkState state;
  double& occludingUntil = state.occludingUntil;
  if (f.frame.mode == CompositingMode::Vpimc && f.maps && f.maps->topLevel > 0)
    occludingUntil = f.maps->front[f.maps->topLevel].at(x, y);
  // The cut zone: the lattice indices before the first at the deepest cut above the bottom
  // level, where every sample of the bottom level is cut.
  long cutZoneEnd = lr.first;
  if (f.cutZoneWalk) {
    const double cut = ruleThreshold(f, x, y, f.bottomObjects.front());
    if (cut > -kInf) cutZoneEnd = firstAtDepth(lr, lr.first, lr.last, cut);
  }
  std::size_t chunk = 16;
  Piece piece;
  long k = 0;
  bool havePiece = false, ended = false, clippedHere = false;
  std::uint64_t pastLiveRegion = 0;  // skipped as well, once the ray gets there
  // The ray's samples after lattice index `at`: every index up to the slab's last, which has no
  // nearest voxel when it lies on the grid box's far face (the reference has no sample there).
  auto terminateAt = [&](long at) {
    comp.result.terminated = true;
    std::array<int, 3> ijk{};
    const long unreached = lr.last - at - (walker.voxelOf(lr.last, ijk) ? 0 : 1);
    comp.result.afterTermination = std::uint64_t(std::max(0L, unreached));
  };
  while (!ended) {
    // Phase A: events up to a chunk of kernel work (nothing here depends on compositing).
    sc.events.clear();
    sc.slotCount = 0;
    std::size_t work = 0;
    while (work < chunk) {
      if (!havePiece || k > piece.k1) {
        if (!walker.next(piece)) {
          ended = true;
          break;
        }
        if (piece.k0 > clipEnd) {  // past the live region: the rest adds nothing
          pastLiveRegion = std::uint64_t(lr.last - piece.k0 + 1);
          ended = clippedHere = havePiece = true;
          k = piece.k0;
          break;
        }
        if (piece.k0 < cutZoneEnd && f.levelOf[piece.owner] == 0) {
          const long resume = walkPastCutZoneGap(f, walker, cutZoneEnd);
          Event cut;
          cut.kind = Event::kCut;
          pushEvent(state, sc, cut);
          state.segmentOpen = false;
          // The level that cuts the stretch's last sample (only the slab clip's margin at the
          // ray's far end lies outside the grid; piece.k0 is inside).
          long last = resume - 1;
          std::array<int, 3> ijk{};
          while (last > piece.k0 && !walker.voxelOf(last, ijk)) --last;
          state.pendingCut = sampleRule(f, x, y, piece.owner, lr.depth(last)).cutBy;
          havePiece = false;
          continue;
        }
        havePiece = true;
        k = piece.k0;
      }
      const long from = k;
      k = emitEvents(f, x, y, walker, piece, k, chunk, state, sc, work);
      if (k == from) break;  // every slot taken: classify this chunk, then go on from k
    }
    // Phase B: classification by the SIMD kernel, per object.
    runKernels(f, sc);
    const double transmittanceBefore = 1.0 - comp.result.colour.a;
    // Phase C: compositing in ray order, early termination after the sample that reaches it.
    for (const Event& e : sc.events) {
      comp.result.skipped += e.skipped;
      if (e.kind == Event::kCut) {
        comp.flush();
        continue;
      }
      const Slot* slot = e.slot >= 0 ? &sc.slots[e.slot] : nullptr;
      const int count = e.kind == Event::kSamples ? e.count : 1;
      if (e.kind == Event::kSamples && e.plain && slot && count > 1) {
        const long stop = comp.addPlainRun(e, *slot, lr, occludingUntil);
        if (stop >= 0) {
          terminateAt(stop);
          return comp.result;
        }
        continue;
      }
      for (int i = 0; i < count; ++i) {
        if (e.occluding && comp.occluderOpaque()) break;  // the occluding part has terminated
        comp.add(e, slot, e.lane + i);
        if (comp.opaque() && lr.depth(e.k + i) >= occludingUntil) {
          // A run that adds nothing stops where the reference's per-sample test would: its
          // first tested sample at or past the front depth (the opacity does not change in it).
          terminateAt(e.kind != Event::kEmpty || e.single
                          ? e.k + i
                          : firstAtDepth(lr, e.first, e.k, occludingUntil));
          comp.flush();
          return comp.result;
        }
      }
    }
    // Past the live region every sample adds nothing, but the first of them still ends an open
    // segment and every one is tested for termination: where that could stop the ray (VPImC's
    // rays opaque before the front depth, or a pending segment), the walk goes on unclipped, so
    // that the ray stops, and counts, as the reference's does.
    if (clippedHere && (comp.opaque() || comp.segmentPending()) &&
        lr.depth(lr.last) >= occludingUntil) {
      ended = clippedHere = false;
      clipEnd = lr.last;
      pastLiveRegion = 0;
      continue;
    }
    state.occluderDone = comp.occluderOpaque();
    chunk = nextChunk(chunk, work, transmittanceBefore, 1.0 - comp.result.colour.a,
                      f.scene->render.earlyTermination);
  }
  comp.result.skipped += state.pendingSkipped + pastLiveRegion;
  comp.flush();
  return comp.result;
}

class FastRenderer final : public Renderer {
 public:
  FastRenderer(std::shared_ptr<const Scene> scene, const FastOptions& options)
      : scene_(std::move(scene)), options_(options), cache_(*scene_) {
    validateScene(*scene_);
    if (scene_->lights.size() > std::size_t(kMaxLights))
      throw RenderError("the fast backend shades with at most " + std::to_string(kMaxLights) +
                        " lights; the scene has " + std::to_string(scene_->lights.size()));
    if (scene_->objects.size() >= kMixedCell)
      throw RenderError("the fast backend renders at most 65533 objects");
    // Padded float copies and macrocells of every field some object renders, every step.
    fields_.resize(scene_->volumes.size());
    for (const Object& obj : scene_->objects) {
      const int v = obj.appearance.field;
      if (v < 0 || !fields_[v].empty()) continue;
      for (const auto& step : scene_->volumes[v].steps) fields_[v].push_back(makeFieldData(*step));
    }
    for (const Object& obj : scene_->objects)
      tfs_.push_back(makeTransferData(obj.appearance.transferFunction));
    for (const Object& obj : scene_->objects) {
      const int p = obj.sparseness.screenDoorPeriod;
      if (obj.sparseness.scheme == SparsenessScheme::ScreenDoor && p > 0 && !screenDoor_.count(p))
        screenDoor_[p] = makeScreenDoorTable(p);
    }
  }
  const char* backend() const override { return "fast"; }

  RenderResult render(const FrameRequest& request) override {
    // One frame at a time: the proxy tracer's scene belongs to the frame being rendered.
    std::lock_guard frameLock(frameMutex_);
    const auto start = std::chrono::steady_clock::now();
    const Scene& scene = *scene_;
    Frame f;
    f.scene = &scene;
    f.frame = resolveFrame(scene, request);
    f.rays = PixelRays(f.frame.camera, f.frame.width, f.frame.height);
    f.grid = scene.grid();
    f.worldToIndex = f.grid.worldToIndex();
    f.skipping = options_.emptySpaceSkipping;
    f.kernelPasses = options_.kernelPasses;
    const int n = int(scene.objects.size()), w = f.frame.width, h = f.frame.height;
    f.priority = scene.ownershipOrder();
    f.rankOf.resize(n);
    for (int r = 0; r < n; ++r) f.rankOf[f.priority[r]] = r;
    f.proxyMeshes.resize(n);
    for (int o : f.priority)
      if (const auto* proxy = std::get_if<ProxyRegion>(&scene.objects[o].region)) {
        f.proxyMeshes[o] = proxy->mesh.transformed(proxy->transformAt(f.frame.time));
        if (!f.proxyMeshes[o].empty()) f.proxies.push_back(o);
      }
    for (const Object& object : scene.objects) f.levels.push_back(object.importance);
    std::sort(f.levels.begin(), f.levels.end());
    f.levels.erase(std::unique(f.levels.begin(), f.levels.end()), f.levels.end());
    for (const Object& object : scene.objects)
      f.levelOf.push_back(
          int(std::lower_bound(f.levels.begin(), f.levels.end(), object.importance) -
              f.levels.begin()));
    f.walk.dims = f.grid.dims;
    f.walk.cells = macrocellCounts(f.grid.dims);
    f.walk.worldToIndex = f.worldToIndex;
    f.walk.dt = f.frame.sampleDistance;
    f.walk.forward = f.frame.camera.forward();
    const OwnerVolume& owners = cache_.owners(f.frame.step, f.priority);
    f.walk.owners = owners.wide.empty() ? nullptr : owners.wide.data();
    f.walk.narrowOwners = owners.narrow.empty() ? nullptr : owners.narrow.data();
    f.walk.cellOwners = cache_.cellOwners(f.frame.step, f.priority).data();
    f.walk.rankOf = f.rankOf;
    f.walk.objectCount = n;
    f.walk.proxies = f.proxies;
    f.walk.proxyMeshes = &f.proxyMeshes;
    f.walk.proxyBoxes.clear();
    for (int o : f.proxies) {
      std::array<glm::dvec3, 2> box{glm::dvec3(kInf), glm::dvec3(-kInf)};
      for (const glm::dvec3& v : f.proxyMeshes[o].vertices) {
        box[0] = glm::min(box[0], v);
        box[1] = glm::max(box[1], v);
      }
      f.walk.proxyBoxes.push_back(box);
    }
    if (options_.embreeProxies && !f.proxies.empty()) {
      std::vector<const TriangleMesh*> meshes;
      std::vector<double> key;
      for (int o : f.proxies) {
        meshes.push_back(&f.proxyMeshes[o]);
        const glm::dmat4 m =
            std::get<ProxyRegion>(scene.objects[o].region).transformAt(f.frame.time);
        for (int c = 0; c < 4; ++c)
          for (int r = 0; r < 4; ++r) key.push_back(m[c][r]);
      }
      tracer_.prepare(meshes, key);
      f.walk.tracer = &tracer_;
    }
    const glm::dmat3 g2w = glm::transpose(glm::inverse(glm::dmat3(f.grid.indexToWorld)));
    f.field.assign(n, nullptr);
    f.contributes.assign(n, nullptr);
    f.thinning.assign(n, nullptr);
    f.screenDoor.assign(n, nullptr);
    f.params.resize(n);
    for (int o = 0; o < n; ++o) {
      const Object& obj = scene.objects[o];
      ClassifyParams& p = f.params[o];
      if (obj.appearance.field >= 0) {
        const auto& steps = fields_[obj.appearance.field];
        f.field[o] = &steps[steps.size() == 1 ? 0 : f.frame.step];
        p.field = f.field[o]->view;
        if (!obj.appearance.transferFunction.empty())
          f.contributes[o] =
              &cache_.contributes(o, steps.size() == 1 ? 0 : f.frame.step, *f.field[o]);
      }
      p.tf = tfs_[o].table;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) p.gradientToWorld[3 * r + c] = float(g2w[c][r]);
      p.opacityExponent = float(f.frame.sampleDistance / f.frame.opacityUnitDistance);
      p.opacityScheme = obj.sparseness.scheme == SparsenessScheme::Opacity;
      p.saturation = obj.sparseness.saturation;
      const ShadingSettings& sh = scene.render.shading;
      p.ambient = sh.ambient;
      p.diffuse = sh.diffuse;
      p.specular = sh.specular;
      p.shininess = sh.shininess;
      if (obj.sparseness.scheme == SparsenessScheme::Thinning)
        f.thinning[o] = &cache_.thinning(o, f.frame.step, f.priority);
      if (obj.sparseness.scheme == SparsenessScheme::ScreenDoor)
        f.screenDoor[o] = &screenDoor_.at(obj.sparseness.screenDoorPeriod);
    }

    // Inside contributing macrocells, the trilinear cells whose values the skippable objects'
    // transfer functions all map to opacity 0 (StepCache::sampleBits).
    f.sampleBits = nullptr;
    f.sampleSkippable.assign(n, 0);
    if (f.skipping && options_.sampleSkipping) {
      std::vector<StepCache::Covered> covered;
      bool varying = false;
      for (int o = 0; o < n; ++o) {
        if (!f.contributes[o]) continue;
        const FieldView& v = f.field[o]->view;
        bool zeroSomewhere = false;
        for (const ControlPoint& p : scene.objects[o].appearance.transferFunction.points())
          zeroSomewhere = zeroSomewhere || p.rgba.a == 0.0f;
        // Every cell of an object whose opacity is nowhere 0 would stay live for all objects.
        if (!zeroSomewhere || v.dims[0] != f.walk.dims[0] || v.dims[1] != f.walk.dims[1] ||
            v.dims[2] != f.walk.dims[2])
          continue;
        covered.push_back({o, f.field[o], f.contributes[o]});
        f.sampleSkippable[o] = 1;
        varying = varying || fields_[scene.objects[o].appearance.field].size() > 1;
      }
      if (!covered.empty()) f.sampleBits = &cache_.sampleBits(varying ? f.frame.step : 0, covered);
    }

    // Non-DVR segments cannot skip by opacity (MIP, x-ray and contour read more than it), but a
    // sample that reads only +0 voxels has value, gradient and opacity exactly 0.
    f.zeroBlocks.assign(n, nullptr);
    if (f.skipping && options_.sampleSkipping)
      for (int o = 0; o < n; ++o) {
        const Object& obj = scene.objects[o];
        if (!f.field[o] || (obj.appearance.style == LocalStyle::Dvr &&
                            obj.sparseness.scheme != SparsenessScheme::Style))
          continue;
        const FieldView& v = f.field[o]->view;
        if (v.dims[0] != f.walk.dims[0] || v.dims[1] != f.walk.dims[1] ||
            v.dims[2] != f.walk.dims[2] || !opacityZeroAtZero(obj.appearance.transferFunction))
          continue;
        const int volume = obj.appearance.field;
        f.zeroBlocks[o] =
            &cache_.zeroBlocks(volume, fields_[volume].size() > 1 ? f.frame.step : 0, *f.field[o]);
      }

    // Blocks of agreeing macrocells are crossed in one step. A proxy can own part of a block of
    // one voxel owner, so with proxies the walk goes cell by cell.
    f.pyramid = buildCellPyramid(
        f.walk.cells, f.walk.cellOwners,
        f.skipping ? f.contributes : std::vector<const std::vector<std::uint8_t>*>(n, nullptr),
        f.proxies.empty());
    f.walk.pyramid = &f.pyramid;
    if (options_.liveRegionClip) f.live = liveRegion(f);
    f.footprintWalk = f.walk;
    f.ownerPyramid = buildCellPyramid(f.walk.cells, f.walk.cellOwners,
                                      std::vector<const std::vector<std::uint8_t>*>(n, nullptr),
                                      f.proxies.empty());
    f.footprintWalk.pyramid = &f.ownerPyramid;
    // Only first and last depths of the lowest level's objects are unused (AOVs aside), and
    // proxies could own samples of "no owner" cells, which the kept-owner grid cannot say.
    f.upperWalkUsable =
        !request.auxiliaryOutputs && f.proxies.empty() && f.frame.mode != CompositingMode::Dvr;
    if (f.upperWalkUsable) {
      std::vector<std::uint8_t> keep(n, 0);
      for (int o = 0; o < n; ++o) {
        keep[o] = f.levelOf[o] > 0 ? 1 : 0;
        if (!keep[o]) f.bottomObjects.push_back(o);
      }
      f.upperWalk = f.walk;
      f.upperWalk.cellOwners = cache_.keptCellOwners(f.frame.step, f.priority, keep).data();
      f.upperPyramid =
          buildCellPyramid(f.walk.cells, f.upperWalk.cellOwners,
                           std::vector<const std::vector<std::uint8_t>*>(n, nullptr), true);
      f.upperWalk.pyramid = &f.upperPyramid;
      // Where a cut stretch ends, the next sample's countersink refers to the last cut
      // sample's level: with two levels always the focus's; with more, the level that cuts the
      // stretch's last sample, which is a bottom-level sample when every voxel has an owner
      // (a rest object takes what no other does).
      const bool everyVoxelOwned =
          std::any_of(scene.objects.begin(), scene.objects.end(),
                      [](const Object& object) { return object.isRest(); });
      f.cutZoneWalk = options_.cutZoneWalk && (f.levels.size() == 2 || everyVoxelOwned) &&
                      (f.frame.mode == CompositingMode::MimpCylindrical ||
                       f.frame.mode == CompositingMode::MimpConical);
    }
    if (f.frame.mode != CompositingMode::Dvr || request.auxiliaryOutputs) {  // the footprint pass
      const std::vector<CellBox>& boxes = cache_.ownerBoxes(f.frame.step, f.priority);
      f.ownerCells = &boxes;
      f.extent.assign(n, Frame::Extent::Unbounded);
      f.boxLo.assign(n, glm::dvec3(0.0));
      f.boxHi.assign(n, glm::dvec3(0.0));
      for (int o = 0; o < n; ++o) {
        if (std::holds_alternative<ProxyRegion>(scene.objects[o].region)) continue;
        if (!boxes[o].any) {
          f.extent[o] = Frame::Extent::Absent;
          continue;
        }
        f.extent[o] = Frame::Extent::Box;
        cellRangeBox(boxes[o].lo, boxes[o].hi, f.grid.dims, f.boxLo[o], f.boxHi[o]);
      }
      if (options_.embreeRegionHulls) {
        const std::size_t cells = std::size_t(f.walk.cells[0]) * f.walk.cells[1] * f.walk.cells[2];
        std::vector<std::uint8_t> hulled(n, 0);
        bool any = false;
        for (int o = 0; o < n; ++o) {
          hulled[o] = f.extent[o] == Frame::Extent::Box && 2 * boxes[o].cells.size() <= cells;
          any = any || hulled[o];
        }
        if (any) {
          hulls_.prepare(f.frame.step, f.grid, owners, boxes, hulled);
          if (hulls_.hullCount() > 0) f.hulls = &hulls_;
        }
      }
    }

    RenderResult result;
    // TBB runs at most as many threads as the process may use CPUs, and asked for more it prints
    // a warning on stderr; the image does not depend on the count.
    tbb::task_arena arena(std::clamp(f.frame.threads, 1, tbb::info::default_concurrency()));
    const bool vpimc = f.frame.mode == CompositingMode::Vpimc;
    const bool needMaps = f.frame.mode != CompositingMode::Dvr || request.auxiliaryOutputs;
    ImportanceMaps maps;
    double footprintMs = 0.0;
    result.image = Image(w, h);
    // Only VPImC keeps a ray's occluders past its tile: Eq. 3's correction needs the average
    // occluder opacity of the whole image first (docs/model.md 8.5). The rest's colour waits in
    // the image, the occluders' premultiplied RGBA here, both rounded to float (16 B per pixel;
    // the ray composites in double, docs/fast.md "Tolerances"). Kept across frames (render()
    // holds frameMutex_): a fresh buffer per frame costs page faults.
    std::vector<glm::vec4>& occluders = vpimcOccluders_;
    if (vpimc)
      occluders.resize(std::size_t(w) * h);  // every element is assigned below
    else
      std::vector<glm::vec4>().swap(occluders);  // 16 B/pixel that no other mode needs
    tbb::enumerable_thread_specific<Scratch> scratch;
    arena.execute([&] {
      if (needMaps) {
        const auto footprintStart = std::chrono::steady_clock::now();
        MapNeeds needs = mapNeeds(f.frame.mode, request.auxiliaryOutputs);
        if (!options_.greatestLastDepthSearch && needs.depths) needs.lastDepths = true;
        if (!options_.settleCoverage) needs.coverage = true;
        maps = computeImportanceMaps(scene, f.frame, f.levels, f.levelOf, traceFootprints(f, needs),
                                     needs);
        footprintMs = msSince(footprintStart);
        if (f.frame.mode != CompositingMode::Dvr) f.maps = &maps;
      }
      const int tilesX = (w + kTile - 1) / kTile, tilesY = (h + kTile - 1) / kTile;
      parallelFor(0, tilesX * tilesY, [&](int tile) {
        Scratch& sc = scratch.local();
        const int x0 = (tile % tilesX) * kTile, y0 = (tile / tilesX) * kTile;
        const TileCrossings crossings(f, x0, y0);
        for (int y = y0; y < std::min(h, y0 + kTile); ++y)
          for (int x = x0; x < std::min(w, x0 + kTile); ++x) {
            const PixelResult p = renderPixel(f, x, y, crossings, sc);
            sc.counts.classified += p.classified;
            sc.counts.skipped += p.skipped;
            sc.counts.terminated += p.terminated ? 1 : 0;
            sc.counts.afterTermination += p.afterTermination;
            result.image.at(x, y) = glm::vec4(p.colour);
            if (vpimc) occluders[std::size_t(y) * w + x] = glm::vec4(p.occluder);
          }
      });
    });
    for (const Scratch& sc : scratch) {
      result.stats.samples += sc.counts.classified;
      result.stats.samplesSkipped += sc.counts.skipped;
      result.stats.raysTerminatedEarly += sc.counts.terminated;
      result.stats.samplesAfterTermination += sc.counts.afterTermination;
    }

    const bool alphaAovs = vpimc && request.auxiliaryOutputs;
    Plane before(alphaAovs ? w : 0, alphaAovs ? h : 0), after(before);
    if (vpimc) {
      const Correction vc = visibilityCorrection(f, maps, occluders);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const glm::vec4& occluder = occluders[std::size_t(y) * w + x];
          const glm::dvec4 occ = correctOccluder(vc, maps, f, x, y, glm::dvec4(occluder));
          if (alphaAovs) {
            before.at(x, y) = occluder.a;
            after.at(x, y) = float(occ.a);
          }
          glm::vec4& pixel = result.image.at(x, y);
          pixel = glm::vec4(occ + (1.0 - occ.a) * glm::dvec4(pixel));
        }
    }
    result.stats.backend = "fast";
    result.stats.rays = std::uint64_t(w) * h;
    result.stats.footprintMilliseconds = footprintMs;
    if (request.auxiliaryOutputs) result.aovs = auxiliaryOutputs(f, maps, vpimc, before, after);
    result.stats.milliseconds = msSince(start);
    return result;
  }

 private:
  // Eq. 3 (docs/model.md 8.5), summed in raster order so it does not depend on scheduling.
  struct Correction {
    double factor = 1.0;
  };
  static Correction visibilityCorrection(const Frame& f, const ImportanceMaps& m,
                                         const std::vector<glm::vec4>& occluders) {
    Correction vc;
    if (m.topLevel <= 0) return vc;
    const int w = f.frame.width, h = f.frame.height;
    double alphaSum = 0.0, levelSum = 0.0;
    long count = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (m.levelCoverage[m.topLevel].at(x, y) == 0.0f) continue;
        alphaSum += double(occluders[std::size_t(y) * w + x].a);
        levelSum += 1.0 - focusLevel(f, m, x, y);
        ++count;
      }
    if (count == 0) return vc;
    const double averageOpacity = alphaSum / count, desiredLevel = levelSum / count;
    if (averageOpacity > 0.0) vc.factor = desiredLevel / averageOpacity;
    return vc;
  }
  static double focusLevel(const Frame& f, const ImportanceMaps& m, int x, int y) {
    double s = 0.0;
    for (int o = 0; o < int(f.scene->objects.size()); ++o)
      if (f.levelOf[o] == m.topLevel) s += m.level[o].at(x, y);
    return s;
  }
  static glm::dvec4 correctOccluder(const Correction& vc, const ImportanceMaps& m, const Frame& f,
                                    int x, int y, const glm::dvec4& occ) {
    if (occ.a <= 0.0 || m.topLevel <= 0) return occ;
    double weight = 0.0;
    for (int o = 0; o < int(f.scene->objects.size()); ++o)
      if (f.levelOf[o] == m.topLevel) weight += m.smoothed[o].at(x, y);
    if (m.levelCoverage[m.topLevel].at(x, y) != 0.0f) weight = 1.0;
    weight = std::min(weight, 1.0);
    const double factor = 1.0 + (vc.factor - 1.0) * weight;
    const double alpha = std::min(1.0, occ.a * factor);
    glm::dvec3 colour = glm::dvec3(occ) * (alpha / occ.a);
    colour = glm::min(colour, glm::dvec3(alpha));
    return glm::dvec4(colour, alpha);
  }
  static std::vector<Channel> auxiliaryOutputs(const Frame& f, const ImportanceMaps& m, bool vpimc,
                                               const Plane& before, const Plane& after) {
    std::vector<Channel> out;
    auto add = [&](const std::string& name, const Plane& p) {
      out.push_back({name, p.width, p.height, p.values});
    };
    for (int o = 0; o < int(f.scene->objects.size()); ++o) {
      const std::string prefix = "footprint." + f.object(o).name + ".";
      add(prefix + "coverage", m.footprints.coverage[o]);
      add(prefix + "first", m.footprints.first[o]);
      add(prefix + "last", m.footprints.last[o]);
      add("sparseness." + f.object(o).name, m.level[o]);
    }
    if (m.topLevel > 0) {
      add("countersink.depth", m.cut[m.topLevel]);
      add("countersink.distance", m.distance[m.topLevel]);
    }
    if (vpimc) {
      add("vpimc.alpha_before", before);
      add("vpimc.alpha_after", after);
    }
    return out;
  }

  std::shared_ptr<const Scene> scene_;
  FastOptions options_;
  StepCache cache_;
  std::vector<std::vector<FieldData>> fields_;  // per volume, per step
  std::vector<TransferData> tfs_;               // per object
  std::map<int, ScreenDoorTable> screenDoor_;   // per period
  ProxyTracer tracer_;
  RegionHulls hulls_;
  std::mutex frameMutex_;
  std::vector<glm::vec4> vpimcOccluders_;
};

}  // namespace

std::unique_ptr<Renderer> makeRenderer(std::shared_ptr<const Scene> scene) {
  return makeRenderer(std::move(scene), FastOptions{});
}

std::unique_ptr<Renderer> makeRenderer(std::shared_ptr<const Scene> scene,
                                       const FastOptions& options) {
  if (!scene) throw RenderError("makeRenderer: no scene");
  if (options.kernelPasses < 1 || options.kernelPasses > 4)
    throw RenderError("FastOptions::kernelPasses must be between 1 and 4, not " +
                      std::to_string(options.kernelPasses));
  return std::make_unique<FastRenderer>(std::move(scene), options);
}

}  // namespace idvr::fast
