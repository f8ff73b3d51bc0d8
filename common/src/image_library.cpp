#include "image_library.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <mutex>

#include "idvr/error.hpp"

namespace idvr::detail {

namespace {

namespace fs = std::filesystem;

constexpr const char* kModuleName = "libidvr_oiio.so";

// Where the module may be: IDVR_IMAGE_LIBRARY if set (a path to the module); beside the
// executable; ../lib/idvr/ from it (an installed layout); and where this build put it.
std::vector<fs::path> candidates() {
  std::vector<fs::path> out;
  if (const char* env = std::getenv("IDVR_IMAGE_LIBRARY"); env && *env) {
    out.emplace_back(env);
    return out;
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    out.push_back(exe.parent_path() / kModuleName);
    out.push_back(exe.parent_path() / ".." / "lib" / "idvr" / kModuleName);
  }
#ifdef IDVR_IMAGE_LIBRARY_BUILD_PATH
  out.emplace_back(IDVR_IMAGE_LIBRARY_BUILD_PATH);
#endif
  return out;
}

struct Loaded {
  const ImageLibrary* table = nullptr;
  std::string failure;
};

Loaded load() {
  Loaded result;
  std::string tried;
  for (const fs::path& path : candidates()) {
    std::error_code ec;
    if (!fs::exists(path, ec)) {
      tried += (tried.empty() ? "" : ", ") + path.string() + " (absent)";
      continue;
    }
    // Never closed once accepted: the library's static state lives as long as the process. An
    // absolute path, because dlopen searches the library path for a name without a slash.
    void* module = dlopen(fs::absolute(path, ec).c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!module) {
      const char* why = dlerror();
      tried += (tried.empty() ? "" : ", ") + path.string() + " (" + (why ? why : "?") + ")";
      continue;
    }
    auto entry = reinterpret_cast<ImageLibraryEntryPoint>(dlsym(module, kImageLibraryEntryPoint));
    const ImageLibrary* table = entry ? entry() : nullptr;
    if (!table || table->version != kImageLibraryVersion) {
      dlclose(module);
      tried += (tried.empty() ? "" : ", ") + path.string() +
               " (not an idvr image module of version " + std::to_string(kImageLibraryVersion) +
               ")";
      continue;
    }
    result.table = table;
    return result;
  }
  result.failure = "cannot load the image library " + std::string(kModuleName) +
                   " (OpenImageIO); tried " + (tried.empty() ? "nothing" : tried) +
                   "; set IDVR_IMAGE_LIBRARY to its path";
  return result;
}

}  // namespace

const ImageLibrary& imageLibrary(const fs::path& file) {
  static std::once_flag once;
  static Loaded loaded;
  std::call_once(once, [] { loaded = load(); });
  if (!loaded.table) throw InputError(file.string(), "", loaded.failure);
  return *loaded.table;
}

}  // namespace idvr::detail
