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

// Shading fades in over world gradient magnitudes 0 .. g_flat (docs/model.md, section 5), so that
// a sample whose gradient vanishes but for rounding is shaded as little as that gradient is long,
// not fully, with a normal that rounding picked. g_flat = kShadingFadeFraction × the field's
// largest voxel magnitude (finite voxels) / its grid's smallest voxel spacing (world length): about
// what the rounding of a float field value to single precision can make of a gradient, times 10³.
inline constexpr double kShadingFadeFraction = 1e-4;
double shadingFadeGradient(const Volume& field);
// The share of the shaded colour at world gradient length `length` (> 0) for g_flat `fade`.
inline double shadingWeight(double length, double fade) {
  return fade > 0.0 && length < fade ? length / fade : 1.0;
}

}  // namespace idvr
