// The voxel owner volume: per voxel, the highest-priority voxel-region object that contains it
// (labels, value ranges, rest; proxies are decided per sample). Stored per macrocell of 8^3
// voxels: a cell whose voxels inside the grid all have one owner keeps that owner alone, a mixed
// cell its 512 voxels' owners in brick order (lattice_walk.hpp, brickedIndex; the padding of a
// partial cell past the grid's high faces holds "no owner"). One byte per voxel of a mixed
// cell when the scene has at most 254 objects, else two, and 4 B per cell.
//
// Why: a dense byte per voxel was the renderer's largest table after the volumes (16 MiB of
// engine's 256^3), while the walk reads voxel owners only in mixed cells, a few percent of the
// cells in the example scenes (engine 661 of 32768, ct-head 3055 of 14336); the cells' single
// owners it reads from the cell owners (docs/fast.md, "The owner volume").
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace idvr::fast {

inline constexpr std::uint16_t kNoOwner = 0xffff;
inline constexpr std::uint16_t kMixedCell = 0xfffe;  // cell owner: voxels of several owners

class OwnerVolume {
 public:
  OwnerVolume() = default;
  // Built one layer of macrocells (8 z slices, cz) at a time, so that no owner per voxel of the
  // whole grid is ever held: fill(cz, layer) writes the layer's owners in brick order
  // (cells[0] * cells[1] * 512 entries, all "no owner" before the call: 0xff narrow, kNoOwner
  // wide; the padding past the grid stays so). Layers are filled in parallel.
  template <typename Owner>
  using LayerFill = std::function<void(int cz, Owner* layer)>;
  static OwnerVolume build(const std::array<int, 3>& dims, const LayerFill<std::uint8_t>& fill);
  static OwnerVolume build(const std::array<int, 3>& dims, const LayerFill<std::uint16_t>& fill);
  // From one owner per voxel in brick order over every macrocell of the grid, padding included.
  static OwnerVolume fromBricked(const std::array<int, 3>& dims, const std::uint8_t* narrow);
  static OwnerVolume fromBricked(const std::array<int, 3>& dims, const std::uint16_t* wide);

  // The owner of voxel v (brick order), kNoOwner for none. A padding voxel of a single-owner
  // cell reads as that owner.
  std::uint16_t at(std::size_t v) const {
    const std::uint32_t entry = cells_[v >> 9];
    if (entry & kSingle) return std::uint16_t(entry);
    const std::size_t i = std::size_t(entry) * 512 + (v & 511);
    if (!narrow_.empty()) return narrow_[i] == 0xff ? kNoOwner : narrow_[i];
    return wide_[i];
  }
  // Macrocell c's voxel owners, for reading many of them: a mixed cell's block (narrow or wide,
  // indexed (i & 7) | (j & 7) << 3 | (k & 7) << 6), else neither and the one owner.
  struct CellVoxels {
    const std::uint8_t* narrow = nullptr;
    const std::uint16_t* wide = nullptr;
    std::uint16_t single = kNoOwner;
  };
  CellVoxels cellVoxels(std::size_t c) const {
    CellVoxels v;
    const std::uint32_t entry = cells_[c];
    if (entry & kSingle)
      v.single = std::uint16_t(entry);
    else if (!narrow_.empty())
      v.narrow = narrow_.data() + std::size_t(entry) * 512;
    else
      v.wide = wide_.data() + std::size_t(entry) * 512;
    return v;
  }
  // Macrocell c's owner over its voxels inside the grid: the one owner, kNoOwner when no voxel
  // has one, kMixedCell when they differ.
  std::uint16_t cellOwner(std::size_t c) const {
    return cells_[c] & kSingle ? std::uint16_t(cells_[c]) : kMixedCell;
  }
  std::size_t cellCount() const { return cells_.size(); }
  std::size_t mixedCellCount() const { return (narrow_.size() + wide_.size()) / 512; }

 private:
  template <typename Owner>
  static OwnerVolume compact(const std::array<int, 3>& dims, const LayerFill<Owner>& fill,
                             Owner none, std::vector<Owner>& blocks);

  static constexpr std::uint32_t kSingle = 0x80000000u;
  std::vector<std::uint32_t> cells_;  // per macrocell: kSingle | its owner, or its block's index
  std::vector<std::uint8_t> narrow_;  // the mixed cells' blocks of 512, 0xff for none
  std::vector<std::uint16_t> wide_;   // the same for scenes of 255 objects or more
};

}  // namespace idvr::fast
