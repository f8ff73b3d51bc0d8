// Image files through OpenImageIO (loaded on first use: image_library.hpp), except PNG output,
// which libpng writes (png_writer.hpp). Integer formats (PNG
// 8-bit, TIFF 16-bit) hold what a viewer should show: the premultiplied colour composited over the
// background, sRGB-encoded, with the alpha kept alongside; EXR holds the premultiplied linear
// values exactly as rendered. So readImage(writeImage(x)) is x itself for EXR and x composited over
// the background (within quantisation) for PNG and TIFF.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <memory>
#include <set>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "exr_writer.hpp"
#include "idvr/error.hpp"
#include "idvr/image.hpp"
#include "image_library.hpp"
#include "png_writer.hpp"
#include "staging_name.hpp"

namespace idvr {

namespace {

namespace fs = std::filesystem;

enum class FileKind { Png, Exr, Tiff };

std::string lowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

FileKind kindFromPath(const fs::path& path) {
  const std::string ext = lowerExtension(path);
  if (ext == ".png") return FileKind::Png;
  if (ext == ".exr") return FileKind::Exr;
  if (ext == ".tif" || ext == ".tiff") return FileKind::Tiff;
  throw InputError(
      path.string(), "",
      "unsupported image format '" + path.extension().string() + "' (use .png, .exr, .tif)");
}

// NaN (and anything below 0) maps to 0 so that a stray NaN cannot turn into an undefined
// integer conversion.
float clampUnit(float v) { return v > 0.0f ? (v < 1.0f ? v : 1.0f) : 0.0f; }

float srgbEncode(float linear) {
  return linear <= 0.0031308f ? 12.92f * linear : 1.055f * std::pow(linear, 1.0f / 2.4f) - 0.055f;
}

float srgbDecode(float encoded) {
  return encoded <= 0.04045f ? encoded / 12.92f : std::pow((encoded + 0.055f) / 1.055f, 2.4f);
}

void validateImage(const fs::path& path, const Image& image) {
  if (image.width() <= 0 || image.height() <= 0)
    throw InputError(path.string(), "",
                     "image is empty (" + std::to_string(image.width()) + "x" +
                         std::to_string(image.height()) + ")");
  if (image.pixels().size() != std::size_t(image.width()) * std::size_t(image.height()))
    throw InputError(path.string(), "", "image pixel count does not match its size");
}

// Temporary name in the destination folder (so the rename cannot cross file systems) that keeps
// the real extension, because OpenImageIO chooses the writer from it.
fs::path temporaryPathFor(const fs::path& path) {
  return path.parent_path() / detail::stagingName(path.stem().string(), path.extension().string());
}

// Writes `pixels` (interleaved, spec.channels per pixel, of spec.format) to a temporary file and
// renames it into place; on any failure the temporary is removed and InputError names `path`.
// 8-bit RGBA PNG goes through libpng (png_writer.hpp), float EXR through OpenEXR
// (exr_writer.hpp), everything else through the module.
void writeAtomically(const fs::path& path, const detail::ImageFileSpec& spec, const void* pixels) {
  const FileKind kind = kindFromPath(path);
  const bool png =
      kind == FileKind::Png && spec.format == detail::PixelFormat::UInt8 && spec.channels == 4;
  const bool exr = kind == FileKind::Exr && spec.format == detail::PixelFormat::Float32;
  const detail::ImageLibrary* library = png || exr ? nullptr : &detail::imageLibrary(path);
  const fs::path temporary = temporaryPathFor(path);
  auto fail = [&](std::string why) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    // The writers' messages name the file they wrote, the hidden temporary, which is gone now:
    // they are about `path`.
    for (const auto& [from, to] :
         {std::pair{temporary.string(), path.string()},
          std::pair{temporary.filename().string(), path.filename().string()}})
      for (std::size_t at = why.find(from); at != std::string::npos;
           at = why.find(from, at + to.size()))
        why.replace(at, from.size(), to);
    throw InputError(path.string(), "", "cannot write image: " + why);
  };
  std::string why;
  const bool written =
      png   ? detail::writePngRgba8(temporary, spec.width, spec.height,
                                    static_cast<const std::uint8_t*>(pixels), why)
      : exr ? detail::writeExrFloat(temporary, spec.width, spec.height, spec.channelNames,
                                    static_cast<const float*>(pixels), why)
            : library->write(temporary.c_str(), spec, pixels, why);
  if (!written) fail(why);
  std::error_code ec;
  fs::rename(temporary, path, ec);
  if (ec) fail(ec.message());
}

// The picture as it is to be seen: the premultiplied colour over the background, sRGB-encoded,
// opaque. A stored alpha below 1 would make every viewer blend the already composited colour
// with its own background a second time; the coverage stays in EXR's alpha.
template <typename T>
std::vector<T> encodeForDisplay(const Image& image, const glm::vec3& background, float scale) {
  std::vector<T> out(image.pixels().size() * 4);
  std::size_t o = 0;
  for (const glm::vec4& p : image.pixels()) {
    const float alpha = clampUnit(p.a);
    for (int c = 0; c < 3; ++c) {
      const float composited = clampUnit(p[c] + (1.0f - alpha) * background[c]);
      out[o++] = T(std::lround(srgbEncode(composited) * scale));
    }
    out[o++] = T(std::lround(scale));
  }
  return out;
}

detail::ImageFileSpec rgbaSpec(const Image& image, detail::PixelFormat format) {
  detail::ImageFileSpec spec;
  spec.width = image.width();
  spec.height = image.height();
  spec.channels = 4;
  spec.format = format;
  spec.channelNames = {"R", "G", "B", "A"};
  spec.alphaChannel = 3;
  return spec;
}

}  // namespace

