#include "classify.hpp"

#include <algorithm>
#include <cmath>

namespace idvr::reference {

double correctOpacity(double alpha0, double sampleDistance, double opacityUnitDistance) {
  if (alpha0 <= 0.0) return 0.0;
  if (alpha0 >= 1.0) return 1.0;
  return 1.0 - std::pow(1.0 - alpha0, sampleDistance / opacityUnitDistance);
}

glm::dvec4 modulateOpacityAndSaturation(const glm::dvec4& rgba, double level, bool saturation) {
  glm::dvec4 out = rgba;
  out.a = rgba.a * level;
  if (saturation) {
    // Rec. 709 luminance keeps the grey of the desaturated colour as bright as the colour.
    const double grey = 0.2126 * rgba.r + 0.7152 * rgba.g + 0.0722 * rgba.b;
    for (int ch = 0; ch < 3; ++ch) out[ch] = grey + level * (rgba[ch] - grey);
  }
  return out;
}

glm::dvec3 shade(const FrameContext& c, const glm::dvec3& colour, const glm::dvec3& normal,
                 const glm::dvec3& viewDirection) {
  const ShadingSettings& s = c.scene->render.shading;
  const glm::dvec3 v = -viewDirection;
  glm::dvec3 diffuse(0.0), specular(0.0);
  for (const Light& light : c.scene->lights) {
    const glm::dvec3 l = light.headlight ? v : -glm::normalize(light.direction);
    const glm::dvec3 h = glm::normalize(l + v);
    const glm::dvec3 lc(light.colour);
    diffuse += std::abs(glm::dot(normal, l)) * lc;
    specular += std::pow(std::abs(glm::dot(normal, h)), double(s.shininess)) * lc;
  }
  const glm::dvec3 lit =
      colour * (double(s.ambient) + double(s.diffuse) * diffuse) + double(s.specular) * specular;
  return glm::clamp(lit, 0.0, 1.0);
}

Classified classifySample(const FrameContext& c, int object, const RaySample& sample,
                          const Ray& ray, double level, const std::optional<glm::dvec3>& normal) {
  const Object& obj = c.object(object);
  const Appearance& look = obj.appearance;
  Classified out;
  if (look.field < 0 || look.transferFunction.empty()) return out;  // invisible object
  const Volume& field = c.volume(look.field);
  out.value = trilinear(field, sample.indexPos);
  out.rgba = glm::dvec4(look.transferFunction.evaluate(out.value));
  if (obj.sparseness.scheme == SparsenessScheme::Opacity)
    out.rgba = modulateOpacityAndSaturation(out.rgba, level, obj.sparseness.saturation);
  out.alpha = correctOpacity(out.rgba.a, c.frame.sampleDistance, c.frame.opacityUnitDistance);
  if (out.alpha <= 0.0) return out;
  glm::dvec3 colour(out.rgba);
  if (look.shading) {
    glm::dvec3 n = normal ? *normal : worldGradient(field, sample.indexPos);
    const double length = glm::length(n);
    // A flat neighbourhood has no normal: such samples are left unshaded. Shading fades in with
    // the gradient's length up to g_flat, so that one whose length is rounding is hardly shaded;
    // a given normal (the countersink's) is whole.
    if (length > 0.0) {
      const double weight = normal ? 1.0 : shadingWeight(length, c.shadingFade[look.field]);
      colour += weight * (shade(c, colour, n / length, ray.direction) - colour);
    }
  }
  out.premultiplied = glm::dvec4(colour * out.alpha, out.alpha);
  return out;
}

}  // namespace idvr::reference
