// `idvr render`: one frame, a turntable (--frames), or a time sequence (--time-range).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "commands.hpp"
#include "idvr/error.hpp"
#include "idvr/frame.hpp"
#include "idvr/image.hpp"
#include "idvr/render.hpp"
#include "idvr/scene_io.hpp"
#include "output_files.hpp"
#include "progress.hpp"

namespace idvr::cli {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxFrames = 100000;
constexpr int kMaxThreads = 4096;

struct RenderOptions {
  std::string scene;
  std::string output;
  std::string aov;
  std::string dataDir;
  std::string mode;
  std::optional<int> width, height;
  std::optional<double> azimuth, elevation, distance;
  std::optional<int> frames;
  std::optional<double> time;
  std::vector<double> timeRange;
  int threads = 0;
  bool stats = false;
};

struct PlannedFrame {
  FrameRequest request;
  fs::path output;
  fs::path aov;  // empty: none
  std::optional<double> azimuth, elevation;
};

std::string modeNames() {
  std::string names;
  for (int m = 0; m <= int(CompositingMode::Vpimc); ++m) {
    if (!names.empty()) names += ", ";
    names += compositingModeName(CompositingMode(m));
  }
  return names;
}

void requireSide(const std::optional<int>& side, const char* option) {
  if (side && (*side < 1 || *side > kMaxImageSide))
    throw InputError(
        "", option,
        "image side " + std::to_string(*side) + " is outside 1.." + std::to_string(kMaxImageSide));
}

// The file names every frame will write (numbered with --frames), checked before anything is
// read: none may be a folder, and no two may name the same file (an --aov spelled differently
// from --output, or through a link to the same folder, would replace it).
void checkOutputNames(const RenderOptions& o) {
  const int count = o.frames.value_or(1);
  // outputIdentity() of each name, with the folder (the same for every frame) resolved once.
  const fs::path outputFolder = canonicalFolder(o.output);
  const fs::path aovFolder = o.aov.empty() ? fs::path() : canonicalFolder(o.aov);
  std::unordered_map<std::string, std::pair<std::string, fs::path>> planned;
  planned.reserve(std::size_t(count) * (o.aov.empty() ? 1 : 2));
  auto add = [&](const fs::path& path, const std::string& option, const fs::path& folder) {
    const auto [at, fresh] =
        planned.emplace((folder / path.filename()).string(), std::pair{option, path});
    if (!fresh)
      throw InputError(path.string(), option,
                       "names the same file as " + at->second.first + " '" +
                           at->second.second.string() + "'; give another name");
  };
  for (int i = 0; i < count; ++i) {
    add(o.frames ? framePath(o.output, i, count) : fs::path(o.output), "--output", outputFolder);
    if (!o.aov.empty())
      add(o.frames ? framePath(o.aov, i, count) : fs::path(o.aov), "--aov", aovFolder);
  }
  // Which of the names are folders: one pass over each folder rather than a stat per name (a
  // sequence may have 200000 of them); a stat per name when a folder cannot be listed.
  std::vector<fs::path> folders = {outputFolder};
  if (!o.aov.empty() && aovFolder != outputFolder) folders.push_back(aovFolder);
  for (const fs::path& folder : folders) {
    std::error_code ec;
    fs::directory_iterator entries(folder, ec), end;
    for (; !ec && entries != end; entries.increment(ec)) {
      std::error_code ignored;
      if (!entries->is_directory(ignored)) continue;
      const auto at = planned.find((folder / entries->path().filename()).string());
      if (at != planned.end())
        throw InputError(at->second.second.string(), at->second.first,
                         "is a folder, not a file name");
    }
    if (ec)
      for (const auto& [identity, named] : planned) requireNotFolder(named.second, named.first);
  }
}

// Everything that can be checked without reading the scene, so that a bad argument never costs
// a volume read, let alone a render.
std::optional<CompositingMode> validateArguments(const RenderOptions& o) {
  requireImageExtension(o.output, "--output");
  requireWritableFolder(o.output, "--output");
  if (!o.aov.empty()) {
    requireExrExtension(o.aov, "--aov");
    requireWritableFolder(o.aov, "--aov");
  }
  requireSide(o.width, "--width");
  requireSide(o.height, "--height");
  requireImageLibrary(o.output);
  if (o.frames && (*o.frames < 1 || *o.frames > kMaxFrames))
    throw InputError("", "--frames",
                     "frame count " + std::to_string(*o.frames) + " is outside 1.." +
                         std::to_string(kMaxFrames));
  checkOutputNames(o);
  if (o.threads < 0 || o.threads > kMaxThreads)
    throw InputError("", "--threads",
                     "thread count " + std::to_string(o.threads) + " is outside 0.." +
                         std::to_string(kMaxThreads) + " (0: all hardware threads)");
  if (o.azimuth) requireFinite(*o.azimuth, "--azimuth");
  if (o.elevation) requireFinite(*o.elevation, "--elevation");
  if (o.distance) {
    requireFinite(*o.distance, "--distance");
    if (!(*o.distance > 0.0)) throw InputError("", "--distance", "distance must be positive");
  }
  if (o.time) requireFinite(*o.time, "--time");
  for (double t : o.timeRange) requireFinite(t, "--time-range");
  if (o.timeRange.size() == 2 && !std::isfinite(o.timeRange[1] - o.timeRange[0]))
    throw InputError("", "--time-range",
                     "the span from T0 to T1 is too large to step through (T1 - T0 overflows)");
  if (!o.timeRange.empty() && !o.frames)
    throw InputError("", "--time-range", "needs --frames (the number of frames from T0 to T1)");
  if (o.mode.empty()) return std::nullopt;
  const auto mode = parseCompositingMode(o.mode);
  if (!mode)
    throw InputError("", "--mode", "unknown mode '" + o.mode + "' (valid: " + modeNames() + ")");
  return mode;
}

// The orbit that --azimuth/--elevation/--distance/--frames turn the camera on, anchored at the
// scene camera: unspecified angles and the distance are read off the scene camera's eye.
struct Orbit {
  glm::dvec3 centre;
  double distance;
  double azimuth, elevation;
};

Orbit orbitFromScene(const Scene& scene, const RenderOptions& o) {
  Orbit orbit;
  orbit.centre = gridCentre(scene.grid());
  const glm::dvec3 offset = scene.camera.eye - orbit.centre;
  const double eyeDistance = glm::length(offset);
  const glm::dvec3 z = glm::normalize(scene.orbit.up);
  const glm::dvec3 front = scene.orbit.front - glm::dot(scene.orbit.front, z) * z;
  if (!(glm::length(front) > 0.0))
    throw InputError(scene.file.string(), "/camera/orbit_axes",
                     "orbit axes 'up' and 'front' are parallel");
  const glm::dvec3 x = glm::normalize(front);
  const glm::dvec3 y = glm::cross(z, x);
  double azimuth = 0.0, elevation = 0.0;
  if (eyeDistance > 0.0) {
    const glm::dvec3 unit = offset / eyeDistance;
    elevation = glm::degrees(std::asin(std::clamp(glm::dot(unit, z), -1.0, 1.0)));
    azimuth = glm::degrees(std::atan2(glm::dot(unit, y), glm::dot(unit, x)));
  }
  // The angles are read back through atan2/asin and come out a few ulps off the scene's own
  // orbit angles; rounding them to 1e-9 degrees makes frame 0 of a turntable the scene's camera
  // exactly (a sample lattice shifted by an ulp can flip a nearest-voxel membership test).
  auto tidy = [](double degrees) { return std::round(degrees * 1e9) / 1e9; };
  orbit.azimuth = o.azimuth.value_or(tidy(azimuth));
  orbit.elevation = o.elevation.value_or(tidy(elevation));
  // An orbit scene states its distance; only a scene with an explicit eye needs it measured.
  orbit.distance =
      o.distance.value_or(scene.orbit.distance > 0.0 ? scene.orbit.distance : eyeDistance);
  if (!(orbit.distance > 0.0))
    throw InputError(scene.file.string(), "/camera",
                     "the camera's eye is at the grid centre; give --distance for an orbit");
  return orbit;
}

// The options that put the camera on its orbit, for messages: "--azimuth, --elevation".
std::string orbitOptionNames(const RenderOptions& o) {
  std::string names;
  auto add = [&](bool given, const char* name) {
    if (given) names += (names.empty() ? "" : ", ") + std::string(name);
  };
  add(o.azimuth.has_value(), "--azimuth");
  add(o.elevation.has_value(), "--elevation");
  add(o.distance.has_value(), "--distance");
  add(o.frames && o.timeRange.empty(), "--frames");
  return names;
}

// The orbit camera, checked here so that a camera the options made impossible is reported
// against those options, not against the scene file's camera (which is valid).
Camera orbitCameraAt(const Scene& scene, const RenderOptions& o, const Orbit& orbit,
                     double azimuth) {
  Camera camera = orbitCamera(orbit.centre, orbit.distance, azimuth, orbit.elevation,
                              scene.orbit.up, scene.orbit.front, scene.camera.projection,
                              scene.camera.fovYDegrees, scene.camera.orthoHeight);
  try {
    camera.validate();
  } catch (const InputError& e) {
    std::ostringstream where;
    where << "the orbit camera at azimuth " << azimuth << ", elevation " << orbit.elevation
          << ", distance " << orbit.distance << " is unusable: " << e.message();
    throw InputError("", orbitOptionNames(o), where.str());
  }
  return camera;
}

std::vector<PlannedFrame> planFrames(const Scene& scene, const RenderOptions& o,
                                     std::optional<CompositingMode> mode) {
  const bool timeSequence = !o.timeRange.empty();
  const bool turntable = o.frames && !timeSequence;
  const bool orbiting = o.azimuth || o.elevation || o.distance || turntable;
  std::optional<Orbit> orbit;
  if (orbiting) orbit = orbitFromScene(scene, o);
  // Where the scene's own camera sits on the orbit, for --stats: the angles that --azimuth and
  // --elevation would take to render this view again. None for a camera on the orbit's axis
  // line or at the grid centre, which those options refuse as well.
  std::optional<Orbit> seen;
  if (!orbiting) try {
      seen = orbitFromScene(scene, o);
    } catch (const InputError&) {
    }

  const int count = o.frames.value_or(1);
  std::vector<PlannedFrame> frames(std::size_t(count), PlannedFrame{});
  for (int i = 0; i < count; ++i) {
    PlannedFrame& frame = frames[std::size_t(i)];
    FrameRequest& request = frame.request;
    request.mode = mode;
    request.width = o.width;
    request.height = o.height;
    request.threads = o.threads;
    request.auxiliaryOutputs = !o.aov.empty();
    request.time = o.time.value_or(0.0);
    if (timeSequence) {
      const double t0 = o.timeRange[0], t1 = o.timeRange[1];
      request.time = count == 1 ? t0 : t0 + (t1 - t0) * double(i) / double(count - 1);
      if (!std::isfinite(request.time))
        throw InputError("", "--time-range", "frame " + std::to_string(i) + "'s time overflows");
    }
    if (orbit) {
      const double azimuth = orbit->azimuth + (turntable ? 360.0 * double(i) / double(count) : 0.0);
      request.camera = orbitCameraAt(scene, o, *orbit, azimuth);
      // Reported in [0, 360): a turntable from 15 degrees ends near 375, the same view as 15.
      frame.azimuth = azimuth - 360.0 * std::floor(azimuth / 360.0);
      frame.elevation = orbit->elevation;
    } else if (seen) {
      frame.azimuth = seen->azimuth;
      frame.elevation = seen->elevation;
    }
    frame.output = o.frames ? framePath(o.output, i, *o.frames) : fs::path(o.output);
    if (!o.aov.empty()) frame.aov = o.frames ? framePath(o.aov, i, *o.frames) : fs::path(o.aov);
  }
  return frames;
}

nlohmann::json statsJson(const PlannedFrame& frame, const RenderResult& result,
                         CompositingMode mode, int index) {
  const RenderStats& s = result.stats;
  nlohmann::json j;
  j["frame"] = index;
  j["backend"] = s.backend;
  j["width"] = result.image.width();
  j["height"] = result.image.height();
  j["mode"] = compositingModeName(mode);
  j["time"] = frame.request.time;
  if (frame.azimuth) j["azimuth"] = *frame.azimuth;
  if (frame.elevation) j["elevation"] = *frame.elevation;
  j["output"] = frame.output.string();
  j["milliseconds"] = s.milliseconds;
  j["footprint_milliseconds"] = s.footprintMilliseconds;
  j["rays"] = s.rays;
  j["samples"] = s.samples;
  j["samples_skipped"] = s.samplesSkipped;
  j["rays_terminated_early"] = s.raysTerminatedEarly;
  j["samples_after_termination"] = s.samplesAfterTermination;
  j["cached_steps"] = s.cachedSteps;
  return j;
}

int runRender(const RenderOptions& o) {
  const std::optional<CompositingMode> mode = validateArguments(o);

  SceneLoadOptions loadOptions;
  if (!o.dataDir.empty()) loadOptions.dataDir = o.dataDir;
  const auto scene = std::make_shared<const Scene>(loadScene(o.scene, loadOptions));
  for (const std::string& warning : scene->warnings)
    std::fprintf(stderr, "idvr: warning: %s\n", warning.c_str());
  for (const std::string& warning : emptyRegionWarnings(*scene))
    std::fprintf(stderr, "idvr: warning: %s\n", warning.c_str());
  const std::vector<PlannedFrame> frames = planFrames(*scene, o, mode);
  throwIfInterrupted();

  std::unique_ptr<Renderer> renderer = makeRenderer(scene);
  const CompositingMode frameMode = mode.value_or(scene->compositing.mode);
  Progress progress(o.width.value_or(scene->render.width), o.height.value_or(scene->render.height),
                    o.frames ? int(frames.size()) : 0);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    throwIfInterrupted();
    const PlannedFrame& frame = frames[i];
    progress.startFrame(int(i));
    // The whole frame exists in memory before its files are created: a failed render writes
    // nothing. The image and its AOVs are staged and checked, then renamed into place together:
    // a failed write leaves neither (frames before it stay, each whole: docs/cli.md).
    RenderResult result = renderer->render(frame.request);
    if (result.stats.backend.empty()) result.stats.backend = renderer->backend();
    {
      WritingSection writing;
      StagedOutputs outputs;
      outputs.addImage(frame.output, "--output", result.image, scene->render.background);
      if (!frame.aov.empty()) outputs.addAovs(frame.aov, "--aov", result.image, result.aovs);
      outputs.commit();
    }
    if (o.stats) {
      std::printf("%s\n", statsJson(frame, result, frameMode, int(i)).dump().c_str());
      std::fflush(stdout);
    }
  }
  progress.finish();
  throwIfInterrupted();
  return kExitOk;
}

}  // namespace

