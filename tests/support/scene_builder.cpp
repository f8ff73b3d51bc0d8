#include "support/scene_builder.hpp"

#include "idvr/frame.hpp"
#include "idvr/phantom.hpp"
#include "idvr/scene_io.hpp"

namespace idvr::test {

SceneBuilder::SceneBuilder() {
  scene_.file = "test-scene";
  scene_.times = {0.0};
  scene_.lights = {Light{}};
  rest_.name = "rest";
  rest_.importance = 1.0;
  rest_.region = RestRegion{};
}

int SceneBuilder::addField(const std::string& name, Volume volume) {
  return scene_.addVolume(name, std::move(volume), VolumeRole::Field);
}
int SceneBuilder::addLabels(const std::string& name, Volume volume) {
  return scene_.addVolume(name, std::move(volume), VolumeRole::Labels);
}

int SceneBuilder::addLabelObject(const std::string& name, double importance, int labelVolume,
                                 std::vector<int> labels, int field, TransferFunction tf) {
  Object o;
  o.name = name;
  o.importance = importance;
  o.region = LabelRegion{labelVolume, std::move(labels)};
  o.appearance.field = field;
  o.appearance.transferFunction = std::move(tf);
  objects_.push_back(std::move(o));
  return int(objects_.size()) - 1;
}

int SceneBuilder::addRangeObject(const std::string& name, double importance, int field, float lo,
                                 float hi, TransferFunction tf) {
  Object o;
  o.name = name;
  o.importance = importance;
  o.region = ValueRangeRegion{{ValueRange{field, lo, hi}}};
  o.appearance.field = field;
  o.appearance.transferFunction = std::move(tf);
  objects_.push_back(std::move(o));
  return int(objects_.size()) - 1;
}

int SceneBuilder::addProxyObject(const std::string& name, double importance, TriangleMesh mesh,
                                 int field, TransferFunction tf) {
  Object o;
  o.name = name;
  o.importance = importance;
  ProxyRegion proxy;
  proxy.mesh = std::move(mesh);
  proxy.description = "test proxy";
  o.region = std::move(proxy);
  o.appearance.field = field;
  o.appearance.transferFunction = std::move(tf);
  objects_.push_back(std::move(o));
  return int(objects_.size()) - 1;
}

void SceneBuilder::setRest(int field, TransferFunction tf, double importance) {
  rest_.appearance.field = field;
  rest_.appearance.transferFunction = std::move(tf);
  rest_.importance = importance;
}

void SceneBuilder::orthographicAlongZ() {
  const Grid& g = scene_.grid();
  const glm::dvec3 centre = gridCentre(g);
  Camera cam;
  cam.projection = Projection::Orthographic;
  cam.eye = centre - glm::dvec3(0.0, 0.0, g.dims[2] * g.spacing.z * 2.0);
  cam.target = centre;
  cam.up = glm::dvec3(0.0, -1.0, 0.0);
  cam.orthoHeight = g.dims[1] * g.spacing.y;
  scene_.camera = cam;
  scene_.render.width = g.dims[0];
  scene_.render.height = g.dims[1];
}

void SceneBuilder::orbit(double azimuthDegrees, double elevationDegrees, double distanceFactor,
                         Projection projection) {
  const Grid& g = scene_.grid();
  const double radius = gridBoundingRadius(g);
  scene_.camera =
      orbitCamera(gridCentre(g), distanceFactor * radius, azimuthDegrees, elevationDegrees,
                  scene_.orbit.up, scene_.orbit.front, projection, 30.0, 2.2 * radius);
}

std::shared_ptr<const Scene> SceneBuilder::build() {
  Scene scene = scene_;
  scene.objects = objects_;
  scene.objects.push_back(rest_);
  validateScene(scene);
  return std::make_shared<const Scene>(std::move(scene));
}

TransferFunction rampTf(float lo, float hi, glm::vec3 colour, float alpha) {
  return TransferFunction({{lo, glm::vec4(colour, 0.0f)}, {hi, glm::vec4(colour, alpha)}});
}

TransferFunction constantTf(glm::vec3 colour, float alpha) {
  return TransferFunction({{0.0f, glm::vec4(colour, alpha)}});
}

std::shared_ptr<const Scene> contextBeforeFocusSlabScene() {
  SceneBuilder b;
  const int field = b.addField("field", makeSlabPhantom(8, 8, 40, 30, 34));
  b.addRangeObject("focus", 10.0, field, 0.9f, 1.1f, constantTf(glm::vec3(1.0f, 0.8f, 0.2f), 0.8f));
  b.setRest(field, constantTf(glm::vec3(0.5f), 0.5f));
  b.orthographicAlongZ();
  b.scene().render.sampleDistance = 0.5;
  b.scene().render.opacityUnitDistance = 1.0;
  b.scene().render.earlyTermination = 0.9;
  return b.build();
}

std::shared_ptr<const Scene> uniformSlabScene(int n, float alpha, double earlyTermination) {
  SceneBuilder b;
  const int field = b.addField("slab", makeSlabPhantom(n, n, n, 0, n - 1));
  b.setRest(field, constantTf(glm::vec3(1.0f), alpha));
  b.orthographicAlongZ();
  b.scene().render.earlyTermination = earlyTermination;
  b.scene().render.sampleDistance = 1.0;
  b.scene().render.opacityUnitDistance = 1.0;
  return b.build();
}

}  // namespace idvr::test
