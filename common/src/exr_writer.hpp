// Float OpenEXR files (the rendered image and the auxiliary outputs) written with OpenEXR itself,
// not through the OpenImageIO module: rendering to EXR then loads none of the module's ~260 shared
// libraries (image_library.hpp), which cost about 100 MiB of resident memory and 0.4 s per run.
// Reading EXR (readImage, idvr compare) still goes through the module, which takes every variant
// of the format (half and integer channels, tiles, several parts).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace idvr::detail {

// Writes width × height pixels of channelNames.size() interleaved 32-bit floats (rows top to
// bottom) to `path` as a scanline EXR with ZIP compression, one FLOAT channel per name, then
// reads the file back and compares it with `pixels`: an EXR writer can report success for a file
// whose last bytes never reached the disk (a full disk, a file size limit). False with `error`
// set on any failure; the caller removes a partial file.
bool writeExrFloat(const std::filesystem::path& path, int width, int height,
                   const std::vector<std::string>& channelNames, const float* pixels,
                   std::string& error);

}  // namespace idvr::detail
