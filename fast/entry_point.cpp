// The public entry point of a program linked against the fast backend.
#include "idvr/fast/renderer.hpp"

namespace idvr {

std::unique_ptr<Renderer> makeRenderer(std::shared_ptr<const Scene> scene) {
  return fast::makeRenderer(std::move(scene));
}
const char* backendName() { return "fast"; }

}  // namespace idvr
