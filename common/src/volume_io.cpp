// Entry points of volume IO: choosing a reader or writer from the path, the checks shared by all
// readers, and `idvr info`'s description.
#include "idvr/volume_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <sstream>

#include "idvr/error.hpp"
#include "staging_name.hpp"
#include "volume_io_detail.hpp"

namespace fs = std::filesystem;

namespace idvr {

NonFiniteVoxelsError::NonFiniteVoxelsError(const std::string& file, std::size_t count,
                                           const std::array<std::size_t, 3>& first)
    : InputError(file, "voxels",
                 describe(count, first) + "; read with the Replace policy to substitute them"),
      count_(count),
      first_(first) {}

std::string NonFiniteVoxelsError::describe(std::size_t count,
                                           const std::array<std::size_t, 3>& first) {
  return std::to_string(count) + " non-finite voxel" + (count == 1 ? "" : "s") +
         " (NaN or Inf), the first at (i,j,k) = (" + std::to_string(first[0]) + ", " +
         std::to_string(first[1]) + ", " + std::to_string(first[2]) + ")";
}

namespace detail {

void checkClaim(const fs::path& file, const VolumeClaim& claim, const VolumeReadOptions& options) {
  const auto& d = claim.dims;
  const std::string size =
      std::to_string(d[0]) + " x " + std::to_string(d[1]) + " x " + std::to_string(d[2]);
  for (int axis = 0; axis < 3; ++axis) {
    if (d[axis] < 1) {
      throw InputError(file.string(), "dimensions",
                       "the header claims " + size + " voxels; every axis needs at least 1");
    }
    if (d[axis] > std::uint64_t(options.maxDimension)) {
      throw InputError(file.string(), "dimensions",
                       "the header claims " + size + " voxels; the limit is " +
                           std::to_string(options.maxDimension) + " per axis");
    }
  }
  // Each axis is at most maxDimension (an int), so the product of three fits in 128 bits.
  const unsigned __int128 bytes =
      (unsigned __int128)d[0] * d[1] * d[2] * voxelSize(claim.type) + claim.extraBytes;
  if (bytes > options.memoryBudgetBytes) {
    std::ostringstream message;
    message << "the header claims " << size << " " << voxelTypeName(claim.type)
            << " voxels, which needs " << (unsigned long long)bytes
            << " bytes; the memory budget is " << options.memoryBudgetBytes << " bytes";
    throw InputError(file.string(), "dimensions", message.str());
  }
}

Grid makeGrid(const fs::path& file, const std::array<int, 3>& dims, const glm::dvec3& spacing,
              const glm::dvec3& origin, const glm::dmat3& direction) {
  for (int axis = 0; axis < 3; ++axis) {
    if (!(std::isfinite(spacing[axis]) && spacing[axis] > 0.0)) {
      throw InputError(file.string(), "spacing",
                       "spacing must be positive and finite, got " + std::to_string(spacing[0]) +
                           " x " + std::to_string(spacing[1]) + " x " + std::to_string(spacing[2]));
    }
    if (!std::isfinite(origin[axis])) {
      throw InputError(file.string(), "origin", "origin is not finite");
    }
  }
  const double det = glm::determinant(direction);
  if (!(std::isfinite(det) && std::abs(det) > 1e-6)) {
    throw InputError(
        file.string(), "direction",
        "direction cosines are singular or not finite (determinant " + std::to_string(det) + ")");
  }
  Grid grid;
  grid.dims = dims;
  grid.spacing = spacing;
  grid.indexToWorld = glm::dmat4(1.0);
  for (int column = 0; column < 3; ++column) {
    for (int row = 0; row < 3; ++row) {
      grid.indexToWorld[column][row] = direction[column][row] * spacing[column];
    }
    grid.indexToWorld[3][column] = origin[column];
  }
  return grid;
}

void applyNonFinitePolicy(const fs::path& file, Volume& volume, const VolumeReadOptions& options) {
  if (volume.type() != VoxelType::Float32) return;
  float* values = volume.data<float>();
  const std::size_t count = volume.grid().voxelCount();
  const Volume::NonFiniteVoxels bad = volume.nonFiniteVoxels();
  const std::size_t nonFinite = bad.count;
  if (nonFinite == 0) return;
  if (options.nonFinite == NonFinitePolicy::Reject)
    throw NonFiniteVoxelsError(file.string(), nonFinite, bad.first);
  // Infinities become the extremes of the finite values, so a transfer function fitted to the
  // value range still covers them; without any finite value there is no extreme to take.
  const auto [lo, hi] = volume.valueRange();
  const bool anyFinite = nonFinite < count;
  for (std::size_t n = 0; n < count; ++n) {
    const float v = values[n];
    if (std::isnan(v)) {
      values[n] = options.replaceWith;
    } else if (std::isinf(v)) {
      values[n] = !anyFinite ? options.replaceWith : (v > 0 ? hi : lo);
    }
  }
}

bool naturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit((unsigned char)a[i]) && std::isdigit((unsigned char)b[j])) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit((unsigned char)a[ie])) ++ie;
      while (je < b.size() && std::isdigit((unsigned char)b[je])) ++je;
      // Compare digit runs by value: strip leading zeros, then longer is larger.
      std::size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      if (ie - is != je - js) return ie - is < je - js;
      const int c = a.compare(is, ie - is, b, js, je - js);
      if (c != 0) return c < 0;
      // Equal values: fewer leading zeros first, so the order stays strict and total.
      if (ie - i != je - j) return ie - i < je - j;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return (unsigned char)a[i] < (unsigned char)b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

