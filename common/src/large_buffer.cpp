#include "idvr/large_buffer.hpp"

#include <sys/mman.h>

namespace idvr::large_buffer_detail {

void* allocateHuge(std::size_t bytes) {
  const std::size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  if (rounded < bytes) return nullptr;
  void* p = std::aligned_alloc(kHugePage, rounded);
  // Advice only: where the kernel refuses it the block is still good memory.
  if (p) (void)madvise(p, rounded, MADV_HUGEPAGE);
  return p;
}

void releaseHuge(void* p) { std::free(p); }

}  // namespace idvr::large_buffer_detail
