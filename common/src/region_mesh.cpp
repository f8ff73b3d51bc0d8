// Boundary meshes of voxel regions and the voxel membership of scene regions.
#include "idvr/region_mesh.hpp"
#include "idvr/parallel.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "idvr/error.hpp"

namespace idvr {

namespace {

// Mesh vertices are voxel corners: corner c on an axis is index position c - 0.5, c in
// [0, dims]. Every vertex position is computed from its integer corner by this one function, so
// a corner shared by several faces has bitwise one position, which the watertight ray test
// needs to see shared edges as shared.
glm::dvec3 cornerToWorld(const glm::dmat4& indexToWorld, const std::array<int, 3>& corner) {
  const glm::dvec4 index(double(corner[0]) - 0.5, double(corner[1]) - 0.5, double(corner[2]) - 0.5,
                         1.0);
  return glm::dvec3(indexToWorld * index);
}

constexpr int kKeyBits = 21;

std::uint64_t cornerKey(const std::array<int, 3>& corner) {
  return std::uint64_t(corner[0]) | (std::uint64_t(corner[1]) << kKeyBits) |
         (std::uint64_t(corner[2]) << (2 * kKeyBits));
}

// A maximal rectangle of coplanar boundary faces: the plane is corner index `plane` on `axis`,
// the rectangle spans corners [u0, u1] x [v0, v1] on the axes u = axis+1, v = axis+2 (mod 3);
// `positive`: the inside voxels are on the lower side of the plane (outward normal +axis).
struct Rectangle {
  int axis;
  bool positive;
  int plane;
  int u0, u1, v0, v1;

