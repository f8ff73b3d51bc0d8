// Dilation by a disc: the row-prefix implementation against the definition (stamp a disc of
// radius r around every inside pixel), on seeded random masks, at the borders and radii that
// fall between and on integer distances.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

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

// Box average as first written: per pixel, the terms of its window in ascending offset, each
// tested against the border. The row-at-a-time loops must give these sums bit for bit.
Plane boxAverageByDefinition(const Plane& plane, double radius) {
  const int r = int(std::lround(radius));
  if (r <= 0) return plane;
  Plane rows(plane.width, plane.height), out(plane.width, plane.height);
  for (int y = 0; y < plane.height; ++y)
    for (int x = 0; x < plane.width; ++x) {
      double sum = 0.0;
      int count = 0;
      for (int dx = -r; dx <= r; ++dx)
        if (x + dx >= 0 && x + dx < plane.width) {
          sum += plane.at(x + dx, y);
          ++count;
        }
      rows.at(x, y) = float(sum / count);
    }
  for (int y = 0; y < plane.height; ++y)
    for (int x = 0; x < plane.width; ++x) {
      double sum = 0.0;
      int count = 0;
      for (int dy = -r; dy <= r; ++dy)
        if (y + dy >= 0 && y + dy < plane.height) {
          sum += rows.at(x, y + dy);
          ++count;
        }
      out.at(x, y) = float(sum / count);
    }
  return out;
}

TEST(BoxAverage, MatchesThePerPixelDefinitionBitForBit) {
  const std::uint32_t seed = test::testSeed();
  std::cout << "seed=" << seed << "\n";
  std::mt19937 rng(seed);
  for (int round = 0; round < 40; ++round) {
    const int w = 1 + int(rng() % 90), h = 1 + int(rng() % 60);
    Plane plane(w, h);
    // Dilated footprints (0 and 1), and values from {2^60, -2^60, 1, 3}: a window holding both
    // big ones sums in double to a different result in another order ((2^60 - 2^60) + 1 = 1,
    // but (1 - 2^60) + 2^60 = 0).
    const bool binary = round % 2 == 0;
    const float choices[] = {std::ldexp(1.0f, 60), -std::ldexp(1.0f, 60), 1.0f, 3.0f};
    for (float& v : plane.values) v = binary ? float(rng() % 3 == 0) : choices[rng() % 4];
    for (const double radius : {0.0, 0.4, 1.0, 2.5, 4.0, 7.0, 40.0}) {
      const Plane fast = boxAverage(plane, radius), slow = boxAverageByDefinition(plane, radius);
      ASSERT_EQ(fast.values, slow.values) << "seed " << seed << ", round " << round << ", " << w
                                          << "x" << h << ", radius " << radius;
    }
  }
}

// Chamfer distance (Borgefors): the two raster passes as first written, every neighbour tested
// against the borders, the definition the optimised passes must reproduce bit for bit.
Plane chamferByDefinition(const Plane& inside, ChamferMask mask) {
  struct Step {
    int dx, dy;
    float weight;
  };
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
  Plane d(inside.width, inside.height, std::numeric_limits<float>::infinity());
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

TEST(Chamfer, MatchesTheTwoPassDefinitionOnRandomMasks) {
  const std::uint32_t seed = test::testSeed();
  std::cout << "seed=" << seed << "\n";
  std::mt19937 rng(seed);
  for (int round = 0; round < 60; ++round) {
    // Sizes from 1 pixel (all border) up, densities from empty (all infinite) to dense.
    const int w = 1 + int(rng() % 40), h = 1 + int(rng() % 30);
    const double density = std::uniform_real_distribution<double>(0.0, 0.1)(rng);
    Plane inside(w, h);
    for (float& v : inside.values) v = std::uniform_real_distribution<double>(0, 1)(rng) < density;
    for (const ChamferMask mask : {ChamferMask::ThreeFour, ChamferMask::FiveSevenEleven}) {
      const Plane fast = chamferDistance(inside, mask), slow = chamferByDefinition(inside, mask);
      ASSERT_EQ(fast.values, slow.values) << "seed " << seed << ", round " << round << ", " << w
                                          << "x" << h << ", mask " << int(mask);
    }
  }
}

TEST(Chamfer, DistancesFromOnePixelAreTheMaskWeights) {
  Plane inside(21, 17);
  inside.at(10, 8) = 1.0f;
  const Plane d34 = chamferDistance(inside, ChamferMask::ThreeFour);
  const Plane d5711 = chamferDistance(inside, ChamferMask::FiveSevenEleven);
  for (int y = 0; y < 17; ++y)
    for (int x = 0; x < 21; ++x) {
      const int a = std::abs(x - 10), b = std::abs(y - 8);
      const int hi = std::max(a, b), lo = std::min(a, b);
      // 3-4: lo diagonal steps and hi - lo straight ones, in units of 3.
      EXPECT_FLOAT_EQ(d34.at(x, y), float(4 * lo + 3 * (hi - lo)) / 3.0f) << x << "," << y;
    }
  EXPECT_FLOAT_EQ(d5711.at(11, 8), 1.0f);
  EXPECT_FLOAT_EQ(d5711.at(11, 9), 7.0f / 5.0f);
  EXPECT_FLOAT_EQ(d5711.at(12, 9), 11.0f / 5.0f);
  EXPECT_FLOAT_EQ(d5711.at(13, 9), 16.0f / 5.0f);     // one knight move and one straight
  EXPECT_FLOAT_EQ(d5711.at(0, 0), d5711.at(20, 16));  // the mask is symmetric
}

// Plane::clampedAt clamps x to [0, width - 1] and y to [0, height - 1], each axis to its own
// size: on a tall plane a y beyond the width still reads its own row.
TEST(Plane, ClampedAtClampsEachAxisToItsOwnSize) {
  Plane tall(3, 7);
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 3; ++x) tall.at(x, y) = float(10 * y + x);
  EXPECT_EQ(tall.clampedAt(-1, -1), tall.at(0, 0));
  EXPECT_EQ(tall.clampedAt(1, 5), tall.at(1, 5));
  EXPECT_EQ(tall.clampedAt(1, 6), tall.at(1, 6));
  EXPECT_EQ(tall.clampedAt(1, 7), tall.at(1, 6));
  EXPECT_EQ(tall.clampedAt(5, 4), tall.at(2, 4));
  EXPECT_EQ(tall.clampedAt(-3, 9), tall.at(0, 6));
}

}  // namespace
}  // namespace idvr
