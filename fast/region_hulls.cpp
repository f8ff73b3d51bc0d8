#include "region_hulls.hpp"

#include <algorithm>
#include <limits>

#include "embree_support.hpp"
#include "idvr/error.hpp"
#include "idvr/region_mesh.hpp"
#include "lattice_walk.hpp"

namespace idvr::fast {

Grid hullGrid(const Grid& grid) {
  Grid coarse;
  for (int a = 0; a < 3; ++a) coarse.dims[a] = (grid.dims[a] + kHullBlock - 1) / kHullBlock + 2;
  coarse.spacing = grid.spacing * double(kHullBlock);
  // Coarse index c maps to fine index B·c + s: c - 1/2 -> (c - 1)·B - 1/2, plus the shift.
  const double s = -0.5 * kHullBlock - 0.5 + kHullShift;
  glm::dmat4 coarseToFine{double(kHullBlock)};
  coarseToFine[3] = glm::dvec4(s, s, s, 1.0);
  coarse.indexToWorld = grid.indexToWorld * coarseToFine;
  return coarse;
}

std::vector<std::uint8_t> hullBlocks(const Grid& grid, const OwnerVolume& owners,
                                     const CellBox& cells, int object) {
  const Grid coarse = hullGrid(grid);
  std::vector<std::uint8_t> inside(coarse.voxelCount(), 0);
  const std::array<int, 3> dims = grid.dims, macro = macrocellCounts(dims);
  const std::size_t cx = std::size_t(coarse.dims[0]), cxy = cx * std::size_t(coarse.dims[1]);
  constexpr int kSide = 1 << kMacrocellShift;
  // Block b's widened range [b·B - 1, b·B + B] holds v exactly when
  // ceil(v / B) - 1 <= b <= floor((v + 1) / B); coarse index b + 1.
  auto firstBlock = [](int v) { return (v + kHullBlock - 1) / kHullBlock; };
  auto lastBlock = [](int v) { return (v + 1) / kHullBlock + 1; };
  for (const std::uint32_t c : cells.cells) {
    const std::array<int, 3> at{int(c % std::uint32_t(macro[0])),
                                int(c / std::uint32_t(macro[0]) % std::uint32_t(macro[1])),
                                int(c / std::uint32_t(macro[0] * macro[1]))};
    for (int z = at[2] * kSide; z < std::min(dims[2], (at[2] + 1) * kSide); ++z)
      for (int y = at[1] * kSide; y < std::min(dims[1], (at[1] + 1) * kSide); ++y)
        for (int x = at[0] * kSide; x < std::min(dims[0], (at[0] + 1) * kSide); ++x) {
          if (owners.at(brickedIndex(macro, {x, y, z})) != object) continue;
          for (int bz = firstBlock(z); bz <= lastBlock(z); ++bz)
            for (int by = firstBlock(y); by <= lastBlock(y); ++by)
              for (int bx = firstBlock(x); bx <= lastBlock(x); ++bx)
                inside[std::size_t(bx) + cx * std::size_t(by) + cxy * std::size_t(bz)] = 1;
        }
  }
  return inside;
}

RegionHulls::~RegionHulls() {
  for (auto& [step, built] : steps_)
    for (RTCScene scene : built.scenes) rtcReleaseScene(scene);
  if (device_) rtcReleaseDevice(device_);
}

void RegionHulls::retainOnly(const std::vector<int>& keep) {
  for (auto it = steps_.begin(); it != steps_.end();) {
    if (std::find(keep.begin(), keep.end(), it->first) != keep.end()) {
      ++it;
      continue;
    }
    if (current_ == &it->second) current_ = nullptr;
    for (RTCScene scene : it->second.scenes) rtcReleaseScene(scene);
    it = steps_.erase(it);
  }
}

std::vector<int> RegionHulls::heldSteps() const {
  std::vector<int> steps;
  for (const auto& entry : steps_) steps.push_back(entry.first);
  return steps;
}

void RegionHulls::prepare(int step, const Grid& grid, const OwnerVolume& owners,
                          const std::vector<CellBox>& cells,
                          const std::vector<std::uint8_t>& hulled) {
  if (auto it = steps_.find(step); it != steps_.end()) {
    current_ = &it->second;
    return;
  }
  Built built;
  built.hullOf.assign(cells.size(), -1);
  std::vector<TriangleMesh> meshes;
  const Grid coarse = hullGrid(grid);
  for (std::size_t o = 0; o < cells.size(); ++o) {
    if (!hulled[o] || !cells[o].any) continue;
    TriangleMesh mesh = regionBoundaryMesh(coarse, hullBlocks(grid, owners, cells[o], int(o)));
    if (mesh.empty()) continue;
    built.hullOf[o] = int(meshes.size());
    built.triangles += mesh.triangles.size();
    meshes.push_back(std::move(mesh));
  }
  built.count = int(meshes.size());
  EmbreeFloatMode mode;
  // Not "threads=N": see ProxyTracer (a process-wide cap on every TBB loop).
  if (!device_) device_ = rtcNewDevice(nullptr);
  if (!device_) throw RenderError("Embree: could not create a device");
  // One scene per hull: a closest-hit query then finds that hull's first crossing.
  for (const TriangleMesh& mesh : meshes) {
    RTCScene scene = rtcNewScene(device_);
    built.scenes.push_back(scene);
    // Robust traversal: rays through edges and vertices are not lost between triangles.
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_COMPACT);
    RTCGeometry geometry = newTriangleGeometry(device_, mesh);
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene, geometry);
    rtcReleaseGeometry(geometry);
    rtcCommitScene(scene);
    const auto [lo, hi] = mesh.bounds();
    built.boxes.push_back({lo, hi});
  }
  if (rtcGetDeviceError(device_) != RTC_ERROR_NONE) {
    for (RTCScene scene : built.scenes) rtcReleaseScene(scene);
    throw RenderError("Embree: building the region hull scenes failed");
  }
  current_ = &steps_.emplace(step, std::move(built)).first->second;
}

