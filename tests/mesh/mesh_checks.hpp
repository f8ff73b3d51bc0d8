// Checks shared by the mesh tests: closedness and orientation by directed edges, enclosed volume.
#pragma once

#include <map>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "idvr/mesh.hpp"

namespace idvr::test {

// Signed enclosed volume (positive for outward counter-clockwise triangles).
inline double signedVolume(const TriangleMesh& mesh) {
  double sum = 0.0;
  for (const glm::uvec3& t : mesh.triangles)
    sum += glm::dot(mesh.vertices[t.x], glm::cross(mesh.vertices[t.y], mesh.vertices[t.z]));
  return sum / 6.0;
}

// Closed and consistently oriented: every directed edge a->b is matched by as many b->a.
// With `manifold`, each directed edge occurs exactly once (every edge in exactly two triangles).
inline ::testing::AssertionResult closedAndOriented(const TriangleMesh& mesh, bool manifold) {
  std::map<std::pair<unsigned, unsigned>, int> directed;
  for (const glm::uvec3& t : mesh.triangles) {
    if (t.x == t.y || t.y == t.z || t.z == t.x)
      return ::testing::AssertionFailure() << "degenerate triangle";
    for (int e = 0; e < 3; ++e) {
      if (t[e] >= mesh.vertices.size())
        return ::testing::AssertionFailure() << "index out of range";
      ++directed[{t[e], t[(e + 1) % 3]}];
    }
  }
  for (const auto& [edge, count] : directed) {
    const auto reverse = directed.find({edge.second, edge.first});
    const int back = reverse == directed.end() ? 0 : reverse->second;
    if (back != count)
      return ::testing::AssertionFailure()
             << "edge " << edge.first << "->" << edge.second << " used " << count
             << " times, reverse " << back << " times";
    if (manifold && count != 1)
      return ::testing::AssertionFailure()
             << "edge " << edge.first << "->" << edge.second << " used " << count << " times";
  }
  return ::testing::AssertionSuccess();
}

}  // namespace idvr::test
