// The fuzz targets' findings and seed corpus, run through the normal build: every reproducer in
// tests/fuzz/regressions/ and every seed in tests/fuzz/corpus/ must give a consistent result or a
// clean one-line unveil::Error (the same checks as the libFuzzer targets, tests/fuzz/checks.hpp).
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "fuzz/checks.hpp"
#include "support.hpp"

namespace fs = std::filesystem;

namespace {

using Check = std::string (*)(const std::string&);

// Reproducers are named after their parser: pcd_*, control_yaml_*, scene_yaml_*, cli_*.
Check check_for(const std::string& file) {
  if (file.rfind("pcd_", 0) == 0) return unveil_fuzz::check_pcd;
  if (file.rfind("control_yaml_", 0) == 0) return unveil_fuzz::check_control_yaml;
  if (file.rfind("scene_yaml_", 0) == 0) return unveil_fuzz::check_scene_yaml;
  if (file.rfind("cli_", 0) == 0) return unveil_fuzz::check_cli_numbers;
  return nullptr;
}

std::vector<fs::path> files_in(const std::string& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(test::source_path(dir)))
    if (e.is_regular_file()) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

/// The message of the unveil::Error that `f` throws, or "(no error)".
template <typename F>
std::string error_of(F f) {
  try {
    f();
  } catch (const unveil::Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("fuzz regressions: every reproducer gives a clean result or unveil::Error", "[fuzz]") {
  const auto files = files_in("tests/fuzz/regressions");
  REQUIRE(files.size() >= 2);
  for (const auto& p : files) {
    INFO(p.filename().string());
    const Check check = check_for(p.filename().string());
    REQUIRE(check != nullptr);  // a reproducer must say which parser it is for
    CHECK(check(test::read_file(p.string())) == "");
  }
}

TEST_CASE("fuzz regression: a newline in a number-list argument stays escaped in the error", "[fuzz]") {
  // Found by fuzz_cli_numbers: "--opt: '1,\n2' is not ..." was two lines.
  const std::string msg = error_of([] { unveil::parse_number_list("1,\n2", 2, "--roi"); });
  CHECK(msg == "--roi: '1,\\n2' is not a list of 2 comma-separated finite numbers");
  const std::string one = error_of([] { unveil::parse_number(std::string("4\0" "2", 3), "--dt"); });
  CHECK(one == "--dt: '4\\x002' is not a finite number");
}

TEST_CASE("fuzz regression: a control YAML whose parse error quotes a control byte stays one line", "[fuzz]") {
  // Found by fuzz_control_yaml: yaml-cpp's "unknown escape character" message quoted the raw byte.
  const std::string text = test::read_file(test::source_path("tests/fuzz/regressions/control_yaml_nul_in_error.yaml"));
  unveil::ControlParams params;
  const std::string msg = error_of([&] { unveil::apply_control_yaml_text(text, "c.yaml", params, nullptr); });
  CHECK(msg.rfind("c.yaml: malformed YAML at line ", 0) == 0);
  CHECK(msg.find('\n') == std::string::npos);
}

TEST_CASE("fuzz regression: a malformed control YAML that hung yaml-cpp's LoadAll returns", "[fuzz]") {
  // Found by fuzz_control_yaml (a timeout): YAML::LoadAll loops forever on ",? [, \0"; the
  // second-document check does not go through it. yaml-cpp's Load reads this as null.
  const std::string text = test::read_file(test::source_path("tests/fuzz/regressions/control_yaml_loadall_hang.yaml"));
  unveil::ControlParams params;
  CHECK(error_of([&] { unveil::apply_control_yaml_text(text, "c.yaml", params, nullptr); }) == "(no error)");
  CHECK(params.validate().empty());
}

TEST_CASE("quote_for_message escapes control characters and cuts long text", "[fuzz]") {
  CHECK(unveil::quote_for_message("0.5,1,2") == "0.5,1,2");
  CHECK(unveil::quote_for_message("a\tb\r\n\x01\x7f") == "a\\tb\\r\\n\\x01\\x7f");
  CHECK(unveil::quote_for_message(std::string(200, '9')) == std::string(80, '9') + "...");
  CHECK(unveil::quote_for_message("") == "");
}

TEST_CASE("control YAML: duplicate keys and extra documents are refused", "[fuzz]") {
  unveil::ControlParams params;
  CHECK(error_of([&] { unveil::apply_control_yaml_text("k: 1\nk: 2\n", "c.yaml", params, nullptr); }) ==
        "c.yaml: key 'k' is given twice");
  CHECK(error_of([&] { unveil::apply_control_yaml_text("k: 1\n---\nk: 2\n", "c.yaml", params, nullptr); }) ==
        "c.yaml: more than one YAML document");
  CHECK(error_of([&] { unveil::apply_control_yaml_text("k: 1\n...\nk: 2\n", "c.yaml", params, nullptr); }) ==
        "c.yaml: more than one YAML document");
  CHECK(error_of([&] { unveil::apply_control_yaml_text("---\n--- {k: 2}\n", "c.yaml", params, nullptr); }) ==
        "c.yaml: more than one YAML document");
  unveil::apply_control_yaml_text("%YAML 1.2\n---\nk: 0.25 # ---\n...\n# end\n", "c.yaml", params, nullptr);  // one document
  CHECK(params.k == 0.25);
  unveil::apply_control_yaml_text("--- {k_p: 3}\n", "c.yaml", params, nullptr);
  CHECK(params.k_p == 3.0);
}

TEST_CASE("pcd ascii: every value is checked against its field and the point count", "[fuzz][pcd]") {
  const std::string hdr = "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 1\nTYPE F F F U\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n";
  auto msg = [&](const std::string& body) { return error_of([&] { unveil::parse_pcd(hdr + body, "a.pcd"); }); };
  // PCL would read each of these as a different cloud without a word.
  CHECK(msg("0.1 abc 0.5 1\n0 0 1 2\n") == "a.pcd: not a valid PCD file: ascii data line 1: field y = 'abc' is not a number");
  CHECK(msg("0.1 0.2 0.5 1\n0 0 1 -1\n") ==
        "a.pcd: not a valid PCD file: ascii data line 2: field label = '-1' is not a TYPE U SIZE 1 integer");
  CHECK(msg("0.1 0.2 0.5 256\n0 0 1 2\n").find("'256' is not a TYPE U SIZE 1 integer") != std::string::npos);
  CHECK(msg("1,5 0.2 0.5 1\n0 0 1 2\n").find("'1,5' is not a number") != std::string::npos);
  CHECK(msg("0x10 0.2 0.5 1\n0 0 1 2\n").find("'0x10' is not a number") != std::string::npos);
  CHECK(msg("1e999 0.2 0.5 1\n0 0 1 2\n").find("'1e999' is not a number") != std::string::npos);
  CHECK(msg("0.1 0.2 0.5 1 7\n0 0 1 2\n") == "a.pcd: not a valid PCD file: ascii data line 1 has 5 values, the header says 4");
  CHECK(msg("0.1 0.2 0.5 1\n0 0 1 2\n0 0 1 2\n") ==
        "a.pcd: not a valid PCD file: ascii data line 3: more points than POINTS 2");
  CHECK(msg("0.1 0.2 0.5 1\n\n\n\n\n\n\n\n\n\n") == "a.pcd: not a valid PCD file: truncated ascii data (1 of 2 points)");
  // What PCL's writer produces, and NaN points, still read; empty lines are skipped as PCL does.
  const unveil::PcdCloud ok = unveil::parse_pcd(hdr + "nan nan nan 0\n\n-0.25 1e-3 +2 255\n", "a.pcd");
  REQUIRE(ok.cloud.size() == 2);
  CHECK(std::isnan(ok.cloud[0].x));
  CHECK(ok.cloud[1].x == -0.25f);
  CHECK(ok.cloud[1].z == 2.0f);
  CHECK(ok.cloud[1].label == 255u);
}

TEST_CASE("fuzz seed corpus: each seed keeps the contract, valid ones parse, malformed ones are refused", "[fuzz]") {
  const std::map<std::string, Check> targets = {{"fuzz_pcd", unveil_fuzz::check_pcd},
                                                {"fuzz_control_yaml", unveil_fuzz::check_control_yaml},
                                                {"fuzz_scene_yaml", unveil_fuzz::check_scene_yaml},
                                                {"fuzz_cli_numbers", unveil_fuzz::check_cli_numbers}};
  std::size_t total = 0;
  for (const auto& [target, check] : targets) {
    const auto files = files_in("tests/fuzz/corpus/" + target);
    CHECK(files.size() >= 10);
    for (const auto& p : files) {
      INFO(target << "/" << p.filename().string());
      CHECK(check(test::read_file(p.string())) == "");
      total += fs::file_size(p);
    }
  }
  CHECK(total < 1000000);  // the corpus stays small

  // The PCD seeds: the valid ones give the points their names promise, the broken ones an Error.
  const std::map<std::string, std::size_t> valid = {{"canned_stalk_behind_leaf_ascii.pcd", 603},
                                                    {"vine_frame0_crop_binary_compressed.pcd", 192},
                                                    {"small_ascii.pcd", 12},
                                                    {"small_binary.pcd", 12},
                                                    {"small_binary_compressed.pcd", 12},
                                                    {"organized_4x3_binary.pcd", 12},
                                                    {"mixed_types_ascii.pcd", 2},
                                                    {"mixed_types_binary.pcd", 2},
                                                    {"mixed_types_binary_compressed.pcd", 2},
                                                    {"float_label_binary.pcd", 2},
                                                    {"xyz_only_ascii.pcd", 3},
                                                    {"zero_points_binary.pcd", 0},
                                                    {"zero_points_binary_compressed.pcd", 0}};
  std::size_t refused = 0;
  for (const auto& p : files_in("tests/fuzz/corpus/fuzz_pcd")) {
    const std::string file = p.filename().string();
    INFO(file);
    const std::string bytes = test::read_file(p.string());
    const auto it = valid.find(file);
    if (it != valid.end()) {
      CHECK(unveil::parse_pcd(bytes, file).cloud.size() == it->second);
    } else {
      CHECK_THROWS_AS(unveil::parse_pcd(bytes, file), unveil::Error);
      ++refused;
    }
  }
  CHECK(refused >= 20);
  // The three DATA kinds of the same 12 points read the same.
  const auto a = unveil::parse_pcd(test::read_file(test::source_path("tests/fuzz/corpus/fuzz_pcd/small_ascii.pcd")), "a");
  const auto b = unveil::parse_pcd(test::read_file(test::source_path("tests/fuzz/corpus/fuzz_pcd/small_binary.pcd")), "b");
  const auto c = unveil::parse_pcd(test::read_file(test::source_path("tests/fuzz/corpus/fuzz_pcd/small_binary_compressed.pcd")), "c");
  for (std::size_t i = 0; i < 12; ++i) {
    CHECK(a.cloud[i].x == b.cloud[i].x);
    CHECK(b.cloud[i].x == c.cloud[i].x);
    CHECK(a.cloud[i].rgba == c.cloud[i].rgba);
    CHECK(a.cloud[i].label == c.cloud[i].label);
  }
}
