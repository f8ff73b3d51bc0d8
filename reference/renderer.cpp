// The reference renderer: footprints and importance maps first, then one plain traversal per
// pixel that applies each sample's rule (docs/model.md 6 "Compositing" and 8.5 "The modes").
#include "idvr/reference/renderer.hpp"

#include "idvr/auxiliary_outputs.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>
#include <mutex>
#include <thread>

#include "idvr/region_mesh.hpp"
#include "idvr/scene_io.hpp"
#include "importance.hpp"
#include "local_styles.hpp"
#include "sparseness.hpp"

namespace idvr::reference {

namespace {

// Thinning orders, computed on first use per (object, time step).
class ThinningCache {
 public:
  const std::vector<double>& ranks(const FrameContext& c, int object) {
    std::lock_guard lock(mutex_);
    auto key = std::pair{object, c.frame.step};
    auto it = cache_.find(key);
    if (it != cache_.end()) return it->second;
    const Object& obj = c.object(object);
    std::vector<double> ranks;
    if (obj.appearance.field >= 0)
      ranks = thinningRanks(c.volume(obj.appearance.field), ownedVoxels(c, object),
                            obj.sparseness.thinningSurfaceFraction);
    return cache_.emplace(key, std::move(ranks)).first->second;
  }

 private:
  // The voxels whose centres belong to the object under the priority rule.
  static std::vector<std::uint8_t> ownedVoxels(const FrameContext& c, int object) {
    std::vector<std::uint8_t> owned(c.grid.voxelCount(), 0), claimed(c.grid.voxelCount(), 0);
    for (int o : c.priority) {
      const VoxelFlags region = regionVoxels(*c.scene, c.object(o).region, c.frame.step);
      for (std::size_t v = 0; v < owned.size(); ++v) {
        if (!region[v] || claimed[v]) continue;
        claimed[v] = 1;
        if (o == object) owned[v] = 1;
      }
      if (o == object) break;
    }
    return owned;
  }
  std::mutex mutex_;
  std::map<std::pair<int, int>, std::vector<double>> cache_;
};

struct PixelResult {
  glm::dvec4 colour{0.0};    // everything but the occluding part (all samples outside VPImC)
  glm::dvec4 occluder{0.0};  // VPImC: the occluding part, composited on its own
  std::uint64_t classified = 0;
  bool terminated = false;
  std::uint64_t afterTermination = 0;  // the ray's samples after the one that ended it
};

// The accumulators of one ray and the pending non-DVR segment of each.
class RayCompositor {
 public:
  RayCompositor(const FrameContext& c, const Ray& ray) : c_(c), ray_(ray) {}

  // Adds a drawn sample of `object` at level S; `occluding` picks the VPImC accumulator.
  void add(const RaySample& s, int object, double level, bool occluding,
           const std::optional<glm::dvec3>& normal) {
    const Object& obj = c_.object(object);
    const bool blended = obj.sparseness.scheme == SparsenessScheme::Style && level < 1.0;
    const LocalStyle dense = obj.appearance.style;
    if (dense == LocalStyle::Dvr && !blended) {
      flush();
      const Classified cl = classifySample(c_, object, s, ray_, level, normal);
      ++result.classified;
      compositeOver(target(occluding), cl.premultiplied);
      return;
    }
    if (!pending_.empty() && (object != object_ || level != level_ || occluding != occluding_))
      flush();
    object_ = object;
    level_ = level;
    occluding_ = occluding;
    pending_.push_back({&s, normal});
  }

  // A sample that a screen door or thinning leaves out still lies in its object, so it ends
  // another object's pending segment: a segment is a run of the ray through one object
  // (docs/model.md 7), whatever the sparseness of the objects it passes.
  void passUndrawn(int object) {
    if (!pending_.empty() && object != object_) flush();
  }

  // Ends the pending segment (a cut-away sample or a change of object ends it).
  void flush() {
    if (pending_.empty()) return;
    const Object& obj = c_.object(object_);
    glm::dvec4 seg;
    if (obj.sparseness.scheme == SparsenessScheme::Style && level_ < 1.0) {
      // Sparse and dense rendering styles (V-D): a level S blends the two segment results.
      const glm::dvec4 dense =
          compositeStyle(obj.appearance.style, c_, object_, pending_, ray_, 1.0, result.classified);
      const glm::dvec4 sparse = compositeStyle(obj.sparseness.sparseStyle, c_, object_, pending_,
                                               ray_, 1.0, result.classified);
      seg = level_ * dense + (1.0 - level_) * sparse;
    } else {
      seg = compositeStyle(obj.appearance.style, c_, object_, pending_, ray_, level_,
                           result.classified);
    }
    compositeOver(target(occluding_), seg);
    pending_.clear();
  }

