#include "greatest_last_depth.hpp"

#include <algorithm>
#include <limits>

#include "idvr/parallel.hpp"

namespace idvr::fast {

GreatestLastDepthSearch::GreatestLastDepthSearch(const Frame& f, int tiles)
    : f_(f), pending_(std::size_t(tiles)), greatestFound_(f.levels.size()) {
  for (std::atomic<float>& g : greatestFound_) g.store(-std::numeric_limits<float>::infinity());
}

void GreatestLastDepthSearch::keep(int tile, int o, float here, long from, float bound,
                                   std::uint32_t pixel) {
  // The depth found is one of the object's on this ray, so no more than the level's greatest
  // last depth: a ray whose bound is no higher than it cannot raise that, whichever tile it is in.
  std::atomic<float>& greatest = greatestFound_[std::size_t(f_.levelOf[o])];
  float seen = greatest.load(std::memory_order_relaxed);
  while (here > seen && !greatest.compare_exchange_weak(seen, here)) {
  }
  if (bound <= std::max(here, seen)) return;
  auto& perObject = pending_[std::size_t(tile)];
  if (perObject.empty()) perObject.resize(f_.scene->objects.size());
  perObject[std::size_t(o)].push_back({from, bound, pixel});
}

// Per level above the lowest, starting from the greatest depth found, the pending rays are
// walked back from their far ends in the order of their bounds, highest first, a batch at a
// time, and only while a bound exceeds the greatest depth found so far: a ray whose bound does
// not cannot raise it. A walk back stops at the object's last piece, or once it is behind that
// depth. fp.last holds what the forward walks found, the depth of a piece of the object on that
// ray, so never more than the ray's last depth; the other rays keep it.
void GreatestLastDepthSearch::run(const WalkContext& backContext, Footprints& fp) const {
  const Frame& f = f_;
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
    for (const auto& tile : pending_)
      for (int o = 0; o < int(tile.size()); ++o) {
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

}  // namespace idvr::fast
