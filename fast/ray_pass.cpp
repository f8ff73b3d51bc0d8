// One ray's render pass: the reference's lattice and per-sample rules (docs/model.md), walked in
// pieces (lattice_walk.cpp), classified a chunk at a time by the SIMD kernel (kernels.cpp) and
// composited in order (compositor.hpp).
#include "ray_pass.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "compositor.hpp"
#include "idvr/scene.hpp"
#include "lattice_walk.hpp"
#include "sample_rule.hpp"
#include "scene_data.hpp"
#include "sparseness.hpp"
#include "walk_kernels.hpp"

namespace idvr::fast {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// The fewest lattice points a refresh of a ray's sample bits covers (liveSamples).
constexpr long kLiveWindowMin = 32;

// The first lattice index of from .. to whose depth is at least `depth` (depth grows along the
// ray), or to + 1.
long firstAtDepth(const LatticeRay& r, long from, long to, double depth) {
  if (!(r.depth(to) >= depth)) return to + 1;
  while (from < to) {
    const long mid = from + (to - from) / 2;
    (r.depth(mid) >= depth ? to : from) = mid + (r.depth(mid) >= depth ? 0 : 1);
  }
  return from;
}

// The thinning order's positions below which object o's samples are drawn at `level`
// (ThinningOrder::drawnBelow; 0 for other schemes), for `drawn`.
std::uint64_t thinningBound(const Frame& f, int o, double level) {
  if (f.object(o).sparseness.scheme != SparsenessScheme::Thinning || !f.thinning[o]) return 0;
  return f.thinning[o]->drawnBelow(level);
}

inline bool drawn(const Frame& f, int o, const std::array<int, 3>& ijk, std::size_t voxel,
                  double level, std::uint64_t thinnedBelow) {
  if (level >= 1.0) return true;
  const Sparseness& sp = f.object(o).sparseness;
  if (sp.scheme == SparsenessScheme::ScreenDoor) {
    const ScreenDoorTable& table = *f.screenDoor[o];
    const int p = table.period, m = table.mask;
    // Voxel indices inside the grid are non-negative, so % is the lattice's modulo.
    const int i = m >= 0 ? (ijk[0] & m) + p * ((ijk[1] & m) + p * (ijk[2] & m))
                         : ijk[0] % p + p * (ijk[1] % p + p * (ijk[2] % p));
    return table.threshold[std::size_t(i)] < level;
  }
  if (sp.scheme == SparsenessScheme::Thinning) {
    const ThinningOrder& order = *f.thinning[o];  // rank < level: position < thinnedBelow
    return !order.position.empty() && order.position[voxel] < thinnedBelow;
  }
  return true;
}

// The sample bits' test for the samples of a ray, for liveSamples.
LiveQuery liveQuery(const Frame& f, const LatticeRay& r) {
  LiveQuery q;
  const SampleBits& bits = *f.sampleBits;
  for (int a = 0; a < 3; ++a) {
    q.origin[a] = r.origin[a];
    q.direction[a] = r.direction[a];
    q.lo[a] = double(bits.lo[a]);
    q.hi[a] = double(bits.lo[a] + bits.cells[a] - 1);
  }
  q.dt = r.dt;
  q.cells[0] = double(bits.cells[0]);
  q.cells[1] = double(bits.cells[1]);
  q.bits = bits.words.data();
  return q;
}

// `drawn`'s test for the samples of a ray at sparseness level `level` < 1 of object o, for
// drawnSamples; thresholds and positions stay null when no sample is drawn (thinning without an
// order).
DrawnQuery drawnQuery(const Frame& f, int o, const LatticeRay& r, const std::array<int, 3>& dims,
                      double level) {
  DrawnQuery q;
  for (int a = 0; a < 3; ++a) {
    q.origin[a] = r.origin[a];
    q.direction[a] = r.direction[a];
  }
  q.dt = r.dt;
  q.level = level;
  if (f.object(o).sparseness.scheme == SparsenessScheme::ScreenDoor) {
    const ScreenDoorTable& table = *f.screenDoor[o];
    q.thresholds = table.threshold.data();
    q.period = double(table.period);
  } else {
    const ThinningOrder& order = *f.thinning[o];
    q.positions = order.position.empty() ? nullptr : order.position.data();
    q.bound = std::int64_t(order.drawnBelow(level));
    q.nx = double(dims[0]);
    q.ny = double(dims[1]);
  }
  return q;
}

// Which kernel outputs a drawn sample of object o at add-level `level` needs.
std::uint8_t needsOf(const Frame& f, int o, double level) {
  const Object& obj = f.object(o);
  const Appearance& look = obj.appearance;
  if (look.field < 0) return 0;
  const bool visible = !look.transferFunction.empty();
  const bool blended = obj.sparseness.scheme == SparsenessScheme::Style && level < 1.0;
  std::uint8_t needs = kNeedValue;
  auto addStyle = [&](LocalStyle s) {
    if (s == LocalStyle::Dvr && visible) needs |= kNeedClassify;  // shading: the kernel's own
    if (s == LocalStyle::Xray && visible) needs |= kNeedClassify;
    if (s == LocalStyle::Contour) needs |= kNeedGradient;
  };
  addStyle(look.style);
  if (blended) addStyle(obj.sparseness.sparseStyle);
  return needs;
}

// Phase B: each slot's samples through the SIMD kernel.
void runKernels(const Frame& f, Scratch& sc) {
  for (int si = 0; si < sc.slotCount; ++si) {
    Slot& slot = sc.slots[si];
    const std::size_t n = slot.count;
    if (n == 0) continue;
    const std::size_t padded = (n + kMaxLanes - 1) / kMaxLanes * kMaxLanes;
    // Padding lanes repeat the last sample's position, so that they keep a vector in the
    // interior (the kernel's row gathers) and need the gradient only where the last sample
    // does; their other inputs are whatever earlier lanes left there (finite: the arrays start
    // zeroed and only ever hold levels, flags and normals), and their outputs are never read.
    for (std::size_t j = n; j < padded; ++j)
      for (int a = 0; a < 3; ++a) slot.pos[a][j] = slot.pos[a][n - 1];
    ClassifyParams p = f.params[slot.object];
    p.classify = (slot.needs & kNeedClassify) != 0;
    p.gradient = (slot.needs & kNeedGradient) != 0;
    p.shading = p.classify && f.object(slot.object).appearance.shading;
    p.lights = &sc.lights;
    ClassifyBatch io;
    for (int a = 0; a < 3; ++a) {
      io.position[a] = slot.pos[a].data();
      io.normal[a] = slot.normal[a].data();
      io.gradient[a] = slot.grad[a].data();
    }
    io.level = slot.level.data();
    io.hasNormal = slot.hasNormal.data();
    io.value = slot.value.data();
    for (int c = 0; c < 4; ++c) {
      io.tf[c] = slot.tf[c].data();
      io.premultiplied[c] = slot.pre[c].data();
    }
    io.transmittance = slot.transmittance.data();
    // The kernel rounds n up to its own target's vector (8 lanes on AVX2, 16 on AVX-512), not
    // to the widest: a lane's outputs do not depend on the others in its vector.
    classifyBatch(p, io, n);
    for (int pass = 1; pass < f.kernelPasses; ++pass) classifyBatch(p, io, n);  // to price it
    // Colours the kernel did not write are zero, as the styles expect of samples that need
    // only the value. Gradients it did not write are never read: an event whose samples need
    // the gradient has put kNeedGradient into its slot's needs.
    if (!p.classify) {
      for (int c = 0; c < 4; ++c) {
        std::fill_n(slot.tf[c].begin(), n, 0.0f);
        std::fill_n(slot.pre[c].begin(), n, 0.0f);
      }
      std::fill_n(slot.transmittance.begin(), n, 1.0f);
    }
  }
}

// Phase A's state that outlives a chunk.
struct WalkState {
  int pendingCut = -1;       // the cut level whose countersink normal the next sample takes
  bool segmentOpen = false;  // the last event was part of a non-DVR segment (not yet flushed)
  int segmentOwner = -1;     // whose segment, while segmentOpen
  double occludingUntil = -kInf;
  // The sample bits of lattice points liveFrom .. liveFrom + liveCount - 1 (liveSamples), kept
  // across pieces and chunks of the ray: a point's bit depends on its position only.
  long liveFrom = 0;
  int liveCount = 0;
  std::uint64_t live = 0;
  // Points skipped since the last event, for the next one (Event::skipped).
  std::uint32_t pendingSkipped = 0;
  // ruleThreshold of the last owner asked for: a ray's pieces mostly repeat their owner.
  int thresholdOwner = -1;
  double threshold = 0.0;
  // VPImC: the occluding part reached the termination threshold in an earlier chunk, so its
  // later samples are not drawn and need no events.
  bool occluderDone = false;
  // The last event ends a segment: its flush may make the ray opaque, and only a later sample's
  // event tests termination (the reference tests it at the next drawn sample, whoever owns it).
  bool segmentEndUntested = false;
};

// Appends event e, which carries the points skipped since the last one.
void pushEvent(WalkState& state, Scratch& sc, Event e) {
  e.skipped = state.pendingSkipped;
  state.pendingSkipped = 0;
  state.segmentEndUntested = e.kind == Event::kEndSegment;
  sc.events.push_back(e);
}

// Runs at least this long get their positions by samplePositions, shorter ones in the loop.
constexpr int kVectorPositions = 16;

long emitEvents(const Frame& f, int x, int y, const LatticeWalker& walker, const Piece& piece,
                long k, std::size_t budget, WalkState& state, Scratch& sc, std::size_t& work) {
  int& pendingCut = state.pendingCut;
  const LatticeRay& r = walker.ray();
  const int o = piece.owner;
  const CompositingMode mode = f.frame.mode;
  // Depth is monotone along the ray, so "before the threshold" holds on a prefix or a suffix of
  // the piece: binary search finds where it flips.
  long end = piece.k1;
  if (state.thresholdOwner != o) {
    state.threshold = ruleThreshold(f, x, y, o);
    state.thresholdOwner = o;
  }
  const double threshold = state.threshold;
  if (threshold > -kInf) {
    auto before = [&](long j) { return r.depth(j) < threshold; };
    const bool atStart = before(k);
    if (before(end) != atStart) {
      long lo = k, hi = end;
      while (hi - lo > 1) {
        const long mid = lo + (hi - lo) / 2;
        (before(mid) == atStart ? lo : hi) = mid;
      }
      end = lo;
    }
  }
  const Rule rule = sampleRule(f, x, y, o, r.depth(k));
  if (state.occluderDone && rule.occluding && mode == CompositingMode::Vpimc) return end + 1;
  if (rule.skip) {
    // Consecutive cut samples only end the pending segment; the last one's level is the cut
    // that the next sample's countersink normal refers to.
    Event e;
    e.kind = Event::kEndSegment;
    pushEvent(state, sc, e);
    state.segmentOpen = false;
    pendingCut = sampleRule(f, x, y, o, r.depth(end)).cutBy;
    return end + 1;
  }
  const Object& obj = f.object(o);
  const Sparseness& sp = obj.sparseness;
  Event proto;
  proto.owner = o;
  proto.level =
      (sp.scheme == SparsenessScheme::ScreenDoor || sp.scheme == SparsenessScheme::Thinning)
          ? 1.0
          : rule.level;
  proto.occluding = rule.occluding && mode == CompositingMode::Vpimc;
  proto.needs = needsOf(f, o, proto.level);
  proto.plain = obj.appearance.style == LocalStyle::Dvr &&
                !(sp.scheme == SparsenessScheme::Style && proto.level < 1.0);
  const float kernelLevel = sp.scheme == SparsenessScheme::Style ? 1.0f : float(proto.level);
  const bool perSampleDrawn = rule.level < 1.0 && (sp.scheme == SparsenessScheme::ScreenDoor ||
                                                   sp.scheme == SparsenessScheme::Thinning);
  // The piece's first sample, drawn or not, ends another object's pending segment (the
  // reference's passUndrawn). Without a screen door or thinning that sample has an event that
  // does it; here it may have none.
  const bool endsSegment = perSampleDrawn && state.segmentOpen && state.segmentOwner != o;
  if (endsSegment) {
    Event e;
    e.kind = Event::kEndSegment;
    e.occluding = proto.occluding;  // the reference does not look at it once that part is done
    pushEvent(state, sc, e);
    state.segmentOpen = false;
  }
  // Empty-space skipping: a plain-DVR sample in a macrocell where the object's transfer function
  // is zero over the cell's value range has opacity exactly 0; it still ends the pending segment
  // and still counts for early termination, it is only not classified.
  const bool skipped = f.skipping && proto.needs && f.contributes[o] && proto.plain &&
                       !(*f.contributes[o])[piece.cell];
  // Plain samples first .. last that add nothing extend the previous such run: each would only
  // end the pending segment (a no-op after the first) and be tested for termination, which the
  // run's last depth decides identically (nothing is added in between, depth grows along the
  // ray). Where the test stops the ray is the joined run's first sample at or past the front
  // depth: between two runs that one event joins lie only samples where the test fails (no
  // event needed them: no segment was open, and the ray was not opaque or they lay before
  // VPImC's front depth).
  auto addNothing = [&](long first, long last, bool single = false) {
    state.segmentOpen = false;
    // Not across the occluding part's end: its samples stop counting once it has terminated.
    if (!single && !sc.events.empty() && sc.events.back().kind == Event::kEmpty &&
        !sc.events.back().single && sc.events.back().occluding == proto.occluding) {
      sc.events.back().k = last;
      sc.events.back().skipped += state.pendingSkipped;
      state.pendingSkipped = 0;
      return;
    }
    Event e = proto;
    e.kind = Event::kEmpty;
    e.needs = 0;
    e.k = last;
    e.first = first;
    e.single = single;
    pushEvent(state, sc, e);
  };
  if (proto.plain && (skipped || !proto.needs)) {
    if (skipped) state.pendingSkipped += std::uint32_t(end - k + 1);
    pendingCut = -1;  // consumed by the first sample, drawn or not; none needs the normal
    if (!perSampleDrawn) {
      addNothing(k, end);
      return end + 1;
    }
    // Some of them are drawn (screen door, thinning). If no segment is open, no segment end
    // since the last termination test may have raised the opacity (just before this run, as
    // endsSegment, or in an earlier piece whose samples were all undrawn), and the run ends
    // before VPImC's front depth, whichever are drawn can neither end a segment nor newly stop
    // the ray (opacity does not change within the run), so they need no event at all.
    if (!state.segmentOpen && !state.segmentEndUntested &&
        (state.occludingUntil == -kInf || r.depth(end) < state.occludingUntil))
      return end + 1;
    // One of them is enough: the reference tests termination at drawn samples only, so the
    // first one at or past the front depth is where it would stop the ray; without one, any
    // drawn one ends the open segment.
    std::array<int, 3> ijk{};
    const std::uint64_t bound = thinningBound(f, o, rule.level);
    auto drawnAt = [&](long j) {
      walker.voxelOf(j, ijk);
      return drawn(f, o, ijk, walker.voxelIndex(ijk), rule.level, bound);
    };
    const long atDepth = firstAtDepth(r, k, end, state.occludingUntil);
    for (long j = atDepth; j <= end; ++j)
      if (drawnAt(j)) {
        addNothing(j, j, true);
        return end + 1;
      }
    for (long j = atDepth - 1; j >= k; --j)
      if (drawnAt(j)) {
        addNothing(j, j, true);
        break;
      }
    return end + 1;
  }
  // Samples of a non-DVR segment in a block where they read only +0 voxels: what the kernel
  // would give them is known exactly (ZeroBlocks), so they only join their segment. Not under a
  // screen door or thinning, whose drawn samples alone belong to a segment, and not when the
  // first sample takes a countersink normal (MImP conical): a contour reads that normal, not
  // the zero gradient, and its intensity is not 0 (found by the differential fuzz target).
  const bool takesNormal =
      pendingCut >= 0 && mode == CompositingMode::MimpConical && f.levelOf[o] < pendingCut;
  if (!proto.plain && proto.needs && !perSampleDrawn && !takesNormal && f.zeroBlocks[o] &&
      f.zeroBlocks[o]->marked(piece.blockLevel, piece.cellCoordinate)) {
    pendingCut = -1;  // consumed by the first sample, which takes no normal
    state.segmentOpen = true;
    state.segmentOwner = o;
    const int count = int(end - k + 1);
    Event* previous = sc.events.empty() ? nullptr : &sc.events.back();
    if (previous && previous->zero && continuesEvent(*previous, k, proto)) {
      previous->count += count;
    } else {
      Event e = proto;
      e.k = k;
      e.count = count;
      e.zero = true;
      pushEvent(state, sc, e);
    }
    return end + 1;
  }
  int slotIndex = -1;
  if (proto.needs) {
    for (int si = 0; si < sc.slotCount; ++si)
      if (sc.slots[si].object == o) slotIndex = si;
    if (slotIndex < 0) {
      if (sc.slotCount == kSlots) return k;  // the chunk is full of objects: classify it first
      slotIndex = sc.slotCount++;
      Slot& fresh = sc.slots[slotIndex];
      fresh.object = o;
      fresh.needs = 0;
      fresh.count = 0;
    }
    sc.slots[slotIndex].needs |= proto.needs;
  }
  Slot* slot = slotIndex >= 0 ? &sc.slots[slotIndex] : nullptr;
  long j = k;
  // Samples from .. to, all drawn: their positions go into consecutive lanes at once, as one
  // event (or the continuation of the last one).
  auto pushRun = [&](long from, long to) {
    const int first = int(slot->count);
    const int count = int(to - from + 1);
    if (count >= kVectorPositions) {
      // The slot's lanes run kMaxLanes past a chunk's work, which the whole vectors fill.
      samplePositions(&r.origin[0], &r.direction[0], r.dt, from, count, &slot->pos[0][first],
                      &slot->pos[1][first], &slot->pos[2][first]);
    } else {
      for (long q = from; q <= to; ++q) {
        const glm::dvec3 p = r.position(q);
        for (int a = 0; a < 3; ++a) slot->pos[a][first + (q - from)] = float(p[a]);
      }
    }
    for (int i = first; i < first + count; ++i) {
      slot->level[i] = kernelLevel;
      slot->hasNormal[i] = 0;
    }
    slot->count += std::size_t(count);
    work += std::size_t(count);
    state.segmentOpen = !proto.plain;
    state.segmentOwner = o;
    Event* previous = sc.events.empty() ? nullptr : &sc.events.back();
    if (previous && previous->kind == Event::kSamples && previous->slot == slotIndex &&
        previous->lane + previous->count == first && continuesEvent(*previous, from, proto)) {
      previous->count += count;
    } else {
      Event e = proto;
      e.k = from;
      e.slot = slotIndex;
      e.lane = first;
      e.count = count;
      pushEvent(state, sc, e);
    }
  };
  const bool bulk = slot && !perSampleDrawn && pendingCut < 0 && j <= end && work < budget;
  // Inside a contributing macrocell, a sample whose trilinear cell interpolates only values
  // where the transfer function is zero has opacity exactly 0 (StepCache::sampleBits): like a
  // skipped cell's, it adds nothing and is not classified (addNothing keeps its place for the
  // termination test). The others go to the kernel, a run of consecutive ones at a time. In a
  // block whose cells are all live the test would find one run: the piece goes as a whole.
  if (bulk && proto.plain && f.sampleBits && f.sampleSkippable[o] &&
      !f.sampleBits->blockAllLive(piece.blockLevel, piece.cellCoordinate)) {
    while (j <= end && work < budget) {
      if (j < state.liveFrom || j - state.liveFrom >= state.liveCount) {
        // The piece's points, and a few past it for the pieces that follow in the next block
        // (a refresh costs per point, and most pieces are short). Points past the piece (or
        // the ray) have positions too: the kernel would clamp them.
        const long wanted = std::max<long>(end - j + 1, kLiveWindowMin);
        state.liveCount = int(std::min<long>(64, (wanted + 7) / 8 * 8));
        state.live = liveSamples(liveQuery(f, r), j, state.liveCount);
        state.liveFrom = j;
      }
      const int offset = int(j - state.liveFrom);
      const int count = int(std::min<long>(end - j + 1, state.liveCount - offset));
      std::uint64_t live = state.live >> offset;
      if (count < 64) live &= (std::uint64_t(1) << count) - 1;
      long next = j;  // the first sample of the run not yet accounted for
      while (live != 0) {
        // The next run of consecutive live samples: from bit `first`, `length` of them.
        const int first = __builtin_ctzll(live);
        const std::uint64_t fromFirst = live >> first;
        const int length = ~fromFirst == 0 ? 64 - first : __builtin_ctzll(~fromFirst);
        const long from = j + first;
        const long to = std::min(from + length - 1, from + long(budget - work) - 1);
        if (from > next) {
          state.pendingSkipped += std::uint32_t(from - next);
          addNothing(next, from - 1);
        }
        pushRun(from, to);
        next = to + 1;
        if (work >= budget) return next;
        live = first + length >= 64 ? 0 : live & (~std::uint64_t(0) << (first + length));
      }
      const long runEnd = j + count - 1;
      if (runEnd >= next) {
        state.pendingSkipped += std::uint32_t(runEnd - next + 1);
        addNothing(next, runEnd);
      }
      j = runEnd + 1;
    }
    return j;
  }
  if (bulk) {
    const long last = std::min(end, j + long(budget - work) - 1);
    pushRun(j, last);
    return last + 1;
  }
  // Sample q is drawn: its event (or the continuation of the last one) and its lane.
  auto emitSample = [&](long q, bool hasNormal, const glm::vec3& normal) {
    state.segmentOpen = !proto.plain;
    state.segmentOwner = o;
    Event* previous = sc.events.empty() ? nullptr : &sc.events.back();
    if (!slot) {
      Event e = proto;
      e.k = q;
      pushEvent(state, sc, e);
      return;
    }
    const int lane = slot->push(r.position(q), kernelLevel);
    if (hasNormal) {
      for (int a = 0; a < 3; ++a) slot->normal[a][lane] = normal[a];
      slot->hasNormal[lane] = 1;
    }
    ++work;
    if (previous && previous->kind == Event::kSamples && previous->slot == slotIndex &&
        previous->lane + previous->count == lane && continuesEvent(*previous, q, proto)) {
      ++previous->count;
      return;
    }
    Event e = proto;
    e.k = q;
    e.slot = slotIndex;
    e.lane = lane;
    pushEvent(state, sc, e);
  };
  // The first sample looked at consumes a pending cut, drawn or not; only a drawn one takes
  // its countersink normal.
  glm::vec3 normal(0.0f);
  bool hasNormal = false;
  const long firstK = j;
  if (pendingCut >= 0 && j <= end && work < budget) {
    if (mode == CompositingMode::MimpConical && f.levelOf[o] < pendingCut) {
      normal = glm::vec3(countersinkNormal(*f.scene, f.frame, *f.maps, pendingCut, x, y));
      hasNormal = true;
    }
    pendingCut = -1;
  }
  if (!perSampleDrawn) {
    for (; j <= end && work < budget; ++j) emitSample(j, hasNormal && j == firstK, normal);
    return j;
  }
  // Screen door, thinning: which samples are drawn, a run of them at a time (drawnSamples is
  // `drawn` for every sample; every sample of a piece has its nearest voxel in the piece's cell,
  // so inside the grid).
  const DrawnQuery query = drawnQuery(f, o, r, walker.dims(), rule.level);
  std::int64_t drawnK[kDrawnRunCapacity + 16];
  while (j <= end && work < budget) {
    const int count = int(std::min<long>(end - j + 1, kDrawnRunCapacity));
    const int n = query.thresholds || query.positions ? drawnSamples(query, j, count, drawnK) : 0;
    j += count;
    for (int i = 0; i < n; ++i) {
      const long q = long(drawnK[i]);
      emitSample(q, hasNormal && q == firstK, normal);
      if (work >= budget) return q + 1;
    }
  }
  return j;
}

// From a piece of a bottom-level object inside the cut zone (the ray's lattice indices before
// `zoneEnd`, where every bottom-level sample is cut), the walk goes on over the upper grid, where
// the bottom level owns nothing, until the next sample of a level above it or the zone's end, and
// then on the frame's grid from there. Returns where it goes on. Every sample it passes is cut or
// has no owner: in the full walk they give cut events only, which end the pending segment and
// leave the cut level for the next sample's countersink normal, what the caller's one cut event
// does (docs/fast.md, "Cut zones").
long walkPastCutZoneGap(const Frame& f, LatticeWalker& walker, long zoneEnd) {
  walker.switchContext(f.upperWalk);
  long resume = zoneEnd;
  Piece p;
  while (walker.next(p) && p.k0 < zoneEnd)
    if (f.levelOf[p.owner] != 0) {
      resume = p.k0;
      break;
    }
  walker.switchContext(f.walk);
  walker.restartAt(resume);
  return resume;
}

void setRayLights(const Frame& f, const Ray& ray, RayLights& out) {
  const glm::dvec3 v = -ray.direction;
  const auto& lights = f.scene->lights;
  out.count = int(lights.size());
  for (int l = 0; l < out.count; ++l) {
    const glm::dvec3 dir = lights[l].headlight ? v : -glm::normalize(lights[l].direction);
    const glm::dvec3 half = glm::normalize(dir + v);
    for (int c = 0; c < 3; ++c) {
      out.direction[l][c] = float(dir[c]);
      out.halfway[l][c] = float(half[c]);
      out.colour[l][c] = lights[l].colour[c];
    }
  }
}

// The kernel work of the next chunk. Samples classified past early termination are wasted, and
// so are lanes padded up to a vector: where the last chunk's `work` samples took the
// transmittance from `before` to `after`, assume the same loss per sample and ask for what
// should reach the threshold (a quarter more, in whole vectors), but never more than double
// (opacity tends to rise faster as a ray goes in); where nothing was lost yet, double. Only how
// much is classified ahead depends on this, never what is composited.
std::size_t nextChunk(std::size_t chunk, std::size_t work, double before, double after,
                      double threshold) {
  const double stopAt = 1.0 - threshold;
  if (work == 0 || !(after < before) || !(after > stopAt) || !(before > 0.0))
    return std::min<std::size_t>(chunk * 2, kMaxChunk);
  const double perSample = std::log(after / before) / double(work);  // < 0
  const double wanted = std::log(stopAt / after) / perSample * 1.25;
  const std::size_t doubled = std::min<std::size_t>(chunk * 2, kMaxChunk);
  if (!(wanted < double(doubled))) return doubled;
  const std::size_t lanes = std::size_t(wanted) + kMaxLanes;
  return std::max<std::size_t>(lanes / kMaxLanes * kMaxLanes, kMaxLanes);
}

}  // namespace

