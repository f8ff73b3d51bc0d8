// The scene: volumes (fields and label volumes, all on one grid, optionally time series),
// objects with importance, region and appearance, the camera, lights and render settings.
// The JSON format is docs/scene-format.md; loading and validation is scene_io.hpp.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <glm/glm.hpp>

#include "idvr/camera.hpp"
#include "idvr/mesh.hpp"
#include "idvr/transfer_function.hpp"
#include "idvr/volume.hpp"

namespace idvr {

// ---- volumes -------------------------------------------------------------------------------

enum class VolumeRole : std::uint8_t { Field, Labels };

// A named volume; `steps` has one entry per time step (one for a static volume).
struct VolumeSeries {
  std::string name;
  VolumeRole role = VolumeRole::Field;
  std::vector<std::shared_ptr<const Volume>> steps;

  const Volume& at(int step) const { return *steps[steps.size() == 1 ? 0 : step]; }
};

// ---- regions (docs/model.md, "Object membership") -------------------------------------------

// Voxels of `volume` (a label volume) whose value is one of `labels`; nearest-voxel semantics.
struct LabelRegion {
  int volume = -1;
  std::vector<int> labels;
};

// One closed interval of one field.
struct ValueRange {
  int volume = -1;
  float lo = 0.0f;
  float hi = 0.0f;
};
// Voxels whose values satisfy every range (a conjunction over fields); nearest-voxel semantics:
// the value tested is the voxel's stored value, not the interpolated sample.
struct ValueRangeRegion {
  std::vector<ValueRange> ranges;
};

// A key of a proxy's motion: at time `time` the mesh is scaled, rotated (degrees about x, then y,
// then z), then translated. Between keys the parts are interpolated linearly; outside, clamped.
struct ProxyKeyframe {
  double time = 0.0;
  glm::dvec3 translate{0.0};
  glm::dvec3 rotateDegrees{0.0};
  glm::dvec3 scale{1.0};
};

// Inside a closed mesh (given in world coordinates before the keyframed transform).
struct ProxyRegion {
  TriangleMesh mesh;
  std::vector<ProxyKeyframe> keyframes;  // empty: the mesh does not move
  std::string description;               // "cylinder r=10", "mesh tumour.obj", for messages

