#include "importance.hpp"
#include "idvr/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <tbb/parallel_for.h>

namespace idvr::fast {

// Front depths are min(cut, first depth), and every cut but the cylindrical one comes from the
// distance map: front implies distance and depths, distance implies depths.
MapNeeds withImplied(MapNeeds needs) {
  needs.distance = needs.distance || needs.front;
  needs.depths = needs.depths || needs.distance || needs.lastDepths;
  needs.coverage = needs.coverage || needs.depths;
  return needs;
}

MapNeeds mapNeeds(CompositingMode mode, bool auxiliaryOutputs) {
  MapNeeds needs;
  if (auxiliaryOutputs) return needs;
  switch (mode) {
    case CompositingMode::Dvr:
      break;  // no maps without AOVs
    // Eq. 2 reads the coverage only through its dilation.
    case CompositingMode::AimcImage: needs = {true, false, false, false, false, false}; break;
    case CompositingMode::MimpCylindrical: needs = {false, true, false, false, true}; break;
    // Conical cuts read the last depths only through e_max.
    case CompositingMode::MimpConical: needs = {false, true, true, false, false}; break;
    case CompositingMode::AimcObject:
    case CompositingMode::Vpimc: needs.lastDepths = false; break;  // all maps, conical cuts
  }
  needs.footprints = false;  // only the AOVs read them
  return withImplied(needs);
}

ImportanceMaps computeImportanceMaps(const Scene& scene, const ResolvedFrame& frame,
                                     const std::vector<double>& levels,
                                     const std::vector<int>& levelOf, Footprints footprints,
                                     const MapNeeds& asked) {
  const MapNeeds needs = withImplied(asked);
  ImportanceMaps m;
  m.footprints = std::move(footprints);
  const int w = frame.width, h = frame.height, n = int(scene.objects.size());
  const CompositingSettings& cs = scene.compositing;
  Footprints& fp = m.footprints;
  // Planes of the image's size are the frame's largest allocations after the volumes: each is
  // made when first written and, where nothing after it reads it (needs.footprints false), a
  // footprint plane is released once read, so fewer are held at once (docs/fast.md, "Frame
  // planes"). The maps are the same in any order of these steps.
  auto release = [](std::vector<Plane>& planes) { std::vector<Plane>().swap(planes); };

  // The per-pixel loops below run by rows on the frame's threads: every pixel's arithmetic is
  // the reference's, in its order, and the maximum of eMax is the same in any order.
  const int levelCount = int(levels.size());
  const double inf = std::numeric_limits<double>::infinity();
  // No level lies above the lowest, so nothing reads its planes: they stay empty (4 planes of
  // the image's size less per frame).
  m.levelCoverage.assign(levelCount, Plane());
  m.distance.assign(levelCount, Plane());
  m.cut.assign(levelCount, Plane());
  m.front.assign(levelCount, Plane());
  m.maxLastDepth.assign(levelCount, 0.0);
  m.pixelSize.assign(levelCount, 0.0);
  for (int l = 1; l < levelCount; ++l) {
    m.levelCoverage[l] = Plane(w, h);
    Plane& cover = m.levelCoverage[l];
    Plane levelFirst(needs.front ? w : 0, needs.front ? h : 0, float(inf));
    Plane levelLast(needs.depths ? w : 0, needs.depths ? h : 0, float(-inf));
    std::vector<std::uint8_t> rowAny(std::size_t(h), 0);
    std::vector<double> rowMax(std::size_t(h), -inf);  // eMax of the row's covered pixels
    parallelFor(0, h, [&](int y) {
      for (int o = 0; o < n; ++o) {
        if (levelOf[o] != l) continue;
        for (int x = 0; x < w; ++x) {
          if (fp.coverage[o].at(x, y) == 0.0f) continue;
          rowAny[std::size_t(y)] = 1;
          cover.at(x, y) = 1.0f;
          if (needs.front)
            levelFirst.at(x, y) = std::min(levelFirst.at(x, y), fp.first[o].at(x, y));
          if (needs.depths) levelLast.at(x, y) = std::max(levelLast.at(x, y), fp.last[o].at(x, y));
        }
      }
      if (needs.depths)
        for (int x = 0; x < w; ++x)
          if (cover.at(x, y) != 0.0f)
            rowMax[std::size_t(y)] = std::max(rowMax[std::size_t(y)], double(levelLast.at(x, y)));
    });
    if (!needs.footprints)
      for (int o = 0; o < n; ++o)
        if (levelOf[o] == l) {
          Plane().values.swap(fp.first[o].values);
          Plane().values.swap(fp.last[o].values);
        }
    const bool empty = std::find(rowAny.begin(), rowAny.end(), 1) == rowAny.end();
    if (empty || !needs.depths) {
      // Nothing of the level on the image (or no depths asked): no cut and no front anywhere.
      if (needs.distance) m.distance[l] = Plane(w, h, float(inf));
      if (needs.depths) m.cut[l] = Plane(w, h, float(-inf));
      if (needs.front) m.front[l] = Plane(w, h, float(-inf));
      if (!empty) m.topLevel = l;
      continue;
    }
    m.topLevel = l;
    const double eMax = *std::max_element(rowMax.begin(), rowMax.end());
    m.maxLastDepth[l] = eMax;
    const Camera& cam = frame.camera;
    m.pixelSize[l] = cam.projection == Projection::Orthographic
                         ? cam.orthoHeight / h
                         : 2.0 * eMax * std::tan(glm::radians(cam.fovYDegrees) * 0.5) / h;
    if (needs.distance) m.distance[l] = chamferDistance(cover, cs.chamferMask);
    m.cut[l] = Plane(w, h);
    if (needs.front) m.front[l] = Plane(w, h);
    parallelFor(0, h, [&](int y) {
      for (int x = 0; x < w; ++x) {
        const bool inside = cover.at(x, y) != 0.0f;
        double cut;
        if (frame.mode == CompositingMode::MimpCylindrical)
          cut = inside ? double(levelLast.at(x, y)) : -inf;
        else
          cut = eMax - double(m.distance[l].at(x, y)) * m.pixelSize[l] * cs.countersinkSlope;
        m.cut[l].at(x, y) = float(cut);
        if (needs.front)
          m.front[l].at(x, y) = float(inside ? std::min(cut, double(levelFirst.at(x, y))) : cut);
      }
    });
  }
  if (m.topLevel < 0 && levelCount > 0) m.topLevel = 0;
  if (!needs.footprints) {
    release(fp.first);
    release(fp.last);
  }

  // Eq. 2: objects are independent; the caller's task arena bounds the threads.
  m.smoothed.assign(n, Plane());
  m.level.assign(n, Plane());
  if (needs.levels) {
    parallelFor(0, n, [&](int o) {
      m.smoothed[o] = boxAverage(dilate(fp.coverage[o], cs.footprintDilationPixels),
                                 cs.footprintSmoothingPixels);
      if (!needs.footprints) Plane().values.swap(fp.coverage[o].values);
    });
    for (Plane& level : m.level) level = Plane(w, h);
    parallelFor(0, h, [&](int y) {
      for (int x = 0; x < w; ++x) {
        double sum = 0.0;
        for (int o = 0; o < n; ++o) sum += scene.objects[o].importance * m.smoothed[o].at(x, y);
        if (sum <= 0.0) continue;
        for (int o = 0; o < n; ++o)
          m.level[o].at(x, y) = float(scene.objects[o].importance * m.smoothed[o].at(x, y) / sum);
      }
    });
  }
  if (!needs.footprints) release(fp.coverage);
  return m;
}

void releaseUnreadMaps(ImportanceMaps& m, CompositingMode mode, const std::vector<int>& levelOf) {
  auto release = [](Plane& plane) { Plane().values.swap(plane.values); };
  for (std::vector<Plane>* planes :
       {&m.footprints.coverage, &m.footprints.first, &m.footprints.last})
    std::vector<Plane>().swap(*planes);
  const bool mimp =
      mode == CompositingMode::MimpCylindrical || mode == CompositingMode::MimpConical;
  for (std::size_t l = 0; l < m.levelCoverage.size(); ++l) {
    const bool top = int(l) == m.topLevel;
    // sampleRule and ruleThreshold: MImP the cuts, AImC object space every front, VPImC the
    // top level's; the countersink normal (conical) the distance; VPImC's correction the top
    // level's coverage.
    if (!(mode == CompositingMode::Vpimc && top)) release(m.levelCoverage[l]);
    if (mode != CompositingMode::MimpConical) release(m.distance[l]);
    if (!mimp) release(m.cut[l]);
    if (!(mode == CompositingMode::AimcObject || (mode == CompositingMode::Vpimc && top)))
      release(m.front[l]);
  }
  // AImC reads every object's level; VPImC's correction the top level's objects' levels and
  // smoothed footprints.
  for (std::size_t o = 0; o < m.level.size(); ++o) {
    const bool topObject = levelOf[o] == m.topLevel;
    if (mode != CompositingMode::Vpimc || !topObject) release(m.smoothed[o]);
    if (!(mode == CompositingMode::AimcImage || mode == CompositingMode::AimcObject ||
          (mode == CompositingMode::Vpimc && topObject)))
      release(m.level[o]);
  }
}

glm::dvec3 countersinkNormal(const Scene& scene, const ResolvedFrame& frame,
                             const ImportanceMaps& m, int l, int x, int y) {
  const Plane& d = m.distance[l];
  const double dx = 0.5 * (double(d.clampedAt(x + 1, y)) - double(d.clampedAt(x - 1, y)));
  const double dy = 0.5 * (double(d.clampedAt(x, y + 1)) - double(d.clampedAt(x, y - 1)));
  const double s = scene.compositing.countersinkSlope;
  const Camera& cam = frame.camera;
  return cam.forward() + s * dx * cam.right() - s * dy * cam.trueUp();
}

}  // namespace idvr::fast
