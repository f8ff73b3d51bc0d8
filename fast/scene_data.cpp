#include "scene_data.hpp"
#include "idvr/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>
#include <memory>
#include <type_traits>

#include <tbb/parallel_for.h>

#include "idvr/frame.hpp"
#include "idvr/region_mesh.hpp"
#include "lattice_walk.hpp"
#include "sparseness.hpp"

namespace idvr::fast {

std::array<int, 3> macrocellCounts(const std::array<int, 3>& dims) {
  const int cell = 1 << kMacrocellShift;
  return {(dims[0] + cell - 1) / cell, (dims[1] + cell - 1) / cell, (dims[2] + cell - 1) / cell};
}

namespace {

// The min and max of every macrocell's voxels plus one voxel on each side, in two separable
// stages per z slab of cells: each row's stretch of 10 voxels per cell column, then each cell's
// 10 x 10 of those (a tenth of the reads of visiting every cell's 10^3 voxels). Min and max of
// voxels are exact, and converting to float keeps their order, so the order of the visits
// changes no result (but the sign of a zero, which no use of the ranges reads).
template <typename T>
void cellRanges(const T* data, const std::array<int, 3>& n, FieldData& f) {
  const int side = 1 << kMacrocellShift;
  const auto& cells = f.cells;
  const std::size_t nx = std::size_t(n[0]), ny = std::size_t(n[1]);
  auto span = [&](int c, int a) {
    return std::pair{std::max(0, c * side - 1), std::min(n[a] - 1, c * side + side)};
  };
  parallelFor(0, cells[2], [&](int cz) {
    const auto [k0, k1] = span(cz, 2);
    const std::size_t slices = std::size_t(k1 - k0 + 1), columns = std::size_t(cells[0]);
    // rowMin[c + columns * (j + ny * (k - k0))]: row (j, k)'s stretch for cell column c.
    std::vector<T> rowMin(columns * ny * slices), rowMax(rowMin.size());
    for (int k = k0; k <= k1; ++k)
      for (std::size_t j = 0; j < ny; ++j) {
        const T* row = data + nx * (j + ny * std::size_t(k));
        for (int c = 0; c < cells[0]; ++c) {
          const auto [i0, i1] = span(c, 0);
          T mn = row[i0], mx = row[i0];
          for (int i = i0 + 1; i <= i1; ++i) {
            mn = std::min(mn, row[i]);
            mx = std::max(mx, row[i]);
          }
          const std::size_t r = std::size_t(c) + columns * (j + ny * std::size_t(k - k0));
          rowMin[r] = mn;
          rowMax[r] = mx;
        }
      }
    for (int cy = 0; cy < cells[1]; ++cy) {
      const auto [j0, j1] = span(cy, 1);
      for (int cx = 0; cx < cells[0]; ++cx) {
        T mn = rowMin[std::size_t(cx) + columns * std::size_t(j0)],
          mx = rowMax[std::size_t(cx) + columns * std::size_t(j0)];
        for (std::size_t k = 0; k < slices; ++k)
          for (int j = j0; j <= j1; ++j) {
            const std::size_t r = std::size_t(cx) + columns * (std::size_t(j) + ny * k);
            mn = std::min(mn, rowMin[r]);
            mx = std::max(mx, rowMax[r]);
          }
        const std::size_t index =
            std::size_t(cx) +
            std::size_t(cells[0]) * (std::size_t(cy) + std::size_t(cells[1]) * std::size_t(cz));
        f.cellMin[index] = float(mn);
        f.cellMax[index] = float(mx);
      }
    }
  });
}

}  // namespace

FieldData makeFieldData(const Volume& volume) {
  FieldData f;
  const auto& n = volume.dims();
  // The volume's own voxels: it keeps Volume::kReadSlack zero bytes after the last one for the
  // kernel's 32-bit gathers. The scene (and so the volume) outlives the renderer's use of it.
  static_assert(Volume::kReadSlack >= 3);
  f.view.bytes = volume.data<std::uint8_t>();
  f.shadingFade = shadingFadeGradient(volume);
  switch (volume.type()) {
    case VoxelType::UInt8: f.view.type = FieldView::kUInt8; break;
    case VoxelType::Int16: f.view.type = FieldView::kInt16; break;
    case VoxelType::UInt16: f.view.type = FieldView::kUInt16; break;
    case VoxelType::Float32: f.view.type = FieldView::kFloat32; break;
  }
  const std::int32_t stride[3] = {1, n[0], n[0] * n[1]};
  for (int a = 0; a < 3; ++a) {
    f.view.dims[a] = n[a];
    f.view.step[a] = n[a] > 1 ? stride[a] : 0;
  }

  f.cells = macrocellCounts(n);
  const std::size_t cellCount = std::size_t(f.cells[0]) * f.cells[1] * f.cells[2];
  f.cellMin.assign(cellCount, 0.0f);
  f.cellMax.assign(cellCount, 0.0f);
  switch (volume.type()) {
    case VoxelType::UInt8: cellRanges(volume.data<std::uint8_t>(), n, f); break;
    case VoxelType::Int16: cellRanges(volume.data<std::int16_t>(), n, f); break;
    case VoxelType::UInt16: cellRanges(volume.data<std::uint16_t>(), n, f); break;
    case VoxelType::Float32: cellRanges(volume.data<float>(), n, f); break;
  }
  return f;
}

TransferData makeTransferData(const TransferFunction& tf) {
  TransferData t;
  for (const ControlPoint& p : tf.points()) {
    t.values.push_back(p.value);
    for (int c = 0; c < 4; ++c) t.rgba[c].push_back(p.rgba[c]);
  }
  t.table.count = int(t.values.size());
  if (t.values.size() >= 2) {
    // Bin b covers [origin + b/scale, origin + (b+1)/scale). Its start index is the number of
    // points at or below the lower edge of bin b - 1: a value that float rounding puts one bin
    // too high still starts at or below its segment, and the kernel only searches upwards.
    const int bins = 1024;
    const double lo = t.values.front(), hi = t.values.back();
    t.table.bins = bins;
    t.table.binOrigin = float(lo);
    t.table.binScale = float(bins / (hi - lo));
    t.binStart.resize(bins);
    for (int b = 0; b < bins; ++b) {
      const double edge = lo + (hi - lo) * double(std::max(0, b - 1)) / bins;
      int count = 0;
      while (count < int(t.values.size()) && double(t.values[count]) <= edge) ++count;
      t.binStart[b] = std::clamp(count, 1, int(t.values.size()) - 1);
    }
    t.table.binStart = t.binStart.data();
  }
  const int count = int(t.values.size());
  if (count >= 2 && count <= kMaxLanes) {
    t.lanes.resize(5 * std::size_t(kMaxLanes));
    for (int j = 0; j < kMaxLanes; ++j) {
      const int from = std::min(j, count - 1);
      t.lanes[std::size_t(j)] = t.values[std::size_t(from)];
      for (int c = 0; c < 4; ++c)
        t.lanes[std::size_t(1 + c) * kMaxLanes + j] = t.rgba[c][std::size_t(from)];
    }
    t.table.lanes = t.lanes.data();
  }
  t.table.values = t.values.data();
  for (int c = 0; c < 4; ++c) t.table.rgba[c] = t.rgba[c].data();
  return t;
}

const OwnerVolume& StepCache::owners(int step, const std::vector<int>& priority) {
  std::lock_guard lock(mutex_);
  if (auto it = owners_.find(step); it != owners_.end()) return it->second;
  const auto n = scene_.grid().dims;
  const auto cells = macrocellCounts(n);
  const int side = 1 << kMacrocellShift;
  // The voxel-region objects in the order they are written, lowest priority first, so that
  // higher-priority objects overwrite; proxies own no voxels here. Null: the rest region.
  std::vector<int> order;
  std::vector<std::unique_ptr<RegionMembership>> members;
  for (auto it = priority.rbegin(); it != priority.rend(); ++it) {
    const Region& region = scene_.objects[*it].region;
    if (std::holds_alternative<ProxyRegion>(region)) continue;
    order.push_back(*it);
    members.push_back(std::holds_alternative<RestRegion>(region)
                          ? nullptr
                          : std::make_unique<RegionMembership>(scene_, region, step));
  }
  // A layer of cells at a time (OwnerVolume::build): its 8 z slices' memberships, then its
  // owners. A row (j, k) of voxels is runs of 8 in brick order, 512 apart: the row's first
  // voxel's brick index plus (i >> 3) * 512 + (i & 7).
  const std::size_t slice = std::size_t(n[0]) * std::size_t(n[1]);
  auto fill = [&](int cz, auto* layer) {
    using Owner = std::remove_pointer_t<decltype(layer)>;
    const int k0 = cz * side, k1 = std::min(n[2], k0 + side);
    const std::size_t base = brickedIndex(cells, {0, 0, k0});
    std::vector<std::uint8_t> inside(slice * std::size_t(k1 - k0));
    for (std::size_t m = 0; m < order.size(); ++m) {
      if (members[m]) members[m]->decide(k0, k1, inside.data());
      const Owner id = Owner(order[m]);
      for (int k = k0; k < k1; ++k)
        for (int j = 0; j < n[1]; ++j) {
          Owner* row = layer + (brickedIndex(cells, {0, j, k}) - base);
          const std::uint8_t* in =
              members[m] ? inside.data() + slice * std::size_t(k - k0) + std::size_t(n[0]) * j
                         : nullptr;
          for (int i = 0; i < n[0]; ++i)
            if (!in || in[i]) row[std::size_t(i >> 3) * 512 + std::size_t(i & 7)] = id;
        }
    }
  };
  OwnerVolume owner =
      scene_.objects.size() < 0xff
          ? OwnerVolume::build(n, OwnerVolume::LayerFill<std::uint8_t>(
                                      [&](int cz, std::uint8_t* layer) { fill(cz, layer); }))
          : OwnerVolume::build(n, OwnerVolume::LayerFill<std::uint16_t>(
                                      [&](int cz, std::uint16_t* layer) { fill(cz, layer); }));
  return owners_.emplace(step, std::move(owner)).first->second;
}

const std::vector<std::uint16_t>& StepCache::cellOwners(int step,
                                                        const std::vector<int>& priority) {
  const OwnerVolume& owner = owners(step, priority);
  std::lock_guard lock(mutex_);
  if (auto it = cellOwners_.find(step); it != cellOwners_.end()) return it->second;
  std::vector<std::uint16_t> result(owner.cellCount());
  for (std::size_t c = 0; c < result.size(); ++c) result[c] = owner.cellOwner(c);
  return cellOwners_.emplace(step, std::move(result)).first->second;
}

const std::vector<CellBox>& StepCache::ownerBoxes(int step, const std::vector<int>& priority) {
  const OwnerVolume& owner = owners(step, priority);
  const std::vector<std::uint16_t>& cellOwner = cellOwners(step, priority);
  std::lock_guard lock(mutex_);
  if (auto it = ownerBoxes_.find(step); it != ownerBoxes_.end()) return it->second;
  const std::size_t objects = scene_.objects.size();
  const auto cells = macrocellCounts(scene_.grid().dims);
  // Per z slab of cells, then joined in slab order (so each list is ascending): a mixed cell's
  // owners are read from its 512 voxels (the padding of partial cells holds "no owner").
  std::vector<std::vector<std::vector<std::uint32_t>>> slabs(
      static_cast<std::size_t>(cells[2]), std::vector<std::vector<std::uint32_t>>(objects));
  parallelFor(0, cells[2], [&](int cz) {
    std::vector<std::vector<std::uint32_t>>& owned = slabs[std::size_t(cz)];
    std::vector<std::uint8_t> present(objects, 0);
    for (int cy = 0; cy < cells[1]; ++cy)
      for (int cx = 0; cx < cells[0]; ++cx) {
        const std::size_t c =
            std::size_t(cx) + std::size_t(cells[0]) * (cy + std::size_t(cells[1]) * cz);
        const std::uint16_t single = cellOwner[c];
        if (single == kNoOwner) continue;
        if (single != kMixedCell) {
          owned[single].push_back(std::uint32_t(c));
          continue;
        }
        std::fill(present.begin(), present.end(), 0);
        for (std::size_t v = c * 512; v < (c + 1) * 512; ++v) {
          const std::uint16_t o = owner.at(v);
          if (o != kNoOwner && !present[o]) {
            present[o] = 1;
            owned[o].push_back(std::uint32_t(c));
          }
        }
      }
  });
  std::vector<CellBox> result(objects);
  for (std::size_t o = 0; o < objects; ++o) {
    CellBox& r = result[o];
    for (const auto& owned : slabs) r.cells.insert(r.cells.end(), owned[o].begin(), owned[o].end());
    r.any = !r.cells.empty();
    for (const std::uint32_t c : r.cells) {
      const std::array<int, 3> at{int(c % std::uint32_t(cells[0])),
                                  int(c / std::uint32_t(cells[0]) % std::uint32_t(cells[1])),
                                  int(c / std::uint32_t(cells[0] * cells[1]))};
      for (int a = 0; a < 3; ++a) {
        r.lo[a] = c == r.cells.front() ? at[a] : std::min(r.lo[a], at[a]);
        r.hi[a] = c == r.cells.front() ? at[a] : std::max(r.hi[a], at[a]);
      }
    }
  }
  return ownerBoxes_.emplace(step, std::move(result)).first->second;
}

const std::vector<std::uint16_t>& StepCache::keptCellOwners(int step,
                                                            const std::vector<int>& priority,
                                                            const std::vector<std::uint8_t>& keep) {
  const OwnerVolume& owner = owners(step, priority);
  const std::vector<std::uint16_t>& cells = cellOwners(step, priority);
  std::lock_guard lock(mutex_);
  const auto key = std::pair{step, keep};
  if (auto it = keptCellOwners_.find(key); it != keptCellOwners_.end()) return it->second;
  auto kept = [&](std::uint16_t o) { return o == kNoOwner || keep[o] ? o : kNoOwner; };
  const auto n = scene_.grid().dims;
  const auto count = macrocellCounts(n);
  const int side = 1 << kMacrocellShift;
  std::vector<std::uint16_t> result(cells.size());
  parallelFor(0, count[2], [&](int cz) {
    for (int cy = 0; cy < count[1]; ++cy)
      for (int cx = 0; cx < count[0]; ++cx) {
        const std::size_t c =
            std::size_t(cx) + std::size_t(count[0]) * (cy + std::size_t(count[1]) * cz);
        if (cells[c] != kMixedCell) {
          result[c] = kept(cells[c]);
          continue;
        }
        // A mixed cell: decide again over its voxels with the dropped owners removed.
        int verdict = -1;
        for (int k = cz * side; k < std::min(n[2], (cz + 1) * side) && verdict != kMixedCell; ++k)
          for (int j = cy * side; j < std::min(n[1], (cy + 1) * side) && verdict != kMixedCell;
               ++j) {
            for (int i = cx * side; i < std::min(n[0], (cx + 1) * side); ++i) {
              const int o = kept(owner.at(brickedIndex(count, {i, j, k})));
              if (verdict < 0) verdict = o;
              if (o != verdict) {
                verdict = kMixedCell;
                break;
              }
            }
          }
        result[c] = std::uint16_t(verdict);
      }
  });
  return keptCellOwners_.emplace(key, std::move(result)).first->second;
}

const std::vector<std::uint8_t>& StepCache::contributes(int object, int step,
                                                        const FieldData& field) {
  std::lock_guard lock(mutex_);
  const auto key = std::pair{object, step};
  if (auto it = contributes_.find(key); it != contributes_.end()) return it->second;
  const TransferFunction& tf = scene_.objects[object].appearance.transferFunction;
  std::vector<std::uint8_t> bits(field.cellMin.size(), 0);
  for (std::size_t c = 0; c < bits.size(); ++c) {
    // Widened by a few float ulps: the kernel's float trilinear may round just past the corner
    // values, and a skipped sample must be one whose opacity is exactly zero.
    const float lo = field.cellMin[c], hi = field.cellMax[c];
    const float margin = 4e-6f * std::max(std::fabs(lo), std::fabs(hi)) + 1e-30f;
    bits[c] = tf.maxOpacity(lo - margin, hi + margin) > 0.0f ? 1 : 0;
  }
  return contributes_.emplace(key, std::move(bits)).first->second;
}

namespace {

// Where a transfer function's opacity is exactly 0: the spans between consecutive control points
// of opacity 0 (linear between them, so 0 throughout, in float too: 0 + t·(0 − 0)), joined where
// they meet, and open to infinity past an end point of opacity 0 (the function is clamped there).
std::vector<std::pair<float, float>> zeroOpacitySpans(const TransferFunction& tf) {
  constexpr float inf = std::numeric_limits<float>::infinity();
  const std::vector<ControlPoint>& p = tf.points();
  std::vector<std::pair<float, float>> spans;
  for (std::size_t i = 0; i < p.size();) {
    if (p[i].rgba.a != 0.0f) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < p.size() && p[j + 1].rgba.a == 0.0f) ++j;
    spans.emplace_back(i == 0 ? -inf : p[i].value, j + 1 == p.size() ? inf : p[j].value);
    i = j + 1;
  }
  return spans;
}

// 1 + the index of the zero-opacity span that holds `value` widened by `margin` on both
// sides, 0 when none does.
std::uint8_t spanId(float value, const std::vector<std::pair<float, float>>& spans, float margin) {
  for (std::size_t s = 0; s < spans.size(); ++s)
    if (spans[s].first <= value - margin && value + margin <= spans[s].second)
      return std::uint8_t(s + 1);
  return 0;
}

// spanId of every voxel of slice z (x fastest); integer voxels through `table`, the id of
// every value of the type (indexed by the voxel's bits).
template <typename T>
void spanIds(const FieldView& v, int z, const std::vector<std::pair<float, float>>& spans,
             float margin, const std::vector<std::uint8_t>& table, std::uint8_t* ids) {
  const T* data = reinterpret_cast<const T*>(v.bytes) + std::ptrdiff_t(z) * v.step[2];
  for (int y = 0; y < v.dims[1]; ++y)
    for (int x = 0; x < v.dims[0]; ++x) {
      const T value = data[std::ptrdiff_t(y) * v.step[1] + std::ptrdiff_t(x) * v.step[0]];
      if constexpr (std::is_integral_v<T>)
        *ids++ = table[std::make_unsigned_t<T>(value)];
      else
        *ids++ = spanId(value, spans, margin);
    }
}

template <typename T>
std::vector<std::uint8_t> spanTable(const std::vector<std::pair<float, float>>& spans,
                                    float margin) {
  std::vector<std::uint8_t> table(std::size_t(1) << (8 * sizeof(T)));
  for (std::size_t i = 0; i < table.size(); ++i)
    table[i] = spanId(float(T(std::make_unsigned_t<T>(i))), spans, margin);
  return table;
}

std::vector<std::uint8_t> spanTable(const FieldView& v,
                                    const std::vector<std::pair<float, float>>& spans,
                                    float margin) {
  switch (v.type) {
    case FieldView::kUInt8: return spanTable<std::uint8_t>(spans, margin);
    case FieldView::kInt16: return spanTable<std::int16_t>(spans, margin);
    case FieldView::kUInt16: return spanTable<std::uint16_t>(spans, margin);
    case FieldView::kFloat32: break;
  }
  return {};
}

void spanIds(const FieldView& v, int z, const std::vector<std::pair<float, float>>& spans,
             float margin, const std::vector<std::uint8_t>& table, std::uint8_t* ids) {
  switch (v.type) {
    case FieldView::kUInt8: return spanIds<std::uint8_t>(v, z, spans, margin, table, ids);
    case FieldView::kInt16: return spanIds<std::int16_t>(v, z, spans, margin, table, ids);
    case FieldView::kUInt16: return spanIds<std::uint16_t>(v, z, spans, margin, table, ids);
    case FieldView::kFloat32: return spanIds<float>(v, z, spans, margin, table, ids);
  }
}

// Whether every voxel of the box lo .. hi (inclusive) is exactly +0: its bits are all zero
// (a float -0 is not, as the kernel's arithmetic would carry its sign).
template <typename T>
bool allPositiveZero(const FieldView& v, const std::array<int, 3>& lo,
                     const std::array<int, 3>& hi) {
  const T* voxels = reinterpret_cast<const T*>(v.bytes);
  const std::size_t nx = std::size_t(v.dims[0]), ny = std::size_t(v.dims[1]);
  for (int z = lo[2]; z <= hi[2]; ++z)
    for (int y = lo[1]; y <= hi[1]; ++y) {
      const T* row = voxels + nx * (std::size_t(y) + ny * std::size_t(z));
      for (int x = lo[0]; x <= hi[0]; ++x) {
        const T zero{};
        if (std::memcmp(&row[x], &zero, sizeof(T)) != 0) return false;
      }
    }
  return true;
}

bool allPositiveZero(const FieldView& v, const std::array<int, 3>& lo,
                     const std::array<int, 3>& hi) {
  switch (v.type) {
    case FieldView::kUInt8: return allPositiveZero<std::uint8_t>(v, lo, hi);
    case FieldView::kInt16: return allPositiveZero<std::int16_t>(v, lo, hi);
    case FieldView::kUInt16: return allPositiveZero<std::uint16_t>(v, lo, hi);
    case FieldView::kFloat32: return allPositiveZero<float>(v, lo, hi);
  }
  return false;
}

// SampleBits::allLive from the bits: a sample whose nearest voxel lies in macrocell c uses a
// cell whose low corner is at most one voxel lower (8c - 1 .. 8c + 7 per axis, clamped as the
// kernel clamps it), so a macrocell is all live when those cells' bits are all set; a block of
// a coarser level when all its blocks one level down are.
void markAllLive(SampleBits& bits, const std::array<int, 3>& n,
                 const std::array<int, 3>& macrocells,
                 const std::vector<std::uint8_t>& contributing) {
  bits.allLive.levels.assign(1, std::vector<std::uint8_t>(contributing.size(), 0));
  bits.allLive.levelDims.assign(1, macrocells);
  auto isSet = [&](std::size_t c) { return (bits.words[c / 64] >> (c % 64) & 1) != 0; };
  parallelFor(0, macrocells[2], [&](int cz) {
    std::array<int, 3> from{}, to{};
    for (int cy = 0; cy < macrocells[1]; ++cy)
      for (int cx = 0; cx < macrocells[0]; ++cx) {
        const std::size_t c =
            std::size_t(cx) + std::size_t(macrocells[0]) * (cy + std::size_t(macrocells[1]) * cz);
        if (!contributing[c]) continue;
        const std::array<int, 3> cell{cx, cy, cz};
        for (int a = 0; a < 3; ++a) {  // box-local cell coordinates
          const int maxBase = std::max(n[a] - 2, 0);
          from[a] = std::clamp((cell[a] << kMacrocellShift) - 1, 0, maxBase) - bits.lo[a];
          to[a] = std::min((cell[a] << kMacrocellShift) + 7, maxBase) - bits.lo[a];
        }
        bool live = true;
        for (int z = from[2]; z <= to[2] && live; ++z)
          for (int y = from[1]; y <= to[1] && live; ++y) {
            const std::size_t row =
                std::size_t(bits.cells[0]) * (std::size_t(y) + std::size_t(bits.cells[1]) * z);
            for (int x = from[0]; x <= to[0] && live; ++x) live = isSet(row + std::size_t(x));
          }
        bits.allLive.levels[0][c] = live;
      }
  });
  bits.allLive.addCoarserLevels();
}

}  // namespace

