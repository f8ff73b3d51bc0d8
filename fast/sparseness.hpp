// The voxel-selecting levels of sparseness (docs/model.md section 9), precomputed as tables:
// the screen-door rank of every position in a P×P×P cell and the thinning rank of every voxel
// of an object. The definitions repeat reference/sparseness.cpp operation for operation, so the
// keep/drop decision of every voxel is the reference's (both in double precision).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "idvr/volume.hpp"

namespace idvr::fast {

// rank[a + P (b + P c)] for the cell position (a, b, c): corner, lines, faces, interior; within
// each class by the dispersed (bit-reversed Morton) key.
std::vector<int> screenDoorRanks(int period);

// Rank in [0, 1) of each voxel in the object's thinning order (1 outside the object).
std::vector<double> thinningRanks(const Volume& field, const std::vector<std::uint8_t>& inside,
                                  double surfaceFraction);

}  // namespace idvr::fast
