#include "idvr/frame.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <thread>

#include "idvr/error.hpp"

namespace idvr {

ResolvedFrame resolveFrame(const Scene& scene, const FrameRequest& request) {
  ResolvedFrame frame;
  frame.camera = request.camera.value_or(scene.camera);
  frame.width = request.width.value_or(scene.render.width);
  frame.height = request.height.value_or(scene.render.height);
  frame.mode = request.mode.value_or(scene.compositing.mode);
  for (auto [side, name] : {std::pair{frame.width, "width"}, std::pair{frame.height, "height"}}) {
    if (side < 1 || side > kMaxImageSide)
      throw InputError(scene.file.string(), name,
                       "image " + std::string(name) + " " + std::to_string(side) +
                           " is outside 1.." + std::to_string(kMaxImageSide));
  }
  try {
    frame.camera.validate();
  } catch (const InputError& e) {
    throw InputError(scene.file.string(), e.field(), e.message());
  }
  if (!std::isfinite(request.time))
    throw InputError(scene.file.string(), "time", "time is not finite");
  frame.time = request.time;
  frame.step = scene.stepAt(request.time);
  frame.sampleDistance = scene.effectiveSampleDistance();
  frame.opacityUnitDistance = scene.effectiveOpacityUnitDistance();
  const int hardware = int(std::max(1u, std::thread::hardware_concurrency()));
  frame.threads = request.threads > 0 ? request.threads : hardware;
  return frame;
}

glm::dvec3 gridCentre(const Grid& grid) {
  const glm::dvec3 c = (glm::dvec3(grid.dims[0], grid.dims[1], grid.dims[2]) - 1.0) * 0.5;
  return glm::dvec3(grid.indexToWorld * glm::dvec4(c, 1.0));
}

std::array<glm::dvec3, 8> gridWorldCorners(const Grid& grid) {
  std::array<glm::dvec3, 8> corners;
  for (int corner = 0; corner < 8; ++corner) {
    const glm::dvec3 idx((corner & 1) ? grid.dims[0] - 0.5 : -0.5,
                         (corner & 2) ? grid.dims[1] - 0.5 : -0.5,
                         (corner & 4) ? grid.dims[2] - 0.5 : -0.5);
    corners[std::size_t(corner)] = glm::dvec3(grid.indexToWorld * glm::dvec4(idx, 1.0));
  }
  return corners;
}

double gridBoundingRadius(const Grid& grid) {
  const glm::dvec3 centre = gridCentre(grid);
  double radius = 0.0;
  for (const glm::dvec3& w : gridWorldCorners(grid))
    radius = std::max(radius, glm::length(w - centre));
  return radius;
}

double shadingFadeGradient(const Volume& field) {
  const auto [lo, hi] = field.valueRange();
  // The world length of one index step along each axis (the grid's spacing, turned or not).
  const glm::dmat4& m = field.grid().indexToWorld;
  const double spacing = std::min({glm::length(glm::dvec3(m[0])), glm::length(glm::dvec3(m[1])),
                                   glm::length(glm::dvec3(m[2]))});
  const double magnitude = std::max(std::abs(double(lo)), std::abs(double(hi)));
  return spacing > 0.0 ? kShadingFadeFraction * magnitude / spacing : 0.0;
}

}  // namespace idvr
