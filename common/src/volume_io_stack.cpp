// Volumes from stacks of 2-D slices: PNG through libpng (png_slice.hpp), TIFF (and a ".png" that
// is not a PNG) through OpenImageIO (image_library.hpp). Slice n of
// the stack (in natural name order, or in pattern number order) is z = n. Within a slice, pixel row
// 0 (the top row of the image as viewers show it) is y = 0 and column 0 is x = 0; no flip is
// applied, so index (x, y) is exactly the pixel (column, row). Stacks carry no spacing: it is 1 x 1
// x 1.
#include <climits>
#include <cstdio>
#include <memory>
#include <set>

#include "idvr/error.hpp"
#include "image_library.hpp"
#include "png_slice.hpp"
#include "volume_io_detail.hpp"

namespace fs = std::filesystem;

namespace idvr::detail {

namespace {

struct SliceFormat {
  int width = 0, height = 0, channels = 0;
  PixelFormat format = PixelFormat::Other;
  std::string formatName;
};

std::optional<VoxelType> voxelTypeOf(PixelFormat format) {
  switch (format) {
    case PixelFormat::UInt8: return VoxelType::UInt8;
    case PixelFormat::UInt16: return VoxelType::UInt16;
    case PixelFormat::Int16: return VoxelType::Int16;
    case PixelFormat::Float32: return VoxelType::Float32;
    case PixelFormat::Other: break;
  }
  return std::nullopt;
}

// An open slice: PNG files through libpng (png_slice.hpp), others through OpenImageIO.
class OpenSlice {
 public:
  OpenSlice(const fs::path& file, SliceFormat& out) : file_(file) {
    ImageFileSpec spec;
    std::string why;
    if (hasPngSignature(file)) {
      png_ = std::make_unique<PngSlice>(file);
      if (!png_->open(spec, why)) {
        throw InputError(file.string(), "", "cannot read the slice: " + why);
      }
    } else {
      library_ = &imageLibrary(file);
      image_ = Handle(library_->open(file.c_str(), false, spec, why), library_->close);
      if (!image_) throw InputError(file.string(), "", "cannot read the slice: " + why);
    }
    if (spec.depth > 1) {
      throw InputError(file.string(), "", "a slice must be a 2-D image, this one is 3-D");
    }
    out.width = spec.width;
    out.height = spec.height;
    out.channels = spec.channels;
    out.format = spec.format;
    out.formatName = spec.formatName;
  }

  // The pixels of a single-channel slice, in `format`.
  void read(PixelFormat format, void* target) {
    std::string why;
    const bool done =
        png_ ? png_->readGrey(target, why) : library_->read(image_.get(), 1, format, target, why);
    if (!done) throw InputError(file_.string(), "", "cannot read the pixels: " + why);
  }

