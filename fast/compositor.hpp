// Phase C of a ray's render pass: its samples composited in ray order (docs/model.md 6 and 7),
// front to back in double, with the pending segment of a non-DVR style reduced as its samples
// arrive, and VPImC's occluding part in an accumulator of its own.
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/glm.hpp>

#include "frame.hpp"
#include "lattice_walk.hpp"
#include "ray_chunk.hpp"

namespace idvr::fast {

// max(current, I) for the contour intensity I = g(|∇f|)·(1 − |n·v|)^k of a sample (the
// reference's contourIntensity, the same arithmetic), without the power where it cannot raise
// `current` (current >= 0): the power of a base in [0, 1] is at most 1, and for k >= 1 at most the
// base (the exact value is, and pow's error of less than an ulp cannot round past a float it
// lies below), and rounded products keep that order; so the result is always the same double.
inline double raiseContour(double current, const ContourSettings& settings,
                           const glm::dvec3& gradient, const glm::dvec3& viewDirection) {
  const double magnitude = glm::length(gradient);
  if (magnitude <= 0.0) return current;
  double window;
  if (settings.gradientHigh <= settings.gradientLow)
    window = magnitude >= settings.gradientHigh ? 1.0 : 0.0;
  else
    window = std::clamp(
        (magnitude - settings.gradientLow) / double(settings.gradientHigh - settings.gradientLow),
        0.0, 1.0);
  if (window <= current) return current;
  const double facing = std::abs(glm::dot(gradient / magnitude, viewDirection));
  const double base = 1.0 - facing;
  if (base >= 0.0 && settings.sharpness >= 1.0f && window * base <= current) return current;
  return std::max(current, window * std::pow(base, double(settings.sharpness)));
}

inline glm::dvec4 modulate(const glm::dvec4& rgba, double level, bool saturation) {
  glm::dvec4 out = rgba;
  out.a = rgba.a * level;
  if (saturation) {
    const double grey = 0.2126 * rgba.r + 0.7152 * rgba.g + 0.0722 * rgba.b;
    for (int ch = 0; ch < 3; ++ch) out[ch] = grey + level * (rgba[ch] - grey);
  }
  return out;
}

inline void over(glm::dvec4& acc, const glm::dvec4& s) { acc += (1.0 - acc.a) * s; }

// `over` for the classified sample in lane i of slot r. An opacity of 1/2 or more goes in through
// the kernel's transmittance τ, 1 - A ← (1 - A)·τ: float's 1 - α has lost τ's digits (to exactly
// 0 below 2^-25) where the reference's double α keeps them, and a ray would become exactly opaque,
// and stop at an early-termination threshold of 1, where the reference's runs on (found by the
// differential fuzz target). Below 1/2, α itself has the more digits.
inline void overSample(glm::dvec4& acc, const Slot& r, int i) {
  const double keep = 1.0 - acc.a, alpha = r.pre[3][i];
  for (int c = 0; c < 3; ++c) acc[c] += keep * double(r.pre[c][i]);
  acc.a = alpha < 0.5 ? acc.a + keep * alpha : 1.0 - keep * double(r.transmittance[i]);
}

// The accumulators of one ray, with the pending segment of a non-DVR style reduced as its
// samples arrive (each style's reduction in sample order, as the reference's loops).
class Compositor {
 public:
  Compositor(const Frame& f, const Ray& ray) : f_(f), ray_(ray) {}

  // One sample of event e; its kernel results are lane i of slot r (null when e.needs is 0).
  void add(const Event& e, const Slot* r, int i) {
    const Object& obj = f_.object(e.owner);
    const bool blended = obj.sparseness.scheme == SparsenessScheme::Style && e.level < 1.0;
    if (obj.appearance.style == LocalStyle::Dvr && !blended) {
      flush();
      if (!e.needs) return;  // skipped or invisible: adds exactly zero, is not classified
      ++result.classified;
      overSample(target(e.occluding), *r, i);
      return;
    }
    if (count_ > 0 && (e.owner != object_ || e.level != level_ || e.occluding != occluding_))
      flush();
    if (count_ == 0) {
      object_ = e.owner;
      level_ = e.level;
      occluding_ = e.occluding;
      seg_ = Segment{};
    }
    ++count_;
    if (e.zero) {  // what classifying it would add to each reduction: +0, and MIP's value 0
      ++zeros_;
      ++result.skipped;
      seg_.maxValue = std::max(seg_.maxValue, 0.0f);
      return;
    }
    if (!(e.needs & kNeedValue)) return;  // no field: every style gives zero
    overSample(seg_.dvr, *r, i);
    seg_.maxValue = std::max(seg_.maxValue, r->value[i]);
    const double a = r->tf[3][i];
    seg_.weighted += glm::dvec3(r->tf[0][i], r->tf[1][i], r->tf[2][i]) * a;
    seg_.alphaSum += a;
    if (e.needs & kNeedGradient)
      seg_.contour =
          raiseContour(seg_.contour, obj.appearance.contour,
                       glm::dvec3(r->grad[0][i], r->grad[1][i], r->grad[2][i]), ray_.direction);
  }

