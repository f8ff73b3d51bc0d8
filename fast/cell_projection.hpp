// Which pixels' rays may meet a sample whose nearest voxel lies in a set of macrocells: the
// projections of the set's boundary cells (docs/fast.md, "Where an object cannot be"). Shared by
// the footprint pass (per object) and the render pass (the live cells, live_region.hpp).
#pragma once

#include <cstdint>
#include <vector>

#include "frame.hpp"

namespace idvr::fast {

// cells: the set, ascending macrocell indices; inSet: per macrocell, 1 in the set. Per pixel
// (row-major, the frame's size), 1 where the ray may meet one of the set's samples; empty when
// every pixel may (a boundary box reaches behind a perspective eye).
//
// A ray that meets such a sample goes on from it and leaves the union of the cells through a face
// of a cell with a neighbour outside the union, in front of the eye; so the projections of those
// boundary cells' boxes (the cell's voxels grown by a voxel, half of it margin for rounding, and
// a pixel more on every side) cover every such pixel.
std::vector<std::uint8_t> cellSetMask(const Frame& f, const std::vector<std::uint32_t>& cells,
                                      const std::vector<std::uint8_t>& inSet);

}  // namespace idvr::fast
