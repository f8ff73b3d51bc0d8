// The NIfTI-1 header (and the Analyze 7.5 header it extends) checked by idvr itself, before ITK
// reads it, and the payload checked against it before the voxels are read. ITK 5.2 (its NIfTI
// library and vnl) would otherwise abort the process on a non-finite sform or qform, read a
// negative dimension as 1, replace a NaN, infinite or zero pixdim by 1, and fill the voxels of a
// truncated or short file with zeros, all without an error. Debian's ITK 5.2 reads NIfTI-1 only
// (its niftilib has no nifti2_io), so a NIfTI-2 header is left to ITK, which refuses it. Kept out
// of volume_io_itk.cpp because it needs no ITK header (and so gets the fuzz build's
// instrumentation).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <zlib.h>

#include "idvr/error.hpp"
#include "volume_io_detail.hpp"

namespace fs = std::filesystem;

namespace idvr::detail {

namespace {

constexpr int kHeaderBytes = 348;

// A gzFile that is closed on every path. zlib reads an uncompressed file through the same calls
// (gzdirect), so one reader serves .nii, .nii.gz and a .hdr/.img pair.
class GzFile {
 public:
  explicit GzFile(const fs::path& path) : file_(gzopen(path.c_str(), "rb")) {}
  ~GzFile() {
    if (file_ != nullptr) gzclose(file_);
  }
  GzFile(const GzFile&) = delete;
  GzFile& operator=(const GzFile&) = delete;
  gzFile get() const { return file_; }
  explicit operator bool() const { return file_ != nullptr; }

 private:
  gzFile file_;
};

class HeaderBytes {
 public:
  HeaderBytes(const unsigned char* bytes, bool swap) : bytes_(bytes), swap_(swap) {}
  template <typename T>
  T get(std::size_t offset) const {
    unsigned char raw[sizeof(T)];
    std::memcpy(raw, bytes_ + offset, sizeof(T));
    if (swap_) {
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(raw[i], raw[sizeof(T) - 1 - i]);
    }
    T value;
    std::memcpy(&value, raw, sizeof(T));
    return value;
  }
  std::int16_t i16(std::size_t offset) const { return get<std::int16_t>(offset); }
  float f32(std::size_t offset) const { return get<float>(offset); }

 private:
  const unsigned char* bytes_;
  bool swap_;
};

// Bytes per voxel of a NIfTI datatype code; 0 for a code this does not know (ITK decides).
std::uint64_t datatypeBytes(int datatype) {
  switch (datatype) {
    case 2: return 1;      // uint8
    case 4: return 2;      // int16
    case 8: return 4;      // int32
    case 16: return 4;     // float32
    case 32: return 8;     // complex64
    case 64: return 8;     // float64
    case 128: return 3;    // RGB24
    case 256: return 1;    // int8
    case 512: return 2;    // uint16
    case 768: return 4;    // uint32
    case 1024: return 8;   // int64
    case 1280: return 8;   // uint64
    case 1536: return 16;  // float128
    case 1792: return 16;  // complex128
    case 2048: return 32;  // complex256
    case 2304: return 4;   // RGBA32
    default: return 0;
  }
}

std::string number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", v);
  return text;
}

// The data file of a .hdr/.img pair, as the NIfTI library looks for it.
fs::path imageFileOf(const fs::path& header) {
  std::string base = header.string();
  for (const char* suffix : {".gz", ".GZ"}) {
    if (base.size() > 3 && base.compare(base.size() - 3, 3, suffix) == 0)
      base.resize(base.size() - 3);
  }
  if (base.size() > 4) base.resize(base.size() - 4);  // ".hdr"
  std::error_code ec;
  for (const char* ext : {".img", ".IMG", ".img.gz", ".IMG.gz"}) {
    if (fs::exists(base + ext, ec)) return base + ext;
  }
  return base + ".img";
}

}  // namespace

