// The scene file: top-level structure, volumes and time steps, camera, lights, render and
// compositing settings. Objects are in scene_parse_objects.cpp, cross-field rules in
// scene_validate.cpp. The format is docs/scene-format.md.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "idvr/error.hpp"
#include "idvr/frame.hpp"
#include "idvr/scene_io.hpp"
#include "scene_internal.hpp"

namespace idvr {

namespace scene_detail {

using json_input::formatNumber;
using json_input::Node;

namespace {

constexpr std::string_view kDataPrefix = "${data}";

// Whether a path from the scene starts with ${data}.
bool namesDataFolder(const std::string& path) {
  return path.compare(0, kDataPrefix.size(), kDataPrefix) == 0;
}

struct VolumeSpec {
  std::string name;
  std::string jsonPath;  // "/volumes/<name>"
  VolumeRole role = VolumeRole::Field;
  std::vector<std::filesystem::path> files;  // one per step
  std::vector<std::string> fileJsonPaths;    // where each file is named, for messages
  VolumeReadOptions read;
  // For a path that starts with ${data}: what ${data} was and where that came from, added to
  // the message when the file is missing (a wrong data folder is the likeliest cause).
  std::string dataNote;
  // Where "non_finite" was given, if it was: integer voxels have no NaN or infinity, so the
  // setting does nothing for them and is warned about once the file's voxel type is known.
  std::string nonFiniteJsonPath;
};

// Formats the one "%d"-like conversion of a time-series pattern ("step%02d.nii").
std::string formatStepPattern(const Node& node, const std::string& pattern, int index) {
  std::string out;
  int conversions = 0;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      out += pattern[i];
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    const bool zeroPad = j < pattern.size() && pattern[j] == '0';
    if (zeroPad) ++j;
    int width = 0;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j])) &&
           width < 100)
      width = width * 10 + (pattern[j++] - '0');
    if (j >= pattern.size() || (pattern[j] != 'd' && pattern[j] != 'i') || width >= 100)
      node.fail("a time-series pattern takes one %d conversion (like %02d), got '" + pattern + "'");
    std::string digits = std::to_string(index);
    if (int(digits.size()) < width)
      digits.insert(0, std::size_t(width) - digits.size(), zeroPad ? '0' : ' ');
    out += digits;
    ++conversions;
    i = j;
  }
  if (conversions != 1)
    node.fail("a time-series pattern takes exactly one %d conversion, got '" + pattern + "'");
  return out;
}

RawLayout parseRawLayout(const Node& node) {
  node.expectObject({"dims", "type", "spacing", "endian", "header_bytes"});
  RawLayout raw;
  const std::vector<Node> dims = node["dims"].elementsExactly(3);
  for (int i = 0; i < 3; ++i) raw.dims[i] = int(dims[i].integer(1, 16384));
  raw.type = node["type"].choice<VoxelType>({{"uint8", VoxelType::UInt8},
                                             {"int16", VoxelType::Int16},
                                             {"uint16", VoxelType::UInt16},
                                             {"float32", VoxelType::Float32}},
                                            "voxel type");
  if (const auto spacing = node.find("spacing")) {
    raw.spacing = spacing->vec3();
    if (!(raw.spacing.x > 0 && raw.spacing.y > 0 && raw.spacing.z > 0))
      spacing->fail("spacing must be positive on every axis");
  }
  if (const auto endian = node.find("endian"))
    raw.bigEndian = endian->choice<bool>({{"little", false}, {"big", true}}, "byte order");
  if (const auto header = node.find("header_bytes"))
    raw.headerBytes = std::uint64_t(header->integer(0, std::numeric_limits<std::int64_t>::max()));
  return raw;
}

