#include "idvr/transfer_function.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "idvr/error.hpp"
#include "json_reader.hpp"

namespace idvr {

TransferFunction::TransferFunction(std::vector<ControlPoint> points) : points_(std::move(points)) {
  if (points_.empty()) throw std::invalid_argument("transfer function needs at least one point");
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const ControlPoint& p = points_[i];
    const std::string where = "transfer function point " + std::to_string(i);
    if (!std::isfinite(p.value)) throw std::invalid_argument(where + ": value is not finite");
    for (int c = 0; c < 4; ++c) {
      if (!(p.rgba[c] >= 0.0f && p.rgba[c] <= 1.0f))
        throw std::invalid_argument(where + ": " + (c < 3 ? "colour" : "opacity") +
                                    " component outside [0, 1]");
    }
    if (i > 0 && !(p.value > points_[i - 1].value))
      throw std::invalid_argument(where + ": values must be strictly increasing");
  }
}

glm::vec4 TransferFunction::evaluate(float value) const {
  if (points_.empty()) return glm::vec4(0.0f);
  // NaN compares false and lands on the first point, like a value below the range.
  if (!(value > points_.front().value)) return points_.front().rgba;
  if (value >= points_.back().value) return points_.back().rgba;
  const auto upper = std::upper_bound(points_.begin(), points_.end(), value,
                                      [](float v, const ControlPoint& p) { return v < p.value; });
  const ControlPoint& b = *upper;
  const ControlPoint& a = *(upper - 1);
  const float t = (value - a.value) / (b.value - a.value);
  return a.rgba + t * (b.rgba - a.rgba);
}

std::pair<float, float> TransferFunction::visibleRange() const {
  constexpr float inf = std::numeric_limits<float>::infinity();
  std::size_t first = points_.size(), last = 0;
  for (std::size_t i = 0; i < points_.size(); ++i) {
    if (points_[i].rgba.a > 0.0f) {
      first = std::min(first, i);
      last = i;
    }
  }
  if (first == points_.size()) return {inf, -inf};
  // Opacity ramps up from the zero point before the first visible one (and down to the zero point
  // after the last); ends held constant beyond the outer points stay visible to infinity.
  const float lo = first == 0 ? -inf : points_[first - 1].value;
  const float hi = last + 1 == points_.size() ? inf : points_[last + 1].value;
  return {lo, hi};
}

float TransferFunction::maxOpacity(float lo, float hi) const {
  if (points_.empty()) return 0.0f;
  if (lo > hi) std::swap(lo, hi);
  // A piecewise-linear function attains its maximum over an interval at an end or a knot.
  float best = std::max(evaluate(lo).a, evaluate(hi).a);
  for (const ControlPoint& p : points_)
    if (p.value >= lo && p.value <= hi) best = std::max(best, p.rgba.a);
  return best;
}

namespace {

using json_input::Node;

struct Knot {
  float x;
  float y[3];
};

// Piecewise-linear interpolation of knots sorted by x, clamped at the ends.
float interpolate(const std::vector<Knot>& knots, int channel, float x) {
  if (x <= knots.front().x) return knots.front().y[channel];
  if (x >= knots.back().x) return knots.back().y[channel];
  const auto upper = std::upper_bound(knots.begin(), knots.end(), x,
                                      [](float v, const Knot& k) { return v < k.x; });
  const Knot& b = *upper;
  const Knot& a = *(upper - 1);
  const float t = (x - a.x) / (b.x - a.x);
  return a.y[channel] + t * (b.y[channel] - a.y[channel]);
}

// Reads a flat array of `stride`-tuples; the first member is x (strictly increasing), the next
// `channels` are values in [0, 1].
std::vector<Knot> readTuples(const Node& array, std::size_t stride, int channels) {
  const std::vector<Node> e = array.elements(stride);
  if (e.size() % stride != 0)
    array.fail("expected a multiple of " + std::to_string(stride) + " numbers, got " +
               std::to_string(e.size()));
  std::vector<Knot> knots;
  for (std::size_t i = 0; i < e.size(); i += stride) {
    Knot k{e[i].numberAsFloat(), {0, 0, 0}};
    if (!knots.empty() && !(k.x > knots.back().x))
      e[i].fail("x values must be strictly increasing (" + json_input::formatNumber(k.x) +
                " after " + json_input::formatNumber(knots.back().x) + ")");
    for (int c = 0; c < channels; ++c) {
      const double v = e[i + 1 + c].number();
      if (v < 0.0 || v > 1.0)
        e[i + 1 + c].fail("expected a value in [0, 1], got " + json_input::formatNumber(v));
      k.y[c] = float(v);
    }
    // The rest of a tuple (ParaView's midpoint and sharpness) must still be numbers.
    for (std::size_t extra = 1 + channels; extra < stride; ++extra) e[i + extra].number();
    knots.push_back(k);
  }
  return knots;
}

}  // namespace

TransferFunction readParaViewPreset(const std::filesystem::path& path, const std::string& name,
                                    float defaultOpacity) {
  const std::string file = path.string();
  const json_input::Json json = json_input::parseFile(path);
  const Node root(json, file);

  // ParaView writes an array of presets; a single preset object is accepted as well.
  std::vector<Node> presets;
  if (root.isArray())
    presets = root.elements(1);
  else if (root.isObject())
    presets.push_back(root);
  else
    root.fail("expected an array of ParaView presets, got " + json_input::describeType(json));

  std::vector<std::string> names;
  std::optional<Node> chosen;
  for (const Node& preset : presets) {
    if (!preset.isObject())
      preset.fail("expected a preset object, got " + json_input::describeType(preset.json()));
    const auto nameNode = preset.find("Name");
    const std::string presetName = nameNode ? nameNode->string() : "";
    if (!presetName.empty()) names.push_back(presetName);
    if (!chosen && (name.empty() || presetName == name)) chosen = preset;
  }
  if (!chosen)
    throw InputError(
        file, "/",
        "no preset named '" + name + "'" + json_input::nearestHint(name, names, "preset names"));

  const std::vector<Knot> colours = readTuples((*chosen)["RGBPoints"], 4, 3);
  std::vector<Knot> opacities;
  if (const auto points = chosen->find("Points")) opacities = readTuples(*points, 4, 1);
  if (!(defaultOpacity >= 0.0f && defaultOpacity <= 1.0f))
    throw InputError(file, "", "default opacity must be in [0, 1]");

  // The product of two piecewise-linear functions on the union of their knots is exact.
  std::vector<float> xs;
  for (const Knot& k : colours) xs.push_back(k.x);
  for (const Knot& k : opacities) xs.push_back(k.x);
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  std::vector<ControlPoint> points;
  for (float x : xs) {
    ControlPoint p;
    p.value = x;
    for (int c = 0; c < 3; ++c) p.rgba[c] = interpolate(colours, c, x);
    p.rgba.a = opacities.empty() ? defaultOpacity : interpolate(opacities, 0, x);
    points.push_back(p);
  }
  return TransferFunction(std::move(points));
}

}  // namespace idvr
