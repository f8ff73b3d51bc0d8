// Closed triangle meshes: region boundaries of label and value-range objects, and proxy
// geometry (box, sphere, cylinder tessellated here, or read from OBJ/PLY/OFF files).
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <vector>

#include <glm/glm.hpp>

#include "idvr/camera.hpp"

namespace idvr {

struct TriangleMesh {
  std::vector<glm::dvec3> vertices;   // world coordinates
  std::vector<glm::uvec3> triangles;  // indices into vertices, counter-clockwise seen outside

  bool empty() const { return triangles.empty(); }
  TriangleMesh transformed(const glm::dmat4& m) const;
  void append(const TriangleMesh& other);
  // The vertices' axis-aligned box: {min, max} (inverted, +inf..-inf, for no vertices).
  std::array<glm::dvec3, 2> bounds() const;
};

TriangleMesh tessellateBox(const glm::dvec3& lo, const glm::dvec3& hi);
// Sphere and cylinder are tessellated finely enough that the mesh is within `tolerance` (world
// units) of the analytic surface; the mesh is what renders, in both backends.
TriangleMesh tessellateSphere(const glm::dvec3& centre, double radius, double tolerance);
// Cylinder with axis from `base` to `top`, capped at both ends.
TriangleMesh tessellateCylinder(const glm::dvec3& base, const glm::dvec3& top, double radius,
                                double tolerance);

// Reads a closed mesh (.obj, .ply ascii/binary, .off). InputError naming the file and line.
TriangleMesh readMesh(const std::filesystem::path& path);

// A ray prepared for the watertight ray/triangle test of Woop, Benthin and Wald (2013), in double
// precision with exact edge-function signs and a consistent tie-break for rays through edges
// and vertices: every crossing of a closed mesh is counted exactly once (see mesh.cpp).
class RayTriangleTest {
 public:
  explicit RayTriangleTest(const Ray& ray);
  // The ray parameter of the crossing with triangle (a, b, c) (of any sign), or nullopt.
  std::optional<double> intersect(const glm::dvec3& a, const glm::dvec3& b,
                                  const glm::dvec3& c) const;

 private:
  glm::dvec3 origin_;
  int kx_ = 0, ky_ = 1, kz_ = 2;
  double shearX_ = 0.0, shearY_ = 0.0, shearZ_ = 1.0;
};

// Every crossing of the ray with the mesh, sorted by t, with t >= 0. Brute force over every
// triangle with RayTriangleTest, so a ray through a shared edge or vertex counts once.
std::vector<double> intersectAll(const TriangleMesh& mesh, const Ray& ray);

// How many crossings of the ray's line lie behind its origin (t < 0): the reversed ray's at
// t > 0, t = 0 being the ray's own. Odd when the origin is inside the closed mesh; proxy
// membership counts them with the crossings ahead (docs/model.md 4).
int crossingsBehind(const TriangleMesh& mesh, const Ray& ray);

// Whether p is inside the closed mesh: parity of crossings along a fixed, irrational direction.
bool insideMesh(const TriangleMesh& mesh, const glm::dvec3& p);

}  // namespace idvr
