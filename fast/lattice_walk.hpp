// The exact lattice walk of one ray, in pieces. A piece is a run of consecutive lattice indices k
// (t_k = k·Δt, docs/model.md) whose samples have one owner and whose nearest voxels lie in one
// macrocell. Cells whose voxels all have one owner are crossed in O(1) (a 3D DDA over macrocells
// whose cell boundaries are found in k, not in t), mixed cells sample by sample; cells with no
// owner are leapt over. Every piece is what the reference decides sample by sample: positions,
// nearest voxels and the priority rule are the same double-precision arithmetic (docs/fast.md,
// "The lattice walk").
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "idvr/camera.hpp"
#include "idvr/mesh.hpp"
#include "idvr/volume.hpp"
#include "owner_volume.hpp"
#include "walk_kernels.hpp"

namespace idvr::fast {

class ProxyTracer;

// A min-free octree over the macrocells: level 0 codes each cell by its owner and whether that
// owner's transfer function may contribute there (one code for "no owner", one for "mixed");
// level L+1 holds a code where its 2x2x2 children of level L agree, else "mixed". The walk
// crosses a block of agreeing cells in one step.
struct CellPyramid {
  static constexpr std::uint32_t kMixed = 0xffffffffu, kNone = 0xfffffffeu;
  std::vector<std::vector<std::uint32_t>> codes;  // per level
  std::vector<std::array<int, 3>> dims;           // per level, in blocks
};
// contributes[o]: per macrocell, null when object o is never skipped (then coded "may").
CellPyramid buildCellPyramid(const std::array<int, 3>& cells, const std::uint16_t* cellOwners,
                             const std::vector<const std::vector<std::uint8_t>*>& contributes,
                             bool coarseLevels);

// What the walk needs from the frame.
struct WalkContext {
  std::array<int, 3> dims{0, 0, 0};   // grid voxels
  std::array<int, 3> cells{0, 0, 0};  // macrocells (8^3 voxels)
  glm::dmat4 worldToIndex{1.0};
  double dt = 1.0;
  glm::dvec3 forward{0.0, 0.0, -1.0};
  // Per voxel in brick order (brickedIndex): the owner (kNoOwner: none).
  const OwnerVolume* owners = nullptr;
  const std::uint16_t* cellOwners = nullptr;  // per macrocell: the one owner, kNoOwner, kMixedCell
  const CellPyramid* pyramid = nullptr;
  std::vector<int> rankOf;  // per object: position in the priority order
  int objectCount = 0;
  std::vector<int> proxies;                                // proxy objects in priority order
  const std::vector<TriangleMesh>* proxyMeshes = nullptr;  // per object
  // Per entry of `proxies`: the mesh's world bounding box. A ray whose origin lies outside it
  // starts outside; only the others are traced backwards for the crossings behind the origin.
  std::vector<std::array<glm::dvec3, 2>> proxyBoxes;
  const ProxyTracer* tracer = nullptr;  // null: brute-force crossings (common/mesh.hpp)
};

// The reference's lattice arithmetic for one ray in index space.
// Voxel (i, j, k) in brick order: macrocell after macrocell (8^3 voxels each, x fastest, the
// cells in the grid's order), so that the voxels of a cell share eight cache lines.
inline std::size_t brickedIndex(const std::array<int, 3>& cells, const std::array<int, 3>& ijk) {
  const std::size_t cell =
      std::size_t(ijk[0] >> 3) +
      std::size_t(cells[0]) * (std::size_t(ijk[1] >> 3) + std::size_t(cells[1]) * (ijk[2] >> 3));
  return cell * 512 + std::size_t((ijk[0] & 7) | (ijk[1] & 7) << 3 | (ijk[2] & 7) << 6);
}

inline std::uint16_t voxelOwner(const WalkContext& c, std::size_t voxel) {
  return c.owners->at(voxel);
}

struct LatticeRay {
  glm::dvec3 origin{0.0}, direction{0.0};
  double dt = 1.0, depthPerT = 1.0;
  long first = 0, last = -1;  // the lattice indices inside the grid's slab, clipped