std::string lowerExtension(const fs::path& path) {
  auto lower = [](std::string s) {
    for (char& c : s) c = char(std::tolower((unsigned char)c));
    return s;
  };
  std::string ext = lower(path.extension().string());
  if (ext == ".gz") ext = lower(path.stem().extension().string()) + ext;
  return ext;
}

std::vector<fs::path> filesWithExtensions(const fs::path& folder,
                                          const std::vector<std::string>& extensions) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name[0] == '.' || !entry.is_regular_file()) continue;
    const std::string ext = lowerExtension(entry.path());
    if (std::find(extensions.begin(), extensions.end(), ext) != extensions.end()) {
      files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    return naturalLess(a.filename().string(), b.filename().string());
  });
  return files;
}

void writeAtomically(const fs::path& target,
                     const std::function<void(const fs::path&)>& writeInto) {
  const fs::path folder = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw InputError(target.string(), "", "output folder " + folder.string() + " does not exist");
  }
  const fs::path staging = folder / detail::stagingName(target.filename().string());
  if (!fs::create_directory(staging, ec)) {
    throw InputError(target.string(), "",
                     "cannot create a temporary folder next to it: " + ec.message());
  }
  try {
    const fs::path staged = staging / target.filename();
    writeInto(staged);
    if (!fs::exists(staged)) {
      throw InputError(target.string(), "", "the writer produced no file");
    }
    // Companion files (a detached header's data file) first, the file named by `target` last.
    for (const auto& entry : fs::directory_iterator(staging)) {
      if (entry.path() != staged) fs::rename(entry.path(), folder / entry.path().filename());
    }
    fs::rename(staged, target);
  } catch (const fs::filesystem_error& e) {
    fs::remove_all(staging, ec);
    throw InputError(target.string(), "", std::string("cannot write: ") + e.code().message());
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
  fs::remove_all(staging, ec);
}

}  // namespace detail

namespace {

bool isPattern(const fs::path& path) {
  return path.filename().string().find('%') != std::string::npos;
}

std::string formatName(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    return detail::filesWithExtensions(path, detail::stackExtensions()).empty()
               ? "DICOM series"
               : "image stack (folder)";
  }
  if (isPattern(path)) return "image stack (pattern)";
  const std::string ext = detail::lowerExtension(path);
  if (ext == ".nii" || ext == ".nii.gz") return "NIfTI";
  if (ext == ".nrrd") return "NRRD";
  if (ext == ".nhdr") return "NRRD (detached header)";
  if (ext == ".mha") return "MetaImage";
  if (ext == ".mhd") return "MetaImage (detached header)";
  if (ext == ".raw") return "raw";
  if (ext == ".dcm") return "DICOM";
  return "unknown";
}

// For printing: no "-0", and float noise from NIfTI's single-precision transform shown as 0.
double tidy(double v) { return std::abs(v) < 1e-9 ? 0.0 : v; }

}  // namespace

Volume readVolume(const fs::path& path, const VolumeReadOptions& options) {
  Volume volume;
  std::error_code ec;
  if (isPattern(path) && !fs::exists(path, ec)) {
    volume = detail::readImageStackPattern(path, options);
  } else if (!fs::exists(path, ec)) {
    throw InputError(path.string(), "", "no such file");
  } else if (fs::is_directory(path, ec)) {
    if (!detail::filesWithExtensions(path, detail::stackExtensions()).empty()) {
      volume = detail::readImageStackFolder(path, options);
    } else if (detail::folderHasDicomSeries(path)) {
      volume = detail::readDicomSeries(path, options);
    } else {
      throw InputError(path.string(), "",
                       "the folder holds neither PNG/TIFF slices nor a DICOM series");
    }
  } else if (options.raw) {
    volume = detail::readRawFile(path, *options.raw, options);
    volume.rawLayout = *options.raw;
  } else if (detail::lowerExtension(path) == ".raw") {
    throw InputError(path.string(), "raw layout",
                     "a .raw file has no header: give its dimensions (and its voxel type, "
                     "default uint8): --raw-dims and --raw-type for idvr info and idvr resample "
                     "(--like-raw-dims and --like-raw-type for its --like), a \"raw\" block "
                     "in a scene (docs/scene-format.md)");
  } else {
    volume = detail::readItkFile(path, options);
  }
  detail::applyNonFinitePolicy(path, volume, options);
  volume.sourcePath = path.string();
  return volume;
}

