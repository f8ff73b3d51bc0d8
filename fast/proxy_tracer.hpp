// Proxy crossings with Embree 3: every proxy mesh of a frame (transformed to the frame's time)
// in one Embree scene; a ray collects all its crossings in one traversal through an intersect
// filter that records each hit and rejects it. The renderer traces 4x4 blocks of pixels as
// coherent 16-wide packets. Rebuilt only when a proxy's transform changes. A ray that runs within
// 10^-3 rad of a face's plane or meets a triangle within 10^-4 (barycentric) of its edges, or
// that leaves a proxy's box with an odd number of crossings, gets that proxy's crossings from the
// double-precision test instead (intersectAll, the reference's).
#pragma once

#include <array>
#include <mutex>
#include <vector>

#include <embree3/rtcore.h>

#include "idvr/camera.hpp"
#include "idvr/mesh.hpp"

namespace idvr::fast {

class ProxyTracer {
 public:
  ProxyTracer();
  ~ProxyTracer();
  ProxyTracer(const ProxyTracer&) = delete;
  ProxyTracer& operator=(const ProxyTracer&) = delete;

  // The meshes, one per proxy (in the caller's proxy order), already at the frame's time.
  // Keeps the built scene when `key` (the proxies' transforms) equals the last one.
  void prepare(const std::vector<const TriangleMesh*>& meshes, const std::vector<double>& key);

  // crossings[p]: the ray's crossings with proxy p, t >= 0, sorted. Thread-safe after prepare.
  void crossings(const Ray& ray, std::vector<std::vector<double>>& crossings) const;

  // The same for up to kPacket rays in one 16-wide packet query (rtcIntersect16): out[r] for
  // rays[r], r < count.
  static constexpr int kPacket = 16;
  void crossingsOfPacket(const Ray* rays, int count, std::vector<std::vector<double>>* out) const;

 private:
  // Replaces the crossings of every proxy whose Embree hits are not trusted (or whose count is
  // odd for a ray from outside its box) with the brute force's.
  void settle(const Ray& ray, const std::vector<bool>& trusted,
              std::vector<std::vector<double>>& out) const;

  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  std::vector<double> key_;
  bool built_ = false;
  std::size_t proxyCount_ = 0;
  std::vector<const TriangleMesh*> meshes_;
  std::vector<std::array<glm::dvec3, 2>> boxes_;  // each mesh's box, slightly widened
  std::mutex mutex_;
};

}  // namespace idvr::fast
