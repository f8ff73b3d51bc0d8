// The fast backend's Embree proxy tracer (fast/proxy_tracer.hpp): 16-wide packets of neighbouring
// rays (as the renderer traces a 4x4 block of pixels) give the crossings that single rays give,
// and both agree with the double-precision brute force (common/mesh.hpp, intersectAll) up to
// float rounding. Seeded random proxies (spheres, boxes, cylinders, several at once) and rays.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "fast/proxy_tracer.hpp"
#include "idvr/camera.hpp"
#include "idvr/mesh.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

using Crossings = std::vector<std::vector<double>>;

double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

glm::dvec3 randomPoint(std::mt19937& rng, double extent) {
  return {uniform(rng, -extent, extent), uniform(rng, -extent, extent),
          uniform(rng, -extent, extent)};
}

TriangleMesh randomProxy(std::mt19937& rng) {
  const glm::dvec3 c = randomPoint(rng, 10.0);
  switch (std::uniform_int_distribution<int>(0, 2)(rng)) {
    case 0: return tessellateSphere(c, uniform(rng, 2.0, 8.0), 0.05);
    case 1: {
      const glm::dvec3 half(uniform(rng, 1.0, 6.0), uniform(rng, 1.0, 6.0), uniform(rng, 1.0, 6.0));
      return tessellateBox(c - half, c + half);
    }
    default: return tessellateCylinder(c, c + randomPoint(rng, 8.0), uniform(rng, 1.0, 5.0), 0.05);
  }
}

// Whether two crossing lists agree up to float rounding of t.
bool agree(const Crossings& a, const Crossings& b, double relative) {
  if (a.size() != b.size()) return false;
  for (std::size_t p = 0; p < a.size(); ++p) {
    if (a[p].size() != b[p].size()) return false;
    for (std::size_t i = 0; i < a[p].size(); ++i)
      if (std::abs(a[p][i] - b[p][i]) > relative * std::max(1.0, std::abs(a[p][i]))) return false;
  }
  return true;
}

TEST(ProxyTracer, PacketsGiveTheSingleRayCrossings) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  int rays = 0, withCrossings = 0, packetMismatch = 0, bruteMismatch = 0;
  for (int sceneIndex = 0; sceneIndex < 20; ++sceneIndex) {
    std::vector<TriangleMesh> meshes;
    const int count = std::uniform_int_distribution<int>(1, 3)(rng);
    for (int m = 0; m < count; ++m) meshes.push_back(randomProxy(rng));
    std::vector<const TriangleMesh*> pointers;
    for (const TriangleMesh& m : meshes) pointers.push_back(&m);
    fast::ProxyTracer tracer;
    tracer.prepare(pointers, {double(sceneIndex)});
    for (int packet = 0; packet < 40; ++packet) {
      // A pinhole and a 4x4 block of neighbouring directions (some packets partly filled).
      const glm::dvec3 eye = randomPoint(rng, 40.0);
      const glm::dvec3 look = glm::normalize(randomPoint(rng, 8.0) - eye);
      const glm::dvec3 side = glm::normalize(glm::cross(look, glm::dvec3(0.3, 0.9, 0.1)));
      const glm::dvec3 up = glm::cross(side, look);
      const int n = packet % 5 == 0 ? std::uniform_int_distribution<int>(1, 15)(rng) : 16;
      Ray block[fast::ProxyTracer::kPacket];
      for (int r = 0; r < n; ++r) {
        const double spread = 0.01;
        block[r].origin = eye;
        block[r].direction =
            glm::normalize(look + spread * ((r % 4) - 1.5) * side + spread * ((r / 4) - 1.5) * up);
      }
      Crossings packetOut[fast::ProxyTracer::kPacket];
      tracer.crossingsOfPacket(block, n, packetOut);
      for (int r = 0; r < n; ++r) {
        ++rays;
        Crossings single, brute;
        tracer.crossings(block[r], single);
        for (const TriangleMesh& m : meshes) brute.push_back(intersectAll(m, block[r]));
        bool any = false;
        for (const auto& c : brute) any = any || !c.empty();
        withCrossings += any ? 1 : 0;
        if (!agree(packetOut[r], single, 1e-5)) ++packetMismatch;
        if (!agree(packetOut[r], brute, 1e-4)) ++bruteMismatch;
      }
    }
  }
  std::printf(
      "seed=%u: %d rays (%d crossing a proxy), %d packet/single and %d packet/brute-force "
      "disagreements\n",
      seed, rays, withCrossings, packetMismatch, bruteMismatch);
  EXPECT_GT(withCrossings, rays / 4);
  // The same triangles and the same float arithmetic per ray: a disagreement could only come
  // from a ray through an edge or a vertex, which random rays meet with probability ~0.
  EXPECT_LE(packetMismatch, rays / 1000) << "seed " << seed;
  EXPECT_LE(bruteMismatch, rays / 1000) << "seed " << seed;
}

