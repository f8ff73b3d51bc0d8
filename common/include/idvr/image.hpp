// Float RGBA images (premultiplied alpha, linear values in [0,1]) and the named single-channel
// auxiliary outputs (AOVs) that audits read. Writing goes through OpenImageIO, to a temporary file
// in the destination folder that is renamed into place only when complete.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace idvr {

class Image {
 public:
  Image() = default;
  Image(int width, int height)
      : width_(width), height_(height), pixels_(std::size_t(width) * height) {}

  int width() const { return width_; }
  int height() const { return height_; }
  glm::vec4& at(int x, int y) { return pixels_[std::size_t(y) * width_ + x]; }
  const glm::vec4& at(int x, int y) const { return pixels_[std::size_t(y) * width_ + x]; }
  std::vector<glm::vec4>& pixels() { return pixels_; }
  const std::vector<glm::vec4>& pixels() const { return pixels_; }

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<glm::vec4> pixels_;  // row 0 is the top of the picture
};

// One auxiliary output: a named float channel of the image's size.
struct Channel {
  std::string name;  // e.g. "footprint.tumour.coverage"; the list is in docs/model.md
  int width = 0;
  int height = 0;
  std::vector<float> values;

  float& at(int x, int y) { return values[std::size_t(y) * width + x]; }
  float at(int x, int y) const { return values[std::size_t(y) * width + x]; }
};

// Writes the image by extension: .png (8-bit, sRGB-encoded, composited over `background`),
// .exr (float, premultiplied RGBA as rendered), .tif/.tiff (16-bit). Throws InputError for an
// unknown extension or an unwritable folder; never leaves a partial file at `path`.
void writeImage(const std::filesystem::path& path, const Image& image,
                const glm::vec3& background = glm::vec3(0.0f));

// Writes the auxiliary channels, together with the RGBA image, as one multi-channel float EXR
// (channels R, G, B, A, then each Channel under its name). InputError when the path is not .exr,
// or a channel's size differs from the image's, or a name is empty, repeated or one of R, G, B, A.
void writeAovs(const std::filesystem::path& path, const Image& image,
               const std::vector<Channel>& channels);

// Image files go through OpenImageIO, in a module that is loaded on the first image read or
// written (a program that never touches one does not load OpenImageIO's ~260 shared libraries);
// PNG output and PNG slice stacks use libpng and never load it. This loads it now when writing
// `file` will need it, so that a program can fail before a long render rather than after it;
// InputError naming `file` (the image about to be written) when the module cannot be loaded.
void requireImageLibrary(const std::filesystem::path& file);

// Reads an image written by writeImage (or any 8/16-bit or float image OpenImageIO reads).
// Integer formats (PNG, TIFF) are decoded from sRGB to linear; their colour is returned as stored,
// i.e. already composited over the writer's background, with the stored alpha: readImage of
// writeImage(x, bg) is x composited over bg within quantisation. EXR comes back bit-exact.
// Grey images give R = G = B; images without alpha give A = 1.
Image readImage(const std::filesystem::path& path);

// Comparison metrics over the RGBA channels, shared by the tests and `idvr compare`.
struct ImageDifference {
  double maxAbsError = 0.0;
  double rmse = 0.0;
  double psnr = 0.0;             // dB, infinity for identical images
  double meanSignedError = 0.0;  // b - a; catches a bias such as a half-step shift
  double fractionAbove = 0.0;    // fraction of pixels whose max channel error exceeds threshold
};
// Throws InputError when the sizes differ.
ImageDifference compareImages(const Image& a, const Image& b, double threshold = 1.0 / 255.0);

// |b - a| scaled by `gain`, for writing difference pictures of failing tests.
Image differenceImage(const Image& a, const Image& b, float gain = 10.0f);

}  // namespace idvr
