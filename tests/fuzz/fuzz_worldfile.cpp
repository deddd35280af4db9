// libFuzzer target: see fuzz_bodies.hpp. Built and run by scripts/fuzz.
#include "fuzz_bodies.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return tdctm::fuzz::worldfile_body(data, size);
}
