#include "footprints.hpp"

#include <algorithm>
#include <cstdint>
#include <optional>
#include <vector>

#include "footprint_bounds.hpp"
#include "greatest_last_depth.hpp"
#include "idvr/image_ops.hpp"
#include "idvr/parallel.hpp"

namespace idvr::fast {

namespace {

// The footprint pass of one frame: which objects and depths it looks for, which shortcuts those
// needs allow (docs/fast.md, "The lattice walk" and "Importance maps: only what the mode
// reads"), and the planes it fills.
class FootprintTracer {
 public:
  FootprintTracer(const Frame& f, const MapNeeds& needs);
  Footprints trace();

 private:
  // Per object, what the walks of the pixel being traced know; one per tile, reused per pixel.
  struct RayState {
    explicit RayState(int n)
        : lastFound(std::size_t(n), 0),
          possible(std::size_t(n), 0),
          seenHere(std::size_t(n), 0),
          rangeStart(std::size_t(n), 0),
          rangeEnd(std::size_t(n), -1) {}
    std::vector<std::uint8_t> lastFound, possible, seenHere;
    // Where object o can be on the ray (possible[o]): lattice indices rangeStart..rangeEnd.
    std::vector<long> rangeStart, rangeEnd;
    int possibleCount = 0;
  };

  bool ignored(int o) const { return bottomIgnored_ && f_.levelOf[o] == 0; }
  // Whether object o may own a sample on the pixel's ray: not outside its box's mask.
  bool mayBeAt(int o, std::size_t pixel) const {
    return !ignored(o) &&
           (!boundsUsable_ || f_.extent[o] == Frame::Extent::Unbounded ||
            (f_.extent[o] == Frame::Extent::Box && (masks_[o].empty() || masks_[o][pixel])));
  }

  // Every tile's pixels where inPass is 1 (null: every pixel).
  void tracePass(const std::uint8_t* inPass);
  void tracePixel(int tile, int x, int y, const TileCrossings& crossings, const TileHulls& hulls,
                  RayState& s);
  // Coverage and last depths from the far end alone (reverseOnly_).
  void walkReverseOnly(int x, int y, const LatticeWalker& walker, RayState& s);
  // Coverage, first and last depths in ray order, until the ray has met every object or passed
  // where they can be. True when the walk left lattice indices out (skipped or stopped early),
  // where last depths may lie.
  bool walkForward(int x, int y, LatticeWalker& walker, RayState& s);
  // The last depths the forward walk may have missed: from the far end, or kept for the search
  // for the greatest one (greatestOnly_).
  void findLastDepths(int tile, int x, int y, const LatticeWalker& walker, RayState& s);
  // Between the passes of settled coverage: sets the coverage of the pixels it leaves out and
  // marks, in inPass, those the second pass walks.
  void settleCoverage(std::vector<std::uint8_t>& inPass);

