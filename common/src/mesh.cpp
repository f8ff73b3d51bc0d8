// Triangle meshes: transforms, tessellated proxies and the watertight ray/triangle test.
#include "idvr/mesh.hpp"

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <string>

#include "idvr/error.hpp"
#include "json_reader.hpp"

namespace idvr {

namespace {

void requirePositiveFinite(double value, const char* field, const char* what) {
  if (!(std::isfinite(value) && value > 0.0))
    throw InputError(
        "", field,
        std::string(what) + " must be positive and finite, got " + std::to_string(value));
}

void requireFinite(const glm::dvec3& v, const char* field) {
  if (!(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z)))
    throw InputError("", field, "coordinates must be finite");
}

// Larger meshes are refused: every triangle is tested by brute force in the reference backend.
constexpr std::size_t kMaxTessellatedTriangles = std::size_t(1) << 22;

// The message for a tolerance finer than the triangle budget allows (%g-style numbers: a
// tolerance of 1e-9 printed as "0.000000" read as zero).
std::string tooFine(double tolerance, const char* shape, double radius) {
  using json_input::formatNumber;
  return "tessellation tolerance " + formatNumber(tolerance) + " is too small for a " + shape +
         " of radius " + formatNumber(radius) + ": the mesh would need more than " +
         std::to_string(kMaxTessellatedTriangles) + " triangles (" + formatNumber(radius * 1e-5) +
         ", 1e-5 of the radius, is within it)";
}

glm::dvec3 closestPointOnTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                                  const glm::dvec3& c) {
  // Ericson, Real-Time Collision Detection, 5.1.5: Voronoi regions of vertices, edges, face.
  const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const glm::dvec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + ab * (d1 / (d1 - d3));
  const glm::dvec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

// ---- icosphere ----------------------------------------------------------------------------

struct Icosahedron {
  std::array<glm::dvec3, 12> vertices;
  std::array<glm::uvec3, 20> faces;
};

Icosahedron unitIcosahedron() {
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  Icosahedron ico;
  const glm::dvec3 raw[12] = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0},
                              {0, -1, phi}, {0, 1, phi}, {0, -1, -phi}, {0, 1, -phi},
                              {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
  for (int i = 0; i < 12; ++i) ico.vertices[i] = glm::normalize(raw[i]);
  const unsigned f[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                             {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                             {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                             {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int i = 0; i < 20; ++i) {
    glm::uvec3 t(f[i][0], f[i][1], f[i][2]);
    const glm::dvec3 &a = ico.vertices[t.x], &b = ico.vertices[t.y], &c = ico.vertices[t.z];
    // Guard the table's winding: outward means the normal points away from the centre.
    if (glm::dot(glm::cross(b - a, c - a), a + b + c) < 0.0) std::swap(t.y, t.z);
    ico.faces[i] = t;
  }
  return ico;
}

// A point of a subdivided icosahedron face, named by its nonzero (vertex, weight) pairs in
// vertex order, so that a point on a shared icosahedron edge or corner gets one name (and one
// vertex, computed once) from every face that contains it.
using GeodesicKey = std::array<int, 6>;

GeodesicKey geodesicKey(const glm::uvec3& face, int n, int i, int j) {
  std::array<std::pair<int, int>, 3> pairs = {
      {{int(face.x), n - i - j}, {int(face.y), i}, {int(face.z), j}}};
  std::sort(pairs.begin(), pairs.end());
  GeodesicKey key{-1, 0, -1, 0, -1, 0};
  int k = 0;
  for (const auto& [vertex, weight] : pairs) {
    if (weight == 0) continue;
    key[2 * k] = vertex;
    key[2 * k + 1] = weight;
    ++k;
  }
  return key;
}

glm::dvec3 geodesicDirection(const Icosahedron& ico, const GeodesicKey& key) {
  glm::dvec3 sum(0.0);
  for (int k = 0; k < 3 && key[2 * k] >= 0; ++k)
    sum += double(key[2 * k + 1]) * ico.vertices[key[2 * k]];
  return glm::normalize(sum);
}

// Largest distance between a unit sphere and the frequency-n subdivision of one face; all faces
// are congruent, so this is the deviation of the whole mesh.
double geodesicDeviation(const Icosahedron& ico, int n) {
  const glm::uvec3 face = ico.faces[0];
  auto point = [&](int i, int j) { return geodesicDirection(ico, geodesicKey(face, n, i, j)); };
  double nearest = 1.0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i + j < n; ++i) {
      const glm::dvec3 a = point(i, j), b = point(i + 1, j), c = point(i, j + 1);
      nearest = std::min(nearest, glm::length(closestPointOnTriangle(glm::dvec3(0.0), a, b, c)));
      if (i + j + 1 < n) {
        const glm::dvec3 d = point(i + 1, j + 1);
        nearest = std::min(nearest, glm::length(closestPointOnTriangle(glm::dvec3(0.0), b, d, c)));
      }
    }
  return 1.0 - nearest;
}

// ---- exact edge signs for the watertight test ------------------------------------------------

// Sign of px*qy - py*qx for doubles. The double evaluation decides when its error bound
// (about 3 ulp of the larger product) cannot flip the sign; otherwise the products are formed
// exactly in binary128 (113-bit significand >= 106 bits of a double product) and their
// difference, rounded once, has the exact sign.
int crossSign(double px, double py, double qx, double qy) {
  const double l = px * qy, r = py * qx;
  const double d = l - r;
  const double bound = 4.0 * DBL_EPSILON * (std::fabs(l) + std::fabs(r));
  if (std::fabs(d) > bound && std::fabs(d) > DBL_MIN) return d > 0.0 ? 1 : -1;
  const __float128 exact = __float128(px) * __float128(qy) - __float128(py) * __float128(qx);
  return exact > 0 ? 1 : (exact < 0 ? -1 : 0);
}

// Side of the ray (the origin of the sheared plane) relative to the directed edge p -> q:
// +1 left, -1 right. An exact zero is decided as if the ray were moved by (eps, eps^2) in the
// sheared plane (a simulation of simplicity): the answer depends only on the edge and flips
// with its direction, so two triangles sharing an edge never both take, nor both miss, a ray
// through it, and around a vertex exactly one triangle of a fan takes a ray through it.
int edgeSide(const glm::dvec2& p, const glm::dvec2& q) {
  const int s = crossSign(p.x, p.y, q.x, q.y);
  if (s != 0) return s;
  if (q.y != p.y) return q.y < p.y ? 1 : -1;
  if (q.x != p.x) return q.x > p.x ? 1 : -1;
  return 0;  // the edge projects to a point: the triangle has no area seen along the ray
}

}  // namespace

// ---- TriangleMesh ---------------------------------------------------------------------------

TriangleMesh TriangleMesh::transformed(const glm::dmat4& m) const {
  TriangleMesh out;
  out.vertices.reserve(vertices.size());
  for (const glm::dvec3& v : vertices) out.vertices.push_back(glm::dvec3(m * glm::dvec4(v, 1.0)));
  out.triangles = triangles;
  // A mirroring transform turns outward counter-clockwise into clockwise; restore the winding.
  if (glm::determinant(glm::dmat3(m)) < 0.0)
    for (glm::uvec3& t : out.triangles) std::swap(t.y, t.z);
  return out;
}

std::array<glm::dvec3, 2> TriangleMesh::bounds() const {
  std::array<glm::dvec3, 2> box{glm::dvec3(std::numeric_limits<double>::infinity()),
                                glm::dvec3(-std::numeric_limits<double>::infinity())};
  for (const glm::dvec3& v : vertices) {
    box[0] = glm::min(box[0], v);
    box[1] = glm::max(box[1], v);
  }
  return box;
}

void TriangleMesh::append(const TriangleMesh& other) {
  const auto offset = unsigned(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  triangles.reserve(triangles.size() + other.triangles.size());
  for (const glm::uvec3& t : other.triangles) triangles.push_back(t + glm::uvec3(offset));
}

// ---- tessellation ---------------------------------------------------------------------------

TriangleMesh tessellateBox(const glm::dvec3& lo, const glm::dvec3& hi) {
  requireFinite(lo, "box");
  requireFinite(hi, "box");
  if (!(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z))
    throw InputError("", "box", "the minimum corner must be below the maximum on every axis");
  TriangleMesh mesh;
  // Corner bit a set means hi on axis a.
  for (unsigned corner = 0; corner < 8; ++corner)
    mesh.vertices.push_back(
        {(corner & 1) ? hi.x : lo.x, (corner & 2) ? hi.y : lo.y, (corner & 4) ? hi.z : lo.z});
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      auto corner = [&](int cu, int cv) {
        return unsigned((side << axis) | (cu << u) | (cv << v));
      };
      // (u, v, axis) is right-handed: counter-clockwise in (u, v) faces +axis.
      std::array<unsigned, 4> quad = {corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)};
      if (side == 0) std::reverse(quad.begin(), quad.end());
      mesh.triangles.push_back({quad[0], quad[1], quad[2]});
      mesh.triangles.push_back({quad[0], quad[2], quad[3]});
    }
  }
  return mesh;
}

