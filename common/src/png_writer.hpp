// 8-bit RGBA PNG files written with libpng itself, not through the OpenImageIO module: rendering
// to PNG (the common case) then loads none of the module's ~260 shared libraries
// (image_library.hpp), which cost about 100 MiB of resident memory and 0.4 s per run.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace idvr::detail {

// Writes width × height pixels of 4 bytes (R, G, B, unassociated A; rows top to bottom) to
// `path`, marked as sRGB (sRGB, gAMA and cHRM chunks, as OpenImageIO marks an sRGB PNG). False
// with `error` set on any failure; the caller removes a partial file.
bool writePngRgba8(const std::filesystem::path& path, int width, int height,
                   const std::uint8_t* rgba, std::string& error);

}  // namespace idvr::detail