void BlockMarks::addCoarserLevels() {
  while (std::max({levelDims.back()[0], levelDims.back()[1], levelDims.back()[2]}) > 1) {
    const auto fine = levelDims.back();
    const std::array<int, 3> coarse{(fine[0] + 1) / 2, (fine[1] + 1) / 2, (fine[2] + 1) / 2};
    const std::vector<std::uint8_t>& below = levels.back();
    std::vector<std::uint8_t> level(std::size_t(coarse[0]) * coarse[1] * coarse[2], 1);
    for (int z = 0; z < fine[2]; ++z)
      for (int y = 0; y < fine[1]; ++y)
        for (int x = 0; x < fine[0]; ++x) {
          std::uint8_t& block = level[std::size_t(x / 2) +
                                      std::size_t(coarse[0]) *
                                          (std::size_t(y / 2) + std::size_t(coarse[1]) * (z / 2))];
          block &= below[std::size_t(x) + std::size_t(fine[0]) * (y + std::size_t(fine[1]) * z)];
        }
    levels.push_back(std::move(level));
    levelDims.push_back(coarse);
  }
}

bool opacityZeroAtZero(const TransferFunction& tf) {
  if (tf.points().empty()) return true;
  for (const auto& [lo, hi] : zeroOpacitySpans(tf))
    if (lo <= 0.0f && 0.0f <= hi) return true;
  return false;
}

