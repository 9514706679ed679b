#include "support.hpp"

#include <unistd.h>

#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace test {

namespace fs = std::filesystem;

namespace {
std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}
struct TempRoot {
  std::string path;
  TempRoot() {
    std::string tmpl = (fs::temp_directory_path() / "unveil-test-XXXXXX").string();
    path = ::mkdtemp(tmpl.data());
  }
  ~TempRoot() { std::error_code ec; fs::remove_all(path, ec); }
};
TempRoot& root() { static TempRoot r; return r; }
}  // namespace

std::string temp_dir() {
  static int counter = 0;
  const std::string d = root().path + "/" + std::to_string(++counter);
  fs::create_directories(d);
  return d;
}

std::string read_file(const std::string& path) { return slurp(path); }

std::vector<nlohmann::json> json_lines(const std::string& text) {
  std::vector<nlohmann::json> v;
  std::istringstream is(text);
  std::string line;
  while (std::getline(is, line))
    if (!line.empty()) v.push_back(nlohmann::json::parse(line));
  return v;
}

std::string source_path(const std::string& relative) { return std::string(UNVEIL_SOURCE_DIR) + "/" + relative; }

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

RunResult run_shell(const std::string& command, const std::string& stdin_text) {
  const std::string d = temp_dir();
  const std::string in = d + "/stdin", out = d + "/stdout", err = d + "/stderr";
  write_text(in, stdin_text);
  const std::string full = "UNVEIL='" + std::string(UNVEIL_EXE) + "'; export UNVEIL; ( " + command + " ) < '" + in +
                           "' > '" + out + "' 2> '" + err + "'";
  const int status = std::system(full.c_str());
  RunResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

RunResult run_unveil(const std::string& args, const std::string& stdin_text) {
  return run_shell("\"$UNVEIL\" " + args, stdin_text);
}

std::string json_lines_without(const std::string& text, std::initializer_list<const char*> keys) {
  std::string s;
  for (auto j : json_lines(text)) {
    for (const char* key : keys) j.erase(key);
    s += j.dump() + "\n";
  }
  return s;
}

std::string replay_lines_untimed(const std::string& text) { return json_lines_without(text, {"ms", "read_ms", "wait_ms"}); }

int run_four_shards_under_parallel(const std::string& job) {
  if (run_shell("parallel --will-cite --version").exit_code != 0)
    FAIL("GNU parallel is not installed (Debian package 'parallel'; ./unveil.sh build installs it)");
  std::string quoted;  // job inside single quotes, for parallel's command line
  for (const char c : job) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return run_shell("parallel --will-cite --halt now,fail=1 -j 2 '" + quoted + "' ::: 1 2 3 4").exit_code;
}

unveil::Points random_points(std::mt19937& rng, std::size_t n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  unveil::Points pts;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < n; ++i)
    pts.emplace_back(lo.x() + (hi.x() - lo.x()) * u(rng), lo.y() + (hi.y() - lo.y()) * u(rng),
                     lo.z() + (hi.z() - lo.z()) * u(rng));
  return pts;
}

namespace {
double rel_diff(const nlohmann::json& a, const nlohmann::json& b) {
  double d = 0.0, s = 0.0;
  for (std::size_t i = 0; i < 6; ++i) {
    const double x = a.at(i).get<double>(), y = b.at(i).get<double>();
    d = std::max(d, std::abs(x - y));
    s = std::max(s, std::max(std::abs(x), std::abs(y)));
  }
  return s == 0.0 ? 0.0 : d / s;
}
}  // namespace

void check_replay_frame(const nlohmann::json& got, const nlohmann::json& want) {
  CHECK(got.at("n") == want.at("n"));
  CHECK(got.at("m") == want.at("m"));
  CHECK(got.at("pairs") == want.at("pairs"));
  for (const char* key : {"v_c1", "v_c2", "u_c"}) CHECK(rel_diff(got.at(key), want.at(key)) <= 1e-9);
}

}  // namespace test
