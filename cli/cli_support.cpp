#include "cli_support.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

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
  // A file size limit (ulimit -f) is a failed write, reported with the file's name and exit 2
  // after the partial file is removed: by default SIGXFSZ would kill the process first, and
  // leave the staged file behind.
  std::signal(SIGXFSZ, SIG_IGN);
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
  requireNotFolder(path, option);
  // access() says yes to root everywhere but on read-only file systems; creating a file is the
  // real test (/proc, for one, refuses it). Hidden and named like the writers' temporaries, and
  // removed before a signal can end the process.
  static std::atomic<unsigned> probes{0};
  const fs::path probe =
      folder / (".idvr-probe.tmp-" + std::to_string(::getpid()) + "-" + std::to_string(probes++));
  int error = 0;
  {
    WritingSection writing;
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) {
      error = errno;
    } else {
      ::close(fd);
      ::unlink(probe.c_str());
    }
  }
  throwIfInterrupted();  // a signal that arrived meanwhile
  if (error != 0)
    throw InputError(
        path.string(), option,
        "cannot create a file in folder '" + folder.string() + "': " + std::strerror(error));
}

void requireNotFolder(const fs::path& path, const std::string& option) {
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw InputError(path.string(), option, "is a folder, not a file name");
}

fs::path canonicalFolder(const fs::path& path) {
  const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::error_code ec;
  fs::path canonical = fs::weakly_canonical(fs::absolute(folder, ec), ec);
  if (ec) canonical = fs::absolute(folder, ec).lexically_normal();
  return canonical;
}

std::string outputIdentity(const fs::path& path) {
  return (canonicalFolder(path) / path.filename()).string();
}

bool wouldOverwrite(const fs::path& output, const fs::path& input) {
  if (outputIdentity(output) == outputIdentity(input)) return true;
  std::error_code ec;
  return fs::equivalent(output, input, ec) && !ec;
}

CLI::Validator decimalInteger() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        const std::size_t start = !value.empty() && (value[0] == '+' || value[0] == '-') ? 1 : 0;
        if (start == value.size() || value.find_first_not_of("0123456789", start) != value.npos)
          return "'" + value + "' is not a decimal integer";
        const std::size_t first = value.find_first_not_of('0', start);
        const std::string digits = first == value.npos ? "0" : value.substr(first);
        // CLI11 reads 64-bit options with strtoll, which saturates instead of failing.
        const std::string limit = value[0] == '-' ? "9223372036854775808" : "9223372036854775807";
        if (digits.size() > limit.size() || (digits.size() == limit.size() && digits > limit))
          return "'" + value + "' is out of range";
        value = (value[0] == '-' ? "-" : "") + digits;
        return "";
      },
      "", "DECIMAL");
}

CLI::Validator decimalNumber() {
  return CLI::Validator(
      [](std::string& value) -> std::string {
        // [+-] digits [. digits] [e [+-] digits], with digits on at least one side of the point.
        std::size_t at = !value.empty() && (value[0] == '+' || value[0] == '-') ? 1 : 0;
        auto digits = [&] {
          const std::size_t from = at;
          while (at < value.size() && value[at] >= '0' && value[at] <= '9') ++at;
          return at - from;
        };
        std::size_t mantissa = digits();
        if (at < value.size() && value[at] == '.') {
          ++at;
          mantissa += digits();
        }
        bool valid = mantissa > 0;
        if (valid && at < value.size() && (value[at] == 'e' || value[at] == 'E')) {
          ++at;
          if (at < value.size() && (value[at] == '+' || value[at] == '-')) ++at;
          valid = digits() > 0;
        }
        if (!valid || at != value.size()) return "'" + value + "' is not a decimal number";
        const double parsed = std::strtod(value.c_str(), nullptr);
        if (!std::isfinite(parsed)) return "'" + value + "' is out of range";
        return "";
      },
      "", "DECIMAL");
}

CLI::Validator nonEmpty() {
  return CLI::Validator(
      [](std::string& value) -> std::string { return value.empty() ? "must not be empty" : ""; },
      "", "NONEMPTY");
}

bool isRawPath(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".raw";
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

fs::path framePath(const fs::path& path, int frame, int frameCount) {
  // Every name of a sequence has as many digits as its last (at least four), so that names
  // sort in frame order.
  int digits = 4;
  for (long last = long(frameCount) - 1, limit = 10000; last >= limit; limit *= 10) ++digits;
  char suffix[32];
  std::snprintf(suffix, sizeof suffix, "_%0*d", digits, frame);
  const auto [stem, ext] = splitExtension(path);
  return fs::path(stem + suffix + ext);
}

fs::path suffixedPath(const fs::path& path, const std::string& suffix) {
  const auto [stem, ext] = splitExtension(path);
  return fs::path(stem + "_" + suffix + ext);
}

// The volume writers choose the format by extension, and ITK's NIfTI and MetaImage writers
// refuse an extension that is not lowercase (after the file is staged, with the temporary name
// in their message): checked here, plainly, before a volume is made.
void requireVolumeExtension(const fs::path& path, const std::string& option) {
  const auto [stem, ext] = splitExtension(path);
  std::string lower = ext;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  const std::vector<std::string> anyCase = {".nrrd", ".nhdr", ".raw"};
  const std::vector<std::string> lowerOnly = {".nii", ".nii.gz", ".mha", ".mhd"};
  const bool known = std::find(anyCase.begin(), anyCase.end(), lower) != anyCase.end() ||
                     std::find(lowerOnly.begin(), lowerOnly.end(), lower) != lowerOnly.end();
  if (!known)
    throw InputError(path.string(), option,
                     "unsupported volume format '" + ext +
                         "' (use .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd or .raw)");
  if (lower != ext && std::find(lowerOnly.begin(), lowerOnly.end(), lower) != lowerOnly.end())
    throw InputError(path.string(), option,
                     "NIfTI and MetaImage files are written only under a lowercase extension: "
                     "use '" +
                         lower + "', not '" + ext + "'");
}

}  // namespace idvr::cli
