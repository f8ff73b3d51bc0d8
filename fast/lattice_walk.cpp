#include "lattice_walk.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "proxy_tracer.hpp"
#include "scene_data.hpp"

namespace idvr::fast {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr long kNever = std::numeric_limits<long>::max();
constexpr int kCell = 1 << kMacrocellShift;

}  // namespace

bool latticeRangeInBox(const LatticeRay& r, const glm::dvec3& lo, const glm::dvec3& hi, long& k0,
                       long& k1) {
  double t0 = r.t(r.first), t1 = r.t(r.last);
  for (int a = 0; a < 3; ++a) {
    const double o = r.origin[a], d = r.direction[a];
    if (d == 0.0) {
      if (!(o >= lo[a] && o <= hi[a])) return false;
      continue;
    }
    double ta = (lo[a] - o) / d, tb = (hi[a] - o) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t0 <= t1)) return false;  // also NaN
  k0 = std::max(r.first, long(std::floor(t0 / r.dt)) - 1);
  k1 = std::min(r.last, long(std::ceil(t1 / r.dt)) + 1);
  return k0 <= k1;
}

void cellRangeBox(const std::array<int, 3>& lo, const std::array<int, 3>& hi,
                  const std::array<int, 3>& dims, glm::dvec3& boxLo, glm::dvec3& boxHi) {
  for (int a = 0; a < 3; ++a) {
    boxLo[a] = double(lo[a] * kCell) - 1.0;
    boxHi[a] = double(std::min((hi[a] + 1) * kCell, dims[a]) - 1) + 1.0;
  }
}

CellPyramid buildCellPyramid(const std::array<int, 3>& cells, const std::uint16_t* cellOwners,
                             const std::vector<const std::vector<std::uint8_t>*>& contributes,
                             bool coarseLevels) {
  CellPyramid p;
  std::vector<std::uint32_t> base(std::size_t(cells[0]) * cells[1] * cells[2]);
  for (std::size_t c = 0; c < base.size(); ++c) {
    const std::uint16_t owner = cellOwners[c];
    if (owner == kMixedCell)
      base[c] = CellPyramid::kMixed;
    else if (owner == kNoOwner)
      base[c] = CellPyramid::kNone;
    else
      base[c] = std::uint32_t(owner) << 1 |
                std::uint32_t(!contributes[owner] || (*contributes[owner])[c] ? 1 : 0);
  }
  p.codes.push_back(std::move(base));
  p.dims.push_back(cells);
  while (coarseLevels && std::max({p.dims.back()[0], p.dims.back()[1], p.dims.back()[2]}) > 1) {
    const auto fine = p.dims.back();
    const std::array<int, 3> coarse{(fine[0] + 1) / 2, (fine[1] + 1) / 2, (fine[2] + 1) / 2};
    const std::vector<std::uint32_t>& below = p.codes.back();
    std::vector<std::uint32_t> level(std::size_t(coarse[0]) * coarse[1] * coarse[2]);
    for (int z = 0; z < coarse[2]; ++z)
      for (int y = 0; y < coarse[1]; ++y)
        for (int x = 0; x < coarse[0]; ++x) {
          std::uint32_t code = below[std::size_t(2 * x) +
                                     std::size_t(fine[0]) * (2 * y + std::size_t(fine[1]) * 2 * z)];
          for (int dz = 0; dz < 2; ++dz)
            for (int dy = 0; dy < 2; ++dy)
              for (int dx = 0; dx < 2; ++dx) {
                const int fx = 2 * x + dx, fy = 2 * y + dy, fz = 2 * z + dz;
                if (fx >= fine[0] || fy >= fine[1] || fz >= fine[2]) continue;
                if (below[std::size_t(fx) +
                          std::size_t(fine[0]) * (fy + std::size_t(fine[1]) * fz)] != code)
                  code = CellPyramid::kMixed;
              }
          level[std::size_t(x) + std::size_t(coarse[0]) * (y + std::size_t(coarse[1]) * z)] = code;
        }
    p.codes.push_back(std::move(level));
    p.dims.push_back(coarse);
  }
  return p;
}

