// libFuzzer target: a PCD file as the tools read it (ascii, binary and binary_compressed through parse_pcd,
// the reader behind read_pcd and every subcommand that takes a cloud).
// What it asserts is in checks.hpp, shared with tests/test_fuzz_regressions.cpp.
#include <cstdio>
#include <cstdlib>

#include "checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string err = unveil_fuzz::check_pcd(std::string(reinterpret_cast<const char*>(data), size));
  if (!err.empty()) {
    std::fprintf(stderr, "fuzz_pcd: %s\n", err.c_str());
    std::abort();
  }
  return 0;
}
