// The importance maps of one frame (docs/model.md section 8): footprints in, levels of
// sparseness (Eq. 2), cut depths (cylindrical, conical Eq. 1) and front depths out. 2D work in
// double precision with the shared image_ops, written as the reference writes it, so every map
// agrees with the reference's bit for bit once the footprints do.
#pragma once

#include <vector>

#include "idvr/frame.hpp"
#include "idvr/image_ops.hpp"

namespace idvr::fast {

struct Footprints {
  std::vector<Plane> coverage, first, last;  // per object
};

struct ImportanceMaps {
  Footprints footprints;
  std::vector<Plane> smoothed, level;                      // per object
  std::vector<Plane> levelCoverage, distance, cut, front;  // per importance level
  std::vector<double> maxLastDepth, pixelSize;
  int topLevel = -1;
};

// Which maps a frame reads (docs/fast.md, "Importance maps"): with AOVs all of them; otherwise
// what its mode's rule reads. Maps no one reads are left empty, and the footprint pass skips
// the depths no map needs.
struct MapNeeds {
  bool levels = true;    // smoothed footprints and Eq. 2 levels (AImC, VPImC)
  bool depths = true;    // last depths and cut depths (MImP, AImC object space, VPImC)
  bool distance = true;  // chamfer distance of each level (conical cuts, front depths)
  bool front = true;     // first depths and front depths (AImC object space, VPImC)
  // Every pixel's last depths (cylindrical cuts, AOVs). Without it only their greatest value per
  // level (Eq. 1's e_max) is read, and the footprint pass searches for that alone.
  bool lastDepths = true;
  // Every pixel's coverage (cut and front depths, the distance maps, VPImC's focus footprint,
  // AOVs). Without it the coverage is read only through its dilation (Eq. 2), and the footprint
  // pass leaves out the pixels whose dilated value their neighbours settle.
  bool coverage = true;
  // The footprint planes themselves once the maps are made (the AOVs). Without it
  // computeImportanceMaps releases each as soon as the maps have read it.
  bool footprints = true;
};
// The needs of a frame, closed under front => distance => depths, lastDepths => depths and
// depths => coverage (the footprint pass and the maps are both given this result, so the
// depths it traces are the ones the maps read).
MapNeeds mapNeeds(CompositingMode mode, bool auxiliaryOutputs);
// `needs` with what its maps are computed from added: front and distance imply depths, front
// implies distance.
MapNeeds withImplied(MapNeeds needs);

ImportanceMaps computeImportanceMaps(const Scene& scene, const ResolvedFrame& frame,
                                     const std::vector<double>& levels,
                                     const std::vector<int>& levelOf, Footprints footprints,
                                     const MapNeeds& needs = MapNeeds{});

// Releases the planes that no sample rule of `mode` and no VPImC correction reads once the maps
// are made (frames without AOVs): a VPImC frame of two objects then holds 4 planes of the
// image's size through its rays instead of 10.
void releaseUnreadMaps(ImportanceMaps& maps, CompositingMode mode, const std::vector<int>& levelOf);

// The countersink normal of level l at pixel (x, y) (unnormalised, as the reference).
glm::dvec3 countersinkNormal(const Scene& scene, const ResolvedFrame& frame,
                             const ImportanceMaps& maps, int level, int x, int y);

}  // namespace idvr::fast
