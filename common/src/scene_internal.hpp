// Shared between the scene parser's sources (scene_parse*.cpp) and its validation.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "idvr/scene.hpp"
#include "json_reader.hpp"

namespace idvr::scene_detail {

struct SceneParseContext {
  std::string file;                      // the scene file, for messages
  std::filesystem::path folder;          // relative paths in the scene are relative to it
  std::filesystem::path dataDir;         // what "${data}" at the start of a path stands for
  std::string dataDirOrigin;             // where dataDir came from, for messages
  std::vector<std::string> volumeNames;  // in file order, as Scene::volumes
  std::vector<VolumeRole> volumeRoles;

  // A path string from the scene: "${data}" substituted, relative paths anchored at `folder`.
  std::filesystem::path resolvePath(const json_input::Node& node) const;
  // The index of the volume a name refers to; an unknown name suggests the nearest, a volume of
  // the wrong role is an error saying what `purpose` needs.
  int volumeReference(const json_input::Node& node, VolumeRole role,
                      const std::string& purpose) const;
};

// The user's objects in file order ("/objects"), then the rest object ("/rest" or, when absent,
// an invisible one with an empty transfer function).
// `warnings` receives settings that have no effect (see Scene::warnings).
std::vector<Object> parseObjects(const json_input::Node& root, const SceneParseContext& context,
                                 std::vector<std::string>& warnings);

// The JSON path of object `index` of a scene: "/objects/<i>", or "/rest" for the rest object.
std::string objectPath(const Scene& scene, std::size_t index);

// validateScene, optionally before the volumes are read (steps empty): then the rules that need
// voxels (grids, step counts against the volumes) are skipped.
void validateSceneRules(const Scene& scene, bool volumesRead);

// The world-space centre of a grid's voxels and the radius of the sphere around it that holds
// the whole grid (index box [-0.5, dims - 0.5]).

}  // namespace idvr::scene_detail
