#include "importance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace idvr::reference {

Footprints traceFootprints(const FrameContext& c) {
  const int w = c.frame.width, h = c.frame.height, n = int(c.scene->objects.size());
  Footprints fp;
  fp.coverage.assign(n, Plane(w, h));
  fp.first.assign(n, Plane(w, h));
  fp.last.assign(n, Plane(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Ray ray = c.frame.camera.ray(x, y, w, h);
      for (const RaySample& s : marchRay(c, ray)) {
        const int o = s.owner;
        if (o < 0) continue;
        if (fp.coverage[o].at(x, y) == 0.0f) {
          fp.coverage[o].at(x, y) = 1.0f;
          fp.first[o].at(x, y) = float(s.depth);
        }
        fp.last[o].at(x, y) = float(s.depth);
      }
    }
  return fp;
}

ImportanceMaps computeImportanceMaps(const FrameContext& c, Footprints footprints) {
  ImportanceMaps m;
  m.mode = c.frame.mode;
  m.footprints = std::move(footprints);
  const int w = c.frame.width, h = c.frame.height, n = int(c.scene->objects.size());
  const CompositingSettings& cs = c.scene->compositing;
  const auto& fp = m.footprints;

  // Eq. 2 on dilated and averaged footprints.
  for (int o = 0; o < n; ++o)
    m.smoothed.push_back(boxAverage(dilate(fp.coverage[o], cs.footprintDilationPixels),
                                    cs.footprintSmoothingPixels));
  m.level.assign(n, Plane(w, h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double sum = 0.0;
      for (int o = 0; o < n; ++o) sum += c.object(o).importance * m.smoothed[o].at(x, y);
      if (sum <= 0.0) continue;
      for (int o = 0; o < n; ++o)
        m.level[o].at(x, y) = float(c.object(o).importance * m.smoothed[o].at(x, y) / sum);
    }

  // Cut and front depths per importance level.
  const int levels = int(c.levels.size());
  const double inf = std::numeric_limits<double>::infinity();
  m.levelCoverage.assign(levels, Plane(w, h));
  m.distance.assign(levels, Plane(w, h, float(inf)));
  m.cut.assign(levels, Plane(w, h, float(-inf)));
  m.front.assign(levels, Plane(w, h, float(-inf)));
  m.maxLastDepth.assign(levels, 0.0);
  m.pixelSize.assign(levels, 0.0);
  Plane levelFirst(w, h), levelLast(w, h);
  for (int l = 1; l < levels; ++l) {
    Plane& cover = m.levelCoverage[l];
    levelFirst = Plane(w, h, float(inf));
    levelLast = Plane(w, h, float(-inf));
    bool any = false;
    for (int o = 0; o < n; ++o) {
      if (c.levelOf[o] != l) continue;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          if (fp.coverage[o].at(x, y) == 0.0f) continue;
          any = true;
          cover.at(x, y) = 1.0f;
          levelFirst.at(x, y) = std::min(levelFirst.at(x, y), fp.first[o].at(x, y));
          levelLast.at(x, y) = std::max(levelLast.at(x, y), fp.last[o].at(x, y));
        }
    }
    if (!any) continue;
    m.topLevel = l;
    double eMax = -inf;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if (cover.at(x, y) != 0.0f) eMax = std::max(eMax, double(levelLast.at(x, y)));
    m.maxLastDepth[l] = eMax;
    const Camera& cam = c.frame.camera;
    m.pixelSize[l] = cam.projection == Projection::Orthographic
                         ? cam.orthoHeight / h
                         : 2.0 * eMax * std::tan(glm::radians(cam.fovYDegrees) * 0.5) / h;
    m.distance[l] = chamferDistance(cover, cs.chamferMask);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const bool inside = cover.at(x, y) != 0.0f;
        double cut;
        if (m.mode == CompositingMode::MimpCylindrical)
          cut = inside ? double(levelLast.at(x, y)) : -inf;
        else  // Eq. 1: e_i = e_max - d_i * s_c, with d_i in world units at the focus depth
          cut = eMax - double(m.distance[l].at(x, y)) * m.pixelSize[l] * cs.countersinkSlope;
        m.cut[l].at(x, y) = float(cut);
        m.front[l].at(x, y) = float(inside ? std::min(cut, double(levelFirst.at(x, y))) : cut);
      }
  }
  if (m.topLevel < 0 && levels > 0) m.topLevel = 0;
  return m;
}

SampleRule sampleRule(const FrameContext& c, const ImportanceMaps& m, int x, int y,
                      const RaySample& s) {
  SampleRule rule;
  const int o = s.owner;
  const int own = c.levelOf[o];
  const double floor = c.object(o).sparseness.minimum;
  switch (m.mode) {
    case CompositingMode::Dvr: break;
    case CompositingMode::MimpCylindrical:
    case CompositingMode::MimpConical:
      for (int l = int(c.levels.size()) - 1; l > own; --l)
        if (s.depth < m.cut[l].at(x, y)) {
          rule.skip = true;
          rule.cutBy = l;
          break;
        }
      break;
    case CompositingMode::AimcImage:
      rule.level = std::max(double(m.level[o].at(x, y)), floor);
      break;
    case CompositingMode::AimcObject:
      for (int l = int(c.levels.size()) - 1; l > own; --l)
        if (s.depth < m.front[l].at(x, y)) {
          rule.occluding = true;
          break;
        }
      if (rule.occluding) rule.level = std::max(double(m.level[o].at(x, y)), floor);
      break;
    case CompositingMode::Vpimc:
      // Only the top level's front (docs/model.md 8.3): one depth bounds the occluding part, so
      // every occluding sample lies in front of every other, whatever the levels in between.
      rule.occluding = own < m.topLevel && s.depth < m.front[m.topLevel].at(x, y);
      break;
  }
  return rule;
}

glm::dvec3 countersinkNormal(const FrameContext& c, const ImportanceMaps& m, int l, int x, int y) {
  const Plane& d = m.distance[l];
  const double dx = 0.5 * (double(d.clampedAt(x + 1, y)) - double(d.clampedAt(x - 1, y)));
  const double dy = 0.5 * (double(d.clampedAt(x, y + 1)) - double(d.clampedAt(x, y - 1)));
  const double s = c.scene->compositing.countersinkSlope;
  const Camera& cam = c.frame.camera;
  // Image y grows downwards while the camera's up grows upwards, hence the minus.
  return cam.forward() + s * dx * cam.right() - s * dy * cam.trueUp();
}

}  // namespace idvr::reference
