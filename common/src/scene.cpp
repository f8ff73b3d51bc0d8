#include "idvr/scene.hpp"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace idvr {

namespace {

struct ModeName {
  CompositingMode mode;
  const char* name;
};
constexpr ModeName kModeNames[] = {
    {CompositingMode::Dvr, "dvr"},
    {CompositingMode::MimpCylindrical, "mimp-cylindrical"},
    {CompositingMode::MimpConical, "mimp-conical"},
    {CompositingMode::AimcImage, "aimc-image"},
    {CompositingMode::AimcObject, "aimc-object"},
    {CompositingMode::Vpimc, "vpimc"},
};

double smallestSpacing(const Scene& scene) {
  const glm::dvec3 s = scene.grid().spacing;
  return std::min({std::abs(s.x), std::abs(s.y), std::abs(s.z)});
}

}  // namespace

const char* compositingModeName(CompositingMode mode) {
  for (const ModeName& m : kModeNames)
    if (m.mode == mode) return m.name;
  return "unknown";
}

std::optional<CompositingMode> parseCompositingMode(const std::string& name) {
  for (const ModeName& m : kModeNames)
    if (name == m.name) return m.mode;
  return std::nullopt;
}

glm::dmat4 ProxyRegion::transformAt(double time) const {
  if (keyframes.empty()) return glm::dmat4(1.0);
  ProxyKeyframe key = keyframes.front();
  if (time >= keyframes.back().time) {
    key = keyframes.back();
  } else if (time > keyframes.front().time) {
    const auto upper =
        std::upper_bound(keyframes.begin(), keyframes.end(), time,
                         [](double t, const ProxyKeyframe& k) { return t < k.time; });
    const ProxyKeyframe& a = *(upper - 1);
    const ProxyKeyframe& b = *upper;
    const double t = (time - a.time) / (b.time - a.time);
    key.time = time;
    key.translate = glm::mix(a.translate, b.translate, t);
    key.rotateDegrees = glm::mix(a.rotateDegrees, b.rotateDegrees, t);
    key.scale = glm::mix(a.scale, b.scale, t);
  }
  // Scale first, then rotate about x, y, z in that order, then translate: T * Rz * Ry * Rx * S.
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), key.translate);
  m = glm::rotate(m, glm::radians(key.rotateDegrees.z), glm::dvec3(0, 0, 1));
  m = glm::rotate(m, glm::radians(key.rotateDegrees.y), glm::dvec3(0, 1, 0));
  m = glm::rotate(m, glm::radians(key.rotateDegrees.x), glm::dvec3(1, 0, 0));
  return glm::scale(m, key.scale);
}

int Scene::stepAt(double time) const {
  if (times.empty()) return 0;
  const auto upper = std::upper_bound(times.begin(), times.end(), time);
  if (upper == times.begin()) return 0;
  return int(upper - times.begin()) - 1;
}

double Scene::effectiveSampleDistance() const {
  return render.sampleDistance > 0.0 ? render.sampleDistance : 0.5 * smallestSpacing(*this);
}

double Scene::effectiveOpacityUnitDistance() const {
  return render.opacityUnitDistance > 0.0 ? render.opacityUnitDistance : smallestSpacing(*this);
}

int Scene::findObject(const std::string& name) const {
  for (std::size_t i = 0; i < objects.size(); ++i)
    if (objects[i].name == name) return int(i);
  return -1;
}

std::vector<int> Scene::ownershipOrder() const {
  std::vector<int> order(objects.size());
  for (std::size_t o = 0; o < order.size(); ++o) order[o] = int(o);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const Object &x = objects[std::size_t(a)], &y = objects[std::size_t(b)];
    if (x.isRest() != y.isRest()) return y.isRest();
    return x.importance > y.importance;
  });
  return order;
}

int Scene::addVolume(const std::string& name, Volume volume, VolumeRole role) {
  VolumeSeries series;
  series.name = name;
  series.role = role;
  series.steps.push_back(std::make_shared<const Volume>(std::move(volume)));
  volumes.push_back(std::move(series));
  return int(volumes.size()) - 1;
}

}  // namespace idvr
