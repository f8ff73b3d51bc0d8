// intersectAll and insideMesh: known crossings, rays exactly through edges and vertices, and
// inside tests against the analytic shapes.
#include <cmath>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "idvr/mesh.hpp"
#include "mesh_checks.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

TEST(IntersectAll, AxisRayThroughBoxHasTheSlabCrossings) {
  const TriangleMesh box = tessellateBox({0, 0, 0}, {2, 3, 4});
  const auto hits = intersectAll(box, Ray{{-1.0, 1.0, 1.0}, {1.0, 0.0, 0.0}});
  ASSERT_EQ(hits.size(), 2u);
  EXPECT_DOUBLE_EQ(hits[0], 1.0);
  EXPECT_DOUBLE_EQ(hits[1], 3.0);
  // From inside only the exit counts; behind the origin nothing.
  const auto inner = intersectAll(box, Ray{{1.0, 1.0, 1.0}, {0.0, 0.0, -1.0}});
  ASSERT_EQ(inner.size(), 1u);
  EXPECT_DOUBLE_EQ(inner[0], 1.0);
  EXPECT_TRUE(intersectAll(box, Ray{{3.0, 1.0, 1.0}, {1.0, 0.0, 0.0}}).empty());
  EXPECT_TRUE(intersectAll(box, Ray{{-1.0, 5.0, 1.0}, {1.0, 0.0, 0.0}}).empty());
}

TEST(IntersectAll, ObliqueRaysMatchTheSlabMethod) {
  const glm::dvec3 lo(-1.0, 0.5, 2.0), hi(2.0, 1.75, 3.5);
  const TriangleMesh box = tessellateBox(lo, hi);
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int hitsChecked = 0;
  for (int r = 0; r < 2000; ++r) {
    const glm::dvec3 origin(5.0 * unit(rng), 5.0 * unit(rng), 5.0 * unit(rng));
    const glm::dvec3 target(lo.x + (hi.x - lo.x) * (0.5 + 0.5 * unit(rng)),
                            lo.y + (hi.y - lo.y) * (0.5 + 0.5 * unit(rng)),
                            lo.z + (hi.z - lo.z) * (0.5 + 0.5 * unit(rng)));
    const glm::dvec3 d = glm::normalize(target - origin);
    double tNear = -1e300, tFar = 1e300;
    for (int a = 0; a < 3; ++a) {
      const double t0 = (lo[a] - origin[a]) / d[a], t1 = (hi[a] - origin[a]) / d[a];
      tNear = std::max(tNear, std::min(t0, t1));
      tFar = std::min(tFar, std::max(t0, t1));
    }
    std::vector<double> expected;
    if (tNear >= 0.0) expected.push_back(tNear);
    expected.push_back(tFar);
    const auto hits = intersectAll(box, Ray{origin, d});
    ASSERT_EQ(hits.size(), expected.size()) << "ray " << r;
    for (std::size_t i = 0; i < hits.size(); ++i) EXPECT_NEAR(hits[i], expected[i], 1e-12);
    hitsChecked += int(hits.size());
  }
  EXPECT_GT(hitsChecked, 3000);
}

TEST(RayTriangleTest, RayThroughASharedEdgeOrVertexHitsExactlyOneTriangle) {
  // A square split into four triangles around its centre, and into two along the diagonal.
  const glm::dvec3 p[5] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, 0}};
  const glm::uvec3 fan[4] = {{4, 0, 1}, {4, 1, 2}, {4, 2, 3}, {4, 3, 0}};
  const glm::uvec3 split[2] = {{0, 1, 2}, {0, 2, 3}};
  const glm::dvec3 targets[] = {{0.5, 0.5, 0},   {0.25, 0.25, 0}, {0.5, 0.0, 0},
                                {0.75, 0.75, 0}, {0.5, 0.25, 0},  {0.3, 0.3, 0}};
  for (const glm::dvec3& target : targets)
    for (const glm::dvec3 direction :
         {glm::dvec3(0, 0, -1), glm::dvec3(0, 0, 1), glm::normalize(glm::dvec3(1, 1, -1)),
          glm::normalize(glm::dvec3(-1, 2, 3))}) {
      const Ray ray{target - 2.0 * direction, direction};
      const RayTriangleTest test(ray);
      for (const auto& triangles :
           {std::vector<glm::uvec3>(fan, fan + 4), std::vector<glm::uvec3>(split, split + 2)}) {
        int hits = 0;
        for (const glm::uvec3& t : triangles) {
          const auto hit = test.intersect(p[t.x], p[t.y], p[t.z]);
          if (!hit) continue;
          ++hits;
          EXPECT_NEAR(*hit, 2.0, 1e-15);
        }
        // A point on the square's boundary (0.5, 0) is taken or not; inside exactly once.
        if (target.y > 0.0)
          EXPECT_EQ(hits, 1) << target.x << "," << target.y;
        else
          EXPECT_LE(hits, 1);
      }
    }
}

