#include "cli_support.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <csignal>
#include <cstdio>

#include "idvr/error.hpp"

namespace idvr::cli {

namespace fs = std::filesystem;

namespace {

std::atomic<int> pendingSignal{0};
std::atomic<int> writingDepth{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs lock-free atomics");

void onSignal(int signal) {
  pendingSignal.store(signal);
  if (writingDepth.load() == 0) {
    // Only async-signal-safe calls here: nothing is being written, so there is nothing to undo.
    static const char message[] = "idvr: interrupted\n";
    [[maybe_unused]] ssize_t ignored = ::write(STDERR_FILENO, message, sizeof message - 1);
    ::_exit(128 + signal);
  }
}

std::string lowered(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return text;
}

}  // namespace

void installSignalHandlers() {
  struct sigaction action {};
  action.sa_handler = onSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

WritingSection::WritingSection() { writingDepth.fetch_add(1); }
WritingSection::~WritingSection() { writingDepth.fetch_sub(1); }

void throwIfInterrupted() {
  if (const int signal = pendingSignal.load()) {
    std::fputs("idvr: interrupted\n", stderr);
    throw Interrupted{128 + signal};
  }
}

void requireImageExtension(const fs::path& path, const std::string& option) {
  const std::string ext = lowered(path.extension().string());
  if (ext != ".png" && ext != ".exr" && ext != ".tif" && ext != ".tiff")
    throw InputError(path.string(), option,
                     "unsupported image format '" + path.extension().string() +
                         "' (use .png, .exr, .tif or .tiff)");
}

void requireExrExtension(const fs::path& path, const std::string& option) {
  if (lowered(path.extension().string()) != ".exr")
    throw InputError(path.string(), option,
                     "auxiliary outputs are written as multi-channel EXR; the name must end in "
                     ".exr (got '" +
                         path.extension().string() + "')");
}

void requireWritableFolder(const fs::path& path, const std::string& option) {
  const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    throw InputError(path.string(), option, "folder '" + folder.string() + "' does not exist");
  if (::access(folder.c_str(), W_OK | X_OK) != 0)
    throw InputError(path.string(), option, "folder '" + folder.string() + "' is not writable");
  if (fs::is_directory(path, ec))
    throw InputError(path.string(), option, "is a folder, not a file name");
}

void requireFinite(double value, const std::string& option) {
  if (!std::isfinite(value)) throw InputError("", option, "value must be a finite number");
}

std::pair<std::string, std::string> splitExtension(const fs::path& path) {
  const std::string text = path.string();
  const std::string filename = path.filename().string();
  for (const char* compound : {".nii.gz", ".tar.gz"}) {
    const std::string ext = compound;
    if (filename.size() > ext.size() &&
        lowered(filename.substr(filename.size() - ext.size())) == ext)
      return {text.substr(0, text.size() - ext.size()), text.substr(text.size() - ext.size())};
  }
  const std::string ext = path.extension().string();
  return {text.substr(0, text.size() - ext.size()), ext};
}

fs::path framePath(const fs::path& path, int frame) {
  char suffix[32];
  std::snprintf(suffix, sizeof suffix, "_%04d", frame);
  const auto [stem, ext] = splitExtension(path);
  return fs::path(stem + suffix + ext);
}

fs::path suffixedPath(const fs::path& path, const std::string& suffix) {
  const auto [stem, ext] = splitExtension(path);
  return fs::path(stem + "_" + suffix + ext);
}

}  // namespace idvr::cli
