// Shared by the robustness tests: render a scene with every backend that is built, and the
// checks that make "renders sensibly" concrete.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "idvr/image.hpp"
#include "idvr/render.hpp"
#include "idvr/scene.hpp"

namespace idvr::robustness {

struct BackendImage {
  std::string backend;
  RenderResult result;
};

// The reference image first, then the fast one when the fast backend is linked.
std::vector<BackendImage> renderWithEveryBackend(const std::shared_ptr<const Scene>& scene,
                                                 const FrameRequest& request = {});

// Every channel finite and in [0, 1], and premultiplied: colour never above alpha (+ rounding).
::testing::AssertionResult imageIsSane(const Image& image);

// Sum of alpha over the image: how much is on screen.
double totalAlpha(const Image& image);

// The fast image matches the reference within the differential tests' tolerances (at most 0.1 %
// of pixels more than 2/255 apart, RMSE at most 0.5/255); writes comparison pictures otherwise.
::testing::AssertionResult backendsAgree(const std::vector<BackendImage>& images,
                                         const std::string& name);

bool imagesBitwiseEqual(const Image& a, const Image& b);

}  // namespace idvr::robustness
