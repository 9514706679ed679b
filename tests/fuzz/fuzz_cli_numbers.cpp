// libFuzzer target: the numbers and number lists of the command line (--roi, --q, --twist, --dt, ...);
// the first input byte picks parse_number or parse_number_list with a count of 1-7.
// What it asserts is in checks.hpp, shared with tests/test_fuzz_regressions.cpp.
#include <cstdio>
#include <cstdlib>

#include "checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string err = unveil_fuzz::check_cli_numbers(std::string(reinterpret_cast<const char*>(data), size));
  if (!err.empty()) {
    std::fprintf(stderr, "fuzz_cli_numbers: %s\n", err.c_str());
    std::abort();
  }
  return 0;
}