PixelResult renderPixel(const Frame& f, int x, int y, const TileCrossings& crossings, Scratch& sc) {
  PixelResult none;
  const Ray ray = f.rays(x, y);
  LatticeWalker walker(f.walk, ray, false, crossings.at(x, y));
  if (walker.empty()) return none;
  // Outside the live region every sample adds nothing: a ray that cannot meet it is left out,
  // and the others are walked over its lattice range only (the skipped count takes the rest).
  long clipEnd = walker.ray().last;
  if (f.live.active) {
    const LatticeRay& r = walker.ray();
    long k0 = 0, k1 = -1;
    if (!f.live.any || !(f.live.mask.empty() || f.live.mask[std::size_t(y) * f.frame.width + x]) ||
        !latticeRangeInBox(r, f.live.lo, f.live.hi, k0, k1)) {
      none.skipped = std::uint64_t(r.last - r.first + 1);
      return none;
    }
    none.skipped = std::uint64_t(k0 - r.first);
    walker.skipTo(k0);
    clipEnd = k1;
  }
  if (!sc.allocated) {
    for (Slot& slot : sc.slots) slot.allocate(kMaxChunk + kMaxLanes);
    sc.allocated = true;
  }
  setRayLights(f, ray, sc.lights);
  const LatticeRay& lr = walker.ray();
  Compositor comp(f, ray);
  comp.result.skipped = none.skipped;
  WalkState state;
  double& occludingUntil = state.occludingUntil;
  if (f.frame.mode == CompositingMode::Vpimc && f.maps && f.maps->topLevel > 0)
    occludingUntil = f.maps->front[f.maps->topLevel].at(x, y);
  // The cut zone: the lattice indices before the first at the deepest cut above the bottom
  // level, where every sample of the bottom level is cut.
  long cutZoneEnd = lr.first;
  if (f.cutZoneWalk) {
    const double cut = ruleThreshold(f, x, y, f.bottomObjects.front());
    if (cut > -kInf) cutZoneEnd = firstAtDepth(lr, lr.first, lr.last, cut);
  }
  std::size_t chunk = 16;
  Piece piece;
  long k = 0;
  bool havePiece = false, ended = false, clippedHere = false;
  std::uint64_t pastLiveRegion = 0;  // skipped as well, once the ray gets there
  // The ray's samples after lattice index `at`: every index up to the slab's last, which has no
  // nearest voxel when it lies on the grid box's far face (the reference has no sample there).
  auto terminateAt = [&](long at) {
    comp.result.terminated = true;
    std::array<int, 3> ijk{};
    const long unreached = lr.last - at - (walker.voxelOf(lr.last, ijk) ? 0 : 1);
    comp.result.afterTermination = std::uint64_t(std::max(0L, unreached));
  };
  while (!ended) {
    // Phase A: events up to a chunk of kernel work (nothing here depends on compositing).
    sc.events.clear();
    sc.slotCount = 0;
    std::size_t work = 0;
    while (work < chunk) {
      if (!havePiece || k > piece.k1) {
        if (!walker.next(piece)) {
          ended = true;
          break;
        }
        if (piece.k0 > clipEnd) {  // past the live region: the rest adds nothing
          pastLiveRegion = std::uint64_t(lr.last - piece.k0 + 1);
          ended = clippedHere = havePiece = true;
          k = piece.k0;
          break;
        }
        if (piece.k0 < cutZoneEnd && f.levelOf[piece.owner] == 0) {
          const long resume = walkPastCutZoneGap(f, walker, cutZoneEnd);
          Event cut;
          cut.kind = Event::kEndSegment;
          pushEvent(state, sc, cut);
          state.segmentOpen = false;
          // The level that cuts the stretch's last sample (only the slab clip's margin at the
          // ray's far end lies outside the grid; piece.k0 is inside).
          long last = resume - 1;
          std::array<int, 3> ijk{};
          while (last > piece.k0 && !walker.voxelOf(last, ijk)) --last;
          state.pendingCut = sampleRule(f, x, y, piece.owner, lr.depth(last)).cutBy;
          havePiece = false;
          continue;
        }
        havePiece = true;
        k = piece.k0;
      }
      const long from = k;
      k = emitEvents(f, x, y, walker, piece, k, chunk, state, sc, work);
      if (k == from) break;  // every slot taken: classify this chunk, then go on from k
    }
    // Phase B: classification by the SIMD kernel, per object.
    runKernels(f, sc);
    const double transmittanceBefore = 1.0 - comp.result.colour.a;
    // Phase C: compositing in ray order, early termination after the sample that reaches it.
    for (const Event& e : sc.events) {
      comp.result.skipped += e.skipped;
      if (e.kind == Event::kEndSegment) {
        if (!(e.occluding && comp.occluderOpaque())) comp.flush();
        continue;
      }
      const Slot* slot = e.slot >= 0 ? &sc.slots[e.slot] : nullptr;
      const int count = e.kind == Event::kSamples ? e.count : 1;
      if (e.kind == Event::kSamples && e.plain && slot && count > 1) {
        const long stop = comp.addPlainRun(e, *slot, lr, occludingUntil);
        if (stop >= 0) {
          terminateAt(stop);
          return comp.result;
        }
        continue;
      }
      for (int i = 0; i < count; ++i) {
        if (e.occluding && comp.occluderOpaque()) break;  // the occluding part has terminated
        comp.add(e, slot, e.lane + i);
        if (comp.opaque() && lr.depth(e.k + i) >= occludingUntil) {
          // A run that adds nothing stops where the reference's per-sample test would: its
          // first tested sample at or past the front depth (the opacity does not change in it).
          terminateAt(e.kind != Event::kEmpty || e.single
                          ? e.k + i
                          : firstAtDepth(lr, e.first, e.k, occludingUntil));
          comp.flush();
          return comp.result;
        }
      }
    }
    // Past the live region every sample adds nothing, but the first of them still ends an open
    // segment and every one is tested for termination: where that could stop the ray (VPImC's
    // rays opaque before the front depth, or a pending segment), the walk goes on unclipped, so
    // that the ray stops, and counts, as the reference's does.
    if (clippedHere && (comp.opaque() || comp.segmentPending()) &&
        lr.depth(lr.last) >= occludingUntil) {
      ended = clippedHere = false;
      clipEnd = lr.last;
      pastLiveRegion = 0;
      continue;
    }
    state.occluderDone = comp.occluderOpaque();
    chunk = nextChunk(chunk, work, transmittanceBefore, 1.0 - comp.result.colour.a,
                      f.scene->render.earlyTermination);
  }
  comp.result.skipped += state.pendingSkipped + pastLiveRegion;
  comp.flush();
  return comp.result;
}

}  // namespace idvr::fast
