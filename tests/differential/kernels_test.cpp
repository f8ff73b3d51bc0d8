// The SIMD kernel's trilinear values and central-difference gradients (fast/kernels.cpp) against
// a plain double-precision statement of the same interpolation, for every voxel type the kernel
// gathers itself and every Highway target this CPU has. Vectors whose lanes all lie in the grid's
// interior take the row gathers (one word per row for the value and the x differences); the rest
// take the per-corner gathers and, near the faces, the clamped samples.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include <hwy/highway.h>

#include "fast/kernels.hpp"
#include "fast/scene_data.hpp"
#include "idvr/transfer_function.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

struct TestField {
  std::vector<std::uint8_t> bytes;  // with slack for the 64-bit row words
  std::vector<double> values;
  fast::FieldView view;
};

TestField makeField(fast::FieldView::Type type, std::array<int, 3> dims, std::mt19937& rng) {
  TestField f;
  const std::size_t n = std::size_t(dims[0]) * dims[1] * dims[2];
  const int size = type == fast::FieldView::kUInt8 ? 1 : type == fast::FieldView::kFloat32 ? 4 : 2;
  f.bytes.assign(n * size + 8, 0);
  f.values.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    switch (type) {
      case fast::FieldView::kUInt8: {
        const std::uint8_t v = std::uint8_t(rng() & 0xff);
        f.bytes[i] = v;
        f.values[i] = v;
        break;
      }
      case fast::FieldView::kInt16: {
        const std::int16_t v = std::int16_t(int(rng() % 65536) - 32768);
        std::memcpy(&f.bytes[2 * i], &v, 2);
        f.values[i] = v;
        break;
      }
      case fast::FieldView::kUInt16: {
        const std::uint16_t v = std::uint16_t(rng() & 0xffff);
        std::memcpy(&f.bytes[2 * i], &v, 2);
        f.values[i] = v;
        break;
      }
      case fast::FieldView::kFloat32: {
        const float v = std::uniform_real_distribution<float>(-1000.0f, 1000.0f)(rng);
        std::memcpy(&f.bytes[4 * i], &v, 4);
        f.values[i] = v;
        break;
      }
    }
  }
  f.view.bytes = f.bytes.data();
  f.view.type = type;
  for (int a = 0; a < 3; ++a) f.view.dims[a] = dims[a];
  f.view.step[0] = dims[0] > 1 ? 1 : 0;
  f.view.step[1] = dims[1] > 1 ? dims[0] : 0;
  f.view.step[2] = dims[2] > 1 ? dims[0] * dims[1] : 0;
  return f;
}

// Trilinear interpolation with each coordinate clamped to [0, n - 1] (reference/sampling's rule).
double trilinear(const TestField& f, double x, double y, double z) {
  const int* n = f.view.dims;
  const double p[3] = {std::clamp(x, 0.0, double(n[0] - 1)), std::clamp(y, 0.0, double(n[1] - 1)),
                       std::clamp(z, 0.0, double(n[2] - 1))};
  int lo[3], hi[3];
  double w[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::min(int(std::floor(p[a])), std::max(n[a] - 2, 0));
    hi[a] = std::min(lo[a] + 1, n[a] - 1);
    w[a] = p[a] - lo[a];
  }
  auto at = [&](int i, int j, int k) { return f.values[(std::size_t(k) * n[1] + j) * n[0] + i]; };
  double result = 0.0;
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx)
        result += (dx ? w[0] : 1 - w[0]) * (dy ? w[1] : 1 - w[1]) * (dz ? w[2] : 1 - w[2]) *
                  at(dx ? hi[0] : lo[0], dy ? hi[1] : lo[1], dz ? hi[2] : lo[2]);
  return result;
}

