#include "owner_volume.hpp"

#include <algorithm>

#include "idvr/parallel.hpp"
#include "scene_data.hpp"

namespace idvr::fast {

template <typename Owner>
OwnerVolume OwnerVolume::compact(const std::array<int, 3>& dims, const LayerFill<Owner>& fill,
                                 Owner none, std::vector<Owner>& blocks) {
  OwnerVolume volume;
  const std::array<int, 3> cells = macrocellCounts(dims);
  const int side = 1 << kMacrocellShift;
  const std::size_t layerCells = std::size_t(cells[0]) * cells[1];
  volume.cells_.assign(layerCells * cells[2], 0);
  // Per layer, the blocks of its mixed cells in cell order; the cells' entries hold the block's
  // index within the layer until the layers are joined.
  std::vector<std::vector<Owner>> layerBlocks(static_cast<std::size_t>(cells[2]));
  parallelFor(0, cells[2], [&](int cz) {
    std::vector<Owner> layer(layerCells * 512, none);
    fill(cz, layer.data());
    std::vector<Owner>& mine = layerBlocks[std::size_t(cz)];
    for (int cy = 0; cy < cells[1]; ++cy)
      for (int cx = 0; cx < cells[0]; ++cx) {
        const std::size_t local = std::size_t(cx) + std::size_t(cells[0]) * cy;
        const Owner* voxels = layer.data() + local * 512;
        // The cell's owner over its voxels inside the grid (as the reference sees them).
        auto at = [&](int i, int j, int k) {
          return voxels[std::size_t((i & 7) | (j & 7) << 3 | (k & 7) << 6)];
        };
        const Owner first = at(0, 0, 0);
        bool differs = false;
        for (int k = 0; k < std::min(side, dims[2] - cz * side) && !differs; ++k)
          for (int j = 0; j < std::min(side, dims[1] - cy * side) && !differs; ++j)
            for (int i = 0; i < std::min(side, dims[0] - cx * side); ++i)
              if (at(i, j, k) != first) {
                differs = true;
                break;
              }
        std::uint32_t& entry = volume.cells_[layerCells * std::size_t(cz) + local];
        if (differs) {
          entry = std::uint32_t(mine.size() / 512);
          mine.insert(mine.end(), voxels, voxels + 512);
        } else {
          entry = kSingle | (first == none ? kNoOwner : std::uint16_t(first));
        }
      }
  });
  std::size_t total = 0;
  for (const std::vector<Owner>& mine : layerBlocks) total += mine.size();
  blocks.reserve(total);
  for (int cz = 0; cz < cells[2]; ++cz) {
    const std::uint32_t offset = std::uint32_t(blocks.size() / 512);
    for (std::size_t c = layerCells * std::size_t(cz); c < layerCells * std::size_t(cz + 1); ++c)
      if (!(volume.cells_[c] & kSingle)) volume.cells_[c] += offset;
    std::vector<Owner>& mine = layerBlocks[std::size_t(cz)];
    blocks.insert(blocks.end(), mine.begin(), mine.end());
    std::vector<Owner>().swap(mine);
  }
  return volume;
}

OwnerVolume OwnerVolume::build(const std::array<int, 3>& dims,
                               const LayerFill<std::uint8_t>& fill) {
  std::vector<std::uint8_t> blocks;
  OwnerVolume volume = compact(dims, fill, std::uint8_t(0xff), blocks);
  volume.narrow_ = std::move(blocks);
  return volume;
}

OwnerVolume OwnerVolume::build(const std::array<int, 3>& dims,
                               const LayerFill<std::uint16_t>& fill) {
  std::vector<std::uint16_t> blocks;
  OwnerVolume volume = compact(dims, fill, kNoOwner, blocks);
  volume.wide_ = std::move(blocks);
  return volume;
}

namespace {

template <typename Owner>
OwnerVolume::LayerFill<Owner> copyLayers(const std::array<int, 3>& dims, const Owner* dense) {
  const std::array<int, 3> cells = macrocellCounts(dims);
  const std::size_t layer = std::size_t(cells[0]) * cells[1] * 512;
  return [dense, layer](int cz, Owner* out) {
    std::copy(dense + layer * std::size_t(cz), dense + layer * std::size_t(cz + 1), out);
  };
}

}  // namespace

OwnerVolume OwnerVolume::fromBricked(const std::array<int, 3>& dims, const std::uint8_t* narrow) {
  return build(dims, copyLayers(dims, narrow));
}

OwnerVolume OwnerVolume::fromBricked(const std::array<int, 3>& dims, const std::uint16_t* wide) {
  return build(dims, copyLayers(dims, wide));
}

}  // namespace idvr::fast
