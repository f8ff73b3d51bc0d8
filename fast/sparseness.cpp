#include "sparseness.hpp"
#include "idvr/parallel.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <tbb/parallel_for.h>
#include <glm/glm.hpp>

#include "idvr/error.hpp"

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

glm::dmat3 gradientToWorld(const Grid& grid) {
  return glm::transpose(glm::inverse(glm::dmat3(grid.indexToWorld)));
}

// A voxel's value as the reference reads it (Volume::value: float, then double), from storage
// of a known type: the per-read type switch of Volume::value cost a third of the keys' time.
template <typename T>
struct VoxelReader {
  const T* data;
  std::size_t nx, nxy;
  double operator()(int i, int j, int k) const {
    return double(float(data[std::size_t(i) + nx * std::size_t(j) + nxy * std::size_t(k)]));
  }
};

// The stencil offsets of a voxel: one step below and above along each axis where the grid has
// one (central differences, one-sided at the faces), as the reference takes them.
struct Stencil {
  int voxel[3], below[3], above[3];
  Stencil(const std::array<int, 3>& dims, int i, int j, int k) : voxel{i, j, k} {
    for (int a = 0; a < 3; ++a) {
      below[a] = voxel[a] > 0 ? 1 : 0;
      above[a] = voxel[a] < dims[a] - 1 ? 1 : 0;
    }
  }
};

// The world-space gradient: the reference's arithmetic, term for term.
template <typename Reader>
glm::dvec3 worldGradient(const Reader& f, const glm::dmat3& A, const Stencil& s) {
  const int i = s.voxel[0], j = s.voxel[1], k = s.voxel[2];
  glm::dvec3 g(0.0);
  for (int a = 0; a < 3; ++a) {
    int p[3] = {0, 0, 0}, m[3] = {0, 0, 0};
    p[a] = s.above[a];
    m[a] = -s.below[a];
    const int span = s.above[a] + s.below[a];
    if (span > 0) g[a] = (f(i + p[0], j + p[1], k + p[2]) - f(i + m[0], j + m[1], k + m[2])) / span;
  }
  return A * g;
}

// The curvature magnitude ||G||_F from the Hessian of the nearest three voxels per axis, given
// the world gradient gw of magnitude > 0: the reference's arithmetic, term for term.
template <typename Reader>
double curvatureMagnitude(const Reader& f, const std::array<int, 3>& dims, const glm::dmat3& A,
                          const Stencil& s, const glm::dvec3& gw, double gradientMagnitude) {
  const int i = s.voxel[0], j = s.voxel[1], k = s.voxel[2];
  auto at = [&](const int(&o)[3]) { return f(i + o[0], j + o[1], k + o[2]); };
  glm::dmat3 h(0.0);
  for (int a = 0; a < 3; ++a) {
    const int span = s.above[a] + s.below[a];
    if (dims[a] >= 3) {
      const int centre = std::clamp(s.voxel[a], 1, dims[a] - 2) - s.voxel[a];
      int lo[3] = {0, 0, 0}, mid[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
      lo[a] = centre - 1;
      mid[a] = centre;
      hi[a] = centre + 1;
      h[a][a] = at(hi) - 2.0 * at(mid) + at(lo);
    }
    for (int b = a + 1; b < 3; ++b) {
      const int spanB = s.above[b] + s.below[b];
      if (span == 0 || spanB == 0) continue;
      auto corner = [&](int sa, int sb) {
        int o[3] = {0, 0, 0};
        o[a] = sa;
        o[b] = sb;
        return at(o);
      };
      h[a][b] = h[b][a] = (corner(s.above[a], s.above[b]) - corner(s.above[a], -s.below[b]) -
                           corner(-s.below[a], s.above[b]) + corner(-s.below[a], -s.below[b])) /
                          (span * spanB);
    }
  }
  const glm::dmat3 hw = A * h * glm::transpose(A);
  const glm::dvec3 n = -gw / gradientMagnitude;
  const glm::dmat3 P = glm::dmat3(1.0) - glm::outerProduct(n, n);
  const glm::dmat3 G = -(P * hw * P) / gradientMagnitude;
  double frob = 0.0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) frob += G[r][c] * G[r][c];
  return std::sqrt(frob);
}

// Calls body(reader) with the field's typed reader.
template <typename Body>
void withReader(const Volume& field, const Body& body) {
  const auto& d = field.dims();
  const std::size_t nx = std::size_t(d[0]), nxy = nx * std::size_t(d[1]);
  switch (field.type()) {
    case VoxelType::UInt8:
      body(VoxelReader<std::uint8_t>{field.data<std::uint8_t>(), nx, nxy});
      break;
    case VoxelType::Int16:
      body(VoxelReader<std::int16_t>{field.data<std::int16_t>(), nx, nxy});
      break;
    case VoxelType::UInt16:
      body(VoxelReader<std::uint16_t>{field.data<std::uint16_t>(), nx, nxy});
      break;
    case VoxelType::Float32: body(VoxelReader<float>{field.data<float>(), nx, nxy}); break;
  }
}

