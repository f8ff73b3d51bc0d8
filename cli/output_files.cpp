#include "output_files.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstring>
#include <system_error>

#include "cli_support.hpp"
#include "idvr/error.hpp"

namespace idvr::cli {

namespace fs = std::filesystem;

namespace {

std::string lowered(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return text;
}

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

bool sameBits(const Image& a, const Image& b) {
  return a.width() == b.width() && a.height() == b.height() &&
         a.pixels().size() == b.pixels().size() &&
         std::memcmp(a.pixels().data(), b.pixels().data(),
                     a.pixels().size() * sizeof(a.pixels()[0])) == 0;
}

}  // namespace

StagedOutputs::~StagedOutputs() {
  for (const Staged& staged : staged_) removeQuietly(staged.staging);
}

StagedOutputs::Staged StagedOutputs::stage(const fs::path& target,
                                           const std::string& option) const {
  return Staged{target, stagingPathFor(target), option};
}

void StagedOutputs::verify(const Staged& staged, const Image& image, bool exact) const {
  // PNG goes through libpng, which reports a failed final flush itself (png_writer.cpp).
  const std::string ext = lowered(staged.target.extension().string());
  if (ext == ".png") return;
  Image back;
  try {
    back = readImage(staged.staging);
  } catch (const InputError& e) {
    throw InputError(staged.target.string(), staged.option,
                     "cannot write image: the file written is incomplete (" +
                         aboutTarget(e.message(), staged.staging, staged.target) +
                         "); is the disk full, or a file size limit reached?");
  }
  const bool whole = exact ? sameBits(back, image)
                           : back.width() == image.width() && back.height() == image.height();
  if (!whole)
    throw InputError(staged.target.string(), staged.option,
                     "cannot write image: the file written reads back different from the image");
}

void StagedOutputs::addImage(const fs::path& target, const std::string& option, const Image& image,
                             const glm::vec3& background) {
  staged_.push_back(stage(target, option));
  const Staged& staged = staged_.back();
  try {
    writeImage(staged.staging, image, background);
  } catch (const InputError& e) {
    removeQuietly(staged.staging);
    throw InputError(target.string(), option, aboutTarget(e.message(), staged.staging, target));
  }
  // EXR holds the premultiplied values exactly; TIFF is quantised, so only its size is checked.
  verify(staged, image, lowered(target.extension().string()) == ".exr");
}

void StagedOutputs::addAovs(const fs::path& target, const std::string& option, const Image& image,
                            const std::vector<Channel>& channels) {
  staged_.push_back(stage(target, option));
  const Staged& staged = staged_.back();
  try {
    writeAovs(staged.staging, image, channels);
  } catch (const InputError& e) {
    removeQuietly(staged.staging);
    throw InputError(target.string(), option, aboutTarget(e.message(), staged.staging, target));
  }
  verify(staged, image, true);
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
                       "cannot write image: " + ec.message());
    }
  }
  staged_.clear();
}

}  // namespace idvr::cli
