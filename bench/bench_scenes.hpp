// Scenes for the benchmarks: the real example scenes (loaded once per process) and the spheres
// phantom at several sizes, built the way tests/support/scene_builder does (copied here because
// that library pulls in GoogleTest).
#pragma once

#include <memory>
#include <string>

#include "idvr/scene.hpp"

namespace idvr::bench {

// "engine" / "ct-head": examples/<name>.json with data from IDVR_DATA or the IDVR_DATA_DIR
// macro; "spheres-<n>": the phantom. Throws (InputError, std::exception) when data is missing.
std::shared_ptr<const Scene> benchScene(const std::string& name);

// The bytes of every volume of the scene's step 0, as stored (no widening).
std::size_t rawVolumeBytes(const Scene& scene);

// The scene's camera moved on its orbit to `azimuthDegrees`, keeping distance and elevation.
Camera cameraAtAzimuth(const Scene& scene, double azimuthDegrees);

}  // namespace idvr::bench
