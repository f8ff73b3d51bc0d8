#include "png_slice.hpp"

#include <bit>
#include <cerrno>
#include <csetjmp>
#include <cstring>
#include <vector>

#include <png.h>

namespace idvr::detail {

// libpng reports errors by longjmp to the setjmp of the call that failed. The functions that
// call setjmp below hold no object with a destructor, so the jump skips none; C++ objects live
// in their callers.
struct PngSlice::Decoder {
  png_structp png = nullptr;
  png_infop info = nullptr;
  char message[256] = "";
};

namespace {

[[noreturn]] void onError(png_structp png, png_const_charp message) {
  auto* decoder = static_cast<PngSlice::Decoder*>(png_get_error_ptr(png));
  std::snprintf(decoder->message, sizeof decoder->message, "%s", message ? message : "");
  png_longjmp(png, 1);
}

void onWarning(png_structp, png_const_charp) {}  // OpenImageIO's reader prints none either

struct Header {
  png_uint_32 width = 0, height = 0;
  int bitDepth = 0, colourType = 0;
  bool transparency = false;
};

bool decodeHeader(png_structp png, png_infop info, std::FILE* stream, Header& header) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_init_io(png, stream);
  png_set_sig_bytes(png, 8);
  png_read_info(png, info);
  header.width = png_get_image_width(png, info);
  header.height = png_get_image_height(png, info);
  header.bitDepth = png_get_bit_depth(png, info);
  header.colourType = png_get_color_type(png, info);
  header.transparency = png_get_valid(png, info, PNG_INFO_tRNS) != 0;
  return true;
}

bool decodeGreyRows(png_structp png, png_infop info, int bitDepth, png_bytepp rows,
                    png_size_t rowBytes) {
  if (setjmp(png_jmpbuf(png))) return false;
  if (bitDepth < 8) png_set_expand_gray_1_2_4_to_8(png);  // 1, 2, 4 bits scaled to 0..255
  if (bitDepth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  if (png_get_rowbytes(png, info) != rowBytes) png_error(png, "unexpected row size");
  // The pixels are complete after the last row; what follows them (text chunks, IEND) is not
  // read, so a file cut after its image data still reads, as viewers show it.
  png_read_image(png, rows);
  return true;
}

}  // namespace

bool hasPngSignature(const std::filesystem::path& file) {
  std::FILE* stream = std::fopen(file.c_str(), "rb");
  if (!stream) return false;
  png_byte signature[8];
  const bool png = std::fread(signature, 1, 8, stream) == 8 && png_sig_cmp(signature, 0, 8) == 0;
  std::fclose(stream);
  return png;
}

PngSlice::~PngSlice() {
  if (decoder_) {
    png_destroy_read_struct(&decoder_->png, decoder_->info ? &decoder_->info : nullptr, nullptr);
    delete decoder_;
  }
  if (stream_) std::fclose(stream_);
}

bool PngSlice::open(ImageFileSpec& spec, std::string& error) {
  stream_ = std::fopen(file_.c_str(), "rb");
  if (!stream_) {
    error = std::strerror(errno);
    return false;
  }
  png_byte signature[8];
  if (std::fread(signature, 1, 8, stream_) != 8 || png_sig_cmp(signature, 0, 8) != 0) {
    error = "not a PNG file";
    return false;
  }
  decoder_ = new Decoder;
  decoder_->png = png_create_read_struct(PNG_LIBPNG_VER_STRING, decoder_, onError, onWarning);
  if (decoder_->png) decoder_->info = png_create_info_struct(decoder_->png);
  if (!decoder_->png || !decoder_->info) {
    error = "libpng could not allocate its decoder";
    return false;
  }
  Header header;
  if (!decodeHeader(decoder_->png, decoder_->info, stream_, header)) {
    error = decoder_->message;
    return false;
  }
  width_ = int(header.width);
  height_ = int(header.height);
  bitDepth_ = header.bitDepth;
  colourType_ = header.colourType;
  // What OpenImageIO's PNG reader makes of the file: palettes expand to RGB, a tRNS chunk to
  // an alpha channel, depths below 8 to 8.
  int channels = 0;
  switch (header.colourType) {
    case PNG_COLOR_TYPE_GRAY: channels = 1; break;
    case PNG_COLOR_TYPE_GRAY_ALPHA: channels = 2; break;
    case PNG_COLOR_TYPE_PALETTE:
    case PNG_COLOR_TYPE_RGB: channels = 3; break;
    case PNG_COLOR_TYPE_RGB_ALPHA: channels = 4; break;
    default: error = "unknown PNG colour type " + std::to_string(header.colourType); return false;
  }
  if (header.transparency && (channels == 1 || channels == 3)) ++channels;
  spec = ImageFileSpec{};
  spec.width = width_;
  spec.height = height_;
  spec.channels = channels;
  spec.format = header.bitDepth == 16 ? PixelFormat::UInt16 : PixelFormat::UInt8;
  spec.formatName = header.bitDepth == 16 ? "uint16" : "uint8";
  return true;
}

bool PngSlice::readGrey(void* pixels, std::string& error) {
  if (!decoder_ || colourType_ != PNG_COLOR_TYPE_GRAY) {
    error = "not an opened single-channel greyscale PNG";
    return false;
  }
  const png_size_t rowBytes = png_size_t(width_) * (bitDepth_ == 16 ? 2 : 1);
  std::vector<png_bytep> rows(static_cast<std::size_t>(height_));
  for (int y = 0; y < height_; ++y)
    rows[std::size_t(y)] = static_cast<png_bytep>(pixels) + y * rowBytes;
  if (!decodeGreyRows(decoder_->png, decoder_->info, bitDepth_, rows.data(), rowBytes)) {
    error = decoder_->message;
    return false;
  }
  return true;
}

}  // namespace idvr::detail
