// Region boundary meshes agree with nearest-voxel membership along rays (random, through
// vertices, and along lattice lines), are closed and enclose the voxels' volume; regionVoxels
// for label, value-range, proxy and rest regions.
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "idvr/error.hpp"
#include "idvr/region_mesh.hpp"
#include "mesh_checks.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

using test::closedAndOriented;
using test::signedVolume;

std::size_t linearIndex(const Grid& grid, int i, int j, int k) {
  return std::size_t(i) +
         std::size_t(grid.dims[0]) * (std::size_t(j) + std::size_t(grid.dims[1]) * k);
}

glm::dvec3 randomUnit(std::mt19937& rng) {
  std::normal_distribution<double> normal;
  return glm::normalize(glm::dvec3(normal(rng), normal(rng), normal(rng)));
}

Grid obliqueGrid(std::mt19937& rng, bool mirrored) {
  std::uniform_int_distribution<int> dim(5, 13);
  std::uniform_real_distribution<double> spacing(0.3, 2.5), angle(0.0, 6.283), shift(-20.0, 20.0);
  Grid grid;
  grid.dims = {dim(rng), dim(rng), dim(rng)};
  grid.spacing = {spacing(rng), spacing(rng), spacing(rng)};
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), glm::dvec3(shift(rng), shift(rng), shift(rng)));
  m = glm::rotate(m, angle(rng), randomUnit(rng));
  if (mirrored) m = glm::scale(m, glm::dvec3(1.0, -1.0, 1.0));
  grid.indexToWorld = glm::scale(m, grid.spacing);
  return grid;
}

// Up to three random balls, then a sprinkling of flipped voxels (islands, holes, and voxels
// meeting only along an edge or at a corner).
std::vector<std::uint8_t> randomBlob(std::mt19937& rng, const Grid& grid, double salt) {
  std::vector<std::uint8_t> inside(grid.voxelCount(), 0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int balls = 1 + int(unit(rng) * 3.0);
  for (int b = 0; b < balls; ++b) {
    const glm::dvec3 centre(unit(rng) * grid.dims[0], unit(rng) * grid.dims[1],
                            unit(rng) * grid.dims[2]);
    const double radius =
        1.0 + unit(rng) * 0.4 * std::min({grid.dims[0], grid.dims[1], grid.dims[2]});
    for (int k = 0; k < grid.dims[2]; ++k)
      for (int j = 0; j < grid.dims[1]; ++j)
        for (int i = 0; i < grid.dims[0]; ++i)
          if (glm::length(glm::dvec3(i, j, k) - centre) < radius)
            inside[linearIndex(grid, i, j, k)] = 1;
  }
  for (auto& v : inside)
    if (unit(rng) < salt) v ^= 1;
  return inside;
}

struct RayCheck {
  int rays = 0;
  int samples = 0;
  int mismatches = 0;
  int oddRays = 0;
  std::string first;
};

// Along each ray (origins outside the grid), lattice samples t_k = k dt that lie in an inside
// voxel must be exactly those after an odd number of crossings, except within 1e-9 of one.
void checkRay(const Grid& grid, const std::vector<std::uint8_t>& inside, const TriangleMesh& mesh,
              const Ray& ray, double dt, double tMax, RayCheck& check) {
  const auto crossings = intersectAll(mesh, ray);
  ++check.rays;
  if (crossings.size() % 2 != 0) ++check.oddRays;
  const glm::dmat4 toIndex = grid.worldToIndex();
  for (int k = 0; k * dt <= tMax; ++k) {
    const double t = k * dt;
    const auto after = std::lower_bound(crossings.begin(), crossings.end(), t);
    const bool nearCrossing = (after != crossings.end() && *after - t <= 1e-9) ||
                              (after != crossings.begin() && t - *(after - 1) <= 1e-9);
    if (nearCrossing) continue;
    const bool byMesh = (after - crossings.begin()) % 2 == 1;
    const glm::dvec3 index(toIndex * glm::dvec4(ray.origin + t * ray.direction, 1.0));
    std::array<int, 3> voxel{};
    const bool byVoxel = nearestVoxel(grid, index, voxel) &&
                         inside[linearIndex(grid, voxel[0], voxel[1], voxel[2])] != 0;
    ++check.samples;
    if (byMesh != byVoxel) {
      if (check.mismatches++ == 0)
        check.first = "ray from (" + std::to_string(ray.origin.x) + ", " +
                      std::to_string(ray.origin.y) + ", " + std::to_string(ray.origin.z) +
                      ") sample t=" + std::to_string(t) + ": mesh says " + std::to_string(byMesh) +
                      ", voxel says " + std::to_string(byVoxel);
    }
  }
}

struct WorldBounds {
  glm::dvec3 centre;
  double radius;
};

WorldBounds worldBounds(const Grid& grid) {
  glm::dvec3 lo(1e300), hi(-1e300);
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 index((c & 1) ? grid.dims[0] - 0.5 : -0.5, (c & 2) ? grid.dims[1] - 0.5 : -0.5,
                           (c & 4) ? grid.dims[2] - 0.5 : -0.5);
    const glm::dvec3 w(grid.indexToWorld * glm::dvec4(index, 1.0));
    lo = glm::min(lo, w);
    hi = glm::max(hi, w);
  }
  return {0.5 * (lo + hi), 0.5 * glm::length(hi - lo)};
}

