#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "idvr/error.hpp"
#include "idvr/transfer_function.hpp"
#include "scene_test_helpers.hpp"

namespace idvr {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

void expectRgba(const glm::vec4& actual, const glm::vec4& expected) {
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(actual[c], expected[c], 1e-6f) << "component " << c;
}

// Opacity 0 at 0, 0.5 at 10, 0 at 20 and 30, 0.8 at 40.
TransferFunction sawtooth() {
  return TransferFunction({{0.0f, {0, 0, 0, 0}},
                           {10.0f, {1, 0, 0, 0.5f}},
                           {20.0f, {0, 1, 0, 0}},
                           {30.0f, {0, 0, 1, 0}},
                           {40.0f, {0, 0, 1, 0.8f}}});
}

TEST(TransferFunction, EvaluatesLinearlyBetweenPointsAndClampsOutside) {
  const TransferFunction tf = sawtooth();
  expectRgba(tf.evaluate(-5.0f), {0, 0, 0, 0});
  expectRgba(tf.evaluate(5.0f), {0.5f, 0, 0, 0.25f});
  expectRgba(tf.evaluate(10.0f), {1, 0, 0, 0.5f});
  expectRgba(tf.evaluate(15.0f), {0.5f, 0.5f, 0, 0.25f});
  expectRgba(tf.evaluate(37.5f), {0, 0, 1, 0.6f});
  expectRgba(tf.evaluate(1000.0f), {0, 0, 1, 0.8f});
}

TEST(TransferFunction, SinglePointIsConstantAndEmptyIsTransparent) {
  const TransferFunction one({{3.0f, {0.2f, 0.4f, 0.6f, 0.8f}}});
  expectRgba(one.evaluate(-100.0f), {0.2f, 0.4f, 0.6f, 0.8f});
  expectRgba(one.evaluate(100.0f), {0.2f, 0.4f, 0.6f, 0.8f});
  const TransferFunction empty;
  EXPECT_TRUE(empty.empty());
  expectRgba(empty.evaluate(1.0f), {0, 0, 0, 0});
  EXPECT_EQ(empty.maxOpacity(-1e9f, 1e9f), 0.0f);
}

TEST(TransferFunction, VisibleRangeSpansTheZeroPointsAroundVisibleOnes) {
  // Visible after the zero point at 0; the last point is visible, so the range is open above.
  EXPECT_EQ(sawtooth().visibleRange(), std::make_pair(0.0f, kInf));
  const TransferFunction hat({{0.0f, {1, 1, 1, 0}}, {10.0f, {1, 1, 1, 1}}, {20.0f, {1, 1, 1, 0}}});
  EXPECT_EQ(hat.visibleRange(), std::make_pair(0.0f, 20.0f));
  const TransferFunction fromBelow({{5.0f, {1, 1, 1, 0.3f}}, {9.0f, {1, 1, 1, 0}}});
  EXPECT_EQ(fromBelow.visibleRange(), std::make_pair(-kInf, 9.0f));
  const TransferFunction invisible({{0.0f, {1, 1, 1, 0}}, {1.0f, {1, 0, 1, 0}}});
  const auto [lo, hi] = invisible.visibleRange();
  EXPECT_GT(lo, hi);
}

TEST(TransferFunction, MaxOpacityIsExactOverIntervals) {
  const TransferFunction tf = sawtooth();
  EXPECT_NEAR(tf.maxOpacity(12.0f, 18.0f), 0.4f, 1e-6f);  // falling edge: the left end
  EXPECT_NEAR(tf.maxOpacity(5.0f, 35.0f), 0.5f, 1e-6f);   // the knot at 10 inside
  EXPECT_EQ(tf.maxOpacity(21.0f, 29.0f), 0.0f);           // between two zero knots
  EXPECT_NEAR(tf.maxOpacity(25.0f, 100.0f), 0.8f, 1e-6f);
  EXPECT_NEAR(tf.maxOpacity(32.0f, 34.0f), 0.32f, 1e-6f);  // rising edge: the right end
  EXPECT_EQ(tf.maxOpacity(-10.0f, -5.0f), 0.0f);
  EXPECT_NEAR(tf.maxOpacity(7.0f, 7.0f), 0.35f, 1e-6f);
}

TEST(TransferFunction, ConstructorRejectsInvalidPoints) {
  using P = std::vector<ControlPoint>;
  EXPECT_THROW(TransferFunction(P{}), std::invalid_argument);
  EXPECT_THROW(TransferFunction(P{{1.0f, {0, 0, 0, 0}}, {1.0f, {0, 0, 0, 1}}}),
               std::invalid_argument);
  EXPECT_THROW(TransferFunction(P{{2.0f, {0, 0, 0, 0}}, {1.0f, {0, 0, 0, 1}}}),
               std::invalid_argument);
  EXPECT_THROW(TransferFunction(P{{0.0f, {1.5f, 0, 0, 0}}}), std::invalid_argument);
  EXPECT_THROW(TransferFunction(P{{0.0f, {0, 0, 0, -0.1f}}}), std::invalid_argument);
  EXPECT_THROW(TransferFunction(P{{std::nanf(""), {0, 0, 0, 0}}}), std::invalid_argument);
  EXPECT_THROW(TransferFunction(P{{0.0f, {0, std::nanf(""), 0, 0}}}), std::invalid_argument);
}

const std::filesystem::path kPresets =
    std::filesystem::path(IDVR_SOURCE_DIR) / "tests/data/scenes/paraview_presets.json";

TEST(ParaViewPreset, ReadsColourPointsWithDefaultOpacity) {
  const TransferFunction tf = readParaViewPreset(kPresets, "Two Tone", 0.7f);
  ASSERT_EQ(tf.points().size(), 2u);
  expectRgba(tf.evaluate(0.5f), {0.5f, 0, 0.5f, 0.7f});
  expectRgba(tf.evaluate(-1.0f), {0, 0, 1, 0.7f});
}

TEST(ParaViewPreset, EmptyNamePicksTheFirstPreset) {
  const TransferFunction tf = readParaViewPreset(kPresets, "");
  expectRgba(tf.evaluate(1.0f), {1, 0, 0, 1});
}

TEST(ParaViewPreset, OpacityPointsUseXAndOpacityOnTheUnionOfKnots) {
  // Colour knots at 0 and 2, opacity knots at 0, 1, 2 (midpoint/sharpness ignored).
  const TransferFunction tf = readParaViewPreset(kPresets, "With Opacity");
  ASSERT_EQ(tf.points().size(), 3u);
  expectRgba(tf.evaluate(1.0f), {0.5f, 0.5f, 0.5f, 1.0f});
  expectRgba(tf.evaluate(0.5f), {0.25f, 0.25f, 0.25f, 0.5f});
  expectRgba(tf.evaluate(1.5f), {0.75f, 0.75f, 0.75f, 0.75f});
}

TEST(ParaViewPreset, UnknownNameSuggestsTheNearest) {
  try {
    readParaViewPreset(kPresets, "Two Tones");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.file(), kPresets.string());
    EXPECT_NE(what.find("did you mean 'Two Tone'?"), std::string::npos) << what;
  }
}

