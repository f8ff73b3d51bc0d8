// Objects that can own nothing (idvr/scene_io.hpp, emptyRegionWarnings): a typo in a label
// number or a value range renders silently as a scene without the object, so the command line
// says so.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "idvr/frame.hpp"
#include "idvr/region_mesh.hpp"
#include "idvr/scene_io.hpp"
#include "json_reader.hpp"

namespace idvr {

using json_input::formatNumber;

namespace {

bool volumesRead(const Scene& scene) {
  return !scene.volumes.empty() &&
         std::all_of(scene.volumes.begin(), scene.volumes.end(),
                     [](const VolumeSeries& v) { return !v.steps.empty(); });
}

// "its values lie in lo..hi" over every step of the volume (finite values only).
std::string valueSpan(const VolumeSeries& series) {
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (const auto& step : series.steps) {
    const auto [stepLo, stepHi] = step->valueRange();
    lo = std::min(lo, stepLo);
    hi = std::max(hi, stepHi);
  }
  return "its values lie in " + formatNumber(lo) + ".." + formatNumber(hi);
}

bool anyVoxel(const Scene& scene, const Region& region) {
  for (int step = 0; step < std::max(1, scene.stepCount()); ++step) {
    const VoxelFlags inside = regionVoxels(scene, region, step);
    if (std::find(inside.begin(), inside.end(), std::uint8_t(1)) != inside.end()) return true;
  }
  return false;
}

// Whether the box of the proxy's mesh, moved to some key (or unmoved), meets the grid's box.
bool proxyMeetsGrid(const Scene& scene, const ProxyRegion& proxy) {
  glm::dvec3 gridLo(std::numeric_limits<double>::infinity()), gridHi(-gridLo);
  for (const glm::dvec3& corner : gridWorldCorners(scene.grid())) {
    gridLo = glm::min(gridLo, corner);
    gridHi = glm::max(gridHi, corner);
  }
  std::vector<double> times{0.0};
  for (const ProxyKeyframe& key : proxy.keyframes) times.push_back(key.time);
  for (const double time : times) {
    const glm::dmat4 m = proxy.transformAt(time);
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
    for (const glm::dvec3& v : proxy.mesh.vertices) {
      const glm::dvec3 w(m * glm::dvec4(v, 1.0));
      lo = glm::min(lo, w);
      hi = glm::max(hi, w);
    }
    if (glm::all(glm::lessThanEqual(lo, gridHi)) && glm::all(glm::lessThanEqual(gridLo, hi)))
      return true;
  }
  return false;
}

// Which of `labels` occur in some step of the series.
std::vector<bool> labelsPresent(const VolumeSeries& series, const std::vector<int>& labels) {
  std::vector<int> sorted = labels;
  std::sort(sorted.begin(), sorted.end());
  std::vector<bool> seen(sorted.size(), false);
  std::size_t found = 0;
  for (const auto& step : series.steps)
    for (std::size_t v = 0; v < step->grid().voxelCount() && found < sorted.size(); ++v) {
      const float value = step->valueAt(v);
      const auto at = std::lower_bound(sorted.begin(), sorted.end(), int(value));
      if (at == sorted.end() || float(*at) != value) continue;
      const auto i = std::size_t(at - sorted.begin());
      if (!seen[i]) ++found;
      seen[i] = true;
    }
  std::vector<bool> present;
  for (const int label : labels)
    present.push_back(
        seen[std::size_t(std::lower_bound(sorted.begin(), sorted.end(), label) - sorted.begin())]);
  return present;
}

std::string joined(const std::vector<int>& values) {
  std::string out;
  for (const int v : values) out += (out.empty() ? "" : ", ") + std::to_string(v);
  return out;
}

}  // namespace

std::vector<std::string> emptyRegionWarnings(const Scene& scene) {
  std::vector<std::string> warnings;
  if (!volumesRead(scene)) return warnings;
  const std::string file = scene.file.string();
  for (std::size_t o = 0; o < scene.objects.size(); ++o) {
    const Object& object = scene.objects[o];
    const std::string where = "/objects/" + std::to_string(o) + "/region";
    const std::string who = "object '" + object.name + "' ";
    const std::string after = "; it renders as if it were not in the scene";
    if (const auto* labels = std::get_if<LabelRegion>(&object.region)) {
      const VolumeSeries& series = scene.volumes[std::size_t(labels->volume)];
      if (anyVoxel(scene, object.region)) {
        // Some of its labels may still be typos: [37, 38, 200] renders 37 and 38 only.
        if (labels->labels.size() < 2) continue;
        const std::vector<bool> present = labelsPresent(series, labels->labels);
        std::vector<int> absent;
        for (std::size_t i = 0; i < present.size(); ++i)
          if (!present[i]) absent.push_back(labels->labels[i]);
        if (absent.empty()) continue;
        warnings.push_back(file + ": " + where + "/labels/values: " + who +
                           (absent.size() == 1 ? "has label " : "has labels ") + joined(absent) +
                           ", which" + (absent.size() == 1 ? " occurs" : " occur") +
                           " nowhere in volume '" + series.name + "' (" + valueSpan(series) +
                           "); it is only its other labels");
        continue;
      }
      warnings.push_back(
          file + ": " + where + "/labels/values: " + who +
          "has no voxels: " + (labels->labels.size() == 1 ? "label " : "labels ") +
          joined(labels->labels) + (labels->labels.size() == 1 ? " occurs" : " occur") +
          " nowhere in volume '" + series.name + "' (" + valueSpan(series) + ")" + after);
    } else if (const auto* ranges = std::get_if<ValueRangeRegion>(&object.region)) {
      if (anyVoxel(scene, object.region)) continue;
      std::string spans;
      for (const ValueRange& range : ranges->ranges) {
        const VolumeSeries& series = scene.volumes[std::size_t(range.volume)];
        spans += std::string(spans.empty() ? "" : "; ") + "'" + series.name + "' " +
                 formatNumber(range.lo) + ".." + formatNumber(range.hi) + ": " + valueSpan(series);
      }
      warnings.push_back(file + ": " + where + "/value_range: " + who +
                         "has no voxels: no voxel meets " +
                         (ranges->ranges.size() == 1 ? "its range" : "all its ranges") + " (" +
                         spans + ")" + after);
    } else if (const auto* proxy = std::get_if<ProxyRegion>(&object.region)) {
      if (proxy->mesh.vertices.empty() || proxyMeetsGrid(scene, *proxy)) continue;
      warnings.push_back(file + ": " + where + "/proxy: " + who + "(" + proxy->description +
                         ") lies outside the volume's box at every keyframe" + after);
    }
  }
  return warnings;
}

}  // namespace idvr