std::size_t unitFaceCount(const Grid& grid, const std::vector<std::uint8_t>& inside) {
  auto in = [&](int i, int j, int k) {
    if (i < 0 || j < 0 || k < 0 || i >= grid.dims[0] || j >= grid.dims[1] || k >= grid.dims[2])
      return false;
    return inside[linearIndex(grid, i, j, k)] != 0;
  };
  std::size_t faces = 0;
  for (int k = 0; k < grid.dims[2]; ++k)
    for (int j = 0; j < grid.dims[1]; ++j)
      for (int i = 0; i < grid.dims[0]; ++i)
        if (in(i, j, k))
          faces += !in(i - 1, j, k) + !in(i + 1, j, k) + !in(i, j - 1, k) + !in(i, j + 1, k) +
                   !in(i, j, k - 1) + !in(i, j, k + 1);
  return faces;
}

TEST(RegionBoundaryMesh, SingleVoxelAndFullGrid) {
  Grid grid;
  grid.dims = {3, 3, 3};
  std::vector<std::uint8_t> inside(27, 0);
  inside[linearIndex(grid, 1, 1, 1)] = 1;
  const TriangleMesh cube = regionBoundaryMesh(grid, inside);
  EXPECT_EQ(cube.triangles.size(), 12u);
  EXPECT_EQ(cube.vertices.size(), 8u);
  EXPECT_TRUE(closedAndOriented(cube, true));
  EXPECT_DOUBLE_EQ(signedVolume(cube), 1.0);
  for (const glm::dvec3& v : cube.vertices)
    for (int a = 0; a < 3; ++a) EXPECT_TRUE(v[a] == 0.5 || v[a] == 1.5);

  grid.dims = {7, 5, 4};
  grid.indexToWorld = glm::scale(glm::dmat4(1.0), glm::dvec3(0.5, 2.0, 3.0));
  const TriangleMesh box = regionBoundaryMesh(grid, std::vector<std::uint8_t>(140, 1));
  EXPECT_EQ(box.triangles.size(), 12u);  // six rectangles, no junctions
  EXPECT_TRUE(closedAndOriented(box, true));
  EXPECT_NEAR(signedVolume(box), 140.0 * 3.0, 1e-9);
  EXPECT_TRUE(regionBoundaryMesh(grid, std::vector<std::uint8_t>(140, 0)).empty());
  EXPECT_THROW(regionBoundaryMesh(grid, std::vector<std::uint8_t>(10, 1)), InputError);
}

TEST(RegionBoundaryMesh, TJunctionsAreSplitSoEveryEdgeIsShared) {
  // A bar of four voxels with one voxel on top of its second: the bar's top and bottom
  // rectangles meet the small square's corners (0.5, 0.5) and (1.5, 0.5) in T-junctions.
  Grid grid;
  grid.dims = {4, 2, 1};
  const std::vector<std::uint8_t> inside = {1, 1, 1, 1, 0, 1, 0, 0};
  const TriangleMesh mesh = regionBoundaryMesh(grid, inside);
  EXPECT_TRUE(closedAndOriented(mesh, true));
  EXPECT_NEAR(signedVolume(mesh), 5.0, 1e-12);
  // Rays along z through the junctions and the edge between them. A point on a cell boundary
  // belongs to the upper cell (floor(u + 0.5)), so (0.5, 0.5) and (1.0, 0.5) are in voxel
  // (1, 1) and (1.5, 0.5) in the empty voxel (2, 1).
  struct Case {
    double x, y;
    std::size_t crossings;
  };
  for (const Case& c : {Case{0.5, 0.5, 2}, Case{1.0, 0.5, 2}, Case{1.5, 0.5, 0}, Case{2.5, 0.5, 0},
                        Case{2.5, 0.4999, 2}, Case{1.5, 0.4999, 2}})
    for (const double dz : {1.0, -1.0}) {
      const auto hits = intersectAll(mesh, Ray{{c.x, c.y, -3.0 * dz}, {0.0, 0.0, dz}});
      EXPECT_EQ(hits.size(), c.crossings) << c.x << ", " << c.y << " direction " << dz;
    }
}

