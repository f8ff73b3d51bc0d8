// The fast backend's lattice walk (fast/lattice_walk.hpp) against the reference's per-sample
// definition (reference/frame_context.cpp, marchRay): the pieces of a ray must cover exactly the
// lattice indices whose sample has an owner, each with the owner the brute-force priority rule
// gives, and every sample of a piece must lie in the piece's macrocell (or, across a coarse block
// of the CellPyramid, in a cell with the same code). Seeded random grids, owner volumes,
// index-to-world matrices, rays, sample distances and proxies; and one test that the octree leap
// crosses agreeing blocks in few pieces.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include <hwy/highway.h>

#include "fast/lattice_walk.hpp"
#include "fast/scene_data.hpp"
#include "idvr/camera.hpp"
#include "idvr/mesh.hpp"
#include "idvr/region_mesh.hpp"
#include "idvr/volume.hpp"
#include "reference/sampling.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

using fast::CellPyramid;
using fast::kMacrocellShift;
using fast::kMixedCell;
using fast::kNoOwner;
using fast::LatticeWalker;
using fast::Piece;
using fast::WalkContext;

constexpr int kCell = 1 << kMacrocellShift;

enum class Placement { Identity, AnisotropicScale, RotatedSheared };
const char* placementName(Placement p) {
  return p == Placement::Identity           ? "identity"
         : p == Placement::AnisotropicScale ? "anisotropic"
                                            : "rotated+sheared";
}

// One frame's worth of walk input. Not copyable: `walk` points into the other members.
struct WalkCase {
  Grid grid;
  Placement placement = Placement::Identity;
  bool coarseLevels = true;
  int objectCount = 0;
  std::vector<int> priority, rankOf;
  std::vector<std::uint16_t> owners, cellOwners;
  std::vector<std::uint16_t> brickedOwners;  // `owners` in the walk's brick order
  fast::OwnerVolume ownerVolume;             // the same, as the renderer keeps it
  std::vector<TriangleMesh> proxyMeshes;     // per object, empty for voxel objects
  std::vector<int> proxies;                  // in priority order
  std::vector<std::vector<std::uint8_t>> contributesStorage;
  std::vector<const std::vector<std::uint8_t>*> contributes;
  CellPyramid pyramid;
  WalkContext walk;

  WalkCase() = default;
  WalkCase(const WalkCase&) = delete;
  WalkCase& operator=(const WalkCase&) = delete;

  std::size_t cellIndexOf(const std::array<int, 3>& v) const {
    const auto& c = walk.cells;
    return std::size_t(v[0] >> kMacrocellShift) +
           std::size_t(c[0]) * (std::size_t(v[1] >> kMacrocellShift) +
                                std::size_t(c[1]) * std::size_t(v[2] >> kMacrocellShift));
  }
  // The "may contribute" bit of the cell's owner, as the renderer reads it for a piece.
  bool mayContribute(std::size_t cell) const {
    const std::uint16_t owner = cellOwners[cell];
    return owner == kNoOwner || owner == kMixedCell || !contributes[owner] ||
           (*contributes[owner])[cell] != 0;
  }
  std::size_t voxelIndexOf(const std::array<int, 3>& v) const {
    return std::size_t(v[0]) +
           std::size_t(grid.dims[0]) * (std::size_t(v[1]) + std::size_t(grid.dims[1]) * v[2]);
  }
};

// The per-cell owner, independently of fast/scene_data.cpp: the one owner of all voxels of the
// cell, kNoOwner when none has one, kMixedCell when they differ.
std::vector<std::uint16_t> computeCellOwners(const std::array<int, 3>& dims,
                                             const std::array<int, 3>& cells,
                                             const std::vector<std::uint16_t>& owners) {
  std::vector<std::uint16_t> result(std::size_t(cells[0]) * cells[1] * cells[2]);
  for (int cz = 0; cz < cells[2]; ++cz)
    for (int cy = 0; cy < cells[1]; ++cy)
      for (int cx = 0; cx < cells[0]; ++cx) {
        bool first = true, mixed = false;
        std::uint16_t owner = kNoOwner;
        for (int z = cz * kCell; z < std::min(dims[2], (cz + 1) * kCell); ++z)
          for (int y = cy * kCell; y < std::min(dims[1], (cy + 1) * kCell); ++y)
            for (int x = cx * kCell; x < std::min(dims[0], (cx + 1) * kCell); ++x) {
              const std::uint16_t o =
                  owners[std::size_t(x) + std::size_t(dims[0]) * (y + std::size_t(dims[1]) * z)];
              if (first) {
                owner = o;
                first = false;
              } else if (o != owner) {
                mixed = true;
              }
            }
        result[std::size_t(cx) + std::size_t(cells[0]) * (cy + std::size_t(cells[1]) * cz)] =
            mixed ? kMixedCell : owner;
      }
  return result;
}

// As fast/renderer.cpp's render() fills f.walk.
void finishWalkContext(WalkCase& c, double dt) {
  c.walk.dims = c.grid.dims;
  c.walk.cells = fast::macrocellCounts(c.grid.dims);
  c.walk.worldToIndex = c.grid.worldToIndex();
  c.walk.dt = dt;
  c.walk.forward = glm::normalize(glm::dvec3(0.3, -0.2, -1.0));
  // The walk reads owners in brick order (fast/lattice_walk.hpp, brickedIndex).
  const auto cells = fast::macrocellCounts(c.grid.dims);
  c.brickedOwners.assign(std::size_t(cells[0]) * cells[1] * cells[2] * 512, kNoOwner);
  for (int z = 0; z < c.grid.dims[2]; ++z)
    for (int y = 0; y < c.grid.dims[1]; ++y)
      for (int x = 0; x < c.grid.dims[0]; ++x)
        c.brickedOwners[fast::brickedIndex(cells, {x, y, z})] =
            c.owners[std::size_t(x) +
                     std::size_t(c.grid.dims[0]) * (y + std::size_t(c.grid.dims[1]) * z)];
  c.ownerVolume = fast::OwnerVolume::fromBricked(c.grid.dims, c.brickedOwners.data());
  c.walk.owners = &c.ownerVolume;
  c.walk.cellOwners = c.cellOwners.data();
  c.walk.rankOf = c.rankOf;
  c.walk.objectCount = c.objectCount;
  c.walk.proxies = c.proxies;
  c.walk.proxyMeshes = &c.proxyMeshes;
  c.walk.tracer = nullptr;
  c.pyramid =
      fast::buildCellPyramid(c.walk.cells, c.walk.cellOwners, c.contributes, c.coarseLevels);
  c.walk.pyramid = &c.pyramid;
}

