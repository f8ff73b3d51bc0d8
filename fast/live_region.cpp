#include "live_region.hpp"

#include <algorithm>

#include "cell_projection.hpp"
#include "frame.hpp"

namespace idvr::fast {

namespace {

// Whether the samples of object o in a macrocell whose "may contribute" bit is `contributes` may
// add to a pixel. Only a plain-DVR sample can add nothing at all: skipped (its transfer function
// is zero over the cell's values) or without a field. Any other style keeps a segment that a
// sample ends, and a sparse-style blend at a level below 1 is not plain.
bool mayAdd(const Frame& f, int o, bool contributes) {
  const Object& obj = f.object(o);
  if (obj.appearance.style != LocalStyle::Dvr) return true;
  if (obj.sparseness.scheme == SparsenessScheme::Style) return true;
  if (obj.appearance.field < 0) return false;
  if (!f.contributes[o]) return true;  // never skipped: classified, even if transparent
  return contributes;
}

}  // namespace

LiveRegion liveRegion(const Frame& f) {
  LiveRegion region;
  if (!f.skipping || !f.proxies.empty() || f.pyramid.codes.empty()) return region;
  region.active = true;
  const std::array<int, 3> cells = f.walk.cells;
  const std::vector<std::uint32_t>& codes = f.pyramid.codes[0];
  std::vector<std::uint8_t> inSet(codes.size(), 0);
  std::vector<std::uint32_t> live;
  std::array<int, 3> lo{cells[0], cells[1], cells[2]}, hi{-1, -1, -1};
  for (std::size_t c = 0; c < codes.size(); ++c) {
    const std::uint32_t code = codes[c];
    if (code == CellPyramid::kNone) continue;
    // A mixed cell's voxels have several owners: live, whichever they are.
    if (code != CellPyramid::kMixed && !mayAdd(f, int(code >> 1), (code & 1) != 0)) continue;
    inSet[c] = 1;
    live.push_back(std::uint32_t(c));
    const std::array<int, 3> at{int(c % std::size_t(cells[0])),
                                int(c / std::size_t(cells[0]) % std::size_t(cells[1])),
                                int(c / (std::size_t(cells[0]) * std::size_t(cells[1])))};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], at[a]);
      hi[a] = std::max(hi[a], at[a]);
    }
  }
  region.any = !live.empty();
  if (!region.any) return region;
  cellRangeBox(lo, hi, f.grid.dims, region.lo, region.hi);
  region.mask = cellSetMask(f, live, inSet);
  return region;
}

}  // namespace idvr::fast
