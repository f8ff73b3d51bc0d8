#include "idvr/image_ops.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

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
  const int width = d.width, height = d.height;
  // Each pixel takes the minimum over its neighbours of (their distance + weight); a minimum of
  // the same candidates is the same in any order (no NaN: distances are 0 or +inf to start).
  // So a row takes its candidates from the other rows first (final for this pass, a loop per
  // neighbour that vectorises), then from its one neighbour in the same row, (-1, 0) mirrored
  // by the pass, in a scan along the row.
  float sameRowWeight = 0.0f;
  for (const Step& s : forward)
    if (s.dy == 0) sameRowWeight = s.weight;
  float* values = d.values.data();
  auto pass = [&](int sign, int y) {
    float* row = values + std::ptrdiff_t(y) * width;
    for (const Step& s : forward) {
      if (s.dy == 0) continue;
      const int ny = y + sign * s.dy, dx = sign * s.dx;
      if (ny < 0 || ny >= height) continue;
      const float* other = values + std::ptrdiff_t(ny) * width;
      const int lo = std::max(0, -dx), hi = std::min(width, width - dx);  // 0 <= x + dx < width
      for (int x = lo; x < hi; ++x) row[x] = std::min(row[x], other[x + dx] + s.weight);
    }
    if (width == 0) return;
    if (sign > 0) {
      float previous = row[0];
      for (int x = 1; x < width; ++x)
        row[x] = previous = std::min(row[x], previous + sameRowWeight);
    } else {
      float previous = row[width - 1];
      for (int x = width - 2; x >= 0; --x)
        row[x] = previous = std::min(row[x], previous + sameRowWeight);
    }
  };
  for (int y = 0; y < height; ++y) pass(+1, y);
  for (int y = height - 1; y >= 0; --y) pass(-1, y);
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
  // Row y reads the prefix counts of rows y - r .. y + r only, so they are kept for that window
  // alone (a ring of 2r + 1 rows at most), not for the whole image: a plane of the image's size
  // less per call, which computeImportanceMaps makes per object and frame.
  const int ringRows = std::min(2 * r + 1, std::max(height, 1));
  std::vector<int> ring(std::size_t(width + 1) * ringRows, 0);  // inside pixels in [0, x) of a row
  auto prefixRow = [&](int sy) { return ring.data() + std::size_t(width + 1) * (sy % ringRows); };
  auto countRow = [&](int sy) {
    int* row = prefixRow(sy);
    for (int x = 0; x < width; ++x) row[x + 1] = row[x] + (inside.at(x, sy) != 0.0f ? 1 : 0);
  };
  for (int sy = 0; sy < std::min(r, height); ++sy) countRow(sy);
  for (int y = 0; y < height; ++y) {
    if (y + r < height) countRow(y + r);  // rows below y - r are no longer read
    float* o = out.values.data() + std::size_t(width) * y;
    for (int dy = -r; dy <= r; ++dy) {
      const int w = halfWidth[dy + r], sy = y + dy;
      if (w < 0 || sy < 0 || sy >= height) continue;
      const int* row = prefixRow(sy);
      if (row[width] == 0) continue;
      auto test = [&](int x) {  // the window [x - w, x + w] clipped to the row
        const int lo = std::max(0, x - w), hi = std::min(width, x + w + 1);
        if (row[hi] > row[lo]) o[x] = 1.0f;
      };
      // Where the window needs no clipping, the same test without it, in a loop the compiler
      // vectorises.
      const int first = std::min(w, width), last = std::max(first, width - w);
      for (int x = 0; x < first; ++x) test(x);
      for (int x = first; x < last; ++x) o[x] = row[x + w + 1] > row[x - w] ? 1.0f : o[x];
      for (int x = last; x < width; ++x) test(x);
    }
  }
  return out;
}

Plane boxAverage(const Plane& plane, double radius) {
  const int r = int(std::lround(radius));
  if (r <= 0) return plane;
  // Separable: rows, then columns; each in double so the two backends' sums cannot drift. Each
  // pixel's sum starts at 0 and adds the window's terms in ascending offset, skipping those
  // outside the image; the loops run offset by offset over a whole row of sums (so they
  // vectorise), which adds the same terms in the same order. Output row y reads the row
  // averages of rows y - r .. y + r only, kept for that window (a ring of 2r + 1 rows at most)
  // rather than as a plane of the image's size.
  const int width = plane.width, height = plane.height;
  std::vector<double> sum(static_cast<std::size_t>(width));
  const int ringRows = std::min(2 * r + 1, std::max(height, 1));
  std::vector<float> ring(std::size_t(width) * ringRows);
  auto averagedRow = [&](int y) { return ring.data() + std::size_t(width) * (y % ringRows); };
  auto averageRow = [&](int y) {
    const float* in = plane.values.data() + std::size_t(width) * y;
    float* row = averagedRow(y);
    std::fill(sum.begin(), sum.end(), 0.0);
    for (int dx = -r; dx <= r; ++dx) {
      const int lo = std::max(0, -dx), hi = std::min(width, width - dx);  // 0 <= x + dx < width
      for (int x = lo; x < hi; ++x) sum[std::size_t(x)] += in[x + dx];
    }
    for (int x = 0; x < width; ++x) {
      const int count = std::min(width - 1, x + r) - std::max(0, x - r) + 1;
      row[x] = float(sum[std::size_t(x)] / count);
    }
  };
  Plane out(width, height);
  for (int y = 0; y < std::min(r, height); ++y) averageRow(y);
  for (int y = 0; y < height; ++y) {
    if (y + r < height) averageRow(y + r);  // rows above y - r are no longer read
    std::fill(sum.begin(), sum.end(), 0.0);
    for (int dy = -r; dy <= r; ++dy) {
      const int ny = y + dy;
      if (ny < 0 || ny >= height) continue;
      const float* in = averagedRow(ny);
      for (int x = 0; x < width; ++x) sum[std::size_t(x)] += in[x];
    }
    const int count = std::min(height - 1, y + r) - std::max(0, y - r) + 1;
    for (int x = 0; x < width; ++x) out.at(x, y) = float(sum[std::size_t(x)] / count);
  }
  return out;
}

}  // namespace idvr
