// The SIMD part of the fast backend: classification of a batch of samples of one object along
// one ray (trilinear by 32-bit gathers from the padded float copy, world gradients, the exact
// piecewise-linear transfer function, the opacity/saturation level, opacity correction and
// Blinn–Phong). Compiled for every Highway target; dispatched at run time (kernels.cpp).
#pragma once

#include <cstddef>
#include <cstdint>

namespace idvr::fast {

// Batches are padded to a multiple of this many lanes (the widest target, AVX-512 floats).
inline constexpr int kMaxLanes = 16;
inline constexpr int kMaxLights = 16;

// A field in its own voxel type (there is no 8- or 16-bit gather: the kernel gathers the 32-bit
// word at each voxel's byte offset and keeps the voxel's bytes, so the buffer ends with at least
// 3 bytes of slack). Steps are 0 along an axis of one voxel, so that corner i0 + 1 exists.
struct FieldView {
  const std::uint8_t* bytes = nullptr;
  enum Type : int { kUInt8, kInt16, kUInt16, kFloat32 } type = kFloat32;
  int dims[3] = {0, 0, 0};
  std::int32_t step[3] = {0, 0, 0};  // in voxels: 1, nx, nx·ny (0 where the axis has one voxel)
};

// The transfer function as structure-of-arrays plus a bin table that gives, for any value, a
// control point index at or below the first point above it (see kernels.cpp).
struct TransferTable {
  const float* values = nullptr;
  const float* rgba[4] = {nullptr, nullptr, nullptr, nullptr};
  int count = 0;
  const std::int32_t* binStart = nullptr;
  // With 2 <= count <= kMaxLanes: 5 rows of kMaxLanes floats (the values, then r, g, b, a), each
  // padded by repeating the last point, so that any target loads a register-held TF directly.
  const float* lanes = nullptr;
  int bins = 0;
  float binOrigin = 0.0f, binScale = 0.0f;
};

// The lights as one ray sees them (halfway vectors depend on the view direction).
struct RayLights {
  int count = 0;
  float direction[kMaxLights][3];  // unit vector towards the light
  float halfway[kMaxLights][3];    // normalise(light + view)
  float colour[kMaxLights][3];
};

struct ClassifyParams {
  FieldView field;
  TransferTable tf;
  float gradientToWorld[9];      // row-major: g_world[r] = sum_c m[3r + c] g_index[c]
  float opacityExponent = 1.0f;  // Δt/Δu
  bool opacityScheme = false;    // scale opacity (and saturation) by the level
  bool saturation = false;
  bool classify = true;   // transfer function and premultiplied colour
  bool gradient = false;  // world gradient (or the given normal) into the outputs
  bool shading = false;   // Blinn–Phong with the gradient (classify must be on)
  float ambient = 0, diffuse = 0, specular = 0, shininess = 0;
  // 1 / g_flat (shadingFadeGradient; 0: none): a gradient's shading fades in over lengths 0 ..
  // g_flat (docs/model.md 5); a given normal's is whole.
  float shadingFadeInverse = 0;
  const RayLights* lights = nullptr;  // with shading
};

// Structure-of-arrays batch; every array holds `count` rounded up to kMaxLanes entries. The
// kernel computes `count` rounded up to its target's lanes: the lanes past `count` read the
// padding (which must hold finite inputs) and write outputs that mean nothing; no lane's outputs
// depend on the other lanes of its vector.
struct ClassifyBatch {
  const float* position[3];  // continuous index-space position
  const float* level;        // level of sparseness S used by the opacity scheme
  const float* normal[3];    // override normal (countersink), where hasNormal != 0
  const std::int32_t* hasNormal;
  float* value;             // interpolated field value
  float* tf[4];             // transfer function RGBA after the opacity/saturation level
  float* premultiplied[4];  // shaded colour · alpha, alpha (alpha step-corrected)
  // 1 - alpha, computed without its cancellation near alpha = 1 (null: not written)
  float* transmittance = nullptr;
  float* gradient[3];  // world gradient, or the override normal
};

void classifyBatch(const ClassifyParams& params, const ClassifyBatch& batch, std::size_t count);

// The targets compiled into this binary and the one the dispatcher would pick (for tests).
std::int64_t compiledTargets();

}  // namespace idvr::fast
