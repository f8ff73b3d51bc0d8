// Procedural phantoms. All geometry is in index space (voxel centres at integer indices, unit
// spacing, identity placement) so that tests can state exact answers.
#include "idvr/phantom.hpp"
#include "idvr/parallel.hpp"

#include <cmath>
#include <cstdint>
#include <string>

#include <tbb/parallel_for.h>
#include <glm/gtc/constants.hpp>

#include "idvr/error.hpp"

namespace idvr {

namespace {

constexpr int kMaxNamedSize = 1024;
constexpr int kMaxSwirlSteps = 4096;

Grid unitGrid(int nx, int ny, int nz) {
  Grid grid;
  grid.dims = {nx, ny, nz};
  return grid;
}

void requireSize(int n, const char* field, int minimum) {
  if (n < minimum)
    throw InputError("", field,
                     "phantom size must be at least " + std::to_string(minimum) + " (got " +
                         std::to_string(n) + ")");
}

double squaredDistance(const glm::dvec3& a, const glm::dvec3& b) {
  const glm::dvec3 d = a - b;
  return glm::dot(d, d);
}

// Runs body(k) for every z slice; slices are independent, so they are split across threads.
template <typename Body>
void forEachSlice(int nz, Body&& body) {
  parallelFor(0, nz, [&](int k) { body(k); });
}

}  // namespace

SpheresPhantom makeSpheresPhantom(int n) {
  requireSize(n, "size", 2);
  SpheresPhantom phantom;
  const double half = (n - 1) / 2.0;
  phantom.centre = glm::dvec3(half);
  phantom.shellRadius = 0.45 * n;
  phantom.organRadius = 0.25 * n;
  phantom.tumourRadius = 0.08 * n;
  phantom.tumourCentre = phantom.centre + glm::dvec3(0.06 * n, 0.04 * n, 0.02 * n);

  phantom.field = Volume(unitGrid(n, n, n), VoxelType::Float32);
  phantom.labels = Volume(unitGrid(n, n, n), VoxelType::UInt8);
  float* field = phantom.field.data<float>();
  std::uint8_t* labels = phantom.labels.data<std::uint8_t>();
  const double shell2 = phantom.shellRadius * phantom.shellRadius;
  const double organ2 = phantom.organRadius * phantom.organRadius;
  const double tumour2 = phantom.tumourRadius * phantom.tumourRadius;
  static constexpr float kValueOfLabel[4] = {0.0f, 0.3f, 0.6f, 1.0f};

  forEachSlice(n, [&](int k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const glm::dvec3 p(i, j, k);
        // Innermost sphere wins; the tumour lies wholly inside the organ (offset 0.075 n plus
        // radius 0.08 n is less than 0.25 n), so checking it first is the nesting order.
        std::uint8_t label = 0;
        if (squaredDistance(p, phantom.tumourCentre) <= tumour2)
          label = 3;
        else if (squaredDistance(p, phantom.centre) <= organ2)
          label = 2;
        else if (squaredDistance(p, phantom.centre) <= shell2)
          label = 1;
        const std::size_t at = phantom.field.index(i, j, k);
        labels[at] = label;
        field[at] = kValueOfLabel[label];
      }
  });
  phantom.field.sourcePath = "phantom:spheres/field";
  phantom.labels.sourcePath = "phantom:spheres/labels";
  return phantom;
}

Volume makeSlabPhantom(int nx, int ny, int nz, int z0, int z1) {
  requireSize(nx, "nx", 1);
  requireSize(ny, "ny", 1);
  requireSize(nz, "nz", 1);
  if (z0 < 0 || z1 >= nz || z0 > z1)
    throw InputError("", "z0/z1",
                     "slab [" + std::to_string(z0) + ", " + std::to_string(z1) +
                         "] must satisfy 0 <= z0 <= z1 < " + std::to_string(nz));
  Volume slab(unitGrid(nx, ny, nz), VoxelType::Float32);
  float* values = slab.data<float>();
  for (int k = z0; k <= z1; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) values[slab.index(i, j, k)] = 1.0f;
  slab.sourcePath = "phantom:slab";
  return slab;
}

