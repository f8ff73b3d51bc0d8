// Per-target compilation, as kernels.cpp. This file must be compiled with -ffp-contract=off
// (fast/CMakeLists.txt): the positions are the reference's, rounding for rounding.
#include "walk_kernels.hpp"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "walk_kernels.cpp"
#include <hwy/foreach_target.h>  // must come before highway.h

#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace idvr {
namespace fast {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

void NearestVoxelsInCellImpl(const CellRunQuery& q, long k0, int dir, int count,
                             std::int32_t* local) {
  const hn::ScalableTag<double> d;
  const hn::Rebind<std::int32_t, decltype(d)> d32;
  const std::size_t N = hn::Lanes(d);
  const auto half = hn::Set(d, 0.5), dt = hn::Set(d, q.dt);
  const auto step = hn::Iota(d, 0.0) * hn::Set(d, double(dir));
  const double weight[3] = {1.0, 8.0, 64.0};
  HWY_ALIGN std::int32_t lanes[hn::MaxLanes(d32)];
  for (int j = 0; j < count; j += int(N)) {
    // k is an integer below 2^53: exact in double, as double(k) in the scalar walk.
    const auto k = hn::Set(d, double(k0 + long(dir) * j)) + step;
    const auto t = k * dt;
    auto inCell = hn::Ne(half, half);  // all false, then all true below
    inCell = hn::Not(inCell);
    auto index = hn::Zero(d);
    for (int a = 0; a < 3; ++a) {
      // u + ½, whose floor is the nearest voxel index along the axis (NaN fails both tests).
      const auto shifted = (hn::Set(d, q.origin[a]) + t * hn::Set(d, q.direction[a])) + half;
      const auto low = hn::Set(d, q.low[a]);
      inCell = hn::And(inCell, hn::And(shifted >= low, shifted < hn::Set(d, q.high[a])));
      index = index + (hn::Floor(shifted) - low) * hn::Set(d, weight[a]);
    }
    index = hn::IfThenElse(inCell, index, hn::Set(d, -1.0));
    hn::Store(hn::DemoteTo(d32, index), d32, lanes);
    for (std::size_t i = 0; i < N && j + int(i) < count; ++i) local[j + int(i)] = lanes[i];
    // The points in the cell are a prefix of the run (each axis' voxel is monotone in k).
    if (!hn::AllTrue(d, inCell)) return;
  }
}

int DrawnSamplesImpl(const DrawnQuery& q, long k0, int count, std::int64_t* drawn) {
  const hn::ScalableTag<double> d;
  const hn::RebindToSigned<decltype(d)> di;
  const hn::Rebind<std::int32_t, decltype(d)> d32;
  const int N = int(hn::Lanes(d));
  const auto half = hn::Set(d, 0.5), dt = hn::Set(d, q.dt), level = hn::Set(d, q.level);
  const auto period = hn::Set(d, q.period), perPeriod = hn::Set(d, 1.0 / q.period);
  int written = 0;
  for (int j = 0; j < count; j += N) {
    // k is an integer below 2^53: exact in double, as double(k) in the scalar renderer.
    const auto t = (hn::Set(d, double(k0 + j)) + hn::Iota(d, 0.0)) * dt;
    hn::Vec<decltype(d)> voxel[3];
    for (int a = 0; a < 3; ++a)  // floor(u + ½) is the scalar truncation: u + ½ >= 0 in the grid
      voxel[a] = hn::Floor((hn::Set(d, q.origin[a]) + t * hn::Set(d, q.direction[a])) + half);
    hn::Vec<decltype(d)> index;
    const bool thinning = q.positions != nullptr;
    if (thinning) {
      index = voxel[0] + hn::Set(d, q.nx) * (voxel[1] + hn::Set(d, q.ny) * voxel[2]);
    } else {
      // v mod P = v − P·floor((v + ½)·(1/P)), exact for these non-negative integers v below
      // 2^51: (v + ½)/P lies at least ½/P from an integer, and the product's two roundings move
      // it by less than (v + ½)/P · 2^-52. A multiplication, where v / P was a division per axis
      // (a fifth of the function's time on AVX2).
      for (int a = 0; a < 3; ++a)
        voxel[a] = voxel[a] - period * hn::Floor((voxel[a] + half) * perPeriod);
      index = voxel[0] + period * (voxel[1] + period * voxel[2]);
    }
    const auto inRun = hn::FirstN(d, std::size_t(count - j));
    // The index as int64. Below AVX-512 through int32 where it fits: AVX2 converts double to
    // int32 in one instruction and to int64 in about twenty (AVX-512 in one).
#if HWY_TARGET <= HWY_AVX3
    (void)d32;
    const auto wide = hn::ConvertTo(di, index);
#else
    const auto wide = hn::AllTrue(d, index < hn::Set(d, 2147483648.0))
                          ? hn::PromoteTo(di, hn::DemoteTo(d32, index))
                          : hn::ConvertTo(di, index);
#endif
    // Lanes past the run read entry 0, which exists.
    const auto safe = hn::IfThenElseZero(hn::RebindMask(di, inRun), wide);
    hn::Mask<decltype(d)> below;
    if (thinning) {
      // No 32-bit gather with 64-bit indices: 8 bytes from the entry's byte offset (the entry
      // and the next, or the slack after the last), of which the low 4 are the entry (x86 and
      // every other target Highway builds here is little-endian).
      static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__);
      const auto pair = hn::GatherOffset(di, reinterpret_cast<const std::int64_t*>(q.positions),
                                         hn::ShiftLeft<2>(safe));
      const auto position = hn::And(pair, hn::Set(di, std::int64_t(0xffffffff)));
      below = hn::RebindMask(d, hn::Lt(position, hn::Set(di, q.bound)));
    } else {
      below = hn::Lt(hn::GatherIndex(d, q.thresholds, safe), level);
    }
    const auto isDrawn = hn::And(inRun, below);
#if HWY_TARGET <= HWY_AVX3
    const auto k = hn::Set(di, std::int64_t(k0 + j)) + hn::Iota(di, 0);
    written += int(hn::CompressStore(k, hn::RebindMask(di, isDrawn), di, drawn + written));
#else
    // Highway 1.0.3's Compress of 64-bit lanes below AVX-512 builds its 512-byte index table on
    // the stack in every call (GCC 12 emits a `rep movsq` per vector, about a fifth of this
    // function's time on AVX2). The drawn lanes' k by the mask's bits instead, without branches:
    // every lane writes its k at the next free place, and only a drawn one moves that place on
    // (the caller's buffer has room for the N − 1 writes past the run, as for CompressStore).
    std::uint8_t bits[(hn::MaxLanes(d) + 7) / 8] = {};
    hn::StoreMaskBits(d, isDrawn, bits);
    for (int i = 0; i < N; ++i) {
      drawn[written] = std::int64_t(k0 + j + i);
      written += (bits[i >> 3] >> (i & 7)) & 1;
    }
#endif
  }
  return written;
}