void checkType(fast::FieldView::Type type, std::mt19937& rng, const char* target) {
  const std::array<int, 3> dims{int(7 + rng() % 9), int(6 + rng() % 7), int(5 + rng() % 6)};
  const TestField field = makeField(type, dims, rng);
  const double range = type == fast::FieldView::kUInt8     ? 255.0
                       : type == fast::FieldView::kFloat32 ? 2000.0
                                                           : 65535.0;
  constexpr std::size_t kVectors = 64, kCount = kVectors * fast::kMaxLanes;
  std::vector<float> pos[3], level(kCount, 1.0f), normal[3], value(kCount), grad[3];
  std::vector<std::int32_t> hasNormal(kCount, 0);
  for (int a = 0; a < 3; ++a) {
    pos[a].resize(kCount);
    normal[a].assign(kCount, 0.0f);
    grad[a].assign(kCount, 0.0f);
  }
  // Even vectors lie in the interior (1 <= u < n - 2 on every axis: the row gathers); odd ones
  // anywhere in and a little beyond the grid (faces, clamping, the separate samples).
  for (std::size_t i = 0; i < kCount; ++i) {
    const bool interior = (i / fast::kMaxLanes) % 2 == 0;
    for (int a = 0; a < 3; ++a) {
      const double lo = interior ? 1.0 : -0.7, hi = interior ? dims[a] - 2.001 : dims[a] - 0.3;
      pos[a][i] = float(std::uniform_real_distribution<double>(lo, hi)(rng));
    }
  }
  // Some whole vectors on voxel centres and faces, where floor() and the clamps decide.
  for (std::size_t i = 0; i < 2 * fast::kMaxLanes; ++i)
    for (int a = 0; a < 3; ++a)
      pos[a][i] = float(1 + int(rng() % (dims[a] - 3))) + (i % 2 ? 0.5f : 0.0f);
  fast::ClassifyParams params;
  params.field = field.view;
  params.classify = false;
  params.gradient = true;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) params.gradientToWorld[3 * r + c] = r == c ? 1.0f : 0.0f;
  fast::ClassifyBatch io{};
  for (int a = 0; a < 3; ++a) {
    io.position[a] = pos[a].data();
    io.normal[a] = normal[a].data();
    io.gradient[a] = grad[a].data();
  }
  io.level = level.data();
  io.hasNormal = hasNormal.data();
  io.value = value.data();
  fast::classifyBatch(params, io, kCount);
  int failures = 0;
  for (std::size_t i = 0; i < kCount && failures < 5; ++i) {
    const double x = pos[0][i], y = pos[1][i], z = pos[2][i];
    const double expected = trilinear(field, x, y, z);
    const double g[3] = {0.5 * (trilinear(field, x + 1, y, z) - trilinear(field, x - 1, y, z)),
                         0.5 * (trilinear(field, x, y + 1, z) - trilinear(field, x, y - 1, z)),
                         0.5 * (trilinear(field, x, y, z + 1) - trilinear(field, x, y, z - 1))};
    // Float rounding of a few operations on values up to `range`; a wrong voxel is off by O(range).
    const double tolerance = 1e-5 * range;
    bool ok = std::abs(value[i] - expected) <= tolerance;
    for (int a = 0; a < 3; ++a) ok = ok && std::abs(grad[a][i] - g[a]) <= tolerance;
    if (!ok) {
      ++failures;
      ADD_FAILURE() << target << " type " << int(type) << " dims " << dims[0] << "x" << dims[1]
                    << "x" << dims[2] << " lane " << i << " at (" << x << ", " << y << ", " << z
                    << "): value " << value[i] << " vs " << expected << ", gradient (" << grad[0][i]
                    << ", " << grad[1][i] << ", " << grad[2][i] << ") vs (" << g[0] << ", " << g[1]
                    << ", " << g[2] << ")";
    }
  }
}

TEST(ClassifyKernel, ValuesAndGradientsMatchDoublePrecisionOnEveryTargetAndType) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  const int targets = forEachHighwayTarget([&](std::int64_t target) {
    for (int round = 0; round < 8; ++round)
      for (const auto type : {fast::FieldView::kUInt8, fast::FieldView::kInt16,
                              fast::FieldView::kUInt16, fast::FieldView::kFloat32})
        checkType(type, rng, hwy::TargetName(target));
  });
  EXPECT_GE(targets, 2);
}

// A batch reading positions, normals, levels and flags from the given arrays and writing every
// output into `out`: the gradient's three axes (0-2), the value (3), the TF's RGBA (4-7), the
// premultiplied colour and opacity (8-11) and the transmittance (12).
constexpr int kBatchOutputs = 13;
fast::ClassifyBatch wiredBatch(const float* const position[3], const float* const normal[3],
                               const float* level, const std::int32_t* hasNormal,
                               std::vector<float>* out) {
  fast::ClassifyBatch io{};
  for (int axis = 0; axis < 3; ++axis) {
    io.position[axis] = position[axis];
    io.normal[axis] = normal[axis];
    io.gradient[axis] = out[axis].data();
  }
  io.level = level;
  io.hasNormal = hasNormal;
  io.value = out[3].data();
  for (int c = 0; c < 4; ++c) {
    io.tf[c] = out[4 + c].data();
    io.premultiplied[c] = out[8 + c].data();
  }
  io.transmittance = out[12].data();
  return io;
}

