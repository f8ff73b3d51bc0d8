// Procedural volumes with known geometry, for tests, benchmarks and demos.
#pragma once

#include <string>
#include <vector>

#include "idvr/volume.hpp"

namespace idvr {

// Nested spheres in an n^3 float32 grid with unit spacing, centred: an outer shell (value 0.3,
// radius 0.45 n), an inner organ (0.6, radius 0.25 n) and a small dense "tumour" (1.0, radius
// 0.08 n) offset from the centre by (0.06 n, 0.04 n, 0.02 n); 0 outside. `labels` (uint8) holds
// 1 shell, 2 organ, 3 tumour, 0 outside, by the same radii at voxel centres.
struct SpheresPhantom {
  Volume field;
  Volume labels;
  // Geometry in index space, so tests can compute exact answers.
  glm::dvec3 centre;
  double shellRadius, organRadius, tumourRadius;
  glm::dvec3 tumourCentre;
};
SpheresPhantom makeSpheresPhantom(int n);

// A slab of constant value 1 filling z in [z0, z1] (index space) of an nx x ny x nz float32
// grid, 0 elsewhere: the Beer–Lambert case.
Volume makeSlabPhantom(int nx, int ny, int nz, int z0, int z1);

// A swirling vortex in an n^3 grid, `steps` time steps: two float32 fields ("pressure", low in
// the core; "moisture", high near the core) whose core moves along a circle of radius 0.2 n
// about the z axis, one turn over all steps. coreCentre(step) gives the core's axis position.
struct SwirlPhantom {
  std::vector<Volume> pressure;  // one per step
  std::vector<Volume> moisture;
  std::vector<glm::dvec2> coreCentre;  // (x, y) index space, per step
};
SwirlPhantom makeSwirlPhantom(int n, int steps);

// A volume of `kind` ("spheres", "slab", "swirl") for `idvr phantom`; returns the named
// volumes to write (e.g. "field", "labels"). InputError for an unknown kind or size.
std::vector<std::pair<std::string, Volume>> makeNamedPhantom(const std::string& kind, int n);

}  // namespace idvr
