// The cross-field rules of a scene, on the assembled Scene, so that scenes built in code get the
// same checks as scene files. Paths in messages are the scene file's JSON paths.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "idvr/error.hpp"
#include "idvr/render.hpp"
#include "idvr/scene_io.hpp"
#include "idvr/volume_io.hpp"
#include "scene_internal.hpp"

namespace idvr {

namespace fs = std::filesystem;

namespace scene_detail {

namespace {

using json_input::formatNumber;

bool finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

std::string dimsText(const Grid& g) {
  return std::to_string(g.dims[0]) + "x" + std::to_string(g.dims[1]) + "x" +
         std::to_string(g.dims[2]);
}

std::string vecText(const glm::dvec3& v) {
  // Appending (rather than "(" + ...) avoids a GCC 12 -Wrestrict false positive.
  std::string text = "(";
  text += formatNumber(v.x);
  text += ", ";
  text += formatNumber(v.y);
  text += ", ";
  text += formatNumber(v.z);
  text += ")";
  return text;
}

std::string gridDifference(const Grid& a, const Grid& b) {
  if (a.dims != b.dims) return "dims " + dimsText(a) + " vs " + dimsText(b);
  const glm::dvec3 d = glm::abs(a.spacing - b.spacing);
  const glm::dvec3 tolerance = 1e-4 * glm::abs(a.spacing);
  if (d.x > tolerance.x || d.y > tolerance.y || d.z > tolerance.z)
    return "spacing " + vecText(a.spacing) + " vs " + vecText(b.spacing);
  // The spacings agree per axis, yet a corner lies more than 1e-4 voxel off (Grid::sameAs): a
  // tiny spacing difference summed over many voxels, an origin, or a direction. Say which and by
  // how much, at the corner where the grids part most.
  const glm::dvec3 originA(a.indexToWorld[3]), originB(b.indexToWorld[3]);
  glm::dvec3 worstCorner(0.0);
  const double worst = a.largestCornerOffset(b, &worstCorner);
  std::string what;
  if (d != glm::dvec3(0.0)) what = "spacing " + vecText(a.spacing) + " vs " + vecText(b.spacing);
  if (originA != originB)
    what += (what.empty() ? "" : ", ") + ("origin " + vecText(originA) + " vs " + vecText(originB));
  const glm::dmat3 directionA(a.indexToWorld), directionB(b.indexToWorld);
  bool directionsDiffer = false;  // beyond the rounding that normalising different spacings adds
  for (int c = 0; c < 3; ++c)
    directionsDiffer = directionsDiffer || glm::length(glm::normalize(directionA[c]) -
                                                       glm::normalize(directionB[c])) > 1e-12;
  if (directionsDiffer) what += (what.empty() ? "" : ", ") + std::string("axis directions");
  if (what.empty()) what = "placement";
  return what + " differ: voxel " + vecText(worstCorner) + " lies " + formatNumber(worst) +
         " voxels apart in the two (at most 0.0001 allowed)";
}

// The command that puts a volume onto the scene's grid, for the "different grid" error. The
// result goes beside the scene file (the volume's own folder may be read-only, as
// /usr/share is), where the scene can name it by file name alone.
std::string resampleHint(const VolumeSeries& series, std::size_t step, const Volume& onto,
                         const fs::path& sceneFile) {
  const std::string source = series.steps[step]->sourcePath;
  const auto lower = [](std::string text) {
    std::transform(text.begin(), text.end(), text.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return text;
  };
  const std::string lead = "every volume of a scene lies on one voxel grid";
  fs::path named = fs::path(source).lexically_normal();
  if (named.filename().empty()) named = named.parent_path();  // a folder given as "dicom/"
  std::string stem = named.filename().string(), ext;
  for (const char* known : {".nii.gz", ".nii", ".nrrd", ".mha"}) {
    const std::size_t n = std::string(known).size();
    if (stem.size() > n && lower(stem).compare(stem.size() - n, n, known) == 0) {
      ext = stem.substr(stem.size() - n);
      stem.resize(stem.size() - n);
      break;
    }
  }
  if (ext.empty()) {  // a detached header, a DICOM folder, a slice stack: NIfTI
    const std::size_t dot = stem.find_last_of('.');
    if (dot != std::string::npos && dot > 0) stem.resize(dot);
    ext = ".nii.gz";
  }
  for (char& c : stem)
    if (c == '%') c = '_';  // a slice pattern's conversion
  const fs::path output = (sceneFile.empty() ? named.parent_path() : sceneFile.parent_path()) /
                          (stem + "_resampled" + ext);
  // A headerless file's layout is in the scene: the command states it (and a raw source's
  // result goes to a NIfTI file, whose header keeps the grid).
  const Volume& from = *series.steps[step];
  const std::string sourceLayout =
      from.rawLayout ? " " + rawLayoutArguments(*from.rawLayout) : std::string();
  const std::string ontoLayout =
      onto.rawLayout ? " " + rawLayoutArguments(*onto.rawLayout, "like-") : std::string();
  return lead + "; to resample it onto the first volume's by world position: idvr resample " +
         source + sourceLayout + " --like " + onto.sourcePath + ontoLayout + " --interpolation " +
         (series.role == VolumeRole::Labels ? "nearest" : "linear") + " -o " + output.string() +
         (from.rawLayout ? " (then give that file as its path, without the \"raw\" block)"
                         : " (then give that file as its path)");
}

std::string describeVolume(const VolumeSeries& series, std::size_t step, bool withRole) {
  std::string text = series.steps.size() > 1 ? "step " + std::to_string(step) + " of " : "";
  if (withRole) text += series.role == VolumeRole::Labels ? "label volume " : "field volume ";
  text += "'";
  return text + series.name + "' (" + series.steps[step]->sourcePath + ")";
}

class Checker {
 public:
  explicit Checker(const Scene& scene) : scene_(scene), file_(scene.file.string()) {}

  [[noreturn]] void fail(const std::string& path, const std::string& message) const {
    throw InputError(file_, path, message);
  }
  void require(bool ok, const std::string& path, const std::string& message) const {
    if (!ok) fail(path, message);
  }
  std::string volumePath(std::size_t index) const {
    return "/volumes/" + json_input::pointerSegment(scene_.volumes[index].name);
  }

  void volumes(bool volumesRead) const {
    require(!scene_.volumes.empty(), "/volumes", "the scene needs at least one volume");
    std::set<std::string> names;
    for (std::size_t v = 0; v < scene_.volumes.size(); ++v) {
      const VolumeSeries& series = scene_.volumes[v];
      require(!series.name.empty(), "/volumes", "volume " + std::to_string(v) + " has no name");
      require(names.insert(series.name).second, volumePath(v),
              "duplicate volume name '" + series.name + "'");
    }
    require(!scene_.times.empty(), "/times", "the scene needs at least one time step");
    for (std::size_t t = 0; t < scene_.times.size(); ++t) {
      const std::string path = "/times/" + std::to_string(t);
      require(std::isfinite(scene_.times[t]), path, "time is not finite");
      require(t == 0 || scene_.times[t] > scene_.times[t - 1], path,
              "times must be strictly increasing");
    }
    if (!volumesRead) return;

    for (std::size_t v = 0; v < scene_.volumes.size(); ++v) {
      const VolumeSeries& series = scene_.volumes[v];
      require(!series.steps.empty(), volumePath(v), "volume '" + series.name + "' has no data");
      for (const auto& step : series.steps)
        require(step != nullptr, volumePath(v), "volume '" + series.name + "' has a missing step");
      require(series.steps.size() == 1 || int(series.steps.size()) == scene_.stepCount(),
              volumePath(v),
              "time series '" + series.name + "' has " + std::to_string(series.steps.size()) +
                  " steps but the scene has " + std::to_string(scene_.stepCount()) +
                  " times; every time series needs the same number of steps (or 1)");
      // The readers refuse or replace such voxels (docs/model.md 4); a scene built in code must
      // not bring them either: no sample may see one, and the backends would treat them apart.
      for (std::size_t s = 0; s < series.steps.size(); ++s) {
        const Volume::NonFiniteVoxels bad = series.steps[s]->nonFiniteVoxels();
        require(bad.count == 0, volumePath(v),
                "volume '" + series.name + "'" +
                    (series.steps.size() > 1 ? " step " + std::to_string(s) : std::string()) +
                    " has " + NonFiniteVoxelsError::describe(bad.count, bad.first) +
                    "; a renderer takes finite voxels only");
      }
    }
    const VolumeSeries& first = scene_.volumes.front();
    const Grid& reference = first.steps.front()->grid();
    for (std::size_t v = 0; v < scene_.volumes.size(); ++v) {
      const VolumeSeries& series = scene_.volumes[v];
      for (std::size_t s = 0; s < series.steps.size(); ++s) {
        const Grid& grid = series.steps[s]->grid();
        if (grid.sameAs(reference)) continue;
        fail(volumePath(v), describeVolume(series, s, true) + " is on a different grid from " +
                                describeVolume(first, 0, false) + ": " +
                                gridDifference(grid, reference) + "; " +
                                resampleHint(series, s, *first.steps.front(), scene_.file));
      }
    }
  }

  void volumeRole(int index, VolumeRole role, const std::string& path,
                  const std::string& purpose) const {
    require(
        index >= 0 && index < int(scene_.volumes.size()), path,
        purpose + " refers to volume index " + std::to_string(index) + ", which does not exist");
    const VolumeSeries& series = scene_.volumes[std::size_t(index)];
    if (series.role == role) return;
    fail(path, role == VolumeRole::Labels ? "'" + series.name + "' is a field volume; " + purpose +
                                                " needs a label volume (\"role\": \"labels\")"
                                          : "'" + series.name + "' is a label volume; " + purpose +
                                                " needs a field volume");
  }

  void region(const Region& region, const std::string& path) const {
    if (const auto* labels = std::get_if<LabelRegion>(&region)) {
      volumeRole(labels->volume, VolumeRole::Labels, path + "/labels/volume", "a label region");
      require(!labels->labels.empty(), path + "/labels/values", "a label region needs a label");
    } else if (const auto* ranges = std::get_if<ValueRangeRegion>(&region)) {
      require(!ranges->ranges.empty(), path + "/value_range", "a value range region needs a range");
      for (std::size_t r = 0; r < ranges->ranges.size(); ++r) {
        const ValueRange& range = ranges->ranges[r];
        const std::string at = path + "/value_range/" + std::to_string(r);
        volumeRole(range.volume, VolumeRole::Field, at + "/volume", "a value range");
        require(std::isfinite(range.lo) && std::isfinite(range.hi), at, "bounds must be finite");
        require(range.lo <= range.hi, at,
                "min " + formatNumber(range.lo) + " is above max " + formatNumber(range.hi));
      }
    } else if (const auto* proxy = std::get_if<ProxyRegion>(&region)) {
      require(!proxy->mesh.empty(), path + "/proxy", "the proxy mesh has no triangles");
      for (const glm::dvec3& v : proxy->mesh.vertices)
        require(finite(v), path + "/proxy", "the proxy mesh has a vertex that is not finite");
      for (std::size_t k = 0; k < proxy->keyframes.size(); ++k) {
        const ProxyKeyframe& key = proxy->keyframes[k];
        const std::string at = path + "/proxy/keyframes/" + std::to_string(k);
        require(std::isfinite(key.time), at + "/time", "time is not finite");
        require(k == 0 || key.time > proxy->keyframes[k - 1].time, at + "/time",
                "keyframe times must be strictly increasing");
        require(finite(key.translate) && finite(key.rotateDegrees), at,
                "translate and rotate must be finite");
        require(finite(key.scale) && key.scale.x > 0 && key.scale.y > 0 && key.scale.z > 0,
                at + "/scale", "scale components must be positive");
      }
    }
  }

  void appearance(const Object& object, const std::string& path) const {
    const Appearance& a = object.appearance;
    if (!object.isRest() || !a.transferFunction.empty()) {
      volumeRole(a.field, VolumeRole::Field, path + "/field", "'field'");
      require(!a.transferFunction.empty(), path + "/transfer_function",
              "the transfer function has no points (it needs at least 1)");
    }
    const ContourSettings& c = a.contour;
    require(std::isfinite(c.sharpness) && c.sharpness > 0.0f, path + "/contour/sharpness",
            "sharpness must be positive and finite, got " + formatNumber(c.sharpness));
    require(std::isfinite(c.gradientLow) && std::isfinite(c.gradientHigh) &&
                c.gradientLow < c.gradientHigh,
            path + "/contour",
            "gradient_low must be below gradient_high, got " + formatNumber(c.gradientLow) +
                " and " + formatNumber(c.gradientHigh));
    for (int i = 0; i < 3; ++i)
      require(c.colour[i] >= 0.0f && c.colour[i] <= 1.0f, path + "/contour/colour",
              "colour components must be in [0, 1]");
    const Sparseness& s = object.sparseness;
    require(s.screenDoorPeriod >= 1 && s.screenDoorPeriod <= 32, path + "/sparseness/period",
            "period must be in 1..32, got " + std::to_string(s.screenDoorPeriod));
    require(s.thinningSurfaceFraction >= 0.0 && s.thinningSurfaceFraction <= 1.0,
            path + "/sparseness/thinning_surface_fraction",
            "thinning_surface_fraction must be in [0, 1], got " +
                formatNumber(s.thinningSurfaceFraction));
    require(s.minimum >= 0.0f && s.minimum <= 1.0f, path + "/sparseness/minimum",
            "minimum must be in [0, 1], got " + formatNumber(s.minimum));
  }

  void objects() const {
    const auto& objects = scene_.objects;
    require(!objects.empty() && objects.back().isRest(), "/objects",
            "the rest object (RestRegion) must be the last object");
    require(objects.size() > 1 || !objects.back().appearance.transferFunction.empty(), "/objects",
            "the scene has no objects and no rest: nothing would be visible");
    std::map<std::string, std::size_t> names;
    for (std::size_t i = 0; i < objects.size(); ++i) {
      const Object& object = objects[i];
      const std::string path = objectPath(scene_, i);
      require(i + 1 == objects.size() || !object.isRest(), path,
              "only the last object may be the rest object");
      require(!object.name.empty(), path + "/name", "object name is empty");
      if (const auto [earlier, inserted] = names.emplace(object.name, i); !inserted) {
        // The rest comes last, named 'rest' by the parser (a file cannot name it): a clash with
        // it is the other object's name.
        const bool withRest = object.isRest();
        fail((withRest ? objectPath(scene_, earlier->second) : path) + "/name",
             "duplicate object name '" + object.name + "'" +
                 (withRest ? " (the rest object is named '" + object.name + "')" : ""));
      }
      // Eq. 2 sums importance x footprint over every object in double: 10^300 leaves room for
      // 65533 objects of that importance (10^308 made the sum infinite and every object vanish).
      require(
          std::isfinite(object.importance) && object.importance > 0.0 && object.importance <= 1e300,
          path + "/importance",
          "importance must be positive and finite, and at most 1e300 (only the ratios of "
          "importances matter), got " +
              formatNumber(object.importance));
      region(object.region, path + "/region");
      appearance(object, path);
    }
  }

  void camera() const {
    const OrbitSettings& orbit = scene_.orbit;
    require(finite(orbit.up) && glm::length(orbit.up) > 0.0, "/camera/orbit_axes/up",
            "orbit up axis must be finite and non-zero");
    require(finite(orbit.front) && glm::length(glm::cross(glm::normalize(orbit.up), orbit.front)) >
                                       1e-6 * glm::length(orbit.front),
            "/camera/orbit_axes/front", "orbit front axis must be non-zero and not parallel to up");
    require(std::isfinite(orbit.distance) && orbit.distance >= 0.0, "/camera/orbit/distance",
            "orbit distance must be positive");
    try {
      scene_.camera.validate();
    } catch (const InputError& e) {
      // Camera::validate names fields like "camera/up"; re-anchor them at the scene's JSON path.
      fail("/" + e.field(), json_input::bareMessage(e));
    }
    for (std::size_t i = 0; i < scene_.lights.size(); ++i) {
      const Light& light = scene_.lights[i];
      const std::string path = "/lights/" + std::to_string(i);
      if (!light.headlight)
        require(finite(light.direction) && glm::length(light.direction) > 0.0, path + "/direction",
                "direction must be finite and non-zero");
      const glm::vec3 c = light.colour;
      require(std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b) && c.r >= 0 &&
                  c.g >= 0 && c.b >= 0,
              path + "/colour", "light colour must be finite and non-negative");
    }
  }

  void nonNegative(double v, const std::string& path, const char* what) const {
    require(std::isfinite(v) && v >= 0.0, path,
            std::string(what) + " must be finite and not negative, got " + formatNumber(v));
  }

  void render(bool volumesRead) const {
    const RenderSettings& r = scene_.render;
    for (const auto& [size, key] : {std::pair{r.width, "width"}, std::pair{r.height, "height"}})
      require(size >= 1 && size <= kMaxImageSide, std::string("/render/") + key,
              std::string(key) + " must be in [1, " + std::to_string(kMaxImageSide) + "], got " +
                  std::to_string(size));
    nonNegative(r.sampleDistance, "/render/sample_distance", "sample distance");
    // A finer lattice asks for more samples per ray than any frame could take in reasonable
    // time (a thousand per voxel already): a typo, not a setting.
    if (volumesRead && r.sampleDistance > 0.0) {
      const glm::dvec3 s = scene_.grid().spacing;
      const double smallest = std::min({std::abs(s.x), std::abs(s.y), std::abs(s.z)});
      require(r.sampleDistance >= kMinSampleDistanceFraction * smallest, "/render/sample_distance",
              "sample distance must be at least " + formatNumber(kMinSampleDistanceFraction) +
                  " of the smallest voxel spacing (" + formatNumber(smallest) + "), got " +
                  formatNumber(r.sampleDistance));
    }
    nonNegative(r.opacityUnitDistance, "/render/opacity_unit_distance", "opacity unit distance");
    require(r.earlyTermination > 0.0 && r.earlyTermination <= 1.0, "/render/early_termination",
            "early termination must be in (0, 1], got " + formatNumber(r.earlyTermination));
    for (int i = 0; i < 3; ++i)
      require(r.background[i] >= 0.0f && r.background[i] <= 1.0f, "/render/background",
              "background components must be in [0, 1]");
    nonNegative(r.shading.ambient, "/render/shading/ambient", "ambient");
    nonNegative(r.shading.diffuse, "/render/shading/diffuse", "diffuse");
    nonNegative(r.shading.specular, "/render/shading/specular", "specular");
    nonNegative(r.shading.shininess, "/render/shading/shininess", "shininess");

    const CompositingSettings& c = scene_.compositing;
    require(std::isfinite(c.countersinkSlope) && c.countersinkSlope > 0.0, "/compositing/slope",
            "slope must be positive and finite, got " + formatNumber(c.countersinkSlope));
    nonNegative(c.footprintDilationPixels, "/compositing/dilation", "dilation");
    nonNegative(c.footprintSmoothingPixels, "/compositing/smoothing", "smoothing");
  }

 private:
  const Scene& scene_;
  std::string file_;
};

}  // namespace

void validateSceneRules(const Scene& scene, bool volumesRead) {
  const Checker check(scene);
  check.volumes(volumesRead);
  check.objects();
  check.camera();
  check.render(volumesRead);
}

}  // namespace scene_detail

void validateScene(const Scene& scene) { scene_detail::validateSceneRules(scene, true); }

}  // namespace idvr
