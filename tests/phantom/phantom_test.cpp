// Phantom geometry against its stated answers: sphere voxel counts, nesting, exact slab values,
// and the swirl core where coreCentre says it is.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <glm/gtc/constants.hpp>

#include "idvr/error.hpp"
#include "idvr/phantom.hpp"

using idvr::Volume;
using idvr::VoxelType;

namespace {

double ballVolume(double r) { return r > 0 ? 4.0 / 3.0 * glm::pi<double>() * r * r * r : 0.0; }

// Unit cubes around the lattice points inside a ball of radius r lie within the ball of radius
// r + sqrt(3)/2 and cover the ball of radius r - sqrt(3)/2; so the count of voxel centres inside
// lies between those two volumes (about the volume +- surface area * 0.87).
void expectBallCount(std::size_t count, double r, const char* what) {
  const double halfDiagonal = std::sqrt(3.0) / 2.0;
  EXPECT_GE(double(count), ballVolume(r - halfDiagonal)) << what << " radius " << r;
  EXPECT_LE(double(count), ballVolume(r + halfDiagonal)) << what << " radius " << r;
}

void expectUnitPlacement(const Volume& volume, int nx, int ny, int nz) {
  EXPECT_EQ(volume.dims(), (std::array<int, 3>{nx, ny, nz}));
  EXPECT_EQ(volume.grid().spacing, glm::dvec3(1.0));
  EXPECT_EQ(volume.grid().indexToWorld, glm::dmat4(1.0));
}

template <typename F>
void forEachVoxel(const Volume& v, F&& f) {
  for (int k = 0; k < v.dims()[2]; ++k)
    for (int j = 0; j < v.dims()[1]; ++j)
      for (int i = 0; i < v.dims()[0]; ++i) f(i, j, k);
}

void checkSpheres(int n) {
  SCOPED_TRACE("n = " + std::to_string(n));
  const idvr::SpheresPhantom p = idvr::makeSpheresPhantom(n);
  EXPECT_EQ(p.field.type(), VoxelType::Float32);
  EXPECT_EQ(p.labels.type(), VoxelType::UInt8);
  expectUnitPlacement(p.field, n, n, n);
  expectUnitPlacement(p.labels, n, n, n);
  const double c = (n - 1) / 2.0;
  EXPECT_EQ(p.centre, glm::dvec3(c));
  EXPECT_DOUBLE_EQ(p.shellRadius, 0.45 * n);
  EXPECT_DOUBLE_EQ(p.organRadius, 0.25 * n);
  EXPECT_DOUBLE_EQ(p.tumourRadius, 0.08 * n);
  EXPECT_NEAR(glm::length(p.tumourCentre - p.centre - glm::dvec3(0.06, 0.04, 0.02) * double(n)),
              0.0, 1e-12);

  std::size_t count[4] = {0, 0, 0, 0};
  glm::dvec3 insideSum(0.0), tumourSum(0.0);
  const float valueOf[4] = {0.0f, 0.3f, 0.6f, 1.0f};
  bool valuesMatch = true, tumourInsideOrgan = true, tumourInsideItsBall = true;
  std::size_t wrongLabels = 0;
  // The stated rule per voxel centre: the innermost ball containing it. Centres within 1e-9 of
  // a sphere are skipped, where the float rounding of the radius decides.
  auto expectedLabel = [&](const glm::dvec3& x) {
    const double toTumour = glm::length(x - p.tumourCentre), toCentre = glm::length(x - p.centre);
    for (double d : {toTumour - p.tumourRadius, toCentre - p.organRadius, toCentre - p.shellRadius})
      if (std::abs(d) < 1e-9) return -1;
    if (toTumour <= p.tumourRadius) return 3;
    if (toCentre <= p.organRadius) return 2;
    return toCentre <= p.shellRadius ? 1 : 0;
  };
  forEachVoxel(p.labels, [&](int i, int j, int k) {
    const int label = int(p.labels.value(i, j, k));
    ASSERT_LE(label, 3);
    ++count[label];
    const glm::dvec3 x(i, j, k);
    if (label >= 1) insideSum += x;
    if (label == 3) {
      tumourSum += x;
      tumourInsideOrgan &= glm::length(x - p.centre) < p.organRadius;
      tumourInsideItsBall &= glm::length(x - p.tumourCentre) <= p.tumourRadius + 1e-9;
    }
    valuesMatch &= p.field.value(i, j, k) == valueOf[label];
    const int expected = expectedLabel(x);
    if (expected >= 0 && expected != label) ++wrongLabels;
  });
  EXPECT_EQ(wrongLabels, 0u);
  EXPECT_TRUE(valuesMatch) << "field value is not that of the voxel's label";
  EXPECT_TRUE(tumourInsideOrgan);
  EXPECT_TRUE(tumourInsideItsBall);
  // Each label is the innermost ball it is in, so balls are unions of labels.
  expectBallCount(count[1] + count[2] + count[3], p.shellRadius, "shell ball");
  expectBallCount(count[2] + count[3], p.organRadius, "organ ball");
  expectBallCount(count[3], p.tumourRadius, "tumour ball");
  ASSERT_GT(count[3], 0u);
  // The outer ball is symmetric about the centre, so its centroid is exactly the centre; a
  // centre of n/2 instead of (n-1)/2 moves it by half a voxel.
  const glm::dvec3 centroid = insideSum / double(count[1] + count[2] + count[3]);
  EXPECT_NEAR(glm::length(centroid - p.centre), 0.0, 1e-9);
  EXPECT_NEAR(glm::length(tumourSum / double(count[3]) - p.tumourCentre), 0.0, 0.5);
  // The voxel nearest the tumour centre is tumour; the grid corner is outside everything.
  const glm::ivec3 nearest(glm::round(p.tumourCentre));
  EXPECT_EQ(p.labels.value(nearest.x, nearest.y, nearest.z), 3.0f);
  EXPECT_EQ(p.labels.value(0, 0, 0), 0.0f);
  EXPECT_EQ(p.field.value(n - 1, n - 1, n - 1), 0.0f);
}

}  // namespace

