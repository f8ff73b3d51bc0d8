// A scalar voxel grid with its index-to-world placement. Voxels keep their stored type so that
// memory stays at the raw size (uint8 volumes are not widened to float); value() converts.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "idvr/large_buffer.hpp"

namespace idvr {

enum class VoxelType : std::uint8_t { UInt8, Int16, UInt16, Float32 };

std::size_t voxelSize(VoxelType type);
const char* voxelTypeName(VoxelType type);

// A raw file has no header: the caller states its layout.
struct RawLayout {
  std::array<int, 3> dims{0, 0, 0};
  VoxelType type = VoxelType::UInt8;
  glm::dvec3 spacing{1.0, 1.0, 1.0};
  bool bigEndian = false;
  std::uint64_t headerBytes = 0;  // bytes to skip before the first voxel
};

// Placement of a voxel grid. Voxel (i,j,k) has its centre at indexToWorld * (i,j,k,1); the grid
// covers index space [-0.5, dims-0.5] on each axis (nearest-voxel cells). indexToWorld includes
// spacing, direction cosines and origin, as ITK reports them (LPS world for medical formats).
struct Grid {
  std::array<int, 3> dims{0, 0, 0};
  glm::dvec3 spacing{1.0, 1.0, 1.0};
  glm::dmat4 indexToWorld{1.0};

  std::size_t voxelCount() const {
    return std::size_t(dims[0]) * std::size_t(dims[1]) * std::size_t(dims[2]);
  }
  glm::dmat4 worldToIndex() const { return glm::inverse(indexToWorld); }
  // Two grids match when dimensions agree and their placements agree to 1e-4 of a voxel.
  bool sameAs(const Grid& other) const;
  // Where `other`'s voxels lie farthest from ours (in our voxels): the largest offset over the
  // eight corners (the map between the index spaces is affine), and the corner's index in
  // `corner`. Dimensions are this grid's; NaN placements give NaN.
  double largestCornerOffset(const Grid& other, glm::dvec3* corner = nullptr) const;
};

class Volume {
 public:
  Volume() = default;
  // Zero-filled. InputError (field "dimensions") if an axis is below 1 or the size overflows.
  Volume(Grid grid, VoxelType type);

  const Grid& grid() const { return grid_; }
  Grid& grid() { return grid_; }
  VoxelType type() const { return type_; }
  const std::array<int, 3>& dims() const { return grid_.dims; }

  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(grid_.dims[0]) *
                                (std::size_t(j) + std::size_t(grid_.dims[1]) * std::size_t(k));
  }
  // Value of voxel (i,j,k) as float; indices must be inside the grid.
  float value(int i, int j, int k) const { return valueAt(index(i, j, k)); }
  float valueAt(std::size_t linear) const {
    switch (type_) {
      case VoxelType::UInt8: return float(bytes_[linear]);
      case VoxelType::Int16:
        return float(reinterpret_cast<const std::int16_t*>(bytes_.data())[linear]);
      case VoxelType::UInt16:
        return float(reinterpret_cast<const std::uint16_t*>(bytes_.data())[linear]);
      case VoxelType::Float32: return reinterpret_cast<const float*>(bytes_.data())[linear];
    }
    return 0.0f;
  }
  // Converts to the type: integers round half away from zero and saturate (NaN stores 0).
  void setValueAt(std::size_t linear, float v);

  template <typename T>
  T* data() {
    return reinterpret_cast<T*>(bytes_.data());
  }
  template <typename T>
  const T* data() const {
    return reinterpret_cast<const T*>(bytes_.data());
  }
  std::size_t byteCount() const { return bytes_.empty() ? 0 : bytes_.size() - kReadSlack; }
  // Zero bytes after the last voxel: SIMD code may read the 32-bit word at any voxel's byte
  // offset (there is no 8- or 16-bit gather) without reading past the allocation.
  static constexpr std::size_t kReadSlack = 4;

  // Smallest and largest value over all voxels (finite values only for float volumes); (0, 0)
  // when there is none.
  std::pair<float, float> valueRange() const;

  // The voxels that are NaN or infinite (float volumes only: integer voxels always are finite),
  // and the first of them in i, j, k.
  struct NonFiniteVoxels {
    std::size_t count = 0;
    std::array<std::size_t, 3> first{0, 0, 0};
  };
  NonFiniteVoxels nonFiniteVoxels() const;

  // Where it came from, for messages ("../shared/data/brats/t1c.nii.gz").
  std::string sourcePath;
  // The layout it was read with, when it came from a headerless file: what reading it again
  // takes (a message that prints a command for the file states it).
  std::optional<RawLayout> rawLayout;

 private:
  Grid grid_;
  VoxelType type_ = VoxelType::UInt8;
  LargeVector<std::uint8_t> bytes_;
};

}  // namespace idvr
