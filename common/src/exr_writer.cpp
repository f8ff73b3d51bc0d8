#include "exr_writer.hpp"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfThreading.h>

#include <algorithm>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>

namespace idvr::detail {

namespace {

// OpenEXR compresses and decompresses blocks of scanlines on its own thread pool; without one it
// works on the calling thread alone. Set once, as OpenImageIO sets it.
void startThreadPool() {
  static std::once_flag once;
  std::call_once(once, [] {
    Imf::setGlobalThreadCount(int(std::max(1u, std::thread::hardware_concurrency())));
  });
}

// Channel c of the interleaved buffer as an OpenEXR slice.
Imf::FrameBuffer frameBufferOf(float* pixels, int width, int channels,
                               const std::vector<std::string>& names) {
  Imf::FrameBuffer frame;
  const std::size_t xStride = sizeof(float) * std::size_t(channels);
  const std::size_t yStride = xStride * std::size_t(width);
  for (int c = 0; c < channels; ++c)
    frame.insert(names[std::size_t(c)],
                 Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(pixels + c), xStride, yStride));
  return frame;
}

}  // namespace

bool writeExrFloat(const std::filesystem::path& path, int width, int height,
                   const std::vector<std::string>& channelNames, const float* pixels,
                   std::string& error) {
  if (width <= 0 || height <= 0 || channelNames.empty()) {
    error = "empty image";
    return false;
  }
  const int channels = int(channelNames.size());
  startThreadPool();
  try {
    Imf::Header header(width, height);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (const std::string& name : channelNames)
      header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    {
      Imf::OutputFile out(path.c_str(), header);
      // OpenEXR reads the slices only; the cast is its interface's.
      out.setFrameBuffer(frameBufferOf(const_cast<float*>(pixels), width, channels, channelNames));
      out.writePixels(height);
    }  // the destructor writes the line offset table and closes the file
  } catch (const std::exception& e) {
    error = e.what();
    return false;
  }
  constexpr const char* kFullDiskHint = "; is the disk full, or a file size limit reached?";
  try {
    Imf::InputFile in(path.c_str());
    const Imath::Box2i window = in.header().dataWindow();
    if (window.min.x != 0 || window.min.y != 0 || window.max.x != width - 1 ||
        window.max.y != height - 1) {
      error = "the file written is incomplete (its size reads back wrong)";
      error += kFullDiskHint;
      return false;
    }
    const std::size_t count = std::size_t(width) * std::size_t(height) * std::size_t(channels);
    std::vector<float> back(count);
    in.setFrameBuffer(frameBufferOf(back.data(), width, channels, channelNames));
    in.readPixels(0, height - 1);
    if (!in.isComplete() || std::memcmp(back.data(), pixels, count * sizeof(float)) != 0) {
      error = "the file written does not read back as written";
      error += kFullDiskHint;
      return false;
    }
  } catch (const std::exception& e) {
    error = std::string("the file written is incomplete (") + e.what() + ")" + kFullDiskHint;
    return false;
  }
  return true;
}

}  // namespace idvr::detail
