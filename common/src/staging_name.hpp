// Names for files and folders staged beside an output before it is renamed into place.
#pragma once

#include <unistd.h>

#include <atomic>
#include <string>

namespace idvr::detail {

// "." + base + ".tmp-<pid>-<n>" + suffix: hidden, and unique per process and call, so concurrent
// writers never share one. (Appended piece by piece: GCC 12 warns falsely, -Wrestrict, its bug
// 105329, on a chain of operator+.)
inline std::string stagingName(const std::string& base, const std::string& suffix = "") {
  static std::atomic<unsigned> counter{0};
  std::string name = ".";
  name += base;
  name += ".tmp-";
  name += std::to_string(::getpid());
  name += "-";
  name += std::to_string(counter++);
  name += suffix;
  return name;
}

}  // namespace idvr::detail
