#include "idvr/volume.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "idvr/error.hpp"

namespace idvr {

std::size_t voxelSize(VoxelType type) {
  switch (type) {
    case VoxelType::UInt8: return 1;
    case VoxelType::Int16: return 2;
    case VoxelType::UInt16: return 2;
    case VoxelType::Float32: return 4;
  }
  return 1;
}

const char* voxelTypeName(VoxelType type) {
  switch (type) {
    case VoxelType::UInt8: return "uint8";
    case VoxelType::Int16: return "int16";
    case VoxelType::UInt16: return "uint16";
    case VoxelType::Float32: return "float32";
  }
  return "unknown";
}

double Grid::largestCornerOffset(const Grid& other, glm::dvec3* corner) const {
  // The map from the other grid's index space into ours is affine, so its largest deviation from
  // the identity over the whole grid is reached at one of the eight corners.
  const glm::dmat4 otherToThis = worldToIndex() * other.indexToWorld;
  double largest = 0.0;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 p((c & 1) ? dims[0] - 1 : 0, (c & 2) ? dims[1] - 1 : 0,
                       (c & 4) ? dims[2] - 1 : 0);
    const glm::dvec3 q(otherToThis * glm::dvec4(p, 1.0));
    double offset = 0.0;  // the largest per axis: sameAs allows 1e-4 on each
    for (int axis = 0; axis < 3; ++axis) {
      const double d = std::abs(q[axis] - p[axis]);
      offset = d > offset || std::isnan(d) ? d : offset;
    }
    if (!(offset <= largest)) {  // NaN too
      largest = offset;
      if (corner) *corner = p;
      if (std::isnan(offset)) break;
    }
  }
  return largest;
}

bool Grid::sameAs(const Grid& other) const {
  return dims == other.dims && largestCornerOffset(other) <= 1e-4;  // false for NaN
}

Volume::Volume(Grid grid, VoxelType type) : grid_(grid), type_(type) {
  const auto& d = grid_.dims;
  if (d[0] < 1 || d[1] < 1 || d[2] < 1) {
    throw InputError("", "dimensions",
                     "volume dimensions must be at least 1 on each axis, got " +
                         std::to_string(d[0]) + " x " + std::to_string(d[1]) + " x " +
                         std::to_string(d[2]));
  }
  // Three ints can multiply past size_t; check before the vector sees the product.
  const std::size_t limit = std::numeric_limits<std::size_t>::max() / voxelSize(type);
  std::size_t count = 1;
  for (int axis = 0; axis < 3; ++axis) {
    if (count > limit / std::size_t(d[axis])) {
      throw InputError("", "dimensions",
                       "volume of " + std::to_string(d[0]) + " x " + std::to_string(d[1]) + " x " +
                           std::to_string(d[2]) + " voxels does not fit in memory");
    }
    count *= std::size_t(d[axis]);
  }
  bytes_.assign(count * voxelSize(type) + kReadSlack, 0);
}

namespace {

// Round half away from zero (std::round), then clamp into the integer type; NaN becomes 0 so
// that an integer volume never holds an undefined conversion.
template <typename T>
T toInteger(float v) {
  if (std::isnan(v)) return T(0);
  const double r = std::round(double(v));
  if (r <= double(std::numeric_limits<T>::lowest())) return std::numeric_limits<T>::lowest();
  if (r >= double(std::numeric_limits<T>::max())) return std::numeric_limits<T>::max();
  return T(r);
}

template <typename T>
std::pair<float, float> rangeOf(const T* values, std::size_t count) {
  bool any = false;
  T lo{}, hi{};
  for (std::size_t n = 0; n < count; ++n) {
    const T v = values[n];
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(v)) continue;
    }
    if (!any) {
      lo = hi = v;
      any = true;
    } else {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  if (!any) return {0.0f, 0.0f};
  return {float(lo), float(hi)};
}

}  // namespace

void Volume::setValueAt(std::size_t linear, float v) {
  switch (type_) {
    case VoxelType::UInt8: data<std::uint8_t>()[linear] = toInteger<std::uint8_t>(v); return;
    case VoxelType::Int16: data<std::int16_t>()[linear] = toInteger<std::int16_t>(v); return;
    case VoxelType::UInt16: data<std::uint16_t>()[linear] = toInteger<std::uint16_t>(v); return;
    case VoxelType::Float32: data<float>()[linear] = v; return;
  }
}

std::pair<float, float> Volume::valueRange() const {
  const std::size_t count = byteCount() / voxelSize(type_);
  switch (type_) {
    case VoxelType::UInt8: return rangeOf(data<std::uint8_t>(), count);
    case VoxelType::Int16: return rangeOf(data<std::int16_t>(), count);
    case VoxelType::UInt16: return rangeOf(data<std::uint16_t>(), count);
    case VoxelType::Float32: return rangeOf(data<float>(), count);
  }
  return {0.0f, 0.0f};
}

Volume::NonFiniteVoxels Volume::nonFiniteVoxels() const {
  NonFiniteVoxels result;
  if (type_ != VoxelType::Float32) return result;
  const float* values = data<float>();
  const std::size_t count = grid_.voxelCount();
  std::size_t firstIndex = 0;
  for (std::size_t n = 0; n < count; ++n)
    if (!std::isfinite(values[n]) && result.count++ == 0) firstIndex = n;
  if (result.count > 0) {
    const std::size_t nx = std::size_t(grid_.dims[0]), ny = std::size_t(grid_.dims[1]);
    result.first = {firstIndex % nx, (firstIndex / nx) % ny, firstIndex / (nx * ny)};
  }
  return result;
}

}  // namespace idvr
