#include "local_styles.hpp"

#include <algorithm>
#include <cmath>

namespace idvr::reference {

glm::dvec4 compositeDvr(const FrameContext& c, int object, const std::vector<SegmentSample>& seg,
                        const Ray& ray, double level, std::uint64_t& classified) {
  glm::dvec4 acc(0.0);
  for (const SegmentSample& s : seg) {
    const Classified cl = classifySample(c, object, *s.sample, ray, level, s.normal);
    ++classified;
    compositeOver(acc, cl.premultiplied);
  }
  return acc;
}

namespace {
glm::dvec4 levelledTf(const FrameContext& c, int object, float value, double level) {
  const Object& obj = c.object(object);
  glm::dvec4 rgba(obj.appearance.transferFunction.evaluate(value));
  if (obj.sparseness.scheme == SparsenessScheme::Opacity)
    return modulateOpacityAndSaturation(rgba, level, obj.sparseness.saturation);
  return rgba;
}
}  // namespace

glm::dvec4 compositeMip(const FrameContext& c, int object, const std::vector<SegmentSample>& seg,
                        double level, std::uint64_t& classified) {
  const Appearance& look = c.object(object).appearance;
  if (seg.empty() || look.field < 0 || look.transferFunction.empty()) return glm::dvec4(0.0);
  const Volume& field = c.volume(look.field);
  float maxValue = -INFINITY;
  for (const SegmentSample& s : seg) {
    maxValue = std::max(maxValue, trilinear(field, s.sample->indexPos));
    ++classified;
  }
  const glm::dvec4 rgba = levelledTf(c, object, maxValue, level);
  return glm::dvec4(glm::dvec3(rgba) * rgba.a, rgba.a);
}

glm::dvec4 compositeXray(const FrameContext& c, int object, const std::vector<SegmentSample>& seg,
                         double level, std::uint64_t& classified) {
  const Appearance& look = c.object(object).appearance;
  if (seg.empty() || look.field < 0 || look.transferFunction.empty()) return glm::dvec4(0.0);
  const Volume& field = c.volume(look.field);
  glm::dvec3 weighted(0.0);
  double alphaSum = 0.0;
  for (const SegmentSample& s : seg) {
    const glm::dvec4 rgba = levelledTf(c, object, trilinear(field, s.sample->indexPos), level);
    weighted += glm::dvec3(rgba) * rgba.a;
    alphaSum += rgba.a;
    ++classified;
  }
  const double n = double(seg.size());
  // Premultiplied: colour·opacity = (Σ a·c / Σ a)·(Σ a / n) = Σ a·c / n.
  return glm::dvec4(weighted / n, alphaSum / n);
}

double contourIntensity(const ContourSettings& settings, const glm::dvec3& gradient,
                        const glm::dvec3& viewDirection) {
  const double magnitude = glm::length(gradient);
  if (magnitude <= 0.0) return 0.0;
  double window;
  if (settings.gradientHigh <= settings.gradientLow)
    window = magnitude >= settings.gradientHigh ? 1.0 : 0.0;
  else
    window = std::clamp(
        (magnitude - settings.gradientLow) / double(settings.gradientHigh - settings.gradientLow),
        0.0, 1.0);
  const double facing = std::abs(glm::dot(gradient / magnitude, viewDirection));
  return window * std::pow(1.0 - facing, double(settings.sharpness));
}

glm::dvec4 compositeContour(const FrameContext& c, int object,
                            const std::vector<SegmentSample>& seg, const Ray& ray, double level,
                            std::uint64_t& classified) {
  const Appearance& look = c.object(object).appearance;
  if (seg.empty() || look.field < 0) return glm::dvec4(0.0);
  const Volume& field = c.volume(look.field);
  double intensity = 0.0;
  for (const SegmentSample& s : seg) {
    const glm::dvec3 g = s.normal ? *s.normal : worldGradient(field, s.sample->indexPos);
    intensity = std::max(intensity, contourIntensity(look.contour, g, ray.direction));
    ++classified;
  }
  // Like the other styles, the level scales opacity only under the opacity scheme; the style
  // scheme blends whole segments instead (docs/model.md).
  const bool scaled = c.object(object).sparseness.scheme == SparsenessScheme::Opacity;
  const double alpha = std::clamp(intensity * (scaled ? level : 1.0), 0.0, 1.0);
  return glm::dvec4(glm::dvec3(look.contour.colour) * alpha, alpha);
}

glm::dvec4 compositeStyle(LocalStyle style, const FrameContext& c, int object,
                          const std::vector<SegmentSample>& seg, const Ray& ray, double level,
                          std::uint64_t& classified) {
  switch (style) {
    case LocalStyle::Dvr: return compositeDvr(c, object, seg, ray, level, classified);
    case LocalStyle::Mip: return compositeMip(c, object, seg, level, classified);
    case LocalStyle::Xray: return compositeXray(c, object, seg, level, classified);
    case LocalStyle::Contour: return compositeContour(c, object, seg, ray, level, classified);
  }
  return glm::dvec4(0.0);
}

}  // namespace idvr::reference