// Rays in the plane of a flat face, or within rounding of it: a cylinder's cap seen edge-on.
// Embree's float test can take such a ray as crossing the face at an arbitrary t (the face's
// determinant is rounding noise), which made the fast backend count one crossing too many and
// take every sample behind it as inside the proxy (the audit of December 17: a rod at 45 degrees,
// seen from above, cut away the head in conical MImP). The tracer now falls back to the
// double-precision test for those rays: every ray's crossings must agree in number with the
// brute force, and in t up to float rounding.
TEST(ProxyTracer, RaysInTheCapPlaneCountLikeTheBruteForce) {
  const TriangleMesh rod =
      tessellateCylinder({31.5, 31.5, 40.0}, {55.5, 55.5, 40.0}, 3.0, 3.0 / 1000.0);
  const TriangleMesh box = tessellateBox({10.0, 20.0, 30.0}, {20.5, 27.25, 35.0});
  fast::ProxyTracer tracer;
  tracer.prepare({&rod, &box}, {0.0});
  std::vector<Ray> rays;
  for (int i = -400; i <= 400; ++i) {
    const double s = i * 0.009;
    for (double off : {0.0, 1e-13, -1e-11, 1e-9, -1e-7, 1e-5}) {
      // Straight down and slanted within the cap plane x + y = 63 (through the rim and beside
      // the disc), and off it by `off`.
      rays.push_back({{31.5 + s + off, 31.5 - s, 200.0}, {0.0, 0.0, -1.0}});
      rays.push_back(
          {{31.5 + s + off, 31.5 - s, 200.0}, glm::normalize(glm::dvec3(0.01, -0.01, -1.0))});
    }
    // Down the box's face x = 20.5, in its plane and beyond float rounding of it on both sides.
    // (A ray that float rounding alone puts into the plane, 10^-7 inside, may miss the box:
    // its points lie within rounding of the surface, the limit docs/fast.md states.)
    for (double off : {0.0, 1e-5, -1e-5, 1e-3})
      rays.push_back({{20.5 + off, 23.6 + s * 0.5, 100.0}, {0.0, 0.0, -1.0}});
  }
  int countMismatch = 0, tMismatch = 0, withCrossings = 0;
  for (std::size_t first = 0; first < rays.size(); first += fast::ProxyTracer::kPacket) {
    const int n = int(std::min<std::size_t>(fast::ProxyTracer::kPacket, rays.size() - first));
    Crossings packetOut[fast::ProxyTracer::kPacket];
    tracer.crossingsOfPacket(&rays[first], n, packetOut);
    for (int r = 0; r < n; ++r) {
      const Ray& ray = rays[first + std::size_t(r)];
      Crossings single;
      tracer.crossings(ray, single);
      const Crossings brute = {intersectAll(rod, ray), intersectAll(box, ray)};
      withCrossings += brute[0].empty() && brute[1].empty() ? 0 : 1;
      for (const Crossings* traced : {&packetOut[r], &single})
        for (std::size_t p = 0; p < 2; ++p) {
          if ((*traced)[p].size() != brute[p].size()) {
            if (++countMismatch <= 5)
              ADD_FAILURE() << "proxy " << p << ": " << (*traced)[p].size() << " crossings, "
                            << brute[p].size() << " by the brute force; origin (" << ray.origin.x
                            << ", " << ray.origin.y << ", " << ray.origin.z << ") direction ("
                            << ray.direction.x << ", " << ray.direction.y << ", " << ray.direction.z
                            << ")";
            continue;
          }
          for (std::size_t i = 0; i < brute[p].size(); ++i)
            if (std::abs((*traced)[p][i] - brute[p][i]) > 1e-4 * std::max(1.0, brute[p][i])) {
              if (++tMismatch <= 5)
                ADD_FAILURE() << "proxy " << p << " crossing " << i << ": t " << (*traced)[p][i]
                              << ", " << brute[p][i] << " by the brute force; origin ("
                              << ray.origin.x << ", " << ray.origin.y << ", " << ray.origin.z
                              << ") direction (" << ray.direction.x << ", " << ray.direction.y
                              << ", " << ray.direction.z << ")";
            }
        }
    }
  }
  std::printf("%zu rays, %d crossing a proxy: %d count and %d t disagreements\n", rays.size(),
              withCrossings, countMismatch, tMismatch);
  EXPECT_GT(withCrossings, int(rays.size()) / 4);
  EXPECT_EQ(countMismatch, 0);
  EXPECT_EQ(tMismatch, 0);
}

