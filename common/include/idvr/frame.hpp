// The settings of one frame, resolved from a scene and a request the same way for every backend:
// camera, image size, mode, time step, sample distance. Validation of the request lives here.
#pragma once

#include <array>

#include "idvr/render.hpp"
#include "idvr/scene.hpp"

namespace idvr {

struct ResolvedFrame {
  Camera camera;
  int width = 0;
  int height = 0;
  CompositingMode mode = CompositingMode::Dvr;
  double time = 0.0;
  int step = 0;
  double sampleDistance = 0.0;       // Δt, world units
  double opacityUnitDistance = 0.0;  // Δu, world units
  int threads = 1;
};

// Throws InputError for an image side outside [1, kMaxImageSide], a degenerate camera or a
// non-finite time.
ResolvedFrame resolveFrame(const Scene& scene, const FrameRequest& request);

// The world-space centre and bounding radius of the scene's grid (its index box
// [-0.5, dims - 0.5] mapped to world), used for orbit cameras and default distances.
glm::dvec3 gridCentre(const Grid& grid);
double gridBoundingRadius(const Grid& grid);
// The eight corners of that index box in world space.
std::array<glm::dvec3, 8> gridWorldCorners(const Grid& grid);

}  // namespace idvr
