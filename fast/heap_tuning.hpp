// The C library's choice between heap and fresh mappings for a frame's large buffers.
//
// Why: glibc's malloc serves a block above its mmap threshold (128 KiB at start) from a fresh
// mapping, which the kernel zeroes page by page on first touch (about 9 µs per 4 KiB page on
// these VMs): a 512² frame's image (4 MiB) and importance maps (1 MiB each) then cost 20-30 ms
// of page faults per frame, every frame. glibc raises the threshold by itself after it frees a
// mapped block, up to its maximum of 32 MiB (and the trim threshold to twice that), so whether a
// frame paid depended on what the process happened to free before (docs/fast.md, "Frame
// buffers and the C library").
#pragma once

namespace idvr::fast {

// Sets glibc's mmap threshold to 32 MiB and its trim threshold to 64 MiB, the state its own
// heuristic ends in, so that a frame's buffers come from the heap and the next frame reuses
// them. Once per process, from the first fast renderer; not where the environment sets either
// (MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_, GLIBC_TUNABLES), and not on other C libraries.
void keepFrameBuffersOnTheHeap();

}  // namespace idvr::fast
