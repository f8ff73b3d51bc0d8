// Time-varying scenes (docs/model.md section 10): the frame's time picks the volume step, and
// proxies follow their keyframes (the cylinder that follows the hurricane eye, paper Fig. 14).
#include <gtest/gtest.h>

#include "idvr/phantom.hpp"
#include "idvr/reference/renderer.hpp"
#include "support/scene_builder.hpp"

namespace idvr {
namespace {

double coverageCentroidX(const RenderResult& r, const std::string& object) {
  for (const Channel& c : r.aovs) {
    if (c.name != "footprint." + object + ".coverage") continue;
    double sum = 0.0, weight = 0.0;
    for (int y = 0; y < c.height; ++y)
      for (int x = 0; x < c.width; ++x) {
        sum += x * c.at(x, y);
        weight += c.at(x, y);
      }
    return weight > 0 ? sum / weight : -1.0;
  }
  return -1.0;
}

TEST(ReferenceTime, StepsAndKeyframesFollowTheFrameTime) {
  const int n = 24, steps = 4;
  const SwirlPhantom swirl = makeSwirlPhantom(n, steps);
  test::SceneBuilder b;
  const int field = b.addField("pressure", swirl.pressure[0]);
  auto& series = b.scene().volumes[field];
  for (int s = 1; s < steps; ++s)
    series.steps.push_back(std::make_shared<const Volume>(swirl.pressure[s]));
  b.scene().times = {0.0, 1.0, 2.0, 3.0};
  const double radius = 3.0;
  const int eye =
      b.addProxyObject("eye", 10.0, tessellateCylinder({0, 0, -1}, {0, 0, n}, radius, 0.01), field,
                       test::constantTf(glm::vec3(0.2f, 0.4f, 1.0f), 0.5f));
  // The cylinder moves from x = 6 at t = 0 to x = 18 at t = 3.
  auto& proxy = std::get<ProxyRegion>(b.object(eye).region);
  proxy.keyframes = {{0.0, {6, n / 2.0, 0}, {0, 0, 0}, {1, 1, 1}},
                     {3.0, {18, n / 2.0, 0}, {0, 0, 0}, {1, 1, 1}}};
  b.setRest(field, test::rampTf(-1.0f, 0.0f, glm::vec3(1.0f), 0.05f));
  b.orthographicAlongZ();
  auto scene = b.build();
  auto renderer = reference::makeRenderer(scene);
  std::vector<double> centroids;
  std::vector<Image> images;
  for (double t : {0.0, 1.5, 3.0, 7.0}) {
    FrameRequest request;
    request.time = t;
    request.auxiliaryOutputs = true;
    const RenderResult r = renderer->render(request);
    centroids.push_back(coverageCentroidX(r, "eye"));
    images.push_back(r.image);
  }
  EXPECT_NEAR(centroids[0], 6.0, 0.5);
  EXPECT_NEAR(centroids[1], 12.0, 0.5);
  EXPECT_NEAR(centroids[2], 18.0, 0.5);
  EXPECT_NEAR(centroids[3], 18.0, 0.5) << "clamped after the last key";
  // Different steps render different pressure fields.
  EXPECT_NE(images[0].pixels(), images[2].pixels());
  EXPECT_EQ(scene->stepAt(1.5), 1);
  EXPECT_EQ(scene->stepAt(7.0), 3);
}

}  // namespace
}  // namespace idvr
