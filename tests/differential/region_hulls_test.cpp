// The fast backend's Embree hulls of voxel regions (fast/region_hulls.hpp): on seeded random label
// volumes in rotated, anisotropic grids, every point of a ray whose nearest voxel an object owns
// lies inside the ray's hull interval of that object (the footprint pass walks only there), with
// rays at random and rays along the grid axes through voxel centres and voxel faces (coplanar
// with hull faces but for the hulls' shift); and on a box of voxels the interval is no looser
// than the hull's construction allows.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "fast/lattice_walk.hpp"
#include "fast/region_hulls.hpp"
#include "fast/scene_data.hpp"
#include "support/scene_builder.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

using fast::HullInterval;
using fast::RegionHulls;

double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

struct LabelScene {
  std::shared_ptr<const Scene> scene;
  std::vector<int> priority;
};

// Labels 1 (an ellipsoid), 2 (scattered voxels in a sub-box) and 3 (one slab plane) as objects
// 0, 1, 2, then the rest.
LabelScene randomLabelScene(std::mt19937& rng) {
  Grid grid;
  for (int a = 0; a < 3; ++a) {
    grid.dims[a] = std::uniform_int_distribution<int>(5, 36)(rng);
    grid.spacing[a] = uniform(rng, 0.4, 2.0);
  }
  glm::dmat4 m = glm::translate(
      glm::dmat4(1.0),
      glm::dvec3(uniform(rng, -20, 20), uniform(rng, -20, 20), uniform(rng, -20, 20)));
  m = glm::rotate(m, uniform(rng, 0.0, 6.2),
                  glm::normalize(glm::dvec3(uniform(rng, -1, 1), uniform(rng, -1, 1), 0.7)));
  grid.indexToWorld = glm::scale(m, grid.spacing);
  Volume labels(grid, VoxelType::UInt8);
  glm::dvec3 centre, radius;
  for (int a = 0; a < 3; ++a) {
    centre[a] = uniform(rng, 0.0, grid.dims[a] - 1.0);
    radius[a] = uniform(rng, 0.8, 0.5 * grid.dims[a]);
  }
  const int plane = std::uniform_int_distribution<int>(0, grid.dims[2] - 1)(rng);
  for (int k = 0; k < grid.dims[2]; ++k)
    for (int j = 0; j < grid.dims[1]; ++j)
      for (int i = 0; i < grid.dims[0]; ++i) {
        const glm::dvec3 d = (glm::dvec3(i, j, k) - centre) / radius;
        float label = 0.0f;
        if (glm::dot(d, d) <= 1.0)
          label = 1.0f;
        else if (i < grid.dims[0] / 2 && j > grid.dims[1] / 3 && uniform(rng, 0, 1) < 0.04)
          label = 2.0f;
        else if (k == plane && i % 3 == 0)
          label = 3.0f;
        labels.setValueAt(labels.index(i, j, k), label);
      }
  test::SceneBuilder b;
  const int field = b.addField("field", Volume(grid, VoxelType::Float32));
  const int volume = b.addLabels("labels", std::move(labels));
  const TransferFunction tf = test::constantTf({1, 1, 1}, 0.5f);
  for (int label = 1; label <= 3; ++label)
    b.addLabelObject("label" + std::to_string(label), 2.0 + label, volume, {label}, field, tf);
  b.setRest(field, tf);
  b.orbit(30, 20);
  LabelScene s;
  s.scene = b.build();
  s.priority.resize(s.scene->objects.size());
  for (std::size_t o = 0; o < s.priority.size(); ++o) s.priority[o] = int(o);
  return s;
}

// The owner of the point's nearest voxel, -1 outside the grid or without one.
int ownerAt(const Grid& grid, const fast::OwnerVolume& owners, const glm::dvec3& index) {
  std::array<int, 3> v{};
  for (int a = 0; a < 3; ++a) {
    v[a] = int(std::floor(index[a] + 0.5));
    if (v[a] < 0 || v[a] >= grid.dims[a]) return -1;
  }
  const std::uint16_t o = owners.at(fast::brickedIndex(fast::macrocellCounts(grid.dims), v));
  return o == fast::kNoOwner ? -1 : int(o);
}