int pick(std::mt19937& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}
double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
bool chance(std::mt19937& rng, double p) { return std::bernoulli_distribution(p)(rng); }

glm::dvec3 randomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n;
  for (;;) {
    const glm::dvec3 v(n(rng), n(rng), n(rng));
    const double l = glm::length(v);
    if (l > 1e-6) return v / l;
  }
}

glm::dvec3 toWorld(const WalkCase& c, const glm::dvec3& index) {
  return glm::dvec3(c.grid.indexToWorld * glm::dvec4(index, 1.0));
}

int randomDim(std::mt19937& rng) {
  static constexpr int kDims[] = {1, 1, 2, 7, 8, 9, 16, 17, 33, 40};
  return chance(rng, 0.8) ? kDims[pick(rng, 0, 9)] : pick(rng, 1, 40);
}

glm::dmat4 randomPlacement(std::mt19937& rng, Placement placement) {
  if (placement == Placement::Identity) return glm::dmat4(1.0);
  const glm::dvec3 offset(uniform(rng, -20.0, 20.0), uniform(rng, -20.0, 20.0),
                          uniform(rng, -20.0, 20.0));
  if (placement == Placement::AnisotropicScale) {
    // Powers of two half the time, so index positions of world points stay exact.
    static constexpr double kScales[] = {0.5, 2.0, 0.25, 0.7, 1.3, 3.1};
    const glm::dvec3 scale(kScales[pick(rng, 0, 5)], kScales[pick(rng, 0, 5)],
                           kScales[pick(rng, 0, 5)]);
    return glm::scale(glm::translate(glm::dmat4(1.0), glm::round(offset)), scale);
  }
  glm::dmat4 shear(1.0);
  shear[1][0] = uniform(rng, -0.4, 0.4);  // x += s·y
  shear[2][0] = uniform(rng, -0.4, 0.4);
  shear[2][1] = uniform(rng, -0.4, 0.4);
  const glm::dvec3 scale(uniform(rng, 0.4, 2.5), uniform(rng, 0.4, 2.5), uniform(rng, 0.4, 2.5));
  return glm::translate(glm::dmat4(1.0), offset) *
         glm::rotate(glm::dmat4(1.0), uniform(rng, 0.0, 6.283), randomUnit(rng)) * shear *
         glm::scale(glm::dmat4(1.0), scale);
}

