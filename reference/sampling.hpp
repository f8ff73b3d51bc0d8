// Sampling a field along a ray (docs/model.md, "Rays and the sample lattice", "Interpolation and
// gradients"): ray/grid clipping, the lattice t_k = k·Δt, trilinear interpolation with clamped
// edges, central-difference gradients in world units, nearest-voxel lookup.
#pragma once

#include <array>
#include <optional>

#include "idvr/camera.hpp"
#include "idvr/volume.hpp"

namespace idvr::reference {

// A ray expressed in the grid's index space: index(t) = origin + t·direction, with t the world
// distance along the world ray (index-to-world is affine, so t carries over unchanged).
struct IndexRay {
  glm::dvec3 origin;
  glm::dvec3 direction;
};
IndexRay toIndexSpace(const Grid& grid, const Ray& ray);

// The lattice indices k whose t_k = k·Δt lies in the grid box [-0.5, dims-0.5] and t_k >= 0:
// first..last inclusive; empty when first > last.
struct LatticeRange {
  long first = 0;
  long last = -1;
  bool empty() const { return first > last; }
};
LatticeRange latticeRange(const Grid& grid, const IndexRay& ray, double sampleDistance);

// Trilinear interpolation at a continuous index position, each coordinate clamped to
// [0, dims-1] first (so the cells at the grid's border repeat the edge voxels).
float trilinear(const Volume& volume, const glm::dvec3& indexPos);

// World-space gradient: central differences of the trilinear field one voxel apart along each
// index axis, mapped by the inverse transpose of index-to-world's linear part.
glm::dvec3 worldGradient(const Volume& volume, const glm::dvec3& indexPos);

// The matrix that maps index-space gradients to world-space ones.
glm::dmat3 gradientToWorld(const Grid& grid);

}  // namespace idvr::reference
