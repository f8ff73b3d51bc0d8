// The roofline of the renderer's inner loop: trilinear sampling of a padded float volume (eight
// 32-bit gathers) and a transfer-function lookup (four gathers from an RGBA table), vectorised
// with Highway, no control flow, over random-but-fixed positions. The renderer does this and
// more per sample (gradients, shading, compositing, membership), so its dense-case samples/s
// over this loop's is an upper-bound efficiency, not a target of 100%.
#ifndef IDVR_BENCH_ROOFLINE_COMMON
#define IDVR_BENCH_ROOFLINE_COMMON
#include <benchmark/benchmark.h>

#include <cstdint>
#include <random>
#include <vector>

#include "hwy/aligned_allocator.h"

namespace idvr::bench {
struct RooflineData {
  int side = 0;  // the volume is side^3 samples plus one voxel of padding
  std::int32_t strideY = 0, strideZ = 0;
  hwy::AlignedFreeUniquePtr<float[]> volume;
  hwy::AlignedFreeUniquePtr<float[]> x, y, z;  // positions in [0, side - 1)
  std::size_t count = 0;
  hwy::AlignedFreeUniquePtr<float[]> tableR, tableG, tableB, tableA;
  int tableSize = 256;
  float valueLo = 0.0f, valueScale = 1.0f;
};

// What one gather instruction costs: a table that stays in L1 and random indices into it, read
// as 32-bit elements (a full vector of lanes) and as 64-bit elements (half as many lanes).
struct GatherData {
  hwy::AlignedFreeUniquePtr<std::int32_t[]> table;  // kGatherTable words, plus one of slack
  hwy::AlignedFreeUniquePtr<std::int32_t[]> index;  // kGatherIndices word offsets (even)
};
inline constexpr std::size_t kGatherTable = 4096;  // 16 KiB
inline constexpr std::size_t kGatherIndices = std::size_t(1) << 16;
}  // namespace idvr::bench
#endif

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "bench_roofline.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"

