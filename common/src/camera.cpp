#include "idvr/camera.hpp"

#include <cmath>

#include <glm/gtc/constants.hpp>

#include "idvr/error.hpp"

namespace idvr {

namespace {
// Below this |cos(elevation)| (within about 0.06 degrees of a pole) an orbit's up vector turns
// with the azimuth; Camera::validate refuses an up within 1e-6 of the view direction.
constexpr double kPoleCosine = 1e-3;

bool finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}
}  // namespace

void Camera::validate() const {
  if (!finite(eye) || !finite(target) || !finite(up))
    throw InputError("", "camera", "eye, target and up must be finite");
  const glm::dvec3 view = target - eye;
  // Beyond about 1e154 the squared length overflows, and the view direction with it.
  if (!std::isfinite(glm::length(view)))
    throw InputError("", "camera", "eye and target are too far apart for double precision");
  if (glm::length(view) < 1e-12) throw InputError("", "camera", "eye and target coincide");
  if (glm::length(up) < 1e-12) throw InputError("", "camera/up", "up vector is zero");
  const double sine = glm::length(glm::cross(glm::normalize(view), glm::normalize(up)));
  if (sine < 1e-6) throw InputError("", "camera/up", "up vector is parallel to the view direction");
  if (projection == Projection::Perspective && !(fovYDegrees > 0.0 && fovYDegrees < 180.0))
    throw InputError("", "camera/fov", "field of view must be in (0, 180) degrees");
  if (projection == Projection::Orthographic && !(orthoHeight > 0.0 && std::isfinite(orthoHeight)))
    throw InputError("", "camera/height", "orthographic height must be positive");
}

glm::dvec3 Camera::forward() const { return glm::normalize(target - eye); }
glm::dvec3 Camera::right() const { return glm::normalize(glm::cross(forward(), up)); }
glm::dvec3 Camera::trueUp() const { return glm::cross(right(), forward()); }

Ray Camera::ray(int x, int y, int width, int height) const {
  return rayThrough(x + 0.5, y + 0.5, width, height);
}

Ray Camera::rayThrough(double px, double py, int width, int height) const {
  return PixelRays(*this, width, height).through(px, py);
}

PixelRays::PixelRays(const Camera& camera, int width, int height)
    : projection_(camera.projection),
      eye_(camera.eye),
      forward_(camera.forward()),
      right_(camera.right()),
      up_(camera.trueUp()),
      width_(width),
      height_(height),
      aspect_(double(width) / double(height)),
      halfHeight_(camera.projection == Projection::Perspective
                      ? std::tan(glm::radians(camera.fovYDegrees) * 0.5)
                      : camera.orthoHeight * 0.5) {}

Ray PixelRays::through(double px, double py) const {
  // Normalised device coordinates in [-1, 1], y up.
  const double ndcX = 2.0 * px / width_ - 1.0;
  const double ndcY = 1.0 - 2.0 * py / height_;
  if (projection_ == Projection::Perspective) {
    const glm::dvec3 dir =
        forward_ + (ndcX * halfHeight_ * aspect_) * right_ + (ndcY * halfHeight_) * up_;
    return {eye_, glm::normalize(dir)};
  }
  return {eye_ + (ndcX * halfHeight_ * aspect_) * right_ + (ndcY * halfHeight_) * up_, forward_};
}

Camera orbitCamera(const glm::dvec3& centre, double distance, double azimuthDegrees,
                   double elevationDegrees, const glm::dvec3& up, const glm::dvec3& front,
                   Projection projection, double fovYDegrees, double orthoHeight) {
  const glm::dvec3 z = glm::normalize(up);
  // The front axis made orthogonal to up, so azimuth 0 is well defined for any front.
  const glm::dvec3 x = glm::normalize(front - glm::dot(front, z) * z);
  const glm::dvec3 y = glm::cross(z, x);
  const double az = glm::radians(azimuthDegrees), el = glm::radians(elevationDegrees);
  const glm::dvec3 offset =
      distance * (std::cos(el) * (std::cos(az) * x + std::sin(az) * y) + std::sin(el) * z);
  Camera camera;
  camera.projection = projection;
  camera.eye = centre + offset;
  camera.target = centre;
  // Near the poles the world up is (nearly) parallel to the view. There the up vector is the
  // direction in which the elevation grows, cos(el) z - sin(el) h for the horizontal direction
  // h of the azimuth: it is orthogonal to the view at every elevation, and it is the image's up
  // that z would give just off the pole, so the view turns smoothly into and out of it. Away
  // from the poles, z itself (the same image's up, without the rounding of the other form).
  const glm::dvec3 horizontal = std::cos(az) * x + std::sin(az) * y;
  camera.up = std::abs(std::cos(el)) < kPoleCosine
                  ? glm::normalize(std::cos(el) * z - std::sin(el) * horizontal)
                  : z;
  camera.fovYDegrees = fovYDegrees;
  camera.orthoHeight = orthoHeight;
  return camera;
}

}  // namespace idvr
