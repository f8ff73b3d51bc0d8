// 2D operations on footprint images that importance compositing needs, shared by both backends
// so they agree exactly: the chamfer distance transform (Borgefors 1986), dilation by a disc,
// and box averaging (docs/model.md 8.1 "Footprints" and 8.3 "Cut depths").
#pragma once

#include <vector>

#include "idvr/scene.hpp"

namespace idvr {

// A width x height grid of floats, row-major, row 0 at the top.
struct Plane {
  int width = 0;
  int height = 0;
  std::vector<float> values;

  Plane() = default;
  Plane(int w, int h, float fill = 0.0f) : width(w), height(h), values(std::size_t(w) * h, fill) {}
  float& at(int x, int y) { return values[std::size_t(y) * width + x]; }
  float at(int x, int y) const { return values[std::size_t(y) * width + x]; }
  float clampedAt(int x, int y) const;
};

// Distance in pixels from each pixel to the nearest pixel where `inside` is non-zero (0 there),
// by the two-pass chamfer transform with the 3-4 mask (/3) or the 5-7-11 mask (/5). With no
// inside pixel at all, every distance is +infinity.
Plane chamferDistance(const Plane& inside, ChamferMask mask);

// 1 where some inside pixel lies within `radius` pixels (Euclidean), else 0.
Plane dilate(const Plane& inside, double radius);

// Mean over the (2r+1)^2 box around each pixel, r = round(radius), clamped to the image.
Plane boxAverage(const Plane& plane, double radius);

}  // namespace idvr
