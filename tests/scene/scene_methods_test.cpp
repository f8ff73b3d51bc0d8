#include <gtest/gtest.h>

#include <cmath>

#include "idvr/scene.hpp"

namespace idvr {
namespace {

void expectPoint(const glm::dmat4& m, const glm::dvec3& p, const glm::dvec3& expected) {
  const glm::dvec3 actual(m * glm::dvec4(p, 1.0));
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(actual[c], expected[c], 1e-12) << "component " << c;
}

TEST(ProxyTransform, NoKeyframesIsIdentity) {
  const ProxyRegion proxy;
  EXPECT_EQ(proxy.transformAt(3.0), glm::dmat4(1.0));
}

TEST(ProxyTransform, ScalesThenRotatesThenTranslates) {
  ProxyRegion proxy;
  proxy.keyframes.push_back({5.0, {1, 2, 3}, {0, 0, 90}, {2, 1, 1}});
  // (1,0,0) -> scale (2,0,0) -> about z (0,2,0) -> translate (1,4,3).
  expectPoint(proxy.transformAt(5.0), {1, 0, 0}, {1, 4, 3});
  // A single key holds at every time.
  expectPoint(proxy.transformAt(-100.0), {1, 0, 0}, {1, 4, 3});
  expectPoint(proxy.transformAt(100.0), {1, 0, 0}, {1, 4, 3});
}

TEST(ProxyTransform, RotatesAboutXThenYThenZ) {
  ProxyRegion proxy;
  proxy.keyframes.push_back({0.0, {0, 0, 0}, {90, 90, 0}, {1, 1, 1}});
  // Rx(90): (0,1,0) -> (0,0,1); Ry(90): (0,0,1) -> (1,0,0). The other order would give (0,0,1).
  expectPoint(proxy.transformAt(0.0), {0, 1, 0}, {1, 0, 0});
  ProxyRegion zx;
  zx.keyframes.push_back({0.0, {0, 0, 0}, {90, 0, 90}, {1, 1, 1}});
  // Rx(90): (0,1,0) -> (0,0,1), which Rz leaves alone; z first would give (-1,0,0) -> (-1,0,0).
  expectPoint(zx.transformAt(0.0), {0, 1, 0}, {0, 0, 1});
  expectPoint(zx.transformAt(0.0), {1, 0, 0}, {0, 1, 0});
}

TEST(ProxyTransform, InterpolatesLinearlyAndClampsOutsideTheKeys) {
  ProxyRegion proxy;
  proxy.keyframes.push_back({0.0, {0, 0, 0}, {0, 0, 0}, {1, 1, 1}});
  proxy.keyframes.push_back({10.0, {10, 0, 0}, {0, 0, 90}, {3, 3, 3}});
  proxy.keyframes.push_back({20.0, {10, 10, 0}, {0, 0, 90}, {3, 3, 3}});
  const double h = std::sqrt(0.5);
  // t = 5: translate (5,0,0), rotate 45 about z, scale 2.
  expectPoint(proxy.transformAt(5.0), {1, 0, 0}, {5 + 2 * h, 2 * h, 0});
  expectPoint(proxy.transformAt(15.0), {0, 0, 0}, {10, 5, 0});
  expectPoint(proxy.transformAt(-3.0), {1, 2, 3}, {1, 2, 3});
  expectPoint(proxy.transformAt(0.0), {1, 2, 3}, {1, 2, 3});
  expectPoint(proxy.transformAt(25.0), {1, 0, 0}, {10, 13, 0});
}

Scene sceneWithSpacing(const glm::dvec3& spacing) {
  Scene scene;
  Grid grid;
  grid.dims = {4, 4, 4};
  grid.spacing = spacing;
  VolumeSeries series;
  series.name = "v";
  series.steps.push_back(std::make_shared<Volume>(grid, VoxelType::UInt8));
  scene.volumes.push_back(series);
  scene.times = {0.0};
  return scene;
}

TEST(SceneMethods, StepAtPicksTheLastStepNotAfterTheTime) {
  Scene scene = sceneWithSpacing({1, 1, 1});
  scene.times = {0.0, 1.5, 3.0};
  EXPECT_EQ(scene.stepCount(), 3);
  EXPECT_EQ(scene.stepAt(-1.0), 0);
  EXPECT_EQ(scene.stepAt(0.0), 0);
  EXPECT_EQ(scene.stepAt(1.49), 0);
  EXPECT_EQ(scene.stepAt(1.5), 1);
  EXPECT_EQ(scene.stepAt(2.9), 1);
  EXPECT_EQ(scene.stepAt(3.0), 2);
  EXPECT_EQ(scene.stepAt(100.0), 2);
}

TEST(SceneMethods, EffectiveDistancesDefaultToTheSmallestSpacing) {
  Scene scene = sceneWithSpacing({0.5, 2.0, 1.0});
  EXPECT_DOUBLE_EQ(scene.effectiveSampleDistance(), 0.25);
  EXPECT_DOUBLE_EQ(scene.effectiveOpacityUnitDistance(), 0.5);
  scene.render.sampleDistance = 0.3;
  scene.render.opacityUnitDistance = 2.0;
  EXPECT_DOUBLE_EQ(scene.effectiveSampleDistance(), 0.3);
  EXPECT_DOUBLE_EQ(scene.effectiveOpacityUnitDistance(), 2.0);
}

TEST(SceneMethods, FindObjectByName) {
  Scene scene;
  scene.objects.resize(3);
  scene.objects[0].name = "a";
  scene.objects[1].name = "b";
  scene.objects[2].name = "rest";
  EXPECT_EQ(scene.findObject("b"), 1);
  EXPECT_EQ(scene.findObject("rest"), 2);
  EXPECT_EQ(scene.findObject("c"), -1);
}

TEST(CompositingMode, NamesRoundTrip) {
  for (CompositingMode mode :
       {CompositingMode::Dvr, CompositingMode::MimpCylindrical, CompositingMode::MimpConical,
        CompositingMode::AimcImage, CompositingMode::AimcObject, CompositingMode::Vpimc}) {
    const auto parsed = parseCompositingMode(compositingModeName(mode));
    ASSERT_TRUE(parsed.has_value()) << compositingModeName(mode);
    EXPECT_EQ(*parsed, mode);
  }
  EXPECT_STREQ(compositingModeName(CompositingMode::MimpConical), "mimp-conical");
  EXPECT_FALSE(parseCompositingMode("mimp").has_value());
}

}  // namespace
}  // namespace idvr