TEST(RegionBoundaryMesh, RandomBlobsClosedWithTheVoxelVolume) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  for (int trial = 0; trial < 30; ++trial) {
    const Grid grid = obliqueGrid(rng, trial % 3 == 2);
    const auto inside = randomBlob(rng, grid, trial % 2 ? 0.04 : 0.0);
    const TriangleMesh mesh = regionBoundaryMesh(grid, inside);
    const auto count = std::count(inside.begin(), inside.end(), std::uint8_t(1));
    const double voxelVolume = std::fabs(glm::determinant(glm::dmat3(grid.indexToWorld)));
    EXPECT_TRUE(closedAndOriented(mesh, false)) << "trial " << trial;
    EXPECT_NEAR(signedVolume(mesh), double(count) * voxelVolume,
                1e-9 * double(count) * voxelVolume + 1e-9)
        << "trial " << trial;
    EXPECT_LE(mesh.triangles.size(), 2 * unitFaceCount(grid, inside)) << "trial " << trial;
    // No zero-area triangles: the smallest possible one is half a voxel face.
    const double halfFace =
        0.5 * std::min({grid.spacing.x * grid.spacing.y, grid.spacing.y * grid.spacing.z,
                        grid.spacing.x * grid.spacing.z});
    for (const glm::uvec3& t : mesh.triangles) {
      const glm::dvec3 a = mesh.vertices[t.x], b = mesh.vertices[t.y], c = mesh.vertices[t.z];
      ASSERT_GT(0.5 * glm::length(glm::cross(b - a, c - a)), 0.999 * halfFace) << "trial " << trial;
    }
  }
}

TEST(RegionBoundaryMesh, MergingShrinksASmoothRegion) {
  Grid grid;
  grid.dims = {30, 30, 30};
  std::vector<std::uint8_t> inside(grid.voxelCount(), 0);
  for (int k = 0; k < 30; ++k)
    for (int j = 0; j < 30; ++j)
      for (int i = 0; i < 30; ++i)
        inside[linearIndex(grid, i, j, k)] = glm::length(glm::dvec3(i, j, k) - 14.5) < 13.0;
  const TriangleMesh mesh = regionBoundaryMesh(grid, inside);
  const std::size_t unmerged = 2 * unitFaceCount(grid, inside);
  std::cout << "ball: " << mesh.triangles.size() << " triangles, " << unmerged << " unmerged\n";
  EXPECT_LT(mesh.triangles.size(), unmerged * 3 / 4);
  EXPECT_TRUE(closedAndOriented(mesh, true));
}

TEST(RegionBoundaryMesh, RandomRaysAgreeWithNearestVoxelMembership) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  RayCheck check;
  for (int trial = 0; trial < 12; ++trial) {
    const Grid grid = obliqueGrid(rng, trial % 4 == 3);
    const auto inside = randomBlob(rng, grid, trial % 2 ? 0.05 : 0.0);
    const TriangleMesh mesh = regionBoundaryMesh(grid, inside);
    const WorldBounds bounds = worldBounds(grid);
    const double dt = 0.37 * std::min({grid.spacing.x, grid.spacing.y, grid.spacing.z});
    for (int r = 0; r < 150; ++r) {
      const glm::dvec3 origin = bounds.centre + 1.5 * bounds.radius * randomUnit(rng);
      const glm::dvec3 index(unit(rng) * grid.dims[0] - 0.5, unit(rng) * grid.dims[1] - 0.5,
                             unit(rng) * grid.dims[2] - 0.5);
      const glm::dvec3 target(grid.indexToWorld * glm::dvec4(index, 1.0));
      checkRay(grid, inside, mesh, Ray{origin, glm::normalize(target - origin)}, dt,
               3.0 * bounds.radius, check);
    }
  }
  EXPECT_EQ(check.oddRays, 0);
  EXPECT_EQ(check.mismatches, 0) << "of " << check.samples << " samples; first: " << check.first;
  EXPECT_GT(check.samples, 100000);
}

