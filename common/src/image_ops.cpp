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
  // out(x, y) = 1 where some inside pixel lies within the disc dx² + dy² <= radius² around it:
  // per disc row dy, a prefix count over row y + dy answers "any inside in [x - w, x + w]".
  const int width = inside.width, height = inside.height;
  Plane out(width, height, 0.0f);
  const int r = int(std::floor(radius));
  if (r < 0) return out;
  const double r2 = radius * radius;
  std::vector<int> halfWidth(2 * r + 1, -1);  // -1: the disc has no pixel in that row
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = 0; dx <= r; ++dx)
      if (double(dx * dx + dy * dy) <= r2) halfWidth[dy + r] = dx;
  std::vector<int> prefix(std::size_t(width + 1) * height, 0);  // inside pixels in [0, x) of y
  for (int y = 0; y < height; ++y) {
    int* row = prefix.data() + std::size_t(width + 1) * y;
    for (int x = 0; x < width; ++x) row[x + 1] = row[x] + (inside.at(x, y) != 0.0f ? 1 : 0);
  }
  for (int y = 0; y < height; ++y)
    for (int dy = -r; dy <= r; ++dy) {
      const int w = halfWidth[dy + r], sy = y + dy;
      if (w < 0 || sy < 0 || sy >= height) continue;
      const int* row = prefix.data() + std::size_t(width + 1) * sy;
      if (row[width] == 0) continue;
      for (int x = 0; x < width; ++x) {
        const int lo = std::max(0, x - w), hi = std::min(width, x + w + 1);
        if (row[hi] > row[lo]) out.at(x, y) = 1.0f;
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