TEST(ParaViewPreset, ErrorsNameTheFileAndJsonPath) {
  using scenetest::writeText;
  const auto folder = std::filesystem::path(IDVR_TEST_OUTPUT_DIR) / "scene" / "preset_errors";
  std::filesystem::create_directories(folder);
  const auto file = folder / "bad.json";

  writeText(file, R"([{"Name": "A", "RGBPoints": [0, 0, 0, 0, 1, 1, 1]}])");
  try {
    readParaViewPreset(file, "A");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_EQ(e.field(), "/0/RGBPoints");
    EXPECT_NE(std::string(e.what()).find("multiple of 4"), std::string::npos) << e.what();
  }

  writeText(file, R"([{"Name": "A", "RGBPoints": [0, 0, 0, 0, 1, 1, 1.5, 1]}])");
  try {
    readParaViewPreset(file, "A");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "/0/RGBPoints/6");
  }

  writeText(file, R"([{"Name": "A", "RGBPoints": [1, 0, 0, 0, 0, 1, 1, 1]}])");
  try {
    readParaViewPreset(file, "A");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "/0/RGBPoints/4");
    EXPECT_NE(std::string(e.what()).find("strictly increasing"), std::string::npos) << e.what();
  }

  writeText(file, "[{\"Name\": \"A\",\n  \"RGBPoints\": [0, 0 0]}]");
  try {
    readParaViewPreset(file, "A");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file.string());
    EXPECT_NE(std::string(e.what()).find("line 2, column"), std::string::npos) << e.what();
  }

  EXPECT_THROW(readParaViewPreset(folder / "missing.json", ""), InputError);
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace idvr
