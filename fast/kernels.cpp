// Per-target compilation: this file includes itself once per Highway target (foreach_target.h);
// classifyBatch dispatches to the best target the CPU supports. HWY_COMPILE_ALL_ATTAINABLE
// builds the emulated scalar target (EMU128) next to SSE4, AVX2 and AVX-512, so tests can
// compare each target against it.
#ifndef HWY_COMPILE_ALL_ATTAINABLE
#define HWY_COMPILE_ALL_ATTAINABLE
#endif

#include "kernels.hpp"

#include <algorithm>

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "kernels.cpp"
#include <hwy/foreach_target.h>  // must come before highway.h

#include <hwy/contrib/math/math-inl.h>
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace idvr {
namespace fast {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using VF = hn::Vec<DF>;
using VI = hn::Vec<DI>;

// The eight corners of a trilinear sample and its weights, kept for the gradient; with `rows`,
// also the voxels x0 - 1 and x0 + 2 of the four rows through the corners.
struct Stencil {
  VI base;
  VF fx, fy, fz;
  VF v[2][2][2];  // [dz][dy][dx]
  bool rows = false;
  VF before[2][2], after[2][2];  // [dz][dy]
};

HWY_INLINE VF Lerp(VF a, VF b, VF t, VF oneMinusT) { return hn::MulAdd(b, t, a * oneMinusT); }

// The voxels at linear indices `index` as float: the 32-bit word at each voxel's byte offset,
// reduced to the voxel's own bytes (little-endian).
HWY_INLINE VF GatherVoxels(DF d, const FieldView& f, VI index) {
  const DI di;
  const std::int32_t* words = reinterpret_cast<const std::int32_t*>(f.bytes);
  switch (f.type) {
    case FieldView::kUInt8:
      return hn::ConvertTo(d, hn::And(hn::GatherOffset(di, words, index), hn::Set(di, 0xff)));
    case FieldView::kInt16:
      return hn::ConvertTo(
          d, hn::ShiftRight<16>(hn::ShiftLeft<16>(hn::GatherOffset(di, words, index + index))));
    case FieldView::kUInt16:
      return hn::ConvertTo(
          d, hn::And(hn::GatherOffset(di, words, index + index), hn::Set(di, 0xffff)));
    case FieldView::kFloat32: break;
  }
  return hn::GatherIndex(d, reinterpret_cast<const float*>(f.bytes), index);
}

// The voxels at linear indices `index` and `index + 1` (x and x + 1) from one 32-bit gather:
// the word at the first voxel's byte offset holds both for 8- and 16-bit types (and the volume's
// read slack covers a word that starts at its last voxel). Floats take two gathers.
HWY_INLINE void GatherPair(DF d, const FieldView& f, VI index, VF& first, VF& second) {
  const DI di;
  const std::int32_t* words = reinterpret_cast<const std::int32_t*>(f.bytes);
  switch (f.type) {
    case FieldView::kUInt8: {
      const VI w = hn::GatherOffset(di, words, index);
      first = hn::ConvertTo(d, hn::And(w, hn::Set(di, 0xff)));
      second = hn::ConvertTo(d, hn::And(hn::ShiftRight<8>(w), hn::Set(di, 0xff)));
      return;
    }
    case FieldView::kInt16: {
      const VI w = hn::GatherOffset(di, words, index + index);
      first = hn::ConvertTo(d, hn::ShiftRight<16>(hn::ShiftLeft<16>(w)));
      second = hn::ConvertTo(d, hn::ShiftRight<16>(w));  // arithmetic: the sign of x + 1
      return;
    }
    case FieldView::kUInt16: {
      const VI w = hn::GatherOffset(di, words, index + index);
      first = hn::ConvertTo(d, hn::And(w, hn::Set(di, 0xffff)));
      second = hn::ConvertTo(d, hn::And(hn::ShiftRight<16>(w), hn::Set(di, 0xffff)));
      return;
    }
    case FieldView::kFloat32: break;
  }
  first = GatherVoxels(d, f, index);
  second = GatherVoxels(d, f, index + hn::Set(di, 1));
}

// Voxels x0 - 1 .. x0 + 2 of the row whose voxel x0 is at linear index `index`, for 8- and 16-bit
// types, as few gathered elements as the two x-pairs would take: the 32-bit word from x0 - 1 for
// 8 bits; for 16 bits the 64-bit word from x0 - 1, in two gathers of half a vector each (a gather
// costs per element, so 2 x N/2 64-bit elements cost about what N 32-bit ones do). The caller
// guarantees 1 <= x0 <= nx - 3.
HWY_INLINE void GatherRow(DF d, const FieldView& f, VI index, VF out[4]) {
  const DI di;
  const VI from = index - hn::Set(di, 1);
  if (f.type == FieldView::kUInt8) {
    const VI w = hn::GatherOffset(di, reinterpret_cast<const std::int32_t*>(f.bytes), from);
    const VI byte = hn::Set(di, 0xff);
    out[0] = hn::ConvertTo(d, hn::And(w, byte));
    out[1] = hn::ConvertTo(d, hn::And(hn::ShiftRight<8>(w), byte));
    out[2] = hn::ConvertTo(d, hn::And(hn::ShiftRight<16>(w), byte));
    out[3] = hn::ConvertTo(d, hn::And(hn::ShiftRight<24>(w), byte));
    return;
  }
#if HWY_TARGET == HWY_SCALAR  // one lane: no half vectors
  for (int i = 0; i < 4; ++i) out[i] = GatherVoxels(d, f, from + hn::Set(di, i));
#else
  const hn::Repartition<std::int64_t, DF> d64;
  const hn::Half<DI> dh;
  const VI bytes = from + from;
  const std::int64_t* words = reinterpret_cast<const std::int64_t*>(f.bytes);
  const auto low = hn::GatherOffset(d64, words, hn::PromoteTo(d64, hn::LowerHalf(dh, bytes)));
  const auto high = hn::GatherOffset(d64, words, hn::PromoteTo(d64, hn::UpperHalf(dh, bytes)));
  // Lane i's 32-bit halves: voxels x0 - 1 and x0 (even), x0 + 1 and x0 + 2 (odd).
  const VI even = hn::ConcatEven(di, hn::BitCast(di, high), hn::BitCast(di, low));
  const VI odd = hn::ConcatOdd(di, hn::BitCast(di, high), hn::BitCast(di, low));
  if (f.type == FieldView::kInt16) {
    out[0] = hn::ConvertTo(d, hn::ShiftRight<16>(hn::ShiftLeft<16>(even)));
    out[1] = hn::ConvertTo(d, hn::ShiftRight<16>(even));  // arithmetic: the voxel's sign
    out[2] = hn::ConvertTo(d, hn::ShiftRight<16>(hn::ShiftLeft<16>(odd)));
    out[3] = hn::ConvertTo(d, hn::ShiftRight<16>(odd));
    return;
  }
  const VI half = hn::Set(di, 0xffff);
  out[0] = hn::ConvertTo(d, hn::And(even, half));
  out[1] = hn::ConvertTo(d, hn::And(hn::ShiftRight<16>(even), half));
  out[2] = hn::ConvertTo(d, hn::And(odd, half));
  out[3] = hn::ConvertTo(d, hn::And(hn::ShiftRight<16>(odd), half));
#endif
}

// Per lane, whether 1 <= u < n - 2 on every axis: then the central differences' rows
// x0 - 1 .. x0 + 2 (and likewise in y and z) lie inside the grid. Interior: every lane.
HWY_INLINE hn::Mask<DF> InteriorLanes(DF d, const FieldView& f, VF x, VF y, VF z) {
  const VF one = hn::Set(d, 1.0f);
  const auto inside = [&](VF u, int n) { return hn::And(u >= one, u < hn::Set(d, float(n - 2))); };
  return hn::And(inside(x, f.dims[0]), hn::And(inside(y, f.dims[1]), inside(z, f.dims[2])));
}
HWY_INLINE bool Interior(DF d, const FieldView& f, VF x, VF y, VF z) {
  return hn::AllTrue(d, InteriorLanes(d, f, x, y, z));
}

// Trilinear interpolation at index position (x, y, z), each coordinate clamped to [0, n-1] as the
// reference does. The low corner is at most n - 2 (weight 1 on the high corner at u = n - 1), so
// every corner is inside the grid. Same lerp order as the reference (c00 from x, then y, then z),
// in float.
// With `rows` (the caller has checked Interior, the type is 8- or 16-bit with nx > 1, and `keep`
// is given), the corners come from GatherRow and `keep` also gets the rows' outer voxels.
HWY_INLINE VF Trilinear(DF d, const FieldView& f, VF x, VF y, VF z, Stencil* keep = nullptr,
                        bool rows = false) {
  const DI di;
  const VF zero = hn::Zero(d), one = hn::Set(d, 1.0f);
  x = hn::Min(hn::Max(x, zero), hn::Set(d, float(f.dims[0] - 1)));
  y = hn::Min(hn::Max(y, zero), hn::Set(d, float(f.dims[1] - 1)));
  z = hn::Min(hn::Max(z, zero), hn::Set(d, float(f.dims[2] - 1)));
  const VF bx = hn::Min(hn::Floor(x), hn::Set(d, float(std::max(f.dims[0] - 2, 0))));
  const VF by = hn::Min(hn::Floor(y), hn::Set(d, float(std::max(f.dims[1] - 2, 0))));
  const VF bz = hn::Min(hn::Floor(z), hn::Set(d, float(std::max(f.dims[2] - 2, 0))));
  const VF fx = x - bx, fy = y - by, fz = z - bz;
  const VI sx = hn::Set(di, f.step[0]), sy = hn::Set(di, f.step[1]), sz = hn::Set(di, f.step[2]);
  const VI base = hn::ConvertTo(di, bx) + hn::ConvertTo(di, by) * hn::Set(di, f.dims[0]) +
                  hn::ConvertTo(di, bz) * hn::Set(di, f.dims[0] * f.dims[1]);
  VF v000, v100, v010, v110, v001, v101, v011, v111;
  const VI bz1 = base + sz;
  if (rows) {
    VF row[2][2][4];
    GatherRow(d, f, base, row[0][0]);
    GatherRow(d, f, base + sy, row[0][1]);
    GatherRow(d, f, bz1, row[1][0]);
    GatherRow(d, f, bz1 + sy, row[1][1]);
    v000 = row[0][0][1], v100 = row[0][0][2], v010 = row[0][1][1], v110 = row[0][1][2];
    v001 = row[1][0][1], v101 = row[1][0][2], v011 = row[1][1][1], v111 = row[1][1][2];
    for (int dz = 0; dz < 2; ++dz)
      for (int dy = 0; dy < 2; ++dy) {
        keep->before[dz][dy] = row[dz][dy][0];
        keep->after[dz][dy] = row[dz][dy][3];
      }
  } else if (f.step[0] == 1) {  // each x-pair of corners from one gather
    GatherPair(d, f, base, v000, v100);
    GatherPair(d, f, base + sy, v010, v110);
    GatherPair(d, f, bz1, v001, v101);
    GatherPair(d, f, bz1 + sy, v011, v111);
  } else {  // one voxel along x: both "corners" are that voxel
    v000 = GatherVoxels(d, f, base), v100 = GatherVoxels(d, f, base + sx);
    v010 = GatherVoxels(d, f, base + sy), v110 = GatherVoxels(d, f, base + sy + sx);
    v001 = GatherVoxels(d, f, bz1), v101 = GatherVoxels(d, f, bz1 + sx);
    v011 = GatherVoxels(d, f, bz1 + sy), v111 = GatherVoxels(d, f, bz1 + sy + sx);
  }
  const VF gx = one - fx, gy = one - fy, gz = one - fz;
  const VF c00 = Lerp(v000, v100, fx, gx), c10 = Lerp(v010, v110, fx, gx);
  const VF c01 = Lerp(v001, v101, fx, gx), c11 = Lerp(v011, v111, fx, gx);
  const VF c0 = Lerp(c00, c10, fy, gy), c1 = Lerp(c01, c11, fy, gy);
  if (keep) {
    keep->base = base;
    keep->fx = fx, keep->fy = fy, keep->fz = fz;
    keep->v[0][0][0] = v000, keep->v[0][0][1] = v100, keep->v[0][1][0] = v010;
    keep->v[0][1][1] = v110, keep->v[1][0][0] = v001, keep->v[1][0][1] = v101;
    keep->v[1][1][0] = v011, keep->v[1][1][1] = v111;
    keep->rows = rows;
  }
  return Lerp(c0, c1, fz, gz);
}

// Central differences of the trilinear field, half (T(p + e_a) - T(p - e_a)) per index axis.
// In a lane with 1 <= u < n - 2 on every axis, the six shifted samples share the value's
// weights and corners and read voxels u0 - 1 .. u0 + 2, all inside the grid: 24 more gathers
// instead of 48. (They equal the six separate interpolations up to float rounding of p ± 1.)
// In any other lane, six clamped samples. The choice is each lane's own, so that a sample's
// gradient does not depend on which samples share its vector (a vector with both kinds of lanes
// computes both and keeps each lane's).
HWY_INLINE void CentralGradient(DF d, const FieldView& f, VF x, VF y, VF z, const Stencil& s,
                                VF out[3]) {
  const VF one = hn::Set(d, 1.0f), half = hn::Set(d, 0.5f);
  auto clamped = [&](VF g[3]) {
    g[0] = half * (Trilinear(d, f, x + one, y, z) - Trilinear(d, f, x - one, y, z));
    g[1] = half * (Trilinear(d, f, x, y + one, z) - Trilinear(d, f, x, y - one, z));
    g[2] = half * (Trilinear(d, f, x, y, z + one) - Trilinear(d, f, x, y, z - one));
  };
  const DI di;
  auto inside = hn::Not(hn::FirstN(d, 0));  // all lanes: s.rows implies the interior
  bool mixed = false;
  VI base = s.base;
  if (!s.rows) {
    inside = InteriorLanes(d, f, x, y, z);
    if (hn::AllFalse(d, inside)) {
      clamped(out);
      return;
    }
    mixed = !hn::AllTrue(d, inside);
    // Some lane is interior, so every axis has at least 4 voxels and voxel (1, 1, 1) is too: the
    // other lanes read around it, and their results are replaced below.
    if (mixed)
      base = hn::IfThenElse(hn::RebindMask(di, inside), base,
                            hn::Set(di, f.step[0] + f.step[1] + f.step[2]));
  }
  const VI sx = hn::Set(di, f.step[0]), sy = hn::Set(di, f.step[1]), sz = hn::Set(di, f.step[2]);
  const VF gx = one - s.fx, gy = one - s.fy, gz = one - s.fz;
  auto at = [&](VI offset) { return GatherVoxels(d, f, base + offset); };
  auto lerpX = [&](VF a, VF b) { return Lerp(a, b, s.fx, gx); };
  auto lerpY = [&](VF a, VF b) { return Lerp(a, b, s.fy, gy); };
  auto lerpZ = [&](VF a, VF b) { return Lerp(a, b, s.fz, gz); };
  // Rows along x through the four (y, z) corners: voxels x0 - 1 .. x0 + 2, which for 8 bits
  // are one 32-bit word.
  const bool byteRows = f.type == FieldView::kUInt8;
  const std::int32_t* words = reinterpret_cast<const std::int32_t*>(f.bytes);
  VF plus[2][2], minus[2][2], row[2][2];
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy) {
      const VI o = hn::Set(di, dy * f.step[1] + dz * f.step[2]);
      VF before, after;
      if (s.rows) {
        before = s.before[dz][dy];
        after = s.after[dz][dy];
      } else if (byteRows) {
        const VI w = hn::GatherOffset(di, words, base + o - sx);
        before = hn::ConvertTo(d, hn::And(w, hn::Set(di, 0xff)));
        after = hn::ConvertTo(d, hn::And(hn::ShiftRight<24>(w), hn::Set(di, 0xff)));
      } else {
        before = at(o - sx);
        after = at(o + sx + sx);
      }
      const VF v0 = s.v[dz][dy][0], v1 = s.v[dz][dy][1];
      minus[dz][dy] = lerpX(before, v0);
      plus[dz][dy] = lerpX(v1, after);
      row[dz][dy] = lerpX(v0, v1);
    }
  const VF xPlus = lerpZ(lerpY(plus[0][0], plus[0][1]), lerpY(plus[1][0], plus[1][1]));
  const VF xMinus = lerpZ(lerpY(minus[0][0], minus[0][1]), lerpY(minus[1][0], minus[1][1]));
  // Rows at y0 - 1 and y0 + 2, and at z0 - 1 and z0 + 2, interpolated along x.
  VF yBelow[2], yAbove[2], zBelow[2], zAbove[2];
  auto pairX = [&](VI offset) {  // voxels x0 and x0 + 1 of a row, lerped along x
    VF a, b;
    GatherPair(d, f, base + offset, a, b);
    return lerpX(a, b);
  };
  for (int t = 0; t < 2; ++t) {
    const VI oz = hn::Set(di, t * f.step[2]), oy = hn::Set(di, t * f.step[1]);
    yBelow[t] = pairX(oz - sy);
    yAbove[t] = pairX(oz + sy + sy);
    zBelow[t] = pairX(oy - sz);
    zAbove[t] = pairX(oy + sz + sz);
  }
  const VF yPlus = lerpZ(lerpY(row[0][1], yAbove[0]), lerpY(row[1][1], yAbove[1]));
  const VF yMinus = lerpZ(lerpY(yBelow[0], row[0][0]), lerpY(yBelow[1], row[1][0]));
  const VF zPlus = lerpZ(lerpY(row[1][0], row[1][1]), lerpY(zAbove[0], zAbove[1]));
  const VF zMinus = lerpZ(lerpY(zBelow[0], zBelow[1]), lerpY(row[0][0], row[0][1]));
  out[0] = half * (xPlus - xMinus);
  out[1] = half * (yPlus - yMinus);
  out[2] = half * (zPlus - zMinus);
  if (mixed) {
    VF edge[3];
    clamped(edge);
    for (int a = 0; a < 3; ++a) out[a] = hn::IfThenElse(inside, out[a], edge[a]);
  }
}

// The transfer function exactly as TransferFunction::evaluate: clamped at the end points, linear
// between the two control points around the value. The bin table starts the search at or below
// the right segment; the loop advances each lane until the next point lies above its value.
HWY_INLINE void EvaluateTf(DF d, const TransferTable& tf, VF v, VF out[4]) {
  const DI di;
  const VF first = hn::Set(d, tf.values[0]), last = hn::Set(d, tf.values[tf.count - 1]);
  const auto below = hn::Not(v > first);  // also NaN, like the reference
  const auto above = v >= last;
  if (tf.count == 1) {
    for (int c = 0; c < 4; ++c) out[c] = hn::Set(d, tf.rgba[c][0]);
    return;
  }
  // Lanes outside (first, last) are evaluated at `first` and replaced below.
  const VF vin = hn::IfThenElse(hn::Or(below, above), hn::Set(d, tf.values[0]), v);
  VF binF = hn::Floor((vin - hn::Set(d, tf.binOrigin)) * hn::Set(d, tf.binScale));
  binF = hn::Min(hn::Max(binF, hn::Zero(d)), hn::Set(d, float(tf.bins - 1)));
  VI upper = hn::GatherIndex(di, tf.binStart, hn::ConvertTo(di, binF));
  const VI lastIndex = hn::Set(di, tf.count - 1), one = hn::Set(di, 1);
  for (;;) {
    const VF next = hn::GatherIndex(d, tf.values, upper);
    const auto advance = hn::And(hn::RebindMask(di, next <= vin), upper < lastIndex);
    if (hn::AllFalse(di, advance)) break;
    upper = hn::IfThenElse(advance, upper + one, upper);
  }
  const VI lower = upper - one;
  const VF a = hn::GatherIndex(d, tf.values, lower), b = hn::GatherIndex(d, tf.values, upper);
  const VF t = (vin - a) / (b - a);
  for (int c = 0; c < 4; ++c) {
    const VF ca = hn::GatherIndex(d, tf.rgba[c], lower), cb = hn::GatherIndex(d, tf.rgba[c], upper);
    VF r = ca + t * (cb - ca);
    r = hn::IfThenElse(below, hn::Set(d, tf.rgba[c][0]), r);
    r = hn::IfThenElse(above, hn::Set(d, tf.rgba[c][tf.count - 1]), r);
    out[c] = r;
  }
}

// A transfer function of at most one vector of control points, held in registers: the segment is
// found by counting the interior points at or below the value (the search above, for sorted
// points), and its ends are read by lane permutes instead of gathers.
struct SmallTf {
  VF values, rgba[4];
  float first = 0.0f, last = 0.0f, firstRgba[4] = {}, lastRgba[4] = {};
  int count = 0;
};

HWY_INLINE bool MakeSmallTf(DF d, const TransferTable& tf, SmallTf& out) {
  const std::size_t N = hn::Lanes(d);
  if (tf.count < 2 || std::size_t(tf.count) > N || !tf.lanes) return false;
  // Built once per transfer function (makeTransferData), not per kernel call.
  out.values = hn::LoadU(d, tf.lanes);
  for (int c = 0; c < 4; ++c) {
    out.rgba[c] = hn::LoadU(d, tf.lanes + std::size_t(1 + c) * kMaxLanes);
    out.firstRgba[c] = tf.rgba[c][0];
    out.lastRgba[c] = tf.rgba[c][tf.count - 1];
  }
  out.first = tf.values[0];
  out.last = tf.values[tf.count - 1];
  out.count = tf.count;
  return true;
}

HWY_INLINE void EvaluateSmallTf(DF d, const TransferTable& tf, const SmallTf& small, VF v,
                                VF out[4]) {
  const DI di;
  const VF first = hn::Set(d, small.first), last = hn::Set(d, small.last);
  const auto below = hn::Not(v > first);  // also NaN, like the reference
  const auto above = v >= last;
  const VF vin = hn::IfThenElse(hn::Or(below, above), first, v);
  VI upper = hn::Set(di, 1);
  for (int j = 1; j < small.count - 1; ++j)
    upper = upper - hn::VecFromMask(di, hn::RebindMask(di, hn::Set(d, tf.values[j]) <= vin));
  const auto lowerIndex = hn::IndicesFromVec(d, upper - hn::Set(di, 1));
  const auto upperIndex = hn::IndicesFromVec(d, upper);
  const VF a = hn::TableLookupLanes(small.values, lowerIndex);
  const VF b = hn::TableLookupLanes(small.values, upperIndex);
  const VF t = (vin - a) / (b - a);
  for (int c = 0; c < 4; ++c) {
    const VF ca = hn::TableLookupLanes(small.rgba[c], lowerIndex);
    const VF cb = hn::TableLookupLanes(small.rgba[c], upperIndex);
    VF r = ca + t * (cb - ca);
    r = hn::IfThenElse(below, hn::Set(d, small.firstRgba[c]), r);
    r = hn::IfThenElse(above, hn::Set(d, small.lastRgba[c]), r);
    out[c] = r;
  }
}

// x^e for x in [0, 1]; 0^e = 0 for e > 0 and 1 for e = 0, as std::pow. A whole exponent up to
// 256 (the usual shininess: 32 by default) by repeated squaring, a few multiplies instead of a
// log and an exp, and no less accurate in float.
HWY_INLINE VF PowUnit(DF d, VF x, float e) {
  if (e == 0.0f) return hn::Set(d, 1.0f);
  if (e > 0.0f && e <= 256.0f && e == float(int(e))) {
    VF result = hn::Set(d, 1.0f), square = x;
    for (int n = int(e);;) {
      if (n & 1) result = result * square;
      n >>= 1;
      if (n == 0) break;
      square = square * square;
    }
    return result;
  }
  const VF safe = hn::Max(x, hn::Set(d, 1e-30f));
  const VF r = hn::Exp(d, hn::Set(d, e) * hn::Log(d, safe));
  return hn::IfThenElseZero(x > hn::Zero(d), r);
}

// 1 - (1 - a)^e for a in [0, 1), without cancellation for the small opacities of thin steps,
// and the step's transmittance (1 - a)^e itself, without cancellation for the opacities near 1
// of thick ones (in float, 1 - alpha would round a transmittance below 2^-25 to 0, and the ray's
// opacity to exactly 1, where the reference's double leaves it below: a ray that stops at an
// early-termination threshold of 1 in one backend and not in the other).
// e = 2^-m (the default Δt/Δu is 1/2): with r_j = (1 - a)^(2^-j), 1 - r_m = a / Π_j (1 + r_j),
// square roots only. Otherwise -expm1(e · log1p(-a)) and exp(e · log1p(-a)).
HWY_INLINE VF OpacityCorrection(DF d, VF a, float e, VF& transmittance) {
  const VF one = hn::Set(d, 1.0f);
  if (e == 1.0f) {
    transmittance = one - a;
    return a;
  }
  if (e == 0.5f || e == 0.25f || e == 0.125f) {
    VF r = one - a, denominator = one;
    for (float f = 1.0f; f > e; f *= 0.5f) {
      r = hn::Sqrt(r);
      denominator = denominator * (one + r);
    }
    transmittance = r;
    return a / denominator;
  }
  const VF exponent = hn::Set(d, e) * hn::Log1p(d, hn::Zero(d) - a);
  transmittance = hn::Exp(d, exponent);
  return hn::Zero(d) - hn::Expm1(d, exponent);
}

void ClassifyBatchImpl(const ClassifyParams& P, const ClassifyBatch& B, std::size_t count) {
  const DF d;
  const DI di;
  const std::size_t N = hn::Lanes(d);
  const VF zero = hn::Zero(d), one = hn::Set(d, 1.0f);
  SmallTf smallTf;
  const bool small = P.classify && MakeSmallTf(d, P.tf, smallTf);
  const bool wantRows = (P.gradient || (P.classify && P.shading)) && P.field.step[0] == 1 &&
                        P.field.type != FieldView::kFloat32 && N > 1;
  for (std::size_t i = 0; i < count; i += N) {
    const VF x = hn::LoadU(d, B.position[0] + i), y = hn::LoadU(d, B.position[1] + i),
             z = hn::LoadU(d, B.position[2] + i);
    Stencil stencil;
    // Where the gradient may be needed, the corners come with their rows' outer voxels.
    const bool rows = wantRows && Interior(d, P.field, x, y, z);
    const VF value = Trilinear(d, P.field, x, y, z, &stencil, rows);
    hn::StoreU(value, d, B.value + i);
    VF g[3] = {zero, zero, zero};
    auto override = hn::FirstN(d, 0);
    // World gradient by central differences of the trilinear field, or the override normal.
    auto gradient = [&] {
      VF gi[3];
      CentralGradient(d, P.field, x, y, z, stencil, gi);
      override = hn::RebindMask(d, hn::LoadU(di, B.hasNormal + i) != hn::Zero(di));
      for (int r = 0; r < 3; ++r) {
        VF w = gi[0] * hn::Set(d, P.gradientToWorld[3 * r]);
        w = hn::MulAdd(gi[1], hn::Set(d, P.gradientToWorld[3 * r + 1]), w);
        w = hn::MulAdd(gi[2], hn::Set(d, P.gradientToWorld[3 * r + 2]), w);
        g[r] = hn::IfThenElse(override, hn::LoadU(d, B.normal[r] + i), w);
      }
    };
    if (P.gradient) {
      gradient();
      for (int r = 0; r < 3; ++r) hn::StoreU(g[r], d, B.gradient[r] + i);
    }
    if (!P.classify) continue;
    VF rgba[4];
    if (small)
      EvaluateSmallTf(d, P.tf, smallTf, value, rgba);
    else
      EvaluateTf(d, P.tf, value, rgba);
    if (P.opacityScheme) {
      const VF level = hn::LoadU(d, B.level + i);
      if (P.saturation) {
        const VF grey =
            hn::MulAdd(hn::Set(d, 0.0722f), rgba[2],
                       hn::MulAdd(hn::Set(d, 0.7152f), rgba[1], hn::Set(d, 0.2126f) * rgba[0]));
        for (int c = 0; c < 3; ++c) rgba[c] = hn::MulAdd(level, rgba[c] - grey, grey);
      }
      rgba[3] = rgba[3] * level;
    }
    for (int c = 0; c < 4; ++c) hn::StoreU(rgba[c], d, B.tf[c] + i);
    const VF a0 = rgba[3];
    VF transmittance;
    VF alpha = OpacityCorrection(d, hn::Min(hn::Max(a0, zero), hn::Set(d, 0.99999994f)),
                                 P.opacityExponent, transmittance);
    alpha = hn::IfThenElse(a0 >= one, one, alpha);
    alpha = hn::IfThenElseZero(a0 > zero, alpha);
    if (B.transmittance) {
      transmittance = hn::IfThenElseZero(a0 < one, transmittance);
      hn::StoreU(hn::IfThenElse(a0 > zero, transmittance, one), d, B.transmittance + i);
    }
    VF colour[3] = {rgba[0], rgba[1], rgba[2]};
    // Shading only changes lanes that have opacity: colour · 0 is 0 either way.
    const bool shade = P.shading && !hn::AllFalse(d, alpha > zero);
    if (shade && !P.gradient) gradient();
    if (shade) {
      const RayLights& L = *P.lights;
      const VF len2 = hn::MulAdd(g[2], g[2], hn::MulAdd(g[1], g[1], g[0] * g[0]));
      const auto lit = len2 > zero;
      const VF inv = one / hn::Sqrt(hn::IfThenElse(lit, len2, one));
      // The share of the shaded colour: |g| / g_flat below g_flat (shadingWeight), 1 for a
      // given normal.
      VF weight = one;
      if (P.shadingFadeInverse > 0.0f)
        weight = hn::IfThenElse(override, one,
                                hn::Min(one, len2 * inv * hn::Set(d, P.shadingFadeInverse)));
      const VF n[3] = {g[0] * inv, g[1] * inv, g[2] * inv};
      VF diffuse[3] = {zero, zero, zero}, specular[3] = {zero, zero, zero};
      for (int l = 0; l < L.count; ++l) {
        const VF nl = hn::Abs(hn::MulAdd(
            n[2], hn::Set(d, L.direction[l][2]),
            hn::MulAdd(n[1], hn::Set(d, L.direction[l][1]), n[0] * hn::Set(d, L.direction[l][0]))));
        const VF nh = hn::Abs(hn::MulAdd(
            n[2], hn::Set(d, L.halfway[l][2]),
            hn::MulAdd(n[1], hn::Set(d, L.halfway[l][1]), n[0] * hn::Set(d, L.halfway[l][0]))));
        const VF spec = PowUnit(d, hn::Min(nh, one), P.shininess);
        for (int c = 0; c < 3; ++c) {
          diffuse[c] = hn::MulAdd(nl, hn::Set(d, L.colour[l][c]), diffuse[c]);
          specular[c] = hn::MulAdd(spec, hn::Set(d, L.colour[l][c]), specular[c]);
        }
      }
      for (int c = 0; c < 3; ++c) {
        VF shaded = hn::MulAdd(
            hn::Set(d, P.specular), specular[c],
            colour[c] * hn::MulAdd(hn::Set(d, P.diffuse), diffuse[c], hn::Set(d, P.ambient)));
        shaded = hn::Min(hn::Max(shaded, zero), one);
        colour[c] =
            hn::IfThenElse(lit, hn::MulAdd(weight, shaded - colour[c], colour[c]), colour[c]);
      }
    }
    for (int c = 0; c < 3; ++c) hn::StoreU(colour[c] * alpha, d, B.premultiplied[c] + i);
    hn::StoreU(alpha, d, B.premultiplied[3] + i);
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace fast
}  // namespace idvr
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace idvr::fast {

HWY_EXPORT(ClassifyBatchImpl);

void classifyBatch(const ClassifyParams& params, const ClassifyBatch& batch, std::size_t count) {
  HWY_DYNAMIC_DISPATCH(ClassifyBatchImpl)(params, batch, count);
}

std::int64_t compiledTargets() { return HWY_TARGETS; }

}  // namespace idvr::fast
#endif