// The cell indices of LiveSamplesImpl's points relative to the box's first cell, as Index
// (int32_t where the box has fewer than 2^31 cells: AVX2 converts double to int32 in one
// instruction and to int64 in about twenty).
template <typename Index>
void LiveCellIndices(const LiveQuery& q, long k0, int count, Index* cellIndex) {
  const hn::ScalableTag<double> d;
  const hn::Rebind<Index, decltype(d)> di;
  const hn::Rebind<float, decltype(d)> df;
  const int N = int(hn::Lanes(d));
  const auto dt = hn::Set(d, q.dt);
  // The box's first cell as an index offset: exact in double, as every integer below.
  const double first = q.lo[0] + q.cells[0] * (q.lo[1] + q.cells[1] * q.lo[2]);
  for (int j = 0; j < count; j += N) {
    // k is an integer below 2^53: exact in double, as double(k) in the scalar renderer.
    const auto t = (hn::Set(d, double(k0 + j)) + hn::Iota(d, 0.0)) * dt;
    hn::Vec<decltype(d)> cell[3];
    for (int a = 0; a < 3; ++a) {
      // The position as phase A hands it to the kernel (rounded to float), then the kernel's
      // clamp and low corner (Trilinear in kernels.cpp), which inside the box are its faces.
      auto u = hn::Set(d, q.origin[a]) + t * hn::Set(d, q.direction[a]);
      u = hn::PromoteTo(d, hn::DemoteTo(df, u));
      cell[a] = hn::Min(hn::Max(hn::Floor(u), hn::Set(d, q.lo[a])), hn::Set(d, q.hi[a]));
    }
    const auto index =
        (cell[0] + hn::Set(d, q.cells[0]) * (cell[1] + hn::Set(d, q.cells[1]) * cell[2])) -
        hn::Set(d, first);
    if constexpr (sizeof(Index) == 8)
      hn::StoreU(hn::ConvertTo(di, index), di, cellIndex + j);
    else
      hn::StoreU(hn::DemoteTo(di, index), di, cellIndex + j);
  }
}

