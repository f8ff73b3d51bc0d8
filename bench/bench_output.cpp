// idvr_bench_output: writing a rendered frame, as `idvr render` does after every frame of a
// turntable or a time sequence (docs/cli.md): write/format:<png|exr>/scene:<s>/size:<px>. The
// frame is the fast backend's image of the scene's own view and mode, rendered once before the
// timing; each iteration writes it through writeImage, as the CLI does (PNG by libpng on one
// thread, EXR by OpenEXR on its thread pool). A binary of its own, so that OpenEXR stays out of
// idvr_bench, whose peak memory counts every library loaded. TIFF, which loads the OpenImageIO
// module, is left out.
#include <unistd.h>

#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>
#include <system_error>

#include "bench_scenes.hpp"
#include "idvr/fast/renderer.hpp"
#include "idvr/frame.hpp"
#include "idvr/image.hpp"

namespace idvr::bench {
namespace {

namespace fs = std::filesystem;

void writeFrames(benchmark::State& state, const std::string& sceneName, const std::string& format,
                 int size) {
  std::shared_ptr<const Scene> scene;
  RenderResult frame;
  try {
    scene = benchScene(sceneName);
    FrameRequest request;
    request.width = request.height = size;
    frame = fast::makeRenderer(scene)->render(request);
  } catch (const std::exception& e) {
    state.SkipWithError((std::string("scene unavailable: ") + e.what()).c_str());
    return;
  }
  // One file per process, so that two runs at once do not share it.
  const fs::path path =
      fs::temp_directory_path() / ("idvr_bench_write_" + std::to_string(getpid()) + "." + format);
  try {
    for (auto _ : state) writeImage(path, frame.image, scene->render.background);
  } catch (const std::exception& e) {
    state.SkipWithError((std::string("write failed: ") + e.what()).c_str());
  }
  std::error_code ec;
  const auto bytes = fs::file_size(path, ec);
  state.counters["file_KiB"] = ec ? 0.0 : double(bytes) / 1024.0;
  fs::remove(path, ec);
}

[[maybe_unused]] const bool kRegistered = [] {
  for (const char* scene : {"ct-head", "engine"})
    for (const char* format : {"png", "exr"})
      for (int size : {512, 1024}) {
        const std::string name = std::string("write/format:") + format + "/scene:" + scene +
                                 "/size:" + std::to_string(size);
        benchmark::RegisterBenchmark(
            name.c_str(), [scene = std::string(scene), format = std::string(format), size](
                              benchmark::State& state) { writeFrames(state, scene, format, size); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
      }
  return true;
}();

}  // namespace
}  // namespace idvr::bench
