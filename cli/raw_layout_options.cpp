#include "raw_layout_options.hpp"

#include "cli_support.hpp"
#include "idvr/error.hpp"

namespace idvr::cli {

namespace {

VoxelType parseVoxelType(const RawLayoutOptions& o) {
  std::string valid;
  for (VoxelType t : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32}) {
    if (o.type == voxelTypeName(t)) return t;
    valid += std::string(valid.empty() ? "" : ", ") + voxelTypeName(t);
  }
  throw InputError("", o.option("type"),
                   "unknown voxel type '" + o.type + "' (valid: " + valid + ")");
}

}  // namespace

void addRawLayoutOptions(CLI::App* app, RawLayoutOptions& o, const std::string& whose) {
  app->add_option(o.option("dims"), o.dims, "X Y Z: dimensions of " + whose + " as a raw file")
      ->expected(3)
      ->transform(decimalInteger());
  app->add_option(
         o.option("type"), o.type,
         "Voxel type of " + whose + " as a raw file: uint8 (default), int16, uint16 or float32")
      ->check(nonEmpty());
  app->add_option(o.option("spacing"), o.spacing,
                  "SX SY SZ: voxel spacing of " + whose + " as a raw file (default 1 1 1)")
      ->expected(3)
      ->transform(decimalNumber());
  app->add_flag(o.option("big-endian"), o.bigEndian, whose + " as a raw file is big-endian");
  app->add_option(o.option("header-bytes"), o.headerBytes,
                  "Bytes to skip before the first voxel of " + whose + " as a raw file")
      ->transform(decimalInteger());
}

std::optional<RawLayout> rawLayoutFrom(const RawLayoutOptions& o, const std::string& file,
                                       int maxDimension) {
  if (!o.given()) return std::nullopt;
  if (o.dims.empty())
    throw InputError(file, o.option("dims"),
                     "raw layout options need " + o.option("dims") + " X Y Z");
  RawLayout raw;
  for (int axis = 0; axis < 3; ++axis) {
    if (o.dims[axis] < 1 || o.dims[axis] > maxDimension)
      throw InputError(file, o.option("dims"),
                       "dimension " + std::to_string(o.dims[axis]) + " is outside 1.." +
                           std::to_string(maxDimension));
    raw.dims[axis] = o.dims[axis];
  }
  if (!o.type.empty()) raw.type = parseVoxelType(o);
  if (!o.spacing.empty()) {
    for (int axis = 0; axis < 3; ++axis) {
      requireFinite(o.spacing[axis], o.option("spacing"));
      if (!(o.spacing[axis] > 0.0))
        throw InputError(file, o.option("spacing"), "spacing must be positive");
      raw.spacing[axis] = o.spacing[axis];
    }
  }
  raw.bigEndian = o.bigEndian;
  if (o.headerBytes) {
    if (*o.headerBytes < 0)
      throw InputError(file, o.option("header-bytes"),
                       "must not be negative (got " + std::to_string(*o.headerBytes) + ")");
    raw.headerBytes = std::uint64_t(*o.headerBytes);
  }
  return raw;
}

}  // namespace idvr::cli
