// A 1D transfer function: piecewise-linear RGBA over the field value. Opacity is the opacity per
// `opacity unit distance` of travel (see docs/model.md, opacity correction).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace idvr {

struct ControlPoint {
  float value = 0.0f;
  glm::vec4 rgba{0.0f};  // colour in [0,1], opacity in [0,1]
};

class TransferFunction {
 public:
  TransferFunction() = default;
  // Points must be sorted by value, strictly increasing; throws std::invalid_argument otherwise.
  explicit TransferFunction(std::vector<ControlPoint> points);

  // Below the first point: the first point's RGBA; above the last: the last's; linear between.
  glm::vec4 evaluate(float value) const;
  const std::vector<ControlPoint>& points() const { return points_; }
  bool empty() const { return points_.empty(); }
  // Smallest value at which the opacity is non-zero, and the largest (empty range: lo > hi).
  // Empty-space skipping classifies macrocells with these.
  std::pair<float, float> visibleRange() const;
  // Largest opacity over [lo, hi] (exact for piecewise-linear functions; lo > hi is swapped).
  float maxOpacity(float lo, float hi) const;

 private:
  std::vector<ControlPoint> points_;
};

// Reads a ParaView colour-map preset file (a JSON array of presets, each with "Name",
// "RGBPoints": [x, r, g, b, ...] and optionally "Points": [x, o, mid, sharp, ...] for opacity).
// `name` picks a preset (empty: the first). Without opacity points, opacity is `defaultOpacity`.
// Throws InputError naming the file and the JSON path.
TransferFunction readParaViewPreset(const std::filesystem::path& path, const std::string& name,
                                    float defaultOpacity = 1.0f);

}  // namespace idvr
