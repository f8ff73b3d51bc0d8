// The bodies of the fuzz targets. Each libFuzzer executable (tests/fuzz/fuzz_<target>.cpp) calls
// one of them, and tests/robustness replays tests/fuzz/regressions/<target>/* through the same
// function, so a crash found once is checked in every build, not only in the fuzz build.
//
// Contract of every body: an InputError is the expected answer to bad input and is swallowed;
// any other exception, a crash, a leak or a sanitizer report is a finding.
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <unistd.h>

#include "idvr/error.hpp"
#include "idvr/mesh.hpp"
#include "idvr/reference/renderer.hpp"
#include "idvr/render.hpp"
#include "idvr/scene_io.hpp"
#include "idvr/transfer_function.hpp"
#include "idvr/volume_io.hpp"
// The fast backend's include folder is visible exactly when the fast library is linked.
#if __has_include("idvr/fast/renderer.hpp")
#include "idvr/fast/renderer.hpp"
#define IDVR_FUZZ_HAVE_FAST 1
#endif

namespace idvr::fuzz {

namespace fs = std::filesystem;

// A private scratch folder per process, emptied between inputs by the callers that need it and
// removed when the process exits (libFuzzer ends with exit(); each run used to leave one behind).
inline const fs::path& scratchDir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("idvr-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(d);
    // Its own copy, never destroyed: the handler may run after `dir` is.
    static const std::string* const removeAtExit = new std::string(d.string());
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(*removeAtExit, ec);
    });
    return d;
  }();
  return dir;
}

inline fs::path freshFolder(const std::string& name) {
  const fs::path dir = scratchDir() / name;
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  return dir;
}

inline void writeBytes(const fs::path& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
}

// Runs `body`; InputError is the expected outcome of bad input.
inline int expectInputErrorOnly(const std::function<void()>& body) {
  try {
    body();
  } catch (const InputError&) {
  }
  return 0;
}

// Volume reads stay small so that every input is fast and no input can exhaust memory.
inline VolumeReadOptions smallReadOptions() {
  VolumeReadOptions options;
  options.memoryBudgetBytes = 1 << 20;
  options.maxDimension = 256;
  return options;
}

// ---- scene JSON ----------------------------------------------------------------------------

inline int fuzzScene(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  return expectInputErrorOnly([&] {
    SceneLoadOptions options;
    options.readVolumes = false;
    options.dataDir = scratchDir();
    Scene scene = parseScene(text, scratchDir() / "fuzz.json", options);
    // The parser promises a rest object, last, and at least one time.
    if (scene.objects.empty() || !scene.objects.back().isRest() || scene.times.empty()) {
      std::abort();
    }
  });
}

// ---- raw volumes ---------------------------------------------------------------------------

// Bytes 0-2: dims (1 + b % 16 each), byte 3: type (low 2 bits), endianness (bit 2) and header
// bytes (bits 3-5); the rest is the file.
inline int fuzzRaw(const std::uint8_t* data, std::size_t size) {
  if (size < 4) return 0;
  RawLayout layout;
  layout.dims = {1 + data[0] % 16, 1 + data[1] % 16, 1 + data[2] % 16};
  const VoxelType types[] = {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16,
                             VoxelType::Float32};
  layout.type = types[data[3] & 3];
  layout.bigEndian = (data[3] >> 2) & 1;
  layout.headerBytes = (data[3] >> 3) & 7;
  const fs::path file = freshFolder("raw") / "volume.raw";
  writeBytes(file, data + 4, size - 4);
  VolumeReadOptions options = smallReadOptions();
  options.raw = layout;
  options.nonFinite = (data[3] & 0x40) ? NonFinitePolicy::Replace : NonFinitePolicy::Reject;
  return expectInputErrorOnly([&] {
    const Volume volume = readVolume(file, options);
    const auto& d = volume.dims();
    if (d != layout.dims || volume.type() != layout.type) std::abort();
    if (volume.type() == VoxelType::Float32) {
      // Reject throws, Replace substitutes: either way no non-finite voxel survives.
      for (std::size_t n = 0; n < volume.grid().voxelCount(); ++n) {
        if (!std::isfinite(volume.valueAt(n))) std::abort();
      }
    }
    (void)volume.valueRange();
  });
}

// ---- image stacks --------------------------------------------------------------------------

// Splits the input at the separator "--SLICE--" into 1-3 files slice0.png, slice1.png, ...
// (byte 0 picks .png or .tif) and reads the folder as an image stack.
inline int fuzzImageStack(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string_view all(reinterpret_cast<const char*>(data) + 1, size - 1);
  const std::string_view separator = "--SLICE--";
  const std::string extension = (data[0] & 1) ? ".tif" : ".png";
  const fs::path dir = freshFolder("stack");
  std::size_t start = 0;
  for (int slice = 0; slice < 3; ++slice) {
    std::size_t end = all.find(separator, start);
    const bool last = end == std::string_view::npos || slice == 2;
    if (last) end = all.size();
    const std::string_view part = all.substr(start, end - start);
    writeBytes(dir / ("slice" + std::to_string(slice) + extension),
               reinterpret_cast<const std::uint8_t*>(part.data()), part.size());
    if (last) break;
    start = end + separator.size();
  }
  VolumeReadOptions options = smallReadOptions();
  options.nonFinite = (data[0] & 2) ? NonFinitePolicy::Replace : NonFinitePolicy::Reject;
  return expectInputErrorOnly([&] {
    const Volume volume = readVolume(dir, options);
    if (volume.dims()[2] < 1 || volume.dims()[2] > 3) std::abort();
    (void)volume.valueRange();
  });
}

