// What the two Embree users (proxy_tracer.cpp, region_hulls.cpp) share: the float mode Embree
// wants around its calls, and a triangle geometry made from a mesh.
#pragma once

#include <pmmintrin.h>
#include <xmmintrin.h>

#include <embree3/rtcore.h>

#include "idvr/mesh.hpp"

namespace idvr::fast {

// Flush-to-zero and denormals-are-zero around Embree's calls (its recommendation), restoring the
// caller's mode after, so the renderer's own arithmetic is unaffected.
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

// A triangle geometry holding the mesh's vertices (as float) and triangles, not yet committed.
inline RTCGeometry newTriangleGeometry(RTCDevice device, const TriangleMesh& mesh) {
  RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                               RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                               mesh.vertices.size()));
  auto* indices = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                              3 * sizeof(unsigned), mesh.triangles.size()));
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    for (int a = 0; a < 3; ++a) vertices[3 * v + a] = float(mesh.vertices[v][a]);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int a = 0; a < 3; ++a) indices[3 * t + a] = mesh.triangles[t][a];
  return geometry;
}

}  // namespace idvr::fast