VolumeSpec parseVolume(const std::string& name, const Node& node,
                       const SceneParseContext& context) {
  node.expectObject(
      {"path", "paths", "steps", "first", "role", "raw", "non_finite", "replace_with"});
  VolumeSpec spec;
  spec.name = name;
  spec.jsonPath = node.path();
  if (const auto role = node.find("role"))
    spec.role = role->choice<VolumeRole>(
        {{"field", VolumeRole::Field}, {"labels", VolumeRole::Labels}}, "volume role");
  const bool hasPath = node.has("path"), hasPaths = node.has("paths");
  if (hasPath == hasPaths) node.fail("needs exactly one of 'path' and 'paths'");
  if (hasPaths) {
    for (const char* key : {"steps", "first"})
      if (node.has(key)) node[key].fail(std::string("'") + key + "' needs a 'path' pattern");
    for (const Node& p : node["paths"].elements(1)) {
      spec.files.push_back(context.resolvePath(p));
      spec.fileJsonPaths.push_back(p.path());
    }
  } else if (node.has("steps")) {
    const Node path = node["path"];
    const int steps = int(node["steps"].integer(1, 100000));
    const int first = node.has("first") ? int(node["first"].integer(0, 100000000)) : 0;
    const std::string pattern = path.string();
    for (int s = 0; s < steps; ++s) {
      const json_input::Json formatted = formatStepPattern(path, pattern, first + s);
      spec.files.push_back(context.resolvePath(Node(formatted, context.file, path.path())));
      spec.fileJsonPaths.push_back(path.path());
    }
  } else {
    if (node.has("first")) node["first"].fail("'first' needs 'steps'");
    spec.files.push_back(context.resolvePath(node["path"]));
    spec.fileJsonPaths.push_back(node["path"].path());
  }
  auto viaData = [](const Node& p) { return namesDataFolder(p.string()); };
  const std::vector<Node> named =
      hasPaths ? node["paths"].elements(1) : std::vector<Node>{node["path"]};
  if (std::any_of(named.begin(), named.end(), viaData))
    spec.dataNote = "${data} is '" + context.dataDir.string() + "' (" + context.dataDirOrigin +
                    "; set it with --data, IDVR_DATA or the scene's \"data\")";
  if (const auto raw = node.find("raw")) spec.read.raw = parseRawLayout(*raw);
  if (const auto policy = node.find("non_finite")) {
    spec.read.nonFinite = policy->choice<NonFinitePolicy>(
        {{"reject", NonFinitePolicy::Reject}, {"replace", NonFinitePolicy::Replace}},
        "non-finite policy");
    spec.nonFiniteJsonPath = policy->path();
  }
  if (const auto replace = node.find("replace_with")) {
    if (spec.read.nonFinite != NonFinitePolicy::Replace)
      replace->fail("'replace_with' needs \"non_finite\": \"replace\"");
    spec.read.replaceWith = replace->numberAsFloat();
  }
  return spec;
}

std::filesystem::path chooseDataDir(const Node& root, const SceneParseContext& context,
                                    const SceneLoadOptions& options, std::string& origin) {
  if (!options.dataDir.empty()) {
    origin = "given by --data";
    return options.dataDir;
  }
  if (const char* env = std::getenv("IDVR_DATA"); env && *env) {
    origin = "from IDVR_DATA";
    return env;
  }
  if (const auto data = root.find("data")) {
    const std::filesystem::path p = data->string();
    if (p.empty()) data->fail("empty path");
    origin = "from the scene's \"data\"";
    return p.is_absolute() ? p : context.folder / p;
  }
  origin = "the default, relative to the current folder";
  return "../shared/data";
}

std::vector<double> parseTimes(const Node& root, const std::vector<VolumeSpec>& specs) {
  // Every time series has the same number of steps; static volumes serve every step.
  std::size_t steps = 1;
  const VolumeSpec* series = nullptr;
  for (const VolumeSpec& spec : specs) {
    if (spec.files.size() == 1) continue;
    if (series && spec.files.size() != steps)
      throw InputError(root.file(), spec.jsonPath,
                       "time series '" + spec.name + "' has " + std::to_string(spec.files.size()) +
                           " steps but '" + series->name + "' has " + std::to_string(steps) +
                           "; every time series needs the same number of steps (or 1)");
    series = &spec;
    steps = spec.files.size();
  }
  std::vector<double> times;
  if (const auto node = root.find("times")) {
    const std::vector<Node> e = node->elements(1);
    for (const Node& t : e) {
      times.push_back(t.number());
      if (times.size() > 1 && !(times.back() > times[times.size() - 2]))
        t.fail("times must be strictly increasing (" + formatNumber(times.back()) + " after " +
               formatNumber(times[times.size() - 2]) + ")");
    }
    if (series && times.size() != steps)
      node->fail(std::to_string(times.size()) + " times for " + std::to_string(steps) +
                 " steps of time series '" + series->name + "'");
  } else {
    for (std::size_t s = 0; s < steps; ++s) times.push_back(double(s));
  }
  return times;
}

struct CameraSpec {
  bool orbit = true;
  double azimuth = 0.0, elevation = 0.0;
  std::optional<double> distance;
  std::optional<glm::dvec3> eye, target, up;
  Projection projection = Projection::Perspective;
  double fov = 30.0;
  std::optional<double> height;
  glm::dvec3 axesUp{0.0, 0.0, 1.0};
  glm::dvec3 axesFront{0.0, -1.0, 0.0};
};