const ZeroBlocks& StepCache::zeroBlocks(int volume, int step, const FieldData& field) {
  std::lock_guard lock(mutex_);
  const auto key = std::make_pair(volume, step);
  if (auto it = zeroBlocks_.find(key); it != zeroBlocks_.end()) return it->second;
  ZeroBlocks result;
  const std::array<int, 3> cells = field.cells;
  const auto& n = field.view.dims;
  result.levels.assign(1, std::vector<std::uint8_t>(std::size_t(cells[0]) * cells[1] * cells[2]));
  result.levelDims.assign(1, cells);
  // A sample whose nearest voxel lies in macrocell c has its trilinear low corner in
  // 8c - 1 .. 8c + 7 (as SampleBits'), and its central differences read one voxel beyond the
  // corners on either side.
  parallelFor(0, cells[2], [&](int cz) {
    for (int cy = 0; cy < cells[1]; ++cy)
      for (int cx = 0; cx < cells[0]; ++cx) {
        const std::array<int, 3> cell{cx, cy, cz};
        std::array<int, 3> lo{}, hi{};
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::max((cell[a] << kMacrocellShift) - 2, 0);
          hi[a] = std::min((cell[a] << kMacrocellShift) + 9, n[a] - 1);
        }
        result.levels[0]
                     [std::size_t(cx) + std::size_t(cells[0]) * (cy + std::size_t(cells[1]) * cz)] =
            allPositiveZero(field.view, lo, hi) ? 1 : 0;
      }
  });
  result.addCoarserLevels();
  return zeroBlocks_.emplace(key, std::move(result)).first->second;
}