  std::array<int, 3> corner(int u, int v) const {
    std::array<int, 3> c{};
    c[axis] = plane;
    c[(axis + 1) % 3] = u;
    c[(axis + 2) % 3] = v;
    return c;
  }
};

// Greedy meshing of one plane's face mask (cells nu x nv, consumed): take the first free cell,
// widen it along u, then grow it along v while whole rows fit.
void greedyRectangles(std::vector<std::uint8_t>& mask, int nu, int nv, int axis, bool positive,
                      int plane, std::vector<Rectangle>& out) {
  for (int v = 0; v < nv; ++v)
    for (int u = 0; u < nu; ++u) {
      if (!mask[std::size_t(u) + std::size_t(nu) * v]) continue;
      int width = 1;
      while (u + width < nu && mask[std::size_t(u + width) + std::size_t(nu) * v]) ++width;
      int height = 1;
      for (; v + height < nv; ++height) {
        const std::uint8_t* row = &mask[std::size_t(u) + std::size_t(nu) * (v + height)];
        if (!std::all_of(row, row + width, [](std::uint8_t m) { return m != 0; })) break;
      }
      for (int dv = 0; dv < height; ++dv)
        std::fill_n(&mask[std::size_t(u) + std::size_t(nu) * (v + dv)], width, std::uint8_t(0));
      out.push_back({axis, positive, plane, u, u + width, v, v + height});
      u += width - 1;
    }
}

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

}  // namespace

namespace {

// Triangulates a rectangle given counter-clockwise as corners c0..c3 (at cornerAt) with extra
// vertices on its sides, into n - 2 triangles none of which has zero area: a zigzag between the
// chain A = c3, left side, c0, bottom side, c1 and the chain B = c3, top side, c2, right side, c1
// (both from c3 to c1). A triangle of two A vertices and one B vertex (or the reverse) is
// degenerate only if all three lie on one side of the rectangle, which can only happen with the
// shared ends c3 and c1; so the first triangle takes c3 with a step on both chains, the last one
// c1 with both, and the steps between never use c3 or c1. Since n <= 2 (w + h) for a w x h
// rectangle, n - 2 <= 2 w h: never more triangles than the unmerged faces would have.
template <class Emit>
void triangulateRectangle(const std::vector<unsigned>& polygon,
                          const std::array<std::size_t, 4>& cornerAt, Emit&& emit) {
  const std::size_t n = polygon.size();
  std::vector<unsigned> a, b;
  for (std::size_t i = cornerAt[3]; i < n; ++i) a.push_back(polygon[i]);
  for (std::size_t i = 0; i <= cornerAt[1]; ++i) a.push_back(polygon[i]);
  for (std::size_t i = cornerAt[3] + 1; i-- > cornerAt[1];) b.push_back(polygon[i]);
  // a and b both run from c3 to c1; the fronts stop one short of c1.
  const std::size_t aLast = a.size() - 2, bLast = b.size() - 2;
  emit(a[0], a[1], b[1]);
  std::size_t i = 1, j = 1;
  while (i < aLast || j < bLast) {
    // Advance the chain that is behind in proportion, for evenly shaped triangles.
    const bool advanceA = j >= bLast || (i < aLast && i * bLast <= j * aLast);
    if (advanceA) {
      emit(a[i], a[i + 1], b[j]);
      ++i;
    } else {
      emit(a[i], b[j + 1], b[j]);
      ++j;
    }
  }
  emit(a[aLast], a[aLast + 1], b[bLast]);
}

}  // namespace

// Why the merged mesh still classifies every ray correctly: greedy rectangles meet neighbours of
// other sizes in T-junctions, where one rectangle's edge passes through another's corner. Such
// a mesh is not watertight for the ray test: the long edge and the two short ones are different
// segments once rounded, and a ray through the junction can slip between them or hit both. So
// every rectangle edge is split at every rectangle corner lying on it, and rectangles with
// split points are triangulated without zero-area triangles (triangulateRectangle). Then
// every edge is shared: on an axis line, all rectangle edges end at rectangle corners and are
// cut at all corners in between, so they consist of the same elementary segments; a unit edge
// inside a rectangle has no other face at it (its four voxels split two and two across that
// rectangle's plane), so each elementary segment is bounded by the 2 or 4 faces of its unit
// edges, in opposite pairs. With shared edges and vertices, the watertight test counts each
// crossing once and parity along any ray matches nearest-voxel membership.
TriangleMesh regionBoundaryMesh(const Grid& grid, const std::vector<std::uint8_t>& inside) {
  if (inside.size() != grid.voxelCount())
    throw InputError("", "inside",
                     "membership has " + std::to_string(inside.size()) + " entries for " +
                         std::to_string(grid.voxelCount()) + " voxels");
  const std::array<int, 3> dims = grid.dims;
  for (int a = 0; a < 3; ++a)
    if (dims[a] < 0 || std::int64_t(dims[a]) >= (std::int64_t(1) << kKeyBits))
      throw InputError("", "grid", "grid dimensions out of range for a region mesh");
  const std::array<std::size_t, 3> stride = {1, std::size_t(dims[0]),
                                             std::size_t(dims[0]) * std::size_t(dims[1])};
  std::vector<Rectangle> rectangles;
  for (int axis = 0; axis < 3; ++axis) {
    const int ua = (axis + 1) % 3, va = (axis + 2) % 3;
    const int nu = dims[ua], nv = dims[va];
    std::vector<std::uint8_t> plus(std::size_t(nu) * nv), minus(std::size_t(nu) * nv);
    for (int plane = 0; plane <= dims[axis]; ++plane) {
      bool anyFace = false;
      const bool haveBelow = plane > 0, haveAbove = plane < dims[axis];
      const std::size_t belowBase = haveBelow ? std::size_t(plane - 1) * stride[axis] : 0;
      const std::size_t aboveBase = haveAbove ? std::size_t(plane) * stride[axis] : 0;
      for (int v = 0; v < nv; ++v)
        for (int u = 0; u < nu; ++u) {
          const std::size_t offset = std::size_t(u) * stride[ua] + std::size_t(v) * stride[va];
          const bool in0 = haveBelow && inside[belowBase + offset] != 0;
          const bool in1 = haveAbove && inside[aboveBase + offset] != 0;
          const std::size_t cell = std::size_t(u) + std::size_t(nu) * v;
          plus[cell] = in0 && !in1;
          minus[cell] = in1 && !in0;
          anyFace = anyFace || in0 != in1;
        }
      if (!anyFace) continue;
      greedyRectangles(plus, nu, nv, axis, true, plane, rectangles);
      greedyRectangles(minus, nu, nv, axis, false, plane, rectangles);
    }
  }

  std::unordered_set<std::uint64_t> corners;
  corners.reserve(rectangles.size() * 4);
  for (const Rectangle& r : rectangles)
    for (const auto& c :
         {r.corner(r.u0, r.v0), r.corner(r.u1, r.v0), r.corner(r.u1, r.v1), r.corner(r.u0, r.v1)})
      corners.insert(cornerKey(c));

  TriangleMesh mesh;
  std::unordered_map<std::uint64_t, unsigned> vertexOf;
  vertexOf.reserve(corners.size());
  auto vertex = [&](const std::array<int, 3>& corner) {
    const auto [it, inserted] = vertexOf.emplace(cornerKey(corner), unsigned(mesh.vertices.size()));
    if (inserted) mesh.vertices.push_back(cornerToWorld(grid.indexToWorld, corner));
    return it->second;
  };
  // A mirroring placement (negative determinant, common for LPS images) turns index-space
  // counter-clockwise into world clockwise.
  const bool mirrored = glm::determinant(glm::dmat3(grid.indexToWorld)) < 0.0;
  std::vector<unsigned> polygon;
  for (const Rectangle& r : rectangles) {
    // Counter-clockwise in (u, v), which faces +axis since (u, v, axis) is right-handed.
    polygon.clear();
    std::array<std::size_t, 4> cornerAt{};
    int side = 0;
    auto walk = [&](int uFrom, int vFrom, int du, int dv, int steps) {
      cornerAt[side++] = polygon.size();
      polygon.push_back(vertex(r.corner(uFrom, vFrom)));
      for (int s = 1; s < steps; ++s) {
        const auto c = r.corner(uFrom + s * du, vFrom + s * dv);
        if (corners.count(cornerKey(c))) polygon.push_back(vertex(c));
      }
    };
    walk(r.u0, r.v0, 1, 0, r.u1 - r.u0);
    walk(r.u1, r.v0, 0, 1, r.v1 - r.v0);
    walk(r.u1, r.v1, -1, 0, r.u1 - r.u0);
    walk(r.u0, r.v1, 0, -1, r.v1 - r.v0);
    const bool reverse = r.positive == mirrored;
    auto emit = [&](unsigned a, unsigned b, unsigned c) {
      mesh.triangles.push_back(reverse ? glm::uvec3(a, c, b) : glm::uvec3(a, b, c));
    };
    triangulateRectangle(polygon, cornerAt, emit);
  }
  return mesh;
}

bool nearestVoxel(const Grid& grid, const glm::dvec3& indexPos, std::array<int, 3>& voxel) {
  std::array<int, 3> result{};
  for (int a = 0; a < 3; ++a) {
    const double cell = std::floor(indexPos[a] + 0.5);
    if (!(cell >= 0.0 && cell < double(grid.dims[a]))) return false;  // also rejects NaN
    result[a] = int(cell);
  }
  voxel = result;
  return true;
}

namespace {

// Voxel centres inside a closed mesh, one ray per voxel row: in index space the row (j, k) is
// the line (x, j, k), and a centre is inside when an odd number of crossings precede it on a
// ray starting outside the mesh. Triangles are binned by the rows their bounds cover, so each
// row tests only the triangles it can hit. Centres within rounding of the surface may go either
// way, exactly as for insideMesh.
VoxelFlags voxelsInsideMesh(const Grid& grid, const TriangleMesh& worldMesh) {
  VoxelFlags result(grid.voxelCount(), 0);
  if (worldMesh.empty() || result.empty()) return result;
  const TriangleMesh mesh = worldMesh.transformed(grid.worldToIndex());
  struct Bounds {
    double yMin, yMax, zMin, zMax;
  };
  std::vector<Bounds> bounds;
  bounds.reserve(mesh.triangles.size());
  double xMin = 0.0;
  for (const glm::dvec3& v : mesh.vertices) xMin = std::min(xMin, v.x);
  for (const glm::uvec3& t : mesh.triangles) {
    const glm::dvec3 &a = mesh.vertices[t.x], &b = mesh.vertices[t.y], &c = mesh.vertices[t.z];
    bounds.push_back({std::min({a.y, b.y, c.y}), std::max({a.y, b.y, c.y}),
                      std::min({a.z, b.z, c.z}), std::max({a.z, b.z, c.z})});
  }
  const double originX = std::floor(xMin) - 1.0;
  // Plain names, not a structured binding: clang 14 (the fuzz build) cannot capture bindings.
  const int nx = grid.dims[0], ny = grid.dims[1], nz = grid.dims[2];
  parallelForRange(tbb::blocked_range<int>(0, nz), [&](const tbb::blocked_range<int>& slabs) {
    std::vector<std::vector<unsigned>> rows(ny);
    std::vector<double> hits;
    for (int k = slabs.begin(); k < slabs.end(); ++k) {
      for (auto& row : rows) row.clear();
      for (std::size_t t = 0; t < bounds.size(); ++t) {
        const Bounds& b = bounds[t];
        if (!(b.zMin <= k && k <= b.zMax)) continue;
        const int j0 = std::max(0, int(std::ceil(std::max(b.yMin, -1.0))));
        const int j1 = std::min(ny - 1, int(std::floor(std::min(b.yMax, double(ny)))));
        for (int j = j0; j <= j1; ++j) rows[j].push_back(unsigned(t));
      }
      for (int j = 0; j < ny; ++j) {
        if (rows[j].empty()) continue;
        const RayTriangleTest test(Ray{{originX, double(j), double(k)}, {1.0, 0.0, 0.0}});
        hits.clear();
        for (const unsigned t : rows[j]) {
          const glm::uvec3& tri = mesh.triangles[t];
          if (const auto hit =
                  test.intersect(mesh.vertices[tri.x], mesh.vertices[tri.y], mesh.vertices[tri.z]))
            hits.push_back(*hit);
        }
        std::sort(hits.begin(), hits.end());
        std::size_t before = 0;
        const std::size_t rowStart = std::size_t(nx) * (std::size_t(j) + std::size_t(ny) * k);
        for (int i = 0; i < nx; ++i) {
          const double t = double(i) - originX;
          while (before < hits.size() && hits[before] < t) ++before;
          result[rowStart + i] = before % 2;
        }
      }
    }
  });
  return result;
}

const Volume& regionVolume(const Scene& scene, int index, int step, const char* what) {
  const std::string file = scene.file.string();
  if (index < 0 || index >= int(scene.volumes.size()))
    throw InputError(file, what, "volume index " + std::to_string(index) + " out of range");
  const VolumeSeries& series = scene.volumes[index];
  if (series.steps.empty() ||
      (series.steps.size() != 1 && std::size_t(step) >= series.steps.size()))
    throw InputError(file, what,
                     "volume '" + series.name + "' has no time step " + std::to_string(step));
  const Volume& volume = series.at(step);
  if (volume.dims() != scene.grid().dims)
    throw InputError(file, what, "volume '" + series.name + "' is not on the scene's grid");
  return volume;
}

}  // namespace

bool RegionMembership::passes(const Test& t, float value) {
  if (t.isRange) return t.lo <= value && value <= t.hi;
  if (!(std::fabs(value) < 2.0e9f)) return false;  // also NaN; no label is that large
  return std::binary_search(t.labels.begin(), t.labels.end(), int(std::lround(double(value))));
}

RegionMembership::RegionMembership(const Scene& scene, const Region& region, int step) {
  const std::string file = scene.file.string();
  if (scene.volumes.empty() || scene.volumes.front().steps.empty())
    throw InputError(file, "volumes", "the scene has no volumes");
  if (step < 0 || step >= std::max(1, scene.stepCount()))
    throw InputError(file, "step", "time step " + std::to_string(step) + " out of range");
  const Grid& grid = scene.grid();
  slice_ = std::size_t(grid.dims[0]) * std::size_t(grid.dims[1]);
  // Integer voxels take the answer from a table over their type's values (the test runs once
  // per possible value, not once per voxel): the labels of a 7 M-voxel atlas took 0.1 s of a
  // frame voxel by voxel.
  auto addTest = [&](Test t) {
    auto table = [&](int lowest, int values) {
      t.lowest = lowest;
      t.keep.resize(std::size_t(values));
      for (int i = 0; i < values; ++i) t.keep[std::size_t(i)] = passes(t, float(lowest + i));
    };
    switch (t.volume->type()) {
      case VoxelType::UInt8: table(0, 256); break;
      case VoxelType::Int16: table(-32768, 65536); break;
      case VoxelType::UInt16: table(0, 65536); break;
      case VoxelType::Float32: break;
    }
    tests_.push_back(std::move(t));
  };
  std::visit(Overloaded{
                 [&](const RestRegion&) { everywhere_ = true; },
                 [&](const LabelRegion& labels) {
                   Test t;
                   t.volume = &regionVolume(scene, labels.volume, step, "labels");
                   t.labels = labels.labels;
                   std::sort(t.labels.begin(), t.labels.end());
                   addTest(std::move(t));
                 },
                 [&](const ValueRangeRegion& ranges) {
                   for (const ValueRange& range : ranges.ranges) {
                     Test t;
                     t.volume = &regionVolume(scene, range.volume, step, "ranges");
                     t.isRange = true;
                     t.lo = range.lo;
                     t.hi = range.hi;
                     addTest(std::move(t));
                   }
                   everywhere_ = ranges.ranges.empty();
                 },
                 [&](const ProxyRegion& proxy) {
                   const double time = scene.times.empty() ? 0.0 : scene.times[step];
                   whole_ = voxelsInsideMesh(grid, proxy.mesh.transformed(proxy.transformAt(time)));
                 },
             },
             region);
}

void RegionMembership::decide(int k0, int k1, std::uint8_t* out) const {
  if (k1 <= k0) return;
  const std::size_t begin = std::size_t(k0) * slice_, count = std::size_t(k1 - k0) * slice_;
  if (!whole_.empty()) {
    std::copy(whole_.begin() + std::ptrdiff_t(begin),
              whole_.begin() + std::ptrdiff_t(begin + count), out);
    return;
  }
  std::fill(out, out + count, std::uint8_t(everywhere_ || !tests_.empty() ? 1 : 0));
  if (everywhere_) return;
  // Each test clears the voxels it rejects, in parallel z slices.
  for (const Test& t : tests_) {
    const Volume& volume = *t.volume;
    auto each = [&](const auto& decide) {
      parallelFor(k0, k1, [&](int k) {
        const std::size_t first = std::size_t(k) * slice_;
        std::uint8_t* row = out + (first - begin);
        for (std::size_t v = 0; v < slice_; ++v) row[v] &= decide(first + v);
      });
    };
    auto byTable = [&](const auto* data) {
      each([&](std::size_t v) { return t.keep[std::size_t(int(data[v]) - t.lowest)]; });
    };
    switch (volume.type()) {
      case VoxelType::UInt8: byTable(volume.data<std::uint8_t>()); break;
      case VoxelType::Int16: byTable(volume.data<std::int16_t>()); break;
      case VoxelType::UInt16: byTable(volume.data<std::uint16_t>()); break;
      case VoxelType::Float32:
        each([&](std::size_t v) { return std::uint8_t(passes(t, volume.valueAt(v)) ? 1 : 0); });
        break;
    }
  }
}

VoxelFlags regionVoxels(const Scene& scene, const Region& region, int step) {
  const RegionMembership membership(scene, region, step);
  const Grid& grid = scene.grid();
  VoxelFlags result(grid.voxelCount(), 0);
  membership.decide(0, grid.dims[2], result.data());
  return result;
}

}  // namespace idvr