// Random objects: voxel objects as boxes (often aligned to macrocells, so that there are uniform
// cells and large uniform blocks) and balls; proxies as tessellated spheres and boxes whose
// faces may lie on cell planes.
std::unique_ptr<WalkCase> makeRandomCase(std::mt19937& rng, double dt) {
  auto c = std::make_unique<WalkCase>();
  c->grid.dims = {randomDim(rng), randomDim(rng), randomDim(rng)};
  c->placement = Placement(pick(rng, 0, 2));
  c->grid.indexToWorld = randomPlacement(rng, c->placement);
  const auto& dims = c->grid.dims;
  const auto cells = fast::macrocellCounts(dims);

  const int voxelObjects = pick(rng, 1, 4);
  const int proxyCount = chance(rng, 0.4) ? 0 : pick(rng, 1, 2);
  const int n = voxelObjects + proxyCount;
  c->objectCount = n;
  std::vector<int> ids(n);
  for (int o = 0; o < n; ++o) ids[o] = o;
  std::shuffle(ids.begin(), ids.end(), rng);
  std::vector<bool> isProxy(n, false);
  for (int p = 0; p < proxyCount; ++p) isProxy[ids[voxelObjects + p]] = true;
  c->priority = ids;
  std::shuffle(c->priority.begin(), c->priority.end(), rng);
  c->rankOf.assign(n, 0);
  for (int r = 0; r < n; ++r) c->rankOf[c->priority[r]] = r;

  // Each voxel object's membership, then the highest-priority member owns the voxel.
  const std::size_t voxels = c->grid.voxelCount();
  std::vector<std::vector<std::uint8_t>> member(n);
  for (int o = 0; o < n; ++o) {
    if (isProxy[o]) continue;
    member[o].assign(voxels, 0);
    if (chance(rng, 0.12)) {  // everywhere, like a "rest" region
      std::fill(member[o].begin(), member[o].end(), 1);
      continue;
    }
    const int shapes = pick(rng, 1, 3);
    for (int s = 0; s < shapes; ++s) {
      std::array<int, 3> lo{}, hi{};
      glm::dvec3 centre(0.0);
      double radius = 0.0;
      const bool ball = chance(rng, 0.35);
      const bool aligned = chance(rng, 0.6);
      for (int a = 0; a < 3; ++a) {
        if (aligned) {
          const int c0 = pick(rng, 0, cells[a] - 1), c1 = pick(rng, c0, cells[a] - 1);
          lo[a] = c0 * kCell;
          hi[a] = std::min(dims[a] - 1, (c1 + 1) * kCell - 1);
        } else {
          lo[a] = pick(rng, 0, dims[a] - 1);
          hi[a] = std::min(dims[a] - 1, lo[a] + pick(rng, 0, 20));
        }
        centre[a] = uniform(rng, -2.0, dims[a] + 1.0);
      }
      radius = uniform(rng, 1.0, 16.0);
      for (int z = 0; z < dims[2]; ++z)
        for (int y = 0; y < dims[1]; ++y)
          for (int x = 0; x < dims[0]; ++x) {
            bool inside;
            if (ball)
              inside = glm::length(glm::dvec3(x, y, z) - centre) <= radius;
            else
              inside =
                  x >= lo[0] && x <= hi[0] && y >= lo[1] && y <= hi[1] && z >= lo[2] && z <= hi[2];
            if (inside) member[o][c->voxelIndexOf({x, y, z})] = 1;
          }
    }
  }
  c->owners.assign(voxels, kNoOwner);
  for (std::size_t v = 0; v < voxels; ++v)
    for (const int o : c->priority)
      if (!isProxy[o] && member[o][v]) {
        c->owners[v] = std::uint16_t(o);
        break;
      }
  c->cellOwners = computeCellOwners(dims, cells, c->owners);

  // "May contribute" tables: none (never skipped), all, per cell, or per 2x2x2 block of cells.
  const std::size_t cellCount = std::size_t(cells[0]) * cells[1] * cells[2];
  c->contributesStorage.resize(n);
  c->contributes.assign(n, nullptr);
  for (int o = 0; o < n; ++o) {
    if (isProxy[o]) continue;
    const int mode = pick(rng, 0, 3);
    if (mode == 0) continue;
    auto& bits = c->contributesStorage[o];
    bits.assign(cellCount, 1);
    if (mode >= 2) {
      const int shift = mode == 2 ? 0 : 1;
      const std::uint32_t salt = std::uint32_t(rng());
      for (int z = 0; z < cells[2]; ++z)
        for (int y = 0; y < cells[1]; ++y)
          for (int x = 0; x < cells[0]; ++x) {
            std::uint32_t h = salt ^ std::uint32_t((x >> shift) * 73856093) ^
                              std::uint32_t((y >> shift) * 19349663) ^
                              std::uint32_t((z >> shift) * 83492791);
            h = (h ^ (h >> 13)) * 0x5bd1e995u;
            h ^= h >> 15;
            bits[std::size_t(x) + std::size_t(cells[0]) * (y + std::size_t(cells[1]) * z)] =
                (h % 10) < 7 ? 1 : 0;
          }
    }
    c->contributes[o] = &bits;
  }

  c->proxyMeshes.resize(n);
  for (int o = 0; o < n; ++o) {
    if (!isProxy[o]) continue;
    if (chance(rng, 0.5)) {
      const glm::dvec3 centre(uniform(rng, -3.0, dims[0] + 2.0), uniform(rng, -3.0, dims[1] + 2.0),
                              uniform(rng, -3.0, dims[2] + 2.0));
      const double scale = std::cbrt(std::abs(glm::determinant(glm::dmat3(c->grid.indexToWorld))));
      const double radius = uniform(rng, 1.5, 14.0) * scale;
      c->proxyMeshes[o] = tessellateSphere(toWorld(*c, centre), radius, 0.03 * radius);
    } else {
      // A box in index space, faces on half-integer planes (some on cell planes 8c - 0.5),
      // placed into the world with the grid.
      glm::dvec3 lo, hi;
      for (int a = 0; a < 3; ++a) {
        const int i0 = pick(rng, -2, dims[a]), i1 = pick(rng, i0 + 1, dims[a] + 3);
        lo[a] = chance(rng, 0.4) ? kCell * pick(rng, 0, cells[a]) - 0.5 : i0 - 0.5;
        hi[a] = std::max(lo[a] + 1.0, i1 - 0.5);
      }
      c->proxyMeshes[o] = tessellateBox(lo, hi).transformed(c->grid.indexToWorld);
    }
  }
  for (const int o : c->priority)
    if (isProxy[o]) c->proxies.push_back(o);
  // The renderer's rule: with proxies, no voxel owner holds for a block, so no coarse levels.
  c->coarseLevels = c->proxies.empty();
  finishWalkContext(*c, dt);
  return c;
}