// Rays from the centre of a convex mesh through each of its vertices and edge midpoints leave
// it exactly once; rays from outside through the centre and such a point cross exactly twice.
void expectExactCountsThroughFeatures(const TriangleMesh& mesh, const glm::dvec3& centre,
                                      double size) {
  std::set<std::pair<unsigned, unsigned>> edges;
  for (const glm::uvec3& t : mesh.triangles)
    for (int e = 0; e < 3; ++e)
      edges.insert({std::min(t[e], t[(e + 1) % 3]), std::max(t[e], t[(e + 1) % 3])});
  std::vector<glm::dvec3> targets(mesh.vertices.begin(), mesh.vertices.end());
  for (const auto& [a, b] : edges) targets.push_back(0.5 * (mesh.vertices[a] + mesh.vertices[b]));
  int failures = 0;
  for (const glm::dvec3& target : targets) {
    const glm::dvec3 direction = glm::normalize(target - centre);
    const auto out = intersectAll(mesh, Ray{centre, direction});
    const glm::dvec3 far = centre + 3.0 * size * direction;
    const auto through = intersectAll(mesh, Ray{far, -direction});
    if (out.size() != 1 || through.size() != 2) ++failures;
    if (failures == 1 && (out.size() != 1 || through.size() != 2))
      ADD_FAILURE() << "through (" << target.x << ", " << target.y << ", " << target.z
                    << "): " << out.size() << " crossings from the centre, " << through.size()
                    << " from outside";
  }
  EXPECT_EQ(failures, 0) << "of " << targets.size() << " features";
}