const SampleBits& StepCache::sampleBits(int step, const std::vector<Covered>& objects) {
  std::lock_guard lock(mutex_);
  if (auto it = sampleBits_.find(step); it != sampleBits_.end()) return it->second;
  SampleBits result;
  const auto n = scene_.grid().dims;
  const auto macrocells = macrocellCounts(n);
  // A sample whose nearest voxel lies in macrocell c (voxels 8c .. 8c + 7) has its trilinear
  // cell's low corner one voxel lower at most: the box of those cells over the contributing
  // macrocells.
  std::array<int, 3> lo{n[0], n[1], n[2]}, hi{-1, -1, -1};
  std::vector<std::uint8_t> contributing(
      std::size_t(macrocells[0]) * macrocells[1] * std::size_t(macrocells[2]), 0);
  for (int cz = 0; cz < macrocells[2]; ++cz)
    for (int cy = 0; cy < macrocells[1]; ++cy)
      for (int cx = 0; cx < macrocells[0]; ++cx) {
        const std::size_t c =
            std::size_t(cx) + std::size_t(macrocells[0]) * (cy + std::size_t(macrocells[1]) * cz);
        contributing[c] = std::any_of(objects.begin(), objects.end(),
                                      [&](const Covered& o) { return (*o.contributes)[c] != 0; });
        if (!contributing[c]) continue;
        const std::array<int, 3> cell{cx, cy, cz};
        for (int a = 0; a < 3; ++a) {
          const int maxBase = std::max(n[a] - 2, 0);
          lo[a] = std::min(lo[a], std::clamp((cell[a] << kMacrocellShift) - 1, 0, maxBase));
          hi[a] = std::max(hi[a], std::min((cell[a] << kMacrocellShift) + 7, maxBase));
        }
      }
  if (hi[0] < 0) lo = hi = {0, 0, 0};  // nothing contributes: no sample is ever tested
  for (int a = 0; a < 3; ++a) {
    result.lo[a] = lo[a];
    result.cells[a] = hi[a] - lo[a] + 1;
  }
  const std::size_t cellCount =
      std::size_t(result.cells[0]) * result.cells[1] * std::size_t(result.cells[2]);
  result.words.assign((cellCount + 63) / 64, 0);
  struct Part {
    const FieldView* view;
    std::vector<std::pair<float, float>> spans;
    float margin;
    std::vector<std::uint8_t> table;  // integer voxels: the span id of every value
  };
  std::vector<Part> parts;
  for (const Covered& covered : objects) {
    const FieldData* field = covered.field;
    Part part{&field->view,
              zeroOpacitySpans(scene_.objects[covered.object].appearance.transferFunction),
              0,
              {}};
    // An object with no zero-opacity span keeps every cell live (the caller leaves such objects
    // out); more spans than a byte can name, the same.
    if (part.spans.empty() || part.spans.size() > 254) {
      std::fill(result.words.begin(), result.words.end(), ~std::uint64_t(0));
      markAllLive(result, n, macrocells, contributing);
      return sampleBits_.emplace(step, std::move(result)).first->second;
    }
    // The kernel's float trilinear may round a few ulps past the values it interpolates (as
    // `contributes`, but over the field's largest magnitude: the same margin for every voxel).
    float largest = 0.0f;
    for (std::size_t c = 0; c < field->cellMin.size(); ++c)
      largest = std::max({largest, std::fabs(field->cellMin[c]), std::fabs(field->cellMax[c])});
    part.margin = 4e-6f * largest + 1e-30f;
    part.table = spanTable(field->view, part.spans, part.margin);
    parts.push_back(std::move(part));
  }
  const std::size_t slice = std::size_t(n[0]) * n[1];
  // Cell (x, y, z) interpolates voxels x .. x + 1, y .. y + 1, z .. z + 1 (one voxel on an axis
  // of one). It stays clear only when, for every part, all eight lie in one zero span.
  // Runs of planes per task, so that each slice's span ids serve the planes below and above it
  // (computed once per slice and run, not twice).
  auto idsOf = [&](int z, std::vector<std::uint8_t>& ids) {
    for (std::size_t p = 0; p < parts.size(); ++p) {
      const Part& part = parts[p];
      spanIds(*part.view, z, part.spans, part.margin, part.table, ids.data() + p * slice);
    }
  };
  parallelForRange(
      tbb::blocked_range<int>(0, result.cells[2], 8), [&](const tbb::blocked_range<int>& planes) {
        std::vector<std::uint8_t> lower(parts.size() * slice), upper(lower.size());
        std::vector<std::uint8_t> rowLive(std::size_t(result.cells[0]));
        // Voxel x + 1 of cell x: the grid's last voxel is never a cell's low corner (the box
        // ends at n - 2), except on an axis of one voxel, whose cells read it twice.
        const int dx = n[0] > 1 ? 1 : 0;
        idsOf(lo[2] + planes.begin(), lower);
        for (int bz = planes.begin(); bz < planes.end(); ++bz) {
          const int z = lo[2] + bz;
          const int z1 = std::min(z + 1, n[2] - 1);
          if (z1 == z)
            upper = lower;
          else
            idsOf(z1, upper);
          std::size_t wordIndex = std::size_t(-1);
          std::uint64_t word = 0;
          auto flush = [&] {
            // Planes of cells share the words at their ends: OR them in atomically.
            if (wordIndex != std::size_t(-1) && word != 0)
              __atomic_fetch_or(&result.words[wordIndex], word, __ATOMIC_RELAXED);
          };
          const int rowCells = result.cells[0];
          for (int by = 0; by < result.cells[1]; ++by) {
            const int y = lo[1] + by, y1 = std::min(y + 1, n[1] - 1);
            // Per cell of the row, branch-free (so that the compiler vectorises it): 1 where for
            // some part the eight voxels do not all lie in one zero span (id 0: in none).
            std::fill(rowLive.begin(), rowLive.end(), std::uint8_t(parts.empty() ? 1 : 0));
            for (std::size_t p = 0; p < parts.size(); ++p) {
              const std::size_t x0 = std::size_t(lo[0]);
              const std::uint8_t* a0 = lower.data() + p * slice + std::size_t(y) * n[0] + x0;
              const std::uint8_t* a1 = lower.data() + p * slice + std::size_t(y1) * n[0] + x0;
              const std::uint8_t* b0 = upper.data() + p * slice + std::size_t(y) * n[0] + x0;
              const std::uint8_t* b1 = upper.data() + p * slice + std::size_t(y1) * n[0] + x0;
              std::uint8_t* live = rowLive.data();
              for (int x = 0; x < rowCells; ++x) {
                const std::uint8_t id = a0[x];
                live[x] |= std::uint8_t((id == 0) | (a0[x + dx] != id) | (a1[x] != id) |
                                        (a1[x + dx] != id) | (b0[x] != id) | (b0[x + dx] != id) |
                                        (b1[x] != id) | (b1[x + dx] != id));
              }
            }
            // The row's cells are c0 .. c0 + rowCells - 1: their bits, a word's share at a time.
            const std::size_t c0 = std::size_t(rowCells) * (by + std::size_t(result.cells[1]) * bz);
            for (int bx = 0; bx < rowCells;) {
              const std::size_t c = c0 + std::size_t(bx);
              const int bit = int(c % 64);
              const int take = std::min(64 - bit, rowCells - bx);
              std::uint64_t bits = 0;
              for (int i = 0; i < take; ++i)
                bits |= std::uint64_t(rowLive[std::size_t(bx + i)]) << i;
              if (bits != 0) {
                if (c / 64 != wordIndex) {
                  flush();
                  wordIndex = c / 64;
                  word = 0;
                }
                word |= bits << bit;
              }
              bx += take;
            }
          }
          flush();
          std::swap(lower, upper);  // the next plane's lower slice is this one's upper
        }
      });
  markAllLive(result, n, macrocells, contributing);
  return sampleBits_.emplace(step, std::move(result)).first->second;
}

