// Storage for the large tables of a scene and its renderers (volumes, voxel masks, owner
// volumes, thinning orders): vectors whose allocations of kHugePageMinBytes or more are 2 MiB
// aligned and advised for transparent huge pages.
//
// Why: on these VMs a 4 KiB page costs about 9 µs when first touched (measured: 268 MiB took
// 616 ms to touch page by page, 21 ms on huge pages once the memory was the guest's), so a
// 16 MiB mask costs 37 ms in page faults before its first byte is useful. A single `idvr render`
// touches each such table once, so that time was a large part of its set-up (docs/fast.md,
// "Page faults"). Where the kernel gives no huge pages (THP "never", or no 2 MiB page free)
// the advice is ignored and the allocation is an ordinary one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <utility>
#include <vector>

namespace idvr {

namespace large_buffer_detail {
// A 2 MiB-aligned block of a whole number of 2 MiB pages, advised for huge pages; null when the
// allocation fails.
void* allocateHuge(std::size_t bytes);
void releaseHuge(void* p);
inline constexpr std::size_t kHugePage = std::size_t(2) << 20;
}  // namespace large_buffer_detail

// Smaller allocations gain little (at most one huge page) and come from operator new.
inline constexpr std::size_t kHugePageMinBytes = std::size_t(4) << 20;

template <typename T>
struct LargeAllocator {
  using value_type = T;
  LargeAllocator() = default;
  template <typename U>
  LargeAllocator(const LargeAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    if (n > std::size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kHugePageMinBytes) return static_cast<T*>(::operator new(bytes));
    void* p = large_buffer_detail::allocateHuge(bytes);
    if (!p) throw std::bad_alloc();
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) noexcept {
    if (n * sizeof(T) < kHugePageMinBytes)
      ::operator delete(p);
    else
      large_buffer_detail::releaseHuge(p);
  }
  template <typename U>
  bool operator==(const LargeAllocator<U>&) const noexcept {
    return true;
  }
};

// The same, but resize leaves new elements uninitialised (default-initialised), so that a table
// every entry of which its owner writes is first written, and its pages first touched, by the
// owner's parallel loop instead of by a serial zero fill.
template <typename T>
struct UninitialisedLargeAllocator : LargeAllocator<T> {
  template <typename U>
  struct rebind {
    using other = UninitialisedLargeAllocator<U>;
  };
  UninitialisedLargeAllocator() = default;
  template <typename U>
  UninitialisedLargeAllocator(const UninitialisedLargeAllocator<U>&) noexcept {}
  template <typename U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

template <typename T>
using LargeVector = std::vector<T, LargeAllocator<T>>;

// One flag per voxel of a grid (regionVoxels, ownership masks).
using VoxelFlags = LargeVector<std::uint8_t>;

}  // namespace idvr