CameraSpec parseCamera(const Node& root) {
  CameraSpec spec;
  const auto node = root.find("camera");
  if (!node) return spec;
  node->expectObject({"projection", "eye", "target", "up", "fov", "height", "orbit", "orbit_axes"});
  if (const auto p = node->find("projection"))
    spec.projection = p->choice<Projection>(
        {{"perspective", Projection::Perspective}, {"orthographic", Projection::Orthographic}},
        "projection");
  spec.fov = node->number("fov", spec.fov);
  if (const auto h = node->find("height")) spec.height = h->number();
  if (const auto axes = node->find("orbit_axes")) {
    axes->expectObject({"up", "front"});
    if (const auto up = axes->find("up")) spec.axesUp = up->vec3();
    if (const auto front = axes->find("front")) spec.axesFront = front->vec3();
  }
  if (const auto orbit = node->find("orbit")) {
    for (const char* key : {"eye", "target", "up"})
      if (node->has(key))
        (*node)[key].fail(std::string("'") + key +
                          "' cannot be combined with 'orbit' (the orbit places the camera)");
    orbit->expectObject({"azimuth", "elevation", "distance"});
    spec.azimuth = orbit->number("azimuth", 0.0);
    spec.elevation = orbit->number("elevation", 0.0);
    if (const auto d = orbit->find("distance")) {
      spec.distance = d->number();
      if (!(*spec.distance > 0.0)) d->fail("orbit distance must be positive");
    }
  } else if (node->has("eye")) {
    spec.orbit = false;
    spec.eye = (*node)["eye"].vec3();
    if (const auto t = node->find("target")) spec.target = t->vec3();
    if (const auto u = node->find("up")) spec.up = u->vec3();
  } else {
    for (const char* key : {"target", "up"})
      if (node->has(key)) (*node)[key].fail(std::string("'") + key + "' needs 'eye'");
  }
  return spec;
}

void applyCamera(Scene& scene, const CameraSpec& spec, const Grid* grid) {
  // Before the volumes are read, a unit grid at the origin stands in for the real one.
  const glm::dvec3 centre = grid ? gridCentre(*grid) : glm::dvec3(0.0);
  const double radius = grid ? gridBoundingRadius(*grid) : 1.0;
  const double height = spec.height.value_or(2.0 * radius);
  scene.orbit.up = spec.axesUp;
  scene.orbit.front = spec.axesFront;
  if (spec.orbit) {
    const double distance = spec.distance.value_or(2.5 * radius);
    scene.orbit.distance = distance;
    scene.camera = orbitCamera(centre, distance, spec.azimuth, spec.elevation, spec.axesUp,
                               spec.axesFront, spec.projection, spec.fov, height);
  } else {
    scene.orbit.distance = 0.0;
    scene.camera.projection = spec.projection;
    scene.camera.eye = *spec.eye;
    scene.camera.target = spec.target.value_or(centre);
    scene.camera.up = spec.up.value_or(spec.axesUp);
    scene.camera.fovYDegrees = spec.fov;
    scene.camera.orthoHeight = height;
  }
}

std::vector<Light> parseLights(const Node& root) {
  const auto node = root.find("lights");
  if (!node) return {Light{}};
  std::vector<Light> lights;
  for (const Node& l : node->elements()) {
    if (!l.isObject()) l.expectObject({});
    Light light;
    light.headlight =
        l["type"].choice<bool>({{"headlight", true}, {"directional", false}}, "light type");
    if (light.headlight) {
      l.expectObject({"type", "colour"});
    } else {
      l.expectObject({"type", "direction", "colour"});
      light.direction = l["direction"].vec3();
      if (!(glm::length(light.direction) > 0.0)) l["direction"].fail("direction is zero");
      light.direction = glm::normalize(light.direction);
    }
    if (const auto c = l.find("colour")) light.colour = c->floatVec3();
    lights.push_back(light);
  }
  return lights;
}

