// Loading a scene file: parse, validate every field, read the volumes. Every problem is an
// InputError naming the file and the JSON path ("/objects/1/importance"); an unknown key
// suggests the nearest valid one.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "idvr/scene.hpp"
#include "idvr/volume_io.hpp"

namespace idvr {

struct SceneLoadOptions {
  // Replaces "${data}" at the start of volume paths; default "../shared/data" relative to the
  // current directory, overridden by the IDVR_DATA environment variable, then by this.
  std::filesystem::path dataDir;
  std::uint64_t memoryBudgetBytes = std::uint64_t(8) << 30;  // all volumes together
  // false: parse and validate the JSON only (for fuzzing); the volumes keep no steps and the
  // camera defaults are computed for a unit placeholder grid.
  bool readVolumes = true;
};

Scene loadScene(const std::filesystem::path& path, const SceneLoadOptions& options = {});
// The same from text already in memory; `path` names it in messages and anchors relative paths.
Scene parseScene(const std::string& text, const std::filesystem::path& path,
                 const SceneLoadOptions& options = {});

// Checks the cross-field rules on an assembled scene (used by loadScene and by code that builds
// scenes directly): grids match, fields and label volumes exist and have the right role,
// importances are positive and finite, the camera is valid, sizes are in range.
void validateScene(const Scene& scene);

// Objects that can own nothing, most likely a mistake in the scene: a label that occurs in no
// step of its volume, a value range that no voxel's value meets, a proxy whose box misses the
// grid's at every keyframe. Such a scene renders (as without those objects), so these are
// warnings: one line each, "file: /objects/N/region: object 'name' ...". Empty for a scene
// whose volumes were not read.
std::vector<std::string> emptyRegionWarnings(const Scene& scene);

}  // namespace idvr
