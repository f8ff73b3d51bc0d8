// VPImC's correction of the occluding part (Eq. 3, docs/model.md 8.5), after every ray of the
// frame has been rendered: the factor from the image-wide average of the occluders' opacity,
// then each pixel's occluder scaled by it, blended towards 1 off the top level's footprint.
#pragma once

#include <vector>

#include <glm/glm.hpp>

#include "frame.hpp"
#include "importance.hpp"

namespace idvr::fast {

struct VisibilityCorrection {
  double factor = 1.0;
};

// Summed in raster order, so that it does not depend on scheduling.
VisibilityCorrection visibilityCorrection(const Frame& f, const ImportanceMaps& maps,
                                          const std::vector<glm::vec4>& occluders);

// Pixel (x, y)'s occluder, premultiplied, corrected.
glm::dvec4 correctOccluder(const VisibilityCorrection& vc, const ImportanceMaps& maps,
                           const Frame& f, int x, int y, const glm::dvec4& occluder);

}  // namespace idvr::fast
