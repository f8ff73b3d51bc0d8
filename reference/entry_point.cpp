// The public entry point of a program linked against the reference backend.
#include "idvr/reference/renderer.hpp"

namespace idvr {

std::unique_ptr<Renderer> makeRenderer(std::shared_ptr<const Scene> scene) {
  return reference::makeRenderer(std::move(scene));
}
const char* backendName() { return "reference"; }

}  // namespace idvr
