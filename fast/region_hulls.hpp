// Embree hulls of the voxel-region objects (labels, value ranges), for the footprint pass: per
// object, a closed mesh around every sample the object can own, in its own Embree scene, traced
// per pixel in coherent 16-wide packets. A ray's first and last crossing bound where the exact
// lattice walk has to look for the object; the walk still decides membership, so the footprints
// stay the reference's bit for bit (docs/fast.md, "Embree hulls of the voxel regions").
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include <embree3/rtcore.h>

#include "idvr/camera.hpp"
#include "idvr/mesh.hpp"
#include "idvr/volume.hpp"
#include "scene_data.hpp"

namespace idvr::fast {

// Voxels per block side of the hulls' coarse grid.
inline constexpr int kHullBlock = 3;

// The coarse grid of the hulls: its voxel c (per axis) is block b = c - 1 of the fine grid, whose
// cell is fine index [b·B - 1/2, b·B + B - 1/2] shifted by kHullShift; one block more than the
// grid on each side.
inline constexpr double kHullShift = 0.1;
Grid hullGrid(const Grid& grid);

// Per voxel of hullGrid: 1 when the block's voxel range widened by one voxel each side (fine
// indices [b·B - 1, b·B + B] per axis) holds a voxel that `object` owns. The union of these
// blocks holds [v - 1, v + 1]^3 (less the shift) around every owned voxel v, so every sample the
// object can own (its nearest voxel is v: within v ± 1/2) lies 0.4 index units or more inside.
std::vector<std::uint8_t> hullBlocks(const Grid& grid, const OwnerVolume& owners,
                                     const CellBox& cells, int object);

// A ray's stretch inside one hull: from its first to its last crossing. enter = 0 when the ray
// starts inside (its first crossing leaves); leave = +inf when the last crossing is not found as a
// leaving one (only under rounding); enter > leave when the ray meets no crossing at all.
struct HullInterval {
  float enter = 1.0f, leave = 0.0f;
  bool meets() const { return enter <= leave; }
};

class RegionHulls {
 public:
  RegionHulls() = default;
  ~RegionHulls();
  RegionHulls(const RegionHulls&) = delete;
  RegionHulls& operator=(const RegionHulls&) = delete;

  // Makes the hull scene of the step current, built on its first use: a hull for every object
  // with `hulled[o]` set. Not thread-safe; the tracing below is, once this returned.
  void prepare(int step, const Grid& grid, const OwnerVolume& owners,
               const std::vector<CellBox>& cells, const std::vector<std::uint8_t>& hulled);

  // Releases the hull scenes of every step not in `keep`. Not thread-safe; no step's scenes may
  // be traced meanwhile (the renderer calls it between frames). The current step, when dropped,
  // must be prepared again before tracing.
  void retainOnly(const std::vector<int>& keep);
  // The steps whose hull scenes are held, ascending.
  std::vector<int> heldSteps() const;

  // Per object of the current step, its hull's index (-1: none), and the number of hulls.
  const std::vector<int>& hullOf() const { return current_->hullOf; }
  int hullCount() const { return current_->count; }
  std::size_t triangleCount() const { return current_->triangles; }

  // out[r * hullCount() + h] for rays[r] and hull h, r < kPacket; rays whose `valid[r]` is 0 are
  // not traced (their intervals meet nothing). Per hull, a 16-wide coherent closest-hit packet
  // query for the first crossing and one along the reversed rays for the last.
  static constexpr int kPacket = 16;
  void trace(const Ray* rays, const int* valid, HullInterval* out) const;

 private:
  struct Built {
    std::vector<RTCScene> scenes;                          // per hull
    std::vector<std::pair<glm::dvec3, glm::dvec3>> boxes;  // per hull, world bounding box
    std::vector<int> hullOf;
    int count = 0;
    std::size_t triangles = 0;
  };
  RTCDevice device_ = nullptr;
  std::map<int, Built> steps_;
  const Built* current_ = nullptr;
};

}  // namespace idvr::fast