Command addRenderCommand(CLI::App& parent) {
  auto options = std::make_shared<RenderOptions>();
  RenderOptions& o = *options;
  CLI::App* app = parent.add_subcommand("render", "Render a scene file to an image");
  app->footer(
      "With --frames N the outputs are numbered: OUT.png becomes OUT_0000.png .. OUT_<N-1>.png "
      "(the same for --aov).\n"
      "Without --time-range, --frames renders a turntable: frame i is at azimuth "
      "start + 360*i/N, where start is --azimuth or the scene camera's azimuth about the orbit "
      "axes.\n"
      "With --time-range T0 T1, --frames renders a time sequence: N times evenly from T0 to T1 "
      "inclusive, with the scene camera (or the orbit camera that --azimuth/--elevation/"
      "--distance describe).\n"
      "Valid modes: " +
      modeNames() +
      ".\n"
      "Exit codes: 0 ok, 1 failed while rendering, 2 bad input or usage, 130/143 interrupted.");
  app->add_option("scene", o.scene, "Scene file (JSON, docs/scene-format.md)")
      ->required()
      ->check(nonEmpty());
  app->add_option("-o,--output", o.output, "Output image: .png, .exr, .tif or .tiff")
      ->required()
      ->check(nonEmpty());
  app->add_option("--width", o.width, "Image width in pixels (default: the scene's)")
      ->transform(decimalInteger());
  app->add_option("--height", o.height, "Image height in pixels (default: the scene's)")
      ->transform(decimalInteger());
  app->add_option("--mode", o.mode, "Compositing mode (default: the scene's): " + modeNames())
      ->check(nonEmpty());
  app->add_option("--azimuth", o.azimuth,
                  "Orbit camera azimuth in degrees about the scene's orbit up axis")
      ->transform(decimalNumber());
  app->add_option("--elevation", o.elevation, "Orbit camera elevation in degrees")
      ->transform(decimalNumber());
  app->add_option("--distance", o.distance,
                  "Orbit camera distance from the grid centre (default: the scene camera's)")
      ->transform(decimalNumber());
  app->add_option("--frames", o.frames,
                  "Render N frames (turntable, or time sequence with --time-range)")
      ->transform(decimalInteger());
  auto* time = app->add_option("--time", o.time, "Time of the frame (picks the volume step)")
                   ->transform(decimalNumber());
  app->add_option("--time-range", o.timeRange,
                  "T0 T1: with --frames N, render N times evenly from T0 to T1 inclusive")
      ->expected(2)
      ->transform(decimalNumber())
      ->excludes(time);
  app->add_option("--aov", o.aov, "Also write the auxiliary outputs as a multi-channel EXR")
      ->check(nonEmpty());
  app->add_option("--threads", o.threads, "Worker threads (0: all hardware threads)")
      ->transform(decimalInteger());
  app->add_flag("--stats", o.stats, "Print one JSON object of render statistics per frame");
  app->add_option("--data", o.dataDir,
                  "Folder that ${data} in volume paths refers to (default: $IDVR_DATA or "
                  "../shared/data)")
      ->check(nonEmpty());
  return {app, [options] { return runRender(*options); }};
}

}  // namespace idvr::cli
