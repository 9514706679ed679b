// libFuzzer target: a vine scene YAML (`unveil vine --scene`), validate() and the scene_to_yaml round trip.
// What it asserts is in checks.hpp, shared with tests/test_fuzz_regressions.cpp.
#include <cstdio>
#include <cstdlib>

#include "checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string err = unveil_fuzz::check_scene_yaml(std::string(reinterpret_cast<const char*>(data), size));
  if (!err.empty()) {
    std::fprintf(stderr, "fuzz_scene_yaml: %s\n", err.c_str());
    std::abort();
  }
  return 0;
}
