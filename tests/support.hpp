// Helpers shared by the tests: running the unveil tool, temporary files, random clouds.
#pragma once
#include <Eigen/Core>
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

/// Random points uniform in a box.
unveil::Points random_points(std::mt19937& rng, std::size_t n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);

}  // namespace test
