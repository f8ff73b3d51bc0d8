// Boundary meshes of nearest-voxel regions: the faces between voxels inside and outside a region
// (and the grid's outer faces of inside voxels), in world coordinates. A lattice sample lies in
// the region exactly when it lies between an entering and a leaving crossing of this mesh, so the
// fast backend can trace footprints with Embree and the reference by brute force and agree.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "idvr/large_buffer.hpp"
#include "idvr/mesh.hpp"
#include "idvr/scene.hpp"
#include "idvr/volume.hpp"

namespace idvr {

// inside[v] for every voxel (linear index as Volume::index). Coplanar faces of one orientation
// are merged into rectangles (greedy, per plane) to keep the mesh small; rectangle edges are
// split at the corners of neighbouring rectangles, so every edge is shared and the mesh stays
// watertight for RayTriangleTest. Vertices are exactly the lattice corners mapped by
// grid.indexToWorld; triangles are outward, counter-clockwise.
TriangleMesh regionBoundaryMesh(const Grid& grid, const std::vector<std::uint8_t>& inside);

// The voxel membership of a region at a time step (1 inside, 0 outside): labels by the rounded
// label value, value ranges by the stored values, proxies by the voxel centre inside the mesh
// moved by transformAt(scene.times[step]), the rest region everywhere. InputError for a volume
// index or step out of range.
VoxelFlags regionVoxels(const Scene& scene, const Region& region, int step);

// The same membership, decided for a range of z slices at a time: for a table built a slab at a
// time (the fast backend's owner volume) without a whole grid of flags per object. The lookup
// tables of integer volumes are made once, here; InputError as regionVoxels. A proxy's voxels
// are decided whole, here, and copied out per slab.
class RegionMembership {
 public:
  RegionMembership(const Scene& scene, const Region& region, int step);
  // out[(k - k0) * nx * ny + j * nx + i] for z slices k0 <= k < k1.
  void decide(int k0, int k1, std::uint8_t* out) const;

 private:
  // One test of a value range (lo <= value <= hi) or a label set (the value rounded half away
  // from zero is one of `labels`); integer volumes read the answer from keep[value - lowest].
  struct Test {
    const Volume* volume = nullptr;
    bool isRange = false;
    float lo = 0.0f, hi = 0.0f;
    std::vector<int> labels;  // sorted
    std::vector<std::uint8_t> keep;
    int lowest = 0;
  };
  static bool passes(const Test& t, float value);
  std::size_t slice_ = 0;
  bool everywhere_ = false;
  std::vector<Test> tests_;  // all must hold (labels: one test)
  VoxelFlags whole_;         // proxies
};

// Nearest voxel of a continuous index-space position, or false when outside the grid
// (the cell of voxel i is [i - 0.5, i + 0.5)).
bool nearestVoxel(const Grid& grid, const glm::dvec3& indexPos, std::array<int, 3>& voxel);

}  // namespace idvr