std::optional<NiftiPayload> checkNiftiHeader(const fs::path& path) {
  const std::string file = path.string();
  GzFile in(path);
  if (!in) throw InputError(file, "", "cannot be opened");
  unsigned char bytes[kHeaderBytes];
  const int got = gzread(in.get(), bytes, kHeaderBytes);
  if (got < 4) return std::nullopt;  // not a header this knows; ITK decides
  std::int32_t sizeofHdr;
  std::memcpy(&sizeofHdr, bytes, 4);
  bool swap = false;
  if (sizeofHdr != kHeaderBytes) {
    swap = __builtin_bswap32(std::uint32_t(sizeofHdr)) == std::uint32_t(kHeaderBytes);
    if (!swap) return std::nullopt;  // NIfTI-2 (540) or not NIfTI at all: ITK decides
  }
  if (got < kHeaderBytes) {
    throw InputError(file, "header",
                     "truncated: the NIfTI header is 348 bytes, the file holds " +
                         std::to_string(std::max(got, 0)));
  }
  const HeaderBytes h(bytes, swap);
  const bool nifti =
      std::memcmp(bytes + 344, "n+1", 4) == 0 || std::memcmp(bytes + 344, "ni1", 4) == 0;
  const bool oneFile = std::memcmp(bytes + 344, "n+1", 4) == 0;

  const int ndim = h.i16(40);
  if (ndim < 1 || ndim > 7) {
    throw InputError(
        file, "dim[0]",
        "the number of dimensions is " + std::to_string(ndim) + "; NIfTI allows 1 to 7");
  }
  std::uint64_t voxels = 1;
  std::string sizeText;
  for (int axis = 1; axis <= ndim; ++axis) {
    const int n = h.i16(40 + 2 * axis);
    if (n < 1) {
      throw InputError(file, "dim[" + std::to_string(axis) + "]",
                       "axis " + std::to_string(axis - 1) + " has " + std::to_string(n) +
                           " voxels; every axis needs at least 1");
    }
    voxels *= std::uint64_t(n);  // at most 32767^7 < 2^105: saturated below by the 7-axis bound
    if (voxels > (std::uint64_t(1) << 62)) voxels = std::uint64_t(1) << 62;
    sizeText += (axis > 1 ? " x " : "") + std::to_string(n);
  }

  const short qformCode = nifti ? h.i16(252) : 0;
  const short sformCode = nifti ? h.i16(254) : 0;
  // The spacing of every axis that ITK uses. (In a qform the NIfTI library replaces a pixdim that
  // is not positive by 1, NaN included, so only these reach ITK.)
  const int spatialAxes = std::min(ndim, 3);
  for (int axis = 1; axis <= spatialAxes; ++axis) {
    const float pixdim = h.f32(76 + 4 * std::size_t(axis));
    if (!(std::isfinite(pixdim) && pixdim > 0.0f)) {
      throw InputError(file, "pixdim[" + std::to_string(axis) + "]",
                       "the spacing of axis " + std::to_string(axis - 1) + " is " + number(pixdim) +
                           "; it must be positive and finite");
    }
  }
  if (qformCode > 0) {
    const char* names[] = {"quatern_b", "quatern_c", "quatern_d",
                           "qoffset_x", "qoffset_y", "qoffset_z"};
    for (int n = 0; n < 6; ++n) {
      const float v = h.f32(256 + 4 * std::size_t(n));
      if (!std::isfinite(v)) {
        throw InputError(file, names[n],
                         "the qform (qform_code " + std::to_string(qformCode) + ") has " +
                             names[n] + " = " + number(v) + "; it must be finite");
      }
    }
    const float qfac = h.f32(76);
    if (!std::isfinite(qfac)) {
      throw InputError(file, "pixdim[0]",
                       "the qform's handedness (qfac) is " + number(qfac) + "; it must be finite");
    }
  }
  if (sformCode > 0) {
    const char* rows[] = {"srow_x", "srow_y", "srow_z"};
    for (int row = 0; row < 3; ++row) {
      for (int column = 0; column < 4; ++column) {
        const float v = h.f32(280 + 16 * std::size_t(row) + 4 * std::size_t(column));
        if (!std::isfinite(v)) {
          throw InputError(file, rows[row],
                           "the sform (sform_code " + std::to_string(sformCode) + ") has " +
                               rows[row] + "[" + std::to_string(column) + "] = " + number(v) +
                               "; it must be finite");
        }
      }
    }
  }

  const float voxOffset = h.f32(108);
  if (!(std::isfinite(voxOffset) && voxOffset >= 0.0f &&
        voxOffset <= float(std::numeric_limits<int>::max() / 2))) {
    throw InputError(file, "vox_offset",
                     "the voxels' byte offset is " + number(voxOffset) +
                         "; it must be a finite, non-negative number of bytes");
  }
  NiftiPayload payload;
  payload.dataFile = oneFile ? path : imageFileOf(path);
  // As the NIfTI library reads it: truncated to an integer, and in a .nii at least past the header.
  payload.offset = std::uint64_t(voxOffset);
  if (oneFile && payload.offset < std::uint64_t(kHeaderBytes)) payload.offset = kHeaderBytes;
  payload.voxelBytes = datatypeBytes(h.i16(70));
  payload.voxels = voxels;
  payload.sizeText = sizeText;
  payload.datatype = h.i16(70);
  // ITK rescales (to float) unless the slope is 0 or 1 and the intercept 0; NaN is neither.
  const float slope = h.f32(112), intercept = h.f32(116);
  payload.asStored = oneFile && !swap && (slope == 0.0f || slope == 1.0f) && intercept == 0.0f;
  return payload;
}