const ThinningOrder& StepCache::thinning(int object, int step, const std::vector<int>& priority) {
  std::lock_guard lock(mutex_);
  const auto key = std::pair{object, step};
  if (auto it = thinning_.find(key); it != thinning_.end()) return it->second;
  const Object& obj = scene_.objects[object];
  ThinningOrder order;
  if (obj.appearance.field >= 0) {
    // The voxels whose centres belong to the object under the priority rule, as the reference
    // decides them (regionVoxels, proxies included at the step's time).
    const std::size_t count = scene_.grid().voxelCount();
    const int blocks = int((count + 65535) / 65536);
    auto eachVoxel = [&](const auto& body) {
      parallelFor(0, blocks, [&](int b) {
        const std::size_t end = std::min(count, std::size_t(b + 1) * 65536);
        for (std::size_t v = std::size_t(b) * 65536; v < end; ++v) body(v);
      });
    };
    // What the objects before it in the priority order claim, then its own region less that.
    VoxelFlags claimed(count, 0), owned;
    for (int o : priority) {
      VoxelFlags region = regionVoxels(scene_, scene_.objects[o].region, step);
      if (o == object) {
        eachVoxel([&](std::size_t v) { region[v] = region[v] && !claimed[v]; });
        owned = std::move(region);
        break;
      }
      eachVoxel([&](std::size_t v) { claimed[v] = claimed[v] | region[v]; });
    }
    if (owned.empty()) owned.assign(count, 0);  // not in the priority order: it owns nothing
    order = thinningOrder(scene_.volumes[obj.appearance.field].at(step), owned,
                          obj.sparseness.thinningSurfaceFraction);
  }
  return thinning_.emplace(key, std::move(order)).first->second;
}

