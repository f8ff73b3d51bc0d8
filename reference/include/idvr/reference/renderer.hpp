// The reference backend: scalar, one ray at a time, the specification of docs/model.md in code.
#pragma once

#include <memory>

#include "idvr/render.hpp"

namespace idvr::reference {

std::unique_ptr<Renderer> makeRenderer(std::shared_ptr<const Scene> scene);

}  // namespace idvr::reference
