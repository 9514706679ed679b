// Helpers shared by the tests: running the unveil tool, temporary files, random clouds.
#pragma once
#include <Eigen/Core>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "unveil/control/types.hpp"

namespace test {

struct RunResult {
  int exit_code = -1;
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};

/// Runs `unveil ARGS` through /bin/sh (ARGS is shell text), feeding `stdin_text` if given.
RunResult run_unveil(const std::string& args, const std::string& stdin_text = "");
/// Runs a whole shell command line (for pipelines); UNVEIL is set to the tool's path.
RunResult run_shell(const std::string& command, const std::string& stdin_text = "");

/// A fresh empty directory under the build tree, removed at exit of the test process.
std::string temp_dir();
std::string source_path(const std::string& relative);
void write_text(const std::string& path, const std::string& text);
std::string read_file(const std::string& path);
/// One JSON value per non-empty line of `text` (the tools' JSON-lines output).
std::vector<nlohmann::json> json_lines(const std::string& text);
/// The JSON lines of `text` again, one per line, without the keys `keys` (timings, for comparisons).
std::string json_lines_without(const std::string& text, std::initializer_list<const char*> keys);
/// The JSON lines of `unveil replay` without their timings (ms, read_ms, wait_ms).
std::string replay_lines_untimed(const std::string& text);

/// Checks one JSON line of `unveil replay` against another (or against `unveil velocity`'s output):
/// the same n, m and pairs, and v_c1, v_c2, u_c within 1e-9 relative (of the larger component).
void check_replay_frame(const nlohmann::json& got, const nlohmann::json& want);

/// Runs `job` (shell text in which {} stands for the shard number) for shards 1..4 under GNU
/// parallel, two at a time, stopping at the first failure: the shell's exit code. Fails the test
/// naming the package when `parallel` is not installed (unveil.sh installs it).
int run_four_shards_under_parallel(const std::string& job);

/// Random points uniform in a box.
unveil::Points random_points(std::mt19937& rng, std::size_t n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);

}  // namespace test
