// The outputs of one step of a command (a frame's image and its auxiliary outputs, a difference
// image, the volumes of a phantom), written so that a failure leaves none of them: each is written
// under a staging name in its own folder, checked, and all are renamed into place together by
// commit().
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "idvr/image.hpp"
#include "idvr/volume.hpp"

namespace idvr::cli {

class StagedOutputs {
 public:
  StagedOutputs() = default;
  // Removes every staged file that was not committed.
  ~StagedOutputs();
  StagedOutputs(const StagedOutputs&) = delete;
  StagedOutputs& operator=(const StagedOutputs&) = delete;

  // Write under a staging name (the writers check what they wrote: a full disk or a file size
  // limit is an error, not a truncated file). InputError naming `target` and `option` on
  // failure, the staged file removed.
  void addImage(const std::filesystem::path& target, const std::string& option, const Image& image,
                const glm::vec3& background = glm::vec3(0.0f));
  void addAovs(const std::filesystem::path& target, const std::string& option, const Image& image,
               const std::vector<Channel>& channels);
  // A volume, written by writeVolume into a staging folder beside `target`; its files (a
  // detached header's data file, then the file `target` names) are renamed into place by
  // commit(), with the other outputs.
  void addVolume(const std::filesystem::path& target, const std::string& option,
                 const Volume& volume);

  // Renames every staged file into place. When one rename fails, the outputs this call already
  // renamed are removed again and the rest are dropped, so a step's outputs appear together or
  // not at all.
  void commit();

 private:
  struct Staged {
    std::filesystem::path target, staging;
    std::string option;
    std::string noun;  // "image", "volume": for messages
  };
  void add(const std::filesystem::path& target, const std::string& option,
           const std::function<void(const std::filesystem::path&)>& write);
  std::vector<Staged> staged_;
  std::vector<std::filesystem::path> folders_;  // staging folders of volumes, removed at the end
};

}  // namespace idvr::cli
