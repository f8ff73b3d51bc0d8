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

// The screen door's and volume thinning's per-sample test (ray_pass.cpp, `drawn`) over a run of
// lattice points, several per instruction. Screen door: a sample at sparseness level `level` < 1
// is drawn when table[(x mod P) + P·((y mod P) + P·(z mod P))] of its nearest voxel is below the
// level. Thinning: when positions[x + nx·(y + ny·z)] (ThinningOrder::position) is below `bound`
// (ThinningOrder::drawnBelow(level): the same decision as rank < level).
struct DrawnQuery {
  double origin[3] = {0.0, 0.0, 0.0};  // the ray in index space
  double direction[3] = {0.0, 0.0, 0.0};
  double dt = 1.0;
  double level = 0.0;
  const double* thresholds = nullptr;  // screen door: P³ entries
  double period = 1.0;                 // screen door: P
  // Thinning (when set): one entry per voxel and one of read slack after the last, which the
  // kernel's 64-bit gathers of 32-bit entries read.
  const std::uint32_t* positions = nullptr;
  std::int64_t bound = 0;
  double nx = 0.0, ny = 0.0;  // thinning: the grid's voxels along x and y
};

// At most this many lattice points per call; `drawn` must hold kDrawnRunCapacity + 16 entries
// (the compressing store may write a whole vector past the last drawn point).
inline constexpr int kDrawnRunCapacity = 64;

// Writes the lattice indices k of k0 .. k0 + count - 1 whose samples are drawn, ascending, and
// returns how many. Every sample's nearest voxel must lie inside the grid (as in one piece of
// the walk).
int drawnSamples(const DrawnQuery& query, long k0, int count, std::int64_t* drawn);

// Sample skipping inside a contributing macrocell: one bit per trilinear cell of the kernel (the
// cell whose low corner is the voxel floor(u), the position as the kernel rounds and clamps it),
// clear when the transfer function of every object the bits cover is zero over the eight voxel
// values that the cell interpolates (StepCache::sampleBits). A plain-DVR sample of such an
// object whose cell's bit is clear has opacity exactly 0.
struct LiveQuery {
  double origin[3] = {0.0, 0.0, 0.0};  // the ray in index space
  double direction[3] = {0.0, 0.0, 0.0};
  double dt = 1.0;
  // The box of cells the bits cover, lo .. hi per axis (cells outside it are read at its faces),
  // inside the grid's cells: 0 <= lo and hi <= max(n - 2, 0). The kernel clamps a position into
  // [0, n - 1] and its low corner to at most n - 2; inside such a box both come down to clamping
  // floor(u) into lo .. hi.
  double lo[3] = {0.0, 0.0, 0.0};
  double hi[3] = {0.0, 0.0, 0.0};
  double cells[2] = {0.0, 0.0};         // the box's cells along x and y
  const std::uint64_t* bits = nullptr;  // bit i of word w: cell 64·w + i, x fastest
};

// Bit j is set when lattice point k0 + j's trilinear cell's bit is, for j = 0 .. count - 1
// (count at most 64); the higher bits are clear.
std::uint64_t liveSamples(const LiveQuery& query, long k0, int count);

// The kernel's sample positions of lattice points k0 .. k0 + count - 1: float(origin[a] +
// (k·dt)·direction[a]) per axis a, rounding for rounding as the scalar LatticeRay::position
// rounded to float (and as LiveQuery's points). Writes whole vectors: each of x, y, z must hold
// count rounded up to a multiple of 8 entries (the lanes past count get the following points).
void samplePositions(const double origin[3], const double direction[3], double dt, long k0,
                     int count, float* x, float* y, float* z);

}  // namespace idvr::fast
