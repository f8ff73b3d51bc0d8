// Levels of sparseness (paper V) and local styles of the reference, against their definitions.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <vector>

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

// The order within each class is the dispersed key of docs/model.md 9, worked out by hand for
// P = 4 (b = 2 bits; reversed over 2 bits 1 -> 2, 2 -> 1, 3 -> 3; interleaved x, y, z from the
// highest reversed bit): the lines' keys are (0,0,2) 1, (0,2,0) 2, (2,0,0) 4, (0,0,1) 8,
// (0,0,3) 9, (0,1,0) 16, (0,3,0) 18, (1,0,0) 32, (3,0,0) 36. Plain Morton order, or a key
// over unreversed coordinates, would rank (1,0,0) before (2,0,0).
TEST(ReferenceSparseness, ScreenDoorRanksFollowTheDispersedKey) {
  const std::array<std::array<int, 3>, 10> firstTen = {{{0, 0, 0},
                                                        {0, 0, 2},
                                                        {0, 2, 0},
                                                        {2, 0, 0},
                                                        {0, 0, 1},
                                                        {0, 0, 3},
                                                        {0, 1, 0},
                                                        {0, 3, 0},
                                                        {1, 0, 0},
                                                        {3, 0, 0}}};
  for (int r = 0; r < 10; ++r)
    EXPECT_EQ(reference::screenDoorRank(firstTen[std::size_t(r)], 4), r)
        << firstTen[std::size_t(r)][0] << "," << firstTen[std::size_t(r)][1] << ","
        << firstTen[std::size_t(r)][2];
  // At S = 4/64 every other voxel of each lattice line through the corner is drawn, per cell.
  for (int k = -4; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) {
        const int a = i % 4, b = j % 4, c = ((k % 4) + 4) % 4;
        const bool expected = (a == 0 && b == 0 && c == 0) || (a == 2 && b == 0 && c == 0) ||
                              (a == 0 && b == 2 && c == 0) || (a == 0 && b == 0 && c == 2);
        EXPECT_EQ(reference::screenDoorVisible({i, j, k}, 4, 4.0 / 64.0), expected)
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
  // At the grid's faces and corners too: one-sided differences there (clamped indices halved
  // the gradient at a face, and read a first difference as the Hessian, curvature 0.72 on a
  // plane).
  Volume oblique(grid, VoxelType::Float32);
  for (int k = 0; k < 41; ++k)
    for (int j = 0; j < 41; ++j)
      for (int i = 0; i < 41; ++i) oblique.setValueAt(oblique.index(i, j, k), float(i + j));
  for (const std::array<int, 3> voxel :
       {std::array<int, 3>{0, 8, 8}, {40, 8, 8}, {0, 0, 0}, {40, 40, 40}, {8, 0, 40}, {8, 8, 8}}) {
    const auto e = reference::thinningKeys(oblique, voxel);
    EXPECT_NEAR(e.gradientMagnitude, std::sqrt(2.0) / 2.0, 1e-12) << voxel[0] << "," << voxel[1];
    EXPECT_NEAR(e.curvatureMagnitude, 0.0, 1e-12) << voxel[0] << "," << voxel[1];
  }
  for (int offset : {6, 10, 15}) {
    const auto s = reference::thinningKeys(radial, {20 + offset, 20, 20});
    const double radius = 2.0 * offset;
    EXPECT_NEAR(s.gradientMagnitude, 1.0, 1e-3) << offset;
    EXPECT_NEAR(s.curvatureMagnitude, std::sqrt(2.0) / radius, 0.05 * std::sqrt(2.0) / radius)
        << offset;
  }
  // Off the axes, where the Hessian's mixed terms are not zero (on an axis a sign error in them
  // goes unseen).
  for (const std::array<int, 3> voxel :
       {std::array<int, 3>{27, 27, 24}, {12, 29, 14}, {31, 13, 28}}) {
    const auto s = reference::thinningKeys(radial, voxel);
    const double radius = 2.0 * std::sqrt((voxel[0] - 20.0) * (voxel[0] - 20.0) +
                                          (voxel[1] - 20.0) * (voxel[1] - 20.0) +
                                          (voxel[2] - 20.0) * (voxel[2] - 20.0));
    EXPECT_NEAR(s.gradientMagnitude, 1.0, 1e-2) << voxel[0] << "," << voxel[1] << "," << voxel[2];
    EXPECT_NEAR(s.curvatureMagnitude, std::sqrt(2.0) / radius, 0.05 * std::sqrt(2.0) / radius)
        << voxel[0] << "," << voxel[1] << "," << voxel[2];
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

// Where every voxel ties (a constant field: |g| = 0 everywhere), thinning spreads the kept voxels
// evenly (docs/model.md 9): at S = 1/2 and 1/8 every 2 x 2 x 2 block of an 8^3 grid keeps 4 and 1
// of its voxels. Before, ties went by linear index, so S = 1/2 kept the lower half of the grid in
// z and nothing above it.
TEST(ReferenceSparseness, ThinningSpreadsTiedVoxelsEvenly) {
  Grid grid;
  grid.dims = {8, 8, 8};
  Volume field(grid, VoxelType::Float32);
  for (std::size_t v = 0; v < grid.voxelCount(); ++v) field.setValueAt(v, 3.0f);
  const std::vector<std::uint8_t> inside(grid.voxelCount(), 1);
  const std::vector<double> ranks = reference::thinningRanks(field, inside, 0.25);
  for (const auto& [level, perBlock] : {std::pair{0.5, 4}, std::pair{0.125, 1}})
    for (int bz = 0; bz < 8; bz += 2)
      for (int by = 0; by < 8; by += 2)
        for (int bx = 0; bx < 8; bx += 2) {
          int kept = 0;
          for (int k = bz; k < bz + 2; ++k)
            for (int j = by; j < by + 2; ++j)
              for (int i = bx; i < bx + 2; ++i) kept += ranks[field.index(i, j, k)] < level;
          ASSERT_EQ(kept, perBlock)
              << "level " << level << " block " << bx << "," << by << "," << bz;
        }
}

TEST(ReferenceStyles, ContourIntensityFollowsItsDefinition) {
  ContourSettings settings;
  EXPECT_EQ(reference::contourIntensity(settings, glm::dvec3(0.0), glm::dvec3(0, 0, 1)), 0.0);
  // Silhouette (gradient across the view) is brightest, facing the viewer darkest.
  EXPECT_NEAR(reference::contourIntensity(settings, glm::dvec3(5, 0, 0), glm::dvec3(0, 0, 1)), 1.0,
              1e-12);
  EXPECT_NEAR(reference::contourIntensity(settings, glm::dvec3(0, 0, 5), glm::dvec3(0, 0, 1)), 0.0,
              1e-12);
  // In between, I = g(|grad|) (1 - |n.v|)^k (docs/model.md 7): at 60 degrees |n.v| = 1/2, so
  // 2^-8 for the default k = 8 and 1/4 for k = 2; the window g ramps from gradient_low to
  // gradient_high (|grad| = 0.5 of 0..1: one half).
  const glm::dvec3 sixty(5.0 * std::sqrt(3.0) / 2.0, 0.0, 2.5);
  EXPECT_NEAR(reference::contourIntensity(settings, sixty, glm::dvec3(0, 0, 1)), std::pow(0.5, 8.0),
              1e-12);
  ContourSettings soft = settings;
  soft.sharpness = 2.0f;
  EXPECT_NEAR(reference::contourIntensity(soft, sixty, glm::dvec3(0, 0, -1)), 0.25, 1e-12);
  EXPECT_NEAR(reference::contourIntensity(soft, sixty / 10.0, glm::dvec3(0, 0, 1)), 0.125, 1e-7);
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

// A field that rises along the ray, v = z / (n - 1), through a transfer function whose opacity
// (0.5 v) and colour (red to blue) both follow it, unshaded: MIP's segment is the transfer
// function at the largest value (the far end: opacity 0.5, blue), x-ray's is the mean opacity
// (0.25) with colour sum(a_i c_i) / n, whose blue is twice its red (means of 0.5 v^2 and
// 0.5 v (1 - v) over a uniform v: 1/6 and 1/12). A constant field cannot tell the maximum from
// the minimum or the mean from the largest.
TEST(ReferenceStyles, MipTakesTheLargestValueAndXrayTheMeanAlongARisingField) {
  const int n = 32;
  Grid grid;
  grid.dims = {8, 8, n};
  Volume field(grid, VoxelType::Float32);
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 8; ++x) field.setValueAt(field.index(x, y, z), float(z) / float(n - 1));
  const TransferFunction redToBlue(
      {{0.0f, {1.0f, 0.0f, 0.0f, 0.0f}}, {1.0f, {0.0f, 0.0f, 1.0f, 0.5f}}});
  std::map<LocalStyle, glm::vec4> pixel;
  for (LocalStyle style : {LocalStyle::Mip, LocalStyle::Xray}) {
    test::SceneBuilder b;
    const int f = b.addField("f", field);
    b.setRest(f, redToBlue);
    b.orthographicAlongZ();
    auto scene = std::make_shared<Scene>(*b.build());
    scene->objects.back().appearance.style = style;
    scene->objects.back().appearance.shading = false;
    pixel[style] = reference::makeRenderer(scene)->render({}).image.at(4, 4);
  }
  const glm::vec4 mip = pixel[LocalStyle::Mip], xray = pixel[LocalStyle::Xray];
  // The last sample lies within half a step (1/62 of the ramp) of the far end.
  EXPECT_NEAR(mip.a, 0.5, 0.5 / 62.0 + 1e-6);
  EXPECT_GT(mip.b, 30.0 * mip.r) << "MIP's colour is the transfer function's at the maximum";
  EXPECT_NEAR(xray.a, 0.25, 0.01);
  EXPECT_NEAR(xray.b / xray.r, 2.0, 0.1);
}

// A segment of a non-DVR style at sparseness level S (docs/model.md 7 and 9): under the opacity
// scheme its opacity is S times its opacity at S = 1 (MIP with saturation also moves its colour
// S of the way from grey); under the screen door, thinning and the style scheme the level does
// not scale it (those schemes thin or blend whole samples and segments instead). The field
// rises along x + z: across the view, so that the contour style sees a contour at 45°, and
// along the segment, so that MIP's maximum and x-ray's mean differ.
TEST(ReferenceStyles, SegmentsAreLevelledUnderTheOpacitySchemeOnly) {
  const int n = 16;
  Grid grid;
  grid.dims = {n, 8, n};
  Volume field(grid, VoxelType::Float32);
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < n; ++x)
        field.setValueAt(field.index(x, y, z), float(x + z) / float(2 * (n - 1)));
  const TransferFunction redToBlue(
      {{0.0f, {1.0f, 0.0f, 0.0f, 0.0f}}, {1.0f, {0.0f, 0.2f, 1.0f, 0.8f}}});
  const Ray ray{glm::dvec3(5.0, 4.0, -1.0), glm::dvec3(0.0, 0.0, 1.0)};
  const double level = 0.4;
  for (LocalStyle style : {LocalStyle::Mip, LocalStyle::Xray, LocalStyle::Contour}) {
    for (SparsenessScheme scheme : {SparsenessScheme::Opacity, SparsenessScheme::ScreenDoor,
                                    SparsenessScheme::Thinning, SparsenessScheme::Style}) {
      for (bool saturation : {false, true}) {
        if (saturation && scheme != SparsenessScheme::Opacity) continue;
        test::SceneBuilder b;
        b.setRest(b.addField("f", field), redToBlue);
        b.orthographicAlongZ();
        auto scene = std::make_shared<Scene>(*b.build());
        Object& rest = scene->objects.back();
        rest.appearance.style = style;
        rest.appearance.shading = false;
        rest.appearance.contour.gradientLow = 0.0f;
        rest.appearance.contour.gradientHigh = 0.01f;  // |grad| = √2/30 per voxel: window 1
        rest.appearance.contour.sharpness = 1.0f;      // (1 - |n.v|) = 1 - 1/√2 at 45°
        rest.appearance.contour.colour = glm::vec3(0.2f, 0.9f, 0.4f);
        rest.sparseness.scheme = scheme;
        rest.sparseness.saturation = saturation;
        const reference::FrameContext context = reference::makeFrameContext(*scene, {});
        std::vector<reference::RaySample> samples(std::size_t(n - 4));
        std::vector<reference::SegmentSample> segment;
        for (std::size_t i = 0; i < samples.size(); ++i) {
          samples[i].indexPos = glm::dvec3(5.0, 4.0, 2.0 + double(i));
          samples[i].owner = int(scene->objects.size()) - 1;
          segment.push_back({&samples[i], std::nullopt});
        }
        const int object = samples.front().owner;
        std::uint64_t classified = 0;
        const glm::dvec4 dense =
            reference::compositeStyle(style, context, object, segment, ray, 1.0, classified);
        const glm::dvec4 sparse =
            reference::compositeStyle(style, context, object, segment, ray, level, classified);
        const std::string what = "style " + std::to_string(int(style)) + ", scheme " +
                                 std::to_string(int(scheme)) + ", saturation " +
                                 std::to_string(saturation);
        ASSERT_GT(dense.a, 0.05) << what;
        if (scheme != SparsenessScheme::Opacity) {
          EXPECT_EQ(sparse, dense) << what;
          continue;
        }
        EXPECT_NEAR(sparse.a, level * dense.a, 1e-12) << what;
        if (style == LocalStyle::Mip) {
          // The colour (un-premultiplied): the same, or S of the way from its grey.
          const glm::dvec3 c1 = glm::dvec3(dense) / dense.a, cs = glm::dvec3(sparse) / sparse.a;
          const double grey = 0.2126 * c1.r + 0.7152 * c1.g + 0.0722 * c1.b;
          for (int ch = 0; ch < 3; ++ch)
            EXPECT_NEAR(cs[ch], saturation ? grey + level * (c1[ch] - grey) : c1[ch], 1e-6)
                << what << ", channel " << ch;
        }
      }
    }
  }
}

// A segment is a run of the ray through one object (docs/model.md 7), whatever the sparseness of
// the objects beside it: an invisible object B between two stretches of an x-ray object A splits
// A into two segments under every scheme of B, also where a screen door or thinning draws none of
// B's samples. Before, undrawn samples did not end A's segment, so A rendered as one segment
// (opacity 0.49 instead of 0.74) when B was screen-doored or thinned.
TEST(ReferenceStyles, UndrawnSamplesOfAnotherObjectEndASegment) {
  Grid grid;
  grid.dims = {4, 4, 24};
  Volume field(grid, VoxelType::Float32), labels(grid, VoxelType::UInt8);
  for (int z = 0; z < 24; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 4; ++x) {
        field.setValueAt(field.index(x, y, z), 1.0f);
        labels.setValueAt(labels.index(x, y, z), z >= 8 && z < 16 ? 2.0f : 1.0f);
      }
  std::vector<float> alphas;
  for (SparsenessScheme scheme :
       {SparsenessScheme::Opacity, SparsenessScheme::ScreenDoor, SparsenessScheme::Thinning}) {
    test::SceneBuilder b;
    const int f = b.addField("f", field);
    const int l = b.addLabels("labels", labels);
    const int a = b.addLabelObject("a", 100.0, l, {1}, f, test::constantTf(glm::vec3(1.0f), 0.5f));
    const int inner =
        b.addLabelObject("b", 0.5, l, {2}, f, test::constantTf(glm::vec3(1.0f), 0.0f));
    b.object(a).appearance.style = LocalStyle::Xray;
    b.object(inner).sparseness.scheme = scheme;
    b.orthographicAlongZ();
    auto scene = b.build();
    FrameRequest request;
    request.mode = CompositingMode::AimcImage;
    alphas.push_back(reference::makeRenderer(scene)->render(request).image.at(2, 2).a);
  }
  // One segment of A would give its level times 0.5, about 0.49; two give about 0.74.
  EXPECT_GT(alphas[0], 0.7f);
  EXPECT_NEAR(alphas[1], alphas[0], 1e-6f) << "screen door";
  EXPECT_NEAR(alphas[2], alphas[0], 1e-6f) << "thinning";
}

// g ramps from 0 at gradient_low to 1 at gradient_high (docs/model.md 7); with the two equal it
// is a step that is already 1 at gradient_high itself. Silhouette gradients (across the view)
// so that (1 - |n.v|)^k = 1 and the intensity is the window.
TEST(ReferenceStyles, ContourWindowWithEqualEndsIsOneFromGradientHigh) {
  ContourSettings step;
  step.gradientLow = 2.0f;
  step.gradientHigh = 2.0f;
  const glm::dvec3 view(0, 0, 1);
  EXPECT_EQ(reference::contourIntensity(step, glm::dvec3(2, 0, 0), view), 1.0);
  EXPECT_EQ(reference::contourIntensity(step, glm::dvec3(0, -2, 0), view), 1.0);
  EXPECT_EQ(reference::contourIntensity(step, glm::dvec3(3, 0, 0), view), 1.0);
  EXPECT_EQ(reference::contourIntensity(step, glm::dvec3(1.999, 0, 0), view), 0.0);
  // A ramp's ends: 0 at and below gradient_low (never negative), 1 at and above gradient_high.
  ContourSettings ramp;
  ramp.gradientLow = 0.5f;
  ramp.gradientHigh = 2.5f;
  EXPECT_EQ(reference::contourIntensity(ramp, glm::dvec3(0.2, 0, 0), view), 0.0);
  EXPECT_EQ(reference::contourIntensity(ramp, glm::dvec3(0.5, 0, 0), view), 0.0);
  EXPECT_NEAR(reference::contourIntensity(ramp, glm::dvec3(1.0, 0, 0), view), 0.25, 1e-12);
  EXPECT_EQ(reference::contourIntensity(ramp, glm::dvec3(2.5, 0, 0), view), 1.0);
  EXPECT_EQ(reference::contourIntensity(ramp, glm::dvec3(9.0, 0, 0), view), 1.0);
}

}  // namespace
}  // namespace idvr