// A voxel in a thinning order: its sort key (gradient, later curvature, magnitude), its tie key
// (dispersedKey of its coordinates over the grid: unique per voxel) and its index. Tie and Index
// are 32-bit where the grid allows (16 bytes a voxel instead of 24: the sort's memory and
// traffic, twice over with its merge buffer, are most of a thinned object's set-up).
template <typename Tie, typename Index>
struct RankedVoxel {
  double key;
  Tie tie;
  Index index;
  bool operator<(const RankedVoxel& other) const {  // descending key, then ascending tie
    return key != other.key ? key > other.key : tie < other.tie;
  }
};
using CompactVoxel = RankedVoxel<std::uint32_t, std::uint32_t>;
using WideVoxel = RankedVoxel<long, std::size_t>;
static_assert(sizeof(CompactVoxel) == 16);

// Sorts [lo, hi) by RankedVoxel's total order in place, without a buffer (the voxels are most
// of a thinned object's set-up memory, and on these VMs every page first touched costs a fault):
// a quicksort around the median of nine voxels, whose two sides are sorted in parallel, down to
// `levels` partitions or ranges of 2 kSortLeaf voxels; std::sort below. The order is total, so
// the result is std::sort's whatever the pivots.
constexpr std::ptrdiff_t kSortLeaf = 4096;

template <typename Voxel>
void parallelSort(Voxel* lo, Voxel* hi, int levels) {
  const std::ptrdiff_t n = hi - lo;
  if (levels == 0 || n < 2 * kSortLeaf) {
    std::sort(lo, hi);
    return;
  }
  std::array<Voxel, 9> sample;
  for (std::ptrdiff_t s = 0; s < 9; ++s) sample[std::size_t(s)] = lo[n * (2 * s + 1) / 18];
  std::nth_element(sample.begin(), sample.begin() + 4, sample.end());
  const Voxel pivot = sample[4];
  Voxel* const mid = std::partition(lo, hi, [&](const Voxel& v) { return v < pivot; });
  parallelFor(0, 2, [&](int side) {
    if (side == 0)
      parallelSort(lo, mid, levels - 1);
    else
      parallelSort(mid, hi, levels - 1);
  });
}

// Five levels: up to 32 ranges for the two threads, so that an uneven split costs little.
constexpr int kSortLevels = 5;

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

