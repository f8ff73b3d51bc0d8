// Frame benchmarks of both backends. Every run is named by key:value parts so that
// scripts/bench-report.sh can select and tabulate them:
//   render/scene:<s>/backend:<b>/mode:<m>/scheme:<x>/size:<px>/view:<az|scene>/threads:<t>/opt:<o>
// scheme "scene" keeps each object's own sparseness; otherwise every object gets that scheme.
// opt "dense": fast backend without empty-space skipping and with early termination at 1.
// opt "no-hulls": fast backend whose footprint pass is not bounded by the Embree hulls of the
// voxel regions (FastOptions::embreeRegionHulls = false), for the A/B in docs/performance.md.
// opt "no-clip": fast backend whose render walks are not clipped to the live region
// (FastOptions::liveRegionClip = false), for the same kind of A/B (docs/fast.md, "Live cells").
// opt "no-sample-skip": fast backend without the per-trilinear-cell test inside contributing
// macrocells (FastOptions::sampleSkipping = false), the A/B of docs/fast.md ("Sample skipping").
// opt "kernel-twice": fast backend whose SIMD kernel runs twice on every batch
// (FastOptions::kernelPasses = 2): the frame's extra time is what the kernel costs, which
// docs/performance.md sets against the time each target leaves for a whole frame.
// Besides: threads/scene:<s>/backend:fast/mode:<m>/scheme:scene/size:512/view:scene, rounds of a
// 1-thread frame pinned to each CPU and a 2-thread frame (runThreadRounds), and the roofline.
#include <sched.h>
#include <sys/resource.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_scenes.hpp"
#include "idvr/error.hpp"
#include "idvr/fast/renderer.hpp"
#include "idvr/frame.hpp"
#include "idvr/reference/renderer.hpp"

namespace idvr::bench {
namespace {

struct RunSpec {
  std::string scene;
  std::string backend;  // fast | reference
  CompositingMode mode = CompositingMode::Dvr;
  std::string scheme = "scene";
  int size = 512;
  int azimuth = -1;  // -1: the scene's camera
  int threads = 2;
  bool dense = false;
  bool noHulls = false;
  bool noClip = false;
  bool noSampleSkip = false;
  bool kernelTwice = false;

  std::string name() const {
    return "render/scene:" + scene + "/backend:" + backend + "/mode:" + compositingModeName(mode) +
           "/scheme:" + scheme + "/size:" + std::to_string(size) +
           "/view:" + (azimuth < 0 ? std::string("scene") : std::to_string(azimuth)) +
           "/threads:" + std::to_string(threads) + "/opt:" +
           (dense          ? "dense"
            : noHulls      ? "no-hulls"
            : noClip       ? "no-clip"
            : noSampleSkip ? "no-sample-skip"
            : kernelTwice  ? "kernel-twice"
                           : "default");
  }
};

// The high-water mark before any scene is loaded: the executable and its libraries (ITK,
// Embree, TBB; OpenImageIO's module is not loaded, and OpenEXR is not linked, as this binary writes
// no image: idvr_bench_output does), which the peak-memory target's 64 MiB allowance is meant to
// cover.
double gBaselineRssMiB = 0.0;

double peakRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) / 1024.0;  // Linux reports KiB
}

std::shared_ptr<const Scene> variantScene(const RunSpec& spec) {
  std::shared_ptr<const Scene> base = benchScene(spec.scene);
  if (spec.scheme == "scene" && !spec.dense) return base;
  Scene scene = *base;
  if (spec.dense) scene.render.earlyTermination = 1.0;
  if (spec.scheme != "scene") {
    static const std::map<std::string, SparsenessScheme> schemes = {
        {"opacity", SparsenessScheme::Opacity},
        {"screen-door", SparsenessScheme::ScreenDoor},
        {"thinning", SparsenessScheme::Thinning},
        {"style", SparsenessScheme::Style}};
    for (Object& object : scene.objects) object.sparseness.scheme = schemes.at(spec.scheme);
  }
  return std::make_shared<const Scene>(std::move(scene));
}

// The scene, renderer and frame request a run asks for; false, with the run skipped and the
// reason given, when the scene cannot be loaded.
bool setUpRun(benchmark::State& state, const RunSpec& spec, std::shared_ptr<const Scene>& scene,
              std::unique_ptr<Renderer>& renderer, FrameRequest& request) {
  try {
    scene = variantScene(spec);
    if (spec.backend == "reference") {
      renderer = reference::makeRenderer(scene);
    } else {
      fast::FastOptions options;
      options.emptySpaceSkipping = !spec.dense;
      options.embreeRegionHulls = !spec.noHulls;
      options.liveRegionClip = !spec.noClip;
      options.sampleSkipping = !spec.noSampleSkip;
      options.kernelPasses = spec.kernelTwice ? 2 : 1;
      renderer = fast::makeRenderer(scene, options);
    }
  } catch (const std::exception& e) {
    state.SkipWithError((std::string("scene unavailable: ") + e.what()).c_str());
    return false;
  }
  request.mode = spec.mode;
  request.width = request.height = spec.size;
  request.threads = spec.threads;
  if (spec.azimuth >= 0) request.camera = cameraAtAzimuth(*scene, spec.azimuth);
  return true;
}

