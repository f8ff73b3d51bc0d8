// Building scenes in code for tests and benchmarks: volumes from memory, objects, an orthographic
// camera that puts one pixel on each voxel column, and the checks loadScene would make.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "idvr/render.hpp"
#include "idvr/scene.hpp"

namespace idvr::test {

class SceneBuilder {
 public:
  SceneBuilder();

  // Adds a volume and returns its index (the first one sets the grid).
  int addField(const std::string& name, Volume volume);
  int addLabels(const std::string& name, Volume volume);

  // Adds an object before the rest object; returns its index.
  int addLabelObject(const std::string& name, double importance, int labelVolume,
                     std::vector<int> labels, int field, TransferFunction tf);
  int addRangeObject(const std::string& name, double importance, int field, float lo, float hi,
                     TransferFunction tf);
  int addProxyObject(const std::string& name, double importance, TriangleMesh mesh, int field,
                     TransferFunction tf);
  // The rest object (always last); without a call it is invisible.
  void setRest(int field, TransferFunction tf, double importance = 1.0);

  Object& object(int index) { return objects_[index]; }
  Scene& scene() { return scene_; }

  // Orthographic, looking along +z through voxel column (x, y) at pixel (x, y); image = nx x ny.
  void orthographicAlongZ();
  // A perspective orbit view from (azimuth, elevation) at `distanceFactor` x the bounding radius.
  void orbit(double azimuthDegrees, double elevationDegrees, double distanceFactor = 2.5,
             Projection projection = Projection::Perspective);

  // Finishes the scene (appends the rest object, runs validateScene).
  std::shared_ptr<const Scene> build();

 private:
  Scene scene_;
  std::vector<Object> objects_;
  Object rest_;
};

// A transfer function of constant colour whose opacity ramps from 0 at `lo` to `alpha` at `hi`.
TransferFunction rampTf(float lo, float hi, glm::vec3 colour, float alpha);
// Constant colour and opacity for every value.
TransferFunction constantTf(glm::vec3 colour, float alpha);

// An n^3 grid filled by one white rest of opacity `alpha` per sample (sample distance and
// opacity unit distance 1), seen orthographically along z, one pixel per voxel column: every
// ray composites 1 - (1 - alpha)^k after k samples.
std::shared_ptr<const Scene> uniformSlabScene(int n, float alpha, double earlyTermination);

// A focus (importance 10, value range 0.9..1.1) filling z 30..34 of an 8 x 8 x 40 slab phantom,
// the rest a context of opacity 0.5 per unit everywhere, seen orthographically along z at
// Δt = 1/2 with early termination at 0.9: the context in front of the focus is about 60 samples
// deep, and VPImC's occluding part reaches the threshold at its seventh, 1 - 0.5^3.5.
std::shared_ptr<const Scene> contextBeforeFocusSlabScene();

}  // namespace idvr::test
