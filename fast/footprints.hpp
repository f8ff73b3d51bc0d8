// The footprint pass: per pixel and object, whether the ray meets the object and its first and
// last depths (docs/model.md, "Footprints"), by the exact lattice walk, leaving out the lattice
// indices where no object it still looks for can be (docs/fast.md, "Where an object cannot be").
#pragma once

#include "frame.hpp"
#include "importance.hpp"

namespace idvr::fast {

// The footprints that `needs` asks for (importance.hpp): coverage always, first and last depths
// where a map reads them.
Footprints traceFootprints(const Frame& f, const MapNeeds& needs);

}  // namespace idvr::fast
