// Comparison metrics on hand-made images whose answers are computed here by hand.
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "idvr/error.hpp"
#include "idvr/image.hpp"

using idvr::Image;

namespace {

Image filled(int w, int h, glm::vec4 value) {
  Image image(w, h);
  for (auto& p : image.pixels()) p = value;
  return image;
}

}  // namespace

TEST(ImageMetrics, IdenticalImagesHaveNoError) {
  const Image a = filled(4, 3, glm::vec4(0.2f, 0.4f, 0.6f, 0.8f));
  const idvr::ImageDifference d = idvr::compareImages(a, a);
  EXPECT_EQ(d.maxAbsError, 0.0);
  EXPECT_EQ(d.rmse, 0.0);
  EXPECT_EQ(d.meanSignedError, 0.0);
  EXPECT_EQ(d.fractionAbove, 0.0);
  EXPECT_TRUE(std::isinf(d.psnr) && d.psnr > 0);
}

TEST(ImageMetrics, OnePixelOneChannel) {
  // 4x4 image, 64 channel values; pixel (2,1) green differs by 0.1.
  const Image a = filled(4, 4, glm::vec4(0.5f));
  Image b = a;
  b.at(2, 1).g = 0.6f;
  const double step = double(0.6f) - double(0.5f);  // 0.1 as float arithmetic delivers it
  const idvr::ImageDifference d = idvr::compareImages(a, b);
  EXPECT_DOUBLE_EQ(d.maxAbsError, step);
  EXPECT_DOUBLE_EQ(d.rmse, std::sqrt(step * step / 64.0));
  EXPECT_DOUBLE_EQ(d.rmse, step / 8.0);
  EXPECT_DOUBLE_EQ(d.psnr, 20.0 * std::log10(8.0 / step));
  EXPECT_DOUBLE_EQ(d.meanSignedError, step / 64.0);
  EXPECT_DOUBLE_EQ(d.fractionAbove, 1.0 / 16.0);
  // The sign follows b - a.
  EXPECT_DOUBLE_EQ(idvr::compareImages(b, a).meanSignedError, -step / 64.0);
  EXPECT_EQ(idvr::compareImages(a, b, 0.2).fractionAbove, 0.0);
}

TEST(ImageMetrics, UniformErrorGivesKnownPsnr) {
  // Every channel off by 0.125 (exact in binary): rmse 0.125, PSNR 20 log10(8) = 18.0618 dB.
  const Image a = filled(5, 2, glm::vec4(0.25f));
  const Image b = filled(5, 2, glm::vec4(0.125f));
  const idvr::ImageDifference d = idvr::compareImages(a, b);
  EXPECT_EQ(d.maxAbsError, 0.125);
  EXPECT_EQ(d.rmse, 0.125);
  EXPECT_NEAR(d.psnr, 18.0617997398, 1e-9);
  EXPECT_EQ(d.meanSignedError, -0.125);
  EXPECT_EQ(d.fractionAbove, 1.0);
}

TEST(ImageMetrics, FractionAboveCountsPixelsByTheirWorstChannel) {
  const Image a = filled(4, 4, glm::vec4(0.5f));
  Image b = a;
  b.at(0, 0).r = 0.75f;                                // exactly 0.25 off
  b.at(1, 0).a = 0.25f;                                // exactly 0.25 off, in alpha
  b.at(2, 0) = glm::vec4(0.51f, 0.51f, 0.51f, 0.51f);  // small in all four channels
  // Strictly above the threshold: an error equal to it does not count.
  EXPECT_DOUBLE_EQ(idvr::compareImages(a, b, 0.25).fractionAbove, 0.0);
  EXPECT_DOUBLE_EQ(idvr::compareImages(a, b, 0.2499).fractionAbove, 2.0 / 16.0);
  EXPECT_DOUBLE_EQ(idvr::compareImages(a, b, 0.001).fractionAbove, 3.0 / 16.0);
  EXPECT_DOUBLE_EQ(idvr::compareImages(a, b).maxAbsError, 0.25);
}

TEST(ImageMetrics, NanCountsAsAnInfiniteError) {
  const Image a = filled(2, 2, glm::vec4(0.5f));
  Image b = a;
  b.at(1, 1).b = std::numeric_limits<float>::quiet_NaN();
  const idvr::ImageDifference d = idvr::compareImages(a, b);
  EXPECT_TRUE(std::isinf(d.maxAbsError));
  EXPECT_DOUBLE_EQ(d.fractionAbove, 0.25);
  EXPECT_FALSE(d.psnr > 0.0);
}

TEST(ImageMetrics, SizeMismatchIsAnInputError) {
  const Image a(4, 4), b(4, 3);
  try {
    idvr::compareImages(a, b);
    FAIL() << "compared images of different sizes";
  } catch (const idvr::InputError& error) {
    EXPECT_EQ(std::string(error.what()), "images differ in size: 4x4 vs 4x3");
  }
  EXPECT_THROW(idvr::differenceImage(a, b), idvr::InputError);
  EXPECT_THROW(idvr::compareImages(Image(3, 4), a), idvr::InputError);
}

TEST(ImageMetrics, DifferenceImageIsScaledAbsoluteDifference) {
  const Image a = filled(2, 1, glm::vec4(0.5f));
  Image b = a;
  b.at(0, 0) = glm::vec4(0.25f, 0.5f, 0.625f, 0.5f);
  b.at(1, 0) = glm::vec4(0.5f, 0.5f, 0.5f, 0.375f);  // alpha only
  const Image d = idvr::differenceImage(a, b, 4.0f);
  EXPECT_EQ(d.at(0, 0), glm::vec4(1.0f, 0.0f, 0.5f, 1.0f));
  EXPECT_EQ(d.at(1, 0), glm::vec4(0.5f, 0.5f, 0.5f, 1.0f));
  const Image unscaled = idvr::differenceImage(b, a, 1.0f);  // symmetric
  EXPECT_EQ(unscaled.at(0, 0), glm::vec4(0.25f, 0.0f, 0.125f, 1.0f));
}