// The step-corrected opacity α = 1 - (1 - a)^e and the transmittance τ = (1 - a)^e against
// double precision, for each of the kernel's three ways (e = 1, e = 2^-m by square roots, any
// other e by log1p and exp), opacities from 10^-4 to the largest float below 1. α within float
// rounding, and τ within 10^-5 of itself: where float's 1 - α has lost every digit (a = 0.99988
// and e = 1.93 give τ = 2.8·10^-8, and α rounds to exactly 1), the compositor takes τ
// (fast/compositor.hpp, overSample). Fails with τ computed as 1 - α.
TEST(ClassifyKernel, OpacityAndTransmittanceMatchDoublePrecisionOnEveryTarget) {
  std::mt19937 rng(1);
  const TestField field = makeField(fast::FieldView::kUInt8, {4, 4, 4}, rng);
  const float values[2] = {-1.0f, 1000.0f};
  const std::int32_t binStart[1] = {1};
  constexpr std::size_t kCount = 4 * fast::kMaxLanes;
  std::vector<float> pos(kCount, 1.5f), level(kCount, 1.0f), zeros(kCount, 0.0f), out[14];
  for (auto& o : out) o.assign(kCount, -1.0f);
  std::vector<std::int32_t> hasNormal(kCount, 0);
  const int targets = forEachHighwayTarget([&](std::int64_t target) {
    for (const float e : {1.0f, 0.5f, 0.25f, 1.93f, 3.0f, 0.3f})
      for (const float a : {1e-4f, 0.3f, 0.5f, 0.9f, 0.9998779f, 0.99999994f}) {
        float alpha[2] = {a, a}, grey[2] = {0.5f, 0.5f};
        fast::ClassifyParams params;
        params.field = field.view;
        params.tf.values = values;
        params.tf.rgba[0] = params.tf.rgba[1] = params.tf.rgba[2] = grey;
        params.tf.rgba[3] = alpha;
        params.tf.count = 2;
        params.tf.binStart = binStart;
        params.tf.bins = 1;
        params.tf.binScale = 0.0f;
        params.opacityExponent = e;
        const float* positions[3] = {pos.data(), pos.data(), pos.data()};
        const float* normals[3] = {zeros.data(), zeros.data(), zeros.data()};
        const fast::ClassifyBatch io =
            wiredBatch(positions, normals, level.data(), hasNormal.data(), out);
        fast::classifyBatch(params, io, kCount);
        const double tau = std::pow(1.0 - double(a), double(e));
        const float gotAlpha = out[11][kCount - 1], gotTau = out[12][kCount - 1];
        EXPECT_NEAR(gotAlpha, 1.0 - tau, 4e-7 * (1.0 - tau) + 1e-7)
            << hwy::TargetName(target) << " a " << a << " e " << e;
        EXPECT_NEAR(gotTau, tau, 1e-5 * tau)
            << hwy::TargetName(target) << " a " << a << " e " << e << ": alpha " << gotAlpha;
      }
  });
  EXPECT_GE(targets, 2);
}