RenderSettings parseRender(const Node& root) {
  RenderSettings r;
  const auto node = root.find("render");
  if (!node) return r;
  node->expectObject({"width", "height", "sample_distance", "opacity_unit_distance",
                      "early_termination", "background", "shading"});
  constexpr std::int64_t intMin = std::numeric_limits<int>::min();
  constexpr std::int64_t intMax = std::numeric_limits<int>::max();
  if (const auto w = node->find("width")) r.width = int(w->integer(intMin, intMax));
  if (const auto h = node->find("height")) r.height = int(h->integer(intMin, intMax));
  r.sampleDistance = node->number("sample_distance", r.sampleDistance);
  r.opacityUnitDistance = node->number("opacity_unit_distance", r.opacityUnitDistance);
  r.earlyTermination = node->number("early_termination", r.earlyTermination);
  if (const auto b = node->find("background")) r.background = b->colour();
  if (const auto s = node->find("shading")) {
    s->expectObject({"ambient", "diffuse", "specular", "shininess"});
    r.shading.ambient = float(s->number("ambient", r.shading.ambient));
    r.shading.diffuse = float(s->number("diffuse", r.shading.diffuse));
    r.shading.specular = float(s->number("specular", r.shading.specular));
    r.shading.shininess = float(s->number("shininess", r.shading.shininess));
  }
  return r;
}

CompositingSettings parseCompositing(const Node& root) {
  CompositingSettings c;
  const auto node = root.find("compositing");
  if (!node) return c;
  node->expectObject({"mode", "slope", "chamfer", "dilation", "smoothing"});
  if (const auto m = node->find("mode"))
    c.mode = m->choice<CompositingMode>({{"dvr", CompositingMode::Dvr},
                                         {"mimp-cylindrical", CompositingMode::MimpCylindrical},
                                         {"mimp-conical", CompositingMode::MimpConical},
                                         {"aimc-image", CompositingMode::AimcImage},
                                         {"aimc-object", CompositingMode::AimcObject},
                                         {"vpimc", CompositingMode::Vpimc}},
                                        "compositing mode");
  c.countersinkSlope = node->number("slope", c.countersinkSlope);
  if (const auto m = node->find("chamfer"))
    c.chamferMask = m->choice<ChamferMask>(
        {{"3-4", ChamferMask::ThreeFour}, {"5-7-11", ChamferMask::FiveSevenEleven}},
        "chamfer mask");
  c.footprintDilationPixels = node->number("dilation", c.footprintDilationPixels);
  c.footprintSmoothingPixels = node->number("smoothing", c.footprintSmoothingPixels);
  return c;
}

// Reads every step of every volume, keeping the running total within the memory budget.
void readVolumes(Scene& scene, const std::vector<VolumeSpec>& specs,
                 const SceneLoadOptions& options) {
  const std::string file = scene.file.string();
  std::uint64_t total = 0;
  for (std::size_t v = 0; v < specs.size(); ++v) {
    const VolumeSpec& spec = specs[v];
    for (std::size_t s = 0; s < spec.files.size(); ++s) {
      const std::string& where = spec.fileJsonPaths[s];
      const std::string stepNote =
          spec.files.size() > 1 ? "step " + std::to_string(s) + ": " : std::string();
      if (total >= options.memoryBudgetBytes)
        throw InputError(file, where,
                         stepNote + spec.files[s].string() + ": the volumes read so far use " +
                             std::to_string(total) + " bytes, the whole memory budget of " +
                             std::to_string(options.memoryBudgetBytes) + " bytes");
      VolumeReadOptions read = spec.read;
      read.memoryBudgetBytes = options.memoryBudgetBytes - total;
      Volume volume;
      try {
        volume = readVolume(spec.files[s], read);
      } catch (const NonFiniteVoxelsError& e) {
        throw InputError(file, where,
                         stepNote + e.file() + ": voxels: " + e.describe() +
                             "; to substitute them, add \"non_finite\": \"replace\" to " +
                             spec.jsonPath +
                             " (NaN becomes \"replace_with\", default 0; +Inf and -Inf the "
                             "largest and smallest finite voxel)");
      } catch (const InputError& e) {
        std::error_code ec;
        const bool missing = !std::filesystem::exists(spec.files[s], ec);
        throw InputError(
            file, where,
            stepNote + e.what() + (missing && !spec.dataNote.empty() ? "; " + spec.dataNote : ""));
      } catch (const std::exception& e) {
        throw InputError(file, where,
                         stepNote + spec.files[s].string() + ": cannot read volume: " + e.what());
      }
      total += volume.byteCount();
      if (total > options.memoryBudgetBytes)
        throw InputError(file, where,
                         stepNote + spec.files[s].string() + ": the volumes need " +
                             std::to_string(total) + " bytes together, over the memory budget of " +
                             std::to_string(options.memoryBudgetBytes) + " bytes");
      if (volume.sourcePath.empty()) volume.sourcePath = spec.files[s].string();
      if (s == 0 && !spec.nonFiniteJsonPath.empty() && volume.type() != VoxelType::Float32)
        scene.warnings.push_back(file + ": " + spec.nonFiniteJsonPath + ": volume '" + spec.name +
                                 "' holds " + voxelTypeName(volume.type()) +
                                 " voxels, which are never NaN or infinite: \"non_finite\" "
                                 "applies to float volumes only and does nothing here");
      scene.volumes[v].steps.push_back(std::make_shared<const Volume>(std::move(volume)));
    }
  }
}

}  // namespace