void runFrames(benchmark::State& state, const RunSpec& spec) {
  std::shared_ptr<const Scene> scene;
  std::unique_ptr<Renderer> renderer;
  FrameRequest request;
  if (!setUpRun(state, spec, scene, renderer, request)) return;

  // One untimed frame first: a renderer builds its per-scene and per-time-step caches (owner
  // volumes, macrocell bits, thinning ranks) on its first frame, and is meant to be reused
  // across frames (turntables, time series). That first frame is reported on its own. The
  // reference keeps no caches between frames, so it is not warmed up (a reference frame takes
  // seconds).
  double firstFrameMs = 0.0;
  try {
    if (spec.backend != "reference") firstFrameMs = renderer->render(request).stats.milliseconds;
  } catch (const std::exception& e) {
    state.SkipWithError((std::string("render failed: ") + e.what()).c_str());
    return;
  }
  RenderStats total;
  std::int64_t frames = 0;
  for (auto _ : state) {
    RenderResult result;
    try {
      result = renderer->render(request);
    } catch (const std::exception& e) {
      state.SkipWithError((std::string("render failed: ") + e.what()).c_str());
      return;
    }
    total.milliseconds += result.stats.milliseconds;
    total.footprintMilliseconds += result.stats.footprintMilliseconds;
    total.rays += result.stats.rays;
    total.samples += result.stats.samples;
    total.samplesSkipped += result.stats.samplesSkipped;
    total.raysTerminatedEarly += result.stats.raysTerminatedEarly;
    total.samplesAfterTermination += result.stats.samplesAfterTermination;
    benchmark::DoNotOptimize(result.image);
    ++frames;
  }
  if (frames == 0) return;
  const double n = double(frames);
  const double seconds = total.milliseconds / 1000.0;
  using benchmark::Counter;
  state.counters["ms_per_frame"] = total.milliseconds / n;
  state.counters["first_frame_ms"] = firstFrameMs;
  state.counters["footprint_ms"] = total.footprintMilliseconds / n;
  state.counters["rays_per_s"] = seconds > 0 ? double(total.rays) / seconds : 0.0;
  state.counters["samples_per_s"] = seconds > 0 ? double(total.samples) / seconds : 0.0;
  state.counters["samples"] = double(total.samples) / n;
  state.counters["samples_skipped"] = double(total.samplesSkipped) / n;
  state.counters["rays_terminated_early"] = double(total.raysTerminatedEarly) / n;
  state.counters["samples_after_termination"] = double(total.samplesAfterTermination) / n;
  state.counters["peak_rss_MiB"] = peakRssMiB();
  state.counters["baseline_rss_MiB"] = gBaselineRssMiB;
  state.counters["raw_volume_MiB"] = double(rawVolumeBytes(*scene)) / (1024.0 * 1024.0);
}

constexpr CompositingMode kModes[] = {
    CompositingMode::Dvr,       CompositingMode::MimpCylindrical, CompositingMode::MimpConical,
    CompositingMode::AimcImage, CompositingMode::AimcObject,      CompositingMode::Vpimc};
constexpr int kAzimuths[] = {0, 72, 144, 216, 288};

// 1 → 2 threads measured at one moment. The two vCPUs of these VMs can run at different speeds
// for minutes (one half again as slow as the other), and each one's speed moves over tens of
// seconds, so 1- and 2-thread frames taken minutes apart (the core runs) can disagree by that
// much, and a 1-thread frame's time depends on which CPU the scheduler put it on. Here each
// repetition renders, after one untimed frame of each kind, kRounds rounds of three frames
// back to back, their order rotating: 1 thread pinned to CPU 0, 1 thread pinned to CPU 1, and
// 2 threads unpinned. Per round: speed_up = the faster CPU's 1-thread time / the 2-thread time
// (the target's hardest reading), allowed = 1 + t_fast / t_slow (what two CPUs of those speeds
// allow against the faster), and capacity = (1 / (1/t_0 + 1/t_1)) / t_2 (1: the two threads
// got all that the two CPUs gave alone). The counters are medians over the rounds; the time
// Google Benchmark reports is the rounds' total. Needs two CPUs to pin to, else it reports an
// error.
constexpr int kRounds = 3;

