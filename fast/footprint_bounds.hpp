// Where the footprint pass need not look for an object (docs/fast.md, "Where an object cannot
// be"): the pixels whose rays may meet it, from the projections of its boundary cells, and the
// stretch of each such ray inside the object's Embree hull.
#pragma once

#include <cstdint>
#include <vector>

#include "frame.hpp"
#include "region_hulls.hpp"

namespace idvr::fast {

// Per object with a box extent: which pixels' rays may meet one of its samples (cellSetMask);
// empty when any may, and for objects of other extents.
std::vector<std::vector<std::uint8_t>> footprintMasks(const Frame& f);

// The hull intervals of a tile's rays (region_hulls.hpp), traced in 4x4 blocks of pixels as
// coherent 16-wide packets, for the pixels where the mask of some hulled object looked for holds.
class TileHulls {
 public:
  // masks: footprintMasks, or none when the bounds are not usable (then nothing is traced and
  // `narrow` keeps every range). lookedFor: per object, 1 where the pass looks for it. inPass:
  // per pixel of the frame, 1 where the current pass walks it (null: every pixel).
  TileHulls(const Frame& f, int x0, int y0, const std::vector<std::vector<std::uint8_t>>& masks,
            const std::vector<std::uint8_t>& lookedFor, const std::uint8_t* inPass);

  // The pixel's ray, as traced here when its block was, else computed.
  Ray ray(const Frame& f, int x, int y) const {
    const std::size_t slot = std::size_t((y - y0_) * kTile + (x - x0_));
    return !haveRay_.empty() && haveRay_[slot] ? tileRays_[slot] : f.rays(x, y);
  }

  // Narrows [k0, k1] to the lattice indices of the ray's stretch inside the object's hull, one
  // index of margin on each side; false when the ray misses the hull. Objects without a hull
  // keep their range. Only for pixels inside the object's mask (those are traced).
  bool narrow(int x, int y, int o, const LatticeRay& r, long& k0, long& k1) const;

 private:
  int x0_, y0_, count_ = 0;
  const std::vector<int>* hullOf_;
  std::vector<HullInterval> intervals_;  // per pixel of the tile, per hull
  std::vector<Ray> tileRays_;            // per pixel of the tile, where haveRay_
  std::vector<std::uint8_t> haveRay_;
};

}  // namespace idvr::fast
