// Shared pieces of the volume readers and writers (volume_io*.cpp); not part of the public API.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <istream>
#include <optional>
#include <string>
#include <vector>

#include "idvr/volume.hpp"
#include "idvr/volume_io.hpp"

namespace idvr::detail {

// What the header of a file claims, before any voxel is read.
struct VolumeClaim {
  std::array<std::uint64_t, 3> dims{0, 0, 0};
  VoxelType type = VoxelType::UInt8;
  // Memory needed beyond the volume itself while reading (conversion buffers, ITK's own image).
  std::uint64_t extraBytes = 0;
};

// InputError unless every axis is in [1, maxDimension] and the bytes fit the budget. Called
// before allocating, so that a header that lies about its size fails fast.
void checkClaim(const std::filesystem::path& file, const VolumeClaim& claim,
                const VolumeReadOptions& options);

// Index-to-world from ITK's description of a grid: [direction * diag(spacing) | origin].
// InputError if spacing is not positive and finite or the direction is singular.
Grid makeGrid(const std::filesystem::path& file, const std::array<int, 3>& dims,
              const glm::dvec3& spacing, const glm::dvec3& origin, const glm::dmat3& direction);

// Applies the NaN/Inf policy to a float volume (no-op for integer volumes).
void applyNonFinitePolicy(const std::filesystem::path& file, Volume& volume,
                          const VolumeReadOptions& options);

// Strings compared with digit runs as numbers: "slice2.png" < "slice10.png".
bool naturalLess(const std::string& a, const std::string& b);

std::string lowerExtension(const std::filesystem::path& path);  // ".nii.gz", ".png", ...

// Regular, non-hidden files of a folder whose extension is one of `extensions`, naturally sorted.
std::vector<std::filesystem::path> filesWithExtensions(const std::filesystem::path& folder,
                                                       const std::vector<std::string>& extensions);

inline const std::vector<std::string>& stackExtensions() {
  static const std::vector<std::string> extensions{".png", ".tif", ".tiff"};
  return extensions;
}

// Writes through `writeInto(tempPath)` into a fresh sibling folder, then renames every file it
// produced next to `target` (the main file last), so that readers never see a partial file.
void writeAtomically(const std::filesystem::path& target,
                     const std::function<void(const std::filesystem::path&)>& writeInto);

// For a NRRD header with a "data file" field, before its voxels are read: each data file exists
// and, where the encoding allows knowing it without decompressing (raw, text, hex), holds the
// `elements` values of `elementSize` bytes after the header's line and byte skips. InputError
// naming the header and the field ("data file", "size", "line skip", "byte skip", "encoding")
// otherwise. Does nothing for other files and for header forms it does not parse.
void checkNrrdDataFiles(const std::filesystem::path& header, std::uint64_t elements,
                        std::uint64_t elementSize);
// The part of that check that needs no header values: each data file exists and opens. Run before
// ITK reads the header, which also opens the data files, so that their absence is named here.
void checkNrrdDataFilesExist(const std::filesystem::path& header);

// For a NRRD header, before ITK reads it: a spacing of "nan" (teem's "unknown", which ITK turns
// into 1) on any of the first three axes is an InputError naming "spacings".
void checkNrrdSpacings(const std::filesystem::path& header);

// Where a NIfTI-1 file's voxels are, as its header says (volume_io_nifti.cpp).
struct NiftiPayload {
  std::filesystem::path dataFile;  // the .nii itself, or the .img of a .hdr/.img pair
  std::uint64_t offset = 0;        // vox_offset, as the NIfTI library reads it
  std::uint64_t voxels = 0;        // the product of dim[1..dim[0]]
  std::uint64_t voxelBytes = 0;    // of the datatype; 0 when it is not one NIfTI defines
  std::string sizeText;            // "8 x 8 x 8"
  int datatype = 0;                // the NIfTI code: 2 uint8, 4 int16, 512 uint16, 16 float32, ...
  // The payload is the voxels exactly as ITK's NiftiImageIO would return them: a single-file
  // NIfTI-1 (n+1) in this machine's byte order, with no scaling (scl_slope 0 or 1, scl_inter 0).
  bool asStored = false;
};
// Reads a NIfTI-1 (or Analyze 7.5) header through zlib (.nii and .nii.gz alike) and, before ITK
// sees it, rejects what ITK would abort on or silently replace: dim[0] outside 1..7, an axis
// below 1 voxel, a pixdim that is not positive and finite, a non-finite qform (quatern_b/c/d,
// qoffset_x/y/z, qfac) or sform (srow_x/y/z) when its code is set, a vox_offset that is not a
// finite non-negative byte count. InputError naming the field; empty when the header is not
// NIfTI-1 (ITK decides).
std::optional<NiftiPayload> checkNiftiHeader(const std::filesystem::path& path);
// InputError unless the data file holds offset + voxels x voxelBytes bytes (inflated, for gzip).
// With `voxels` (room for voxels x voxelBytes bytes) and a gzip-compressed data file, the inflated
// voxels are kept there and true is returned, so that they are inflated once, not a second time
// by ITK; false when nothing was kept (an uncompressed file is only measured).
bool checkNiftiPayload(const std::filesystem::path& header, const NiftiPayload& payload,
                       void* voxels = nullptr);
// Whether the payload's data file is gzip-compressed and small enough a stream could inflate to
// offset + voxels x voxelBytes bytes (deflate expands at most about 1032-fold): only then may the
// volume be allocated before checkNiftiPayload has inflated it, so that a header that claims far
// more voxels than its file holds still fails before any voxel memory is allocated.
bool niftiPayloadMayInflate(const NiftiPayload& payload);

// For a MetaImage header (.mhd, .mha), before ITK reads it (volume_io_meta.cpp): MetaIO fails
// with "File cannot be read ... No such file or directory" on any field it cannot parse, and
// fills a short or missing payload with zeros. This parses the fields itself and names the field:
// NDims, DimSize (NDims whole numbers >= 1), ElementSpacing / ElementSize (positive, finite),
// Offset / Position / Origin, CenterOfRotation, TransformMatrix / Rotation / Orientation
// (finite), ElementType, ElementNumberOfChannels, HeaderSize, ElementDataFile (which must exist);
// then checks that the data file (or the LOCAL payload) holds the voxels, inflating it with zlib
// when CompressedData is True. `maxDimension` bounds DimSize before anything is multiplied.
void checkMetaImage(const std::filesystem::path& header, int maxDimension);

// How a payload is compressed: NRRD's gzip (members one after another, as zlib's gzread reads
// them), MetaImage's one zlib or gzip stream (as MetaIO inflates it).
enum class Compressed { GzipMembers, OneZlibOrGzipStream };
// Bytes that inflating the stream at `in` gives, up to `needed` (volume_io_inflate.cpp); `cause`
// is set when the data is damaged, or is not compressed at all.
std::uint64_t inflatedLength(std::istream& in, std::uint64_t needed, Compressed format,
                             std::string& cause);
// True when the zlib or gzip stream at `in` inflates to its end (for gzip, its trailer checked
// too); else false with `cause` set (the input ends early, or the data is damaged).
bool compressedStreamEnds(std::istream& in, std::string& cause);

// Readers and writers of each family.
Volume readItkFile(const std::filesystem::path& path, const VolumeReadOptions& options);
bool folderHasDicomSeries(const std::filesystem::path& folder);
Volume readDicomSeries(const std::filesystem::path& folder, const VolumeReadOptions& options);
Volume readImageStackFolder(const std::filesystem::path& folder, const VolumeReadOptions& options);
Volume readImageStackPattern(const std::filesystem::path& pattern,
                             const VolumeReadOptions& options);
Volume readRawFile(const std::filesystem::path& path, const RawLayout& layout,
                   const VolumeReadOptions& options);

void writeItkFile(const std::filesystem::path& path, const Volume& volume);
void writeRawFile(const std::filesystem::path& path, const Volume& volume);

inline const char* supportedFormatsText() {
  return "supported: NIfTI (.nii, .nii.gz), NRRD (.nrrd, .nhdr), MetaImage (.mha, .mhd), a "
         "folder holding one DICOM series, PNG/TIFF slice stacks (a folder or a printf pattern "
         "such as slice%04d.png), and .raw with a stated layout";
}

}  // namespace idvr::detail
