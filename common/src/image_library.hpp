// The image-file library, loaded on first use. OpenImageIO brings about 260 shared libraries
// with it (GDAL, OpenCV, FFmpeg, Poppler, ...): linked into every program, they cost each start
// about 0.4 s and 100 MiB of resident memory, even one that never reads or writes an image. So
// idvr::common does not link it; the module libidvr_oiio.so (common/oiio/) does, and
// imageLibrary() loads that module with dlopen the first time an image or a slice stack is read
// or written. This header is the whole interface between the two, compiled into both.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace idvr::detail {

enum class PixelFormat : int { UInt8, UInt16, Int16, Float32, Other };

struct ImageFileSpec {
  int width = 0, height = 0, depth = 1, channels = 0;
  PixelFormat format = PixelFormat::Other;
  std::string formatName;  // the library's name of the pixel format, for messages
  std::vector<std::string> channelNames;
  int alphaChannel = -1;
  bool deep = false;
  bool floatingPoint = false;  // stored as floats of some width (float, half, double)
  // Writing only: zip compression (EXR, TIFF); colour that is display-encoded (sRGB) and already
  // composited (the library must not divide it by alpha).
  bool zip = false;
  bool displayEncoded = false;
};

inline constexpr int kImageLibraryVersion = 1;

// Every call reports failure by its return value and `error`; none throws.
struct ImageLibrary {
  int version = kImageLibraryVersion;
  // Writes spec.channels interleaved values of spec.format per pixel to `path` (the writer is
  // chosen by the extension).
  bool (*write)(const char* path, const ImageFileSpec& spec, const void* pixels,
                std::string& error) = nullptr;
  // Opens `path` and describes it; null on failure. unassociatedAlpha: return stored colour as is.
  void* (*open)(const char* path, bool unassociatedAlpha, ImageFileSpec& spec,
                std::string& error) = nullptr;
  // Reads the first `channels` channels of the whole image, converted to `format`.
  bool (*read)(void* image, int channels, PixelFormat format, void* pixels,
               std::string& error) = nullptr;
  void (*close)(void* image) = nullptr;
};

// The module's entry point (extern "C", so that dlsym finds it by this name).
inline constexpr const char* kImageLibraryEntryPoint = "idvr_image_library";
using ImageLibraryEntryPoint = const ImageLibrary* (*)();

// Loads the module once (thread-safe) and returns its table. When it cannot be loaded, throws
// InputError naming `file` (the image being read or written) and the module's path and cause.
const ImageLibrary& imageLibrary(const std::filesystem::path& file);

}  // namespace idvr::detail