void runThreadRounds(benchmark::State& state, const RunSpec& spec) {
  cpu_set_t original;
  if (sched_getaffinity(0, sizeof original, &original) != 0 || !CPU_ISSET(0, &original) ||
      !CPU_ISSET(1, &original)) {
    state.SkipWithError("needs CPUs 0 and 1 to pin the 1-thread frames to");
    return;
  }
  std::shared_ptr<const Scene> scene;
  std::unique_ptr<Renderer> renderer;
  FrameRequest request;
  if (!setUpRun(state, spec, scene, renderer, request)) return;
  // kind 0, 1: one thread on that CPU (the calling thread renders a 1-thread frame: the task
  // arena has no worker); kind 2: two threads, the calling thread free again.
  auto frameMs = [&](int kind) {
    if (kind < 2) {
      cpu_set_t one;
      CPU_ZERO(&one);
      CPU_SET(kind, &one);
      if (sched_setaffinity(0, sizeof one, &one) != 0)
        throw std::runtime_error("cannot pin the 1-thread frame to CPU " + std::to_string(kind));
    }
    request.threads = kind < 2 ? 1 : 2;
    const double ms = renderer->render(request).stats.milliseconds;
    sched_setaffinity(0, sizeof original, &original);
    return ms;
  };
  std::vector<double> cpu0, cpu1, two, speedUp, allowed, capacity;
  try {
    for (int kind = 0; kind < 3; ++kind) frameMs(kind);
    int rotation = 0;
    for (auto _ : state) {
      double total = 0.0;
      for (int r = 0; r < kRounds; ++r, ++rotation) {
        double t[3];
        for (int i = 0; i < 3; ++i) {
          const int kind = (rotation + i) % 3;
          t[kind] = frameMs(kind);
          total += t[kind];
        }
        const double fast = std::min(t[0], t[1]), slow = std::max(t[0], t[1]);
        cpu0.push_back(t[0]);
        cpu1.push_back(t[1]);
        two.push_back(t[2]);
        speedUp.push_back(fast / t[2]);
        allowed.push_back(1.0 + fast / slow);
        capacity.push_back(1.0 / (1.0 / t[0] + 1.0 / t[1]) / t[2]);
      }
      state.SetIterationTime(total / 1000.0);
    }
  } catch (const std::exception& e) {
    sched_setaffinity(0, sizeof original, &original);
    state.SkipWithError((std::string("render failed: ") + e.what()).c_str());
    return;
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  state.counters["ms_1_thread_cpu0"] = median(cpu0);
  state.counters["ms_1_thread_cpu1"] = median(cpu1);
  state.counters["ms_2_threads"] = median(two);
  state.counters["speed_up"] = median(speedUp);
  state.counters["allowed"] = median(allowed);
  state.counters["capacity"] = median(capacity);
  state.counters["rounds"] = double(speedUp.size());
}

void registerAll() {
  gBaselineRssMiB = peakRssMiB();
  std::vector<RunSpec> specs;
  auto add = [&](RunSpec s) { specs.push_back(std::move(s)); };
  const char* realScenes[] = {"engine", "ct-head"};
  const std::map<std::string, CompositingMode> sceneMode = {{"engine", CompositingMode::AimcImage},
                                                            {"ct-head", CompositingMode::Vpimc}};

  for (const char* scene : realScenes) {
    for (CompositingMode mode : kModes) {
      // Backends against each other at 512², the scene's view (the reference: one frame).
      add({scene, "fast", mode, "scene", 512, -1, 2});
      add({scene, "reference", mode, "scene", 512, -1, 2});
      add({scene, "reference", mode, "scene", 256, -1, 2});
      // Thread scaling.
      add({scene, "fast", mode, "scene", 512, -1, 1});
      // The footprint pass without the region hulls.
      if (mode != CompositingMode::Dvr) {
        RunSpec noHulls{scene, "fast", mode, "scene", 512, -1, 2};
        noHulls.noHulls = true;
        add(noHulls);
      }
      // The render walks without the live-region clip, 1 thread (the A/B of docs/fast.md).
      RunSpec noClip{scene, "fast", mode, "scene", 512, -1, 1};
      noClip.noClip = true;
      add(noClip);
      // The render walks without the per-trilinear-cell test, 1 thread (docs/fast.md).
      RunSpec noSampleSkip{scene, "fast", mode, "scene", 512, -1, 1};
      noSampleSkip.noSampleSkip = true;
      add(noSampleSkip);
      // The kernel run twice per batch, 2 threads: what the kernel costs (docs/performance.md).
      RunSpec kernelTwice{scene, "fast", mode, "scene", 512, -1, 2};
      kernelTwice.kernelTwice = true;
      add(kernelTwice);
      // Five fixed viewpoints.
      for (int az : kAzimuths) add({scene, "fast", mode, "scene", 512, az, 2});
    }
    // Image sizes, for DVR and the scene's own mode, one and two threads.
    for (CompositingMode mode : {CompositingMode::Dvr, sceneMode.at(scene)})
      for (int size : {256, 512, 1024})
        for (int threads : {1, 2}) add({scene, "fast", mode, "scene", size, -1, threads});
    // Sparseness schemes under the scene's mode.
    for (const char* scheme : {"opacity", "screen-door", "thinning", "style"})
      add({scene, "fast", sceneMode.at(scene), scheme, 512, -1, 2});
    // The dense case: every lattice point classified, no ray stops early.
    for (int threads : {1, 2})
      add({scene, "fast", CompositingMode::Dvr, "scene", 512, -1, threads, true});
  }
  for (int n : {64, 128, 256, 512}) {
    const std::string scene = "spheres-" + std::to_string(n);
    for (CompositingMode mode : kModes) add({scene, "fast", mode, "scene", 512, -1, 2});
    add({scene, "fast", CompositingMode::Dvr, "scene", 512, -1, 1});
    add({scene, "fast", CompositingMode::Dvr, "scene", 512, -1, 2, true});
    if (n <= 128) add({scene, "reference", CompositingMode::Dvr, "scene", 256, -1, 2});
  }

  for (const char* scene : realScenes)
    for (CompositingMode mode : kModes) {
      const RunSpec spec{scene, "fast", mode, "scene", 512, -1, 0};
      const std::string name = std::string("threads/scene:") + scene +
                               "/backend:fast/mode:" + compositingModeName(mode) +
                               "/scheme:scene/size:512/view:scene";
      benchmark::RegisterBenchmark(
          name.c_str(), [spec](benchmark::State& state) { runThreadRounds(state, spec); })
          ->Unit(benchmark::kMillisecond)
          ->UseManualTime()
          ->Iterations(1);
    }

  std::set<std::string> seen;
  for (const RunSpec& spec : specs) {
    if (!seen.insert(spec.name()).second) continue;
    auto* b = benchmark::RegisterBenchmark(
        spec.name().c_str(), [spec](benchmark::State& state) { runFrames(state, spec); });
    // Process CPU time besides wall time: on a shared machine wall time includes waiting for a
    // core, CPU time (all threads) does not.
    b->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
    // The reference takes seconds per frame: one frame per repetition.
    if (spec.backend == "reference") b->Iterations(1);
  }
}

}  // namespace
}  // namespace idvr::bench