void writeVolume(const fs::path& path, const Volume& volume) {
  if (volume.byteCount() == 0) {
    throw InputError(path.string(), "", "cannot write an empty volume");
  }
  const std::string ext = detail::lowerExtension(path);
  if (ext == ".raw") {
    detail::writeRawFile(path, volume);
  } else if (ext == ".nii" || ext == ".nii.gz" || ext == ".nrrd" || ext == ".nhdr" ||
             ext == ".mha" || ext == ".mhd") {
    detail::writeItkFile(path, volume);
  } else {
    throw InputError(path.string(), "",
                     "cannot write '" + ext +
                         "' files; supported: .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, .raw");
  }
}

std::string describeVolume(const fs::path& path, const Volume& volume) {
  const Grid& grid = volume.grid();
  const auto [lo, hi] = volume.valueRange();
  const glm::dmat4& m = grid.indexToWorld;
  std::ostringstream out;
  out.precision(6);
  out << "file: " << path.string() << "\n";
  out << "format: " << formatName(path) << "\n";
  out << "dimensions: " << grid.dims[0] << " x " << grid.dims[1] << " x " << grid.dims[2] << " ("
      << grid.voxelCount() << " voxels)\n";
  out << "voxel type: " << voxelTypeName(volume.type()) << "\n";
  out << "spacing: " << grid.spacing[0] << " x " << grid.spacing[1] << " x " << grid.spacing[2]
      << "\n";
  out << "value range: " << lo << " .. " << hi << "\n";
  // An integer volume of few values is most likely a segmentation: its labels and their voxel
  // counts, for choosing an object's "values".
  if (volume.type() != VoxelType::Float32) {
    std::map<long, std::size_t> counts;
    for (std::size_t v = 0; v < grid.voxelCount() && counts.size() <= 256; ++v)
      ++counts[long(volume.valueAt(v))];
    if (counts.size() <= 256) {
      out << "values present (voxels): " << counts.size() << ":";
      for (const auto& [value, count] : counts) out << " " << value << " (" << count << ")";
      out << "\n";
    }
  }
  out << "origin: " << tidy(m[3][0]) << " " << tidy(m[3][1]) << " " << tidy(m[3][2]) << "\n";
  for (int row = 0; row < 3; ++row) {
    out << "direction row " << row << ":";
    for (int column = 0; column < 3; ++column) {
      const double length = glm::length(glm::dvec3(m[column]));
      out << " " << tidy(length > 0 ? m[column][row] / length : 0.0);
    }
    out << "\n";
  }
  for (int row = 0; row < 3; ++row) {
    out << "index to world row " << row << ":";
    for (int column = 0; column < 4; ++column) out << " " << tidy(m[column][row]);
    out << "\n";
  }
  return out.str();
}

std::string rawLayoutArguments(const RawLayout& layout, const std::string& prefix) {
  // The fewest digits that read back as the same double.
  auto shortest = [](double value) {
    std::string text;
    for (int digits = 1; digits <= 17; ++digits) {
      std::ostringstream trial;
      trial.precision(digits);
      trial << value;
      text = trial.str();
      if (std::strtod(text.c_str(), nullptr) == value) break;
    }
    return text;
  };
  std::ostringstream out;
  out << "--" << prefix << "raw-dims " << layout.dims[0] << " " << layout.dims[1] << " "
      << layout.dims[2] << " --" << prefix << "raw-type " << voxelTypeName(layout.type);
  if (layout.spacing != glm::dvec3(1.0))
    out << " --" << prefix << "raw-spacing " << shortest(layout.spacing[0]) << " "
        << shortest(layout.spacing[1]) << " " << shortest(layout.spacing[2]);
  if (layout.bigEndian) out << " --" << prefix << "raw-big-endian";
  if (layout.headerBytes > 0) out << " --" << prefix << "raw-header-bytes " << layout.headerBytes;
  return out.str();
}

}  // namespace idvr
