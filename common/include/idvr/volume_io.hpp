// Reading and writing volumes. Formats: NIfTI (.nii, .nii.gz), NRRD (.nrrd, detached .nhdr),
// MetaImage (.mha, .mhd) and DICOM series (a folder) through ITK; 2D image stacks (a folder of
// PNG/TIFF slices, or a printf pattern like "slice%04d.png") through OpenImageIO; raw files with
// explicit dimensions and type. Every failure is an InputError naming the file.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "idvr/error.hpp"
#include "idvr/volume.hpp"

namespace idvr {

// What to do with NaN and ±Inf voxels of a float volume.
enum class NonFinitePolicy : std::uint8_t {
  Reject,   // InputError naming the file, the count and the first such voxel (the default)
  Replace,  // NaN -> replaceWith, +Inf -> largest finite value, -Inf -> smallest finite value
            // (of the volume's own finite values; replaceWith if it has none)
};

// What readVolume throws for non-finite voxels under NonFinitePolicy::Reject (field "voxels").
// Its message asks for the Replace policy in the library's terms; a caller that offers the
// policy under another name (a scene field, a command-line option) rethrows with describe() and
// its own spelling of it.
class NonFiniteVoxelsError : public InputError {
 public:
  NonFiniteVoxelsError(const std::string& file, std::size_t count,
                       const std::array<std::size_t, 3>& first);
  std::size_t count() const { return count_; }
  const std::array<std::size_t, 3>& first() const { return first_; }
  // "3 non-finite voxels (NaN or Inf), the first at (i,j,k) = (1, 2, 3)"
  std::string describe() const { return describe(count_, first_); }
  static std::string describe(std::size_t count, const std::array<std::size_t, 3>& first);

 private:
  std::size_t count_;
  std::array<std::size_t, 3> first_;
};

struct VolumeReadOptions {
  std::optional<RawLayout> raw;  // required for .raw files (and any file read as raw)
  NonFinitePolicy nonFinite = NonFinitePolicy::Reject;
  float replaceWith = 0.0f;
  // Checked against the header's claims before any voxel memory is allocated.
  std::uint64_t memoryBudgetBytes = std::uint64_t(8) << 30;
  int maxDimension = 16384;  // per axis
};

// Reads a volume; the kind is chosen from the path: a folder is a DICOM series or an image stack
// (whichever its files are), a pattern with '%' is an image stack, .raw (or options.raw set) is
// raw, anything else goes to ITK. float64 data is read as float32; other voxel types
// (int32, RGB, ...) are an InputError.
// - A folder holding any .png/.tif/.tiff file is a stack of those (natural name order: s2 < s10),
//   otherwise it must hold exactly one DICOM series. A pattern ("slice%04d.png", one %d) starts
//   at the lowest number whose file exists and runs to the first gap.
// - Stack slices are single-channel 8-bit (uint8), 16-bit (uint16, int16) or float images, all of
//   one size and format. Slice n is z = n; pixel row 0 (the top row) is y = 0, column 0 is x = 0.
//   Spacing is 1 and the origin 0.
// - A raw file must be exactly headerBytes + voxels * voxelSize bytes long.
// - 2-D images become one slice (z = 1); 4-D images are accepted only with one time point.
Volume readVolume(const std::filesystem::path& path, const VolumeReadOptions& options = {});

// Writes through ITK by extension (.nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd) or as headerless
// .raw; written to a temporary file and renamed. Used by `idvr phantom` and by tests.
void writeVolume(const std::filesystem::path& path, const Volume& volume);

// One-line-per-fact description for `idvr info`: format, dimensions, voxel type, spacing, value
// range, and the index-to-world transform.
std::string describeVolume(const std::filesystem::path& path, const Volume& volume);

// The idvr command-line options that read a headerless file of this layout
// ("--raw-dims 4 3 2 --raw-type uint8 --raw-spacing 0.5 0.5 2"; `prefix` "like-" gives
// --like-raw-dims ...), leaving out the spacing, byte order and header at their defaults.
// Spacings are written in the fewest digits that read back as the same double.
std::string rawLayoutArguments(const RawLayout& layout, const std::string& prefix = "");

}  // namespace idvr