  // A run of plain-DVR samples (lanes e.lane.. of slot r, samples e.k..): add(e, r, i) for
  // each, with the termination test after each. Returns the sample index at which the ray
  // terminated (result.terminated set), or -1.
  long addPlainRun(const Event& e, const Slot& r, const LatticeRay& ray, double occludingUntil) {
    if (e.occluding) {
      addOccludingRun(e, r);
      return -1;  // an occluding sample lies before the front depth: it never ends the ray
    }
    flush();
    glm::dvec4& acc = result.colour;
    const double threshold = f_.scene->render.earlyTermination;
    // overSample's `over`, carried as the transmittance 1 - A: each sample multiplies it by its
    // own 1 - α (or τ), so the loop's dependency chain is one multiply per sample instead of
    // overSample's subtract, multiply and add. The same in exact arithmetic; the rounding
    // differs by an ulp of the double accumulators (docs/fast.md, "Tolerances and why").
    double keep = 1.0 - acc.a;
    glm::dvec3 colour(acc);
    long stop = -1;
    int i = 0;
    for (; i < e.count; ++i) {
      const int lane = e.lane + i;
      const float alpha = r.pre[3][lane];
      for (int c = 0; c < 3; ++c) colour[c] += keep * double(r.pre[c][lane]);
      keep *= alpha < 0.5f ? 1.0 - double(alpha) : double(r.transmittance[lane]);
      if (1.0 - keep >= threshold && ray.depth(e.k + i) >= occludingUntil) {
        result.terminated = true;
        stop = e.k + i;
        ++i;
        break;
      }
    }
    result.classified += std::uint64_t(i);
    acc = glm::dvec4(colour, 1.0 - keep);
    return stop;
  }

  // VPImC: a run of plain-DVR samples of the occluding part, up to the one that brings the
  // part's opacity to the termination threshold; the part takes no more samples after it.
  void addOccludingRun(const Event& e, const Slot& r) {
    if (occluderOpaque()) return;
    flush();
    const double threshold = f_.scene->render.earlyTermination;
    glm::dvec4& acc = result.occluder;
    for (int i = 0; i < e.count; ++i) {
      const int lane = e.lane + i;
      ++result.classified;
      overSample(acc, r, lane);
      if (acc.a >= threshold) return;
    }
  }

  void flush() {
    if (count_ == 0) return;
    const Object& obj = f_.object(object_);
    glm::dvec4 seg;
    if (obj.sparseness.scheme == SparsenessScheme::Style && level_ < 1.0) {
      const glm::dvec4 dense = style(obj.appearance.style, obj, 1.0);
      const glm::dvec4 sparse = style(obj.sparseness.sparseStyle, obj, 1.0);
      seg = level_ * dense + (1.0 - level_) * sparse;
    } else {
      seg = style(obj.appearance.style, obj, level_);
    }
    over(target(occluding_), seg);
    count_ = 0;
    zeros_ = 0;
  }

  bool opaque() const { return result.colour.a >= f_.scene->render.earlyTermination; }
  // VPImC: the occluding part takes no more samples once its own opacity reaches the threshold.
  bool occluderOpaque() const { return result.occluder.a >= f_.scene->render.earlyTermination; }
  bool segmentPending() const { return count_ > 0; }

  PixelResult result;

 private:
  struct Segment {
    glm::dvec4 dvr{0.0};
    float maxValue = -INFINITY;
    glm::dvec3 weighted{0.0};
    double alphaSum = 0.0;
    double contour = 0.0;
  };

  glm::dvec4 style(LocalStyle s, const Object& obj, double level) {
    const Appearance& look = obj.appearance;
    const bool hasField = look.field >= 0;
    const bool visible = hasField && !look.transferFunction.empty();
    const double n = double(count_);
    switch (s) {
      case LocalStyle::Dvr: result.classified += count_ - zeros_; return seg_.dvr;
      case LocalStyle::Mip: {
        if (!visible) return glm::dvec4(0.0);
        result.classified += count_ - zeros_;
        glm::dvec4 rgba(look.transferFunction.evaluate(seg_.maxValue));
        if (obj.sparseness.scheme == SparsenessScheme::Opacity)
          rgba = modulate(rgba, level, obj.sparseness.saturation);
        return glm::dvec4(glm::dvec3(rgba) * rgba.a, rgba.a);
      }
      case LocalStyle::Xray:
        if (!visible) return glm::dvec4(0.0);
        result.classified += count_ - zeros_;
        return glm::dvec4(seg_.weighted / n, seg_.alphaSum / n);
      case LocalStyle::Contour: {
        if (!hasField) return glm::dvec4(0.0);
        result.classified += count_ - zeros_;
        const bool scaled = obj.sparseness.scheme == SparsenessScheme::Opacity;
        const double alpha = std::clamp(seg_.contour * (scaled ? level : 1.0), 0.0, 1.0);
        return glm::dvec4(glm::dvec3(look.contour.colour) * alpha, alpha);
      }
    }
    return glm::dvec4(0.0);
  }

  glm::dvec4& target(bool occluding) { return occluding ? result.occluder : result.colour; }

  const Frame& f_;
  const Ray& ray_;
  Segment seg_;
  std::size_t count_ = 0;
  std::size_t zeros_ = 0;  // of count_, the samples that were not classified (Event::zero)
  int object_ = -1;
  double level_ = 1.0;
  bool occluding_ = false;
};

}  // namespace idvr::fast
