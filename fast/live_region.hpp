// Where a frame's render pass can leave a ray out: the macrocells whose samples may add to a
// pixel ("live"), the index-space box that holds them and the pixels whose rays may meet them.
// A sample outside every live cell adds nothing to any accumulator, and before the first live
// sample or after the last one it changes no state the compositing keeps (docs/fast.md,
// "Live cells"); so a ray is walked only over the lattice range inside the box, and not at all
// where the mask says it meets no live cell.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace idvr::fast {

struct Frame;

struct LiveRegion {
  bool active = false;             // the render pass clips rays to the region
  bool any = false;                // some cell is live
  glm::dvec3 lo{0.0}, hi{0.0};     // index space: every live cell's voxels, grown by one voxel
  std::vector<std::uint8_t> mask;  // per pixel, 1: the ray may meet a live cell; empty: all may
};

// Inactive without empty-space skipping and with proxies (they own samples in any cell, and
// without them every lattice point inside the grid has an owner, which the clip relies on:
// docs/fast.md, "Live cells").
LiveRegion liveRegion(const Frame& f);

}  // namespace idvr::fast