TEST(RegionBoundaryMesh, RaysThroughVerticesAndEdgesAgreeWithNearestVoxelMembership) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  RayCheck check;
  for (int trial = 0; trial < 10; ++trial) {
    const Grid grid = obliqueGrid(rng, trial % 2 == 1);
    const auto inside = randomBlob(rng, grid, 0.05);
    const TriangleMesh mesh = regionBoundaryMesh(grid, inside);
    if (mesh.empty()) continue;
    const WorldBounds bounds = worldBounds(grid);
    const double dt = 0.41 * std::min({grid.spacing.x, grid.spacing.y, grid.spacing.z});
    std::uniform_int_distribution<std::size_t> pick(0, mesh.triangles.size() - 1);
    for (int r = 0; r < 150; ++r) {
      const glm::uvec3 t = mesh.triangles[pick(rng)];
      // Aim at a vertex (shared by many triangles) or an edge midpoint (shared by two or four).
      const glm::dvec3 target =
          r % 2 ? mesh.vertices[t.x] : 0.5 * (mesh.vertices[t.y] + mesh.vertices[t.z]);
      const glm::dvec3 origin = bounds.centre + 1.5 * bounds.radius * randomUnit(rng);
      checkRay(grid, inside, mesh, Ray{origin, glm::normalize(target - origin)}, dt,
               3.0 * bounds.radius, check);
    }
  }
  EXPECT_EQ(check.oddRays, 0);
  EXPECT_EQ(check.mismatches, 0) << "of " << check.samples << " samples; first: " << check.first;
}

TEST(RegionBoundaryMesh, RaysAlongLatticeLinesAgreeWithNearestVoxelMembership) {
  // Identity placement: the rays run exactly along voxel edges and through face planes, and
  // samples hit faces exactly. The tie-break of the ray test moves a ray by an infinitesimal
  // towards +x/+y/+z, which is where floor(u + 0.5) puts a point on a cell boundary.
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  RayCheck check;
  Grid grid;
  grid.dims = {9, 8, 7};
  for (int trial = 0; trial < 4; ++trial) {
    const auto inside = randomBlob(rng, grid, 0.08);
    const TriangleMesh mesh = regionBoundaryMesh(grid, inside);
    for (int axis = 0; axis < 3; ++axis)
      for (const double sign : {1.0, -1.0}) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        for (int a = -1; a <= 2 * grid.dims[u]; ++a)
          for (int b = -1; b <= 2 * grid.dims[v]; ++b) {
            glm::dvec3 origin, direction(0.0);
            origin[axis] = sign > 0 ? -2.0 : grid.dims[axis] + 1.0;
            origin[u] = 0.5 * a - 0.5;  // voxel centres and cell boundaries alternately
            origin[v] = 0.5 * b - 0.5;
            direction[axis] = sign;
            checkRay(grid, inside, mesh, Ray{origin, direction}, 0.25, grid.dims[axis] + 3.0,
                     check);
          }
      }
  }
  EXPECT_EQ(check.oddRays, 0);
  EXPECT_EQ(check.mismatches, 0) << "of " << check.samples << " samples; first: " << check.first;
}

TEST(NearestVoxel, HalfOpenCells) {
  Grid grid;
  grid.dims = {4, 3, 2};
  std::array<int, 3> v{-7, -7, -7};
  EXPECT_TRUE(nearestVoxel(grid, {-0.5, 0.0, 0.0}, v));
  EXPECT_EQ(v, (std::array<int, 3>{0, 0, 0}));
  EXPECT_TRUE(nearestVoxel(grid, {0.5, 1.49, 1.4999}, v));
  EXPECT_EQ(v, (std::array<int, 3>{1, 1, 1}));
  EXPECT_TRUE(nearestVoxel(grid, {3.4999, 2.4999, 1.4999}, v));
  EXPECT_EQ(v, (std::array<int, 3>{3, 2, 1}));
  v = {-7, -7, -7};
  EXPECT_FALSE(nearestVoxel(grid, {3.5, 0.0, 0.0}, v));
  EXPECT_FALSE(nearestVoxel(grid, {0.0, -0.5000001, 0.0}, v));
  EXPECT_FALSE(nearestVoxel(grid, {0.0, 0.0, 1.5}, v));
  EXPECT_FALSE(nearestVoxel(grid, {NAN, 0.0, 0.0}, v));
  EXPECT_FALSE(nearestVoxel(grid, {1e300, 0.0, 0.0}, v));
  EXPECT_EQ(v, (std::array<int, 3>{-7, -7, -7}));  // untouched when outside
}

