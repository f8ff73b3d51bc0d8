#include "idvr/volume_resample.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "idvr/error.hpp"
#include "idvr/parallel.hpp"

namespace idvr {

namespace {

// The range a voxel type stores exactly, for the fill value.
bool fits(VoxelType type, float v) {
  switch (type) {
    case VoxelType::UInt8: return v >= 0.0f && v <= 255.0f && v == std::floor(v);
    case VoxelType::Int16: return v >= -32768.0f && v <= 32767.0f && v == std::floor(v);
    case VoxelType::UInt16: return v >= 0.0f && v <= 65535.0f && v == std::floor(v);
    case VoxelType::Float32: return true;  // NaN and infinities included
  }
  return false;
}

// Inside the cells of an axis of n voxels: [-0.5, n - 0.5]. NaN is outside.
bool insideCells(double u, int n) { return u >= -0.5 && u <= double(n) - 0.5; }

}  // namespace

ResampleResult resampleOnto(const Volume& source, const Grid& target, Interpolation interpolation,
                            float fill) {
  if (!fits(source.type(), fill)) {
    std::ostringstream text;
    text << "the fill value " << fill << " is not a " << voxelTypeName(source.type())
         << " value (the source's voxel type)";
    throw InputError("", "fill", text.str());
  }
  ResampleResult result{Volume(target, source.type()), 0};
  Volume& out = result.volume;
  const std::array<int, 3> n = source.dims();
  // Target index -> source index is affine: origin plus one column per target axis.
  const glm::dmat4 map = source.grid().worldToIndex() * target.indexToWorld;
  const glm::dvec3 origin(map[3]);
  const glm::dvec3 stepX(map[0]), stepY(map[1]), stepZ(map[2]);
  std::atomic<std::size_t> outside{0};

  parallelFor(0, target.dims[2], [&](int k) {
    std::size_t outsideHere = 0;
    for (int j = 0; j < target.dims[1]; ++j) {
      const glm::dvec3 row = origin + double(j) * stepY + double(k) * stepZ;
      std::size_t linear = out.index(0, j, k);
      for (int i = 0; i < target.dims[0]; ++i, ++linear) {
        const glm::dvec3 u = row + double(i) * stepX;
        if (!insideCells(u.x, n[0]) || !insideCells(u.y, n[1]) || !insideCells(u.z, n[2])) {
          out.setValueAt(linear, fill);
          ++outsideHere;
          continue;
        }
        if (interpolation == Interpolation::Nearest) {
          // floor(u + 1/2), kept inside: u = n - 0.5 exactly is the last voxel's far face.
          int idx[3];
          for (int a = 0; a < 3; ++a) idx[a] = std::clamp(int(std::floor(u[a] + 0.5)), 0, n[a] - 1);
          out.setValueAt(linear, source.value(idx[0], idx[1], idx[2]));
          continue;
        }
        int lo[3], hi[3];
        double w[3];
        for (int a = 0; a < 3; ++a) {
          const double c = std::clamp(u[a], 0.0, double(n[a] - 1));
          lo[a] = std::min(int(std::floor(c)), n[a] - 1);
          hi[a] = std::min(lo[a] + 1, n[a] - 1);
          w[a] = c - double(lo[a]);
        }
        double value = 0.0;
        for (int corner = 0; corner < 8; ++corner) {
          const int x = corner & 1 ? hi[0] : lo[0], y = corner & 2 ? hi[1] : lo[1],
                    z = corner & 4 ? hi[2] : lo[2];
          const double weight = (corner & 1 ? w[0] : 1.0 - w[0]) *
                                (corner & 2 ? w[1] : 1.0 - w[1]) * (corner & 4 ? w[2] : 1.0 - w[2]);
          // A zero weight must not carry a NaN neighbour in: 0 * NaN is NaN.
          if (weight != 0.0) value += weight * double(source.value(x, y, z));
        }
        out.setValueAt(linear, float(value));
      }
    }
    outside.fetch_add(outsideHere, std::memory_order_relaxed);
  });
  result.outsideCount = outside.load();
  out.sourcePath = source.sourcePath;
  return result;
}

}  // namespace idvr
