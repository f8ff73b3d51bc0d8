// How the importance maps treat a sample of an object at a depth on a pixel: cut (MImP), at
// which sparseness level (AImC), occluding (AImC object space, VPImC); docs/model.md 8. Asked
// once per piece of a ray, so inline.
#pragma once

#include <algorithm>
#include <limits>

#include "frame.hpp"

namespace idvr::fast {

struct Rule {
  bool skip = false;
  double level = 1.0;
  bool occluding = false;
  int cutBy = -1;
};

// The rule of a sample of object o at `depth` on pixel (x, y) (docs/model.md 8).
inline Rule sampleRule(const Frame& f, int x, int y, int o, double depth) {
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
inline double ruleThreshold(const Frame& f, int x, int y, int o) {
  double threshold = -std::numeric_limits<double>::infinity();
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

}  // namespace idvr::fast