// ---- regionVoxels -----------------------------------------------------------------------------

std::shared_ptr<Volume> makeVolume(const Grid& grid, VoxelType type,
                                   const std::function<float(int, int, int)>& value) {
  auto volume = std::make_shared<Volume>(grid, type);
  for (int k = 0; k < grid.dims[2]; ++k)
    for (int j = 0; j < grid.dims[1]; ++j)
      for (int i = 0; i < grid.dims[0]; ++i)
        volume->setValueAt(volume->index(i, j, k), value(i, j, k));
  return volume;
}

Scene testScene() {
  Scene scene;
  scene.file = "test_scene.json";
  Grid grid;
  grid.dims = {11, 9, 8};
  grid.spacing = {0.8, 1.1, 1.3};
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), glm::dvec3(-4.0, -5.0, -5.0));
  m = glm::rotate(m, 0.3, glm::normalize(glm::dvec3(1.0, 2.0, 0.5)));
  grid.indexToWorld = glm::scale(m, grid.spacing);
  scene.volumes.push_back(
      {"labels", VolumeRole::Labels, {makeVolume(grid, VoxelType::UInt8, [](int i, int j, int k) {
         return float((i + 2 * j + 3 * k) % 7);
       })}});
  scene.volumes.push_back(
      {"ramp", VolumeRole::Field, {makeVolume(grid, VoxelType::Float32, [](int i, int j, int k) {
         return 0.5f * float(i);
       })}});
  scene.volumes.push_back(
      {"diff", VolumeRole::Field, {makeVolume(grid, VoxelType::Int16, [](int i, int j, int k) {
         return float(j - k);
       })}});
  scene.times = {0.0, 1.0};
  return scene;
}

glm::dvec3 voxelCentre(const Grid& grid, int i, int j, int k) {
  return glm::dvec3(grid.indexToWorld * glm::dvec4(i, j, k, 1.0));
}

TEST(RegionVoxels, LabelValueRangeAndRest) {
  const Scene scene = testScene();
  const Grid& grid = scene.grid();
  const auto labels = regionVoxels(scene, LabelRegion{0, {5, 2}}, 0);
  ValueRangeRegion ranges;
  ranges.ranges = {{1, 1.0f, 3.0f}, {2, -1.0f, 1.0f}};
  const auto inRanges = regionVoxels(scene, ranges, 1);
  const auto rest = regionVoxels(scene, RestRegion{}, 0);
  ASSERT_EQ(labels.size(), grid.voxelCount());
  int labelCount = 0, rangeCount = 0;
  for (int k = 0; k < grid.dims[2]; ++k)
    for (int j = 0; j < grid.dims[1]; ++j)
      for (int i = 0; i < grid.dims[0]; ++i) {
        const std::size_t v = linearIndex(grid, i, j, k);
        const int label = (i + 2 * j + 3 * k) % 7;
        EXPECT_EQ(labels[v], label == 2 || label == 5);
        const bool expected = 0.5 * i >= 1.0 && 0.5 * i <= 3.0 && std::abs(j - k) <= 1;
        EXPECT_EQ(inRanges[v], expected);
        EXPECT_EQ(rest[v], 1);
        labelCount += labels[v];
        rangeCount += inRanges[v];
      }
  EXPECT_GT(labelCount, 100);
  EXPECT_GT(rangeCount, 50);
  EXPECT_THROW(regionVoxels(scene, LabelRegion{7, {1}}, 0), InputError);
  EXPECT_THROW(regionVoxels(scene, LabelRegion{0, {1}}, 5), InputError);
}