LatticeWalker::LatticeWalker(const WalkContext& context, const Ray& worldRay, bool reverse,
                             const std::vector<std::vector<double>>* traced)
    : contextPtr_(&context), reverse_(reverse && context.proxies.empty()) {
  ray_.origin = glm::dvec3(context.worldToIndex * glm::dvec4(worldRay.origin, 1.0));
  ray_.direction = glm::dvec3(context.worldToIndex * glm::dvec4(worldRay.direction, 0.0));
  ray_.dt = context.dt;
  ray_.depthPerT = glm::dot(worldRay.direction, context.forward);
  // The slab clip of reference/frame_context.cpp.
  double tNear = 0.0, tFar = kInf;
  for (int axis = 0; axis < 3; ++axis) {
    const double lo = -0.5, hi = context.dims[axis] - 0.5;
    const double o = ray_.origin[axis], d = ray_.direction[axis];
    if (d == 0.0) {
      if (o < lo || o >= hi) return;
      continue;
    }
    double t0 = (lo - o) / d, t1 = (hi - o) / d;
    if (t0 > t1) std::swap(t0, t1);
    tNear = std::max(tNear, t0);
    tFar = std::min(tFar, t1);
  }
  if (!(tNear <= tFar)) return;
  ray_.first = long(std::ceil(tNear / ray_.dt));
  ray_.last = long(std::floor(tFar / ray_.dt));
  k_ = reverse_ ? ray_.last : ray_.first;
  cellStart_ = k_ + 1;
  for (int a = 0; a < 3; ++a) kPerIndex_[a] = 1.0 / (ray_.direction[a] * ray_.dt);
  // The points whose nearest voxel lies in one macrocell lie in a cube of side 8 (index units):
  // at most 8·√3 / (Δt · |direction|) + 1 of them, and 2 more for rounding.
  const double spacing = ray_.dt * glm::length(ray_.direction);
  runFits_ = spacing > 0.0 && 8.0 * std::sqrt(3.0) / spacing + 3.0 < double(kCellRunCapacity);
  if (empty() || context.proxies.empty()) {
    nextFlip_ = kNever;
    return;
  }
  std::vector<std::vector<double>> tracedHere;
  if (!traced) {
    if (context.tracer) {
      context.tracer->crossings(worldRay, tracedHere);
    } else {
      tracedHere.resize(context.proxies.size());
      for (std::size_t p = 0; p < context.proxies.size(); ++p)
        tracedHere[p] = intersectAll((*context.proxyMeshes)[context.proxies[p]], worldRay);
    }
    traced = &tracedHere;
  }
  const std::vector<std::vector<double>>& crossings = *traced;
  flips_.resize(crossings.size());
  // The crossings behind the origin (an eye inside a proxy starts inside it), counted as the
  // reference counts them (crossingsBehind); an origin outside the mesh's box has none, or an
  // even number (the mesh is closed).
  std::vector<std::vector<double>> behind;
  for (std::size_t p = 0; p < crossings.size(); ++p) {
    const glm::dvec3& o = worldRay.origin;
    if (p < context.proxyBoxes.size()) {  // without boxes, every proxy is traced back
      const auto& box = context.proxyBoxes[p];
      if (!(o.x >= box[0].x && o.y >= box[0].y && o.z >= box[0].z && o.x <= box[1].x &&
            o.y <= box[1].y && o.z <= box[1].z))
        continue;
    }
    long count;
    if (context.tracer) {
      if (behind.empty()) context.tracer->crossings({worldRay.origin, -worldRay.direction}, behind);
      count = std::count_if(behind[p].begin(), behind[p].end(), [](double t) { return t > 0.0; });
    } else {
      count = crossingsBehind((*context.proxyMeshes)[context.proxies[p]], worldRay);
    }
    if (count % 2 == 1) flips_[p].push_back(ray_.first);
  }
  // Crossing c is behind lattice point k when crossing < t_k (the reference's lower_bound), so
  // the state flips at the first k with t_k > crossing.
  for (std::size_t p = 0; p < crossings.size(); ++p)
    for (const double c : crossings[p]) {
      long k;
      if (!(c < ray_.t(ray_.last))) {
        k = kNever;  // after the ray's last sample (or NaN)
      } else if (c < ray_.t(ray_.first)) {
        k = ray_.first;
      } else {
        k = std::clamp(long(std::floor(c / ray_.dt)) + 1, ray_.first + 1, ray_.last);
        while (k > ray_.first + 1 && ray_.t(k - 1) > c) --k;
        while (ray_.t(k) <= c) ++k;
      }
      flips_[p].push_back(k);
    }
  flipCursor_.assign(flips_.size(), 0);
  inside_.assign(flips_.size(), 0);
  advanceProxies();
}