TEST(SpheresPhantom, GeometryMatchesTheStatedRadii) {
  checkSpheres(64);
  checkSpheres(33);  // odd: the centre falls on a voxel
}

TEST(SpheresPhantom, RejectsDegenerateSizes) {
  EXPECT_THROW(idvr::makeSpheresPhantom(1), idvr::InputError);
  EXPECT_THROW(idvr::makeSpheresPhantom(-5), idvr::InputError);
}

TEST(SlabPhantom, ValuesAreExactlyOneInsideTheSlab) {
  const Volume slab = idvr::makeSlabPhantom(5, 4, 10, 3, 6);
  EXPECT_EQ(slab.type(), VoxelType::Float32);
  expectUnitPlacement(slab, 5, 4, 10);
  std::size_t ones = 0;
  forEachVoxel(slab, [&](int i, int j, int k) {
    const float expected = (k >= 3 && k <= 6) ? 1.0f : 0.0f;
    EXPECT_EQ(slab.value(i, j, k), expected) << i << "," << j << "," << k;
    ones += slab.value(i, j, k) == 1.0f;
  });
  EXPECT_EQ(ones, 5u * 4u * 4u);
  // A one-voxel slab and the full depth are both valid.
  EXPECT_EQ(idvr::makeSlabPhantom(2, 2, 3, 1, 1).value(1, 1, 1), 1.0f);
  EXPECT_EQ(idvr::makeSlabPhantom(2, 2, 3, 0, 2).valueRange(), std::make_pair(1.0f, 1.0f));
}

