// Resampling a volume onto another grid: what a segmentation made on another grid (cropped,
// at another resolution, or in another orientation) needs before it can share a scene with
// the volume it segments, since every volume of a scene lies on one voxel grid.
#pragma once

#include <cstddef>

#include "idvr/volume.hpp"

namespace idvr {

enum class Interpolation {
  Nearest,  // the source voxel whose cell holds the point: labels stay labels
  Linear,   // trilinear between the source's voxel centres: fields
};

struct ResampleResult {
  Volume volume;                 // on the target grid, in the source's voxel type
  std::size_t outsideCount = 0;  // target voxels whose centre lies outside the source's cells
};

// Samples `source` at the world position of every voxel centre of `target`. A centre outside
// the source's cells (index space [-0.5, dims - 0.5] on each axis, as Grid covers) gets `fill`.
// Nearest: the source voxel round-half-up(index) on each axis. Linear: trilinear between voxel
// centres, clamped to the edge voxels within the outer half voxel; integer types round half
// away from zero (Volume::setValueAt). NaN voxels of a float source propagate under Linear.
// InputError (field "fill") when `fill` does not fit the source's voxel type.
ResampleResult resampleOnto(const Volume& source, const Grid& target, Interpolation interpolation,
                            float fill = 0.0f);

}  // namespace idvr