namespace {

// A closest-hit query of one packet; t < 0 where a lane has no hit, facing[r] whether the hit
// triangle faces the ray (outward normals: the ray enters there).
void closestHits(RTCScene scene, const int* lanes, const glm::dvec3* origin,
                 const glm::dvec3* direction, const float* tfar, float* t, bool* facing) {
  alignas(64) RTCRayHit16 rh{};
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  // A packet is a 4x4 block of neighbouring pixels: coherent.
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  for (int r = 0; r < RegionHulls::kPacket; ++r) {
    rh.ray.org_x[r] = float(origin[r].x);
    rh.ray.org_y[r] = float(origin[r].y);
    rh.ray.org_z[r] = float(origin[r].z);
    rh.ray.dir_x[r] = float(direction[r].x);
    rh.ray.dir_y[r] = float(direction[r].y);
    rh.ray.dir_z[r] = float(direction[r].z);
    rh.ray.tnear[r] = 0.0f;
    rh.ray.tfar[r] = tfar[r];
    rh.ray.mask[r] = 0xffffffffu;
    rh.ray.id[r] = unsigned(r);
    rh.hit.geomID[r] = RTC_INVALID_GEOMETRY_ID;
  }
  rtcIntersect16(lanes, scene, &context, &rh);
  for (int r = 0; r < RegionHulls::kPacket; ++r) {
    const bool hit = lanes[r] != 0 && rh.hit.geomID[r] != RTC_INVALID_GEOMETRY_ID;
    t[r] = hit ? rh.ray.tfar[r] : -1.0f;
    facing[r] = hit && rh.hit.Ng_x[r] * rh.ray.dir_x[r] + rh.hit.Ng_y[r] * rh.ray.dir_y[r] +
                               rh.hit.Ng_z[r] * rh.ray.dir_z[r] <
                           0.0f;
  }
}

}  // namespace

void RegionHulls::trace(const Ray* rays, const int* valid, HullInterval* out) const {
  const int hulls = current_->count;
  for (int i = 0; i < kPacket * hulls; ++i) out[i] = HullInterval{};
  if (hulls == 0 || std::none_of(valid, valid + kPacket, [](int v) { return v != 0; })) return;
  constexpr float kInfinity = std::numeric_limits<float>::infinity();
  EmbreeFloatMode mode;
  alignas(64) int lanes[kPacket];
  glm::dvec3 origin[kPacket], direction[kPacket], backOrigin[kPacket], backDirection[kPacket];
  float tfar[kPacket], t[kPacket], back[kPacket];
  bool facing[kPacket], backFacing[kPacket];
  for (int r = 0; r < kPacket; ++r) {
    origin[r] = rays[r].origin;
    direction[r] = rays[r].direction;
    tfar[r] = kInfinity;
  }
  for (int h = 0; h < hulls; ++h) {
    for (int r = 0; r < kPacket; ++r) lanes[r] = valid[r] ? -1 : 0;
    closestHits(current_->scenes[h], lanes, origin, direction, tfar, t, facing);
    // The last crossing is the first one of the reversed ray, from a point past the hull's box.
    bool anyBack = false;
    for (int r = 0; r < kPacket; ++r) {
      lanes[r] = t[r] >= 0.0f ? -1 : 0;
      anyBack = anyBack || lanes[r] != 0;
      const auto& [lo, hi] = current_->boxes[h];
      double far = 0.0;
      for (int corner = 0; corner < 8; ++corner) {
        const glm::dvec3 p(corner & 1 ? hi.x : lo.x, corner & 2 ? hi.y : lo.y,
                           corner & 4 ? hi.z : lo.z);
        far = std::max(far, glm::dot(p - origin[r], direction[r]));
      }
      far += 1.0 + 1e-3 * far;  // beyond the box under float rounding
      backOrigin[r] = origin[r] + far * direction[r];
      backDirection[r] = -direction[r];
      back[r] = float(far);
    }
    float tBack[kPacket];
    if (anyBack)
      closestHits(current_->scenes[h], lanes, backOrigin, backDirection, back, tBack, backFacing);
    for (int r = 0; r < kPacket; ++r) {
      if (!valid[r] || t[r] < 0.0f) continue;  // no crossing: the ray misses the hull
      HullInterval& iv = out[std::size_t(r) * hulls + h];
      // A ray that starts inside first leaves.
      iv.enter = facing[r] ? t[r] : 0.0f;
      // The reversed ray enters where the ray leaves; anything else (no hit, or a hit that
      // leaves, both only under rounding) leaves the stretch open-ended.
      iv.leave = anyBack && lanes[r] != 0 && tBack[r] >= 0.0f && backFacing[r]
                     ? std::max(back[r] - tBack[r], iv.enter)
                     : kInfinity;
    }
  }
}

}  // namespace idvr::fast
