#include "idvr/auxiliary_outputs.hpp"

#include <string>

namespace idvr {

std::vector<Channel> auxiliaryChannels(const Scene& scene, const AuxiliaryPlanes& planes) {
  std::vector<Channel> out;
  auto add = [&](const std::string& name, const Plane& p) {
    out.push_back({name, p.width, p.height, p.values});
  };
  for (std::size_t o = 0; o < scene.objects.size(); ++o) {
    const std::string& name = scene.objects[o].name;
    add("footprint." + name + ".coverage", (*planes.coverage)[o]);
    add("footprint." + name + ".first", (*planes.first)[o]);
    add("footprint." + name + ".last", (*planes.last)[o]);
    add("sparseness." + name, (*planes.level)[o]);
  }
  if (planes.countersinkDepth) add("countersink.depth", *planes.countersinkDepth);
  if (planes.countersinkDistance) add("countersink.distance", *planes.countersinkDistance);
  if (planes.vpimcBefore) add("vpimc.alpha_before", *planes.vpimcBefore);
  if (planes.vpimcAfter) add("vpimc.alpha_after", *planes.vpimcAfter);
  return out;
}

}  // namespace idvr
