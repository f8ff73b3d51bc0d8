// Local compositing of one segment of a ray (two-level volume rendering, paper V-D and its
// reference [10]; docs/model.md, "Local rendering styles"). A segment is a run of consecutive
// samples of one object that share a level of sparseness. Its result is premultiplied RGBA that
// the global (DVR) compositing puts behind what is in front of it.
#pragma once

#include <vector>

#include "classify.hpp"

namespace idvr::reference {

struct SegmentSample {
  const RaySample* sample = nullptr;
  std::optional<glm::dvec3> normal;  // countersink entry normal, if any
};

// Front-to-back DVR of the segment's shaded samples.
glm::dvec4 compositeDvr(const FrameContext& c, int object, const std::vector<SegmentSample>& seg,
                        const Ray& ray, double level, std::uint64_t& classified);
// Maximum intensity projection: the transfer function at the segment's largest value; opacity is
// that of the transfer function (scaled by the level), not corrected for the step: a MIP segment
// stands for one sample. Unshaded.
glm::dvec4 compositeMip(const FrameContext& c, int object, const std::vector<SegmentSample>& seg,
                        double level, std::uint64_t& classified);
// X-ray (normalised summation): opacity is the mean transfer-function opacity over the segment's
// samples and colour their opacity-weighted mean, so the result does not grow with thickness.
glm::dvec4 compositeXray(const FrameContext& c, int object, const std::vector<SegmentSample>& seg,
                         double level, std::uint64_t& classified);
// Contour enhancement (Csébfalvi et al. 2001): I = g(|∇f|)·(1 − |n·v|)^k per sample, combined by
// MIP; opacity I (times the level under the opacity scheme), colour the contour colour.
glm::dvec4 compositeContour(const FrameContext& c, int object,
                            const std::vector<SegmentSample>& seg, const Ray& ray, double level,
                            std::uint64_t& classified);

glm::dvec4 compositeStyle(LocalStyle style, const FrameContext& c, int object,
                          const std::vector<SegmentSample>& seg, const Ray& ray, double level,
                          std::uint64_t& classified);

// The contour intensity of one sample (exposed for tests).
double contourIntensity(const ContourSettings& settings, const glm::dvec3& gradient,
                        const glm::dvec3& viewDirection);

// Front-to-back "over": acc += (1 − acc.a)·segment.
inline void compositeOver(glm::dvec4& acc, const glm::dvec4& segment) {
  acc += (1.0 - acc.a) * segment;
}

}  // namespace idvr::reference
