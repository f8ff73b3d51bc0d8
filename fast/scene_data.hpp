// What the fast renderer precomputes per scene: views of the fields with their macrocell value
// ranges, transfer-function tables, and per time step the voxel owner volume, the "may
// contribute" bit of every (object, macrocell), the sample bits and the thinning ranks
// (docs/fast.md).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "idvr/large_buffer.hpp"
#include "idvr/scene.hpp"
#include "kernels.hpp"
#include "owner_volume.hpp"
#include "sparseness.hpp"

namespace idvr::fast {

inline constexpr int kMacrocellShift = 3;  // 8^3 voxels

// Macrocells per axis of a grid (the last one may be partial).
std::array<int, 3> macrocellCounts(const std::array<int, 3>& dims);

// A view of a field's voxels (the volume's own storage, in its own type), and the min/max of
// every macrocell over its voxels plus one voxel on each side (a sample whose nearest voxel is in
// the cell interpolates voxels up to one beyond it).
struct FieldData {
  FieldView view;
  std::array<int, 3> cells{0, 0, 0};
  std::vector<float> cellMin, cellMax;
  double shadingFade = 0.0;  // g_flat of the volume (shadingFadeGradient)
};
FieldData makeFieldData(const Volume& volume);

struct TransferData {
  std::vector<float> values, rgba[4];
  std::vector<std::int32_t> binStart;
  std::vector<float> lanes;
  TransferTable table;
};
TransferData makeTransferData(const TransferFunction& tf);

// The macrocells (inclusive, in cell coordinates) that hold an object's voxels: the box of every
// cell where the object owns at least one voxel. `any` is false when it owns none.
struct CellBox {
  bool any = false;
  std::array<int, 3> lo{0, 0, 0}, hi{-1, -1, -1};
  std::vector<std::uint32_t> cells;  // the macrocells where it owns voxels, ascending
};

// One byte per block of macrocells at every level (as CellPyramid's: level 0 the macrocells,
// level L + 1 the 2x2x2 blocks of level L, up to one block): whether the block is marked.
struct BlockMarks {
  std::vector<std::vector<std::uint8_t>> levels;
  std::vector<std::array<int, 3>> levelDims;  // per level, in blocks
  // Whether the block of `level` around macrocell `cell` is marked (false past the levels).
  bool marked(int level, const std::array<int, 3>& cell) const {
    if (std::size_t(level) >= levels.size()) return false;
    const auto& d = levelDims[std::size_t(level)];
    return levels[std::size_t(level)]
                 [std::size_t(cell[0] >> level) +
                  std::size_t(d[0]) * (std::size_t(cell[1] >> level) +
                                       std::size_t(d[1]) * std::size_t(cell[2] >> level))] != 0;
  }
  // The levels above levels[0] (which the caller fills, per macrocell): a block is marked when
  // all its blocks one level down are.
  void addCoarserLevels();
};

// One bit per trilinear cell (named by its low corner voxel, 0 .. max(n - 2, 0) per axis, as
// the kernel picks it) of the box `lo` .. lo + cells - 1 that holds the cells of every sample in
// a macrocell where a covered object may contribute (the only samples ever tested), x fastest:
// clear when every covered object has a transfer function of opacity exactly 0 over the eight
// voxel values the cell interpolates, so that a plain-DVR sample of any of them there has
// opacity 0 (walk_kernels.hpp, LiveQuery); set otherwise.
struct SampleBits {
  std::array<int, 3> lo{0, 0, 0}, cells{1, 1, 1};
  std::vector<std::uint64_t> words;
  // Per block: marked when the bit of every cell that a sample whose nearest voxel lies in the
  // block can use is set, so that a piece there needs no per-sample test. Unmarked where no
  // covered object may contribute (those cells may lie outside the box).
  BlockMarks allLive;
  bool blockAllLive(int level, const std::array<int, 3>& cell) const {
    return allLive.marked(level, cell);
  }
};

// Marked per macrocell when every voxel that a sample whose nearest voxel lies there can read,
// the gradient's stencil included (8c - 2 .. 8c + 9 per axis, clamped to the grid), is exactly
// +0, and per coarser block when its eight are. The kernel's value and gradient of such a sample
// are then +0 exactly, whatever its lerp weights (+0 * t + +0 * (1 - t) = +0), so a sample of a
// transfer function of opacity 0 at 0 adds exactly nothing to any local style but the segment's
// sample count and MIP's largest value.
using ZeroBlocks = BlockMarks;

// Whether the transfer function's opacity is exactly 0 at the value 0 in the kernel's
// evaluation: 0 lies in a span of zero-opacity control points (or past an end point of opacity
// 0), or the function has no points.
bool opacityZeroAtZero(const TransferFunction& tf);

// Lazily computed, thread-safe per-step data.
class StepCache {
 public:
  explicit StepCache(const Scene& scene) : scene_(scene) {}
  // Per voxel: the highest-priority object with a voxel-based region (labels, value ranges,
  // rest) that contains the voxel, or kNoOwner. Proxies are decided per sample by the caller.
  const OwnerVolume& owners(int step, const std::vector<int>& priority);
  // Per macrocell (8^3 voxels, the grid's cells): the owner of all its voxels, kNoOwner when no
  // voxel has one, kMixedCell (lattice_walk.hpp) when they differ.
  const std::vector<std::uint16_t>& cellOwners(int step, const std::vector<int>& priority);
  // The same, counting only voxels whose owner has `keep[owner]` set (others as no owner).
  const std::vector<std::uint16_t>& keptCellOwners(int step, const std::vector<int>& priority,
                                                   const std::vector<std::uint8_t>& keep);
  // Per object: the cells where it owns voxels (owners()); proxies own none here.
  const std::vector<CellBox>& ownerBoxes(int step, const std::vector<int>& priority);
  // Per macrocell: whether the object's transfer function has non-zero opacity over the range.
  const std::vector<std::uint8_t>& contributes(int object, int step, const FieldData& field);
  // The sample bits of the step over the given objects (skipped by macrocell, each with a
  // zero-opacity span in its transfer function; with the fields they sample and their
  // "contributes" bits). Computed on the first call for the step.
  struct Covered {
    int object;
    const FieldData* field;
    const std::vector<std::uint8_t>* contributes;
  };
  const SampleBits& sampleBits(int step, const std::vector<Covered>& objects);
  // The zero blocks of a field (scene volume `volume`) at a step, computed on the first call.
  const ZeroBlocks& zeroBlocks(int volume, int step, const FieldData& field);
  // The reference's thinning order for the object at the step (reproduced in sparseness.cpp;
  // empty for an object without a field).
  const ThinningOrder& thinning(int object, int step, const std::vector<int>& priority);

  // Drops what is held for every step not in `keep` (a step is the `step` argument above). The
  // references handed out for a dropped step die with it, so no one may hold them: the renderer
  // calls this between frames.
  void retainOnly(const std::vector<int>& keep);
  // The steps something is held for, ascending.
  std::vector<int> heldSteps();

 private:
  // Calls visit(map, stepOf) for every per-step map, stepOf(key) naming the key's step.
  template <typename Visit>
  void forEachStepMap(const Visit& visit);

  const Scene& scene_;
  std::mutex mutex_;
  std::map<int, OwnerVolume> owners_;
  std::map<int, std::vector<std::uint16_t>> cellOwners_;
  std::map<int, std::vector<CellBox>> ownerBoxes_;
  std::map<std::pair<int, std::vector<std::uint8_t>>, std::vector<std::uint16_t>> keptCellOwners_;
  std::map<std::pair<int, int>, std::vector<std::uint8_t>> contributes_;
  std::map<std::pair<int, int>, ThinningOrder> thinning_;
  std::map<int, SampleBits> sampleBits_;
  std::map<std::pair<int, int>, ZeroBlocks> zeroBlocks_;
};

}  // namespace idvr::fast
