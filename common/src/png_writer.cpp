#include "png_writer.hpp"

#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <vector>

#include <png.h>

namespace idvr::detail {

namespace {

struct ErrorText {
  char message[256] = "";
};

[[noreturn]] void onError(png_structp png, png_const_charp message) {
  auto* text = static_cast<ErrorText*>(png_get_error_ptr(png));
  std::snprintf(text->message, sizeof text->message, "%s", message ? message : "");
  png_longjmp(png, 1);
}

void onWarning(png_structp, png_const_charp) {}

// libpng reports errors by longjmp to this function's setjmp; it holds no object with a
// destructor, so the jump skips none.
bool encode(png_structp png, png_infop info, std::FILE* stream, png_uint_32 width,
            png_uint_32 height, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_init_io(png, stream);
  png_set_IHDR(png, info, width, height, 8, PNG_COLOR_TYPE_RGB_ALPHA, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
  // Fast rather than smallest: zlib level 3 and the Up filter on every row encode a rendered
  // frame 3-4x faster than libpng's defaults (level 6, a filter chosen per row among all five),
  // for files about 8% larger (bench write/format:png; docs/cli.md). A turntable writes one per
  // frame, on one thread, while the other core waits.
  png_set_compression_level(png, 3);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_UP);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, info);
  return true;
}

}  // namespace

bool writePngRgba8(const std::filesystem::path& path, int width, int height,
                   const std::uint8_t* rgba, std::string& error) {
  if (width <= 0 || height <= 0) {
    error = "empty image";
    return false;
  }
  std::vector<png_bytep> rows(static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y)
    rows[std::size_t(y)] = const_cast<png_bytep>(rgba) + std::size_t(y) * std::size_t(width) * 4;
  std::FILE* stream = std::fopen(path.c_str(), "wb");
  if (!stream) {
    error = std::strerror(errno);
    return false;
  }
  ErrorText text;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &text, onError, onWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  bool done = false;
  if (!png || !info)
    error = "libpng could not allocate its encoder";
  else if (!(done =
                 encode(png, info, stream, png_uint_32(width), png_uint_32(height), rows.data())))
    error = text.message;
  png_destroy_write_struct(png ? &png : nullptr, info ? &info : nullptr);
  // Buffered bytes reach the disk here: a full disk shows up as a failed close.
  if (std::fclose(stream) != 0 && done) {
    error = std::strerror(errno);
    done = false;
  }
  return done;
}

}  // namespace idvr::detail