// Every block of every coarse level holds the code its level-0 cells agree on, else kMixed; the
// first level is the grid of macrocells.
std::string checkPyramid(const WalkCase& c) {
  const CellPyramid& p = c.pyramid;
  const auto& cells = c.walk.cells;
  std::ostringstream err;
  if (p.codes.empty() || p.dims[0] != cells) return "level 0 is not the grid of macrocells";
  const std::size_t expectedLevels =
      c.coarseLevels
          ? std::size_t(std::ceil(std::log2(double(std::max({cells[0], cells[1], cells[2]}))))) + 1
          : 1;
  if (p.codes.size() != expectedLevels || p.dims.size() != expectedLevels) {
    err << p.codes.size() << " levels, expected " << expectedLevels;
    return err.str();
  }
  // Level 0: one code per (owner, may contribute), kMixed and kNone for mixed and empty cells.
  const auto& base = p.codes[0];
  if (base.size() != c.cellOwners.size()) return "level 0 size";
  for (std::size_t i = 0; i < base.size(); ++i) {
    if ((base[i] == CellPyramid::kMixed) != (c.cellOwners[i] == kMixedCell) ||
        (base[i] == CellPyramid::kNone) != (c.cellOwners[i] == kNoOwner)) {
      err << "cell " << i << " with owner " << c.cellOwners[i] << " has code " << base[i];
      return err.str();
    }
    for (std::size_t j = 0; j < i; ++j) {
      // Mixed cells agree with each other (mayContribute is true for them).
      const bool agree =
          c.cellOwners[i] == c.cellOwners[j] && c.mayContribute(i) == c.mayContribute(j);
      if (agree != (base[i] == base[j])) {
        err << "cells " << j << " and " << i << " (owners " << c.cellOwners[j] << ", "
            << c.cellOwners[i] << ") have codes " << base[j] << ", " << base[i];
        return err.str();
      }
    }
  }
  for (std::size_t l = 1; l < p.codes.size(); ++l) {
    const auto& d = p.dims[l];
    for (int a = 0; a < 3; ++a)
      if (d[a] != (cells[a] + (1 << l) - 1) >> l) {
        err << "level " << l << " has " << d[a] << " blocks along axis " << a;
        return err.str();
      }
    if (p.codes[l].size() != std::size_t(d[0]) * d[1] * d[2]) return "level size";
    for (int z = 0; z < d[2]; ++z)
      for (int y = 0; y < d[1]; ++y)
        for (int x = 0; x < d[0]; ++x) {
          bool mixed = false, first = true;
          std::uint16_t owner = 0;
          bool may = false;
          for (int cz = z << l; cz < std::min(cells[2], (z + 1) << l); ++cz)
            for (int cy = y << l; cy < std::min(cells[1], (y + 1) << l); ++cy)
              for (int cx = x << l; cx < std::min(cells[0], (x + 1) << l); ++cx) {
                const std::size_t cell =
                    std::size_t(cx) + std::size_t(cells[0]) * (cy + std::size_t(cells[1]) * cz);
                const std::uint16_t o = c.cellOwners[cell];
                const bool m = c.mayContribute(cell);
                if (o == kMixedCell || (!first && (o != owner || m != may))) mixed = true;
                owner = o;
                may = m;
                first = false;
              }
          const std::uint32_t code =
              p.codes[l][std::size_t(x) + std::size_t(d[0]) * (y + std::size_t(d[1]) * z)];
          // Agreeing blocks keep one code per (owner, may contribute): the code of their cells.
          const std::uint32_t expected =
              mixed ? CellPyramid::kMixed
                    : p.codes[0][std::size_t(x << l) +
                                 std::size_t(cells[0]) *
                                     ((y << l) + std::size_t(cells[1]) * (z << l))];
          if (code != expected) {
            err << "level " << l << " block (" << x << ", " << y << ", " << z << "): code " << code
                << ", expected " << expected;
            return err.str();
          }
        }
  }
  return {};
}

// Rays of several kinds, built in index space and carried into the world with the grid.
Ray randomRay(std::mt19937& rng, const WalkCase& c, std::string& kind) {
  const auto& dims = c.grid.dims;
  const glm::dvec3 size(dims[0], dims[1], dims[2]);
  const glm::dvec3 centre = 0.5 * size - 0.5;
  auto insidePoint = [&] {
    glm::dvec3 p;
    for (int a = 0; a < 3; ++a) {
      p[a] = uniform(rng, -0.5, dims[a] - 0.5);
      // Voxel centres and voxel boundaries are where rounding decides.
      if (chance(rng, 0.25)) p[a] = std::round(p[a]);
      if (chance(rng, 0.15)) p[a] = std::floor(p[a]) + 0.5;
    }
    return p;
  };
  const int which = pick(rng, 0, 5);
  Ray ray;
  switch (which) {
    case 0: {  // from outside towards a point in (or near) the grid
      kind = "outside";
      const glm::dvec3 target =
          insidePoint() + (chance(rng, 0.2) ? 3.0 * randomUnit(rng) : glm::dvec3(0.0));
      const glm::dvec3 from =
          centre + (glm::length(size) + uniform(rng, 1.0, 30.0)) * randomUnit(rng);
      ray.origin = toWorld(c, from);
      ray.direction = glm::normalize(toWorld(c, target) - ray.origin);
      break;
    }
    case 1: {  // from inside, any direction
      kind = "inside";
      ray.origin = toWorld(c, insidePoint());
      ray.direction = randomUnit(rng);
      break;
    }
    case 2: {  // world-axis-aligned: the other direction components are exactly 0
      kind = "axis";
      glm::dvec3 d(0.0);
      const int axis = pick(rng, 0, 2);
      d[axis] = chance(rng, 0.5) ? 1.0 : -1.0;
      glm::dvec3 o = toWorld(c, insidePoint());
      if (chance(rng, 0.5)) o -= d * uniform(rng, 0.0, 80.0);
      ray.origin = o;
      ray.direction = d;
      break;
    }
    case 3: {  // one world direction component exactly 0
      kind = "planar";
      glm::dvec3 d = randomUnit(rng);
      d[pick(rng, 0, 2)] = 0.0;
      if (glm::length(d) < 1e-3) d = glm::dvec3(1.0, 0.0, 0.0);
      ray.origin = toWorld(c, insidePoint());
      ray.direction = glm::normalize(d);
      break;
    }
    default: {  // grazing: origin on a cell plane u = 8c - 0.5 (or a grid face), moving in it
      kind = "grazing";
      const int axis = pick(rng, 0, 2);
      glm::dvec3 o = insidePoint();
      const int cells = (dims[axis] + kCell - 1) / kCell;
      o[axis] = chance(rng, 0.2) ? dims[axis] - 0.5 : kCell * pick(rng, 0, cells) - 0.5;
      // In index space the direction has no component along the axis; through a linear map
      // whose axis is a world axis too (identity, scale) the world direction keeps that zero.
      glm::dvec3 di = randomUnit(rng);
      di[axis] = 0.0;
      if (chance(rng, 0.3)) {
        di = glm::dvec3(0.0);
        di[(axis + pick(rng, 1, 2)) % 3] = chance(rng, 0.5) ? 1.0 : -1.0;
      }
      if (glm::length(di) < 1e-3) di[(axis + 1) % 3] = 1.0;
      if (which == 5 && chance(rng, 0.5)) {  // on the plane but crossing it
        di = randomUnit(rng);
        kind = "on-plane";
      }
      const glm::dvec3 dw = glm::dmat3(c.grid.indexToWorld) * di;
      ray.origin = toWorld(c, o);
      ray.direction = glm::normalize(dw);
      if (chance(rng, 0.5)) ray.origin -= ray.direction * uniform(rng, 0.0, 60.0);
      break;
    }
  }
  return ray;
}

