// Dilation by a disc: the row-prefix implementation against the definition (stamp a disc of
// radius r around every inside pixel), on seeded random masks, at the borders and radii that
// fall between and on integer distances.
#include <cmath>
#include <iostream>
#include <random>

#include <gtest/gtest.h>

#include "idvr/image_ops.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

Plane dilateByDefinition(const Plane& inside, double radius) {
  Plane out(inside.width, inside.height, 0.0f);
  const int r = int(std::floor(radius));
  for (int y = 0; y < inside.height; ++y)
    for (int x = 0; x < inside.width; ++x) {
      if (inside.at(x, y) == 0.0f) continue;
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= inside.width || ny >= inside.height) continue;
          if (double(dx * dx + dy * dy) <= radius * radius) out.at(nx, ny) = 1.0f;
        }
    }
  return out;
}

TEST(Dilate, MatchesTheDiscDefinitionOnRandomMasks) {
  const std::uint32_t seed = test::testSeed();
  std::cout << "seed=" << seed << "\n";
  std::mt19937 rng(seed);
  for (int round = 0; round < 40; ++round) {
    const int w = 1 + int(rng() % 70), h = 1 + int(rng() % 50);
    const double density = std::uniform_real_distribution<double>(0.0, 0.08)(rng);
    Plane mask(w, h);
    for (float& v : mask.values) v = std::uniform_real_distribution<double>(0, 1)(rng) < density;
    for (const double radius : {0.0, 1.0, 1.5, std::sqrt(8.0), 2.9, 4.0, 6.0, 6.5}) {
      const Plane fast = dilate(mask, radius), slow = dilateByDefinition(mask, radius);
      ASSERT_EQ(fast.values, slow.values) << "seed " << seed << ", round " << round << ", " << w
                                          << "x" << h << ", radius " << radius;
    }
  }
}

TEST(Dilate, OnePixelBecomesADisc) {
  Plane mask(15, 15);
  mask.at(7, 7) = 1.0f;
  const Plane d = dilate(mask, 2.0);
  int count = 0;
  for (float v : d.values) count += v != 0.0f;
  EXPECT_EQ(count, 13);  // |dx|,|dy| with dx² + dy² <= 4: 1 + 4 + 4 + 4
  EXPECT_EQ(d.at(9, 7), 1.0f);
  EXPECT_EQ(d.at(8, 8), 1.0f);
  EXPECT_EQ(d.at(9, 8), 0.0f);
  const Plane corner = dilate(Plane(4, 4), 3.0);
  for (float v : corner.values) EXPECT_EQ(v, 0.0f);
}

}  // namespace
}  // namespace idvr
