// One ray's render pass (docs/fast.md, "Data layout and the frame"): phase A walks the lattice
// into events and kernel lanes, phase B classifies the lanes with the SIMD kernel, phase C
// composites the events in ray order, chunk after chunk until the ray ends or terminates.
#pragma once

#include <cstdint>
#include <vector>

#include "frame.hpp"
#include "kernels.hpp"
#include "ray_chunk.hpp"

namespace idvr::fast {

// Counts of one worker's rays, summed after the frame (integer sums: any order gives the same).
struct RayCounts {
  std::uint64_t classified = 0, skipped = 0, terminated = 0, afterTermination = 0;
};

struct Scratch {
  std::vector<Event> events;
  Slot slots[kSlots];
  int slotCount = 0;
  RayLights lights;
  bool allocated = false;
  RayCounts counts;
};
// The colour (and VPImC occluder) of pixel (x, y) and its counts; `sc` is the calling thread's.
PixelResult renderPixel(const Frame& f, int x, int y, const TileCrossings& crossings, Scratch& sc);

}  // namespace idvr::fast
