#include "cell_projection.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace idvr::fast {

std::vector<std::uint8_t> cellSetMask(const Frame& f, const std::vector<std::uint32_t>& cellList,
                                      const std::vector<std::uint8_t>& inSet) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const int w = f.frame.width, h = f.frame.height;
  const Camera& camera = f.frame.camera;
  const bool perspective = camera.projection == Projection::Perspective;
  const glm::dvec3 eye = camera.eye, forward = camera.forward(), right = camera.right(),
                   up = camera.trueUp();
  const double halfHeight =
      perspective ? std::tan(glm::radians(camera.fovYDegrees) * 0.5) : camera.orthoHeight * 0.5;
  const double halfWidth = halfHeight * double(w) / double(h);
  const std::array<int, 3> cells = f.walk.cells;
  constexpr int kSide = 1 << kMacrocellShift;
  std::vector<std::uint8_t> mask(std::size_t(w) * h, 0);
  for (const std::uint32_t c : cellList) {
    const int cx = int(c % std::uint32_t(cells[0])),
              cy = int(c / std::uint32_t(cells[0]) % std::uint32_t(cells[1])),
              cz = int(c / std::uint32_t(cells[0] * cells[1]));
    const std::array<int, 3> at{cx, cy, cz};
    bool boundary = false;
    for (int a = 0; a < 3 && !boundary; ++a)
      for (int step = -1; step <= 1 && !boundary; step += 2) {
        std::array<int, 3> nb = at;
        nb[a] += step;
        boundary = nb[a] < 0 || nb[a] >= cells[a] ||
                   !inSet[std::size_t(nb[0]) +
                          std::size_t(cells[0]) * (nb[1] + std::size_t(cells[1]) * nb[2])];
      }
    if (!boundary) continue;
    double minX = kInf, maxX = -kInf, minY = kInf, maxY = -kInf;
    int behind = 0;
    for (int corner = 0; corner < 8; ++corner) {
      glm::dvec3 index;
      for (int a = 0; a < 3; ++a)
        index[a] = (corner >> a & 1)
                       ? double(std::min((at[a] + 1) * kSide, f.grid.dims[a]) - 1) + 1.0
                       : double(at[a] * kSide) - 1.0;
      const glm::dvec3 v = glm::dvec3(f.grid.indexToWorld * glm::dvec4(index, 1.0)) - eye;
      double sx = glm::dot(v, right), sy = glm::dot(v, up);
      if (perspective) {
        const double z = glm::dot(v, forward);
        if (!(z > 1e-9 * (1.0 + glm::length(v)))) {
          ++behind;
          continue;
        }
        sx /= z;
        sy /= z;
      }
      const double px = (sx / halfWidth + 1.0) * 0.5 * w, py = (1.0 - sy / halfHeight) * 0.5 * h;
      minX = std::min(minX, px);
      maxX = std::max(maxX, px);
      minY = std::min(minY, py);
      maxY = std::max(maxY, py);
    }
    if (behind == 8) continue;                                     // no pixel's ray reaches it
    if (behind > 0 || !(minX <= maxX && minY <= maxY)) return {};  // every pixel may
    // Pixel x's ray passes through x + 1/2; one pixel of margin on each side.
    const int x0 = int(std::floor(std::clamp(minX - 1.5, -1.0, double(w)))),
              x1 = int(std::ceil(std::clamp(maxX + 0.5, -1.0, double(w)))),
              y0 = int(std::floor(std::clamp(minY - 1.5, -1.0, double(h)))),
              y1 = int(std::ceil(std::clamp(maxY + 0.5, -1.0, double(h))));
    for (int y = std::max(0, y0); y <= std::min(h - 1, y1); ++y)
      std::fill(mask.begin() + std::ptrdiff_t(y) * w + std::max(0, x0),
                mask.begin() + std::ptrdiff_t(y) * w + std::min(w - 1, x1) + 1, 1);
  }
  return mask;
}

}  // namespace idvr::fast