std::string describe(const Ray& ray) {
  char text[256];
  std::snprintf(text, sizeof text, "origin (%.17g, %.17g, %.17g) direction (%.17g, %.17g, %.17g)",
                ray.origin.x, ray.origin.y, ray.origin.z, ray.direction.x, ray.direction.y,
                ray.direction.z);
  return text;
}

std::string describe(const WalkCase& c) {
  std::ostringstream s;
  s << "dims " << c.grid.dims[0] << "x" << c.grid.dims[1] << "x" << c.grid.dims[2] << ", "
    << placementName(c.placement) << ", dt " << c.walk.dt << ", " << c.objectCount
    << " objects, proxies " << c.proxies.size() << ", priority";
  for (const int o : c.priority) s << " " << o;
  s << ", coarse levels " << (c.coarseLevels ? "on" : "off") << " (" << c.pyramid.codes.size()
    << " levels)";
  return s.str();
}

// The reference's owner of every lattice index of the ray (marchRay): -1 for no owner or no
// sample. `first` is the range's first index.
struct ExpectedRay {
  long first = 0, last = -1;
  std::vector<int> owner;
  std::vector<std::array<int, 3>> voxel;
  bool hasSample(long k) const { return k >= first && k <= last; }
};

ExpectedRay bruteForce(const WalkCase& c, const Ray& ray) {
  ExpectedRay e;
  const reference::IndexRay indexRay = reference::toIndexSpace(c.grid, ray);
  const double dt = c.walk.dt;
  const reference::LatticeRange range = reference::latticeRange(c.grid, indexRay, dt);
  if (range.empty()) return e;
  e.first = range.first;
  e.last = range.last;
  e.owner.assign(std::size_t(range.last - range.first + 1), -1);
  e.voxel.assign(e.owner.size(), {-1, -1, -1});
  // The crossings of the ray's line: those behind the origin count too (docs/model.md
  // 4), as the reversed ray's at t > 0.
  std::vector<std::vector<double>> crossings;
  std::vector<int> behind;
  for (const int p : c.proxies) {
    crossings.push_back(intersectAll(c.proxyMeshes[p], ray));
    behind.push_back(crossingsBehind(c.proxyMeshes[p], ray));
  }
  for (long k = range.first; k <= range.last; ++k) {
    const double t = double(k) * dt;
    const glm::dvec3 pos = indexRay.origin + t * indexRay.direction;
    std::array<int, 3> v{};
    if (!nearestVoxel(c.grid, pos, v)) continue;
    const std::size_t slot = std::size_t(k - range.first);
    e.voxel[slot] = v;
    const std::uint16_t voxelOwner = c.owners[c.voxelIndexOf(v)];
    int owner = voxelOwner == kNoOwner ? -1 : int(voxelOwner);
    const int ownerRank = owner < 0 ? c.objectCount : c.rankOf[owner];
    for (std::size_t p = 0; p < c.proxies.size(); ++p) {
      if (c.rankOf[c.proxies[p]] >= ownerRank) break;
      const auto& cross = crossings[p];
      if ((behind[p] + (std::lower_bound(cross.begin(), cross.end(), t) - cross.begin())) % 2 ==
          1) {
        owner = c.proxies[p];
        break;
      }
    }
    e.owner[slot] = owner;
  }
  return e;
}

// Walks the ray and compares it with the brute force; returns an empty string when they agree,
// else the first disagreement.
struct WalkStats {
  std::size_t pieces = 0, mixedCellPieces = 0, multiCellPieces = 0;
};
std::string checkRay(const WalkCase& c, const Ray& ray, WalkStats& stats) {
  const ExpectedRay e = bruteForce(c, ray);
  LatticeWalker walker(c.walk, ray);
  std::ostringstream err;
  const auto& r = walker.ray();
  // An empty range is any first > last (the reference returns {} for a miss, the walker may
  // keep the clipped indices).
  const bool expectedEmpty = e.first > e.last;
  if (walker.empty() != expectedEmpty ||
      (!expectedEmpty && (r.first != e.first || r.last != e.last))) {
    err << "lattice range [" << r.first << ", " << r.last << "], expected [" << e.first << ", "
        << e.last << "]";
    return err.str();
  }
  std::vector<std::uint8_t> covered(e.owner.size(), 0);
  const bool singleCell = c.pyramid.codes.size() == 1;
  long previousEnd = std::numeric_limits<long>::min();
  Piece piece;
  std::size_t pieces = 0;
  while (walker.next(piece)) {
    ++pieces;
    ++stats.pieces;
    if (pieces > 1000000) return "more than a million pieces";
    if (piece.k0 > piece.k1 || piece.k0 <= previousEnd) {
      err << "piece [" << piece.k0 << ", " << piece.k1 << "] after a piece ending at "
          << previousEnd << ": not in ray order or empty";
      return err.str();
    }
    previousEnd = piece.k1;
    if (piece.cell >= c.cellOwners.size()) {
      err << "piece [" << piece.k0 << ", " << piece.k1 << "] has cell " << piece.cell
          << " outside the " << c.cellOwners.size() << " macrocells";
      return err.str();
    }
    const bool pieceCellMixed = c.cellOwners[piece.cell] == kMixedCell;
    const std::uint32_t pieceCode = c.pyramid.codes[0][piece.cell];
    if (pieceCellMixed) ++stats.mixedCellPieces;
    bool crossedCells = false;
    for (long k = piece.k0; k <= piece.k1; ++k) {
      const int expected = e.hasSample(k) ? e.owner[std::size_t(k - e.first)] : -1;
      if (expected != piece.owner) {
        err << "k " << k << ": expected owner " << expected << ", actual " << piece.owner
            << " (piece [" << piece.k0 << ", " << piece.k1 << "], cell " << piece.cell << ")";
        return err.str();
      }
      const std::size_t slot = std::size_t(k - e.first);
      covered[slot] = 1;
      const std::size_t sampleCell = c.cellIndexOf(e.voxel[slot]);
      const bool sameCell = sampleCell == piece.cell;
      crossedCells = crossedCells || !sameCell;
      const bool sameBlockCode = !singleCell && !pieceCellMixed &&
                                 c.cellOwners[sampleCell] == c.cellOwners[piece.cell] &&
                                 c.mayContribute(sampleCell) == c.mayContribute(piece.cell);
      if (!sameCell && !sameBlockCode) {
        err << "k " << k << ": nearest voxel (" << e.voxel[slot][0] << ", " << e.voxel[slot][1]
            << ", " << e.voxel[slot][2] << ") is in cell " << sampleCell << ", the piece ["
            << piece.k0 << ", " << piece.k1 << "] says cell " << piece.cell
            << (pieceCellMixed ? " (mixed)" : "") << ", codes " << c.pyramid.codes[0][sampleCell]
            << " vs " << pieceCode;
        return err.str();
      }
    }
    if (crossedCells) ++stats.multiCellPieces;
  }
  for (std::size_t slot = 0; slot < covered.size(); ++slot)
    if (e.owner[slot] >= 0 && !covered[slot]) {
      err << "k " << e.first + long(slot) << ": expected owner " << e.owner[slot]
          << ", actual: no piece covers it";
      return err.str();
    }
  return {};
}