TEST(SlabPhantom, RejectsSlabsOutsideTheGrid) {
  EXPECT_THROW(idvr::makeSlabPhantom(4, 4, 4, -1, 2), idvr::InputError);
  EXPECT_THROW(idvr::makeSlabPhantom(4, 4, 4, 1, 4), idvr::InputError);
  EXPECT_THROW(idvr::makeSlabPhantom(4, 4, 4, 3, 2), idvr::InputError);
  EXPECT_THROW(idvr::makeSlabPhantom(0, 4, 4, 0, 1), idvr::InputError);
}

TEST(SwirlPhantom, CoreFollowsTheStatedCircleAndIsThePressureMinimum) {
  const int n = 48, steps = 5;
  const idvr::SwirlPhantom swirl = idvr::makeSwirlPhantom(n, steps);
  ASSERT_EQ(swirl.pressure.size(), std::size_t(steps));
  ASSERT_EQ(swirl.moisture.size(), std::size_t(steps));
  ASSERT_EQ(swirl.coreCentre.size(), std::size_t(steps));
  const double c = (n - 1) / 2.0;
  for (int s = 0; s < steps; ++s) {
    SCOPED_TRACE("step " + std::to_string(s));
    const double angle = 2.0 * glm::pi<double>() * s / steps;
    const glm::dvec2 expectedCore(c + 0.2 * n * std::cos(angle), c + 0.2 * n * std::sin(angle));
    EXPECT_NEAR(glm::length(swirl.coreCentre[s] - expectedCore), 0.0, 1e-9);
    const Volume& pressure = swirl.pressure[s];
    EXPECT_EQ(pressure.type(), VoxelType::Float32);
    expectUnitPlacement(pressure, n, n, n);
    expectUnitPlacement(swirl.moisture[s], n, n, n);
    for (int k : {0, n / 3, n / 2, n - 1}) {
      float lowest = std::numeric_limits<float>::infinity();
      glm::dvec2 where(-1.0);
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
          if (pressure.value(i, j, k) < lowest) {
            lowest = pressure.value(i, j, k);
            where = glm::dvec2(i, j);
          }
      EXPECT_LE(glm::length(where - swirl.coreCentre[s]), 1.0) << "slice " << k;
    }
  }
}

TEST(SwirlPhantom, MoistureIsHighNearTheCoreAndFieldsAreSmooth) {
  const int n = 48;
  const idvr::SwirlPhantom swirl = idvr::makeSwirlPhantom(n, 3);
  for (int s = 0; s < 3; ++s) {
    SCOPED_TRACE("step " + std::to_string(s));
    const Volume& moisture = swirl.moisture[s];
    const Volume& pressure = swirl.pressure[s];
    double nearSum = 0, farSum = 0;
    std::size_t nearCount = 0, farCount = 0;
    float steepestPressure = 0, steepestMoisture = 0;
    forEachVoxel(moisture, [&](int i, int j, int k) {
      const double r = glm::length(glm::dvec2(i, j) - swirl.coreCentre[s]);
      if (r < 0.2 * n) nearSum += moisture.value(i, j, k), ++nearCount;
      if (r > 0.35 * n) farSum += moisture.value(i, j, k), ++farCount;
      if (i + 1 < n) {
        steepestPressure = std::max(
            steepestPressure, std::abs(pressure.value(i + 1, j, k) - pressure.value(i, j, k)));
        steepestMoisture = std::max(
            steepestMoisture, std::abs(moisture.value(i + 1, j, k) - moisture.value(i, j, k)));
      }
    });
    EXPECT_GT(nearSum / nearCount, 10.0 * (farSum / farCount));
    const auto [lo, hi] = moisture.valueRange();
    EXPECT_GE(lo, 0.0f);
    EXPECT_LE(hi, 1.0f);
    // Smooth fields change by a fraction of their range between neighbours at this size: the
    // steepest slope of the core term is depth / (sigma sqrt(e)) = 0.16 per voxel (sigma = 0.08 n
    // = 3.8 voxels) and of the spiral arms about 0.16; the moisture band's Gaussian (width
    // 0.045 n = 2.2 voxels) has slope at most 0.28. A jump or a too-narrow feature exceeds 0.35.
    EXPECT_LT(steepestPressure, 0.35f);
    EXPECT_LT(steepestMoisture, 0.35f);
  }
  EXPECT_THROW(idvr::makeSwirlPhantom(48, 0), idvr::InputError);
  EXPECT_THROW(idvr::makeSwirlPhantom(1, 3), idvr::InputError);
}