// regionVoxels answers integer voxels from a table over the type's values and float voxels one
// by one, in parallel slices: both must give the voxel-by-voxel definition (a label is the
// voxel's value rounded half away from zero, |value| < 2e9; a range holds lo <= value <= hi),
// here over every voxel type with values across the whole type (its extremes included),
// negative and large labels, fractional and half-way float values, and fractional bounds.
TEST(RegionVoxels, EveryVoxelTypeGivesTheVoxelByVoxelAnswer) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  Grid grid;
  grid.dims = {23, 17, 9};
  for (VoxelType type :
       {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32}) {
    const double lo = type == VoxelType::Int16     ? -32768.0
                      : type == VoxelType::Float32 ? -70000.0
                                                   : 0.0;
    const double hi = type == VoxelType::UInt8    ? 255.0
                      : type == VoxelType::Int16  ? 32767.0
                      : type == VoxelType::UInt16 ? 65535.0
                                                  : 70000.0;
    // A few values, so that labels and range ends hit voxels; the type's extremes among them.
    std::vector<float> values{float(lo), float(hi)};
    std::uniform_real_distribution<double> anywhere(lo, hi);
    for (int n = 0; n < 10; ++n) {
      double v = std::round(anywhere(rng));
      if (type == VoxelType::Float32) v += n % 3 == 0 ? 0.5 : n % 3 == 1 ? -0.3 : 0.0;
      values.push_back(float(v));
    }
    Scene scene;
    scene.file = "types.json";
    std::uniform_int_distribution<std::size_t> pick(0, values.size() - 1);
    scene.volumes.push_back({"v", VolumeRole::Field, {makeVolume(grid, type, [&](int, int, int) {
                               return values[pick(rng)];
                             })}});
    const Volume& volume = *scene.volumes[0].steps[0];
    LabelRegion labels{0, {}};
    for (int n = 0; n < 4; ++n)
      labels.labels.push_back(int(std::lround(double(values[pick(rng)]))));
    labels.labels.push_back(int(lo) - 1);  // a label no voxel holds
    ValueRangeRegion ranges;
    const float a = values[pick(rng)], b = values[pick(rng)];
    ranges.ranges = {{0, std::min(a, b) - 0.25f, std::max(a, b)}};
    const auto inLabels = regionVoxels(scene, labels, 0);
    const auto inRanges = regionVoxels(scene, ranges, 0);
    std::size_t labelCount = 0, rangeCount = 0, rangeMisses = 0;
    for (std::size_t v = 0; v < grid.voxelCount(); ++v) {
      const float value = volume.valueAt(v);
      const bool label =
          std::fabs(value) < 2.0e9f && std::count(labels.labels.begin(), labels.labels.end(),
                                                  int(std::lround(double(value)))) > 0;
      const bool range = ranges.ranges[0].lo <= value && value <= ranges.ranges[0].hi;
      ASSERT_EQ(inLabels[v] != 0, label)
          << "seed " << seed << " " << voxelTypeName(type) << " voxel " << v << " value " << value;
      ASSERT_EQ(inRanges[v] != 0, range)
          << "seed " << seed << " " << voxelTypeName(type) << " voxel " << v << " value " << value;
      labelCount += label;
      rangeCount += range;
      rangeMisses += !range;
    }
    EXPECT_GT(labelCount, 0u) << voxelTypeName(type);
    EXPECT_GT(rangeCount, 0u) << voxelTypeName(type);
    EXPECT_GT(rangeMisses, 0u) << voxelTypeName(type);
  }
}

