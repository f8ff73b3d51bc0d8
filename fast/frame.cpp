#include "frame.hpp"

#include <algorithm>

#include "proxy_tracer.hpp"

namespace idvr::fast {

TileCrossings::TileCrossings(const Frame& f, int x0, int y0) : x0_(x0), y0_(y0) {
  const ProxyTracer* tracer = f.walk.tracer;
  if (!tracer || f.proxies.empty()) return;
  const int w = f.frame.width, h = f.frame.height;
  perPixel_.resize(std::size_t(kTile) * kTile);
  constexpr int kBlock = 4;
  static_assert(kBlock * kBlock == ProxyTracer::kPacket && kTile % kBlock == 0);
  Ray rays[ProxyTracer::kPacket];
  std::vector<std::vector<double>> out[ProxyTracer::kPacket];
  for (int by = y0; by < std::min(h, y0 + kTile); by += kBlock)
    for (int bx = x0; bx < std::min(w, x0 + kTile); bx += kBlock) {
      int count = 0, slots[ProxyTracer::kPacket];
      for (int y = by; y < std::min(h, by + kBlock); ++y)
        for (int x = bx; x < std::min(w, bx + kBlock); ++x) {
          rays[count] = f.rays(x, y);
          slots[count++] = (y - y0) * kTile + (x - x0);
        }
      tracer->crossingsOfPacket(rays, count, out);
      for (int r = 0; r < count; ++r) perPixel_[std::size_t(slots[r])] = std::move(out[r]);
    }
}

}  // namespace idvr::fast