void requireImageLibrary(const fs::path& file) {
  // PNG is written with libpng (png_writer.hpp), EXR with OpenEXR (exr_writer.hpp).
  if (kindFromPath(file) == FileKind::Png || kindFromPath(file) == FileKind::Exr) return;
  detail::imageLibrary(file);
}

void writeImage(const fs::path& path, const Image& image, const glm::vec3& background) {
  const FileKind kind = kindFromPath(path);
  validateImage(path, image);
  if (kind == FileKind::Exr) {
    detail::ImageFileSpec spec = rgbaSpec(image, detail::PixelFormat::Float32);
    spec.zip = true;
    writeAtomically(path, spec, image.pixels().data());
    return;
  }
  const bool eightBit = kind == FileKind::Png;
  detail::ImageFileSpec spec =
      rgbaSpec(image, eightBit ? detail::PixelFormat::UInt8 : detail::PixelFormat::UInt16);
  // The colour is already composited; the library must not divide it by alpha again.
  spec.displayEncoded = true;
  if (eightBit) {
    const auto bytes = encodeForDisplay<std::uint8_t>(image, background, 255.0f);
    writeAtomically(path, spec, bytes.data());
  } else {
    spec.zip = true;
    const auto words = encodeForDisplay<std::uint16_t>(image, background, 65535.0f);
    writeAtomically(path, spec, words.data());
  }
}

void writeAovs(const fs::path& path, const Image& image, const std::vector<Channel>& channels) {
  if (lowerExtension(path) != ".exr")
    throw InputError(path.string(), "",
                     "auxiliary outputs are written as OpenEXR; use a .exr file name (got '" +
                         path.extension().string() + "')");
  validateImage(path, image);
  std::set<std::string> names = {"R", "G", "B", "A"};
  for (const Channel& channel : channels) {
    if (channel.name.empty()) throw InputError(path.string(), "", "an AOV channel has no name");
    if (!names.insert(channel.name).second)
      throw InputError(path.string(), channel.name, "duplicate channel name");
    if (channel.width != image.width() || channel.height != image.height() ||
        channel.values.size() != std::size_t(image.width()) * std::size_t(image.height()))
      throw InputError(path.string(), channel.name,
                       "channel is " + std::to_string(channel.width) + "x" +
                           std::to_string(channel.height) + " with " +
                           std::to_string(channel.values.size()) + " values, image is " +
                           std::to_string(image.width()) + "x" + std::to_string(image.height()));
  }

  const int channelCount = 4 + int(channels.size());
  detail::ImageFileSpec spec = rgbaSpec(image, detail::PixelFormat::Float32);
  spec.channels = channelCount;
  for (const Channel& channel : channels) spec.channelNames.push_back(channel.name);
  spec.zip = true;

  const std::size_t pixelCount = image.pixels().size();
  std::vector<float> interleaved(pixelCount * std::size_t(channelCount));
  for (std::size_t i = 0; i < pixelCount; ++i) {
    float* out = &interleaved[i * std::size_t(channelCount)];
    for (int c = 0; c < 4; ++c) out[c] = image.pixels()[i][c];
    for (std::size_t k = 0; k < channels.size(); ++k) out[4 + k] = channels[k].values[i];
  }
  writeAtomically(path, spec, interleaved.data());
}

namespace {

// The image module's reasons can span lines (OpenImageIO's PNG reader adds libpng's); one line.
std::string oneLine(const std::string& text) {
  std::string out;
  std::size_t from = 0;
  while (from <= text.size()) {
    std::size_t to = text.find('\n', from);
    if (to == std::string::npos) to = text.size();
    std::string line = text.substr(from, to - from);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) out += (out.empty() ? "" : "; ") + line;
    from = to + 1;
  }
  return out;
}

