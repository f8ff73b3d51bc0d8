// The auxiliary outputs of a frame (docs/model.md 11): the footprint pass's
// planes per object, the Eq. 2 levels, the countersink of the top level, and VPImC's opacity
// before and after Eq. 3, as named channels.
#pragma once

#include <vector>

#include "frame.hpp"
#include "idvr/image.hpp"
#include "importance.hpp"

namespace idvr::fast {

// `before` and `after` are read only when `vpimc`.
std::vector<Channel> auxiliaryOutputs(const Frame& f, const ImportanceMaps& m, bool vpimc,
                                      const Plane& before, const Plane& after);

}  // namespace idvr::fast
