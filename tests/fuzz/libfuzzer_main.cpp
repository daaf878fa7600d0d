// The libFuzzer entry point of one target (PLIANT_FUZZ_NAME, set by tests/fuzz/CMakeLists.txt).
#include "fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const pliant::fuzz::TargetFn target = pliant::fuzz::Find(PLIANT_FUZZ_NAME);
  pliant::fuzz::Check(target != nullptr, "the target is registered", PLIANT_FUZZ_NAME);
  return target(data, size);
}