 private:
  using Handle = std::unique_ptr<void, void (*)(void*)>;
  fs::path file_;
  std::unique_ptr<PngSlice> png_;
  const ImageLibrary* library_ = nullptr;
  Handle image_{nullptr, [](void*) {}};
};

Volume readSlices(const fs::path& source, const std::vector<fs::path>& slices,
                  const VolumeReadOptions& options) {
  if (slices.empty()) throw InputError(source.string(), "", "no slices found");
  SliceFormat first;
  { const OpenSlice header(slices.front(), first); }
  if (first.channels != 1) {
    throw InputError(slices.front().string(), "channels",
                     "slice 1 has " + std::to_string(first.channels) +
                         " channels; image stacks must be single-channel greyscale");
  }
  const auto type = voxelTypeOf(first.format);
  if (!type) {
    throw InputError(slices.front().string(), "pixel format",
                     "pixel format " + first.formatName +
                         " is not supported; slices must be 8-bit, 16-bit or float greyscale");
  }
  VolumeClaim claim;
  claim.dims = {std::uint64_t(first.width), std::uint64_t(first.height), slices.size()};
  claim.type = *type;
  checkClaim(slices.front(), claim, options);

  const std::array<int, 3> dims{first.width, first.height, int(slices.size())};
  Volume volume(makeGrid(source, dims, glm::dvec3(1.0), glm::dvec3(0.0), glm::dmat3(1.0)), *type);
  const std::size_t sliceBytes = std::size_t(first.width) * first.height * voxelSize(*type);
  for (std::size_t z = 0; z < slices.size(); ++z) {
    SliceFormat here;
    OpenSlice input(slices[z], here);
    const std::string which = "slice " + std::to_string(z + 1);
    if (here.width != first.width || here.height != first.height) {
      throw InputError(slices[z].string(), "size",
                       which + " is " + std::to_string(here.width) + " x " +
                           std::to_string(here.height) + " but slice 1 is " +
                           std::to_string(first.width) + " x " + std::to_string(first.height));
    }
    if (here.channels != first.channels) {
      throw InputError(slices[z].string(), "channels",
                       which + " has " + std::to_string(here.channels) +
                           " channels; image stacks must be single-channel greyscale");
    }
    if (here.format != first.format || here.formatName != first.formatName) {
      throw InputError(slices[z].string(), "pixel format",
                       which + " is " + here.formatName + " but slice 1 is " + first.formatName);
    }
    std::uint8_t* target = volume.data<std::uint8_t>() + z * sliceBytes;
    input.read(first.format, target);
  }
  return volume;
}

// "slice%04d.png" -> prefix "slice", suffix ".png"; only one %d conversion (with optional zero
// flag and width) is accepted, so that the numbering is unambiguous.
struct Pattern {
  std::string prefix, suffix;
};

Pattern parsePattern(const fs::path& pattern) {
  const std::string name = pattern.filename().string();
  const std::size_t percent = name.find('%');
  std::size_t pos = percent + 1;
  while (pos < name.size() && std::isdigit((unsigned char)name[pos])) ++pos;
  if (pos >= name.size() || name[pos] != 'd' || name.find('%', pos) != std::string::npos) {
    throw InputError(pattern.string(), "pattern",
                     "a slice pattern needs exactly one %d conversion (such as %04d)");
  }
  return {name.substr(0, percent), name.substr(pos + 1)};
}

}  // namespace

Volume readImageStackFolder(const fs::path& folder, const VolumeReadOptions& options) {
  return readSlices(folder, filesWithExtensions(folder, stackExtensions()), options);
}

Volume readImageStackPattern(const fs::path& pattern, const VolumeReadOptions& options) {
  const Pattern parts = parsePattern(pattern);
  const fs::path folder = pattern.parent_path().empty() ? fs::path(".") : pattern.parent_path();
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw InputError(pattern.string(), "", "no such folder: " + folder.string());
  }
  const std::string format = pattern.filename().string();
  auto formatted = [&](long long number) {
    char buffer[4096];
    std::snprintf(buffer, sizeof buffer, format.c_str(), int(number));
    return std::string(buffer);
  };
  // Numbers of the files that the pattern produces exactly (so "%04d" skips "slice12.png").
  std::set<long long> numbers;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const std::string name = entry.path().filename().string();
    if (name.size() <= parts.prefix.size() + parts.suffix.size()) continue;
    if (name.compare(0, parts.prefix.size(), parts.prefix) != 0) continue;
    if (name.compare(name.size() - parts.suffix.size(), parts.suffix.size(), parts.suffix) != 0) {
      continue;
    }
    const std::string digits =
        name.substr(parts.prefix.size(), name.size() - parts.prefix.size() - parts.suffix.size());
    if (digits.empty() || digits.size() > 9 ||
        digits.find_first_not_of("0123456789") != std::string::npos) {
      continue;
    }
    const long long number = std::stoll(digits);
    if (formatted(number) == name && entry.is_regular_file()) numbers.insert(number);
  }
  if (numbers.empty()) {
    throw InputError(pattern.string(), "pattern",
                     "no file in " + folder.string() + " matches the pattern");
  }
  // Numbered from the first that exists, up to the first gap.
  std::vector<fs::path> slices;
  for (long long n = *numbers.begin(); numbers.count(n) != 0; ++n) {
    slices.push_back(folder / formatted(n));
  }
  return readSlices(pattern, slices, options);
}

}  // namespace idvr::detail
