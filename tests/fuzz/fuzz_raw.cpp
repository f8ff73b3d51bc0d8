// libFuzzer entry point; the body is shared with the regression replay (fuzz_targets.hpp).
#include "fuzz/fuzz_targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return idvr::fuzz::fuzzRaw(data, size);
}