// The owner volume keeps blocks for mixed cells only (fast/owner_volume.hpp): every voxel inside
// the grid must still read its own owner, every cell the owner computed here by definition, in
// both widths, and a mixed cell's padding past the grid "no owner".
TEST(OwnerVolume, EveryVoxelAndCellReadsItsOwnerInBothWidths) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  std::size_t mixedCells = 0, singleCells = 0;
  for (int caseIndex = 0; caseIndex < 60; ++caseIndex) {
    const std::unique_ptr<WalkCase> c = makeRandomCase(rng, 1.0);
    const auto& dims = c->grid.dims;
    const auto cells = c->walk.cells;
    std::vector<std::uint8_t> narrow(c->brickedOwners.size());
    for (std::size_t v = 0; v < narrow.size(); ++v)
      narrow[v] = c->brickedOwners[v] == kNoOwner ? 0xff : std::uint8_t(c->brickedOwners[v]);
    const fast::OwnerVolume narrowVolume = fast::OwnerVolume::fromBricked(dims, narrow.data());
    const fast::OwnerVolume& wideVolume = c->ownerVolume;
    for (const fast::OwnerVolume* volume : {&wideVolume, &narrowVolume}) {
      const char* width = volume == &narrowVolume ? "narrow" : "wide";
      ASSERT_EQ(volume->cellCount(), c->cellOwners.size());
      for (std::size_t cell = 0; cell < c->cellOwners.size(); ++cell)
        ASSERT_EQ(volume->cellOwner(cell), c->cellOwners[cell])
            << "seed " << seed << ", case " << caseIndex << ", " << width << ", cell " << cell;
      for (int z = 0; z < dims[2]; ++z)
        for (int y = 0; y < dims[1]; ++y)
          for (int x = 0; x < dims[0]; ++x)
            ASSERT_EQ(volume->at(fast::brickedIndex(cells, {x, y, z})),
                      c->owners[c->voxelIndexOf({x, y, z})])
                << "seed " << seed << ", case " << caseIndex << ", " << width << ", voxel " << x
                << " " << y << " " << z;
      for (std::size_t cell = 0; cell < c->cellOwners.size(); ++cell) {
        if (c->cellOwners[cell] != kMixedCell) continue;
        for (std::size_t v = cell * 512; v < (cell + 1) * 512; ++v)
          if (c->brickedOwners[v] == kNoOwner) ASSERT_EQ(volume->at(v), kNoOwner);
      }
    }
    for (const std::uint16_t owner : c->cellOwners)
      (owner == kMixedCell ? mixedCells : singleCells)++;
    EXPECT_EQ(c->ownerVolume.mixedCellCount(),
              std::size_t(std::count(c->cellOwners.begin(), c->cellOwners.end(), kMixedCell)));
  }
  std::printf("seed=%u: %zu mixed cells, %zu single-owner cells\n", seed, mixedCells, singleCells);
  EXPECT_GT(mixedCells, 0u);
  EXPECT_GT(singleCells, 0u);
}

void checkRandomScenesPerSample(std::uint32_t seed);

// Every Highway target the CPU has walks the mixed cells (walk_kernels.cpp) through the same
// seeded cases: the walk is exact, so each must match the per-sample rule, not merely come close.
TEST(LatticeWalk, MatchesThePerSampleRuleOnRandomScenes) {
  const std::uint32_t seed = testSeed();
  const int targets = forEachHighwayTarget([&](std::int64_t target) {
    SCOPED_TRACE(hwy::TargetName(target));
    checkRandomScenesPerSample(seed);
  });
  EXPECT_GE(targets, 2);
}

