// Pinhole (perspective) and orthographic cameras. Pixel (x, y) with y = 0 at the top is sampled
// at its centre; see docs/model.md for the exact ray of every pixel.
#pragma once

#include <glm/glm.hpp>

namespace idvr {

enum class Projection { Perspective, Orthographic };

struct Ray {
  glm::dvec3 origin;
  glm::dvec3 direction;  // unit length
};

struct Camera {
  Projection projection = Projection::Perspective;
  glm::dvec3 eye{0.0, 0.0, 1.0};
  glm::dvec3 target{0.0};
  glm::dvec3 up{0.0, 1.0, 0.0};
  double fovYDegrees = 30.0;  // perspective: full vertical field of view
  double orthoHeight = 1.0;   // orthographic: world height of the image

  // Throws InputError (field "camera") for eye == target, up parallel to the view direction,
  // fov outside (0, 180) or a non-positive orthographic height.
  void validate() const;

  glm::dvec3 forward() const;  // unit, eye -> target
  glm::dvec3 right() const;    // unit
  glm::dvec3 trueUp() const;   // unit, orthogonal to forward and right

  // The ray through the centre of pixel (x, y) of a width x height image. Perspective rays
  // start at the eye; orthographic rays start on the plane through the eye orthogonal to the
  // view direction. The sample lattice along every ray is anchored at its origin (t = 0).
  Ray ray(int x, int y, int width, int height) const;
  // The same for a continuous image position (pixel centres at x + 0.5).
  Ray rayThrough(double px, double py, int width, int height) const;
};

// The rays of the pixels of a width x height image, with the camera's basis computed once (the
// same arithmetic as Camera::ray, which uses it).
class PixelRays {
 public:
  PixelRays(const Camera& camera, int width, int height);
  Ray through(double px, double py) const;
  Ray operator()(int x, int y) const { return through(x + 0.5, y + 0.5); }

 private:
  Projection projection_;
  glm::dvec3 eye_, forward_, right_, up_;
  int width_, height_;
  double aspect_, halfHeight_;
};

// A camera on a sphere around `centre`, looking at it: at azimuth 0 and elevation 0 the eye is at
// centre + distance * front; azimuth turns the eye counter-clockwise about `up` (right-handed),
// elevation lifts it towards `up`; both in degrees. The camera's up vector is `up`.
Camera orbitCamera(const glm::dvec3& centre, double distance, double azimuthDegrees,
                   double elevationDegrees, const glm::dvec3& up, const glm::dvec3& front,
                   Projection projection, double fovYDegrees, double orthoHeight);

}  // namespace idvr