LatticeWalker LatticeWalker::reverseOnSameRay(const WalkContext& context) const {
  // The constructor's state for a reverse walker without proxies: ray_, kPerIndex_ and runFits_
  // depend only on the grid, the lattice and the ray, which the contexts of a frame share.
  LatticeWalker w(*this);
  w.contextPtr_ = &context;
  w.reverse_ = true;
  w.k_ = ray_.last;
  w.cellEnd_ = -1;
  w.cellStart_ = w.k_ + 1;
  w.cell_ = 0;
  w.cellCoordinate_ = {0, 0, 0};
  w.blockLevel_ = 0;
  w.cellOwner_ = 0;
  w.exitK_ = {-1, -1, -1};
  w.exitCoordinate_ = {-1, -1, -1};
  w.exitSide_ = {0, 0, 0};
  w.flips_.clear();
  w.flipCursor_.clear();
  w.inside_.clear();
  w.nextFlip_ = kNever;
  w.runActive_ = false;
  w.runFirst_ = 0;
  return w;
}

bool LatticeWalker::voxelOf(long k, std::array<int, 3>& ijk) const {
  const glm::dvec3 pos = ray_.position(k);
  for (int a = 0; a < 3; ++a) {
    // floor(u + ½) in [0, n) exactly when u + ½ is in [0, n); there truncation is the floor.
    // NaN fails the test, as in the reference.
    const double shifted = pos[a] + 0.5;
    if (!(shifted >= 0.0 && shifted < double(ctx().dims[a]))) return false;
    ijk[a] = nearestVoxelInside(pos[a]);
  }
  return true;
}

void LatticeWalker::advanceProxies() {
  nextFlip_ = kNever;
  for (std::size_t p = 0; p < flips_.size(); ++p) {
    std::size_t& c = flipCursor_[p];
    while (c < flips_[p].size() && flips_[p][c] <= k_) ++c;
    inside_[p] = std::uint8_t(c % 2);
    if (c < flips_[p].size()) nextFlip_ = std::min(nextFlip_, flips_[p][c]);
  }
}

int LatticeWalker::resolveWithProxies(int owner) const {
  const int ownerRank = owner < 0 ? ctx().objectCount : ctx().rankOf[owner];
  for (std::size_t p = 0; p < ctx().proxies.size(); ++p) {
    const int proxy = ctx().proxies[p];
    if (ctx().rankOf[proxy] >= ownerRank) break;
    if (inside_[p]) return proxy;
  }
  return owner;
}

