// libFuzzer target: the YAML control config (`unveil velocity --config` and the control options of the
// other subcommands), then ControlParams::validate().
// What it asserts is in checks.hpp, shared with tests/test_fuzz_regressions.cpp.
#include <cstdio>
#include <cstdlib>

#include "checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string err = unveil_fuzz::check_control_yaml(std::string(reinterpret_cast<const char*>(data), size));
  if (!err.empty()) {
    std::fprintf(stderr, "fuzz_control_yaml: %s\n", err.c_str());
    std::abort();
  }
  return 0;
}
