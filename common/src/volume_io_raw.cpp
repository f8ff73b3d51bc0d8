// Headerless raw volumes: the caller states the layout; the file must match it exactly.
#include <algorithm>
#include <bit>
#include <fstream>

#include "idvr/error.hpp"
#include "volume_io_detail.hpp"

namespace fs = std::filesystem;

namespace idvr::detail {

namespace {

void swapBytes(std::uint8_t* bytes, std::size_t byteCount, std::size_t wordSize) {
  if (wordSize == 1) return;
  for (std::size_t n = 0; n + wordSize <= byteCount; n += wordSize) {
    std::reverse(bytes + n, bytes + n + wordSize);
  }
}

}  // namespace

Volume readRawFile(const fs::path& path, const RawLayout& layout,
                   const VolumeReadOptions& options) {
  const std::string file = path.string();
  VolumeClaim claim;
  for (int axis = 0; axis < 3; ++axis) {
    if (layout.dims[axis] < 1) {
      throw InputError(file, "dimensions",
                       "raw dimensions must be at least 1 on each axis, got " +
                           std::to_string(layout.dims[0]) + " x " + std::to_string(layout.dims[1]) +
                           " x " + std::to_string(layout.dims[2]));
    }
    claim.dims[axis] = std::uint64_t(layout.dims[axis]);
  }
  claim.type = layout.type;
  checkClaim(path, claim, options);

  const std::uint64_t voxelBytes =
      claim.dims[0] * claim.dims[1] * claim.dims[2] * voxelSize(layout.type);
  const std::uint64_t expected = layout.headerBytes + voxelBytes;
  std::error_code ec;
  const std::uint64_t found = fs::file_size(path, ec);
  if (ec) throw InputError(file, "", "cannot read the file size: " + ec.message());
  const std::string layoutText =
      "header " + std::to_string(layout.headerBytes) + " + " + std::to_string(layout.dims[0]) +
      " x " + std::to_string(layout.dims[1]) + " x " + std::to_string(layout.dims[2]) + " " +
      voxelTypeName(layout.type) + " voxels";
  if (found < expected) {
    throw InputError(file, "size",
                     "truncated: expected " + std::to_string(expected) + " bytes (" + layoutText +
                         "), found " + std::to_string(found));
  }
  if (found > expected) {
    // A longer file usually means the stated layout is wrong (dimensions or type), so reading a
    // prefix would silently give garbage.
    throw InputError(file, "size",
                     "the layout (" + layoutText + ") needs exactly " + std::to_string(expected) +
                         " bytes, the file has " + std::to_string(found) +
                         ": the dimensions or the voxel type are wrong");
  }

  const glm::dmat3 identity(1.0);
  Volume volume(makeGrid(path, layout.dims, layout.spacing, glm::dvec3(0.0), identity),
                layout.type);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(file, "", "cannot open for reading");
  in.seekg(std::streamoff(layout.headerBytes));
  in.read(reinterpret_cast<char*>(volume.data<std::uint8_t>()), std::streamsize(voxelBytes));
  if (!in || std::uint64_t(in.gcount()) != voxelBytes) {
    throw InputError(file, "",
                     "read error after " + std::to_string(in.gcount()) + " of " +
                         std::to_string(voxelBytes) + " voxel bytes");
  }
  const bool hostBig = std::endian::native == std::endian::big;
  if (layout.bigEndian != hostBig) {
    swapBytes(volume.data<std::uint8_t>(), volume.byteCount(), voxelSize(layout.type));
  }
  return volume;
}

void writeRawFile(const fs::path& path, const Volume& volume) {
  // Headerless output is little-endian whatever the host, so that a RawLayout with the default
  // bigEndian = false reads it back.
  std::vector<std::uint8_t> swapped;
  const std::uint8_t* bytes = volume.data<std::uint8_t>();
  if (std::endian::native == std::endian::big && voxelSize(volume.type()) > 1) {
    swapped.assign(bytes, bytes + volume.byteCount());
    swapBytes(swapped.data(), swapped.size(), voxelSize(volume.type()));
    bytes = swapped.data();
  }
  writeAtomically(path, [&](const fs::path& staged) {
    std::ofstream out(staged, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes), std::streamsize(volume.byteCount()));
    out.close();
    if (!out) throw InputError(path.string(), "", "write error");
  });
}

}  // namespace idvr::detail
