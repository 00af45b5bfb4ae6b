// The libFuzzer program of one target: SYNTHREG_FUZZ_ENTRY names its entry function in targets.hpp.
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)synthreg::fuzz::SYNTHREG_FUZZ_ENTRY(data, size);
  return 0;  // rejected inputs stay in the corpus too: they exercise the error paths
}
