// PNG slices read with libpng itself, not through the OpenImageIO module: a PNG stack (the
// common export of CT slices, and the engine data set) then loads none of the module's ~260
// shared libraries (image_library.hpp), which cost about 100 MiB of resident memory and 0.4 s.
// The reader reports what OpenImageIO's PNG reader reports for the same file (its channels with
// palettes expanded to RGB and transparency to alpha, 8 or 16 bits), so the stack reader's
// checks and messages are the same for either; only greyscale slices are ever read.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "image_library.hpp"

namespace idvr::detail {

// True when the file starts with the PNG signature (a ".png" file that is something else goes to
// OpenImageIO, which finds its reader by content).
bool hasPngSignature(const std::filesystem::path& file);

class PngSlice {
 public:
  explicit PngSlice(const std::filesystem::path& file) : file_(file) {}
  ~PngSlice();
  PngSlice(const PngSlice&) = delete;
  PngSlice& operator=(const PngSlice&) = delete;

  // Reads the header. False with `error` set when the file cannot be opened or is not a PNG.
  bool open(ImageFileSpec& spec, std::string& error);
  // Reads every pixel of a single-channel slice into `pixels` (width × height values of the
  // spec's format, rows top to bottom, 16-bit values in host order). Only after open().
  bool readGrey(void* pixels, std::string& error);

  struct Decoder;  // libpng's state, png_slice.cpp

 private:
  std::filesystem::path file_;
  std::FILE* stream_ = nullptr;
  Decoder* decoder_ = nullptr;
  int width_ = 0, height_ = 0, bitDepth_ = 0, colourType_ = 0;
};

}  // namespace idvr::detail
