// Cameras: the ray of every pixel (docs/model.md section 2), orbit placement, validation.
#include <gtest/gtest.h>

#include <cmath>

#include "idvr/camera.hpp"
#include "idvr/error.hpp"
#include "idvr/frame.hpp"

namespace idvr {
namespace {

void expectNear(const glm::dvec3& a, const glm::dvec3& b, double tol = 1e-12) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

TEST(Camera, PerspectiveRaysGoThroughPixelCentres) {
  Camera cam;
  cam.eye = {0, 0, 10};
  cam.target = {0, 0, 0};
  cam.up = {0, 1, 0};
  cam.fovYDegrees = 90.0;  // tan(45°) = 1: the image plane at distance 1 spans [-1, 1]
  // A 2x2 image: pixel (0, 0) is the top left, its centre at ndc (-0.5, +0.5).
  const Ray r = cam.ray(0, 0, 2, 2);
  expectNear(r.origin, cam.eye);
  expectNear(r.direction, glm::normalize(glm::dvec3(-0.5, 0.5, -1.0)));
  // Wide image: x is scaled by the aspect ratio, y is not.
  const Ray wide = cam.ray(3, 0, 4, 2);  // ndc x = 0.75, aspect 2
  expectNear(wide.direction, glm::normalize(glm::dvec3(1.5, 0.5, -1.0)));
  EXPECT_NEAR(glm::length(wide.direction), 1.0, 1e-12);
}

TEST(Camera, OrthographicRaysAreParallelAndSpanTheHeight) {
  Camera cam;
  cam.projection = Projection::Orthographic;
  cam.eye = {5, 0, 0};
  cam.target = {0, 0, 0};
  cam.up = {0, 0, 1};
  cam.orthoHeight = 4.0;
  const Ray a = cam.ray(0, 0, 4, 4), b = cam.ray(3, 3, 4, 4);
  expectNear(a.direction, {-1, 0, 0});
  expectNear(b.direction, {-1, 0, 0});
  // right = forward x up = (-1,0,0) x (0,0,1) = (0,1,0); pixel (0,0) centre at ndc (-0.75, 0.75).
  expectNear(a.origin, {5, -1.5, 1.5});
  expectNear(b.origin, {5, 1.5, -1.5});
}

TEST(Camera, OrbitPlacesTheEyeOnTheSphere) {
  const glm::dvec3 centre(1, 2, 3), up(0, 0, 1), front(0, -1, 0);
  const Camera c0 = orbitCamera(centre, 10, 0, 0, up, front, Projection::Perspective, 30, 1);
  expectNear(c0.eye, centre + glm::dvec3(0, -10, 0));
  expectNear(c0.target, centre);
  // Azimuth 90 turns counter-clockwise about up: front (0,-1,0) goes to (1,0,0).
  const Camera c90 = orbitCamera(centre, 10, 90, 0, up, front, Projection::Perspective, 30, 1);
  expectNear(c90.eye, centre + glm::dvec3(10, 0, 0), 1e-9);
  const Camera lifted = orbitCamera(centre, 10, 0, 30, up, front, Projection::Perspective, 30, 1);
  expectNear(lifted.eye, centre + glm::dvec3(0, -10 * std::cos(M_PI / 6), 10 * std::sin(M_PI / 6)),
             1e-9);
  // Straight above, the world up is parallel to the view; the camera must still be valid.
  const Camera pole = orbitCamera(centre, 10, 0, 90, up, front, Projection::Perspective, 30, 1);
  EXPECT_NO_THROW(pole.validate());
}

TEST(Camera, OrbitsNearThePolesTurnSmoothly) {
  const glm::dvec3 centre(1, 2, 3), up(0, 0, 1), front(0, -1, 0);
  auto orbit = [&](double azimuth, double elevation) {
    return orbitCamera(centre, 10, azimuth, elevation, up, front, Projection::Perspective, 30, 1);
  };
  for (const double azimuth : {0.0, 35.0, 200.0})
    for (const double elevation : {89.99999, -89.99999, 89.9999, 90.001, -90.001, 270.0}) {
      SCOPED_TRACE("azimuth " + std::to_string(azimuth) + ", elevation " +
                   std::to_string(elevation));
      const Camera c = orbit(azimuth, elevation);
      EXPECT_NO_THROW(c.validate());
      EXPECT_NEAR(glm::length(c.eye - centre), 10.0, 1e-9);
    }
  // Just off the pole, the image's up is the one the world up gives a little further off it.
  for (const double azimuth : {0.0, 35.0, 200.0}) {
    const glm::dvec3 far = orbit(azimuth, 89.9).trueUp(), near = orbit(azimuth, 89.99999).trueUp(),
                     pole = orbit(azimuth, 90.0).trueUp();
    expectNear(near, far, 2e-3);
    expectNear(near, pole, 1e-6);
    expectNear(orbit(azimuth, 270.0).trueUp(), orbit(azimuth, -90.0).trueUp(), 1e-9);
  }
}

TEST(Camera, DegenerateCamerasAreRejected) {
  Camera cam;
  cam.eye = cam.target = {1, 1, 1};
  EXPECT_THROW(cam.validate(), InputError);
  cam.target = {0, 0, 0};
  cam.up = glm::normalize(cam.target - cam.eye);
  try {
    cam.validate();
    FAIL() << "up parallel to the view was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("parallel"), std::string::npos) << e.what();
    EXPECT_EQ(e.field(), "camera/up");
  }
  cam.up = {0, 1, 0};
  // Far enough that the view's squared length overflows: not "parallel", not "coincide".
  cam.eye = {1e300, 0, 0};
  try {
    cam.validate();
    FAIL() << "an eye at 1e300 was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("too far apart"), std::string::npos) << e.what();
    EXPECT_EQ(e.field(), "camera");
  }
  cam.eye = {1, 1, 1};
  cam.fovYDegrees = 180.0;
  EXPECT_THROW(cam.validate(), InputError);
  cam.fovYDegrees = 30.0;
  cam.projection = Projection::Orthographic;
  cam.orthoHeight = 0.0;
  EXPECT_THROW(cam.validate(), InputError);
  cam.orthoHeight = 1.0;
  EXPECT_NO_THROW(cam.validate());
}

TEST(Camera, GridCentreAndRadiusFollowTheTransform) {
  Grid g;
  g.dims = {11, 21, 5};
  g.indexToWorld = glm::dmat4(1.0);
  g.indexToWorld[0][0] = 2.0;  // spacing 2 along x
  g.indexToWorld[3] = glm::dvec4(100, 0, 0, 1);
  expectNear(gridCentre(g), {110, 10, 2});
  // Half-diagonal of the box [-0.5, n-0.5] scaled: (11*2/2, 21/2, 5/2).
  EXPECT_NEAR(gridBoundingRadius(g), std::sqrt(11.0 * 11 + 10.5 * 10.5 + 2.5 * 2.5), 1e-9);
}

}  // namespace
}  // namespace idvr
