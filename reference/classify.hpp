// Classification and shading of one sample (docs/model.md 5, "Classification, opacity
// correction, shading"): transfer function, the opacity/saturation level of sparseness, opacity
// correction for the step, Blinn–Phong with every light, premultiplied result.
#pragma once

#include <optional>

#include "frame_context.hpp"

namespace idvr::reference {

struct Classified {
  float value = 0.0f;             // interpolated field value
  glm::dvec4 rgba{0.0};           // transfer function output, after the opacity/saturation level
  double alpha = 0.0;             // opacity for this step (corrected for Δt)
  glm::dvec4 premultiplied{0.0};  // shaded colour · alpha, alpha
};

// `level` is the sample's level of sparseness S in [0, 1]; with the opacity scheme it scales the
// transfer function's opacity (and, with saturation on, its colour saturation). `normal`
// overrides the gradient direction (countersink entry points); it need not be unit length.
Classified classifySample(const FrameContext& context, int object, const RaySample& sample,
                          const Ray& ray, double level,
                          const std::optional<glm::dvec3>& normal = std::nullopt);

// The opacity and saturation modulation of the opacity scheme.
glm::dvec4 modulateOpacityAndSaturation(const glm::dvec4& rgba, double level, bool saturation);

// 1 - (1 - alpha0)^(Δt/Δu).
double correctOpacity(double alpha0, double sampleDistance, double opacityUnitDistance);

// Blinn–Phong, two-sided, summed over the scene's lights; colour clamped to [0, 1].
glm::dvec3 shade(const FrameContext& context, const glm::dvec3& colour, const glm::dvec3& normal,
                 const glm::dvec3& viewDirection);

}  // namespace idvr::reference
