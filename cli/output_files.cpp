#include "output_files.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <system_error>

#include "cli_support.hpp"
#include "idvr/error.hpp"
#include "idvr/volume_io.hpp"

namespace idvr::cli {

namespace fs = std::filesystem;

namespace {

// ".STEM.tmp-PID-cN.EXT" beside the target: hidden, unique per process and call, and keeping the
// extension, which picks the writer. (The "c" keeps these apart from the library's own
// temporaries, which it makes beside the staging name while writing it.)
fs::path stagingPathFor(const fs::path& target) {
  static std::atomic<unsigned> counter{0};
  std::string name = ".";
  name += target.stem().string();
  name += ".tmp-";
  name += std::to_string(::getpid());
  name += "-c";
  name += std::to_string(counter++);
  name += target.extension().string();
  return target.parent_path() / name;
}

// A message of the writer or reader about the staging file, told about the target instead.
std::string aboutTarget(std::string message, const fs::path& staging, const fs::path& target) {
  const std::string from = staging.filename().string(), to = target.filename().string();
  for (std::size_t at = message.find(from); at != std::string::npos;
       at = message.find(from, at + to.size()))
    message.replace(at, from.size(), to);
  return message;
}

void removeQuietly(const fs::path& path) {
  std::error_code ignored;
  fs::remove(path, ignored);
}

}  // namespace

StagedOutputs::~StagedOutputs() {
  for (const Staged& staged : staged_) removeQuietly(staged.staging);
  for (const fs::path& folder : folders_) {
    std::error_code ignored;
    fs::remove_all(folder, ignored);
  }
}

void StagedOutputs::addVolume(const fs::path& target, const std::string& option,
                              const Volume& volume) {
  // A folder, not a file: a detached header (.mhd, .nhdr) names its data file, so both keep
  // their own names and only change folder when renamed into place.
  const fs::path folder = stagingPathFor(target).replace_extension();
  std::error_code ec;
  if (!fs::create_directory(folder, ec))
    throw InputError(target.string(), option,
                     "cannot create a staging folder beside it: " + ec.message());
  folders_.push_back(folder);
  const fs::path staged = folder / target.filename();
  try {
    writeVolume(staged, volume);
  } catch (const InputError& e) {
    fs::remove_all(folder, ec);
    std::string message = e.message();
    const std::string from = staged.string(), to = target.string();
    for (std::size_t at = message.find(from); at != std::string::npos;
         at = message.find(from, at + to.size()))
      message.replace(at, from.size(), to);
    throw InputError(target.string(), option, message);
  }
  // Companion files first, the file `target` names last (as writeVolume renames them).
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder, ec))
    if (entry.path() != staged) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  files.push_back(staged);
  for (const fs::path& file : files)
    staged_.push_back(Staged{target.parent_path() / file.filename(), file, option, "volume"});
}

void StagedOutputs::addImage(const fs::path& target, const std::string& option, const Image& image,
                             const glm::vec3& background) {
  add(target, option, [&](const fs::path& staging) { writeImage(staging, image, background); });
}

void StagedOutputs::addAovs(const fs::path& target, const std::string& option, const Image& image,
                            const std::vector<Channel>& channels) {
  add(target, option, [&](const fs::path& staging) { writeAovs(staging, image, channels); });
}

void StagedOutputs::add(const fs::path& target, const std::string& option,
                        const std::function<void(const fs::path&)>& write) {
  staged_.push_back(Staged{target, stagingPathFor(target), option, "image"});
  const Staged& staged = staged_.back();
  // The writers check what they wrote (libpng its own flush; EXR and TIFF are read back whole by
  // the image module), and leave no file when it failed.
  try {
    write(staged.staging);
  } catch (const InputError& e) {
    removeQuietly(staged.staging);
    throw InputError(target.string(), option, aboutTarget(e.message(), staged.staging, target));
  }
}

void StagedOutputs::commit() {
  for (std::size_t i = 0; i < staged_.size(); ++i) {
    std::error_code ec;
    fs::rename(staged_[i].staging, staged_[i].target, ec);
    if (ec) {
      for (std::size_t done = 0; done < i; ++done) removeQuietly(staged_[done].target);
      const Staged failed = staged_[i];
      staged_.erase(staged_.begin(), staged_.begin() + std::ptrdiff_t(i));
      throw InputError(failed.target.string(), failed.option,
                       "cannot write " + failed.noun + ": " + ec.message());
    }
  }
  staged_.clear();
}

}  // namespace idvr::cli
