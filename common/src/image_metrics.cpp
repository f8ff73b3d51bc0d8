// Image comparison metrics. A NaN difference counts as an infinite error: a comparison must
// never pass because a channel went NaN (NaN compares false against every threshold).
#include <cmath>
#include <limits>
#include <string>

#include "idvr/error.hpp"
#include "idvr/image.hpp"

namespace idvr {

namespace {

std::string sizeText(const Image& image) {
  return std::to_string(image.width()) + "x" + std::to_string(image.height());
}

void requireSameSize(const Image& a, const Image& b) {
  if (a.width() != b.width() || a.height() != b.height() || a.pixels().size() != b.pixels().size())
    throw InputError("", "", "images differ in size: " + sizeText(a) + " vs " + sizeText(b));
}

double channelDifference(float a, float b) {
  const double d = double(b) - double(a);
  return std::isnan(d) ? std::numeric_limits<double>::infinity() : d;
}

}  // namespace

ImageDifference compareImages(const Image& a, const Image& b, double threshold) {
  requireSameSize(a, b);
  ImageDifference result;
  const std::size_t pixelCount = a.pixels().size();
  if (pixelCount == 0) {
    result.psnr = std::numeric_limits<double>::infinity();
    return result;
  }
  double sumSquared = 0.0;
  double sumSigned = 0.0;
  std::size_t above = 0;
  for (std::size_t i = 0; i < pixelCount; ++i) {
    double pixelMax = 0.0;
    for (int c = 0; c < 4; ++c) {
      const double d = channelDifference(a.pixels()[i][c], b.pixels()[i][c]);
      const double magnitude = std::abs(d);
      sumSquared += d * d;
      sumSigned += d;
      if (magnitude > pixelMax) pixelMax = magnitude;
    }
    if (pixelMax > result.maxAbsError) result.maxAbsError = pixelMax;
    if (pixelMax > threshold) ++above;
  }
  const double valueCount = double(pixelCount) * 4.0;
  result.rmse = std::sqrt(sumSquared / valueCount);
  result.psnr = result.rmse == 0.0 ? std::numeric_limits<double>::infinity()
                                   : 20.0 * std::log10(1.0 / result.rmse);
  result.meanSignedError = sumSigned / valueCount;
  result.fractionAbove = double(above) / double(pixelCount);
  return result;
}

Image differenceImage(const Image& a, const Image& b, float gain) {
  requireSameSize(a, b);
  Image out(a.width(), a.height());
  for (std::size_t i = 0; i < a.pixels().size(); ++i) {
    glm::vec4 d;
    for (int c = 0; c < 4; ++c)
      d[c] = float(std::abs(channelDifference(a.pixels()[i][c], b.pixels()[i][c])));
    // Opaque so the picture shows the error rather than hiding it behind alpha; an alpha-only
    // difference appears as grey, a NaN as full brightness.
    const glm::vec3 rgb = glm::max(glm::vec3(d), glm::vec3(d.a)) * gain;
    out.pixels()[i] = glm::vec4(rgb, 1.0f);
  }
  return out;
}

}  // namespace idvr
