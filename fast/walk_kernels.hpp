// The SIMD part of the lattice walk: the nearest voxels of a run of lattice points inside one
// mixed macrocell, in the reference's double-precision arithmetic (t_k = k·Δt,
// u = origin + t·direction, floor(u + ½)), several lattice points per instruction. Compiled for
// every Highway target without floating-point contraction (an FMA would round u differently
// from the reference); dispatched at run time (walk_kernels.cpp).
#pragma once

#include <cstdint>

namespace idvr::fast {

// A run is at most this long; the walker uses the SIMD path only for rays whose lattice points
// in one macrocell are certainly fewer (LatticeWalker, docs/fast.md).
inline constexpr int kCellRunCapacity = 64;

struct CellRunQuery {
  double origin[3] = {0.0, 0.0, 0.0};  // the ray in index space
  double direction[3] = {0.0, 0.0, 0.0};
  double dt = 1.0;
  double low[3] = {0.0, 0.0, 0.0};   // the macrocell: nearest-voxel indices in [low, high)
  double high[3] = {0.0, 0.0, 0.0};  //   per axis, high clipped to the grid
};

// For j = 0 .. count-1, lattice point k = k0 + dir·j (dir = ±1): its nearest voxel's index
// within the macrocell in brick order, x | y << 3 | z << 6, or -1 where that voxel is outside
// the macrocell (or the point is NaN). Stops after the first vector holding a -1: later
// entries are not written. count is at most kCellRunCapacity.
void nearestVoxelsInCell(const CellRunQuery& query, long k0, int dir, int count,
                         std::int32_t* local);

}  // namespace idvr::fast