// Walking from k_ in direction `dir` (+1 forward, -1 reverse): the first k whose nearest voxel
// along `axis` is outside block coordinate `blockCoordinate` of blocks `blockSide` voxels wide
// (or outside the grid), or the ray's end past its last (first) index. The estimate from the
// plane's t is corrected by the exact per-sample test, which is monotone in k (each rounding
// step of t_k and u_k is monotone).
long LatticeWalker::cellChange(int axis, int blockCoordinate, int blockSide, int dir) const {
  const double d = ray_.direction[axis];
  const long limit = dir > 0 ? ray_.last + 1 : ray_.first - 1;
  if (d == 0.0) return limit;
  const bool up = (d > 0.0) == (dir > 0);  // u grows along the walk
  const double bound = up ? double(std::min((blockCoordinate + 1) * blockSide, ctx().dims[axis]))
                          : double(blockCoordinate * blockSide);
  auto outside = [&](long k) {
    const double s = ray_.shifted(k, axis);
    return up ? !(s < bound) : s < bound;
  };
  // Any k near the crossing will do (the loops below make it exact); truncation, not std::ceil,
  // which is a library call without SSE4.1.
  const double estimate = ((bound - 0.5) - ray_.origin[axis]) * kPerIndex_[axis];
  const long next = k_ + dir;
  long k;
  // Forward, the first k outside is the one after the crossing: truncation + 1 (a step of the
  // correction loops saved, most of the time); going back it is the truncation itself.
  if (dir > 0)
    k = !(estimate > double(k_))      ? next
        : !(estimate < double(limit)) ? limit
                                      : std::min(std::max(long(estimate) + 1, next), limit);
  else
    k = !(estimate < double(k_))      ? next
        : !(estimate > double(limit)) ? limit
                                      : std::min(long(estimate), next);
  while (k != next && outside(k - dir)) k -= dir;
  while (k != limit && !outside(k)) k += dir;
  return k;
}

int LatticeWalker::locateBlock(const std::array<int, 3>& ijk) {
  int* c = cellCoordinate_.data();
  for (int a = 0; a < 3; ++a) c[a] = ijk[a] >> kMacrocellShift;
  cell_ =
      std::size_t(c[0]) + std::size_t(ctx().cells[0]) *
                              (std::size_t(c[1]) + std::size_t(ctx().cells[1]) * std::size_t(c[2]));
  cellOwner_ = ctx().cellOwners[cell_];
  // The coarsest block around the cell whose cells all agree (one owner, one "may contribute").
  // A block agrees only if its eight children do, so the agreeing levels are 0 .. some L: go up
  // from the cell (most blocks are small) until a level disagrees.
  if (cellOwner_ == kMixedCell || !ctx().pyramid) return 0;
  const CellPyramid& p = *ctx().pyramid;
  const int levels = int(p.codes.size());
  int l = 1;
  for (; l < levels; ++l) {
    const auto& d = p.dims[l];
    const std::size_t b =
        std::size_t(c[0] >> l) +
        std::size_t(d[0]) * (std::size_t(c[1] >> l) + std::size_t(d[1]) * std::size_t(c[2] >> l));
    if (p.codes[l][b] == CellPyramid::kMixed) break;
  }
  return l - 1;
}

int LatticeWalker::ownerAt(long k) const {
  std::array<int, 3> ijk{};
  voxelOf(k, ijk);  // inside the grid: the cell run ends where the grid does
  return resolve(voxelOwner(
      ctx(), cell_ * 512 + std::size_t((ijk[0] & 7) | (ijk[1] & 7) << 3 | (ijk[2] & 7) << 6)));
}

bool LatticeWalker::nextReverse(Piece& piece) {
  while (k_ >= ray_.first && k_ <= ray_.last) {  // the second: a ray that misses the grid
    if (k_ < cellStart_ && !enterCell(-1)) return false;
    const long start = cellStart_;
    piece.cell = cell_;
    piece.cellCoordinate = cellCoordinate_;
    piece.blockLevel = blockLevel_;
    piece.k1 = k_;
    if (cellOwner_ != kMixedCell) {
      piece.owner = resolve(cellOwner_);
      piece.k0 = start;
      k_ = start - 1;
    } else {
      piece.owner = mixedOwner(k_);
      long k = k_ - 1;
      while (k >= start && mixedOwner(k) == piece.owner) --k;
      piece.k0 = k + 1;
      k_ = k;
    }
    if (piece.owner >= 0) return true;
  }
  return false;
}