// `idvr_bench --print-peer-setup=<scene>`: the scene's camera and sampling in the coordinates of
// VTK's readers (index times spacing, origin 0), as JSON, for bench/peers/vtk_peer.py.
static int printPeerSetup(const std::string& sceneName) {
  using namespace idvr;
  std::shared_ptr<const Scene> scene;
  try {
    scene = bench::benchScene(sceneName);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  const Grid& g = scene->grid();
  const glm::dmat4 toIndex = g.worldToIndex();
  auto point = [&](glm::dvec3 p) { return glm::dvec3(toIndex * glm::dvec4(p, 1.0)) * g.spacing; };
  auto vector = [&](glm::dvec3 v) { return glm::dvec3(toIndex * glm::dvec4(v, 0.0)) * g.spacing; };
  const Camera& c = scene->camera;
  const glm::dvec3 eye = point(c.eye), target = point(c.target), up = vector(c.trueUp());
  std::printf(
      "{\"eye\": [%.9g, %.9g, %.9g], \"target\": [%.9g, %.9g, %.9g], \"up\": [%.9g, %.9g, %.9g],\n"
      " \"fov\": %.9g, \"width\": %d, \"height\": %d, \"sample_distance\": %.9g,\n"
      " \"opacity_unit_distance\": %.9g, \"dims\": [%d, %d, %d], \"spacing\": [%.9g, %.9g, "
      "%.9g]}\n",
      eye.x, eye.y, eye.z, target.x, target.y, target.z, up.x, up.y, up.z, c.fovYDegrees,
      scene->render.width, scene->render.height, scene->effectiveSampleDistance(),
      scene->effectiveOpacityUnitDistance(), g.dims[0], g.dims[1], g.dims[2], g.spacing.x,
      g.spacing.y, g.spacing.z);
  return 0;
}

int main(int argc, char** argv) {
  const std::string peerFlag = "--print-peer-setup=";
  if (argc == 2 && std::string(argv[1]).rfind(peerFlag, 0) == 0)
    return printPeerSetup(std::string(argv[1]).substr(peerFlag.size()));
  idvr::bench::registerAll();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
