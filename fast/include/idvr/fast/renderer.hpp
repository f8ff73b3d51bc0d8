// The fast backend: SIMD (Highway, runtime dispatch), TBB over tiles, empty-space skipping and
// Embree footprints; it renders what the reference renders (docs/fast.md).
#pragma once

#include <memory>

#include "idvr/render.hpp"

namespace idvr::fast {

std::unique_ptr<Renderer> makeRenderer(std::shared_ptr<const Scene> scene);

}  // namespace idvr::fast
