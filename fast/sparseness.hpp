// The voxel-selecting levels of sparseness (docs/model.md section 9), precomputed as tables:
// the screen-door rank of every position in a P×P×P cell and the thinning order of the voxels
// of an object. The definitions repeat reference/sparseness.cpp operation for operation, so the
// keep/drop decision of every voxel is the reference's (both in double precision).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "idvr/large_buffer.hpp"
#include "idvr/volume.hpp"

namespace idvr::fast {

// rank[a + P (b + P c)] for the cell position (a, b, c): corner, lines, faces, interior; within
// each class by the dispersed (bit-reversed Morton) key.
std::vector<int> screenDoorRanks(int period);

// An object's thinning order: each voxel's position in it, 0 .. count - 1, and count for the
// voxels outside the object. The reference's rank of a voxel is position / count in double (so 1
// outside), and a sample is drawn at sparseness level S when that rank is below S: as the rank
// grows with the position, that is a position below drawnBelow(S). 4 bytes a voxel where the
// ranks took 8.
struct ThinningOrder {
  // Per voxel, and one more entry (0) of read slack.
  std::vector<std::uint32_t, UninitialisedLargeAllocator<std::uint32_t>> position;
  std::uint32_t count = 0;
  // The reference's rank of voxel v: position / count (1 where the object has no voxel).
  double rank(std::size_t v) const { return count ? double(position[v]) / double(count) : 1.0; }
  // How many positions p in 0 .. count have rank(p) < level (count + 1 when all do).
  std::uint64_t drawnBelow(double level) const;
};

// The object's thinning order; RenderError when the object has 2^32 - 1 voxels or more.
ThinningOrder thinningOrder(const Volume& field, std::span<const std::uint8_t> inside,
                            double surfaceFraction);

}  // namespace idvr::fast
