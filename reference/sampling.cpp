#include "sampling.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace idvr::reference {

IndexRay toIndexSpace(const Grid& grid, const Ray& ray) {
  const glm::dmat4 w2i = grid.worldToIndex();
  return {glm::dvec3(w2i * glm::dvec4(ray.origin, 1.0)),
          glm::dvec3(w2i * glm::dvec4(ray.direction, 0.0))};
}

LatticeRange latticeRange(const Grid& grid, const IndexRay& ray, double sampleDistance) {
  // Slab clipping against the index box [-0.5, dims - 0.5].
  double tNear = 0.0, tFar = std::numeric_limits<double>::infinity();
  for (int axis = 0; axis < 3; ++axis) {
    const double lo = -0.5, hi = grid.dims[axis] - 0.5;
    const double o = ray.origin[axis], d = ray.direction[axis];
    if (d == 0.0) {
      if (o < lo || o >= hi) return {};
      continue;
    }
    double t0 = (lo - o) / d, t1 = (hi - o) / d;
    if (t0 > t1) std::swap(t0, t1);
    tNear = std::max(tNear, t0);
    tFar = std::min(tFar, t1);
  }
  if (!(tNear <= tFar)) return {};
  LatticeRange range;
  range.first = long(std::ceil(tNear / sampleDistance));
  range.last = long(std::floor(tFar / sampleDistance));
  // The box is half-open at the top ([-0.5, dims - 0.5)): nearestVoxel decides at the ends, so
  // the range may hold one lattice point more than the grid has voxels for; callers test.
  return range;
}

namespace {
double clampCoord(double u, int dim) { return std::clamp(u, 0.0, double(dim - 1)); }
}  // namespace

float trilinear(const Volume& volume, const glm::dvec3& indexPos) {
  const auto& dims = volume.dims();
  double f[3];
  int i0[3], i1[3];
  for (int a = 0; a < 3; ++a) {
    const double u = clampCoord(indexPos[a], dims[a]);
    const double base = std::floor(u);
    i0[a] = int(base);
    i1[a] = std::min(i0[a] + 1, dims[a] - 1);
    f[a] = u - base;
  }
  auto v = [&](int x, int y, int z) { return double(volume.value(x, y, z)); };
  const double c00 = v(i0[0], i0[1], i0[2]) * (1 - f[0]) + v(i1[0], i0[1], i0[2]) * f[0];
  const double c10 = v(i0[0], i1[1], i0[2]) * (1 - f[0]) + v(i1[0], i1[1], i0[2]) * f[0];
  const double c01 = v(i0[0], i0[1], i1[2]) * (1 - f[0]) + v(i1[0], i0[1], i1[2]) * f[0];
  const double c11 = v(i0[0], i1[1], i1[2]) * (1 - f[0]) + v(i1[0], i1[1], i1[2]) * f[0];
  const double c0 = c00 * (1 - f[1]) + c10 * f[1];
  const double c1 = c01 * (1 - f[1]) + c11 * f[1];
  return float(c0 * (1 - f[2]) + c1 * f[2]);
}

glm::dmat3 gradientToWorld(const Grid& grid) {
  return glm::transpose(glm::inverse(glm::dmat3(grid.indexToWorld)));
}

glm::dvec3 worldGradient(const Volume& volume, const glm::dvec3& indexPos) {
  glm::dvec3 g;
  for (int a = 0; a < 3; ++a) {
    glm::dvec3 step(0.0);
    step[a] = 1.0;
    g[a] = 0.5 * (double(trilinear(volume, indexPos + step)) -
                  double(trilinear(volume, indexPos - step)));
  }
  return gradientToWorld(volume.grid()) * g;
}

}  // namespace idvr::reference
