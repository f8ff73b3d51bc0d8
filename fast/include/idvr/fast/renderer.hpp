// The fast backend: SIMD (Highway, runtime dispatch), TBB over tiles, empty-space skipping and
// Embree footprints; it renders what the reference renders (docs/fast.md).
#pragma once

#include <memory>

#include "idvr/render.hpp"

namespace idvr::fast {

// Switches for tests and benchmarks. Turning skipping off renders the same image bit for bit:
// it only decides which samples are classified, never where samples are. The proxy tracer
// decides membership; Embree's float crossings agree with the brute-force double ones except for
// lattice points within rounding of a proxy surface (docs/fast.md).
struct FastOptions {
  bool emptySpaceSkipping = true;  // macrocell test before classifying a sample
  bool embreeProxies = true;       // proxy crossings by Embree (false: brute force, as reference)
  bool embreeRegionHulls = true;   // footprint walks bounded by Embree hulls of voxel regions
  bool liveRegionClip = true;      // render walks clipped to the cells that may add (skipping on)
  bool sampleSkipping = true;      // trilinear-cell test inside contributing cells (skipping on)
  bool cutZoneWalk = true;         // MImP: cut stretches walked over the focus's cells only
  // Conical cuts (MImP conical; the front depths of AImC object space and VPImC) read the last
  // depths only through their greatest value per level: the footprint pass searches for that
  // value instead of every pixel's.
  bool greatestLastDepthSearch = true;
  // AImC image space reads the footprints only through their dilation: the footprint pass walks
  // every other pixel of every other row first, and then only the pixels whose dilated coverage
  // those do not settle.
  bool settleCoverage = true;
  // How many times each call of the SIMD kernel runs on its batch, 1 to 4. A repeated call
  // reads the same inputs and writes the same outputs, so the image does not change; the
  // frame's extra time with 2 is what the kernel costs (its second pass finds its voxels in the
  // caches, so at least the first costs as much). For the benchmarks' "kernel-twice" runs.
  int kernelPasses = 1;
};

std::unique_ptr<Renderer> makeRenderer(std::shared_ptr<const Scene> scene);
std::unique_ptr<Renderer> makeRenderer(std::shared_ptr<const Scene> scene,
                                       const FastOptions& options);

}  // namespace idvr::fast
