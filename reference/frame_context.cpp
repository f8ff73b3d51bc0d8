#include "frame_context.hpp"

#include <algorithm>
#include <cmath>

#include "idvr/region_mesh.hpp"

namespace idvr::reference {

FrameContext makeFrameContext(const Scene& scene, const FrameRequest& request) {
  FrameContext c;
  c.scene = &scene;
  c.frame = resolveFrame(scene, request);
  c.grid = scene.grid();
  c.gradientToWorld = reference::gradientToWorld(c.grid);
  const int n = int(scene.objects.size());
  c.priority = scene.ownershipOrder();
  c.proxyMeshes.resize(n);
  for (int o = 0; o < n; ++o) {
    if (const auto* proxy = std::get_if<ProxyRegion>(&scene.objects[o].region))
      c.proxyMeshes[o] = proxy->mesh.transformed(proxy->transformAt(c.frame.time));
  }
  for (const Object& object : scene.objects) c.levels.push_back(object.importance);
  std::sort(c.levels.begin(), c.levels.end());
  c.levels.erase(std::unique(c.levels.begin(), c.levels.end()), c.levels.end());
  for (const Object& object : scene.objects)
    c.levelOf.push_back(int(std::lower_bound(c.levels.begin(), c.levels.end(), object.importance) -
                            c.levels.begin()));
  c.shadingFade.assign(scene.volumes.size(), 0.0);
  for (const Object& object : scene.objects) {
    const int field = object.appearance.field;
    if (field >= 0 && object.appearance.shading && c.shadingFade[field] == 0.0)
      c.shadingFade[field] = shadingFadeGradient(c.volume(field));
  }
  return c;
}

namespace {

// Whether the voxel-based region of object o contains the voxel (nearest-voxel semantics).
bool voxelRegionContains(const FrameContext& c, const Region& region, const std::array<int, 3>& v) {
  if (const auto* labels = std::get_if<LabelRegion>(&region)) {
    const long label = std::lround(c.volume(labels->volume).value(v[0], v[1], v[2]));
    return std::find(labels->labels.begin(), labels->labels.end(), label) != labels->labels.end();
  }
  if (const auto* ranges = std::get_if<ValueRangeRegion>(&region)) {
    for (const ValueRange& range : ranges->ranges) {
      const float value = c.volume(range.volume).value(v[0], v[1], v[2]);
      if (!(value >= range.lo && value <= range.hi)) return false;
    }
    return true;
  }
  return std::holds_alternative<RestRegion>(region);
}

}  // namespace

std::vector<RaySample> marchRay(const FrameContext& c, const Ray& ray) {
  std::vector<RaySample> samples;
  const IndexRay indexRay = toIndexSpace(c.grid, ray);
  const double dt = c.frame.sampleDistance;
  const LatticeRange range = latticeRange(c.grid, indexRay, dt);
  if (range.empty()) return samples;

  // Proxy membership: the crossings of the ray's line with each proxy mesh, by brute force; a
  // sample is inside when an odd number of them lie before it. Those behind the origin count
  // too: an eye inside the mesh starts inside.
  const int n = int(c.scene->objects.size());
  std::vector<std::vector<double>> crossings(n);
  std::vector<int> behindOrigin(n, 0);
  for (int o = 0; o < n; ++o)
    if (!c.proxyMeshes[o].empty()) {
      crossings[o] = intersectAll(c.proxyMeshes[o], ray);
      behindOrigin[o] = crossingsBehind(c.proxyMeshes[o], ray);
    }

  const double depthPerT = glm::dot(ray.direction, c.frame.camera.forward());
  for (long k = range.first; k <= range.last; ++k) {
    RaySample s;
    s.k = k;
    s.t = double(k) * dt;
    s.indexPos = indexRay.origin + s.t * indexRay.direction;
    if (!nearestVoxel(c.grid, s.indexPos, s.voxel)) continue;
    s.depth = s.t * depthPerT;
    for (int o : c.priority) {
      const Region& region = c.object(o).region;
      bool inside;
      if (std::holds_alternative<ProxyRegion>(region)) {
        const auto& cross = crossings[o];
        inside = (behindOrigin[o] +
                  (std::lower_bound(cross.begin(), cross.end(), s.t) - cross.begin())) %
                     2 ==
                 1;
      } else {
        inside = voxelRegionContains(c, region, s.voxel);
      }
      if (inside) {
        s.owner = o;
        break;
      }
    }
    samples.push_back(s);
  }
  return samples;
}

}  // namespace idvr::reference
