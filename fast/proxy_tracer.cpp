#include "proxy_tracer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "embree_support.hpp"
#include "idvr/error.hpp"

namespace idvr::fast {

namespace {

struct Hit {
  unsigned geometry;
  unsigned primitive;
  float t;
  bool entering;   // the triangle faces the ray (outward normals: the ray enters there)
  bool uncertain;  // grazing, or near an edge: whether and where the ray crosses is not sure
};

// Hits that Embree's float test does not decide reliably; the crossings of a ray with such a hit
// are recomputed in double (intersectAll, the reference's test, exact and watertight).
// * |cos| between the ray and the triangle's plane below kGrazingCosine: a ray in the plane of
//   a face (a cylinder's cap seen edge-on) has a determinant of rounding noise there, and
//   Embree may report the face at an arbitrary t, or several times. 10^-3 rad leaves the float
//   t of an accepted hit at most ~10^3 ulp off, within the differential tests' tolerance.
// * A barycentric coordinate below kEdgeBarycentric: a ray through an edge or a vertex, which
//   float rounding may give to the other triangle there, or to none (an axis-aligned box seen
//   along its face, in an orthographic view, has a column of such rays).
// Either concerns a sliver of the rays that meet a proxy.
constexpr float kGrazingCosine = 1e-3f;
constexpr float kEdgeBarycentric = 1e-4f;

// The context Embree hands to the filter: the standard one first, then where hits go, per ray
// of the query. A ray's `id` is its index here: Embree may hand a packet's hits to the filter
// one ray at a time, so the filter's lane index alone would not say which ray it is.
struct CollectContext {
  RTCIntersectContext context;
  std::vector<Hit>* hits;       // per ray
  const float (*direction)[3];  // per ray
};

void collectHit(const RTCFilterFunctionNArguments* args) {
  auto* collect = reinterpret_cast<CollectContext*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) continue;
    const unsigned ray = RTCRayN_id(args->ray, args->N, i);
    const float* direction = collect->direction[ray];
    const float nx = RTCHitN_Ng_x(args->hit, args->N, i), ny = RTCHitN_Ng_y(args->hit, args->N, i),
                nz = RTCHitN_Ng_z(args->hit, args->N, i);
    const float facing = nx * direction[0] + ny * direction[1] + nz * direction[2];
    const float normal2 = nx * nx + ny * ny + nz * nz;
    const float direction2 =
        direction[0] * direction[0] + direction[1] * direction[1] + direction[2] * direction[2];
    const float u = RTCHitN_u(args->hit, args->N, i), v = RTCHitN_v(args->hit, args->N, i);
    const bool uncertain =
        facing * facing <= kGrazingCosine * kGrazingCosine * normal2 * direction2 ||
        std::min({u, v, 1.0f - u - v}) < kEdgeBarycentric;
    collect->hits[ray].push_back({RTCHitN_geomID(args->hit, args->N, i),
                                  RTCHitN_primID(args->hit, args->N, i),
                                  RTCRayN_tfar(args->ray, args->N, i), facing < 0.0f, uncertain});
    args->valid[i] = 0;  // reject: traversal goes on and reports every crossing
  }
}

// One crossing per triangle (a primitive may be tested from more than one BVH leaf), sorted
// per proxy. Returns, per proxy, whether its hits can be trusted (none is uncertain).
std::vector<bool> toCrossings(std::vector<Hit>& hits, std::vector<std::vector<double>>& out) {
  std::vector<bool> trusted(out.size(), true);
  std::sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) {
    return a.geometry != b.geometry ? a.geometry < b.geometry
           : a.t != b.t             ? a.t < b.t
                                    : a.primitive < b.primitive;
  });
  for (std::size_t i = 0; i < hits.size(); ++i) {
    const Hit& h = hits[i];
    if (h.uncertain) trusted[h.geometry] = false;
    // A ray through a shared edge or vertex is reported by every triangle there, at the same t
    // up to rounding. Hits there in the same direction are one crossing (as the reference's
    // watertight test counts it); an entering and a leaving hit (a graze) stay two.
    bool duplicate = false;
    for (std::size_t j = i; j-- > 0;) {
      const Hit& g = hits[j];
      if (g.geometry != h.geometry || h.t - g.t > 1e-5f * std::max(1.0f, std::fabs(h.t))) break;
      if (g.entering == h.entering) duplicate = true;
    }
    if (!duplicate) out[h.geometry].push_back(double(h.t));
  }
  return trusted;
}

}  // namespace

// The device is made on the first scene with proxies. Not "threads=N": Embree implements a
// thread count with a process-wide tbb::global_control, which would cap every TBB loop of the
// renderer (the tile loop included) at N threads while the device lives.
ProxyTracer::ProxyTracer() = default;

ProxyTracer::~ProxyTracer() {
  if (scene_) rtcReleaseScene(scene_);
  if (device_) rtcReleaseDevice(device_);
}

