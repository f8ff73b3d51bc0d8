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
  const Footprints& fp = m.footprints;

  // Objects are independent; the caller's task arena bounds the threads.
  m.smoothed.assign(n, Plane());
  m.level.assign(n, Plane());
  if (needs.levels) {
    parallelFor(0, n, [&](int o) {
      m.smoothed[o] = boxAverage(dilate(fp.coverage[o], cs.footprintDilationPixels),
                                 cs.footprintSmoothingPixels);
    });
    for (Plane& level : m.level) level = Plane(w, h);
  }
  // The per-pixel loops below run by rows on the frame's threads: every pixel's arithmetic is
  // the reference's, in its order, and the maximum of eMax is the same in any order.
  if (needs.levels)
    parallelFor(0, h, [&](int y) {
      for (int x = 0; x < w; ++x) {
        double sum = 0.0;
        for (int o = 0; o < n; ++o) sum += scene.objects[o].importance * m.smoothed[o].at(x, y);
        if (sum <= 0.0) continue;
        for (int o = 0; o < n; ++o)
          m.level[o].at(x, y) = float(scene.objects[o].importance * m.smoothed[o].at(x, y) / sum);
      }
    });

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
    if (needs.distance) m.distance[l] = Plane(w, h, float(inf));
    if (needs.depths) m.cut[l] = Plane(w, h, float(-inf));
    if (needs.front) m.front[l] = Plane(w, h, float(-inf));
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
    if (std::find(rowAny.begin(), rowAny.end(), 1) == rowAny.end()) continue;
    m.topLevel = l;
    if (!needs.depths) continue;
    const double eMax = *std::max_element(rowMax.begin(), rowMax.end());
    m.maxLastDepth[l] = eMax;
    const Camera& cam = frame.camera;
    m.pixelSize[l] = cam.projection == Projection::Orthographic
                         ? cam.orthoHeight / h
                         : 2.0 * eMax * std::tan(glm::radians(cam.fovYDegrees) * 0.5) / h;
    if (needs.distance) m.distance[l] = chamferDistance(cover, cs.chamferMask);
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
  return m;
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