namespace {

template <typename Voxel>
ThinningOrder thinningOrderWith(const Volume& field, std::span<const std::uint8_t> inside,
                                double surfaceFraction) {
  using Tie = decltype(Voxel::tie);
  using Index = decltype(Voxel::index);
  ThinningOrder order;
  const auto& dims = field.dims();
  const glm::dmat3 A = gradientToWorld(field.grid());
  const int bits = bitsFor(std::max({dims[0], dims[1], dims[2]}));
  // dispersedKey(i, j, k) = spread(i) << 2 | spread(j) << 1 | spread(k), spread(x) being x's
  // bits reversed and placed at every third bit: a table per coordinate value.
  std::vector<long> spread(std::size_t(std::max({dims[0], dims[1], dims[2]})));
  for (std::size_t x = 0; x < spread.size(); ++x) spread[x] = dispersedKey(0, 0, int(x), bits);
  // Gradient keys per slice in parallel, each slice's voxels in voxel order at its own offset
  // (counted first, so that the voxels are written once, where they stay). The curvature is
  // computed only for the voxels the second sort orders (the strongest gradients): the rest
  // never read it.
  const int slices = dims[2];
  const std::size_t perSlice = std::size_t(dims[0]) * std::size_t(dims[1]);
  std::vector<std::size_t> sliceStart(std::size_t(slices) + 1, 0);
  parallelFor(0, slices, [&](int k) {
    const std::uint8_t* in = inside.data() + std::size_t(k) * perSlice;
    sliceStart[std::size_t(k) + 1] =
        std::size_t(std::count_if(in, in + perSlice, [](std::uint8_t flag) { return flag != 0; }));
  });
  for (int k = 0; k < slices; ++k) sliceStart[std::size_t(k) + 1] += sliceStart[std::size_t(k)];
  const std::size_t total = sliceStart.back();
  if (total >= std::numeric_limits<std::uint32_t>::max())
    throw RenderError("volume thinning orders at most 4294967294 voxels per object; this one has " +
                      std::to_string(total));
  // Left uninitialised (RankedVoxel is trivial): every entry is written by its slice.
  std::vector<Voxel, UninitialisedLargeAllocator<Voxel>> voxels(total);
  withReader(field, [&](const auto& f) {
    parallelFor(0, slices, [&](int k) {
      Voxel* out = voxels.data() + sliceStart[std::size_t(k)];
      for (int j = 0; j < dims[1]; ++j)
        for (int i = 0; i < dims[0]; ++i) {
          const std::size_t v = field.index(i, j, k);
          if (!inside[v]) continue;
          const glm::dvec3 gw = worldGradient(f, A, Stencil(dims, i, j, k));
          *out++ = {glm::length(gw),
                    Tie(spread[std::size_t(i)] << 2 | spread[std::size_t(j)] << 1 |
                        spread[std::size_t(k)]),
                    Index(v)};
        }
    });
  });
  order.count = std::uint32_t(total);
  // Uninitialised, then written once per entry in parallel: the voxels outside here, those
  // inside at the end, at their places in the order.
  order.position.resize(inside.size() + 1);
  order.position.back() = 0;
  const int voxelBlocks = int((inside.size() + 65535) / 65536);
  parallelFor(0, voxelBlocks, [&](int b) {
    const std::size_t end = std::min(inside.size(), std::size_t(b + 1) * 65536);
    for (std::size_t v = std::size_t(b) * 65536; v < end; ++v)
      if (!inside[v]) order.position[v] = order.count;
  });
  if (total == 0) return order;
  parallelSort(voxels.data(), voxels.data() + total, kSortLevels);
  const std::size_t surface =
      std::size_t(std::llround(std::clamp(surfaceFraction, 0.0, 1.0) * double(total)));
  if (surface > 0) {
    withReader(field, [&](const auto& f) {
      const int blocks = int((surface + 4095) / 4096);
      parallelFor(0, blocks, [&](int b) {
        const std::size_t end = std::min(surface, std::size_t(b + 1) * 4096);
        for (std::size_t r = std::size_t(b) * 4096; r < end; ++r) {
          Voxel& voxel = voxels[r];
          const std::size_t v = voxel.index;
          const int i = int(v % std::size_t(dims[0]));
          const int j = int(v / std::size_t(dims[0]) % std::size_t(dims[1]));
          const int k = int(v / (std::size_t(dims[0]) * std::size_t(dims[1])));
          const Stencil s(dims, i, j, k);
          const double gradient = voxel.key;
          voxel.key = gradient <= 0.0
                          ? 0.0
                          : curvatureMagnitude(f, dims, A, s, worldGradient(f, A, s), gradient);
        }
      });
    });
    parallelSort(voxels.data(), voxels.data() + surface, kSortLevels);
  }
  const int blocks = int((total + 65535) / 65536);
  parallelFor(0, blocks, [&](int b) {
    const std::size_t end = std::min(total, std::size_t(b + 1) * 65536);
    for (std::size_t r = std::size_t(b) * 65536; r < end; ++r)
      order.position[voxels[r].index] = std::uint32_t(r);
  });
  return order;
}

}  // namespace

std::uint64_t ThinningOrder::drawnBelow(double level) const {
  if (!(level > 0.0)) return 0;  // no rank is below it (NaN neither)
  if (count == 0) return 1.0 < level ? 1 : 0;
  // rank(p) = p / count rounds monotonically in p: the first p whose rank is not below the level,
  // from an estimate that is off by at most a few positions (and clamped to 0 .. count + 1).
  const double n = double(count);
  auto below = [&](std::uint64_t p) { return double(p) / n < level; };
  const double estimate = std::ceil(std::clamp(level, 0.0, 2.0) * n);
  std::uint64_t p = std::uint64_t(std::clamp(estimate, 0.0, n + 1.0));
  while (p > 0 && !below(p - 1)) --p;
  while (p <= count && below(p)) ++p;
  return p;
}

ThinningOrder thinningOrder(const Volume& field, std::span<const std::uint8_t> inside,
                            double surfaceFraction) {
  // The tie key has 3 bits per bit of the largest axis: 30 bits up to 1024 voxels per axis.
  const auto& dims = field.dims();
  const bool compact = std::max({dims[0], dims[1], dims[2]}) <= 1024 &&
                       field.grid().voxelCount() <= std::numeric_limits<std::uint32_t>::max();
  return compact ? thinningOrderWith<CompactVoxel>(field, inside, surfaceFraction)
                 : thinningOrderWith<WideVoxel>(field, inside, surfaceFraction);
}

}  // namespace idvr::fast