// The ray pass hands the kernel a slot's true sample count, which the kernel rounds up to its own
// target's vector (fast/ray_pass.cpp, runKernels), so which samples share a vector depends on
// the target. That is exact only if a lane's outputs do not depend on the other lanes of its
// vector: every sample classified (value, gradient, the level's TF, shading, opacity
// correction, transmittance) within a random batch, and alone in a batch of its own copies,
// gives the same bits. Interior and face lanes mixed in one vector (the row gathers against the
// clamped samples), lanes of opacity 0 beside shaded ones, a given normal in some lanes, a
// register-held and a table transfer function, on every target.
TEST(ClassifyKernel, ALanesOutputsDoNotDependOnTheOtherLanesOfItsVector) {
  const std::uint32_t seed = testSeed();
  std::printf("seed=%u\n", seed);
  std::mt19937 rng(seed);
  const std::array<int, 3> dims{13, 11, 9};
  const TestField field = makeField(fast::FieldView::kInt16, dims, rng);
  auto randomTf = [&](int count) {
    std::vector<ControlPoint> points;
    for (int i = 0; i < count; ++i) {
      ControlPoint p;
      p.value = -30000.0f + 60000.0f * float(i) / float(count - 1);
      std::uniform_real_distribution<float> unit(0.0f, 1.0f);
      p.rgba = {unit(rng), unit(rng), unit(rng), i % 3 == 0 ? 0.0f : unit(rng)};
      points.push_back(p);
    }
    return fast::makeTransferData(TransferFunction(points));
  };
  const fast::TransferData tfs[2] = {randomTf(5), randomTf(24)};
  fast::RayLights lights;
  lights.count = 2;
  const float directions[2][3] = {{0.0f, 0.6f, 0.8f}, {1.0f, 0.0f, 0.0f}};
  for (int l = 0; l < 2; ++l)
    for (int c = 0; c < 3; ++c) {
      lights.direction[l][c] = directions[l][c];
      lights.halfway[l][c] = directions[1 - l][c];
      lights.colour[l][c] = 0.5f + 0.2f * float(c);
    }
  constexpr std::size_t kCount = 8 * fast::kMaxLanes;
  constexpr int kOutputs = kBatchOutputs;
  struct Batch {
    std::vector<float> pos[3], level, normal[3], out[kOutputs];
    std::vector<std::int32_t> hasNormal;
    Batch() {
      for (auto* v : {&pos[0], &pos[1], &pos[2], &level, &normal[0], &normal[1], &normal[2]})
        v->assign(kCount, 0.0f);
      for (auto& o : out) o.assign(kCount, 0.0f);
      hasNormal.assign(kCount, 0);
    }
    fast::ClassifyBatch io() {
      const float* positions[3] = {pos[0].data(), pos[1].data(), pos[2].data()};
      const float* normals[3] = {normal[0].data(), normal[1].data(), normal[2].data()};
      return wiredBatch(positions, normals, level.data(), hasNormal.data(), out);
    }
  };
  Batch all;
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (std::size_t i = 0; i < kCount; ++i) {
    // Mostly the interior, some lanes at and beyond the faces.
    const bool face = unit(rng) < 0.15f;
    for (int a = 0; a < 3; ++a)
      all.pos[a][i] =
          face ? -0.5f + unit(rng) * float(dims[a]) : 1.0f + unit(rng) * (float(dims[a]) - 3.01f);
    all.level[i] = unit(rng);
    all.hasNormal[i] = unit(rng) < 0.1f ? 1 : 0;
    for (int a = 0; a < 3; ++a) all.normal[a][i] = unit(rng) - 0.5f;
  }
  int compared = 0;
  const int targets = forEachHighwayTarget([&](std::int64_t target) {
    for (const fast::TransferData& tf : tfs)
      for (const float exponent : {1.0f, 0.5f, 0.7f}) {
        fast::ClassifyParams params;
        params.field = field.view;
        params.tf = tf.table;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) params.gradientToWorld[3 * r + c] = r == c ? 0.5f : 0.1f;
        params.opacityExponent = exponent;
        params.opacityScheme = true;
        params.saturation = exponent == 0.5f;
        params.gradient = true;
        params.shading = true;
        params.ambient = 0.3f, params.diffuse = 0.6f, params.specular = 0.4f;
        params.shininess = exponent == 0.7f ? 10.5f : 32.0f;
        params.shadingFadeInverse = exponent == 1.0f ? 0.0f : 1e-3f;
        params.lights = &lights;
        fast::ClassifyBatch io = all.io();
        fast::classifyBatch(params, io, kCount);
        int failures = 0;
        for (std::size_t i = 0; i < kCount && failures < 5; ++i) {
          Batch alone;
          for (std::size_t j = 0; j < kCount; ++j) {
            for (int a = 0; a < 3; ++a) {
              alone.pos[a][j] = all.pos[a][i];
              alone.normal[a][j] = all.normal[a][i];
            }
            alone.level[j] = all.level[i];
            alone.hasNormal[j] = all.hasNormal[i];
          }
          fast::ClassifyBatch one = alone.io();
          fast::classifyBatch(params, one, 1);
          for (int o = 0; o < kOutputs; ++o) {
            ++compared;
            if (std::memcmp(&alone.out[o][0], &all.out[o][i], sizeof(float)) != 0) {
              ++failures;
              ADD_FAILURE() << hwy::TargetName(target) << " seed " << seed << " TF of "
                            << tf.table.count << " points, exponent " << exponent << ": lane " << i
                            << " output " << o << " is " << all.out[o][i] << " in the batch and "
                            << alone.out[o][0] << " alone";
              break;
            }
          }
        }
      }
  });
  EXPECT_GE(targets, 2);
  EXPECT_GT(compared, 1000);
}

}  // namespace
}  // namespace idvr