std::uint64_t LiveSamplesImpl(const LiveQuery& q, long k0, int count) {
  constexpr std::size_t kSlack = hn::MaxLanes(hn::ScalableTag<double>());
  // The bits by scalar loads: a ray's consecutive points mostly share a word, which the loads
  // find in L1, where a gather per vector cost more (docs/fast.md, "Performance").
  auto gather = [&](const auto* cellIndex) {
    std::uint64_t live = 0;
    for (int j = 0; j < count; ++j) {
      const std::int64_t i = cellIndex[j];
      live |= ((q.bits[i >> 6] >> (i & 63)) & 1u) << j;
    }
    return live;
  };
  const double boxCells = q.cells[0] * q.cells[1] * (q.hi[2] - q.lo[2] + 1.0);
  if (boxCells < 2147483648.0) {
    HWY_ALIGN std::int32_t cellIndex[64 + kSlack];
    LiveCellIndices(q, k0, count, cellIndex);
    return gather(cellIndex);
  }
  HWY_ALIGN std::int64_t cellIndex[64 + kSlack];
  LiveCellIndices(q, k0, count, cellIndex);
  return gather(cellIndex);
}

void SamplePositionsImpl(const double* origin, const double* direction, double dt, long k0,
                         int count, float* x, float* y, float* z) {
  const hn::ScalableTag<double> d;
  const hn::Rebind<float, decltype(d)> df;
  const int N = int(hn::Lanes(d));
  const auto step = hn::Set(d, dt);
  float* out[3] = {x, y, z};
  const hn::Vec<decltype(d)> o[3] = {hn::Set(d, origin[0]), hn::Set(d, origin[1]),
                                     hn::Set(d, origin[2])};
  const hn::Vec<decltype(d)> dir[3] = {hn::Set(d, direction[0]), hn::Set(d, direction[1]),
                                       hn::Set(d, direction[2])};
  for (int j = 0; j < count; j += N) {
    // k is an integer below 2^53: exact in double, as double(k) in LatticeRay::t.
    const auto t = (hn::Set(d, double(k0 + j)) + hn::Iota(d, 0.0)) * step;
    for (int a = 0; a < 3; ++a) hn::StoreU(hn::DemoteTo(df, o[a] + t * dir[a]), df, out[a] + j);
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace fast
}  // namespace idvr
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace idvr::fast {

HWY_EXPORT(NearestVoxelsInCellImpl);
HWY_EXPORT(DrawnSamplesImpl);
HWY_EXPORT(LiveSamplesImpl);
HWY_EXPORT(SamplePositionsImpl);

void samplePositions(const double origin[3], const double direction[3], double dt, long k0,
                     int count, float* x, float* y, float* z) {
  HWY_DYNAMIC_DISPATCH(SamplePositionsImpl)(origin, direction, dt, k0, count, x, y, z);
}

std::uint64_t liveSamples(const LiveQuery& query, long k0, int count) {
  return HWY_DYNAMIC_DISPATCH(LiveSamplesImpl)(query, k0, count);
}

int drawnSamples(const DrawnQuery& query, long k0, int count, std::int64_t* drawn) {
  return HWY_DYNAMIC_DISPATCH(DrawnSamplesImpl)(query, k0, count, drawn);
}

void nearestVoxelsInCell(const CellRunQuery& query, long k0, int dir, int count,
                         std::int32_t* local) {
  HWY_DYNAMIC_DISPATCH(NearestVoxelsInCellImpl)(query, k0, dir, count, local);
}

}  // namespace idvr::fast
#endif
