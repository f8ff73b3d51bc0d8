// Box, sphere and cylinder tessellation: closed, outward, within the tolerance, not over-refined.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "idvr/error.hpp"
#include "idvr/mesh.hpp"
#include "mesh_checks.hpp"

namespace idvr {
namespace {

using test::closedAndOriented;
using test::signedVolume;

constexpr double kPi = std::numbers::pi;

TEST(Tessellation, BoxIsClosedOutwardAndExact) {
  const glm::dvec3 lo(-1.0, 2.0, 0.5), hi(3.0, 2.5, 4.0);
  const TriangleMesh box = tessellateBox(lo, hi);
  EXPECT_EQ(box.vertices.size(), 8u);
  EXPECT_EQ(box.triangles.size(), 12u);
  EXPECT_TRUE(closedAndOriented(box, true));
  EXPECT_NEAR(signedVolume(box), 4.0 * 0.5 * 3.5, 1e-12);
  const glm::dvec3 centre = 0.5 * (lo + hi);
  for (const glm::uvec3& t : box.triangles) {
    const glm::dvec3 a = box.vertices[t.x], b = box.vertices[t.y], c = box.vertices[t.z];
    const glm::dvec3 normal = glm::cross(b - a, c - a);
    EXPECT_GT(glm::dot(normal, (a + b + c) / 3.0 - centre), 0.0);
  }
}

// bounds() takes each axis's extremes over all vertices, wherever they are in the list.
TEST(TriangleMeshBounds, AreTheExtremeCoordinates) {
  TriangleMesh mesh;
  mesh.vertices = {{1.0, 5.0, -2.0}, {-3.0, 0.0, 4.0}, {2.0, -1.0, 0.0}};
  mesh.triangles = {{0, 1, 2}};
  const auto box = mesh.bounds();
  EXPECT_EQ(box[0], glm::dvec3(-3.0, -1.0, -2.0));
  EXPECT_EQ(box[1], glm::dvec3(2.0, 5.0, 4.0));
}

TEST(Tessellation, BoxRejectsEmptyOrInvertedCorners) {
  EXPECT_THROW(tessellateBox({0, 0, 0}, {1, 0, 1}), InputError);
  EXPECT_THROW(tessellateBox({0, 0, 0}, {1, -1, 1}), InputError);
  EXPECT_THROW(tessellateBox({0, 0, 0}, {1, NAN, 1}), InputError);
}

// Largest distance from the centre of the sphere's surface to the mesh, sampled densely on
// every triangle, and the smallest distance from the centre to the mesh.
struct SphereDeviation {
  double minDistance = 1e300;
  double maxVertexError = 0.0;
};

SphereDeviation measureSphere(const TriangleMesh& mesh, const glm::dvec3& centre, double radius) {
  SphereDeviation d;
  for (const glm::dvec3& v : mesh.vertices)
    d.maxVertexError = std::max(d.maxVertexError, std::fabs(glm::length(v - centre) - radius));
  constexpr int kSteps = 6;
  for (const glm::uvec3& t : mesh.triangles)
    for (int i = 0; i <= kSteps; ++i)
      for (int j = 0; i + j <= kSteps; ++j) {
        const double wb = double(i) / kSteps, wc = double(j) / kSteps;
        const glm::dvec3 p = (1.0 - wb - wc) * mesh.vertices[t.x] + wb * mesh.vertices[t.y] +
                             wc * mesh.vertices[t.z];
        d.minDistance = std::min(d.minDistance, glm::length(p - centre));
      }
  return d;
}

class SphereTessellation : public ::testing::TestWithParam<std::pair<double, double>> {};

TEST_P(SphereTessellation, ClosedOutwardOnTheSphereAndWithinTolerance) {
  const auto [radius, tolerance] = GetParam();
  const glm::dvec3 centre(1.5, -2.0, 7.25);
  const TriangleMesh mesh = tessellateSphere(centre, radius, tolerance);
  EXPECT_TRUE(closedAndOriented(mesh, true));
  // Euler characteristic of a sphere: V - E + F = 2 with E = 3F/2.
  EXPECT_EQ(int(mesh.vertices.size()) - int(mesh.triangles.size()) / 2, 2);
  const SphereDeviation d = measureSphere(mesh, centre, radius);
  EXPECT_LT(d.maxVertexError, 1e-12 * radius);
  EXPECT_GE(d.minDistance, radius - tolerance);
  // Not needlessly fine: the worst deviation uses a fair part of the tolerance.
  EXPECT_GT(radius - d.minDistance, 0.25 * tolerance);
  const double analytic = 4.0 / 3.0 * kPi * radius * radius * radius;
  const double inner = 4.0 / 3.0 * kPi * std::pow(radius - tolerance, 3.0);
  const double volume = signedVolume(mesh.transformed(glm::translate(glm::dmat4(1.0), -centre)));
  EXPECT_LE(volume, analytic);
  EXPECT_GE(volume, inner);
  for (const glm::uvec3& t : mesh.triangles) {
    const glm::dvec3 a = mesh.vertices[t.x], b = mesh.vertices[t.y], c = mesh.vertices[t.z];
    ASSERT_GT(glm::dot(glm::cross(b - a, c - a), (a + b + c) / 3.0 - centre), 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(RadiiAndTolerances, SphereTessellation,
                         ::testing::Values(std::pair{1.0, 0.5}, std::pair{1.0, 0.05},
                                           std::pair{10.0, 0.01}, std::pair{0.3, 1e-4},
                                           std::pair{50.0, 0.2}));

TEST(Tessellation, SphereRejectsBadParameters) {
  EXPECT_THROW(tessellateSphere({0, 0, 0}, 0.0, 0.1), InputError);
  EXPECT_THROW(tessellateSphere({0, 0, 0}, -1.0, 0.1), InputError);
  EXPECT_THROW(tessellateSphere({0, 0, 0}, 1.0, 0.0), InputError);
  EXPECT_THROW(tessellateSphere({0, 0, 0}, 1.0, NAN), InputError);
  // Would need far more triangles than a brute-force renderer can take. The message prints the
  // tolerance as given (it once read "0.000000") and a tolerance that is accepted.
  try {
    tessellateSphere({0, 0, 0}, 10.0, 1e-9);
    ADD_FAILURE() << "a tolerance of 1e-9 was accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("tolerance 1e-09 is too small for a sphere of radius 10"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("(0.0001, 1e-5 of the radius, is within it)"), std::string::npos) << what;
  }
  EXPECT_NO_THROW(tessellateSphere({0, 0, 0}, 10.0, 1e-4));
  EXPECT_THROW(tessellateSphere({0, 0, 0}, 1.0, 1e-12), InputError);
}

TEST(Tessellation, CylinderClosedOutwardWithTheSmallestSideCount) {
  const glm::dvec3 base(1.0, 2.0, 3.0), top(4.0, -2.0, 15.0);
  const double radius = 2.5, tolerance = 0.01;
  const TriangleMesh mesh = tessellateCylinder(base, top, radius, tolerance);
  EXPECT_TRUE(closedAndOriented(mesh, true));
  ASSERT_EQ(mesh.vertices.size() % 2, 0u);
  const std::size_t n = (mesh.vertices.size() - 2) / 2;
  EXPECT_EQ(mesh.triangles.size(), 4 * n);
  EXPECT_LE(radius * (1.0 - std::cos(kPi / double(n))), tolerance);
  EXPECT_GT(radius * (1.0 - std::cos(kPi / double(n - 1))), tolerance);
  const double length = glm::length(top - base);
  const glm::dvec3 axis = (top - base) / length;
  // Ring vertices lie on the circle of one of the two caps.
  for (const glm::dvec3& v : mesh.vertices) {
    const double along = glm::dot(v - base, axis);
    const double across = glm::length(v - base - along * axis);
    const bool onCap = std::fabs(along) < 1e-12 || std::fabs(along - length) < 1e-9;
    EXPECT_TRUE(onCap);
    EXPECT_TRUE(std::fabs(across - radius) < 1e-12 || across < 1e-12);
  }
  // The volume of the inscribed n-gon prism, exactly.
  const double prism = 0.5 * double(n) * radius * radius * std::sin(2.0 * kPi / double(n)) * length;
  EXPECT_NEAR(signedVolume(mesh.transformed(glm::translate(glm::dmat4(1.0), -base))), prism,
              1e-9 * prism);
}

TEST(Tessellation, CylinderCoarseToleranceGivesATriangularPrism) {
  const TriangleMesh mesh = tessellateCylinder({0, 0, 0}, {0, 0, 1}, 1.0, 0.6);
  EXPECT_EQ(mesh.vertices.size(), 8u);
  EXPECT_TRUE(closedAndOriented(mesh, true));
  EXPECT_THROW(tessellateCylinder({0, 0, 0}, {0, 0, 0}, 1.0, 0.1), InputError);
  EXPECT_THROW(tessellateCylinder({0, 0, 0}, {0, 0, 1}, 0.0, 0.1), InputError);
  EXPECT_THROW(tessellateCylinder({0, 0, 0}, {0, 0, 1}, 1.0, -0.1), InputError);
  // Finite ends whose distance overflows: not "must differ".
  try {
    tessellateCylinder({0, 0, -1e300}, {0, 0, 1e300}, 1.0, 0.1);
    ADD_FAILURE() << "an axis of length 2e300 was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("too far apart"), std::string::npos) << e.what();
  }
}

TEST(TriangleMesh, MirroringTransformKeepsOutwardWinding) {
  const TriangleMesh box = tessellateBox({0, 0, 0}, {1, 2, 3});
  const glm::dmat4 mirror = glm::scale(glm::dmat4(1.0), glm::dvec3(-2.0, 1.0, 1.0));
  const TriangleMesh mirrored = box.transformed(mirror);
  EXPECT_NEAR(signedVolume(mirrored), 12.0, 1e-12);
  EXPECT_DOUBLE_EQ(mirrored.vertices[1].x, -2.0);
  const glm::dmat4 shift = glm::translate(glm::dmat4(1.0), glm::dvec3(5.0, 0.0, 0.0));
  const TriangleMesh moved = box.transformed(shift);
  EXPECT_EQ(moved.triangles, box.triangles);
  EXPECT_DOUBLE_EQ(moved.vertices[7].x, 6.0);
}

TEST(TriangleMesh, AppendOffsetsIndices) {
  TriangleMesh a = tessellateBox({0, 0, 0}, {1, 1, 1});
  const TriangleMesh b = tessellateBox({3, 0, 0}, {5, 1, 1});
  a.append(b);
  EXPECT_EQ(a.vertices.size(), 16u);
  EXPECT_EQ(a.triangles.size(), 24u);
  EXPECT_EQ(a.triangles[12], b.triangles[0] + glm::uvec3(8));
  EXPECT_TRUE(closedAndOriented(a, true));
  EXPECT_NEAR(signedVolume(a), 3.0, 1e-12);
}

}  // namespace
}  // namespace idvr