TEST(RegionHulls, IntervalsHoldEveryPointOfTheObject) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  long checkedPoints = 0, outside = 0, raysMeeting = 0, invalidMeeting = 0, finiteLeaves = 0;
  for (int sceneIndex = 0; sceneIndex < 12; ++sceneIndex) {
    const LabelScene s = randomLabelScene(rng);
    const Scene& scene = *s.scene;
    const Grid& grid = scene.grid();
    fast::StepCache cache(scene);
    const fast::OwnerVolume& owners = cache.owners(0, s.priority);
    const std::vector<fast::CellBox>& cells = cache.ownerBoxes(0, s.priority);
    const int n = int(scene.objects.size());
    std::vector<std::uint8_t> hulled(std::size_t(n), 1);
    hulled[std::size_t(n - 1)] = 0;  // not the rest
    RegionHulls hulls;
    hulls.prepare(0, grid, owners, cells, hulled);
    const std::vector<int>& hullOf = hulls.hullOf();
    const glm::dmat4 toIndex = grid.worldToIndex();
    const glm::dvec3 extent(grid.dims[0], grid.dims[1], grid.dims[2]);
    auto world = [&](const glm::dvec3& index) {
      return glm::dvec3(grid.indexToWorld * glm::dvec4(index, 1.0));
    };
    for (int packet = 0; packet < 40; ++packet) {
      Ray rays[RegionHulls::kPacket];
      int valid[RegionHulls::kPacket];
      for (int r = 0; r < RegionHulls::kPacket; ++r) {
        glm::dvec3 from, to;
        if (packet % 2 == 0) {  // random, from outside or inside the grid
          for (int a = 0; a < 3; ++a) {
            from[a] = uniform(rng, -0.6, 1.6) * extent[a];
            to[a] = uniform(rng, 0.0, 1.0) * extent[a];
          }
        } else {  // along an index axis, through voxel centres or on voxel faces
          const int axis = std::uniform_int_distribution<int>(0, 2)(rng);
          const double half = (packet % 4 == 1) ? 0.0 : 0.5;
          for (int a = 0; a < 3; ++a)
            from[a] = double(std::uniform_int_distribution<int>(0, grid.dims[a] - 1)(rng)) - half;
          to = from;
          from[axis] = -3.0;
          to[axis] = extent[axis] + 2.0;
          if (r % 2) std::swap(from, to);
        }
        rays[r].origin = world(from);
        rays[r].direction = glm::normalize(world(to) - rays[r].origin);
        valid[r] = r % 7 == 3 ? 0 : 1;
      }
      std::vector<HullInterval> out(std::size_t(RegionHulls::kPacket) * hulls.hullCount());
      hulls.trace(rays, valid, out.data());
      for (int r = 0; r < RegionHulls::kPacket; ++r) {
        if (!valid[r]) {
          for (int h = 0; h < hulls.hullCount(); ++h)
            invalidMeeting += out[std::size_t(r) * hulls.hullCount() + h].meets() ? 1 : 0;
          continue;
        }
        const glm::dvec3 o = glm::dvec3(toIndex * glm::dvec4(rays[r].origin, 1.0));
        const glm::dvec3 d = glm::dvec3(toIndex * glm::dvec4(rays[r].direction, 0.0));
        // Points every 0.05 index units along the ray, up to beyond the grid's far corner.
        const double step = 0.05 / glm::length(d);
        const double far = (glm::length(o - extent * 0.5) + glm::length(extent)) / glm::length(d);
        for (int obj = 0; obj < n - 1; ++obj) {
          if (hullOf[obj] < 0) continue;
          const HullInterval& iv = out[std::size_t(r) * hulls.hullCount() + hullOf[obj]];
          raysMeeting += iv.meets() ? 1 : 0;
          if (iv.meets()) finiteLeaves += std::isinf(iv.leave) ? 0 : 1;
          for (double t = 0.0; t <= far; t += step) {
            if (ownerAt(grid, owners, o + t * d) != obj) continue;
            ++checkedPoints;
            if (!(iv.meets() && double(iv.enter) <= t && t <= double(iv.leave))) {
              if (++outside <= 5)
                std::printf(
                    "seed %u, scene %d, packet %d, ray %d, object %d: t = %.6f outside "
                    "[%.6f, %.6f]\n",
                    seed, sceneIndex, packet, r, obj, t, double(iv.enter), double(iv.leave));
            }
          }
        }
      }
    }
  }
  std::printf("seed %u: %ld object points checked, %ld rays meeting a hull\n", seed, checkedPoints,
              raysMeeting);
  EXPECT_GT(checkedPoints, 10000) << "seed " << seed;
  // Open ends come only from rounding: nearly every stretch has its last crossing.
  EXPECT_GT(finiteLeaves, raysMeeting * 99 / 100) << "seed " << seed;
  EXPECT_EQ(outside, 0) << "seed " << seed;
  EXPECT_EQ(invalidMeeting, 0) << "seed " << seed;
}

