#include "footprint_bounds.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "cell_projection.hpp"
#include "idvr/parallel.hpp"

namespace idvr::fast {

std::vector<std::vector<std::uint8_t>> footprintMasks(const Frame& f) {
  const int n = int(f.scene->objects.size());
  std::vector<std::vector<std::uint8_t>> masks(static_cast<std::size_t>(n));
  const std::array<int, 3> cells = f.walk.cells;
  parallelFor(0, n, [&](int o) {
    if (f.extent[o] != Frame::Extent::Box) return;
    const CellBox& box = (*f.ownerCells)[o];
    // An object in most cells (typically the rest) is seen from nearly every pixel: not worth
    // the projection.
    if (2 * box.cells.size() > std::size_t(cells[0]) * cells[1] * cells[2]) return;
    std::vector<std::uint8_t> inSet(std::size_t(cells[0]) * cells[1] * cells[2], 0);
    for (const std::uint32_t c : box.cells) inSet[c] = 1;
    masks[std::size_t(o)] = cellSetMask(f, box.cells, inSet);
  });
  return masks;
}

TileHulls::TileHulls(const Frame& f, int x0, int y0,
                     const std::vector<std::vector<std::uint8_t>>& masks,
                     const std::vector<std::uint8_t>& lookedFor, const std::uint8_t* inPass)
    : x0_(x0), y0_(y0), hullOf_(f.hulls ? &f.hulls->hullOf() : nullptr) {
  // Without masks (the bounds are not usable) the walk takes no bounds at all.
  if (!hullOf_ || masks.empty()) {
    hullOf_ = nullptr;
    return;
  }
  count_ = f.hulls->hullCount();
  const int w = f.frame.width, h = f.frame.height, n = int(hullOf_->size());
  intervals_.resize(std::size_t(kTile) * kTile * std::size_t(count_));
  tileRays_.resize(std::size_t(kTile) * kTile);
  haveRay_.assign(std::size_t(kTile) * kTile, 0);
  constexpr int kBlock = 4, kPacket = RegionHulls::kPacket;
  static_assert(kBlock * kBlock == kPacket && kTile % kBlock == 0);
  Ray rays[kPacket];
  int valid[kPacket], slots[kPacket];
  std::vector<HullInterval> out(std::size_t(kPacket) * count_);
  for (int by = y0; by < std::min(h, y0 + kTile); by += kBlock)
    for (int bx = x0; bx < std::min(w, x0 + kTile); bx += kBlock) {
      int lanes = 0;
      bool anyValid = false;
      for (int y = by; y < std::min(h, by + kBlock); ++y)
        for (int x = bx; x < std::min(w, bx + kBlock); ++x) {
          const std::size_t pixel = std::size_t(y) * w + x;
          bool wanted = false;
          for (int o = 0; o < n && !wanted && (!inPass || inPass[pixel]); ++o)
            wanted = (*hullOf_)[o] >= 0 && lookedFor[o] && (masks[o].empty() || masks[o][pixel]);
          rays[lanes] = f.rays(x, y);
          tileRays_[std::size_t((y - y0) * kTile + (x - x0))] = rays[lanes];
          valid[lanes] = wanted ? 1 : 0;
          slots[lanes++] = (y - y0) * kTile + (x - x0);
          anyValid = anyValid || wanted;
        }
      if (!anyValid) continue;
      for (int r = 0; r < lanes; ++r) haveRay_[std::size_t(slots[r])] = 1;
      for (int r = lanes; r < kPacket; ++r) {
        rays[r] = rays[0];
        valid[r] = 0;
      }
      f.hulls->trace(rays, valid, out.data());
      for (int r = 0; r < lanes; ++r)
        std::copy_n(out.begin() + std::ptrdiff_t(r) * count_, count_,
                    intervals_.begin() + std::ptrdiff_t(slots[r]) * count_);
    }
}

bool TileHulls::narrow(int x, int y, int o, const LatticeRay& r, long& k0, long& k1) const {
  if (!hullOf_ || (*hullOf_)[o] < 0) return true;
  const HullInterval& stretch =
      intervals_[std::size_t((y - y0_) * kTile + (x - x0_)) * count_ + (*hullOf_)[o]];
  if (!stretch.meets()) return false;
  k0 = std::max(k0, long(std::floor(double(stretch.enter) / r.dt)) - 1);
  if (std::isfinite(stretch.leave))
    k1 = std::min(k1, long(std::ceil(double(stretch.leave) / r.dt)) + 1);
  return k0 <= k1;
}

}  // namespace idvr::fast