SwirlPhantom makeSwirlPhantom(int n, int steps) {
  requireSize(n, "size", 2);
  if (steps < 1 || steps > kMaxSwirlSteps)
    throw InputError("", "steps",
                     "swirl steps must be in [1, " + std::to_string(kMaxSwirlSteps) + "] (got " +
                         std::to_string(steps) + ")");
  SwirlPhantom phantom;
  const double half = (n - 1) / 2.0;
  const double orbitRadius = 0.2 * n;
  const double coreWidth = 0.08 * n;   // sigma of the pressure low
  const double bandRadius = 0.12 * n;  // where the moisture ring peaks
  const double bandWidth = 0.045 * n;
  const double twoPi = glm::two_pi<double>();
  // pressure + depth = (1 - inCore) * (depth + amplitude * arm), which is zero on the axis and
  // positive elsewhere while amplitude < depth: the minimum of every slice is on the core axis.
  // amplitude <= depth / 3 also bounds how far the lowest *voxel* can be from the axis: it beats
  // the voxel nearest the axis (<= 0.71 away) only within 0.71 * sqrt((d + a) / (d - a)) < 1.
  constexpr double kArmAmplitude = 0.2;
  constexpr double kArmTightness = 3.0;  // radians of arm winding per core width

  for (int step = 0; step < steps; ++step) {
    const double orbitAngle = twoPi * step / steps;
    const glm::dvec2 core(half + orbitRadius * std::cos(orbitAngle),
                          half + orbitRadius * std::sin(orbitAngle));
    phantom.coreCentre.push_back(core);
    Volume pressure(unitGrid(n, n, n), VoxelType::Float32);
    Volume moisture(unitGrid(n, n, n), VoxelType::Float32);
    float* p = pressure.data<float>();
    float* m = moisture.data<float>();

    forEachSlice(n, [&](int k) {
      const double height = n > 1 ? double(k) / (n - 1) : 0.5;  // 0 bottom .. 1 top
      // Deepest mid-height, between 0.75 and 1.0.
      const double coreDepth = 0.75 + 0.25 * std::sin(glm::pi<double>() * height);
      const double heightFade = 1.0 - 0.5 * (2.0 * height - 1.0) * (2.0 * height - 1.0);
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const double dx = i - core.x, dy = j - core.y;
          const double r2 = dx * dx + dy * dy;
          const double r = std::sqrt(r2);
          const double angle = std::atan2(dy, dx);
          const double inCore = std::exp(-r2 / (2.0 * coreWidth * coreWidth));
          const double arm =
              std::sin(2.0 * angle - kArmTightness * r / coreWidth + twoPi * height + orbitAngle);
          const std::size_t at = pressure.index(i, j, k);
          p[at] = float(-coreDepth * inCore + kArmAmplitude * (1.0 - inCore) * arm);

          // The angular modulation fades towards the axis (r2 / (r2 + w2) -> 0) so that the
          // field stays continuous where the angle is undefined.
          const double band =
              std::exp(-(r - bandRadius) * (r - bandRadius) / (2.0 * bandWidth * bandWidth));
          const double fade = r2 / (r2 + bandWidth * bandWidth);
          const double spiral = 0.7 + 0.3 * fade * std::sin(3.0 * angle + twoPi * height);
          m[at] = float(band * spiral * heightFade);
        }
    });
    pressure.sourcePath = "phantom:swirl/pressure/" + std::to_string(step);
    moisture.sourcePath = "phantom:swirl/moisture/" + std::to_string(step);
    phantom.pressure.push_back(std::move(pressure));
    phantom.moisture.push_back(std::move(moisture));
  }
  return phantom;
}

std::vector<std::pair<std::string, Volume>> makeNamedPhantom(const std::string& kind, int n) {
  if (kind != "spheres" && kind != "slab" && kind != "swirl")
    throw InputError("", "kind",
                     "unknown phantom kind '" + kind + "' (use spheres, slab or swirl)");
  if (n < 2 || n > kMaxNamedSize)
    throw InputError("", "size",
                     "phantom size must be in [2, " + std::to_string(kMaxNamedSize) + "] (got " +
                         std::to_string(n) + ")");
  std::vector<std::pair<std::string, Volume>> volumes;
  if (kind == "spheres") {
    SpheresPhantom spheres = makeSpheresPhantom(n);
    volumes.emplace_back("field", std::move(spheres.field));
    volumes.emplace_back("labels", std::move(spheres.labels));
  } else if (kind == "slab") {
    // The middle half of the depth, so rays cross vacuum, slab, vacuum.
    volumes.emplace_back("field", makeSlabPhantom(n, n, n, n / 4, n - 1 - n / 4));
  } else {
    SwirlPhantom swirl = makeSwirlPhantom(n, 1);
    volumes.emplace_back("pressure", std::move(swirl.pressure.front()));
    volumes.emplace_back("moisture", std::move(swirl.moisture.front()));
  }
  return volumes;
}

}  // namespace idvr
