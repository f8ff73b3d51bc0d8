#include "sparseness.hpp"
#include "idvr/parallel.hpp"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>
#include <glm/glm.hpp>

namespace idvr::fast {

namespace {

int bitsFor(int period) {
  int bits = 0;
  while ((1 << bits) < period) ++bits;
  return bits;
}

int reverseBits(int v, int bits) {
  int r = 0;
  for (int b = 0; b < bits; ++b)
    if (v & (1 << b)) r |= 1 << (bits - 1 - b);
  return r;
}

long dispersedKey(int a, int b, int c, int bits) {
  const int ra = reverseBits(a, bits), rb = reverseBits(b, bits), rc = reverseBits(c, bits);
  long key = 0;
  for (int bit = bits - 1; bit >= 0; --bit)
    key = (key << 3) | (((ra >> bit) & 1) << 2) | (((rb >> bit) & 1) << 1) | ((rc >> bit) & 1);
  return key;
}

struct ThinningKeys {
  double gradientMagnitude = 0.0;
  double curvatureMagnitude = 0.0;
};

glm::dmat3 gradientToWorld(const Grid& grid) {
  return glm::transpose(glm::inverse(glm::dmat3(grid.indexToWorld)));
}

// Central differences of voxel values (one-sided at the grid's faces), the Hessian from the
// nearest three voxels per axis, world-space keys: the reference's arithmetic, term for term.
ThinningKeys thinningKeys(const Volume& field, const glm::dmat3& A, int i, int j, int k) {
  const auto& dims = field.dims();
  const int voxel[3] = {i, j, k};
  auto f = [&](const int(&o)[3]) { return double(field.value(i + o[0], j + o[1], k + o[2])); };
  int below[3], above[3];
  for (int a = 0; a < 3; ++a) {
    below[a] = voxel[a] > 0 ? 1 : 0;
    above[a] = voxel[a] < dims[a] - 1 ? 1 : 0;
  }
  glm::dvec3 g(0.0);
  glm::dmat3 h(0.0);
  for (int a = 0; a < 3; ++a) {
    int p[3] = {0, 0, 0}, m[3] = {0, 0, 0};
    p[a] = above[a];
    m[a] = -below[a];
    const int span = above[a] + below[a];
    if (span > 0) g[a] = (f(p) - f(m)) / span;
    if (dims[a] >= 3) {
      const int centre = std::clamp(voxel[a], 1, dims[a] - 2) - voxel[a];
      int lo[3] = {0, 0, 0}, mid[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
      lo[a] = centre - 1;
      mid[a] = centre;
      hi[a] = centre + 1;
      h[a][a] = f(hi) - 2.0 * f(mid) + f(lo);
    }
    for (int b = a + 1; b < 3; ++b) {
      const int spanB = above[b] + below[b];
      if (span == 0 || spanB == 0) continue;
      auto at = [&](int sa, int sb) {
        int o[3] = {0, 0, 0};
        o[a] = sa;
        o[b] = sb;
        return f(o);
      };
      h[a][b] = h[b][a] = (at(above[a], above[b]) - at(above[a], -below[b]) -
                           at(-below[a], above[b]) + at(-below[a], -below[b])) /
                          (span * spanB);
    }
  }
  const glm::dvec3 gw = A * g;
  const glm::dmat3 hw = A * h * glm::transpose(A);
  ThinningKeys keys;
  keys.gradientMagnitude = glm::length(gw);
  if (keys.gradientMagnitude <= 0.0) return keys;
  const glm::dvec3 n = -gw / keys.gradientMagnitude;
  const glm::dmat3 P = glm::dmat3(1.0) - glm::outerProduct(n, n);
  const glm::dmat3 G = -(P * hw * P) / keys.gradientMagnitude;
  double frob = 0.0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) frob += G[r][c] * G[r][c];
  keys.curvatureMagnitude = std::sqrt(frob);
  return keys;
}

}  // namespace

std::vector<int> screenDoorRanks(int period) {
  const int bits = bitsFor(period);
  struct Entry {
    int cls;
    long key;
    int a, b, c;
  };
  std::vector<Entry> cell;
  for (int c = 0; c < period; ++c)
    for (int b = 0; b < period; ++b)
      for (int a = 0; a < period; ++a)
        cell.push_back({(a != 0) + (b != 0) + (c != 0), dispersedKey(a, b, c, bits), a, b, c});
  // The reference searches the sorted cell for the first matching entry; keys are unique per
  // class, so a stable sort gives every entry the same position.
  std::stable_sort(cell.begin(), cell.end(), [](const Entry& x, const Entry& y) {
    return x.cls != y.cls ? x.cls < y.cls : x.key < y.key;
  });
  std::vector<int> rank(std::size_t(period) * period * period, 0);
  for (int r = 0; r < int(cell.size()); ++r)
    rank[cell[r].a + period * (cell[r].b + period * cell[r].c)] = r;
  return rank;
}

std::vector<double> thinningRanks(const Volume& field, const std::vector<std::uint8_t>& inside,
                                  double surfaceFraction) {
  std::vector<double> rank(inside.size(), 1.0);
  struct Voxel {
    std::size_t index;
    ThinningKeys keys;
    long tie;  // dispersedKey of the voxel's coordinates over the grid: unique per voxel
  };
  const auto& dims = field.dims();
  const glm::dmat3 A = gradientToWorld(field.grid());
  const int bits = bitsFor(std::max({dims[0], dims[1], dims[2]}));
  // Keys per slice in parallel (each slice's list in order), then concatenated in voxel order.
  std::vector<std::vector<Voxel>> slices(dims[2]);
  parallelFor(0, dims[2], [&](int k) {
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i) {
        const std::size_t v = field.index(i, j, k);
        if (inside[v])
          slices[k].push_back({v, thinningKeys(field, A, i, j, k), dispersedKey(i, j, k, bits)});
      }
  });
  std::vector<Voxel> voxels;
  for (auto& s : slices) voxels.insert(voxels.end(), s.begin(), s.end());
  if (voxels.empty()) return rank;
  // Both comparators are total orders (the tie key is unique per voxel), so any sort gives the
  // reference's order.
  std::sort(voxels.begin(), voxels.end(), [](const Voxel& a, const Voxel& b) {
    if (a.keys.gradientMagnitude != b.keys.gradientMagnitude)
      return a.keys.gradientMagnitude > b.keys.gradientMagnitude;
    return a.tie < b.tie;
  });
  const std::size_t surface =
      std::size_t(std::llround(std::clamp(surfaceFraction, 0.0, 1.0) * double(voxels.size())));
  std::sort(voxels.begin(), voxels.begin() + surface, [](const Voxel& a, const Voxel& b) {
    if (a.keys.curvatureMagnitude != b.keys.curvatureMagnitude)
      return a.keys.curvatureMagnitude > b.keys.curvatureMagnitude;
    return a.tie < b.tie;
  });
  const double count = double(voxels.size());
  for (std::size_t r = 0; r < voxels.size(); ++r) rank[voxels[r].index] = double(r) / count;
  return rank;
}

}  // namespace idvr::fast