// ---- ParaView presets ----------------------------------------------------------------------

// Byte 0 chooses the preset name asked for (the first preset, or a fixed name) and the default
// opacity; the rest is the JSON file.
inline int fuzzPreset(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const fs::path file = freshFolder("preset") / "presets.json";
  writeBytes(file, data + 1, size - 1);
  const std::string name = (data[0] & 1) ? "Cool to Warm" : "";
  const float defaultOpacity = float(data[0] >> 1) / 127.0f;
  return expectInputErrorOnly([&] {
    const TransferFunction tf = readParaViewPreset(file, name, defaultOpacity);
    // The reader promises a usable function: sorted points, values and RGBA that evaluate.
    const auto& points = tf.points();
    for (std::size_t n = 1; n < points.size(); ++n) {
      if (!(points[n - 1].value < points[n].value)) std::abort();
    }
    for (const auto& p : points) {
      const glm::vec4 c = tf.evaluate(p.value);
      for (int ch = 0; ch < 4; ++ch) {
        if (!std::isfinite(c[ch])) std::abort();
      }
    }
    const auto [lo, hi] = tf.visibleRange();
    (void)tf.maxOpacity(lo, hi);
  });
}

// ---- meshes --------------------------------------------------------------------------------

// Byte 0 (mod 3) chooses .obj, .ply or .off; the rest is the file.
inline int fuzzMesh(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const char* extensions[] = {".obj", ".ply", ".off"};
  const fs::path file = freshFolder("mesh") / (std::string("mesh") + extensions[data[0] % 3]);
  writeBytes(file, data + 1, size - 1);
  return expectInputErrorOnly([&] {
    const TriangleMesh mesh = readMesh(file);
    for (const auto& t : mesh.triangles) {
      for (int c = 0; c < 3; ++c) {
        if (t[c] >= mesh.vertices.size()) std::abort();
      }
    }
    for (const auto& v : mesh.vertices) {
      if (!(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z))) std::abort();
    }
    if (!mesh.empty()) (void)insideMesh(mesh, glm::dvec3(0.25, 0.5, 0.125));
  });
}

// ---- NRRD detached headers -----------------------------------------------------------------

// The input is the .nhdr text; it sits next to "data.raw" (64 bytes of a ramp) that a header may
// name, so valid headers get as far as reading voxels.
inline int fuzzNhdr(const std::uint8_t* data, std::size_t size) {
  const fs::path dir = freshFolder("nhdr");
  std::uint8_t payload[64];
  for (int n = 0; n < 64; ++n) payload[n] = std::uint8_t(n * 4);
  writeBytes(dir / "data.raw", payload, sizeof payload);
  const fs::path header = dir / "volume.nhdr";
  writeBytes(header, data, size);
  return expectInputErrorOnly([&] {
    const Volume volume = readVolume(header, smallReadOptions());
    (void)volume.valueRange();
  });
}

// ---- end-to-end render ---------------------------------------------------------------------

// An 8^3 uint8 ramp "volume.raw" and an 8^3 label volume "labels.raw" (labels 0-3 by octant
// depth), written once; the input is a scene JSON over them, rendered at 8x8 by the reference
// backend and (when built) the fast backend.
inline const fs::path& renderFixtureDir() {
  static const fs::path dir = [] {
    const fs::path d = scratchDir() / "render";
    fs::create_directories(d);
    std::uint8_t field[512], labels[512];
    for (int k = 0; k < 8; ++k)
      for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i) {
          const int n = i + 8 * (j + 8 * k);
          field[n] = std::uint8_t(4 * (i + j + k));
          labels[n] = std::uint8_t(k / 2);
        }
    writeBytes(d / "volume.raw", field, sizeof field);
    writeBytes(d / "labels.raw", labels, sizeof labels);
    return d;
  }();
  return dir;
}

inline void checkImage(const RenderResult& result) {
  if (result.image.width() != 8 || result.image.height() != 8) std::abort();
  for (const glm::vec4& p : result.image.pixels()) {
    for (int c = 0; c < 4; ++c) {
      // Premultiplied RGBA in [0,1]; a small tolerance for rounding in compositing.
      if (!(p[c] >= -1e-4f && p[c] <= 1.0f + 1e-4f)) std::abort();
    }
  }
}

inline int fuzzRender(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const fs::path dir = renderFixtureDir();
  return expectInputErrorOnly([&] {
    SceneLoadOptions options;
    options.dataDir = dir;
    options.memoryBudgetBytes = 1 << 20;
    auto scene = std::make_shared<const Scene>(parseScene(text, dir / "scene.json", options));
    // Keep every input cheap: a sample distance far below the grid's size would make a single
    // 8x8 frame take seconds without exercising anything new.
    const Grid& grid = scene->grid();
    const double extent = glm::length(
        glm::dvec3(grid.indexToWorld * glm::dvec4(grid.dims[0], grid.dims[1], grid.dims[2], 0.0)));
    const double step =
        std::min(scene->effectiveSampleDistance(), scene->effectiveOpacityUnitDistance());
    if (!(step > 0.0) || extent / step > 2000.0) return;
    FrameRequest request;
    request.width = 8;
    request.height = 8;
    request.threads = 1;
    request.auxiliaryOutputs = true;
    request.time = scene->times.back();
    checkImage(reference::makeRenderer(scene)->render(request));
#if defined(IDVR_FUZZ_HAVE_FAST)
    checkImage(fast::makeRenderer(scene)->render(request));
#endif
  });
}

}  // namespace idvr::fuzz
