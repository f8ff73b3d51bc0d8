// The auxiliary output channels of a frame (docs/model.md 11), named in one place for both
// backends, so that their AOVs cannot part in name or order.
#pragma once

#include <vector>

#include "idvr/image.hpp"
#include "idvr/image_ops.hpp"
#include "idvr/scene.hpp"

namespace idvr {

struct AuxiliaryPlanes {
  // Per object, in the scene's order: the footprint pass's coverage, first and last depths, and
  // the Eq. 2 level of sparseness.
  const std::vector<Plane>* coverage = nullptr;
  const std::vector<Plane>* first = nullptr;
  const std::vector<Plane>* last = nullptr;
  const std::vector<Plane>* level = nullptr;
  // The top importance level's cut depth and chamfer distance; null when no level lies above
  // the lowest.
  const Plane* countersinkDepth = nullptr;
  const Plane* countersinkDistance = nullptr;
  // VPImC: the occluding part's opacity before and after Eq. 3; null in the other modes.
  const Plane* vpimcBefore = nullptr;
  const Plane* vpimcAfter = nullptr;
};

// footprint.<object>.coverage|first|last and sparseness.<object> per object, then
// countersink.depth and countersink.distance, then vpimc.alpha_before and vpimc.alpha_after.
std::vector<Channel> auxiliaryChannels(const Scene& scene, const AuxiliaryPlanes& planes);

// The same from either backend's importance maps (`footprints.coverage/first/last`, `level`,
// `cut`, `distance` and `topLevel`, as both name them); `before` and `after` under VPImC only.
template <class ImportanceMaps>
std::vector<Channel> auxiliaryChannels(const Scene& scene, const ImportanceMaps& m,
                                       const Plane* before, const Plane* after) {
  AuxiliaryPlanes planes;
  planes.coverage = &m.footprints.coverage;
  planes.first = &m.footprints.first;
  planes.last = &m.footprints.last;
  planes.level = &m.level;
  if (m.topLevel > 0) {
    planes.countersinkDepth = &m.cut[std::size_t(m.topLevel)];
    planes.countersinkDistance = &m.distance[std::size_t(m.topLevel)];
  }
  planes.vpimcBefore = before;
  planes.vpimcAfter = after;
  return auxiliaryChannels(scene, planes);
}

}  // namespace idvr
