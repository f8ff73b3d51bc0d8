#include "auxiliary_outputs.hpp"

#include <string>

namespace idvr::fast {

std::vector<Channel> auxiliaryOutputs(const Frame& f, const ImportanceMaps& m, bool vpimc,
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

}  // namespace idvr::fast
