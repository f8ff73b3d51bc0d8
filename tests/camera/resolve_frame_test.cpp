// resolveFrame: what a frame takes from the scene when the request leaves it, and where its
// errors point.
#include <gtest/gtest.h>

#include "idvr/camera.hpp"
#include "idvr/error.hpp"
#include "idvr/frame.hpp"
#include "idvr/render.hpp"
#include "idvr/scene.hpp"
#include "support/scene_builder.hpp"

namespace idvr {
namespace {

Scene demoScene() {
  Scene scene = *test::uniformSlabScene(4, 0.5f, 0.99);
  scene.file = "demo_scene.json";
  scene.render.width = 40;
  scene.render.height = 30;
  scene.camera.eye = {0, 0, 10};
  scene.camera.target = {0, 0, 0};
  scene.camera.up = {0, 1, 0};
  return scene;
}

// The frame takes the scene's own width and height when the request gives none.
TEST(ResolveFrame, TakesTheScenesWidthAndHeight) {
  const ResolvedFrame frame = resolveFrame(demoScene(), FrameRequest{});
  EXPECT_EQ(frame.width, 40);
  EXPECT_EQ(frame.height, 30);
}

// A camera the request makes unusable is reported against the scene file.
TEST(ResolveFrame, CameraErrorsNameTheSceneFile) {
  FrameRequest request;
  Camera bad = demoScene().camera;
  bad.up = {0, 0, 1};  // parallel to the view
  request.camera = bad;
  try {
    resolveFrame(demoScene(), request);
    FAIL() << "an up vector parallel to the view was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "demo_scene.json");
    EXPECT_EQ(e.field(), "camera/up");
  }
}

}  // namespace
}  // namespace idvr
