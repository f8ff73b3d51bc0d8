#include "footprints.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>

#include "cell_projection.hpp"
#include "idvr/image_ops.hpp"
#include "idvr/parallel.hpp"

namespace idvr::fast {

namespace {

// Per object with a box extent: which pixels' rays may meet one of its samples (cellSetMask);
// empty when any may.
std::vector<std::vector<std::uint8_t>> footprintMasks(const Frame& f) {
  const int n = int(f.scene->objects.size());
  std::vector<std::vector<std::uint8_t>> masks(static_cast<std::size_t>(n));
  const std::array<int, 3> cells = f.walk.cells;
  parallelFor(0, n, [&](int o) {
    if (f.extent[o] != Frame::Extent::Box) return;
    const CellBox& box = (*f.ownerCells)[o];
    // An object in most cells (typically the rest) is seen from nearly every pixel: not worth
    // the projection.
    if (2 * box.cells.size() > std::size_t(cells[0]) * cells[1] * cells[2]) return;
    std::vector<std::uint8_t> inSet(std::size_t(cells[0]) * cells[1] * cells[2], 0);
    for (const std::uint32_t c : box.cells) inSet[c] = 1;
    masks[std::size_t(o)] = cellSetMask(f, box.cells, inSet);
  });
  return masks;
}

// The hull intervals of a tile's rays (region_hulls.hpp), traced in 4x4 blocks of pixels as
// coherent 16-wide packets, for the pixels where the mask of some hulled object looked for holds.
class TileHulls {
 public:
  // inPass: per pixel of the frame, 1 where the current pass walks it (null: every pixel).
  template <typename Ignored>
  TileHulls(const Frame& f, int x0, int y0, const std::vector<std::vector<std::uint8_t>>& masks,
            const Ignored& ignored, const std::uint8_t* inPass)
      : x0_(x0), y0_(y0), hullOf_(f.hulls ? &f.hulls->hullOf() : nullptr) {
    // Without masks (the bounds are not usable) the walk takes no bounds at all.
    if (!hullOf_ || masks.empty()) {
      hullOf_ = nullptr;
      return;
    }
    count_ = f.hulls->hullCount();
    const int w = f.frame.width, h = f.frame.height, n = int(hullOf_->size());
    intervals_.resize(std::size_t(kTile) * kTile * std::size_t(count_));
    tileRays_.resize(std::size_t(kTile) * kTile);
    haveRay_.assign(std::size_t(kTile) * kTile, 0);
    constexpr int kBlock = 4, kPacket = RegionHulls::kPacket;
    static_assert(kBlock * kBlock == kPacket && kTile % kBlock == 0);
    Ray rays[kPacket];
    int valid[kPacket], slots[kPacket];
    std::vector<HullInterval> out(std::size_t(kPacket) * count_);
    for (int by = y0; by < std::min(h, y0 + kTile); by += kBlock)
      for (int bx = x0; bx < std::min(w, x0 + kTile); bx += kBlock) {
        int lanes = 0;
        bool anyValid = false;
        for (int y = by; y < std::min(h, by + kBlock); ++y)
          for (int x = bx; x < std::min(w, bx + kBlock); ++x) {
            const std::size_t pixel = std::size_t(y) * w + x;
            bool wanted = false;
            for (int o = 0; o < n && !wanted && (!inPass || inPass[pixel]); ++o)
              wanted = (*hullOf_)[o] >= 0 && !ignored(o) && (masks[o].empty() || masks[o][pixel]);
            rays[lanes] = f.rays(x, y);
            tileRays_[std::size_t((y - y0) * kTile + (x - x0))] = rays[lanes];
            valid[lanes] = wanted ? 1 : 0;
            slots[lanes++] = (y - y0) * kTile + (x - x0);
            anyValid = anyValid || wanted;
          }
        if (!anyValid) continue;
        for (int r = 0; r < lanes; ++r) haveRay_[std::size_t(slots[r])] = 1;
        for (int r = lanes; r < kPacket; ++r) {
          rays[r] = rays[0];
          valid[r] = 0;
        }
        f.hulls->trace(rays, valid, out.data());
        for (int r = 0; r < lanes; ++r)
          std::copy_n(out.begin() + std::ptrdiff_t(r) * count_, count_,
                      intervals_.begin() + std::ptrdiff_t(slots[r]) * count_);
      }
  }

