#include "robustness/robustness_helpers.hpp"

#include <cmath>
#include <cstring>
#include <sstream>

#include "idvr/reference/renderer.hpp"
#include "support/test_support.hpp"
#if __has_include("idvr/fast/renderer.hpp")
#include "idvr/fast/renderer.hpp"
#define IDVR_ROBUSTNESS_HAVE_FAST 1
#endif

namespace idvr::robustness {

std::vector<BackendImage> renderWithEveryBackend(const std::shared_ptr<const Scene>& scene,
                                                 const FrameRequest& request) {
  std::vector<BackendImage> out;
  out.push_back({"reference", reference::makeRenderer(scene)->render(request)});
#ifdef IDVR_ROBUSTNESS_HAVE_FAST
  out.push_back({"fast", fast::makeRenderer(scene)->render(request)});
#endif
  return out;
}

::testing::AssertionResult imageIsSane(const Image& image) {
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      const glm::vec4 p = image.at(x, y);
      for (int c = 0; c < 4; ++c) {
        if (!(std::isfinite(p[c]) && p[c] >= -1e-5f && p[c] <= 1.0f + 1e-5f)) {
          return ::testing::AssertionFailure()
                 << "pixel (" << x << ", " << y << ") channel " << c << " = " << p[c];
        }
        if (c < 3 && p[c] > p.a + 1e-4f) {
          return ::testing::AssertionFailure()
                 << "pixel (" << x << ", " << y << ") colour " << p[c] << " above alpha " << p.a;
        }
      }
    }
  }
  return ::testing::AssertionSuccess();
}

double totalAlpha(const Image& image) {
  double sum = 0.0;
  for (const glm::vec4& p : image.pixels()) sum += p.a;
  return sum;
}

::testing::AssertionResult backendsAgree(const std::vector<BackendImage>& images,
                                         const std::string& name) {
  for (std::size_t n = 1; n < images.size(); ++n) {
    const ImageDifference d =
        compareImages(images[0].result.image, images[n].result.image, 2.0 / 255.0);
    if (d.fractionAbove > 0.001 || d.rmse > 0.5 / 255.0) {
      writeComparisonImages(name + "-" + images[n].backend, images[0].result.image,
                            images[n].result.image);
      return ::testing::AssertionFailure()
             << name << ": " << images[n].backend << " differs from the reference: max "
             << d.maxAbsError * 255 << "/255, rmse " << d.rmse * 255 << "/255, fraction above "
             << d.fractionAbove;
    }
  }
  return ::testing::AssertionSuccess();
}

bool imagesBitwiseEqual(const Image& a, const Image& b) {
  return a.width() == b.width() && a.height() == b.height() &&
         std::memcmp(a.pixels().data(), b.pixels().data(), a.pixels().size() * sizeof(glm::vec4)) ==
             0;
}

}  // namespace idvr::robustness