// Enters the block of the cell at k_ (after skipping, in direction `dir`, the lattice points
// outside the grid): finds where the walk leaves it, cellEnd_ going forward, cellStart_ going
// back.
bool LatticeWalker::enterCell(int dir) {
  std::array<int, 3> ijk{};
  // Only the slab clip's rounding margin lies outside the grid, at either end of the ray.
  while (k_ >= ray_.first && k_ <= ray_.last && !voxelOf(k_, ijk)) k_ += dir;
  if (k_ < ray_.first || k_ > ray_.last) return false;
  const int level = locateBlock(ijk);
  blockLevel_ = level;
  runActive_ = false;
  if (cellOwner_ == kMixedCell && runFits_) {
    enterMixedCell(dir);
    return true;
  }
  const int side = kCell << level;
  long exit = dir > 0 ? ray_.last + 1 : ray_.first - 1;  // the nearest block exit
  for (int a = 0; a < 3; ++a) {
    const int coordinate = (ijk[a] >> kMacrocellShift) >> level;
    const bool ahead = dir > 0 ? exitK_[a] > k_ : exitK_[a] < k_;
    if (exitSide_[a] != side || exitCoordinate_[a] != coordinate || !ahead) {
      exitK_[a] = cellChange(a, coordinate, side, dir);
      exitSide_[a] = side;
      exitCoordinate_[a] = coordinate;
    }
    exit = dir > 0 ? std::min(exit, exitK_[a]) : std::max(exit, exitK_[a]);
  }
  if (dir > 0)
    cellEnd_ = exit - 1;
  else
    cellStart_ = exit + 1;
  return true;
}

void LatticeWalker::enterMixedCell(int dir) {
  CellRunQuery q;
  for (int a = 0; a < 3; ++a) {
    q.origin[a] = ray_.origin[a];
    q.direction[a] = ray_.direction[a];
    q.low[a] = double(cellCoordinate_[a] * kCell);
    q.high[a] = double(std::min((cellCoordinate_[a] + 1) * kCell, ctx().dims[a]));
  }
  q.dt = ray_.dt;
  const long available = dir > 0 ? ray_.last - k_ + 1 : k_ - ray_.first + 1;
  const int count = int(std::min<long>(available, kCellRunCapacity));
  std::array<std::int32_t, kCellRunCapacity> local;
  nearestVoxelsInCell(q, k_, dir, count, local.data());
  // Each axis' nearest voxel is monotone in k, so the points in the cell are a prefix; k_ itself
  // is in it (enterCell found its voxel there).
  int inside = 0;
  while (inside < count && local[std::size_t(inside)] >= 0) ++inside;
  // The cell's owners looked up once, then read point by point.
  const OwnerVolume::CellVoxels voxels = ctx().owners->cellVoxels(cell_);
  for (int p = 0; p < inside; ++p) {
    const std::size_t v = std::size_t(local[std::size_t(p)]);
    runOwners_[std::size_t(p)] = voxels.narrow
                                     ? (voxels.narrow[v] == 0xff ? kNoOwner : voxels.narrow[v])
                                 : voxels.wide ? voxels.wide[v]
                                               : voxels.single;
  }
  runActive_ = true;
  runFirst_ = k_;
  if (dir > 0)
    cellEnd_ = k_ + inside - 1;
  else
    cellStart_ = k_ - inside + 1;
}

bool LatticeWalker::next(Piece& piece) {
  if (reverse_) return nextReverse(piece);
  while (k_ <= ray_.last) {
    if (k_ > cellEnd_ && !enterCell(+1)) return false;
    if (k_ >= nextFlip_) advanceProxies();
    const long end = std::min(cellEnd_, nextFlip_ == kNever ? cellEnd_ : nextFlip_ - 1);
    piece.cell = cell_;
    piece.cellCoordinate = cellCoordinate_;
    piece.blockLevel = blockLevel_;
    piece.k0 = k_;
    if (cellOwner_ != kMixedCell) {
      piece.owner = resolve(cellOwner_);
      piece.k1 = end;
      k_ = end + 1;
    } else {
      // Sample by sample: the run of one owner from k_.
      piece.owner = mixedOwner(k_);
      long k = k_ + 1;
      while (k <= end && mixedOwner(k) == piece.owner) ++k;
      piece.k1 = k - 1;
      k_ = k;
    }
    if (piece.owner >= 0) return true;
  }
  return false;
}

}  // namespace idvr::fast