TEST(IntersectAll, RaysThroughBoxVerticesAndEdgesCountOnce) {
  const TriangleMesh box = tessellateBox({-1, -1, -1}, {1, 1, 1});
  expectExactCountsThroughFeatures(box, {0, 0, 0}, 2.0);
  // The (1,1,1) diagonal projects the corner exactly onto the ray: an exact vertex hit.
  const auto diagonal = intersectAll(box, Ray{{-3, -3, -3}, glm::normalize(glm::dvec3(1, 1, 1))});
  ASSERT_EQ(diagonal.size(), 2u);
  EXPECT_NEAR(diagonal[0], 2.0 * std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(diagonal[1], 4.0 * std::sqrt(3.0), 1e-12);
  // Through a box edge's midpoint (-1,-1,0) and out through (1,1,0).
  const auto edge = intersectAll(box, Ray{{-3, -3, 0}, glm::normalize(glm::dvec3(1, 1, 0))});
  ASSERT_EQ(edge.size(), 2u);
  EXPECT_NEAR(edge[0], 2.0 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(edge[1], 4.0 * std::sqrt(2.0), 1e-12);
}

TEST(IntersectAll, RaysAlongFacesAndEdgesKeepEvenParity) {
  const TriangleMesh box = tessellateBox({-1, -1, -1}, {1, 1, 1});
  // Rays lying in a face plane or along an edge line: grazing, so 0 or 2 crossings, never 1.
  const Ray grazing[] = {
      {{-3, -1, 0}, {1, 0, 0}},  {{-3, 1, 0.3}, {1, 0, 0}},
      {{-3, -1, -1}, {1, 0, 0}}, {{0, 3, 1}, {0, -1, 0}},
      {{1, 1, 3}, {0, 0, -1}},   {{-3, -1, -3}, glm::normalize(glm::dvec3(1, 0, 1))}};
  for (const Ray& ray : grazing) {
    const auto hits = intersectAll(box, ray);
    EXPECT_EQ(hits.size() % 2, 0u) << ray.origin.x << "," << ray.origin.y << "," << ray.origin.z;
  }
}

TEST(IntersectAll, RaysThroughSphereVerticesAndEdgesCountOnce) {
  const glm::dvec3 centre(0.25, -1.5, 3.0);
  const TriangleMesh sphere = tessellateSphere(centre, 2.0, 0.05);
  expectExactCountsThroughFeatures(sphere, centre, 2.0);
}

TEST(IntersectAll, RaysThroughCylinderVerticesAndEdgesCountOnce) {
  const glm::dvec3 base(0, 0, -1), top(0, 0, 1);
  const TriangleMesh cylinder = tessellateCylinder(base, top, 1.0, 0.02);
  expectExactCountsThroughFeatures(cylinder, glm::dvec3(0.0, 0.0, 1e-3), 2.0);
}

TEST(InsideMesh, RandomPointsAgreeWithTheAnalyticSphere) {
  const glm::dvec3 centre(1.0, 2.0, -3.0);
  const double radius = 3.0, tolerance = 0.02;
  const TriangleMesh sphere = tessellateSphere(centre, radius, tolerance);
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int tested = 0, inside = 0;
  for (int i = 0; i < 3000; ++i) {
    const glm::dvec3 p = centre + 1.4 * radius * glm::dvec3(unit(rng), unit(rng), unit(rng));
    const double d = glm::length(p - centre);
    // The mesh lies between radius - tolerance and radius; points there can go either way.
    if (d > radius - tolerance - 1e-9 && d < radius + 1e-9) continue;
    ++tested;
    const bool expected = d < radius;
    inside += expected;
    ASSERT_EQ(insideMesh(sphere, p), expected) << "point " << i << " at distance " << d;
  }
  EXPECT_GT(tested, 2500);
  EXPECT_GT(inside, 300);
}

TEST(InsideMesh, BoxAndCylinderPoints) {
  const TriangleMesh box = tessellateBox({0, 0, 0}, {1, 2, 3});
  EXPECT_TRUE(insideMesh(box, {0.5, 1.0, 1.5}));
  EXPECT_TRUE(insideMesh(box, {0.999, 1.999, 2.999}));
  EXPECT_TRUE(insideMesh(box, {0.001, 0.001, 0.001}));
  EXPECT_FALSE(insideMesh(box, {1.001, 1.0, 1.5}));
  EXPECT_FALSE(insideMesh(box, {-0.5, -0.5, -0.5}));
  const TriangleMesh cylinder = tessellateCylinder({0, 0, 0}, {0, 0, 4}, 1.0, 0.01);
  EXPECT_TRUE(insideMesh(cylinder, {0.0, 0.0, 2.0}));
  EXPECT_TRUE(insideMesh(cylinder, {0.98, 0.0, 3.99}));
  EXPECT_FALSE(insideMesh(cylinder, {1.01, 0.0, 2.0}));
  EXPECT_FALSE(insideMesh(cylinder, {0.0, 0.0, 4.01}));
  EXPECT_FALSE(insideMesh(cylinder, {0.0, 0.0, -0.01}));
}

TEST(InsideMesh, NonConvexUnionOfTwoBoxes) {
  // Two disjoint boxes in one mesh: points between them are outside.
  TriangleMesh mesh = tessellateBox({0, 0, 0}, {1, 1, 1});
  mesh.append(tessellateBox({2, 0, 0}, {3, 1, 1}));
  EXPECT_TRUE(insideMesh(mesh, {0.5, 0.5, 0.5}));
  EXPECT_TRUE(insideMesh(mesh, {2.5, 0.5, 0.5}));
  EXPECT_FALSE(insideMesh(mesh, {1.5, 0.5, 0.5}));
  EXPECT_FALSE(insideMesh(mesh, {-0.5, 0.5, 0.5}));
}

}  // namespace
}  // namespace idvr