// A file with the PNG signature whose chunks stop short of IEND (a truncated download, a copy
// cut off) is refused here, in one line, before OpenImageIO's PNG reader sees it: its libpng
// prints the reason on the console and its error spans two lines.
void requireWholePng(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char head[8] = {};
  in.read(reinterpret_cast<char*>(head), 8);
  static const unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (in.gcount() != 8 || !std::equal(head, head + 8, signature)) return;
  std::error_code ec;
  const std::uint64_t size = fs::file_size(path, ec);
  if (ec) return;
  const std::string file = path.string();
  std::uint64_t at = 8;
  std::string last = "the signature";
  while (true) {
    if (at + 8 > size) {
      throw InputError(file, "",
                       "cannot read image: the PNG file is truncated: it ends at byte " +
                           std::to_string(size) + ", after " + last + ", without the IEND chunk");
    }
    unsigned char header[8];
    in.seekg(std::streamoff(at));
    in.read(reinterpret_cast<char*>(header), 8);
    if (in.gcount() != 8) throw InputError(file, "", "cannot read image: read error");
    const std::uint64_t length = (std::uint64_t(header[0]) << 24) |
                                 (std::uint64_t(header[1]) << 16) |
                                 (std::uint64_t(header[2]) << 8) | std::uint64_t(header[3]);
    std::string type(reinterpret_cast<const char*>(header + 4), 4);
    for (char& c : type)
      if (!std::isalpha(static_cast<unsigned char>(c))) c = '?';
    if (at + 12 + length > size) {
      throw InputError(file, "",
                       "cannot read image: the PNG file is truncated: its chunk '" + type +
                           "' at byte " + std::to_string(at) + " needs " +
                           std::to_string(12 + length) + " bytes, the file ends after " +
                           std::to_string(size - at));
    }
    if (type == "IEND") return;
    last = "chunk '" + type + "'";
    at += 12 + length;
  }
}

}  // namespace

Image readImage(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path.string(), "", "no such image file");
  requireWholePng(path);
  const detail::ImageLibrary& library = detail::imageLibrary(path);
  detail::ImageFileSpec spec;
  std::string why;
  // Return the stored colour as is: our PNG/TIFF colour is composited, not straight.
  void* handle = library.open(path.c_str(), true, spec, why);
  if (!handle) throw InputError(path.string(), "", "cannot read image: " + oneLine(why));
  const std::unique_ptr<void, void (*)(void*)> closer(handle, library.close);
  if (spec.deep) throw InputError(path.string(), "", "deep images are not supported");
  if (spec.width <= 0 || spec.height <= 0 || spec.depth > 1 || spec.channels <= 0)
    throw InputError(path.string(), "",
                     "not a 2D image (" + std::to_string(spec.width) + "x" +
                         std::to_string(spec.height) + "x" + std::to_string(spec.depth) + ", " +
                         std::to_string(spec.channels) + " channels)");
  const std::size_t pixelCount = std::size_t(spec.width) * std::size_t(spec.height);
  if (pixelCount > (std::size_t(1) << 28) || spec.channels > 4096)
    throw InputError(path.string(), "", "image is too large");

  const int nc = spec.channels;
  std::vector<float> data(pixelCount * std::size_t(nc));
  if (!library.read(handle, nc, detail::PixelFormat::Float32, data.data(), why))
    throw InputError(path.string(), "", "cannot read image: " + oneLine(why));
  const bool encoded = !spec.floatingPoint;

  auto channelNamed = [&](const char* name) {
    for (int c = 0; c < nc; ++c)
      if (c < int(spec.channelNames.size()) && spec.channelNames[c] == name) return c;
    return -1;
  };
  int r, g, b, a;
  if (nc < 3) {
    r = g = b = 0;
    a = nc == 2 ? 1 : -1;
  } else {
    r = channelNamed("R");
    g = channelNamed("G");
    b = channelNamed("B");
    if (r < 0 || g < 0 || b < 0) r = 0, g = 1, b = 2;
    a = channelNamed("A");
    if (a < 0) a = spec.alphaChannel >= 0 ? spec.alphaChannel : (nc >= 4 ? 3 : -1);
  }

  Image image(spec.width, spec.height);
  for (std::size_t i = 0; i < pixelCount; ++i) {
    const float* p = &data[i * std::size_t(nc)];
    glm::vec4 out(p[r], p[g], p[b], a >= 0 ? p[a] : 1.0f);
    if (encoded)
      for (int c = 0; c < 3; ++c) out[c] = srgbDecode(out[c]);
    image.pixels()[i] = out;
  }
  return image;
}

}  // namespace idvr