  bool opaque() const { return result.colour.a >= c_.scene->render.earlyTermination; }
  // VPImC: the occluding part takes no more samples once its own opacity reaches the threshold.
  bool occluderOpaque() const { return result.occluder.a >= c_.scene->render.earlyTermination; }

  PixelResult result;

 private:
  glm::dvec4& target(bool occluding) { return occluding ? result.occluder : result.colour; }
  const FrameContext& c_;
  const Ray& ray_;
  std::vector<SegmentSample> pending_;
  int object_ = -1;
  double level_ = 1.0;
  bool occluding_ = false;
};

class ReferenceRenderer final : public Renderer {
 public:
  explicit ReferenceRenderer(std::shared_ptr<const Scene> scene) : scene_(std::move(scene)) {
    validateScene(*scene_);
  }
  const char* backend() const override { return "reference"; }

  RenderResult render(const FrameRequest& request) override {
    const auto start = std::chrono::steady_clock::now();
    const FrameContext c = makeFrameContext(*scene_, request);
    const int w = c.frame.width, h = c.frame.height;

    const auto footprintStart = std::chrono::steady_clock::now();
    // Plain DVR needs no importance maps unless the footprints are asked for.
    ImportanceMaps maps;
    if (c.frame.mode != CompositingMode::Dvr || request.auxiliaryOutputs)
      maps = computeImportanceMaps(c, traceFootprints(c));
    const double footprintMs = msSince(footprintStart);

    // VPImC needs the occluding part's average accumulated opacity before the final pass.
    const bool vpimc = c.frame.mode == CompositingMode::Vpimc;
    std::vector<PixelResult> pixels(std::size_t(w) * h);
    forEachRow(c, [&](int y) {
      for (int x = 0; x < w; ++x) pixels[std::size_t(y) * w + x] = renderPixel(c, maps, x, y);
    });

    RenderResult result;
    result.image = Image(w, h);
    Plane before(w, h), after(w, h);
    const VisibilityCorrection vc =
        vpimc ? visibilityCorrection(c, maps, pixels) : VisibilityCorrection{};
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const PixelResult& p = pixels[std::size_t(y) * w + x];
        glm::dvec4 colour = p.colour;
        if (vpimc) {
          const glm::dvec4 occ = correctOccluder(vc, maps, c, x, y, p.occluder);
          before.at(x, y) = float(p.occluder.a);
          after.at(x, y) = float(occ.a);
          colour = occ + (1.0 - occ.a) * p.colour;  // global compositing: occluder in front
        }
        result.image.at(x, y) = glm::vec4(colour);
        result.stats.samples += p.classified;
        result.stats.raysTerminatedEarly += p.terminated ? 1 : 0;
        result.stats.samplesAfterTermination += p.afterTermination;
      }
    result.stats.backend = "reference";
    result.stats.rays = std::uint64_t(w) * h;
    result.stats.footprintMilliseconds = footprintMs;
    if (request.auxiliaryOutputs)
      result.aovs =
          auxiliaryChannels(*c.scene, maps, vpimc ? &before : nullptr, vpimc ? &after : nullptr);
    result.stats.milliseconds = msSince(start);
    return result;
  }

 private:
  static double msSince(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
  }