void checkRandomScenesPerSample(std::uint32_t seed) {
  std::mt19937 rng(seed);
  static constexpr double kSampleDistances[] = {0.5, 1.0, 0.37, 2.3};
  constexpr int kCases = 400, kRaysPerCase = 100;
  int failures = 0;
  std::size_t rays = 0, nonEmpty = 0, withProxies = 0;
  WalkStats stats;
  for (int caseIndex = 0; caseIndex < kCases && failures < 10; ++caseIndex) {
    const double dt = kSampleDistances[caseIndex % 4];
    const std::unique_ptr<WalkCase> c = makeRandomCase(rng, dt);
    if (!c->proxies.empty()) ++withProxies;
    if (const std::string problem = checkPyramid(*c); !problem.empty()) {
      ++failures;
      ADD_FAILURE() << "seed " << seed << ", case " << caseIndex << " (" << describe(*c)
                    << "), cell pyramid: " << problem;
    }
    for (int i = 0; i < kRaysPerCase && failures < 10; ++i) {
      std::string kind;
      const Ray ray = randomRay(rng, *c, kind);
      const std::size_t before = stats.pieces;
      const std::string problem = checkRay(*c, ray, stats);
      ++rays;
      if (stats.pieces > before) ++nonEmpty;
      if (!problem.empty()) {
        ++failures;
        ADD_FAILURE() << "seed " << seed << ", case " << caseIndex << " (" << describe(*c)
                      << "), ray " << i << " (" << kind << ": " << describe(ray)
                      << "): " << problem;
      }
    }
  }
  std::printf(
      "seed=%u: %zu rays (%zu with pieces), %zu pieces (%zu in mixed cells, %zu across "
      "several cells), %d cases (%zu with proxies)\n",
      seed, rays, nonEmpty, stats.pieces, stats.mixedCellPieces, stats.multiCellPieces, kCases,
      withProxies);
  // The generator must exercise every path of the walk, not only rays that miss.
  EXPECT_GT(nonEmpty, rays / 3);
  EXPECT_GT(withProxies, 0u);
  EXPECT_GT(stats.mixedCellPieces, 0u);
  EXPECT_GT(stats.multiCellPieces, 0u);
}

// The reverse walk (the footprint pass's search for each object's last sample) gives the forward
// pieces in the opposite order: the same lattice indices and owners (the cell may be another of
// the same agreeing block). Cases without proxies, which the reverse walk does not take.
TEST(LatticeWalk, ReverseWalkGivesTheForwardPiecesBackwards) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  static constexpr double kSampleDistances[] = {0.5, 1.0, 0.37, 2.3};
  int failures = 0, cases = 0;
  std::size_t pieces = 0, mixed = 0;
  for (int caseIndex = 0; cases < 150 && caseIndex < 2000 && failures < 10; ++caseIndex) {
    const std::unique_ptr<WalkCase> c = makeRandomCase(rng, kSampleDistances[caseIndex % 4]);
    if (!c->proxies.empty()) continue;
    ++cases;
    for (int i = 0; i < 100 && failures < 10; ++i) {
      std::string kind;
      const Ray ray = randomRay(rng, *c, kind);
      std::vector<Piece> forward, backward;
      Piece piece;
      LatticeWalker f(c->walk, ray), b(c->walk, ray, true);
      while (f.next(piece)) forward.push_back(piece);
      while (b.next(piece) && backward.size() <= forward.size()) backward.push_back(piece);
      std::reverse(backward.begin(), backward.end());
      bool same = forward.size() == backward.size();
      for (std::size_t n = 0; same && n < forward.size(); ++n)
        same = forward[n].k0 == backward[n].k0 && forward[n].k1 == backward[n].k1 &&
               forward[n].owner == backward[n].owner;
      pieces += forward.size();
      for (const Piece& p : forward) mixed += c->cellOwners[p.cell] == kMixedCell ? 1 : 0;
      if (!same) {
        ++failures;
        std::ostringstream err;
        err << "forward " << forward.size() << " pieces, reverse " << backward.size() << ":";
        for (std::size_t n = 0; n < std::max(forward.size(), backward.size()) && n < 8; ++n) {
          err << "\n  ";
          if (n < forward.size())
            err << "[" << forward[n].k0 << ", " << forward[n].k1 << "] owner " << forward[n].owner;
          err << "  |  ";
          if (n < backward.size())
            err << "[" << backward[n].k0 << ", " << backward[n].k1 << "] owner "
                << backward[n].owner;
        }
        ADD_FAILURE() << "seed " << seed << ", case " << caseIndex << " (" << describe(*c)
                      << "), ray " << i << " (" << kind << ": " << describe(ray)
                      << "): " << err.str();
      }
    }
  }
  std::printf("seed=%u: %d cases, %zu pieces (%zu in mixed cells)\n", seed, cases, pieces, mixed);
  EXPECT_EQ(cases, 150);
  EXPECT_GT(pieces, std::size_t(cases) * 20);
  EXPECT_GT(mixed, 0u);
}

