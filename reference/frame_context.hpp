// Everything one frame of the reference renderer needs, resolved once: the frame settings, the
// volumes of the time step, the objects in priority order and the proxies' meshes at this time.
#pragma once

#include <vector>

#include "idvr/frame.hpp"
#include "idvr/scene.hpp"
#include "sampling.hpp"

namespace idvr::reference {

struct FrameContext {
  const Scene* scene = nullptr;
  ResolvedFrame frame;
  Grid grid;
  // Object indices sorted by importance, highest first; equal importances keep scene order.
  std::vector<int> priority;
  // Per object: the proxy mesh transformed to this frame's time (empty for other regions).
  std::vector<TriangleMesh> proxyMeshes;
  // The distinct importance values, ascending; levelOf[o] is object o's index in it.
  std::vector<double> levels;
  std::vector<int> levelOf;
  glm::dmat3 gradientToWorld{1.0};
  // Per volume: g_flat of its step at this frame (shadingFadeGradient), for fields that shade.
  std::vector<double> shadingFade;

  const Object& object(int o) const { return scene->objects[o]; }
  const Volume& volume(int index) const { return scene->volumes[index].at(frame.step); }
};

FrameContext makeFrameContext(const Scene& scene, const FrameRequest& request);

// One lattice sample of a ray inside the grid.
struct RaySample {
  long k = 0;                  // lattice index: t = k·Δt
  double t = 0.0;              // world distance from the ray origin
  double depth = 0.0;          // view depth: t·(direction·forward), what footprints store
  glm::dvec3 indexPos;         // continuous index-space position
  std::array<int, 3> voxel{};  // nearest voxel
  int owner = -1;              // the object the sample belongs to (docs/model.md, membership)
};

// The samples of the ray through pixel (x, y), front to back, with their owners.
std::vector<RaySample> marchRay(const FrameContext& context, const Ray& ray);

}  // namespace idvr::reference
