// What the fast renderer resolves once per frame (Frame), shared by the footprint pass
// (footprints.cpp) and the render pass (ray_pass.cpp). Internal to fast/.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "idvr/camera.hpp"
#include "idvr/frame.hpp"
#include "idvr/scene.hpp"
#include "importance.hpp"
#include "kernels.hpp"
#include "lattice_walk.hpp"
#include "live_region.hpp"
#include "region_hulls.hpp"
#include "scene_data.hpp"
#include "sparseness.hpp"

namespace idvr::fast {

inline constexpr int kTile = 16;  // pixels per side of the tiles the passes run in parallel

// A screen-door period's keep test: the sample at position i of the period's cell is drawn at
// level L when (rank_i + ½) / P³ < L (reference/sparseness.cpp). The left side is computed once
// per position, in the same double arithmetic, so the comparison is the reference's.
struct ScreenDoorTable {
  int period = 0;
  int mask = -1;  // period - 1 for a power of two: voxel indices are non-negative, & is the modulo
  std::vector<double> threshold;
};

// Everything one frame needs, resolved once.
struct Frame {
  const Scene* scene = nullptr;
  ResolvedFrame frame;
  Grid grid;
  glm::dmat4 worldToIndex{1.0};
  std::vector<int> priority, rankOf, levelOf;
  std::vector<double> levels;
  std::vector<TriangleMesh> proxyMeshes;
  std::vector<int> proxies;  // proxy objects in priority order
  PixelRays rays{Camera{}, 1, 1};
  WalkContext walk, footprintWalk;  // the latter's blocks agree in owner only
  CellPyramid pyramid, ownerPyramid;
  // Footprints without AOVs: objects of the lowest importance level only need their coverage
  // (Eq. 2); once a ray has met all of them it walks a grid where they own nothing.
  bool upperWalkUsable = false;
  std::vector<int> bottomObjects;
  WalkContext upperWalk;
  CellPyramid upperPyramid;
  // MImP with the upper walk usable (and two levels, or a rest object): where a ray's samples of
  // the bottom level are all cut, the render pass walks the upper grid to the next piece of a
  // level above (docs/fast.md, "Cut zones").
  bool cutZoneWalk = false;
  // Per object, for the footprint pass: the index-space box that holds every sample it can own
  // (its cells' voxels, grown by half a voxel), or unbounded (proxies); absent: owns no voxel.
  enum class Extent : std::uint8_t { Unbounded, Box, Absent };
  std::vector<Extent> extent;
  std::vector<glm::dvec3> boxLo, boxHi;
  const std::vector<CellBox>* ownerCells = nullptr;  // per object
  // The Embree hulls of the objects with a box extent in at most half the macrocells (those in
  // more, typically the rest, are seen from nearly every pixel); null: none, or switched off.
  const RegionHulls* hulls = nullptr;
  std::vector<const FieldData*> field;                        // per object, null without a field
  std::vector<const std::vector<std::uint8_t>*> contributes;  // per object, null: never skipped
  std::vector<const ThinningOrder*> thinning;                 // per object, thinning scheme only
  std::vector<const ScreenDoorTable*> screenDoor;             // per object, screen-door only
  std::vector<ClassifyParams> params;                         // per object, lights filled per ray
  // Inside contributing cells, per trilinear cell (null: off), and per object whether the bits
  // cover it.
  const SampleBits* sampleBits = nullptr;
  std::vector<std::uint8_t> sampleSkippable;
  // Per object whose samples can form non-DVR segments (a local style other than DVR, or the
  // style scheme's blend) and whose transfer function has opacity 0 at 0: the blocks of its field
  // where every sample reads only +0 voxels (StepCache::zeroBlocks); null otherwise.
  std::vector<const ZeroBlocks*> zeroBlocks;
  const ImportanceMaps* maps = nullptr;
  bool skipping = true;
  int kernelPasses = 1;  // FastOptions::kernelPasses
  LiveRegion live;       // the render pass's clip (live_region.hpp)

  const Object& object(int o) const { return scene->objects[o]; }
};

// The proxy crossings of a tile's rays, traced by Embree in 4x4 blocks of pixels: coherent
// 16-wide packets. Empty without proxies or without the Embree tracer (the walk then intersects
// the meshes itself, ray by ray).
class TileCrossings {
 public:
  TileCrossings(const Frame& f, int x0, int y0);
  const std::vector<std::vector<double>>* at(int x, int y) const {
    return perPixel_.empty() ? nullptr : &perPixel_[std::size_t((y - y0_) * kTile + (x - x0_))];
  }

 private:
  int x0_, y0_;
  std::vector<std::vector<std::vector<double>>> perPixel_;
};

}  // namespace idvr::fast
