// libidvr_oiio.so: the image-file library behind common/src/image_library.hpp, over OpenImageIO.
// Loaded by dlopen on first use, so that programs that never touch an image file do not load
// OpenImageIO's ~260 shared libraries.
#include <OpenImageIO/imageio.h>

#include <memory>
#include <string>
#include <vector>

#include "image_library.hpp"

namespace {

using idvr::detail::ImageFileSpec;
using idvr::detail::PixelFormat;

OIIO::TypeDesc typeOf(PixelFormat format) {
  switch (format) {
    case PixelFormat::UInt8: return OIIO::TypeDesc::UINT8;
    case PixelFormat::UInt16: return OIIO::TypeDesc::UINT16;
    case PixelFormat::Int16: return OIIO::TypeDesc::INT16;
    case PixelFormat::Float32: return OIIO::TypeDesc::FLOAT;
    case PixelFormat::Other: break;
  }
  return OIIO::TypeDesc::UNKNOWN;
}

PixelFormat formatOf(OIIO::TypeDesc type) {
  if (type == OIIO::TypeDesc::UINT8) return PixelFormat::UInt8;
  if (type == OIIO::TypeDesc::UINT16) return PixelFormat::UInt16;
  if (type == OIIO::TypeDesc::INT16) return PixelFormat::Int16;
  if (type == OIIO::TypeDesc::FLOAT) return PixelFormat::Float32;
  return PixelFormat::Other;
}

bool write(const char* path, const ImageFileSpec& s, const void* pixels, std::string& error) {
  OIIO::ImageSpec spec(s.width, s.height, s.channels, typeOf(s.format));
  spec.channelnames = s.channelNames;
  spec.alpha_channel = s.alphaChannel;
  if (s.zip) spec.attribute("compression", "zip");
  if (s.displayEncoded) {
    spec.attribute("oiio:UnassociatedAlpha", 1);
    spec.attribute("oiio:ColorSpace", "sRGB");
  }
  std::unique_ptr<OIIO::ImageOutput> out = OIIO::ImageOutput::create(path);
  if (!out) {
    error = OIIO::geterror();
    return false;
  }
  if (!out->open(path, spec)) {
    error = out->geterror();
    if (error.empty()) error = "cannot open for writing";
    return false;
  }
  if (!out->write_image(spec.format, pixels)) {
    error = out->geterror();
    out->close();
    return false;
  }
  if (!out->close()) {
    error = out->geterror();
    return false;
  }
  constexpr const char* kFullDiskHint = "; is the disk full, or a file size limit reached?";
  // The EXR and TIFF writers report success when only their final flush fails (a full disk, a
  // file size limit), leaving a truncated file: it counts as written once it reads back whole.
  std::unique_ptr<OIIO::ImageInput> back = OIIO::ImageInput::open(path);
  if (!back) {
    error = "the file written is incomplete (" + OIIO::geterror() + ")" + kFullDiskHint;
    return false;
  }
  std::vector<unsigned char> pixelsBack(std::size_t(s.width) * std::size_t(s.height) *
                                        std::size_t(s.channels) * spec.format.size());
  const bool whole = back->spec().width == s.width && back->spec().height == s.height &&
                     back->spec().nchannels == s.channels &&
                     back->read_image(0, 0, 0, s.channels, spec.format, pixelsBack.data());
  if (!whole) error = "the file written is incomplete (" + back->geterror() + ")" + kFullDiskHint;
  back->close();
  return whole;
}

void* open(const char* path, bool unassociatedAlpha, ImageFileSpec& s, std::string& error) {
  // Without a configuration, as before the module: OpenImageIO then falls back to every reader
  // when the one the extension picks cannot open the file; with one, it does not.
  OIIO::ImageSpec config;
  if (unassociatedAlpha) config.attribute("oiio:UnassociatedAlpha", 1);
  std::unique_ptr<OIIO::ImageInput> in =
      OIIO::ImageInput::open(path, unassociatedAlpha ? &config : nullptr);
  if (!in) {
    error = OIIO::geterror();
    return nullptr;
  }
  const OIIO::ImageSpec& spec = in->spec();
  s.width = spec.width;
  s.height = spec.height;
  s.depth = spec.depth;
  s.channels = spec.nchannels;
  s.format = formatOf(spec.format);
  s.formatName = spec.format.c_str();
  s.channelNames = spec.channelnames;
  s.alphaChannel = spec.alpha_channel;
  s.deep = spec.deep;
  s.floatingPoint = spec.format.is_floating_point();
  return in.release();
}

bool read(void* image, int channels, PixelFormat format, void* pixels, std::string& error) {
  auto* in = static_cast<OIIO::ImageInput*>(image);
  if (in->read_image(0, 0, 0, channels, typeOf(format), pixels)) return true;
  error = in->geterror();
  return false;
}

void close(void* image) {
  auto* in = static_cast<OIIO::ImageInput*>(image);
  in->close();
  delete in;
}

const idvr::detail::ImageLibrary kTable = [] {
  idvr::detail::ImageLibrary t;
  t.write = &write;
  t.open = &open;
  t.read = &read;
  t.close = &close;
  return t;
}();

}  // namespace

extern "C" __attribute__((visibility("default"))) const idvr::detail::ImageLibrary*
idvr_image_library() {
  return &kTable;
}
