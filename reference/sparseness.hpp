// The voxel-selecting levels of sparseness (paper V-B and V-C; docs/model.md): screen-door
// transparency and volume thinning decide, per nearest voxel, whether a sample is drawn at level S.
#pragma once

#include <array>
#include <vector>

#include "frame_context.hpp"

namespace idvr::reference {

// Rank of a voxel within its screen-door cell of period P, in [0, P^3): the cell's corner first,
// then the three lattice lines through it (so the last survivors form a wireframe lattice), then
// the three faces, then the interior; within each class a dispersed (bit-reversed Morton) order.
int screenDoorRank(const std::array<int, 3>& voxel, int period);
// The sample is drawn when (rank + 0.5) / P^3 < S: the visible fraction is S rounded to 1/P^3.
bool screenDoorVisible(const std::array<int, 3>& voxel, int period, double level);

// Volume thinning keys of one voxel: world-space gradient magnitude and iso-surface curvature
// magnitude sqrt(k1^2 + k2^2) = ||G||_F, G = -P H P / |g| (Kindlmann et al. 2003), both from
// central differences of the voxel values (one-sided at the grid's faces; the second differences
// of the nearest three voxels per axis).
struct ThinningKeys {
  double gradientMagnitude = 0.0;
  double curvatureMagnitude = 0.0;
};
ThinningKeys thinningKeys(const Volume& field, const std::array<int, 3>& voxel);

// Per-voxel keep fractions for one object: rank[v] in [0, 1) is the voxel's position in the
// object's thinning order divided by the object's voxel count (0 = kept longest); voxels outside
// the object hold 1. A voxel is drawn at level S when rank[v] < S.
// Order: the voxels in the top `surfaceFraction` by gradient magnitude are the strong
// iso-surfaces and come first, among themselves by decreasing curvature magnitude; the others
// follow by decreasing gradient magnitude. Ties go by the screen door's dispersed key over the
// whole grid, so that where many voxels tie (homogeneous regions, integer data) the kept ones
// spread evenly instead of the lowest indices surviving.
std::vector<double> thinningRanks(const Volume& field, const std::vector<std::uint8_t>& inside,
                                  double surfaceFraction);

}  // namespace idvr::reference
