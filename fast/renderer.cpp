// The fast renderer: the reference's model (docs/model.md) with a different execution plan
// (docs/fast.md). A frame resolves once what its rays share (the Frame: walk contexts, cell
// pyramids, per-object data, the importance maps of the footprint pass), then renders tiles of
// pixels in parallel under TBB, each ray on its own (ray_pass.cpp), and last applies VPImC's
// image-wide correction (visibility_correction.cpp). Every pixel depends on nothing but its ray.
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
#include "heap_tuning.hpp"
#include "idvr/auxiliary_outputs.hpp"
#include "idvr/error.hpp"
#include "idvr/frame.hpp"
#include "idvr/scene_io.hpp"
#include "importance.hpp"
#include "kernels.hpp"
#include "lattice_walk.hpp"
#include "proxy_tracer.hpp"
#include "ray_pass.hpp"
#include "region_hulls.hpp"
#include "scene_data.hpp"
#include "sparseness.hpp"
#include "visibility_correction.hpp"

namespace idvr::fast {

namespace {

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
    // Views and macrocell ranges of every field some object renders, every step.
    fields_.resize(scene_->volumes.size());
    for (const Object& obj : scene_->objects) {
      const int v = obj.appearance.field;
      if (v < 0 || !fields_[v].empty()) continue;
      for (const auto& step : scene_->volumes[v].steps) fields_[v].push_back(makeFieldData(*step));
    }
    for (const Object& obj : scene_->objects)
      tfs_.push_back(makeTransferData(obj.appearance.transferFunction));
    auto varies = [&](int volume) { return scene_->volumes[std::size_t(volume)].steps.size() > 1; };
    for (const Object& obj : scene_->objects) {
      if (const auto* labels = std::get_if<LabelRegion>(&obj.region))
        ownersVary_ = ownersVary_ || varies(labels->volume);
      if (const auto* ranges = std::get_if<ValueRangeRegion>(&obj.region))
        for (const ValueRange& range : ranges->ranges)
          ownersVary_ = ownersVary_ || varies(range.volume);
      if (const auto* proxy = std::get_if<ProxyRegion>(&obj.region))
        proxiesMove_ = proxiesMove_ || proxy->keyframes.size() > 1;
    }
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
    retainRecentSteps(f.frame.step);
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
    // The owners, and what derives from them (cell owners, owner boxes, hulls), differ between
    // steps only where a label or value-range region reads a volume of more than one step;
    // otherwise every step's are step 0's (proxies own samples per frame, not in the owners).
    const int ownerStep = ownersVary_ ? f.frame.step : 0;
    const OwnerVolume& owners = cache_.owners(ownerStep, f.priority);
    f.walk.owners = &owners;
    f.walk.cellOwners = cache_.cellOwners(ownerStep, f.priority).data();
    f.walk.rankOf = f.rankOf;
    f.walk.objectCount = n;
    f.walk.proxies = f.proxies;
    f.walk.proxyMeshes = &f.proxyMeshes;
    f.walk.proxyBoxes.clear();
    for (int o : f.proxies) f.walk.proxyBoxes.push_back(f.proxyMeshes[o].bounds());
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
      p.shadingFadeInverse =
          f.field[o] && f.field[o]->shadingFade > 0.0 ? float(1.0 / f.field[o]->shadingFade) : 0.0f;
      if (obj.sparseness.scheme == SparsenessScheme::Thinning) {
        // The order reads the object's field at the step and the voxels it owns there, proxies
        // placed at the step's time: step 0's at every step when none of them varies.
        const bool fieldVaries =
            obj.appearance.field >= 0 && fields_[obj.appearance.field].size() > 1;
        const bool varies = fieldVaries || ownersVary_ || proxiesMove_;
        f.thinning[o] = &cache_.thinning(o, varies ? f.frame.step : 0, f.priority);
      }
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
      f.upperWalk.cellOwners = cache_.keptCellOwners(ownerStep, f.priority, keep).data();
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
      const std::vector<CellBox>& boxes = cache_.ownerBoxes(ownerStep, f.priority);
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
          hulls_.prepare(ownerStep, f.grid, owners, boxes, hulled);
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
        if (!request.auxiliaryOutputs) releaseUnreadMaps(maps, f.frame.mode, f.levelOf);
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
      const VisibilityCorrection vc = visibilityCorrection(f, maps, occluders);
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
    {
      std::vector<int> held = cache_.heldSteps();
      const std::vector<int> hulled = hulls_.heldSteps();
      held.insert(held.end(), hulled.begin(), hulled.end());
      std::sort(held.begin(), held.end());
      result.stats.cachedSteps =
          std::uint64_t(std::unique(held.begin(), held.end()) - held.begin());
    }
    if (request.auxiliaryOutputs)
      result.aovs =
          auxiliaryChannels(scene, maps, vpimc ? &before : nullptr, vpimc ? &after : nullptr);
    result.stats.milliseconds = msSince(start);
    return result;
  }

 private:
  // The per-step caches and hulls are kept for the steps of the last kRetainedSteps frames and
  // for step 0 (also the key of fields with one step): a time sequence through a long series
  // would otherwise hold every step's (the owners 1 B per voxel, thinning orders 4 B).
  static constexpr std::size_t kRetainedSteps = 2;
  void retainRecentSteps(int step) {
    recentSteps_.erase(std::remove(recentSteps_.begin(), recentSteps_.end(), step),
                       recentSteps_.end());
    recentSteps_.insert(recentSteps_.begin(), step);
    if (recentSteps_.size() > kRetainedSteps) recentSteps_.resize(kRetainedSteps);
    std::vector<int> keep = recentSteps_;
    keep.push_back(0);
    cache_.retainOnly(keep);
    hulls_.retainOnly(keep);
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
  std::vector<int> recentSteps_;  // most recent first
  bool ownersVary_ = false;       // some label or value-range region reads a time series
  bool proxiesMove_ = false;      // some proxy has two keyframes or more: its voxels move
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
  keepFrameBuffersOnTheHeap();
  return std::make_unique<FastRenderer>(std::move(scene), options);
}

}  // namespace idvr::fast
