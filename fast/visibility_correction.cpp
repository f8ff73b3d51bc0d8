#include "visibility_correction.hpp"

#include <algorithm>

namespace idvr::fast {

namespace {

// Σ of the top level's Eq. 2 levels on pixel (x, y).
double focusLevel(const Frame& f, const ImportanceMaps& m, int x, int y) {
  double s = 0.0;
  for (int o = 0; o < int(f.scene->objects.size()); ++o)
    if (f.levelOf[o] == m.topLevel) s += m.level[o].at(x, y);
  return s;
}

}  // namespace

VisibilityCorrection visibilityCorrection(const Frame& f, const ImportanceMaps& m,
                                          const std::vector<glm::vec4>& occluders) {
  VisibilityCorrection vc;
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

glm::dvec4 correctOccluder(const VisibilityCorrection& vc, const ImportanceMaps& m, const Frame& f,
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

}  // namespace idvr::fast