  // The pixel's ray, as traced here when its block was, else computed.
  Ray ray(const Frame& f, int x, int y) const {
    const std::size_t slot = std::size_t((y - y0_) * kTile + (x - x0_));
    return !haveRay_.empty() && haveRay_[slot] ? tileRays_[slot] : f.rays(x, y);
  }

  // Narrows [k0, k1] to the lattice indices of the ray's stretch inside the object's hull, one
  // index of margin on each side; false when the ray misses the hull. Objects without a hull
  // keep their range. Only for pixels inside the object's mask (those are traced).
  bool narrow(int x, int y, int o, const LatticeRay& r, long& k0, long& k1) const {
    if (!hullOf_ || (*hullOf_)[o] < 0) return true;
    const HullInterval& stretch =
        intervals_[std::size_t((y - y0_) * kTile + (x - x0_)) * count_ + (*hullOf_)[o]];
    if (!stretch.meets()) return false;
    k0 = std::max(k0, long(std::floor(double(stretch.enter) / r.dt)) - 1);
    if (std::isfinite(stretch.leave))
      k1 = std::min(k1, long(std::ceil(double(stretch.leave) / r.dt)) + 1);
    return k0 <= k1;
  }

 private:
  int x0_, y0_, count_ = 0;
  const std::vector<int>* hullOf_;
  std::vector<HullInterval> intervals_;  // per pixel of the tile, per hull
  std::vector<Ray> tileRays_;            // per pixel of the tile, where haveRay_
  std::vector<std::uint8_t> haveRay_;
};

// A last depth left to the search for the greatest one: object o's on the pixel's ray, at lattice
// index `from` or before it, so at depth `bound` or less (the float it rounds to).
struct PendingLast {
  long from = 0;
  float bound = 0.0f;
  std::uint32_t pixel = 0;
};

// Conical cuts read an upper level's last depths only through their greatest value (Eq. 1's
// e_max). The forward walks left the last depths of the rays they stopped early unknown but
// bounded (`pending`, per tile and object); fp.last holds what they found, the depth of a piece
// of the object on that ray, so never more than the ray's last depth. Per level above the lowest,
// starting from the greatest depth found, the pending rays are walked back from their far ends
// in the order of their bounds, highest first, a batch at a time, and only while a bound exceeds
// the greatest depth found so far: a ray whose bound does not cannot raise it. A walk back stops
// at the object's last piece, or once it is behind that depth. The greatest depth is then the one
// every ray's walk back would give; the other rays keep the depth their forward walk found.
void searchGreatestLastDepths(const Frame& f, const WalkContext& backContext,
                              const std::vector<std::vector<std::vector<PendingLast>>>& pending,
                              Footprints& fp) {
  const int w = f.frame.width, h = f.frame.height, n = int(f.scene->objects.size());
  const int levels = int(f.levels.size());
  constexpr float kNone = -std::numeric_limits<float>::infinity();
  struct Candidate {
    float bound;
    std::uint32_t pixel;
    int object;
    long from;
  };
  // Highest bound first, ties by pixel and object. Which rays the tiles kept depends on the
  // order they ran in (their shared maximum); the greatest depth found does not.
  auto lower = [](const Candidate& a, const Candidate& b) {
    if (a.bound != b.bound) return a.bound < b.bound;
    if (a.pixel != b.pixel) return a.pixel > b.pixel;
    return a.object > b.object;
  };
  constexpr std::size_t kBatch = 64;
  for (int l = 1; l < levels; ++l) {
    std::vector<float> rowMax(std::size_t(h), kNone);
    parallelFor(0, h, [&](int y) {
      for (int o = 0; o < n; ++o) {
        if (f.levelOf[o] != l || fp.last[o].values.empty()) continue;
        for (int x = 0; x < w; ++x)
          if (fp.coverage[o].at(x, y) != 0.0f)
            rowMax[std::size_t(y)] = std::max(rowMax[std::size_t(y)], fp.last[o].at(x, y));
      }
    });
    float greatest = *std::max_element(rowMax.begin(), rowMax.end());
    std::vector<Candidate> heap;
    for (const auto& tile : pending)
      for (int o = 0; o < n; ++o) {
        if (f.levelOf[o] != l || tile[std::size_t(o)].empty()) continue;
        for (const PendingLast& p : tile[std::size_t(o)])
          if (p.bound > greatest) heap.push_back({p.bound, p.pixel, o, p.from});
      }
    std::make_heap(heap.begin(), heap.end(), lower);
    std::vector<Candidate> batch;
    std::vector<float> found;
    for (;;) {
      batch.clear();
      while (!heap.empty() && batch.size() < kBatch && heap.front().bound > greatest) {
        std::pop_heap(heap.begin(), heap.end(), lower);
        batch.push_back(heap.back());
        heap.pop_back();
      }
      if (batch.empty()) break;
      found.assign(batch.size(), kNone);
      const float atLeast = greatest;
      parallelFor(0, int(batch.size()), [&](int i) {
        const Candidate& c = batch[std::size_t(i)];
        const int x = int(c.pixel % std::uint32_t(w)), y = int(c.pixel / std::uint32_t(w));
        LatticeWalker back(backContext, f.rays(x, y), /*reverse=*/true);
        back.skipTo(c.from);
        Piece piece;
        // Every piece still to come ends at the walk's position or before it.
        while (float(back.ray().depth(back.position())) > atLeast && back.next(piece))
          if (piece.owner == c.object) {
            found[std::size_t(i)] = float(back.ray().depth(piece.k1));
            break;
          }
      });
      for (std::size_t i = 0; i < batch.size(); ++i) {
        if (found[i] == kNone) continue;
        const Candidate& c = batch[i];
        fp.last[std::size_t(c.object)].values[c.pixel] = found[i];
        greatest = std::max(greatest, found[i]);
      }
    }
  }
}

}  // namespace

Footprints traceFootprints(const Frame& f, const MapNeeds& needs) {
  const int w = f.frame.width, h = f.frame.height, n = int(f.scene->objects.size());
  Footprints fp;
  // Depths of the lowest level's objects are read by nothing but the AOVs (no level lies above
  // theirs); without AOVs (f.upperWalkUsable) their planes stay empty, and so do the first
  // (last) depths of every object when no map reads them.
  std::vector<std::uint8_t> keepFirst(std::size_t(n), 0), keepLast(std::size_t(n), 0);
  // Without AOVs, a mode that computes no Eq. 2 levels (MImP) reads nothing at all of the lowest
  // level's objects, not even their coverage: the walk does not look for them, and starts on the
  // grid where they own nothing.
  const bool bottomIgnored = f.upperWalkUsable && !needs.levels;
  auto ignored = [&](int o) { return bottomIgnored && f.levelOf[o] == 0; };
  fp.coverage.assign(n, Plane());
  fp.first.assign(n, Plane());
  fp.last.assign(n, Plane());
  for (int o = 0; o < n; ++o) {
    if (!ignored(o)) fp.coverage[o] = Plane(w, h);
    const bool depthsRead = !f.upperWalkUsable || f.levelOf[o] > 0;
    keepFirst[o] = depthsRead && needs.front;
    keepLast[o] = depthsRead && needs.depths;
    if (keepFirst[o]) fp.first[o] = Plane(w, h);
    if (keepLast[o]) fp.last[o] = Plane(w, h);
  }
  // Once a ray has met every object, the rest of it can only move last depths; they are found
  // from the far end instead, by the reverse walk (the same pieces backwards), which stops at
  // each object's last piece. The reverse walk takes no proxies.
  const bool fromBothEnds = f.proxies.empty();
  // Without last depths, a ray is done once it has met every object, proxies or not.
  const bool stopWhenAllSeen = fromBothEnds || !needs.depths;
  const WalkContext& backContext = f.upperWalkUsable ? f.upperWalk : f.footprintWalk;
  // The walk leaves out lattice indices where no object it still looks for can be (outside
  // their boxes, Frame::extent): forward, once the ray has passed every such box; in between,
  // up to the next one. Pieces left out could only move last depths, which then come from the
  // reverse walk; with proxies and last depths to find there is none, so nothing is left out.
  const bool boundsUsable = fromBothEnds || !needs.depths;
  // Coverage and last depths alone (MImP without AOVs, which ignores the lowest level): an
  // object's last piece on the ray also says that the ray meets it, so the reverse walk alone
  // finds both, and a ray that meets an object is walked once, from the far end to its last
  // piece, instead of forward to its first piece and again from the far end.
  const bool reverseOnly = fromBothEnds && bottomIgnored && needs.depths && !needs.front;
  // Without per-pixel last depths, the walks back from the far end that the forward walks leave
  // (every one but the reverse-only walk's) become a search for the greatest last depth of each
  // level, after the tiles (searchGreatestLastDepths).
  const bool greatestOnly = needs.depths && !needs.lastDepths && !reverseOnly;
  const std::vector<std::vector<std::uint8_t>> masks =
      boundsUsable ? footprintMasks(f) : std::vector<std::vector<std::uint8_t>>();
  const int tilesX = (w + kTile - 1) / kTile, tilesY = (h + kTile - 1) / kTile;
  // Per tile and object, the last depths left to the search (greatestOnly).
  std::vector<std::vector<std::vector<PendingLast>>> pending(
      greatestOnly ? std::size_t(tilesX) * tilesY : 0);
  // Per level, the greatest depth the tiles' forward walks found so far on their rays left to
  // the search (a lower bound of the level's greatest last depth, which any tile may raise).
  std::vector<std::atomic<float>> greatestFound(f.levels.size());
  for (std::atomic<float>& g : greatestFound) g.store(-std::numeric_limits<float>::infinity());
  // Which objects may own a sample on a pixel's ray: none outside its box's mask.
  auto mayBeAt = [&](int o, std::size_t pixel) {
    return !ignored(o) &&
           (!boundsUsable || f.extent[o] == Frame::Extent::Unbounded ||
            (f.extent[o] == Frame::Extent::Box && (masks[o].empty() || masks[o][pixel])));
  };
  // Per pixel, 1 where the current pass walks it; empty: every pixel, in one pass.
  std::vector<std::uint8_t> inPass;
  auto tracePass = [&] {
    const std::uint8_t* const passPixels = inPass.empty() ? nullptr : inPass.data();
    parallelFor(0, tilesX * tilesY, [&](int tile) {
      const int x0 = (tile % tilesX) * kTile, y0 = (tile / tilesX) * kTile;
      if (greatestOnly && pending[std::size_t(tile)].empty())
        pending[std::size_t(tile)].resize(std::size_t(n));
      std::vector<std::uint8_t> lastFound(std::size_t(n), 0), possible(std::size_t(n), 0),
          seenHere(std::size_t(n), 0);
      std::vector<long> rangeStart(std::size_t(n), 0), rangeEnd(std::size_t(n), -1);
      const TileCrossings crossings(f, x0, y0);
      const TileHulls hulls(f, x0, y0, masks, ignored, passPixels);
      for (int y = y0; y < std::min(h, y0 + kTile); ++y)
        for (int x = x0; x < std::min(w, x0 + kTile); ++x) {
          // A pixel outside the mask of every object looked for needs no walk at all.
          const std::size_t pixel = std::size_t(y) * w + x;
          if (passPixels && !passPixels[pixel]) continue;
          bool anyMay = false;
          for (int o = 0; o < n && !anyMay; ++o) anyMay = mayBeAt(o, pixel);
          if (!anyMay) continue;
          const Ray ray = hulls.ray(f, x, y);
          LatticeWalker walker(bottomIgnored ? f.upperWalk : f.footprintWalk, ray, false,
                               crossings.at(x, y));
          if (walker.empty()) continue;
          const LatticeRay& lattice = walker.ray();
          int possibleCount = 0;
          for (int o = 0; o < n; ++o) {
            long k0 = lattice.first, k1 = lattice.last;
            // Inside the mask, a boxed object is where the ray's stretch in its box and hull is.
            const bool may =
                mayBeAt(o, pixel) && (!boundsUsable || f.extent[o] == Frame::Extent::Unbounded ||
                                      (latticeRangeInBox(lattice, f.boxLo[o], f.boxHi[o], k0, k1) &&
                                       hulls.narrow(x, y, o, lattice, k0, k1)));
            possible[o] = may ? 1 : 0;
            rangeStart[o] = k0;
            rangeEnd[o] = k1;
            possibleCount += may ? 1 : 0;
            seenHere[o] = 0;
          }
          if (possibleCount == 0) continue;
          Piece piece;
          if (reverseOnly) {
            LatticeWalker back = walker.reverseOnSameRay(f.upperWalk);
            for (int o = 0; o < n; ++o) lastFound[o] = possible[o] ? 0 : 1;
            for (int remaining = possibleCount; remaining > 0;) {
              // Where the objects not met yet can be: from `lowest` to `reach`.
              long reach = lattice.first - 1, lowest = lattice.last + 1;
              for (int o = 0; o < n; ++o)
                if (!lastFound[o]) {
                  reach = std::max(reach, rangeEnd[o]);
                  lowest = std::min(lowest, rangeStart[o]);
                }
              if (back.position() < lowest) break;
              back.skipTo(reach);
              if (!back.next(piece)) break;
              const int o = piece.owner;
              if (lastFound[o]) continue;  // an ignored object's piece, or one met already
              lastFound[o] = 1;
              --remaining;
              fp.coverage[o].at(x, y) = 1.0f;
              fp.last[o].at(x, y) = float(back.ray().depth(piece.k1));
            }
            continue;
          }
          std::size_t bottomSeen = 0;
          int seen = 0;
          bool upper = bottomIgnored, stoppedEarly = false, skipped = false;
          // Where the objects not met yet can be: from `nextStart` to `lastEnd`.
          long nextStart = 0, lastEnd = -1;
          auto boundsOfUnseen = [&] {
            nextStart = lattice.last + 1;
            lastEnd = lattice.first - 1;
            for (int o = 0; o < n; ++o)
              if (possible[o] && !seenHere[o]) {
                nextStart = std::min(nextStart, rangeStart[o]);
                lastEnd = std::max(lastEnd, rangeEnd[o]);
              }
          };
          boundsOfUnseen();
          // An object of the lowest level whose coverage is all that is asked of it (no depths)
          // is met by the first lattice point when it owns it (typically the rest, in the air
          // around the data): then the walk need not start at the grid's entry for it, and goes
          // straight to where the others may be. Without proxies the owner volume decides.
          if (fromBothEnds && !bottomIgnored) {
            const int o = walker.volumeOwnerAt(lattice.first);
            if (o >= 0 && f.levelOf[o] == 0 && !keepFirst[o] && !keepLast[o]) {
              seenHere[o] = 1;
              fp.coverage[o].at(x, y) = 1.0f;
              ++seen;
              ++bottomSeen;
              if (possible[o]) boundsOfUnseen();
              if (f.upperWalkUsable && bottomSeen == f.bottomObjects.size()) {
                walker.switchContext(f.upperWalk);
                upper = true;
              }
            }
          }
          // Pieces come in ray order: an object's first sample opens its first piece, its last
          // sample closes its last one.
          for (;;) {
            if (boundsUsable) {
              if (walker.position() > lastEnd) {
                stoppedEarly = walker.position() <= lattice.last;
                break;
              }
              if (nextStart > walker.position()) {
                walker.skipTo(nextStart);
                skipped = true;
              }
            }
            if (!walker.next(piece)) break;
            const int o = piece.owner;
            // The grid where they own nothing still has their voxels in mixed cells.
            if (ignored(o)) continue;
            if (!seenHere[o]) {
              seenHere[o] = 1;
              fp.coverage[o].at(x, y) = 1.0f;
              if (keepFirst[o]) fp.first[o].at(x, y) = float(lattice.depth(piece.k0));
              ++seen;
              if (f.levelOf[o] == 0) ++bottomSeen;
              if (possible[o]) boundsOfUnseen();
            }
            if (keepLast[o]) fp.last[o].at(x, y) = float(lattice.depth(piece.k1));
            if (stopWhenAllSeen && seen == n) {
              stoppedEarly = true;
              break;
            }
            if (f.upperWalkUsable && !upper && bottomSeen == f.bottomObjects.size()) {
              walker.switchContext(f.upperWalk);
              upper = true;
            }
          }
          if (!needs.depths || !(stoppedEarly || skipped)) continue;
          // The last depths the forward walk may have missed, from the far end (no proxies here:
          // boundsUsable or stopWhenAllSeen). Objects of the lowest level need none when the
          // upper walk is usable.
          int lastsNeeded = 0;
          long from = lattice.first - 1;
          for (int o = 0; o < n; ++o) {
            lastFound[o] = 1;
            if (!seenHere[o] || !keepLast[o]) continue;
            lastFound[o] = 0;
            ++lastsNeeded;
            from = std::max(from, possible[o] ? rangeEnd[o] : lattice.last);
          }
          if (lastsNeeded == 0) continue;
          if (greatestOnly) {
            for (int o = 0; o < n; ++o) {
              // The lowest level's last depths are never read (only its coverage).
              if (lastFound[o] || f.levelOf[o] == 0) continue;
              // The depth the forward walk found is one of the object's on this ray, so no more
              // than the level's greatest last depth: a ray whose bound is no higher than it
              // cannot raise that, whichever tile it is in.
              std::atomic<float>& greatest = greatestFound[std::size_t(f.levelOf[o])];
              const float here = fp.last[o].at(x, y);
              float seen = greatest.load(std::memory_order_relaxed);
              while (here > seen && !greatest.compare_exchange_weak(seen, here)) {
              }
              const long bound = possible[o] ? rangeEnd[o] : lattice.last;
              const float boundDepth = float(lattice.depth(bound));
              if (boundDepth > std::max(here, seen))
                pending[std::size_t(tile)][std::size_t(o)].push_back(
                    {bound, boundDepth, std::uint32_t(pixel)});
            }
            continue;
          }
          LatticeWalker back = walker.reverseOnSameRay(backContext);
          for (int found = 0; found < lastsNeeded;) {
            if (boundsUsable) {
              long reach = lattice.first - 1;
              for (int o = 0; o < n; ++o)
                if (!lastFound[o])
                  reach = std::max(reach, possible[o] ? rangeEnd[o] : lattice.last);
              back.skipTo(std::min(reach, from));
            }
            if (!back.next(piece)) break;
            const int o = piece.owner;
            if (lastFound[o]) continue;
            lastFound[o] = 1;
            ++found;
            fp.last[o].at(x, y) = float(back.ray().depth(piece.k1));
          }
        }
    });
  };
  // AImC image space reads the coverage only through its dilation by a disc of radius r (Eq. 2,
  // docs/model.md 8.4). The even pixels of even rows go first; a pixel is then left unwalked
  // when, for every object that may be on its ray, every such pixel within r + 1.5 of it is
  // covered: every pixel p within r of it then has a covered one within √2 ≤ r, so p's dilated
  // value is 1 whatever the pixel's own coverage, which is set to 1 (docs/fast.md, "Settled
  // coverage").
  const double dilation = f.scene->compositing.footprintDilationPixels;
  const bool settleInteriors = !needs.coverage && dilation >= 1.5;
  if (!settleInteriors) {
    tracePass();
  } else {
    auto onLattice = [](int x, int y) { return x % 2 == 0 && y % 2 == 0; };
    inPass.assign(std::size_t(w) * h, 0);
    for (int y = 0; y < h; y += 2)
      for (int x = 0; x < w; x += 2) inPass[std::size_t(y) * w + x] = 1;
    tracePass();
    // Per object: the pixels within r + 1.5 of a lattice pixel it does not cover.
    std::vector<Plane> open(static_cast<std::size_t>(n));
    parallelFor(0, n, [&](int o) {
      if (ignored(o)) return;
      Plane uncovered(w, h, 0.0f);
      for (int y = 0; y < h; y += 2)
        for (int x = 0; x < w; x += 2)
          if (fp.coverage[o].at(x, y) == 0.0f) uncovered.at(x, y) = 1.0f;
      open[std::size_t(o)] = dilate(uncovered, dilation + 1.5);
    });
    parallelFor(0, h, [&](int y) {
      for (int x = 0; x < w; ++x) {
        const std::size_t pixel = std::size_t(y) * w + x;
        bool settled = !onLattice(x, y);
        for (int o = 0; o < n && settled; ++o)
          settled = !mayBeAt(o, pixel) || open[std::size_t(o)].at(x, y) == 0.0f;
        inPass[pixel] = !onLattice(x, y) && !settled;
        if (!settled) continue;
        for (int o = 0; o < n; ++o)
          if (mayBeAt(o, pixel)) fp.coverage[o].at(x, y) = 1.0f;
      }
    });
    tracePass();
  }
  if (greatestOnly) searchGreatestLastDepths(f, backContext, pending, fp);
  return fp;
}

}  // namespace idvr::fast
