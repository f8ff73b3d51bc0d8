// Flush-to-zero and denormals-are-zero around Embree's calls (its recommendation), restoring the
// caller's mode after, so the renderer's own arithmetic is unaffected.
#pragma once

#include <pmmintrin.h>
#include <xmmintrin.h>

namespace idvr::fast {

class EmbreeFloatMode {
 public:
  EmbreeFloatMode() : saved_(_mm_getcsr()) {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
  }
  ~EmbreeFloatMode() { _mm_setcsr(saved_); }
  EmbreeFloatMode(const EmbreeFloatMode&) = delete;
  EmbreeFloatMode& operator=(const EmbreeFloatMode&) = delete;

 private:
  unsigned saved_;
};

}  // namespace idvr::fast