TriangleMesh tessellateSphere(const glm::dvec3& centre, double radius, double tolerance) {
  requireFinite(centre, "centre");
  requirePositiveFinite(radius, "radius", "sphere radius");
  requirePositiveFinite(tolerance, "tolerance", "tessellation tolerance");
  const Icosahedron ico = unitIcosahedron();
  const double relative = tolerance / radius;
  // The deviation of frequency n is about theta^2 / (6 n^2) (theta: the icosahedron's edge
  // angle); start a little below that estimate and measure upwards.
  const double theta = std::acos(glm::dot(ico.vertices[0], ico.vertices[11]));
  const double estimate = theta / std::sqrt(6.0 * relative);
  const int maxFrequency = int(std::sqrt(double(kMaxTessellatedTriangles) / 20.0));
  if (estimate > 1.5 * maxFrequency)
    throw InputError("", "tolerance", tooFine(tolerance, "sphere", radius));
  int n = std::max(1, int(0.7 * estimate));
  while (geodesicDeviation(ico, n) > relative) {
    if (++n > maxFrequency) throw InputError("", "tolerance", tooFine(tolerance, "sphere", radius));
  }

  TriangleMesh mesh;
  std::map<GeodesicKey, unsigned> indexOf;
  auto vertex = [&](const glm::uvec3& face, int i, int j) {
    const GeodesicKey key = geodesicKey(face, n, i, j);
    const auto [it, inserted] = indexOf.emplace(key, unsigned(mesh.vertices.size()));
    if (inserted) mesh.vertices.push_back(centre + radius * geodesicDirection(ico, key));
    return it->second;
  };
  mesh.triangles.reserve(std::size_t(20) * n * n);
  for (const glm::uvec3& face : ico.faces)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i + j < n; ++i) {
        const unsigned a = vertex(face, i, j), b = vertex(face, i + 1, j),
                       c = vertex(face, i, j + 1);
        mesh.triangles.push_back({a, b, c});
        if (i + j + 1 < n) mesh.triangles.push_back({b, vertex(face, i + 1, j + 1), c});
      }
  return mesh;
}

