#include "idvr/image_ops.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace idvr {

float Plane::clampedAt(int x, int y) const {
  return at(std::clamp(x, 0, width - 1), std::clamp(y, 0, height - 1));
}

Plane chamferDistance(const Plane& inside, ChamferMask mask) {
  struct Step {
    int dx, dy;
    float weight;
  };
  // Forward-pass neighbours (already visited in raster order); the backward pass mirrors them.
  std::vector<Step> forward;
  float unit;
  if (mask == ChamferMask::ThreeFour) {
    forward = {{-1, 0, 3}, {-1, -1, 4}, {0, -1, 3}, {1, -1, 4}};
    unit = 3.0f;
  } else {
    forward = {{-1, 0, 5},   {-1, -1, 7},  {0, -1, 5},  {1, -1, 7},
               {-2, -1, 11}, {-1, -2, 11}, {1, -2, 11}, {2, -1, 11}};
    unit = 5.0f;
  }
  const float inf = std::numeric_limits<float>::infinity();
  Plane d(inside.width, inside.height, inf);
  for (std::size_t i = 0; i < d.values.size(); ++i)
    if (inside.values[i] != 0.0f) d.values[i] = 0.0f;
  auto relax = [&](int x, int y, int dx, int dy, float w) {
    const int nx = x + dx, ny = y + dy;
    if (nx < 0 || ny < 0 || nx >= d.width || ny >= d.height) return;
    d.at(x, y) = std::min(d.at(x, y), d.at(nx, ny) + w);
  };
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x)
      for (const Step& s : forward) relax(x, y, s.dx, s.dy, s.weight);
  for (int y = d.height - 1; y >= 0; --y)
    for (int x = d.width - 1; x >= 0; --x)
      for (const Step& s : forward) relax(x, y, -s.dx, -s.dy, s.weight);
  for (float& v : d.values) v /= unit;
  return d;
}

Plane dilate(const Plane& inside, double radius) {
  Plane out(inside.width, inside.height, 0.0f);
  const int r = int(std::floor(radius));
  const double r2 = radius * radius;
  for (int y = 0; y < inside.height; ++y)
    for (int x = 0; x < inside.width; ++x) {
      if (inside.at(x, y) == 0.0f) continue;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= inside.width || ny >= inside.height) continue;
          if (double(dx * dx + dy * dy) <= r2) out.at(nx, ny) = 1.0f;
        }
    }
  return out;
}

Plane boxAverage(const Plane& plane, double radius) {
  const int r = int(std::lround(radius));
  if (r <= 0) return plane;
  // Separable: rows, then columns; each in double so the two backends' sums cannot drift.
  Plane rows(plane.width, plane.height);
  for (int y = 0; y < plane.height; ++y)
    for (int x = 0; x < plane.width; ++x) {
      double sum = 0.0;
      int count = 0;
      for (int dx = -r; dx <= r; ++dx) {
        const int nx = x + dx;
        if (nx < 0 || nx >= plane.width) continue;
        sum += plane.at(nx, y);
        ++count;
      }
      rows.at(x, y) = float(sum / count);
    }
  Plane out(plane.width, plane.height);
  for (int y = 0; y < plane.height; ++y)
    for (int x = 0; x < plane.width; ++x) {
      double sum = 0.0;
      int count = 0;
      for (int dy = -r; dy <= r; ++dy) {
        const int ny = y + dy;
        if (ny < 0 || ny >= plane.height) continue;
        sum += rows.at(x, ny);
        ++count;
      }
      out.at(x, y) = float(sum / count);
    }
  return out;
}

}  // namespace idvr