// Two overlapping closed boxes in one proxy mesh, their entering faces 1e-6 apart: Embree's two
// entering hits are one crossing to the duplicate rule (same direction, within 1e-5 t), so the
// count is odd for a ray from outside the mesh's box, and settle must take the brute force's four.
TEST(ProxyTracer, AnOddCountFromOutsideTheBoxFallsBackToTheBruteForce) {
  TriangleMesh mesh = tessellateBox({0.0, 0.0, 0.0}, {10.0, 10.0, 10.0});
  mesh.append(tessellateBox({1e-6, 2.0, 2.0}, {5.0, 8.0, 8.0}));
  fast::ProxyTracer tracer;
  tracer.prepare({&mesh}, {0.0});
  const Ray ray{{-20.0, 5.3, 5.7}, {1.0, 0.0, 0.0}};
  ASSERT_EQ(intersectAll(mesh, ray).size(), 4u);
  std::vector<std::vector<double>> single, packet[fast::ProxyTracer::kPacket];
  tracer.crossings(ray, single);
  tracer.crossingsOfPacket(&ray, 1, packet);
  EXPECT_EQ(single[0].size(), 4u);
  EXPECT_EQ(packet[0][0].size(), 4u);
}

// From inside the mesh's box (between two disjoint boxes of one proxy), where no odd-count rule
// applies, a ray through a plate 1e-6 thick enters and leaves it within 1e-5 of t: two
// crossings, as an entering and a leaving hit are never one.
TEST(ProxyTracer, EnteringAndLeavingAtAlmostTheSameTAreTwoCrossings) {
  TriangleMesh mesh = tessellateBox({0.0, 0.0, 0.0}, {10.0, 10.0, 10.0});
  mesh.append(tessellateBox({12.0, 2.0, 2.0}, {12.0 + 1e-6, 8.0, 8.0}));
  fast::ProxyTracer tracer;
  tracer.prepare({&mesh}, {0.0});
  const Ray ray{{11.0, 5.3, 5.7}, {1.0, 0.0, 0.0}};
  ASSERT_EQ(intersectAll(mesh, ray).size(), 2u);
  std::vector<std::vector<double>> single;
  tracer.crossings(ray, single);
  EXPECT_EQ(single[0].size(), 2u);
}

}  // namespace
}  // namespace idvr