TriangleMesh tessellateCylinder(const glm::dvec3& base, const glm::dvec3& top, double radius,
                                double tolerance) {
  requireFinite(base, "base");
  requireFinite(top, "top");
  requirePositiveFinite(radius, "radius", "cylinder radius");
  requirePositiveFinite(tolerance, "tolerance", "tessellation tolerance");
  const glm::dvec3 axis = top - base;
  const double length = glm::length(axis);
  if (!std::isfinite(length))
    throw InputError("", "axis",
                     "cylinder base and top are too far apart for double precision (the axis' "
                     "length overflows)");
  if (!(length > 0.0)) throw InputError("", "axis", "cylinder base and top must differ");
  // Smallest n whose chords stay within the tolerance: r (1 - cos(pi / n)) <= tolerance.
  const double pi = std::numbers::pi;
  const std::size_t maxSides = kMaxTessellatedTriangles / 4;
  std::size_t n = 3;
  if (tolerance < radius * (1.0 - std::cos(pi / 3.0))) {
    const double estimate = pi / std::acos(1.0 - tolerance / radius);
    if (!(estimate < double(maxSides)))
      throw InputError("", "tolerance", tooFine(tolerance, "cylinder", radius));
    n = std::max<std::size_t>(3, std::size_t(estimate) - 1);
    while (radius * (1.0 - std::cos(pi / double(n))) > tolerance) ++n;
  }

  const glm::dvec3 w = axis / length;
  const glm::dvec3 helper = std::fabs(w.x) < 0.6 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
  const glm::dvec3 u = glm::normalize(glm::cross(w, helper));
  const glm::dvec3 v = glm::cross(w, u);  // (u, v, w) right-handed
  TriangleMesh mesh;
  mesh.vertices.resize(2 * n + 2);
  for (std::size_t i = 0; i < n; ++i) {
    const double phi = 2.0 * pi * double(i) / double(n);
    const glm::dvec3 offset = radius * (std::cos(phi) * u + std::sin(phi) * v);
    mesh.vertices[i] = base + offset;
    mesh.vertices[n + i] = top + offset;
  }
  const auto bottomCentre = unsigned(2 * n), topCentre = unsigned(2 * n + 1);
  mesh.vertices[bottomCentre] = base;
  mesh.vertices[topCentre] = top;
  mesh.triangles.reserve(4 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto b0 = unsigned(i), b1 = unsigned((i + 1) % n);
    const auto t0 = unsigned(n + i), t1 = unsigned(n + (i + 1) % n);
    mesh.triangles.push_back({b0, b1, t1});
    mesh.triangles.push_back({b0, t1, t0});
    mesh.triangles.push_back({topCentre, t0, t1});
    mesh.triangles.push_back({bottomCentre, b1, b0});
  }
  return mesh;
}

