// The search for each level's greatest last depth (docs/fast.md, "The greatest last depth"):
// conical cuts read an upper level's last depths only through their greatest value (Eq. 1's
// e_max), so the footprint pass need not walk every ray back from its far end.
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include "frame.hpp"
#include "importance.hpp"

namespace idvr::fast {

class GreatestLastDepthSearch {
 public:
  GreatestLastDepthSearch(const Frame& f, int tiles);

  // On the ray of `pixel` (in tile `tile`), the forward walk found `here`, the depth of a piece
  // of object o; its last depth is at lattice index `from` or before it, so at depth `bound` or
  // less (the float it rounds to). Kept for the search unless `bound` cannot raise the level's
  // greatest last depth. Safe to call from several tiles at once, from one thread per tile.
  void keep(int tile, int o, float here, long from, float bound, std::uint32_t pixel);

  // Per level above the lowest, walks the kept rays back from their far ends (on `backContext`)
  // while they may still raise the greatest last depth, and writes what they find into
  // fp.last. The level's greatest last depth is then the one every ray's walk back would give.
  void run(const WalkContext& backContext, Footprints& fp) const;

 private:
  struct PendingLast {
    long from = 0;
    float bound = 0.0f;
    std::uint32_t pixel = 0;
  };

  const Frame& f_;
  std::vector<std::vector<std::vector<PendingLast>>> pending_;  // per tile, per object
  // Per level, the greatest depth the forward walks found so far on rays they kept (a lower
  // bound of the level's greatest last depth, which any tile may raise).
  std::vector<std::atomic<float>> greatestFound_;
};

}  // namespace idvr::fast