// A box of voxels [4, 11]^3 in a 16^3 grid of unit spacing: along x through its middle, the hull
// holds the box's cells [3.5, 11.5] and ends within kHullBlock + 1 voxels beyond (the widened
// blocks, shifted by kHullShift); a ray beside the box at distance 4 misses it.
TEST(RegionHulls, BoxIntervalIsTight) {
  Grid grid;
  grid.dims = {16, 16, 16};
  Volume labels(grid, VoxelType::UInt8);
  for (int k = 4; k <= 11; ++k)
    for (int j = 4; j <= 11; ++j)
      for (int i = 4; i <= 11; ++i) labels.setValueAt(labels.index(i, j, k), 1.0f);
  test::SceneBuilder b;
  const int field = b.addField("field", Volume(grid, VoxelType::Float32));
  const int volume = b.addLabels("labels", std::move(labels));
  b.addLabelObject("box", 5.0, volume, {1}, field, test::constantTf({1, 1, 1}, 0.5f));
  b.orbit(0, 0);
  const std::shared_ptr<const Scene> scene = b.build();
  const std::vector<int> priority{0, 1};
  fast::StepCache cache(*scene);
  RegionHulls hulls;
  hulls.prepare(0, scene->grid(), cache.owners(0, priority), cache.ownerBoxes(0, priority), {1, 0});
  ASSERT_EQ(hulls.hullCount(), 1);
  Ray rays[RegionHulls::kPacket];
  int valid[RegionHulls::kPacket] = {};
  for (Ray& r : rays) r = {glm::dvec3(-10.0, 7.3, 7.8), glm::dvec3(1.0, 0.0, 0.0)};
  rays[1] = {glm::dvec3(30.0, 7.3, 7.8), glm::dvec3(-1.0, 0.0, 0.0)};
  rays[2] = {glm::dvec3(7.3, 7.8, 7.6), glm::dvec3(0.0, 0.0, 1.0)};  // starts inside
  rays[3] = {glm::dvec3(-10.0, 15.6, 7.8), glm::dvec3(1.0, 0.0, 0.0)};
  for (int r = 0; r < 4; ++r) valid[r] = 1;
  HullInterval out[RegionHulls::kPacket];
  hulls.trace(rays, valid, out);
  const double slack = fast::kHullBlock + 1.0;
  // region_hulls.hpp: every point the object can own lies 0.4 index units or more inside.
  const double margin = 0.4;
  // Forward: the box's cells span x in [3.5, 11.5], t = x + 10.
  EXPECT_LE(out[0].enter, 13.5 - margin);
  EXPECT_GE(out[0].enter, 13.5 - slack);
  EXPECT_GE(out[0].leave, 21.5 + margin);
  EXPECT_LE(out[0].leave, 21.5 + slack);
  // Backward: t = 30 - x.
  EXPECT_LE(out[1].enter, 18.5 - margin);
  EXPECT_GE(out[1].enter, 18.5 - slack);
  EXPECT_GE(out[1].leave, 26.5 + margin);
  EXPECT_LE(out[1].leave, 26.5 + slack);
  // From inside: the stretch starts at the origin and leaves past z = 11.5.
  EXPECT_EQ(out[2].enter, 0.0f);
  EXPECT_GE(out[2].leave, 11.5 + margin - 7.6);
  EXPECT_LE(out[2].leave, 11.5 - 7.6 + slack);
  EXPECT_FALSE(out[3].meets());
  EXPECT_FALSE(out[4].meets());  // not traced
}

}  // namespace
}  // namespace idvr