  double t(long k) const { return double(k) * dt; }
  double depth(long k) const { return t(k) * depthPerT; }
  glm::dvec3 position(long k) const { return origin + t(k) * direction; }
  // The position plus one half along axis a: its floor is the nearest voxel index.
  double shifted(long k, int a) const { return position(k)[a] + 0.5; }
};

// Nearest voxel index along one axis of index-space coordinate u: floor(u + 1/2), which is the
// truncation wherever u + 1/2 >= 0 (every point inside the grid).
inline int nearestVoxelInside(double u) { return int(u + 0.5); }

// The lattice indices of the ray whose samples may lie in the index-space box [lo, hi], one
// index of margin on each side, clipped to the ray's; false when there is none.
bool latticeRangeInBox(const LatticeRay& r, const glm::dvec3& lo, const glm::dvec3& hi, long& k0,
                       long& k1);

// The index-space box that holds every sample whose nearest voxel lies in the macrocells lo..hi
// (inclusive, cell coordinates) of a grid of `dims` voxels: a sample whose nearest voxel is v lies
// in [v - 1/2, v + 1/2] per axis, and half a voxel more keeps the box conservative under any
// rounding of the slab test.
void cellRangeBox(const std::array<int, 3>& lo, const std::array<int, 3>& hi,
                  const std::array<int, 3>& dims, glm::dvec3& boxLo, glm::dvec3& boxHi);

struct Piece {
  long k0 = 0, k1 = -1;  // inclusive
  int owner = -1;
  // The block of agreeing macrocells that holds every sample's nearest voxel: its level (0: one
  // macrocell; always 0 in a mixed cell) and the macrocell where the walk entered it, by index
  // and by position in the macrocell grid (the block is that position >> level).
  int blockLevel = 0;
  std::size_t cell = 0;
  std::array<int, 3> cellCoordinate{0, 0, 0};
};

class LatticeWalker {
 public:
  // reverse: the pieces from the ray's far end back to its start (each piece still has
  // k0 <= k1), the same pieces as forward, in the opposite order. Only without proxies.
  // crossings: this ray's proxy crossings when the caller traced them already (per proxy, as
  // ProxyTracer::crossings gives them); null: traced here.
  LatticeWalker(const WalkContext& context, const Ray& worldRay, bool reverse = false,
                const std::vector<std::vector<double>>* crossings = nullptr);

  const LatticeRay& ray() const { return ray_; }
  bool empty() const { return ray_.first > ray_.last; }

  // The next piece with an owner, in ray order (reverse order for a reverse walker); false at
  // the end of the ray.
  bool next(Piece& piece);

  // Goes on with another context of the same frame and ray (other cell owners and pyramid, the
  // same grid, lattice and proxies), from the next lattice index.
  void switchContext(const WalkContext& context) {
    contextPtr_ = &context;
    cellEnd_ = k_ - 1;
    cellStart_ = k_ + 1;
  }

  // The lattice index the walk goes on from.
  long position() const { return k_; }
  // Goes on from lattice index k when it lies ahead (forward: above the current index; reverse:
  // below it): the indices in between are never produced, and a piece that would have run
  // across k starts (reverse: ends) at k. The block exits are found again from k.
  void skipTo(long k) {
    if (reverse_ ? k >= k_ : k <= k_) return;
    k_ = k;
    cellEnd_ = k_ - 1;
    cellStart_ = k_ + 1;
  }

  // Goes on from lattice index k, behind the current index or ahead of it. Only for forward
  // walks without proxies (no crossing state to wind back); the block exits are found again from
  // k, so the pieces from k on are the ones a walk that reached k would give.
  void restartAt(long k) {
    k_ = k;
    cellEnd_ = k_ - 1;
    cellStart_ = k_ + 1;
  }

  const std::array<int, 3>& dims() const { return ctx().dims; }
  // The owner of lattice point k as the owner volume has it (-1: none, or outside the grid),
  // without moving the walk. Only for contexts without proxies, whose owners are the volume's.
  int volumeOwnerAt(long k) const {
    std::array<int, 3> ijk{};
    if (!voxelOf(k, ijk)) return -1;
    const std::uint16_t owner = voxelOwner(ctx(), brickedIndex(ctx().cells, ijk));
    return owner == 0xffff ? -1 : int(owner);  // kNoOwner
  }