HWY_BEFORE_NAMESPACE();
namespace idvr::bench {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

float SampleAndClassify(const RooflineData& data) {
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const float* v = data.volume.get();
  const std::int32_t sy = data.strideY, sz = data.strideZ;
  // Corner pointers: one index vector serves all eight gathers.
  const float* c000 = v;
  const float* c100 = v + 1;
  const float* c010 = v + sy;
  const float* c110 = v + sy + 1;
  const float* c001 = v + sz;
  const float* c101 = v + sz + 1;
  const float* c011 = v + sz + sy;
  const float* c111 = v + sz + sy + 1;
  const auto vsy = hn::Set(di, sy);
  const auto vsz = hn::Set(di, sz);
  const auto lo = hn::Set(df, data.valueLo);
  const auto scale = hn::Set(df, data.valueScale);
  const auto zero = hn::Zero(df);
  const auto top = hn::Set(df, float(data.tableSize - 1));
  auto accumulated = hn::Zero(df);
  const std::size_t lanes = hn::Lanes(df);
  for (std::size_t i = 0; i + lanes <= data.count; i += lanes) {
    const auto px = hn::Load(df, data.x.get() + i);
    const auto py = hn::Load(df, data.y.get() + i);
    const auto pz = hn::Load(df, data.z.get() + i);
    const auto fx = hn::Floor(px), fy = hn::Floor(py), fz = hn::Floor(pz);
    const auto wx = hn::Sub(px, fx), wy = hn::Sub(py, fy), wz = hn::Sub(pz, fz);
    const auto index = hn::Add(hn::ConvertTo(di, fx), hn::Add(hn::Mul(hn::ConvertTo(di, fy), vsy),
                                                              hn::Mul(hn::ConvertTo(di, fz), vsz)));
    const auto v000 = hn::GatherIndex(df, c000, index);
    const auto v100 = hn::GatherIndex(df, c100, index);
    const auto v010 = hn::GatherIndex(df, c010, index);
    const auto v110 = hn::GatherIndex(df, c110, index);
    const auto v001 = hn::GatherIndex(df, c001, index);
    const auto v101 = hn::GatherIndex(df, c101, index);
    const auto v011 = hn::GatherIndex(df, c011, index);
    const auto v111 = hn::GatherIndex(df, c111, index);
    const auto x00 = hn::MulAdd(wx, hn::Sub(v100, v000), v000);
    const auto x10 = hn::MulAdd(wx, hn::Sub(v110, v010), v010);
    const auto x01 = hn::MulAdd(wx, hn::Sub(v101, v001), v001);
    const auto x11 = hn::MulAdd(wx, hn::Sub(v111, v011), v011);
    const auto y0 = hn::MulAdd(wy, hn::Sub(x10, x00), x00);
    const auto y1 = hn::MulAdd(wy, hn::Sub(x11, x01), x01);
    const auto value = hn::MulAdd(wz, hn::Sub(y1, y0), y0);
    const auto t = hn::Min(hn::Max(hn::Mul(hn::Sub(value, lo), scale), zero), top);
    const auto entry = hn::ConvertTo(di, t);
    const auto r = hn::GatherIndex(df, data.tableR.get(), entry);
    const auto g = hn::GatherIndex(df, data.tableG.get(), entry);
    const auto b = hn::GatherIndex(df, data.tableB.get(), entry);
    const auto a = hn::GatherIndex(df, data.tableA.get(), entry);
    accumulated = hn::MulAdd(a, hn::Add(r, hn::Add(g, b)), accumulated);
  }
  return hn::GetLane(hn::SumOfLanes(df, accumulated));
}

// Gathers of 32-bit elements, four independent chains so that throughput, not latency, bounds
// the loop. Returns a checksum; `gathers` gets the number of gather instructions executed.
std::int64_t Gather32(const GatherData& data, std::size_t passes, std::size_t* gathers,
                      std::size_t* lanes) {
  const hn::ScalableTag<std::int32_t> d;
  const std::size_t N = hn::Lanes(d);
  auto a0 = hn::Zero(d), a1 = a0, a2 = a0, a3 = a0;
  const std::int32_t* table = data.table.get();
  std::size_t count = 0;
  for (std::size_t pass = 0; pass < passes; ++pass)
    for (std::size_t i = 0; i + 4 * N <= kGatherIndices; i += 4 * N) {
      const std::int32_t* ix = data.index.get() + i;
      a0 = hn::Add(a0, hn::GatherIndex(d, table, hn::Load(d, ix)));
      a1 = hn::Add(a1, hn::GatherIndex(d, table, hn::Load(d, ix + N)));
      a2 = hn::Add(a2, hn::GatherIndex(d, table, hn::Load(d, ix + 2 * N)));
      a3 = hn::Add(a3, hn::GatherIndex(d, table, hn::Load(d, ix + 3 * N)));
      count += 4;
    }
  *gathers = count;
  *lanes = N;
  return hn::GetLane(hn::SumOfLanes(d, hn::Add(hn::Add(a0, a1), hn::Add(a2, a3))));
}

// The same with 64-bit elements (the kernel's 16-bit row words): half the lanes per gather.
std::int64_t Gather64(const GatherData& data, std::size_t passes, std::size_t* gathers,
                      std::size_t* lanes) {
#if HWY_TARGET == HWY_SCALAR
  return Gather32(data, passes, gathers, lanes);
#else
  const hn::ScalableTag<std::int64_t> d;
  const hn::Rebind<std::int32_t, decltype(d)> d32;
  const std::size_t N = hn::Lanes(d);
  auto a0 = hn::Zero(d), a1 = a0, a2 = a0, a3 = a0;
  const std::int64_t* table = reinterpret_cast<const std::int64_t*>(data.table.get());
  std::size_t count = 0;
  auto at = [&](const std::int32_t* ix) {  // word offsets are even: 64-bit index = offset / 2
    return hn::GatherIndex(d, table, hn::ShiftRight<1>(hn::PromoteTo(d, hn::Load(d32, ix))));
  };
  for (std::size_t pass = 0; pass < passes; ++pass)
    for (std::size_t i = 0; i + 4 * N <= kGatherIndices; i += 4 * N) {
      const std::int32_t* ix = data.index.get() + i;
      a0 = hn::Add(a0, at(ix));
      a1 = hn::Add(a1, at(ix + N));
      a2 = hn::Add(a2, at(ix + 2 * N));
      a3 = hn::Add(a3, at(ix + 3 * N));
      count += 4;
    }
  *gathers = count;
  *lanes = N;
  return hn::GetLane(hn::SumOfLanes(d, hn::Add(hn::Add(a0, a1), hn::Add(a2, a3))));
#endif
}

std::int64_t SelectedTarget() { return HWY_TARGET; }

}  // namespace HWY_NAMESPACE
}  // namespace idvr::bench
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace idvr::bench {
HWY_EXPORT(SampleAndClassify);
HWY_EXPORT(SelectedTarget);
HWY_EXPORT(Gather32);
HWY_EXPORT(Gather64);

namespace {

RooflineData makeRooflineData(int side, std::size_t count) {
  RooflineData data;
  data.side = side;
  const int padded = side + 1;
  data.strideY = padded;
  data.strideZ = padded * padded;
  const std::size_t voxels = std::size_t(padded) * padded * padded;
  data.volume = hwy::AllocateAligned<float>(voxels);
  std::mt19937 random(20261214u);  // fixed: every run samples the same positions
  std::uniform_real_distribution<float> value(0.0f, 255.0f);
  for (std::size_t i = 0; i < voxels; ++i) data.volume[i] = value(random);
  data.count = count;
  data.x = hwy::AllocateAligned<float>(count);
  data.y = hwy::AllocateAligned<float>(count);
  data.z = hwy::AllocateAligned<float>(count);
  std::uniform_real_distribution<float> position(0.0f, float(side - 1) - 1e-3f);
  for (std::size_t i = 0; i < count; ++i) {
    data.x[i] = position(random);
    data.y[i] = position(random);
    data.z[i] = position(random);
  }
  data.tableR = hwy::AllocateAligned<float>(data.tableSize);
  data.tableG = hwy::AllocateAligned<float>(data.tableSize);
  data.tableB = hwy::AllocateAligned<float>(data.tableSize);
  data.tableA = hwy::AllocateAligned<float>(data.tableSize);
  for (int i = 0; i < data.tableSize; ++i) {
    const float s = float(i) / float(data.tableSize - 1);
    data.tableR[i] = s;
    data.tableG[i] = 1.0f - s;
    data.tableB[i] = 0.5f;
    data.tableA[i] = s * s;
  }
  data.valueLo = 0.0f;
  data.valueScale = float(data.tableSize - 1) / 255.0f;
  return data;
}

// Arg: volume side (64: the volume stays in L2; 256: 64 MiB, as the real scenes).
void BM_Roofline(benchmark::State& state) {
  const RooflineData data = makeRooflineData(int(state.range(0)), std::size_t(1) << 20);
  for (auto _ : state) {
    float sum = HWY_DYNAMIC_DISPATCH(SampleAndClassify)(data);
    benchmark::DoNotOptimize(sum);
  }
  state.counters["samples_per_s"] = benchmark::Counter(
      double(data.count) * double(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(hwy::TargetName(HWY_DYNAMIC_DISPATCH(SelectedTarget)()));
}
BENCHMARK(BM_Roofline)
    ->Name("roofline")
    ->ArgName("volume")
    ->Arg(64)
    ->Arg(256)
    ->MinTime(0.3)  // also when it shares a run of one-frame repetitions (the dense case)
    ->Unit(benchmark::kMillisecond);

// Arg: element bits (32 or 64). Counters: ns per gather instruction and elements per second, so
// that the kernel's gathers per vector can be priced (docs/performance.md).
void BM_Gather(benchmark::State& state) {
  GatherData data;
  data.table = hwy::AllocateAligned<std::int32_t>(kGatherTable + 2);
  for (std::size_t i = 0; i < kGatherTable + 2; ++i) data.table[i] = std::int32_t(i & 0xff);
  data.index = hwy::AllocateAligned<std::int32_t>(kGatherIndices);
  std::mt19937 random(20261215u);
  std::uniform_int_distribution<std::int32_t> word(0, std::int32_t(kGatherTable / 2) - 1);
  for (std::size_t i = 0; i < kGatherIndices; ++i) data.index[i] = 2 * word(random);
  const bool wide = state.range(0) == 64;
  std::size_t gathers = 0, lanes = 0, total = 0;
  for (auto _ : state) {
    const std::int64_t sum = wide ? HWY_DYNAMIC_DISPATCH(Gather64)(data, 16, &gathers, &lanes)
                                  : HWY_DYNAMIC_DISPATCH(Gather32)(data, 16, &gathers, &lanes);
    benchmark::DoNotOptimize(sum);
    total += gathers;
  }
  state.counters["gathers_per_s"] = benchmark::Counter(double(total), benchmark::Counter::kIsRate);
  state.counters["ns_per_gather"] =
      benchmark::Counter(double(total), benchmark::Counter::kIsRate | benchmark::Counter::kInvert,
                         benchmark::Counter::kIs1000);
  state.counters["lanes"] = double(lanes);
  state.SetLabel(hwy::TargetName(HWY_DYNAMIC_DISPATCH(SelectedTarget)()));
}
BENCHMARK(BM_Gather)->Name("gather")->ArgName("bits")->Arg(32)->Arg(64)->Unit(
    benchmark::kMillisecond);

}  // namespace
}  // namespace idvr::bench
#endif  // HWY_ONCE
