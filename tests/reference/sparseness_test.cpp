// Levels of sparseness (paper V) and local styles of the reference, against their definitions.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "idvr/phantom.hpp"
#include "idvr/reference/renderer.hpp"
#include "reference/local_styles.hpp"
#include "reference/sparseness.hpp"
#include "support/scene_builder.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

TEST(ReferenceSparseness, ScreenDoorVisibleFractionIsTheLevel) {
  for (int period : {3, 4, 5}) {
    const double cells = double(period) * period * period;
    for (double level : {0.05, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0}) {
      long visible = 0, total = 0;
      for (int k = -7; k < 33; ++k)
        for (int j = 0; j < 40; ++j)
          for (int i = 3; i < 43; ++i) {
            visible += reference::screenDoorVisible({i, j, k}, period, level);
            ++total;
          }
      EXPECT_NEAR(double(visible) / total, level, 0.5 / cells + 0.002)
          << "period " << period << " level " << level;
      if (period == 4) {
        EXPECT_NEAR(double(visible) / total, level, 0.01);
      }
    }
  }
}

TEST(ReferenceSparseness, ScreenDoorLeavesTheWireframeLattice) {
  const int period = 4;
  // (3P - 2) voxels of every P^3 cell lie on the lattice lines through the cell's corner.
  const double level = (3.0 * period - 2.0) / (period * period * period) + 1e-9;
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) {
        const int zeros = (i % period == 0) + (j % period == 0) + (k % period == 0);
        EXPECT_EQ(reference::screenDoorVisible({i, j, k}, period, level), zeros >= 2)
            << i << "," << j << "," << k;
      }
}

// Analytic keys: f = a·x has |g| = a and no curvature; f = |p - c| has |g| = 1 and iso-spheres
// of radius r, so sqrt(k1^2 + k2^2) = sqrt(2)/r.
TEST(ReferenceSparseness, ThinningKeysMatchAnalyticFields) {
  Grid grid;
  grid.dims = {41, 41, 41};
  grid.spacing = {2.0, 2.0, 2.0};
  grid.indexToWorld = glm::dmat4(2.0);
  grid.indexToWorld[3][3] = 1.0;
  Volume ramp(grid, VoxelType::Float32), radial(grid, VoxelType::Float32);
  for (int k = 0; k < 41; ++k)
    for (int j = 0; j < 41; ++j)
      for (int i = 0; i < 41; ++i) {
        ramp.setValueAt(ramp.index(i, j, k), 3.0f * 2.0f * i);  // 3 per world unit
        radial.setValueAt(radial.index(i, j, k),
                          float(2.0 * std::sqrt((i - 20.0) * (i - 20.0) + (j - 20.0) * (j - 20.0) +
                                                (k - 20.0) * (k - 20.0))));
      }
  const auto r = reference::thinningKeys(ramp, {10, 12, 14});
  EXPECT_NEAR(r.gradientMagnitude, 3.0, 1e-5);
  EXPECT_NEAR(r.curvatureMagnitude, 0.0, 1e-6);
  for (int offset : {6, 10, 15}) {
    const auto s = reference::thinningKeys(radial, {20 + offset, 20, 20});
    const double radius = 2.0 * offset;
    EXPECT_NEAR(s.gradientMagnitude, 1.0, 1e-3) << offset;
    EXPECT_NEAR(s.curvatureMagnitude, std::sqrt(2.0) / radius, 0.05 * std::sqrt(2.0) / radius)
        << offset;
  }
}

