// The importance compositing stage (paper IV; docs/model.md, "Importance compositing"): object
// footprints, the cut depths of each importance level (cylindrical and conical countersinks,
// Eq. 1), the levels of sparseness of Eq. 2 from dilated and averaged footprints, and the
// per-sample rule every mode applies during the final ray traversal.
#pragma once

#include <optional>
#include <vector>

#include "frame_context.hpp"
#include "idvr/image_ops.hpp"

namespace idvr::reference {

// Where each object is along each pixel's ray: 1/0 coverage and the view depths of its first and
// last owned lattice sample (0 where not covered).
struct Footprints {
  std::vector<Plane> coverage, first, last;  // per object
};
Footprints traceFootprints(const FrameContext& context);

struct ImportanceMaps {
  CompositingMode mode = CompositingMode::Dvr;
  Footprints footprints;
  // Per object: the smoothed footprint f~ (dilated, then box-averaged) and the level of
  // sparseness S_o = I_o f~_o / sum_i I_i f~_i of Eq. 2.
  std::vector<Plane> smoothed, level;
  // Per importance level l (index into FrameContext::levels): the union footprint of the
  // level's objects, its chamfer distance d_l (pixels), the cut depth (samples of less important
  // objects in front of it are cut away by MImP) and the front depth min(cut, first hit) that
  // bounds the occluding part for the object-space modes. Level 0 cuts nothing.
  std::vector<Plane> levelCoverage, distance, cut, front;
  std::vector<double> maxLastDepth;  // e_max of Eq. 1, per level
  std::vector<double> pixelSize;     // world size of one pixel at e_max, per level
  int topLevel = -1;                 // the most important level present in the frame
};

ImportanceMaps computeImportanceMaps(const FrameContext& context, Footprints footprints);

// What the final traversal does with one sample.
struct SampleRule {
  bool skip = false;       // cut away (MImP)
  double level = 1.0;      // level of sparseness S in [0, 1]
  bool occluding = false;  // in front of a more important level (object-space modes)
  int cutBy = -1;          // the level whose cut skipped it
};
SampleRule sampleRule(const FrameContext& context, const ImportanceMaps& maps, int x, int y,
                      const RaySample& sample);

// The countersink surface normal at pixel (x, y) of level l (paper IV-A): x and y from the
// gradient of the distance field, scaled by the slope; the view axis as the third component.
glm::dvec3 countersinkNormal(const FrameContext& context, const ImportanceMaps& maps, int level,
                             int x, int y);

}  // namespace idvr::reference