  const Frame& f_;
  const MapNeeds& needs_;
  const int w_, h_, n_, tilesX_, tilesY_;
  bool bottomIgnored_ = false, fromBothEnds_ = false, stopWhenAllSeen_ = false;
  bool boundsUsable_ = false, reverseOnly_ = false, greatestOnly_ = false;
  const WalkContext& backContext_;
  std::vector<std::uint8_t> keepFirst_, keepLast_, lookedFor_;
  std::vector<std::vector<std::uint8_t>> masks_;
  std::optional<GreatestLastDepthSearch> greatest_;
  Footprints fp_;
};

FootprintTracer::FootprintTracer(const Frame& f, const MapNeeds& needs)
    : f_(f),
      needs_(needs),
      w_(f.frame.width),
      h_(f.frame.height),
      n_(int(f.scene->objects.size())),
      tilesX_((w_ + kTile - 1) / kTile),
      tilesY_((h_ + kTile - 1) / kTile),
      backContext_(f.upperWalkUsable ? f.upperWalk : f.footprintWalk) {
  // Without AOVs, a mode that computes no Eq. 2 levels (MImP) reads nothing at all of the lowest
  // level's objects, not even their coverage: the walk does not look for them, and starts on the
  // grid where they own nothing.
  bottomIgnored_ = f.upperWalkUsable && !needs.levels;
  // Once a ray has met every object, the rest of it can only move last depths; they are found
  // from the far end instead, by the reverse walk (the same pieces backwards), which stops at
  // each object's last piece. The reverse walk takes no proxies.
  fromBothEnds_ = f.proxies.empty();
  // Without last depths, a ray is done once it has met every object, proxies or not.
  stopWhenAllSeen_ = fromBothEnds_ || !needs.depths;
  // The walk leaves out lattice indices where no object it still looks for can be (outside
  // their boxes, Frame::extent): forward, once the ray has passed every such box; in between,
  // up to the next one. Pieces left out could only move last depths, which then come from the
  // reverse walk; with proxies and last depths to find there is none, so nothing is left out.
  boundsUsable_ = fromBothEnds_ || !needs.depths;
  // Coverage and last depths alone (MImP without AOVs, which ignores the lowest level): an
  // object's last piece on the ray also says that the ray meets it, so the reverse walk alone
  // finds both, and a ray that meets an object is walked once, from the far end to its last
  // piece, instead of forward to its first piece and again from the far end.
  reverseOnly_ = fromBothEnds_ && bottomIgnored_ && needs.depths && !needs.front;
  // Without per-pixel last depths, the walks back from the far end that the forward walks leave
  // (every one but the reverse-only walk's) become a search for the greatest last depth of each
  // level, after the tiles.
  greatestOnly_ = needs.depths && !needs.lastDepths && !reverseOnly_;
  if (greatestOnly_) greatest_.emplace(f, tilesX_ * tilesY_);
  if (boundsUsable_) masks_ = footprintMasks(f);
  // Depths of the lowest level's objects are read by nothing but the AOVs (no level lies above
  // theirs); without AOVs (f.upperWalkUsable) their planes stay empty, and so do the first
  // (last) depths of every object when no map reads them.
  keepFirst_.assign(std::size_t(n_), 0);
  keepLast_.assign(std::size_t(n_), 0);
  lookedFor_.assign(std::size_t(n_), 0);
  fp_.coverage.assign(n_, Plane());
  fp_.first.assign(n_, Plane());
  fp_.last.assign(n_, Plane());
  for (int o = 0; o < n_; ++o) {
    lookedFor_[o] = ignored(o) ? 0 : 1;
    if (lookedFor_[o]) fp_.coverage[o] = Plane(w_, h_);
    const bool depthsRead = !f.upperWalkUsable || f.levelOf[o] > 0;
    keepFirst_[o] = depthsRead && needs.front;
    keepLast_[o] = depthsRead && needs.depths;
    if (keepFirst_[o]) fp_.first[o] = Plane(w_, h_);
    if (keepLast_[o]) fp_.last[o] = Plane(w_, h_);
  }
}

Footprints FootprintTracer::trace() {
  // AImC image space reads the coverage only through its dilation by a disc of radius r (Eq. 2,
  // docs/model.md 8.4): where nothing else reads it and r ≥ 1.5, the coverage of most pixels
  // follows from their neighbours' (settleCoverage).
  const bool settle = !needs_.coverage && f_.scene->compositing.footprintDilationPixels >= 1.5;
  if (!settle) {
    tracePass(nullptr);
  } else {
    // The even pixels of even rows first.
    std::vector<std::uint8_t> inPass(std::size_t(w_) * h_, 0);
    for (int y = 0; y < h_; y += 2)
      for (int x = 0; x < w_; x += 2) inPass[std::size_t(y) * w_ + x] = 1;
    tracePass(inPass.data());
    settleCoverage(inPass);
    tracePass(inPass.data());
  }
  if (greatest_) greatest_->run(backContext_, fp_);
  return std::move(fp_);
}

void FootprintTracer::tracePass(const std::uint8_t* inPass) {
  parallelFor(0, tilesX_ * tilesY_, [&](int tile) {
    const int x0 = (tile % tilesX_) * kTile, y0 = (tile / tilesX_) * kTile;
    RayState state(n_);
    const TileCrossings crossings(f_, x0, y0);
    const TileHulls hulls(f_, x0, y0, masks_, lookedFor_, inPass);
    for (int y = y0; y < std::min(h_, y0 + kTile); ++y)
      for (int x = x0; x < std::min(w_, x0 + kTile); ++x)
        if (!inPass || inPass[std::size_t(y) * w_ + x])
          tracePixel(tile, x, y, crossings, hulls, state);
  });
}

void FootprintTracer::tracePixel(int tile, int x, int y, const TileCrossings& crossings,
                                 const TileHulls& hulls, RayState& s) {
  // A pixel outside the mask of every object looked for needs no walk at all.
  const std::size_t pixel = std::size_t(y) * w_ + x;
  bool anyMay = false;
  for (int o = 0; o < n_ && !anyMay; ++o) anyMay = mayBeAt(o, pixel);
  if (!anyMay) return;
  LatticeWalker walker(bottomIgnored_ ? f_.upperWalk : f_.footprintWalk, hulls.ray(f_, x, y), false,
                       crossings.at(x, y));
  if (walker.empty()) return;
  const LatticeRay& lattice = walker.ray();
  s.possibleCount = 0;
  for (int o = 0; o < n_; ++o) {
    long k0 = lattice.first, k1 = lattice.last;
    // Inside the mask, a boxed object is where the ray's stretch in its box and hull is.
    const bool may =
        mayBeAt(o, pixel) && (!boundsUsable_ || f_.extent[o] == Frame::Extent::Unbounded ||
                              (latticeRangeInBox(lattice, f_.boxLo[o], f_.boxHi[o], k0, k1) &&
                               hulls.narrow(x, y, o, lattice, k0, k1)));
    s.possible[o] = may ? 1 : 0;
    s.rangeStart[o] = k0;
    s.rangeEnd[o] = k1;
    s.possibleCount += may ? 1 : 0;
    s.seenHere[o] = 0;
  }
  if (s.possibleCount == 0) return;
  if (reverseOnly_) {
    walkReverseOnly(x, y, walker, s);
    return;
  }
  if (walkForward(x, y, walker, s) && needs_.depths) findLastDepths(tile, x, y, walker, s);
}

void FootprintTracer::walkReverseOnly(int x, int y, const LatticeWalker& walker, RayState& s) {
  const LatticeRay& lattice = walker.ray();
  LatticeWalker back = walker.reverseOnSameRay(f_.upperWalk);
  for (int o = 0; o < n_; ++o) s.lastFound[o] = s.possible[o] ? 0 : 1;
  Piece piece;
  for (int remaining = s.possibleCount; remaining > 0;) {
    // Where the objects not met yet can be: from `lowest` to `reach`.
    long reach = lattice.first - 1, lowest = lattice.last + 1;
    for (int o = 0; o < n_; ++o)
      if (!s.lastFound[o]) {
        reach = std::max(reach, s.rangeEnd[o]);
        lowest = std::min(lowest, s.rangeStart[o]);
      }
    if (back.position() < lowest) break;
    back.skipTo(reach);
    if (!back.next(piece)) break;
    const int o = piece.owner;
    if (s.lastFound[o]) continue;  // an ignored object's piece, or one met already
    s.lastFound[o] = 1;
    --remaining;
    fp_.coverage[o].at(x, y) = 1.0f;
    fp_.last[o].at(x, y) = float(back.ray().depth(piece.k1));
  }
}

bool FootprintTracer::walkForward(int x, int y, LatticeWalker& walker, RayState& s) {
  const LatticeRay& lattice = walker.ray();
  std::size_t bottomSeen = 0;
  int seen = 0;
  bool upper = bottomIgnored_, stoppedEarly = false, skipped = false;
  // Where the objects not met yet can be: from `nextStart` to `lastEnd`.
  long nextStart = 0, lastEnd = -1;
  auto boundsOfUnseen = [&] {
    nextStart = lattice.last + 1;
    lastEnd = lattice.first - 1;
    for (int o = 0; o < n_; ++o)
      if (s.possible[o] && !s.seenHere[o]) {
        nextStart = std::min(nextStart, s.rangeStart[o]);
        lastEnd = std::max(lastEnd, s.rangeEnd[o]);
      }
  };
  boundsOfUnseen();
  // An object of the lowest level whose coverage is all that is asked of it (no depths) is met
  // by the first lattice point when it owns it (typically the rest, in the air around the data):
  // then the walk need not start at the grid's entry for it, and goes straight to where the
  // others may be. Without proxies the owner volume decides.
  if (fromBothEnds_ && !bottomIgnored_) {
    const int o = walker.volumeOwnerAt(lattice.first);
    if (o >= 0 && f_.levelOf[o] == 0 && !keepFirst_[o] && !keepLast_[o]) {
      s.seenHere[o] = 1;
      fp_.coverage[o].at(x, y) = 1.0f;
      ++seen;
      ++bottomSeen;
      if (s.possible[o]) boundsOfUnseen();
      if (f_.upperWalkUsable && bottomSeen == f_.bottomObjects.size()) {
        walker.switchContext(f_.upperWalk);
        upper = true;
      }
    }
  }
  // Pieces come in ray order: an object's first sample opens its first piece, its last sample
  // closes its last one.
  Piece piece;
  for (;;) {
    if (boundsUsable_) {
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
    if (!s.seenHere[o]) {
      s.seenHere[o] = 1;
      fp_.coverage[o].at(x, y) = 1.0f;
      if (keepFirst_[o]) fp_.first[o].at(x, y) = float(lattice.depth(piece.k0));
      ++seen;
      if (f_.levelOf[o] == 0) ++bottomSeen;
      if (s.possible[o]) boundsOfUnseen();
    }
    if (keepLast_[o]) fp_.last[o].at(x, y) = float(lattice.depth(piece.k1));
    if (stopWhenAllSeen_ && seen == n_) {
      stoppedEarly = true;
      break;
    }
    if (f_.upperWalkUsable && !upper && bottomSeen == f_.bottomObjects.size()) {
      walker.switchContext(f_.upperWalk);
      upper = true;
    }
  }
  return stoppedEarly || skipped;
}

void FootprintTracer::findLastDepths(int tile, int x, int y, const LatticeWalker& walker,
                                     RayState& s) {
  // No proxies here: boundsUsable_ or stopWhenAllSeen_. Objects of the lowest level need none
  // when the upper walk is usable.
  const LatticeRay& lattice = walker.ray();
  int lastsNeeded = 0;
  long from = lattice.first - 1;
  for (int o = 0; o < n_; ++o) {
    s.lastFound[o] = 1;
    if (!s.seenHere[o] || !keepLast_[o]) continue;
    s.lastFound[o] = 0;
    ++lastsNeeded;
    from = std::max(from, s.possible[o] ? s.rangeEnd[o] : lattice.last);
  }
  if (lastsNeeded == 0) return;
  if (greatest_) {
    const std::uint32_t pixel = std::uint32_t(std::size_t(y) * w_ + x);
    for (int o = 0; o < n_; ++o) {
      // The lowest level's last depths are never read (only its coverage).
      if (s.lastFound[o] || f_.levelOf[o] == 0) continue;
      const long bound = s.possible[o] ? s.rangeEnd[o] : lattice.last;
      greatest_->keep(tile, o, fp_.last[o].at(x, y), bound, float(lattice.depth(bound)), pixel);
    }
    return;
  }
  LatticeWalker back = walker.reverseOnSameRay(backContext_);
  Piece piece;
  for (int found = 0; found < lastsNeeded;) {
    if (boundsUsable_) {
      long reach = lattice.first - 1;
      for (int o = 0; o < n_; ++o)
        if (!s.lastFound[o]) reach = std::max(reach, s.possible[o] ? s.rangeEnd[o] : lattice.last);
      back.skipTo(std::min(reach, from));
    }
    if (!back.next(piece)) break;
    const int o = piece.owner;
    if (s.lastFound[o]) continue;
    s.lastFound[o] = 1;
    ++found;
    fp_.last[o].at(x, y) = float(back.ray().depth(piece.k1));
  }
}

// A pixel off the lattice of the first pass is left unwalked when, for every object that may be
// on its ray, every lattice pixel within r + 1.5 of it is covered: every pixel p within r of it
// then has a covered one within √2 ≤ r, so p's dilated value is 1 whatever the pixel's own
// coverage, which is set to 1 (docs/fast.md, "Settled coverage").
void FootprintTracer::settleCoverage(std::vector<std::uint8_t>& inPass) {
  const double dilation = f_.scene->compositing.footprintDilationPixels;
  auto onLattice = [](int x, int y) { return x % 2 == 0 && y % 2 == 0; };
  // Per object: the pixels within r + 1.5 of a lattice pixel it does not cover.
  std::vector<Plane> open(static_cast<std::size_t>(n_));
  parallelFor(0, n_, [&](int o) {
    if (ignored(o)) return;
    Plane uncovered(w_, h_, 0.0f);
    for (int y = 0; y < h_; y += 2)
      for (int x = 0; x < w_; x += 2)
        if (fp_.coverage[o].at(x, y) == 0.0f) uncovered.at(x, y) = 1.0f;
    open[std::size_t(o)] = dilate(uncovered, dilation + 1.5);
  });
  parallelFor(0, h_, [&](int y) {
    for (int x = 0; x < w_; ++x) {
      const std::size_t pixel = std::size_t(y) * w_ + x;
      bool settled = !onLattice(x, y);
      for (int o = 0; o < n_ && settled; ++o)
        settled = !mayBeAt(o, pixel) || open[std::size_t(o)].at(x, y) == 0.0f;
      inPass[pixel] = !onLattice(x, y) && !settled;
      if (!settled) continue;
      for (int o = 0; o < n_; ++o)
        if (mayBeAt(o, pixel)) fp_.coverage[o].at(x, y) = 1.0f;
    }
  });
}

}  // namespace

Footprints traceFootprints(const Frame& f, const MapNeeds& needs) {
  return FootprintTracer(f, needs).trace();
}

}  // namespace idvr::fast