  // A reverse walker of the same ray in `context` (the same grid and lattice, no proxies), from
  // the ray's far end, as LatticeWalker(context, ray, true) would be, without the slab clip again.
  LatticeWalker reverseOnSameRay(const WalkContext& context) const;

  // Nearest voxel of lattice point k; false when it is outside the grid.
  bool voxelOf(long k, std::array<int, 3>& ijk) const;
  std::size_t voxelIndex(const std::array<int, 3>& ijk) const {
    return std::size_t(ijk[0]) +
           std::size_t(ctx().dims[0]) *
               (std::size_t(ijk[1]) + std::size_t(ctx().dims[1]) * std::size_t(ijk[2]));
  }

 private:
  bool enterCell(int dir);
  bool nextReverse(Piece& piece);
  // The block of the cell of voxel `ijk`: sets cell_, cellOwner_; returns the block's level.
  int locateBlock(const std::array<int, 3>& ijk);
  long cellChange(int axis, int blockCoordinate, int blockSide, int dir) const;
  int ownerAt(long k) const;
  // The owner of lattice point k of the current mixed cell: from the run the SIMD walk filled
  // on entering the cell, else ownerAt.
  int mixedOwner(long k) const {
    if (!runActive_) return ownerAt(k);
    return resolve(runOwners_[std::size_t(reverse_ ? runFirst_ - k : k - runFirst_)]);
  }
  // Enters a mixed cell by the SIMD walk: its exit and every lattice point's voxel owner at
  // once (instead of cellChange, then ownerAt point by point).
  void enterMixedCell(int dir);
  void advanceProxies();
  // The owner of a sample whose voxel's owner is `voxelOwner` (kNoOwner: none), proxies
  // considered. Inline for the common case without proxies: it runs once per point of a mixed
  // cell.
  int resolve(std::uint16_t voxelOwner) const {
    const int owner = voxelOwner == 0xffff ? -1 : int(voxelOwner);  // kNoOwner
    return flips_.empty() ? owner : resolveWithProxies(owner);
  }
  int resolveWithProxies(int owner) const;

  const WalkContext* contextPtr_;
  const WalkContext& ctx() const { return *contextPtr_; }
  LatticeRay ray_;
  long k_ = 0;
  bool reverse_ = false;
  long cellEnd_ = -1;     // last k of the current cell
  long cellStart_ = 0;    // reverse: first k of the current cell
  std::size_t cell_ = 0;  // the level-0 macrocell where the current block was entered
  std::array<int, 3> cellCoordinate_{0, 0, 0};  // cell_'s position in the macrocell grid
  int blockLevel_ = 0;                          // the current block's level
  std::uint16_t cellOwner_ = 0;
  glm::dvec3 kPerIndex_{0.0};  // 1 / (direction · Δt): the cell-boundary estimates
  // Per axis, the last block boundary found: the first k outside block `coordinate` of `side`
  // voxels (reverse: the last k before k_ outside it). Still right while the walk stays in that
  // block along the axis.
  std::array<long, 3> exitK_{-1, -1, -1};
  std::array<int, 3> exitCoordinate_{-1, -1, -1}, exitSide_{0, 0, 0};
  // Proxies: lattice indices where a proxy's inside/outside state flips, per proxy, ascending.
  std::vector<std::vector<long>> flips_;
  std::vector<std::size_t> flipCursor_;
  std::vector<std::uint8_t> inside_;
  long nextFlip_ = 0;
  // Mixed cells by the SIMD walk (only where a ray's lattice points in one macrocell are
  // certainly fewer than kCellRunCapacity): the voxel owners of the current cell's points from
  // runFirst_ on, in walk order.
  bool runFits_ = false, runActive_ = false;
  long runFirst_ = 0;
  std::array<std::uint16_t, kCellRunCapacity> runOwners_;
};

}  // namespace idvr::fast