  glm::dmat4 transformAt(double time) const;
};

// Everything not claimed by another object.
struct RestRegion {};

using Region = std::variant<RestRegion, LabelRegion, ValueRangeRegion, ProxyRegion>;

// ---- appearance and sparseness (docs/model.md, sections on styles and sparseness) -----------

enum class LocalStyle : std::uint8_t { Dvr, Mip, Xray, Contour };
enum class SparsenessScheme : std::uint8_t { Opacity, ScreenDoor, Thinning, Style };

struct ContourSettings {
  float sharpness = 8.0f;     // exponent k in (1 - |n.v|)^k
  float gradientLow = 0.0f;   // g(|grad|): 0 below low, 1 above high, linear between
  float gradientHigh = 1.0f;  // (world units of field value per world unit of length)
  glm::vec3 colour{1.0f};
};

struct Sparseness {
  SparsenessScheme scheme = SparsenessScheme::Opacity;
  bool saturation = false;  // opacity scheme: also scale colour saturation by S
  LocalStyle sparseStyle = LocalStyle::Contour;  // style scheme: how the sparse part renders
  int screenDoorPeriod = 4;                      // screen-door: lattice period in voxels
  float minimum = 0.0f;                          // S never goes below this (a floor for context)
  // thinning: the fraction of the object's voxels, by gradient magnitude, that count as strong
  // iso-surfaces and are thinned by curvature last (docs/model.md, volume thinning)
  double thinningSurfaceFraction = 0.25;
};

struct Appearance {
  int field = -1;  // index into Scene::volumes (a Field)
  TransferFunction transferFunction;
  bool shading = true;
  LocalStyle style = LocalStyle::Dvr;  // the dense style
  ContourSettings contour;
};

struct Object {
  std::string name;
  double importance = 1.0;  // positive, finite
  Region region;
  Appearance appearance;
  Sparseness sparseness;
  bool isRest() const { return std::holds_alternative<RestRegion>(region); }
};

// ---- compositing ---------------------------------------------------------------------------

enum class CompositingMode : std::uint8_t {
  Dvr,
  MimpCylindrical,
  MimpConical,
  AimcImage,
  AimcObject,
  Vpimc
};
const char* compositingModeName(CompositingMode mode);
std::optional<CompositingMode> parseCompositingMode(const std::string& name);

enum class ChamferMask : std::uint8_t { ThreeFour, FiveSevenEleven };

struct CompositingSettings {
  CompositingMode mode = CompositingMode::Dvr;
  // s_c of Eq. 1: depth per unit of lateral distance from the focus footprint, both in world
  // units (the pixel distance d_i is scaled by the pixel's world size at the focus depth e_max)
  double countersinkSlope = 1.0;
  ChamferMask chamferMask = ChamferMask::FiveSevenEleven;
  // AImC image space: dilation radius; at least smoothing·sqrt(2) keeps f~ = 1 on the footprint
  double footprintDilationPixels = 6.0;
  double footprintSmoothingPixels = 4.0;  // AImC image space: averaging (box) radius
};

// ---- lights and render settings -------------------------------------------------------------

struct Light {
  bool headlight = true;                 // direction follows the camera
  glm::dvec3 direction{0.0, 0.0, -1.0};  // world direction the light travels (if not headlight)
  glm::vec3 colour{1.0f};
};

struct ShadingSettings {
  float ambient = 0.3f;
  float diffuse = 0.7f;
  float specular = 0.2f;
  float shininess = 32.0f;
};

// The finest sample distance a scene may ask for, as a fraction of its smallest voxel spacing:
// a thousand samples per voxel.
inline constexpr double kMinSampleDistanceFraction = 1e-3;

struct RenderSettings {
  int width = 512;
  int height = 512;
  double sampleDistance = 0.0;       // world units; 0: half the smallest voxel spacing
  double opacityUnitDistance = 0.0;  // world units; 0: the smallest voxel spacing
  double earlyTermination = 0.99;    // stop a ray once accumulated opacity reaches this
  glm::vec3 background{0.0f};
  ShadingSettings shading;
};

// Where the orbit of --azimuth/--elevation/--frames turns.
struct OrbitSettings {
  glm::dvec3 up{0.0, 0.0, 1.0};
  glm::dvec3 front{0.0, -1.0, 0.0};  // the direction the camera looks from at azimuth 0
  double distance = 0.0;             // 0: from the scene camera
};

struct Scene {
  std::filesystem::path file;  // the scene file (paths in it are relative to its folder)
  std::vector<VolumeSeries> volumes;
  std::vector<Object> objects;  // in the scene's order; the rest object is always last
  Camera camera;
  OrbitSettings orbit;
  std::vector<Light> lights;
  RenderSettings render;
  CompositingSettings compositing;
  std::vector<double> times;  // the time of each step (size = number of steps, at least 1)
  // What the parser accepted but found to have no effect (a setting of another sparseness
  // scheme), one line each, "file: /json/path: ...": for the command line to print.
  std::vector<std::string> warnings;

  const Grid& grid() const { return volumes.front().steps.front()->grid(); }
  int stepCount() const { return int(times.size()); }
  // The step for a time: the last step whose time is <= t (clamped).
  int stepAt(double time) const;
  double effectiveSampleDistance() const;
  double effectiveOpacityUnitDistance() const;
  // Index of the object named `name`, or -1.
  int findObject(const std::string& name) const;
  // The objects in the order in which they claim samples (docs/model.md 4, "Object membership"):
  // decreasing importance, equal importances in the scene's order, and the rest always last
  // whatever its importance, since it contains everything and would leave nothing to an object
  // behind it.
  std::vector<int> ownershipOrder() const;
  // Appends a one-step volume series (scenes built in code: tests, fuzzing, programs) and
  // returns its index; the first one sets the grid.
  int addVolume(const std::string& name, Volume volume, VolumeRole role);
};

}  // namespace idvr
