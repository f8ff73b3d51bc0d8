#include "bench_scenes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <mutex>

#include "idvr/frame.hpp"
#include "idvr/phantom.hpp"
#include "idvr/scene_io.hpp"

#ifndef IDVR_SOURCE_DIR
#define IDVR_SOURCE_DIR "."
#endif

namespace idvr::bench {
namespace {

std::filesystem::path dataDir() {
  if (const char* env = std::getenv("IDVR_DATA"); env && *env) return env;
  return IDVR_DATA_DIR;
}

TransferFunction ramp(float lo, float hi, glm::vec3 colour, float alpha) {
  return TransferFunction({{lo, glm::vec4(colour, 0.0f)}, {hi, glm::vec4(colour, alpha)}});
}

void addVolume(Scene& scene, const std::string& name, Volume volume, VolumeRole role) {
  VolumeSeries series;
  series.name = name;
  series.role = role;
  series.steps.push_back(std::make_shared<const Volume>(std::move(volume)));
  scene.volumes.push_back(std::move(series));
}

Object labelObject(const std::string& name, double importance, int label, TransferFunction tf) {
  Object o;
  o.name = name;
  o.importance = importance;
  o.region = LabelRegion{1, {label}};
  o.appearance.field = 0;
  o.appearance.transferFunction = std::move(tf);
  return o;
}

// Tumour (focus) inside an organ inside a shell, which is the rest object: the importance modes
// have a focus that the context hides from every side.
std::shared_ptr<const Scene> spheresScene(int n) {
  SpheresPhantom phantom = makeSpheresPhantom(n);
  Scene scene;
  scene.file = "spheres-" + std::to_string(n);
  scene.times = {0.0};
  scene.lights = {Light{}};
  addVolume(scene, "field", std::move(phantom.field), VolumeRole::Field);
  addVolume(scene, "labels", std::move(phantom.labels), VolumeRole::Labels);
  scene.objects.push_back(
      labelObject("tumour", 10.0, 3, ramp(0.7f, 1.0f, {1.0f, 0.2f, 0.1f}, 0.9f)));
  scene.objects.push_back(labelObject("organ", 4.0, 2, ramp(0.4f, 0.6f, {0.9f, 0.8f, 0.3f}, 0.3f)));
  Object rest;
  rest.name = "rest";
  rest.region = RestRegion{};
  rest.appearance.field = 0;
  rest.appearance.transferFunction = ramp(0.1f, 0.3f, {0.4f, 0.6f, 0.9f}, 0.15f);
  scene.objects.push_back(std::move(rest));
  const Grid& g = scene.grid();
  const double radius = gridBoundingRadius(g);
  scene.camera = orbitCamera(gridCentre(g), 2.5 * radius, 30.0, 20.0, scene.orbit.up,
                             scene.orbit.front, Projection::Perspective, 30.0, 2.2 * radius);
  validateScene(scene);
  return std::make_shared<const Scene>(std::move(scene));
}

std::shared_ptr<const Scene> load(const std::string& name) {
  if (name.rfind("spheres-", 0) == 0) return spheresScene(std::stoi(name.substr(8)));
  SceneLoadOptions options;
  options.dataDir = dataDir();
  const std::filesystem::path file =
      std::filesystem::path(IDVR_SOURCE_DIR) / "examples" / (name + ".json");
  return std::make_shared<const Scene>(loadScene(file, options));
}

}  // namespace

std::shared_ptr<const Scene> benchScene(const std::string& name) {
  // One scene in memory at a time: the phantom at 512 and the real volumes together would
  // inflate the peak-memory counter of every later run.
  static std::mutex mutex;
  static std::string cachedName;
  static std::shared_ptr<const Scene> cached;
  std::lock_guard lock(mutex);
  if (cachedName != name || !cached) {
    cached.reset();
    cached = load(name);
    cachedName = name;
  }
  return cached;
}

std::size_t rawVolumeBytes(const Scene& scene) {
  std::size_t bytes = 0;
  for (const VolumeSeries& series : scene.volumes) bytes += series.steps.front()->byteCount();
  return bytes;
}

Camera cameraAtAzimuth(const Scene& scene, double azimuthDegrees) {
  const Grid& g = scene.grid();
  const glm::dvec3 centre = gridCentre(g);
  const glm::dvec3 offset = scene.camera.eye - centre;
  const double distance = glm::length(offset);
  const glm::dvec3 up = glm::normalize(scene.orbit.up);
  const double elevation =
      std::asin(std::clamp(glm::dot(offset / distance, up), -1.0, 1.0)) * 180.0 / M_PI;
  return orbitCamera(centre, distance, azimuthDegrees, elevation, scene.orbit.up, scene.orbit.front,
                     scene.camera.projection, scene.camera.fovYDegrees, scene.camera.orthoHeight);
}

}  // namespace idvr::bench
