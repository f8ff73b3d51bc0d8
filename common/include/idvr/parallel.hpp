// tbb::parallel_for over [begin, end) with its happens-before edges also spelled out in
// std::atomic operations: the caller's writes before the loop are visible to every body, every
// body's writes to the caller after it. TBB guarantees both already, but Debian's libtbb is not
// built with ThreadSanitizer, which therefore cannot see them and would report every such write
// as a race; with these atomics (two per body call) TSan checks everything else.
#pragma once

#include <atomic>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace idvr {

template <typename Body>
void parallelFor(int begin, int end, const Body& body) {
  std::atomic<int> published{0}, finished{0};
  published.store(1, std::memory_order_release);
  tbb::parallel_for(begin, end, [&](int i) {
    (void)published.load(std::memory_order_acquire);
    body(i);
    finished.fetch_add(1, std::memory_order_release);
  });
  (void)finished.load(std::memory_order_acquire);
}

// The same over blocked ranges.
template <typename Body>
void parallelForRange(const tbb::blocked_range<int>& range, const Body& body) {
  std::atomic<int> published{0}, finished{0};
  published.store(1, std::memory_order_release);
  tbb::parallel_for(range, [&](const tbb::blocked_range<int>& part) {
    (void)published.load(std::memory_order_acquire);
    body(part);
    finished.fetch_add(1, std::memory_order_release);
  });
  (void)finished.load(std::memory_order_acquire);
}

}  // namespace idvr