// Thinning keeps exactly ceil(S·N) voxels: the strongest-gradient fraction ordered by curvature
// first, then the rest by gradient.
TEST(ReferenceSparseness, ThinningKeepsTheTopVoxelsByTheDocumentedKeys) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  Grid grid;
  grid.dims = {12, 11, 10};
  Volume field(grid, VoxelType::Float32);
  std::uniform_real_distribution<float> value(0.0f, 100.0f);
  for (std::size_t v = 0; v < grid.voxelCount(); ++v) field.setValueAt(v, value(rng));
  std::vector<std::uint8_t> inside(grid.voxelCount(), 0);
  std::size_t count = 0;
  for (std::size_t v = 0; v < inside.size(); ++v) count += inside[v] = (rng() % 3 != 0);
  const double surfaceFraction = 0.3;
  const std::vector<double> ranks = reference::thinningRanks(field, inside, surfaceFraction);
  std::vector<std::pair<double, reference::ThinningKeys>> kept;
  for (double level : {0.1, 0.3, 0.55, 0.9}) {
    std::size_t keptCount = 0;
    double minKeptGradient = 1e30, maxDroppedGradient = -1.0;
    for (int k = 0; k < 10; ++k)
      for (int j = 0; j < 11; ++j)
        for (int i = 0; i < 12; ++i) {
          const std::size_t v = field.index(i, j, k);
          if (!inside[v]) {
            EXPECT_EQ(ranks[v], 1.0);
            continue;
          }
          const double g = reference::thinningKeys(field, {i, j, k}).gradientMagnitude;
          if (ranks[v] < level) {
            ++keptCount;
            minKeptGradient = std::min(minKeptGradient, g);
          } else {
            maxDroppedGradient = std::max(maxDroppedGradient, g);
          }
        }
    EXPECT_EQ(keptCount, std::size_t(std::ceil(level * count))) << "level " << level;
    // Above the surface fraction, every kept voxel has a stronger gradient than every dropped one.
    if (level > surfaceFraction) {
      EXPECT_GE(minKeptGradient, maxDroppedGradient) << level;
    }
  }
  // Within the surface fraction, the order is by curvature.
  std::vector<std::pair<double, double>> surface;  // (rank, curvature)
  for (int k = 0; k < 10; ++k)
    for (int j = 0; j < 11; ++j)
      for (int i = 0; i < 12; ++i) {
        const std::size_t v = field.index(i, j, k);
        if (inside[v] && ranks[v] < surfaceFraction - 1.0 / count)
          surface.push_back(
              {ranks[v], reference::thinningKeys(field, {i, j, k}).curvatureMagnitude});
      }
  std::sort(surface.begin(), surface.end());
  for (std::size_t i = 1; i < surface.size(); ++i)
    ASSERT_GE(surface[i - 1].second, surface[i].second) << "seed " << seed;
}

TEST(ReferenceStyles, ContourIsZeroWithoutGradient) {
  ContourSettings settings;
  EXPECT_EQ(reference::contourIntensity(settings, glm::dvec3(0.0), glm::dvec3(0, 0, 1)), 0.0);
  // Silhouette (gradient across the view) is brightest, facing the viewer darkest.
  EXPECT_NEAR(reference::contourIntensity(settings, glm::dvec3(5, 0, 0), glm::dvec3(0, 0, 1)), 1.0,
              1e-12);
  EXPECT_NEAR(reference::contourIntensity(settings, glm::dvec3(0, 0, 5), glm::dvec3(0, 0, 1)), 0.0,
              1e-12);
  // A constant volume rendered with the contour style is black and transparent.
  Grid grid;
  grid.dims = {8, 8, 8};
  Volume constant(grid, VoxelType::Float32);
  for (std::size_t v = 0; v < grid.voxelCount(); ++v) constant.setValueAt(v, 0.5f);
  test::SceneBuilder b;
  const int f = b.addField("f", constant);
  b.setRest(f, test::constantTf(glm::vec3(1.0f), 1.0f));
  b.orthographicAlongZ();
  auto scene = std::make_shared<Scene>(*b.build());
  scene->objects.back().appearance.style = LocalStyle::Contour;
  const RenderResult r = reference::makeRenderer(scene)->render({});
  for (const glm::vec4& p : r.image.pixels()) ASSERT_EQ(p, glm::vec4(0.0f));
}

// X-ray is normalised: its opacity does not grow with the thickness of the segment (a uniform
// slab of any thickness gives the transfer function's opacity, where DVR grows); MIP takes the
// transfer function at the largest value.
TEST(ReferenceStyles, XrayIsNormalisedAndMipTakesTheMaximum) {
  for (LocalStyle style : {LocalStyle::Xray, LocalStyle::Mip, LocalStyle::Dvr}) {
    std::vector<float> alphas;
    for (int thickness : {4, 12}) {
      const int n = 16;
      Volume slab = makeSlabPhantom(n, n, thickness, 0, thickness - 1);
      test::SceneBuilder b;
      const int f = b.addField("f", slab);
      b.setRest(f, test::rampTf(0.0f, 1.0f, glm::vec3(1.0f), 0.1f));
      b.orthographicAlongZ();
      auto scene = std::make_shared<Scene>(*b.build());
      scene->objects.back().appearance.style = style;
      alphas.push_back(reference::makeRenderer(scene)->render({}).image.at(8, 8).a);
    }
    if (style == LocalStyle::Dvr) {
      // 8 and 24 samples of 1 - 0.9^(1/2) each.
      EXPECT_NEAR(alphas[0], 1.0 - std::pow(0.9, 4.0), 1e-5);
      EXPECT_NEAR(alphas[1], 1.0 - std::pow(0.9, 12.0), 1e-5);
    } else {
      EXPECT_NEAR(alphas[0], 0.1f, 1e-6) << int(style);
      EXPECT_NEAR(alphas[1], 0.1f, 1e-6) << int(style);
    }
  }
}

}  // namespace
}  // namespace idvr
