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

// Nearest voxel of a continuous index-space position, or false when outside the grid
// (the cell of voxel i is [i - 0.5, i + 0.5)).
bool nearestVoxel(const Grid& grid, const glm::dvec3& indexPos, std::array<int, 3>& voxel);

}  // namespace idvr