template <typename Visit>
void StepCache::forEachStepMap(const Visit& visit) {
  auto step = [](int s) { return s; };
  auto first = [](const auto& key) { return key.first; };
  auto second = [](const auto& key) { return key.second; };
  visit(owners_, step);
  visit(cellOwners_, step);
  visit(ownerBoxes_, step);
  visit(keptCellOwners_, first);
  visit(contributes_, second);
  visit(thinning_, second);
  visit(sampleBits_, step);
  visit(zeroBlocks_, second);
}

void StepCache::retainOnly(const std::vector<int>& keep) {
  std::lock_guard lock(mutex_);
  forEachStepMap([&](auto& map, const auto& stepOf) {
    for (auto it = map.begin(); it != map.end();)
      it = std::find(keep.begin(), keep.end(), stepOf(it->first)) != keep.end() ? std::next(it)
                                                                                : map.erase(it);
  });
}

std::vector<int> StepCache::heldSteps() {
  std::lock_guard lock(mutex_);
  std::vector<int> steps;
  forEachStepMap([&](const auto& map, const auto& stepOf) {
    for (const auto& entry : map) steps.push_back(stepOf(entry.first));
  });
  std::sort(steps.begin(), steps.end());
  steps.erase(std::unique(steps.begin(), steps.end()), steps.end());
  return steps;
}

}  // namespace idvr::fast