// Whether the file holds what the header promises. Uncompressed: its size. gzip: the stream is
// inflated with gzread and the bytes counted. ITK 5.2 cannot be asked instead: its NiftiImageIO
// ignores the NIfTI library's short-read failure and leaves the missing voxels zero. Where the
// caller keeps the voxels inflated here, ITK does not read them again: a second inflation took
// 60-110 ms of a render's start on the example volumes (ct_head.nii.gz, ch2.nii.gz, BraTS).
bool checkNiftiPayload(const fs::path& header, const NiftiPayload& payload, void* voxels) {
  if (payload.voxelBytes == 0) return false;  // a datatype ITK refuses by name
  const std::string file = header.string();
  const std::string dataName = payload.dataFile == header
                                   ? std::string("")
                                   : "data file '" + payload.dataFile.filename().string() + "': ";
  const unsigned __int128 needed128 =
      (unsigned __int128)payload.voxels * payload.voxelBytes + payload.offset;
  if (needed128 > std::numeric_limits<std::uint64_t>::max() / 2) {
    throw InputError(
        file, "dimensions",
        "the header claims " + payload.sizeText + " voxels, more than any file can hold");
  }
  const std::uint64_t needed = std::uint64_t(needed128);
  const std::string what = std::to_string(needed) + " bytes (vox_offset " +
                           std::to_string(payload.offset) + " + " + payload.sizeText +
                           " voxels of " + std::to_string(payload.voxelBytes) + " byte" +
                           (payload.voxelBytes == 1 ? "" : "s") + ")";
  std::error_code ec;
  if (payload.dataFile != header && !fs::exists(payload.dataFile, ec)) {
    throw InputError(file, "data file",
                     "'" + payload.dataFile.filename().string() + "' does not exist (looked for " +
                         payload.dataFile.string() + ")");
  }
  GzFile in(payload.dataFile);
  if (!in) throw InputError(file, "data file", dataName + "cannot be opened");
  gzbuffer(in.get(), 1 << 17);  // before gzdirect, which allocates the buffers to look
  if (gzdirect(in.get()) == 1) {
    const std::uint64_t size = fs::file_size(payload.dataFile, ec);
    if (ec) throw InputError(file, "data file", dataName + "cannot read its size: " + ec.message());
    if (size < needed) {
      throw InputError(
          file, "size",
          dataName + "truncated: expected " + what + ", found " + std::to_string(size));
    }
    return false;
  }
  std::vector<char> chunk(1 << 17);
  std::uint64_t inflated = 0;
  while (inflated < needed) {
    // Every byte goes to the chunk, except that kept voxels go straight to `voxels`, in large
    // reads (and the bytes before vox_offset then stop at it).
    char* into = chunk.data();
    std::uint64_t room = chunk.size();
    if (voxels != nullptr && inflated >= payload.offset) {
      into = static_cast<char*>(voxels) + (inflated - payload.offset);
      room = std::uint64_t(1) << 30;
    } else if (voxels != nullptr) {
      room = std::min(room, payload.offset - inflated);
    }
    const unsigned want = unsigned(std::min<std::uint64_t>(room, needed - inflated));
    const int n = gzread(in.get(), into, want);
    if (n > 0) {
      inflated += std::uint64_t(n);
      continue;
    }
    int code = Z_OK;
    const char* cause = gzerror(in.get(), &code);
    std::string reason = code != Z_OK && cause != nullptr ? cause : "";
    // zlib puts the path first ("dir/v.nii.gz: unexpected end of file"); the file is named anyway.
    const std::string prefix = payload.dataFile.string() + ": ";
    if (reason.rfind(prefix, 0) == 0) reason = reason.substr(prefix.size());
    // Z_BUF_ERROR: the compressed data ends early; anything else is damage.
    if (n < 0 && code != Z_BUF_ERROR) {
      throw InputError(file, "data",
                       dataName + "damaged gzip data: " + reason + " after " +
                           std::to_string(inflated) + " bytes of output");
    }
    throw InputError(file, "size",
                     dataName + "truncated: expected " + what + " once decompressed, found " +
                         std::to_string(inflated) +
                         (reason.empty() ? "" : " (gzip: " + reason + ")"));
  }
  return voxels != nullptr;
}

bool niftiPayloadMayInflate(const NiftiPayload& payload) {
  std::ifstream in(payload.dataFile, std::ios::binary);
  unsigned char magic[2] = {0, 0};
  in.read(reinterpret_cast<char*>(magic), 2);
  if (in.gcount() != 2 || magic[0] != 0x1f || magic[1] != 0x8b) return false;
  std::error_code ec;
  const std::uint64_t size = fs::file_size(payload.dataFile, ec);
  if (ec) return false;
  const unsigned __int128 needed =
      (unsigned __int128)payload.voxels * payload.voxelBytes + payload.offset;
  constexpr std::uint64_t kDeflateExpansion = 1100;  // above deflate's 1032, for the headers
  return needed <= (unsigned __int128)size * kDeflateExpansion + (std::uint64_t(1) << 20);
}

}  // namespace idvr::detail
