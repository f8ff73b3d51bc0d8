// libFuzzer entry point; the body is shared with the regression replay (differential_target.hpp).
#include "fuzz/differential_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return idvr::fuzz::fuzzDifferential(data, size);
}
