// The fast backend's contour intensity (fast/compositor.hpp, raiseContour: the running maximum of
// a contour segment, with the power left out where it cannot raise it) against the reference's
// contourIntensity, one sample at a time: raiseContour(current, ...) must be exactly
// max(current, contourIntensity(...)). The render-level differential tests meet the window's
// edges (a gradient magnitude exactly at gradient_low or gradient_high, or equal ends) only by
// chance; here seeded random cases put magnitudes on them on purpose.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>

#include <glm/glm.hpp>

#include "fast/compositor.hpp"
#include "reference/local_styles.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

TEST(ContourWindow, FastRunningMaximumIsTheReferenceIntensityAtAndBetweenTheWindowEnds) {
  const std::uint32_t seed = test::testSeed();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const std::array<float, 5> sharpnesses{1.0f, 8.0f, 0.5f, 3.7f, 32.0f};
  int windowEdges = 0, raised = 0;
  for (int c = 0; c < 20000; ++c) {
    ContourSettings s;
    s.sharpness = sharpnesses[rng() % sharpnesses.size()];
    const unsigned shape = rng() % 4;  // a ramp, equal ends, reversed ends, a ramp from 0
    s.gradientLow = float(4.0 * unit(rng));
    s.gradientHigh = shape == 1   ? s.gradientLow
                     : shape == 2 ? float(s.gradientLow * unit(rng))
                                  : float(s.gradientLow + 4.0 * unit(rng));
    if (shape == 3) s.gradientLow = 0.0f;
    // A magnitude at one of the ends (one ulp either side too), or anywhere around the window.
    double magnitude;
    switch (rng() % 6) {
      case 0: magnitude = double(s.gradientLow); break;
      case 1: magnitude = double(s.gradientHigh); break;
      case 2: magnitude = std::nextafter(double(s.gradientHigh), 0.0); break;
      case 3: magnitude = std::nextafter(double(s.gradientHigh), 10.0); break;
      default: magnitude = 6.0 * unit(rng); break;
    }
    // Along an axis the gradient's length is the magnitude exactly (sqrt(m·m) rounds to |m|);
    // in a random direction it is only close to it.
    glm::dvec3 gradient(0.0);
    if (rng() % 4 != 0) {
      gradient[rng() % 3] = (rng() % 2 ? -1.0 : 1.0) * magnitude;
    } else {
      gradient = glm::normalize(glm::dvec3(normal(rng), normal(rng), normal(rng))) * magnitude;
    }
    const double length = glm::length(gradient);
    if (length > 0.0 && (length == double(s.gradientLow) || length == double(s.gradientHigh)))
      ++windowEdges;
    const glm::dvec3 view =
        glm::normalize(glm::dvec3(normal(rng), normal(rng), normal(rng)) + glm::dvec3(1e-9));
    const double intensity = reference::contourIntensity(s, gradient, view);
    // The running maximum so far: none yet, below, at or above this sample's intensity.
    std::array<double, 4> currents{0.0, intensity * unit(rng), intensity,
                                   intensity + (1.0 - intensity) * unit(rng)};
    for (double current : currents) {
      const double got = fast::raiseContour(current, s, gradient, view);
      const double want = std::max(current, intensity);
      if (got > current) ++raised;
      if (got != want) {
        ADD_FAILURE() << "seed " << seed << ", case " << c << ": gradient_low " << s.gradientLow
                      << ", gradient_high " << s.gradientHigh << ", sharpness " << s.sharpness
                      << ", |gradient| " << magnitude << ", current " << current << ": fast " << got
                      << ", reference max(current, " << intensity << ") = " << want;
        return;
      }
    }
  }
  // The sweep must reach the window's ends and raise the maximum, or it tests nothing.
  EXPECT_GT(windowEdges, 4000);
  EXPECT_GT(raised, 5000);
}

}  // namespace
}  // namespace idvr