  // A plain parallel loop over rows; each row is independent, so the result does not depend on
  // the thread count.
  template <typename Body>
  static void forEachRow(const FrameContext& c, Body body) {
    const int threads = std::max(1, std::min(c.frame.threads, c.frame.height));
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&, t] {
        for (int y = t; y < c.frame.height; y += threads) body(y);
      });
    for (auto& thread : pool) thread.join();
  }

  PixelResult renderPixel(const FrameContext& c, const ImportanceMaps& maps, int x, int y) {
    const Ray ray = c.frame.camera.ray(x, y, c.frame.width, c.frame.height);
    const std::vector<RaySample> samples = marchRay(c, ray);
    RayCompositor comp(c, ray);
    // Under VPImC the occluding part is composited in front of the rest afterwards, so the rest
    // may only terminate once no occluding sample can follow.
    double occludingUntil = -std::numeric_limits<double>::infinity();
    if (c.frame.mode == CompositingMode::Vpimc && maps.topLevel > 0)
      occludingUntil = maps.front[maps.topLevel].at(x, y);
    int pendingCut = -1;  // the level whose countersink the last skipped sample was in
    for (const RaySample& s : samples) {
      const SampleRule rule = sampleRule(c, maps, x, y, s);
      if (rule.skip) {
        comp.flush();
        pendingCut = rule.cutBy;
        continue;
      }
      std::optional<glm::dvec3> normal;
      // The first sample behind a conical cut is on the cut surface: shade it like a cut.
      if (pendingCut >= 0 && c.frame.mode == CompositingMode::MimpConical &&
          c.levelOf[s.owner] < pendingCut)
        normal = countersinkNormal(c, maps, pendingCut, x, y);
      pendingCut = -1;
      const bool occluding = rule.occluding && c.frame.mode == CompositingMode::Vpimc;
      if (occluding && comp.occluderOpaque()) continue;  // the occluding part has terminated
      if (!drawn(c, s, rule.level)) {
        comp.passUndrawn(s.owner);
        continue;
      }
      // Screen-door and thinning draw the kept voxels densely; the others apply S themselves.
      const SparsenessScheme scheme = c.object(s.owner).sparseness.scheme;
      const double level =
          (scheme == SparsenessScheme::ScreenDoor || scheme == SparsenessScheme::Thinning)
              ? 1.0
              : rule.level;
      comp.add(s, s.owner, level, occluding, normal);
      if (comp.opaque() && s.depth >= occludingUntil) {
        comp.result.terminated = true;
        comp.result.afterTermination = std::uint64_t(samples.data() + samples.size() - &s - 1);
        break;
      }
    }
    comp.flush();
    return comp.result;
  }

  // Screen-door and thinning: whether the sample's voxel is kept at level S.
  bool drawn(const FrameContext& c, const RaySample& s, double level) {
    const Sparseness& sp = c.object(s.owner).sparseness;
    if (level >= 1.0) return true;
    if (sp.scheme == SparsenessScheme::ScreenDoor)
      return screenDoorVisible(s.voxel, sp.screenDoorPeriod, level);
    if (sp.scheme == SparsenessScheme::Thinning) {
      const std::vector<double>& ranks = thinning_.ranks(c, s.owner);
      return !ranks.empty() && ranks[c.volume(0).index(s.voxel[0], s.voxel[1], s.voxel[2])] < level;
    }
    return true;
  }

  // Eq. 3: alpha_new = alpha_accum * S̄ / alpha_avg over the focus footprint, with S̄ the mean
  // share of Eq. 2 below the top level where the paper has S_o (docs/model.md 8.5).
  struct VisibilityCorrection {
    double factor = 1.0;
    double desiredLevel = 1.0;    // S̄
    double averageOpacity = 0.0;  // alpha_avg
  };
  static VisibilityCorrection visibilityCorrection(const FrameContext& c, const ImportanceMaps& m,
                                                   const std::vector<PixelResult>& pixels) {
    VisibilityCorrection vc;
    if (m.topLevel <= 0) return vc;
    const int w = c.frame.width, h = c.frame.height;
    double alphaSum = 0.0, levelSum = 0.0;
    long count = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (m.levelCoverage[m.topLevel].at(x, y) == 0.0f) continue;
        alphaSum += pixels[std::size_t(y) * w + x].occluder.a;
        levelSum += 1.0 - focusLevel(c, m, x, y);
        ++count;
      }
    if (count == 0) return vc;
    vc.averageOpacity = alphaSum / count;
    vc.desiredLevel = levelSum / count;
    if (vc.averageOpacity > 0.0) vc.factor = vc.desiredLevel / vc.averageOpacity;
    return vc;
  }
  // The share of the focus (the top level's objects) in Eq. 2 at a pixel; the occluding context
  // gets the rest, 1 - this.
  static double focusLevel(const FrameContext& c, const ImportanceMaps& m, int x, int y) {
    double s = 0.0;
    for (int o = 0; o < int(c.scene->objects.size()); ++o)
      if (c.levelOf[o] == m.topLevel) s += m.level[o].at(x, y);
    return s;
  }
  static glm::dvec4 correctOccluder(const VisibilityCorrection& vc, const ImportanceMaps& m,
                                    const FrameContext& c, int x, int y, const glm::dvec4& occ) {
    if (occ.a <= 0.0 || m.topLevel <= 0) return occ;
    // Full correction over the focus footprint, fading out over the smoothed footprint's margin.
    double weight = 0.0;
    for (int o = 0; o < int(c.scene->objects.size()); ++o)
      if (c.levelOf[o] == m.topLevel) weight += m.smoothed[o].at(x, y);
    if (m.levelCoverage[m.topLevel].at(x, y) != 0.0f) weight = 1.0;
    weight = std::min(weight, 1.0);
    const double factor = 1.0 + (vc.factor - 1.0) * weight;
    const double alpha = std::min(1.0, occ.a * factor);
    glm::dvec3 colour = glm::dvec3(occ) * (alpha / occ.a);
    colour = glm::min(colour, glm::dvec3(alpha));
    return glm::dvec4(colour, alpha);
  }

  std::shared_ptr<const Scene> scene_;
  ThinningCache thinning_;
};

}  // namespace

std::unique_ptr<Renderer> makeRenderer(std::shared_ptr<const Scene> scene) {
  return std::make_unique<ReferenceRenderer>(std::move(scene));
}

}  // namespace idvr::reference