std::filesystem::path SceneParseContext::resolvePath(const Node& node) const {
  const std::string text = node.string();
  if (text.empty()) node.fail("empty path");
  if (namesDataFolder(text)) {
    std::string rest = text.substr(kDataPrefix.size());
    while (!rest.empty() && (rest.front() == '/' || rest.front() == '\\')) rest.erase(0, 1);
    return rest.empty() ? dataDir : dataDir / rest;
  }
  const std::filesystem::path p = text;
  return p.is_absolute() ? p : folder / p;
}

int SceneParseContext::volumeReference(const Node& node, VolumeRole role,
                                       const std::string& purpose) const {
  const std::string name = node.string();
  const auto it = std::find(volumeNames.begin(), volumeNames.end(), name);
  if (it == volumeNames.end())
    node.fail("unknown volume '" + name + "'" +
              json_input::nearestHint(name, volumeNames, "volumes"));
  const int index = int(it - volumeNames.begin());
  if (volumeRoles[index] != role) {
    if (role == VolumeRole::Labels)
      node.fail("'" + name + "' is a field volume; " + purpose +
                " needs a label volume (\"role\": \"labels\")");
    node.fail("'" + name + "' is a label volume; " + purpose + " needs a field volume");
  }
  return index;
}

}  // namespace scene_detail

Scene parseScene(const std::string& text, const std::filesystem::path& path,
                 const SceneLoadOptions& options) {
  using namespace scene_detail;
  SceneParseContext context;
  context.file = path.string();
  context.folder = path.parent_path();
  const json_input::Json json = json_input::parseText(text, context.file);
  const Node root(json, context.file);
  root.expectObject({"version", "data", "volumes", "times", "objects", "rest", "camera", "lights",
                     "render", "compositing"});
  const Node version = root["version"];
  if (version.integer(std::numeric_limits<int>::min(), std::numeric_limits<int>::max()) != 1)
    version.fail("unsupported scene format version (this program reads version 1)");
  context.dataDir = chooseDataDir(root, context, options, context.dataDirOrigin);

  std::vector<VolumeSpec> specs;
  const Node volumes = root["volumes"];
  for (const auto& [name, node] : volumes.members()) {
    if (name.empty()) node.fail("volume name is empty");
    specs.push_back(parseVolume(name, node, context));
    context.volumeNames.push_back(name);
    context.volumeRoles.push_back(specs.back().role);
  }
  if (specs.empty()) volumes.fail("the scene needs at least one volume");

  Scene scene;
  scene.file = path;
  for (const VolumeSpec& spec : specs) scene.volumes.push_back({spec.name, spec.role, {}});
  scene.times = parseTimes(root, specs);
  scene.objects = parseObjects(root, context, scene.warnings);
  const CameraSpec camera = parseCamera(root);
  scene.lights = parseLights(root);
  scene.render = parseRender(root);
  scene.compositing = parseCompositing(root);
  applyCamera(scene, camera, nullptr);

  // Everything the JSON alone decides is checked before any voxel is read.
  validateSceneRules(scene, false);
  if (!options.readVolumes) return scene;
  readVolumes(scene, specs, options);
  applyCamera(scene, camera, &scene.grid());
  validateScene(scene);
  return scene;
}

Scene loadScene(const std::filesystem::path& path, const SceneLoadOptions& options) {
  const std::string text = json_input::readTextFile(path);
  // A volume or an image given where the scene belongs would otherwise get a JSON syntax error
  // about an invalid literal '<U+001F>'.
  const std::string_view head(text.data(), std::min<std::size_t>(text.size(), 512));
  if (head.size() >= 2 && head[0] == '\x1f' && head[1] == '\x8b')
    throw InputError(path.string(), "",
                     "not a scene file: it is gzip-compressed data (a volume? a scene is JSON "
                     "text that names its volumes under \"volumes\", docs/scene-format.md)");
  if (head.find('\0') != std::string_view::npos)
    throw InputError(path.string(), "",
                     "not a scene file: it holds binary data (a scene is JSON text, "
                     "docs/scene-format.md)");
  return parseScene(text, path, options);
}

}  // namespace idvr