// The fast backend's owner volume decides memberships a layer of z slices at a time
// (RegionMembership::decide): every slab must be the whole grid's answer for its slices, for
// labels, conjunctions of ranges over two volumes of different types, the rest and no range.
TEST(RegionMembership, SlabsGiveTheWholeGridsAnswer) {
  const std::uint32_t seed = testSeed();
  std::mt19937 rng(seed);
  Grid grid;
  grid.dims = {13, 11, 19};
  Scene scene;
  scene.file = "slabs.json";
  std::uniform_int_distribution<int> small(0, 9);
  scene.volumes.push_back(
      {"labels", VolumeRole::Field, {makeVolume(grid, VoxelType::Int16, [&](int, int, int) {
         return float(small(rng));
       })}});
  scene.volumes.push_back(
      {"values", VolumeRole::Field, {makeVolume(grid, VoxelType::Float32, [&](int, int, int) {
         return float(small(rng)) * 0.5f;
       })}});
  const std::vector<Region> regions{
      LabelRegion{0, {2, 5, 7}},
      ValueRangeRegion{{{0, 1.5f, 6.0f}, {1, 0.5f, 3.25f}}},
      RestRegion{},
      ValueRangeRegion{},
  };
  const std::size_t slice = std::size_t(grid.dims[0]) * grid.dims[1];
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const VoxelFlags whole = regionVoxels(scene, regions[r], 0);
    const RegionMembership membership(scene, regions[r], 0);
    for (int trial = 0; trial < 20; ++trial) {
      int k0 = std::uniform_int_distribution<int>(0, grid.dims[2] - 1)(rng);
      int k1 = std::uniform_int_distribution<int>(k0 + 1, grid.dims[2])(rng);
      std::vector<std::uint8_t> slab(slice * std::size_t(k1 - k0), 7);
      membership.decide(k0, k1, slab.data());
      for (std::size_t v = 0; v < slab.size(); ++v)
        ASSERT_EQ(slab[v], whole[std::size_t(k0) * slice + v])
            << "seed " << seed << ", region " << r << ", slices " << k0 << ".." << k1 << ", voxel "
            << v;
    }
    if (r < 2) {  // the tests select some voxels, not all
      const auto in = std::count(whole.begin(), whole.end(), std::uint8_t(1));
      EXPECT_GT(in, 0) << r;
      EXPECT_LT(std::size_t(in), whole.size()) << r;
    }
  }
}

TEST(RegionVoxels, MovingProxySphereMatchesTheAnalyticSphere) {
  const Scene scene = testScene();
  const Grid& grid = scene.grid();
  const glm::dvec3 centre(-0.5, 0.5, 0.0);
  const double radius = 3.2, tolerance = 0.02;
  ProxyRegion proxy;
  proxy.mesh = tessellateSphere(centre, radius, tolerance);
  proxy.keyframes = {ProxyKeyframe{0.0, {0, 0, 0}, {0, 0, 0}, {1, 1, 1}},
                     ProxyKeyframe{1.0, {1.5, -1.0, 0.75}, {0, 0, 0}, {1, 1, 1}}};
  for (int step = 0; step < 2; ++step) {
    const glm::dvec3 moved = centre + (step == 1 ? glm::dvec3(1.5, -1.0, 0.75) : glm::dvec3(0.0));
    const auto voxels = regionVoxels(scene, proxy, step);
    int tested = 0, insideCount = 0;
    for (int k = 0; k < grid.dims[2]; ++k)
      for (int j = 0; j < grid.dims[1]; ++j)
        for (int i = 0; i < grid.dims[0]; ++i) {
          const double d = glm::length(voxelCentre(grid, i, j, k) - moved);
          if (d > radius - tolerance - 1e-9 && d < radius + 1e-9) continue;
          ++tested;
          insideCount += d < radius;
          ASSERT_EQ(voxels[linearIndex(grid, i, j, k)], d < radius)
              << "step " << step << " voxel " << i << "," << j << "," << k;
        }
    EXPECT_GT(insideCount, 40);
    EXPECT_GT(tested, 700);
  }
}

TEST(RegionVoxels, ProxyBoxAgreesWithInsideMesh) {
  const Scene scene = testScene();
  const Grid& grid = scene.grid();
  ProxyRegion proxy;
  proxy.mesh = tessellateBox({-3.3, -2.1, -4.05}, {2.2, 3.7, 1.9});
  proxy.keyframes = {ProxyKeyframe{0.0, {0.5, 0, 0}, {10, 20, 30}, {1.0, 1.2, 0.9}}};
  const auto voxels = regionVoxels(scene, proxy, 0);
  const TriangleMesh world = proxy.mesh.transformed(proxy.transformAt(0.0));
  int insideCount = 0;
  for (int k = 0; k < grid.dims[2]; ++k)
    for (int j = 0; j < grid.dims[1]; ++j)
      for (int i = 0; i < grid.dims[0]; ++i) {
        const bool expected = insideMesh(world, voxelCentre(grid, i, j, k));
        insideCount += expected;
        ASSERT_EQ(voxels[linearIndex(grid, i, j, k)], expected) << i << "," << j << "," << k;
      }
  EXPECT_GT(insideCount, 50);
  EXPECT_LT(insideCount, int(grid.voxelCount()) - 50);
}

}  // namespace
}  // namespace idvr