// ---- ray/triangle intersection ----------------------------------------------------------------

// Woop, Benthin and Wald, "Watertight Ray/Triangle Intersection" (JCGT 2013): the vertices are
// translated to the ray origin and sheared so that the ray becomes the +z axis; the hit test is
// then a 2D point-in-triangle test of the origin against the projected vertices. A vertex's
// projection depends on the vertex alone, and an edge's side test on its two projected
// endpoints alone, so triangles sharing an edge see exactly the same edge. Two additions make a
// ray through an edge or vertex count exactly once (Möller–Trumbore counts it 0 or 2 times,
// Woop et al. accept it on both sides): edge signs are exact (crossSign) and exact zeros are
// broken by a fixed infinitesimal shift of the ray (edgeSide). The count is then the exact count
// for a slightly moved ray against the projected closed mesh, so along any line through a closed
// mesh the number of crossings is even and parity classifies inside and outside.
RayTriangleTest::RayTriangleTest(const Ray& ray) : origin_(ray.origin) {
  const glm::dvec3 d = ray.direction;
  const glm::dvec3 a = glm::abs(d);
  kz_ = a.x >= a.y ? (a.x >= a.z ? 0 : 2) : (a.y >= a.z ? 1 : 2);
  kx_ = (kz_ + 1) % 3;
  ky_ = (kx_ + 1) % 3;
  // Keep the projected winding of front faces when looking down the negative axis.
  if (d[kz_] < 0.0) std::swap(kx_, ky_);
  shearX_ = d[kx_] / d[kz_];
  shearY_ = d[ky_] / d[kz_];
  shearZ_ = 1.0 / d[kz_];
}

std::optional<double> RayTriangleTest::intersect(const glm::dvec3& a, const glm::dvec3& b,
                                                 const glm::dvec3& c) const {
  const glm::dvec3 A = a - origin_, B = b - origin_, C = c - origin_;
  const glm::dvec2 pa(A[kx_] - shearX_ * A[kz_], A[ky_] - shearY_ * A[kz_]);
  const glm::dvec2 pb(B[kx_] - shearX_ * B[kz_], B[ky_] - shearY_ * B[kz_]);
  const glm::dvec2 pc(C[kx_] - shearX_ * C[kz_], C[ky_] - shearY_ * C[kz_]);
  const int sideAB = edgeSide(pa, pb);
  const int sideBC = edgeSide(pb, pc);
  const int sideCA = edgeSide(pc, pa);
  if (sideAB == 0 || sideAB != sideBC || sideAB != sideCA) return std::nullopt;
  // Barycentric weights: the weight of a vertex is the edge function of the opposite edge.
  // Clamping keeps t within the triangle's depth range when a weight rounds across zero.
  const double orientation = double(sideAB);
  const double wa = std::max(0.0, orientation * (pb.x * pc.y - pb.y * pc.x));
  const double wb = std::max(0.0, orientation * (pc.x * pa.y - pc.y * pa.x));
  const double wc = std::max(0.0, orientation * (pa.x * pb.y - pa.y * pb.x));
  const double za = shearZ_ * A[kz_], zb = shearZ_ * B[kz_], zc = shearZ_ * C[kz_];
  const double sum = wa + wb + wc;
  if (!(sum > 0.0)) return (za + zb + zc) / 3.0;
  return (wa * za + wb * zb + wc * zc) / sum;
}

std::vector<double> intersectAll(const TriangleMesh& mesh, const Ray& ray) {
  const RayTriangleTest test(ray);
  std::vector<double> hits;
  for (const glm::uvec3& t : mesh.triangles) {
    const auto hit = test.intersect(mesh.vertices[t.x], mesh.vertices[t.y], mesh.vertices[t.z]);
    if (hit && *hit >= 0.0) hits.push_back(*hit);
  }
  std::sort(hits.begin(), hits.end());
  return hits;
}

int crossingsBehind(const TriangleMesh& mesh, const Ray& ray) {
  const std::vector<double> back = intersectAll(mesh, Ray{ray.origin, -ray.direction});
  return int(std::count_if(back.begin(), back.end(), [](double t) { return t > 0.0; }));
}

bool insideMesh(const TriangleMesh& mesh, const glm::dvec3& p) {
  // No axis, diagonal or simple ratio, so rays rarely run along faces of lattice-aligned
  // meshes (and when they do, the tie-break still counts correctly).
  static const glm::dvec3 direction = glm::normalize(glm::dvec3(0.5773502691896258 + 0.0123456789,
                                                                0.5773502691896258 - 0.0219876543,
                                                                0.5773502691896258 + 0.0314159265));
  return intersectAll(mesh, Ray{p, direction}).size() % 2 == 1;
}

}  // namespace idvr
