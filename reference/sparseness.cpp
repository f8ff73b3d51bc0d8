#include "sparseness.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <numeric>

#include "sampling.hpp"

namespace idvr::reference {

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

// Interleaved bits of the reversed coordinates: neighbouring ranks land far apart in the cell.
long dispersedKey(int a, int b, int c, int bits) {
  const int ra = reverseBits(a, bits), rb = reverseBits(b, bits), rc = reverseBits(c, bits);
  long key = 0;
  for (int bit = bits - 1; bit >= 0; --bit)
    key = (key << 3) | (((ra >> bit) & 1) << 2) | (((rb >> bit) & 1) << 1) | ((rc >> bit) & 1);
  return key;
}

int positiveMod(int v, int p) { return ((v % p) + p) % p; }

}  // namespace

namespace {
// rank[a + P (b + P c)] for the cell coordinates (a, b, c).
std::vector<int> screenDoorCellRanks(int period) {
  const int bits = bitsFor(period);
  struct Entry {
    int cls;
    long key;
    int offset;
  };
  std::vector<Entry> cell;
  for (int c = 0; c < period; ++c)
    for (int b = 0; b < period; ++b)
      for (int a = 0; a < period; ++a)
        cell.push_back({(a != 0) + (b != 0) + (c != 0), dispersedKey(a, b, c, bits),
                        a + period * (b + period * c)});
  std::sort(cell.begin(), cell.end(), [](const Entry& x, const Entry& y) {
    return x.cls != y.cls ? x.cls < y.cls : x.key < y.key;
  });
  std::vector<int> rank(cell.size());
  for (int r = 0; r < int(cell.size()); ++r) rank[cell[r].offset] = r;
  return rank;
}
}  // namespace

int screenDoorRank(const std::array<int, 3>& voxel, int period) {
  // One table per period, built on first use (the order itself is screenDoorCellRanks).
  static std::mutex mutex;
  static std::map<int, std::vector<int>> tables;
  std::lock_guard lock(mutex);
  auto it = tables.find(period);
  if (it == tables.end()) it = tables.emplace(period, screenDoorCellRanks(period)).first;
  const int a = positiveMod(voxel[0], period), b = positiveMod(voxel[1], period),
            c = positiveMod(voxel[2], period);
  return it->second[a + period * (b + period * c)];
}

bool screenDoorVisible(const std::array<int, 3>& voxel, int period, double level) {
  const double cells = double(period) * period * period;
  return (screenDoorRank(voxel, period) + 0.5) / cells < level;
}

ThinningKeys thinningKeys(const Volume& field, const std::array<int, 3>& voxel) {
  const auto& dims = field.dims();
  auto f = [&](const std::array<int, 3>& offset) {
    return double(field.value(voxel[0] + offset[0], voxel[1] + offset[1], voxel[2] + offset[2]));
  };
  // Per axis: how far the difference reaches below and above the voxel (1, or 0 at the grid's
  // face), so that a face voxel takes the one-sided difference rather than half of it.
  std::array<int, 3> below{}, above{};
  for (int a = 0; a < 3; ++a) {
    below[a] = voxel[a] > 0 ? 1 : 0;
    above[a] = voxel[a] < dims[a] - 1 ? 1 : 0;
  }
  glm::dvec3 g(0.0);
  glm::dmat3 h(0.0);
  for (int a = 0; a < 3; ++a) {
    std::array<int, 3> p{0, 0, 0}, m{0, 0, 0};
    p[a] = above[a];
    m[a] = -below[a];
    const int span = above[a] + below[a];
    if (span > 0) g[a] = (f(p) - f(m)) / span;
    // The second difference of the nearest three voxels along the axis (centred on the voxel
    // inside the grid, on its neighbour at a face); none on an axis of fewer than three.
    if (dims[a] >= 3) {
      const int centre = std::clamp(voxel[a], 1, dims[a] - 2) - voxel[a];
      std::array<int, 3> lo{0, 0, 0}, mid{0, 0, 0}, hi{0, 0, 0};
      lo[a] = centre - 1;
      mid[a] = centre;
      hi[a] = centre + 1;
      h[a][a] = f(hi) - 2.0 * f(mid) + f(lo);
    }
    for (int b = a + 1; b < 3; ++b) {
      const int spanB = above[b] + below[b];
      if (span == 0 || spanB == 0) continue;
      auto at = [&](int sa, int sb) {
        std::array<int, 3> o{0, 0, 0};
        o[a] = sa;
        o[b] = sb;
        return f(o);
      };
      h[a][b] = h[b][a] = (at(above[a], above[b]) - at(above[a], -below[b]) -
                           at(-below[a], above[b]) + at(-below[a], -below[b])) /
                          (span * spanB);
    }
  }
  // World space: g_w = A g, H_w = A H A^T with A the inverse transpose of index-to-world.
  const glm::dmat3 A = gradientToWorld(field.grid());
  const glm::dvec3 gw = A * g;
  const glm::dmat3 hw = A * h * glm::transpose(A);
  ThinningKeys keys;
  keys.gradientMagnitude = glm::length(gw);
  if (keys.gradientMagnitude <= 0.0) return keys;
  const glm::dvec3 n = -gw / keys.gradientMagnitude;
  const glm::dmat3 P = glm::dmat3(1.0) - glm::outerProduct(n, n);
  const glm::dmat3 G = -(P * hw * P) / keys.gradientMagnitude;
  double frob = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) frob += G[i][j] * G[i][j];
  keys.curvatureMagnitude = std::sqrt(frob);
  return keys;
}

std::vector<double> thinningRanks(const Volume& field, const std::vector<std::uint8_t>& inside,
                                  double surfaceFraction) {
  std::vector<double> rank(inside.size(), 1.0);
  struct Voxel {
    std::size_t index;
    ThinningKeys keys;
    long tie;  // dispersedKey of the voxel's coordinates over the grid: unique per voxel
  };
  std::vector<Voxel> voxels;
  const auto& dims = field.dims();
  const int bits = bitsFor(std::max({dims[0], dims[1], dims[2]}));
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i) {
        const std::size_t v = field.index(i, j, k);
        if (inside[v])
          voxels.push_back({v, thinningKeys(field, {i, j, k}), dispersedKey(i, j, k, bits)});
      }
  if (voxels.empty()) return rank;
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

}  // namespace idvr::reference