TEST(NamedPhantom, ReturnsTheNamedVolumesOfEachKind) {
  auto spheres = idvr::makeNamedPhantom("spheres", 16);
  ASSERT_EQ(spheres.size(), 2u);
  EXPECT_EQ(spheres[0].first, "field");
  EXPECT_EQ(spheres[1].first, "labels");
  EXPECT_EQ(spheres[1].second.type(), VoxelType::UInt8);
  EXPECT_EQ(spheres[0].second.dims(), (std::array<int, 3>{16, 16, 16}));

  auto slab = idvr::makeNamedPhantom("slab", 8);
  ASSERT_EQ(slab.size(), 1u);
  EXPECT_EQ(slab[0].first, "field");
  EXPECT_EQ(slab[0].second.value(3, 3, 1), 0.0f);
  EXPECT_EQ(slab[0].second.value(3, 3, 2), 1.0f);
  EXPECT_EQ(slab[0].second.value(3, 3, 5), 1.0f);
  EXPECT_EQ(slab[0].second.value(3, 3, 6), 0.0f);

  auto swirl = idvr::makeNamedPhantom("swirl", 12);
  ASSERT_EQ(swirl.size(), 2u);
  EXPECT_EQ(swirl[0].first, "pressure");
  EXPECT_EQ(swirl[1].first, "moisture");
}

TEST(NamedPhantom, RejectsUnknownKindsAndSizes) {
  try {
    idvr::makeNamedPhantom("cube", 16);
    FAIL() << "accepted kind 'cube'";
  } catch (const idvr::InputError& error) {
    EXPECT_EQ(error.field(), "kind");
    EXPECT_NE(std::string(error.what()).find("cube"), std::string::npos);
  }
  for (int n : {1, 0, -3, 1025}) {
    try {
      idvr::makeNamedPhantom("spheres", n);
      FAIL() << "accepted size " << n;
    } catch (const idvr::InputError& error) {
      EXPECT_EQ(error.field(), "size");
    }
  }
}

// The tumour sits where phantom.hpp says, (0.06 n, 0.04 n, 0.02 n) from the centre; the
// existing test only compares the labels with the phantom's own tumourCentre.
TEST(SpheresPhantom, TumourIsAtTheDocumentedOffset) {
  const int n = 64;
  const idvr::SpheresPhantom p = idvr::makeSpheresPhantom(n);
  const glm::dvec3 expected = glm::dvec3((n - 1) / 2.0) + glm::dvec3(0.06 * n, 0.04 * n, 0.02 * n);
  EXPECT_NEAR(glm::length(p.tumourCentre - expected), 0.0, 1e-9);
  glm::dvec3 sum(0.0);
  double count = 0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        if (p.labels.value(i, j, k) == 3.0f) sum += glm::dvec3(i, j, k), ++count;
  ASSERT_GT(count, 0);
  EXPECT_NEAR(glm::length(sum / count - expected), 0.0, 0.5);
}

// The moisture spiral turns with height: slices at heights 1/4 and 3/4 (the same height
// fade) differ, by the spiral's half turn.
TEST(SwirlPhantom, MoistureSpiralTurnsWithHeight) {
  const int n = 49;  // height k / 48: slices 12 and 36 are at 1/4 and 3/4
  const idvr::SwirlPhantom swirl = idvr::makeSwirlPhantom(n, 1);
  const idvr::Volume& m = swirl.moisture[0];
  float largest = 0.0f;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      largest = std::max(largest, std::abs(m.value(i, j, 12) - m.value(i, j, 36)));
  EXPECT_GT(largest, 0.1f);
}