// One owner in every voxel, or everywhere but one corner cell: the octree of agreeing cells lets
// a long diagonal ray cross the 128^3 grid in a handful of blocks, not cell by cell.
TEST(LatticeWalk, LeapsAcrossAgreeingBlocks) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  for (const bool oddCorner : {false, true}) {
    WalkCase c;
    c.grid.dims = {128, 128, 128};
    c.objectCount = 2;
    c.priority = {0, 1};
    c.rankOf = {0, 1};
    c.owners.assign(c.grid.voxelCount(), 0);
    if (oddCorner)
      for (int z = 0; z < kCell; ++z)
        for (int y = 0; y < kCell; ++y)
          for (int x = 0; x < kCell; ++x) c.owners[c.voxelIndexOf({x, y, z})] = 1;
    const auto cells = fast::macrocellCounts(c.grid.dims);
    c.cellOwners = computeCellOwners(c.grid.dims, cells, c.owners);
    c.contributes.assign(2, nullptr);
    c.proxyMeshes.resize(2);
    c.coarseLevels = true;
    finishWalkContext(c, 0.5);
    ASSERT_EQ(c.pyramid.codes.size(), 5u);  // 16, 8, 4, 2, 1 blocks per axis
    ASSERT_EQ(checkPyramid(c), "");
    const int levels = int(c.pyramid.codes.size()) - 1;
    // The same walk cell by cell, to show what the leap saves.
    const CellPyramid flat =
        fast::buildCellPyramid(c.walk.cells, c.walk.cellOwners, c.contributes, false);
    WalkContext cellByCell = c.walk;
    cellByCell.pyramid = &flat;
    std::size_t most = 0;
    for (int i = 0; i < 20; ++i) {
      // From outside the low corner to the high one, a little off the exact diagonal.
      const glm::dvec3 from = glm::dvec3(-5.0) + 0.8 * randomUnit(rng);
      const glm::dvec3 to = glm::dvec3(132.0) + 0.8 * randomUnit(rng);
      const Ray ray{from, glm::normalize(to - from)};
      WalkStats stats;
      const std::string problem = checkRay(c, ray, stats);
      EXPECT_TRUE(problem.empty())
          << "seed " << seed << ", ray " << describe(ray) << ": " << problem;
      // About 3 blocks per level around the odd corner; one block when the grid agrees.
      const std::size_t bound = oddCorner ? std::size_t(3 * levels + 4) : 3u;
      EXPECT_GE(stats.pieces, 1u);
      EXPECT_LE(stats.pieces, bound) << "seed " << seed << ", ray " << describe(ray)
                                     << (oddCorner ? ", one odd corner cell" : ", one owner");
      most = std::max(most, stats.pieces);
      // Cell by cell the diagonal crosses at least the 16 cells of each axis.
      LatticeWalker walker(cellByCell, ray);
      Piece piece;
      std::size_t cellPieces = 0;
      while (walker.next(piece)) ++cellPieces;
      EXPECT_GE(cellPieces, 16u) << "seed " << seed << ", ray " << describe(ray);
    }
    std::printf("seed=%u, %s: at most %zu pieces per diagonal ray\n", seed,
                oddCorner ? "one odd corner cell" : "one owner", most);
  }
}

// A proxy box with faces on half-integer planes of an identity grid, axis-parallel rays
// placed so that a crossing falls exactly on a lattice point t_k = k·dt, with sample distances
// (0.37, 0.7, 0.1) for which k·dt / dt rounds below k: a crossing at t_k is not behind sample k
// (the reference's lower_bound), so the state flips at k + 1. Exact agreement with the
// per-sample rule, as the random cases demand.
TEST(LatticeWalk, CrossingsExactlyOnALatticePointFlipAfterIt) {
  long ties = 0;
  for (const double dt : {0.37, 0.7, 0.1, 0.5}) {
    WalkCase c;
    c.grid.dims = {16, 16, 16};
    c.objectCount = 2;
    c.priority = {1, 0};
    c.rankOf = {1, 0};
    c.owners.assign(c.grid.voxelCount(), 0);
    c.cellOwners = computeCellOwners(c.grid.dims, fast::macrocellCounts(c.grid.dims), c.owners);
    c.contributes.assign(2, nullptr);
    c.proxyMeshes.resize(2);
    c.proxyMeshes[1] = tessellateBox({2.5, 2.5, 2.5}, {9.5, 9.5, 9.5});
    c.proxies = {1};
    c.coarseLevels = false;
    finishWalkContext(c, dt);
    for (int k = 1; k <= 60; ++k)
      for (int axis = 0; axis < 3; ++axis) {
        glm::dvec3 o(5.0, 6.0, 7.0), d(0.0);
        o[axis] = 2.5 - double(k) * dt;
        d[axis] = 1.0;
        const Ray ray{o, d};
        for (const double t : intersectAll(c.proxyMeshes[1], ray))
          ties += t == double(k) * dt && std::floor(t / dt) < double(k) ? 1 : 0;
        WalkStats stats;
        const std::string problem = checkRay(c, ray, stats);
        EXPECT_TRUE(problem.empty()) << "dt " << dt << ", " << describe(ray) << ": " << problem;
      }
  }
  EXPECT_GT(ties, 0) << "no crossing fell on a lattice point k·dt with k·dt / dt < k";
}

// After a forward walk stopped at any piece, the reverse walker of the same ray
// (reverseOnSameRay, as the footprint pass takes it) gives the pieces of a fresh reverse walker.
TEST(LatticeWalk, ReverseOnSameRayGivesTheFreshReversePieces) {
  std::mt19937 rng(testSeed());
  static constexpr double kSampleDistances[] = {0.5, 1.0, 0.37, 2.3};
  int cases = 0, compared = 0, failures = 0;
  for (int caseIndex = 0; cases < 150 && caseIndex < 2000 && failures < 10; ++caseIndex) {
    const std::unique_ptr<WalkCase> c = makeRandomCase(rng, kSampleDistances[caseIndex % 4]);
    if (!c->proxies.empty()) continue;
    ++cases;
    for (int i = 0; i < 100 && failures < 10; ++i) {
      std::string kind;
      const Ray ray = randomRay(rng, *c, kind);
      std::vector<Piece> fresh, reused;
      Piece piece;
      LatticeWalker b(c->walk, ray, true);
      while (b.next(piece)) fresh.push_back(piece);
      LatticeWalker f(c->walk, ray);
      const int stopAfter = pick(rng, 0, 6);
      for (int n = 0; n < stopAfter && f.next(piece); ++n) {
      }
      LatticeWalker back = f.reverseOnSameRay(c->walk);
      while (back.next(piece) && reused.size() <= fresh.size()) reused.push_back(piece);
      bool same = fresh.size() == reused.size();
      for (std::size_t n = 0; same && n < fresh.size(); ++n)
        same = fresh[n].k0 == reused[n].k0 && fresh[n].k1 == reused[n].k1 &&
               fresh[n].owner == reused[n].owner;
      ++compared;
      if (!same) {
        ++failures;
        ADD_FAILURE() << "case " << caseIndex << " (" << describe(*c) << "), ray " << i << " ("
                      << kind << ": " << describe(ray) << "): fresh " << fresh.size()
                      << " pieces, on the same ray " << reused.size();
      }
    }
  }
  EXPECT_EQ(cases, 150);
  EXPECT_GT(compared, 10000);
}

}  // namespace
}  // namespace idvr
