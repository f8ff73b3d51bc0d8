#include "idvr/large_buffer.hpp"

#include <sys/mman.h>

namespace idvr::large_buffer_detail {

void* allocateHuge(std::size_t bytes) {
  const std::size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  if (rounded < bytes) return nullptr;
  void* p = std::aligned_alloc(kHugePage, rounded);
  // Advice only: where the kernel refuses it the block is still good memory. Only the huge pages
  // the table fills: its partial last one stays in 4 KiB pages, of which only those it touches
  // become resident (a whole huge page there would add up to 2 MiB to the process's RSS).
  const std::size_t whole = bytes / kHugePage * kHugePage;
  if (p && whole > 0) (void)madvise(p, whole, MADV_HUGEPAGE);
  return p;
}

void releaseHuge(void* p) { std::free(p); }

}  // namespace idvr::large_buffer_detail