void ProxyTracer::prepare(const std::vector<const TriangleMesh*>& meshes,
                          const std::vector<double>& key) {
  std::lock_guard lock(mutex_);
  // The meshes themselves are kept for the rays whose Embree hits are not trusted; a kept
  // scene's meshes are equal to these (same key), wherever the caller now keeps them.
  meshes_ = meshes;
  boxes_.clear();
  for (const TriangleMesh* mesh : meshes) {
    const auto [lo, hi] = mesh->bounds();
    // Widened, so that an origin outside the box is outside the mesh beyond any rounding.
    const glm::dvec3 margin = 1e-6 * (glm::abs(lo) + glm::abs(hi) + 1.0);
    boxes_.push_back({lo - margin, hi + margin});
  }
  if (built_ && key == key_ && meshes.size() == proxyCount_) return;
  EmbreeFloatMode mode;
  if (!device_) {
    device_ = rtcNewDevice(nullptr);
    if (!device_) throw RenderError("Embree: could not create a device");
  }
  if (scene_) rtcReleaseScene(scene_);
  scene_ = rtcNewScene(device_);
  // Robust traversal: rays through edges and vertices are not lost between triangles.
  rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
  for (std::size_t p = 0; p < meshes.size(); ++p) {
    RTCGeometry geometry = newTriangleGeometry(device_, *meshes[p]);
    rtcSetGeometryIntersectFilterFunction(geometry, collectHit);
    rtcCommitGeometry(geometry);
    rtcAttachGeometryByID(scene_, geometry, unsigned(p));
    rtcReleaseGeometry(geometry);
  }
  rtcCommitScene(scene_);
  if (rtcGetDeviceError(device_) != RTC_ERROR_NONE)
    throw RenderError("Embree: building the proxy scene failed");
  key_ = key;
  proxyCount_ = meshes.size();
  built_ = true;
}

void ProxyTracer::crossings(const Ray& ray, std::vector<std::vector<double>>& out) const {
  out.assign(proxyCount_, {});
  if (proxyCount_ == 0) return;
  std::vector<Hit> hits;
  float direction[1][3] = {
      {float(ray.direction.x), float(ray.direction.y), float(ray.direction.z)}};
  {
    EmbreeFloatMode mode;
    CollectContext collect;
    rtcInitIntersectContext(&collect.context);
    collect.hits = &hits;
    collect.direction = direction;
    RTCRayHit rh{};
    rh.ray.org_x = float(ray.origin.x);
    rh.ray.org_y = float(ray.origin.y);
    rh.ray.org_z = float(ray.origin.z);
    rh.ray.dir_x = direction[0][0];
    rh.ray.dir_y = direction[0][1];
    rh.ray.dir_z = direction[0][2];
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.mask = 0xffffffffu;
    rh.ray.id = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &collect.context, &rh);
  }
  settle(ray, toCrossings(hits, out), out);
}

void ProxyTracer::crossingsOfPacket(const Ray* rays, int count,
                                    std::vector<std::vector<double>>* out) const {
  for (int r = 0; r < count; ++r) out[r].assign(proxyCount_, {});
  if (proxyCount_ == 0 || count <= 0) return;
  std::vector<Hit> hits[kPacket];
  float direction[kPacket][3] = {};
  {
    EmbreeFloatMode mode;
    CollectContext collect;
    rtcInitIntersectContext(&collect.context);
    // Rays of one packet are the neighbouring pixels of a block: coherent.
    collect.context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    collect.hits = hits;
    collect.direction = direction;
    alignas(64) RTCRayHit16 rh{};
    alignas(64) int valid[kPacket] = {};
    for (int r = 0; r < kPacket; ++r) {
      const Ray& ray = rays[std::min(r, count - 1)];
      for (int a = 0; a < 3; ++a) direction[r][a] = float(ray.direction[a]);
      valid[r] = r < count ? -1 : 0;
      rh.ray.org_x[r] = float(ray.origin.x);
      rh.ray.org_y[r] = float(ray.origin.y);
      rh.ray.org_z[r] = float(ray.origin.z);
      rh.ray.dir_x[r] = direction[r][0];
      rh.ray.dir_y[r] = direction[r][1];
      rh.ray.dir_z[r] = direction[r][2];
      rh.ray.tnear[r] = 0.0f;
      rh.ray.tfar[r] = std::numeric_limits<float>::infinity();
      rh.ray.mask[r] = 0xffffffffu;
      rh.ray.id[r] = unsigned(r);
      rh.hit.geomID[r] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, scene_, &collect.context, &rh);
  }
  for (int r = 0; r < count; ++r) settle(rays[r], toCrossings(hits[r], out[r]), out[r]);
}

void ProxyTracer::settle(const Ray& ray, const std::vector<bool>& trusted,
                         std::vector<std::vector<double>>& out) const {
  for (std::size_t p = 0; p < out.size(); ++p) {
    // A ray from outside a closed mesh's box leaves it again: an odd count lost or added a
    // crossing somewhere, whatever the hits' angles.
    const auto& box = boxes_[p];
    const glm::dvec3& o = ray.origin;
    const bool outside = o.x < box[0].x || o.y < box[0].y || o.z < box[0].z || o.x > box[1].x ||
                         o.y > box[1].y || o.z > box[1].z;
    if (trusted[p] && !(outside && out[p].size() % 2 == 1)) continue;
    out[p] = intersectAll(*meshes_[p], ray);
  }
}

}  // namespace idvr::fast
