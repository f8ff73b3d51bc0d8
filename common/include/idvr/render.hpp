// The one rendering API. A Renderer is made once per scene (it may precompute per-volume data:
// footprints' meshes, macrocells, thinning ranks) and renders any number of frames.
// Each backend implements it in its own namespace (idvr::reference::makeRenderer,
// idvr::fast::makeRenderer); the thin library that a program links defines idvr::makeRenderer
// and idvr::backendName by forwarding to one of them.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "idvr/image.hpp"
#include "idvr/scene.hpp"

namespace idvr {

struct FrameRequest {
  std::optional<Camera> camera;         // default: the scene's camera
  std::optional<CompositingMode> mode;  // default: the scene's mode
  std::optional<int> width, height;     // default: the scene's render settings
  double time = 0.0;                    // picks the volume step and proxy transforms
  bool auxiliaryOutputs = false;        // fill RenderResult::aovs
  int threads = 0;                      // 0: all hardware threads
};

struct RenderStats {
  std::string backend;
  double milliseconds = 0.0;  // the whole frame, all passes included
  double footprintMilliseconds = 0.0;
  std::uint64_t rays = 0;
  std::uint64_t samples = 0;         // samples classified (transfer function evaluated)
  std::uint64_t samplesSkipped = 0;  // lattice points skipped by empty-space skipping
  std::uint64_t raysTerminatedEarly = 0;
  // Samples that terminated rays never reached: each such ray's lattice points inside the grid
  // after the sample that ended it.
  std::uint64_t samplesAfterTermination = 0;
  // Time steps whose per-step data (owners, sample bits, thinning ranks, hulls) the renderer
  // keeps after the frame for later frames; the reference keeps none.
  std::uint64_t cachedSteps = 0;
};

struct RenderResult {
  Image image;
  std::vector<Channel> aovs;  // names in docs/model.md, "Auxiliary outputs"
  RenderStats stats;
};

class Renderer {
 public:
  virtual ~Renderer() = default;
  // Throws InputError for a bad request (size out of range, degenerate camera);
  // RenderError for failures while rendering.
  virtual RenderResult render(const FrameRequest& request) = 0;
  virtual const char* backend() const = 0;
};

// Defined by the linked backend's thin library.
std::unique_ptr<Renderer> makeRenderer(std::shared_ptr<const Scene> scene);
const char* backendName();

// Image sizes accepted on each side.
inline constexpr int kMaxImageSide = 16384;

}  // namespace idvr
