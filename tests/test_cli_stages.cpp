// The stage subcommands (undersample, voxel, crop, segment) and velocity --prune from the shell:
// files and pipes, the shell pipeline against the same stages in code, and bad input.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "support.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/bench/bench.hpp"
#include "unveil/control/prune.hpp"
#include "unveil/perception/stages.hpp"

namespace fs = std::filesystem;

namespace {

/// A rendered vine frame (organized 1280x720, truth labels) written once as a binary PCD.
struct VineFile {
  std::string path;
  unveil::BenchFrame frame;
  VineFile() {
    frame = unveil::render_occluded_frame(1, 0.4);
    path = test::temp_dir() + "/frame.pcd";
    unveil::write_pcd(path, frame.full, true, true, unveil::PcdFormat::binary);
  }
};
const VineFile& vine() {
  static VineFile v;
  return v;
}

std::string roi_text(const Eigen::Vector3d& p) {
  std::ostringstream os;
  os.precision(17);
  os << p.x() << "," << p.y() << "," << p.z();
  return os.str();
}

std::size_t files_in(const std::string& dir) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file() ? 1 : 0;
  return n;
}

/// One line on stderr that contains `needle`, and a non-zero exit.
void check_fails(const test::RunResult& r, const std::string& needle) {
  INFO("stderr: " << r.err);
  CHECK(r.exit_code != 0);
  CHECK(r.err.find(needle) != std::string::npos);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(r.out.empty());
}

unveil::Cloud small_cloud() {
  unveil::Cloud c;
  for (int k = 0; k < 50; ++k) {
    unveil::Point p;
    p.x = 0.01f * static_cast<float>(k); p.y = 0.0f; p.z = 0.3f + 0.01f * static_cast<float>(k);
    p.r = k % 2 ? 200 : 62; p.g = k % 2 ? 28 : 128; p.b = k % 2 ? 32 : 42; p.a = 255;
    p.label = 0;
    c.push_back(p);
  }
  return c;
}

}  // namespace

TEST_CASE("cli stages: the shell pipeline gives the twist of the same stages in code", "[cli][stage][vine]") {
  const VineFile& v = vine();
  const std::string roi = roi_text(v.frame.p_r);
  const test::RunResult r = test::run_shell("\"$UNVEIL\" undersample --every 5 < '" + v.path +
                                            "' | \"$UNVEIL\" segment | \"$UNVEIL\" velocity --roi " + roi + " --radius 0.4");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  std::vector<std::string> keys;
  for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
  std::sort(keys.begin(), keys.end());
  CHECK(keys == std::vector<std::string>{"m", "n", "pairs", "u_c", "v_c1", "v_c2"});
  unveil::ControlParams params;
  const unveil::ControlOutput in_code = unveil::frame_pipeline(v.frame.full, v.frame.p_r, 5, {}, params);
  CHECK(j["n"].get<std::size_t>() == in_code.n);
  CHECK(j["m"].get<std::size_t>() == in_code.m);
  CHECK(j["pairs"].get<std::size_t>() == in_code.pairs);
  REQUIRE(in_code.pairs > 0);
  for (int k = 0; k < 6; ++k) {
    CHECK(j["v_c2"][k].get<double>() == Approx(in_code.v_c2(k)).epsilon(1e-12).margin(1e-14 * in_code.v_c2.norm()));
    CHECK(j["u_c"][k].get<double>() == Approx(in_code.u_c(k)).epsilon(1e-12).margin(1e-14 * in_code.u_c.norm()));
  }
  // Every pruning method gives the same pairs from the shell.
  for (const char* m : {"brute", "kdtree", "frustum"}) {
    const test::RunResult q = test::run_shell("\"$UNVEIL\" undersample --every 5 '" + v.path +
                                              "' | \"$UNVEIL\" segment - - | \"$UNVEIL\" velocity - --prune " + m +
                                              " --roi " + roi);
    REQUIRE(q.exit_code == 0);
    CHECK(nlohmann::json::parse(q.out)["pairs"].get<std::size_t>() == in_code.pairs);
  }
}

TEST_CASE("cli stages: files in and out, every output format", "[cli][stage]") {
  const std::string d = test::temp_dir();
  unveil::write_pcd(d + "/in.pcd", small_cloud(), true, false);
  for (const char* fmt : {"ascii", "binary", "binary_compressed"}) {
    INFO(fmt);
    REQUIRE(test::run_unveil(std::string("undersample --every 2 --format ") + fmt + " " + d + "/in.pcd " + d + "/u.pcd").exit_code == 0);
    const unveil::PcdCloud u = unveil::read_pcd(d + "/u.pcd");
    CHECK(u.cloud.size() == 25);
    CHECK(u.has_rgb);
    CHECK(!u.has_label);
  }
  REQUIRE(test::run_unveil("crop --max-range 0.5 " + d + "/in.pcd " + d + "/c.pcd").exit_code == 0);
  const auto c = unveil::read_pcd(d + "/c.pcd").cloud;
  CHECK(c.size() == unveil::crop(small_cloud(), 0.5).size());
  REQUIRE(test::run_unveil("voxel --leaf 0.05 " + d + "/in.pcd " + d + "/v.pcd").exit_code == 0);
  CHECK(unveil::read_pcd(d + "/v.pcd").cloud.size() == unveil::voxel(small_cloud(), 0.05).size());
  const test::RunResult s = test::run_unveil("segment --ooi-range 0.4 " + d + "/in.pcd " + d + "/s.pcd");
  REQUIRE(s.exit_code == 0);
  CHECK_THAT(s.err, Catch::Contains("beyond --ooi-range"));
  const unveil::PcdCloud seg = unveil::read_pcd(d + "/s.pcd");
  CHECK(seg.has_label);
  unveil::SegmentParams p;
  p.ooi_range_m = 0.4;
  const unveil::Cloud expect = unveil::segment(small_cloud(), p);
  REQUIRE(seg.cloud.size() == expect.size());
  for (std::size_t k = 0; k < expect.size(); ++k) CHECK(seg.cloud[k].label == expect[k].label);
  // Custom thresholds: green instead of red.
  REQUIRE(test::run_unveil("segment --hue 35,85 --sat 50,255 --val 20,255 --ooi-range 10 " + d + "/in.pcd " + d + "/g.pcd").exit_code == 0);
  std::size_t green = 0;
  for (const auto& q : unveil::read_pcd(d + "/g.pcd").cloud) green += q.label;
  CHECK(green == 25);
}

TEST_CASE("cli stages: empty and all-invalid clouds give empty results", "[cli][stage]") {
  const std::string d = test::temp_dir();
  unveil::write_pcd(d + "/empty.pcd", unveil::Cloud(), true, true);
  unveil::Cloud bad = small_cloud();
  for (auto& q : bad.points) q.x = q.y = q.z = 0.0f;
  bad[3].x = std::numeric_limits<float>::quiet_NaN();
  unveil::write_pcd(d + "/invalid.pcd", bad, true, true);
  for (const char* in : {"empty.pcd", "invalid.pcd"})
    for (const char* stage : {"undersample", "voxel", "crop", "segment"}) {
      INFO(stage << " " << in);
      const test::RunResult r = test::run_unveil(std::string(stage) + " " + d + "/" + in + " " + d + "/out.pcd");
      CHECK(r.exit_code == 0);
      CHECK(unveil::read_pcd(d + "/out.pcd").cloud.empty());
      const test::RunResult v = test::run_unveil(std::string("velocity --roi 0,0,0.4 ") + d + "/" + in);
      CHECK(v.exit_code == 0);
      CHECK(nlohmann::json::parse(v.out)["n"].get<int>() == 0);
    }
}

TEST_CASE("cli stages: bad input gives one line naming the file or field, and no output file", "[cli][stage]") {
  const std::string d = test::temp_dir();
  unveil::write_pcd(d + "/xyz.pcd", small_cloud(), false, false);
  unveil::write_pcd(d + "/rgb.pcd", small_cloud(), true, false);
  unveil::write_pcd(d + "/good.pcd", small_cloud(), true, true, unveil::PcdFormat::binary_compressed);
  const std::string good = unveil::read_file_bytes(d + "/good.pcd");
  test::write_text(d + "/trunc.pcd", good.substr(0, good.size() - 7));
  test::write_text(d + "/garbled.pcd", std::string("\x89PNG\r\n\x1a\n") + std::string(300, '\x07'));
  test::write_text(d + "/zero.pcd", "");
  const std::string out_dir = test::temp_dir();
  const std::string out = out_dir + "/out.pcd";
  const char* stages[] = {"undersample", "voxel", "crop", "segment"};
  for (const char* st : stages) {
    INFO(st);
    const std::string s(st);
    check_fails(test::run_unveil(s + " " + d + "/missing.pcd " + out), "missing.pcd");
    check_fails(test::run_unveil(s + " " + d + "/trunc.pcd " + out), "trunc.pcd");
    check_fails(test::run_unveil(s + " " + d + "/garbled.pcd " + out), "garbled.pcd");
    check_fails(test::run_unveil(s + " " + d + "/zero.pcd " + out), "zero.pcd");
    check_fails(test::run_unveil(s + " - " + out, ""), "<stdin>");
    check_fails(test::run_unveil(s + " --format zip " + d + "/good.pcd " + out), "--format");
  }
  check_fails(test::run_unveil("segment " + d + "/xyz.pcd " + out), "rgb");
  check_fails(test::run_unveil("velocity --roi 0,0,1 " + d + "/rgb.pcd"), "label");
  check_fails(test::run_unveil("velocity --roi 0,0,1 " + d + "/trunc.pcd"), "trunc.pcd");
  check_fails(test::run_unveil("velocity --roi 0,0,1 --prune octree " + d + "/good.pcd"), "--prune");
  check_fails(test::run_unveil("undersample --every 0 " + d + "/good.pcd " + out), "--every");
  check_fails(test::run_unveil("voxel --leaf 0 " + d + "/good.pcd " + out), "--leaf");
  check_fails(test::run_unveil("voxel --leaf 1e-9 " + d + "/good.pcd " + out), "--leaf");
  check_fails(test::run_unveil("crop --max-range -1 " + d + "/good.pcd " + out), "--max-range");
  check_fails(test::run_unveil("segment --hue 10,200 " + d + "/good.pcd " + out), "hue_hi");
  check_fails(test::run_unveil("segment --sat 200,100 " + d + "/good.pcd " + out), "sat_lo");
  check_fails(test::run_unveil("segment --val 1,2,3 " + d + "/good.pcd " + out), "--val");
  check_fails(test::run_unveil("segment --hue 1.5,9 " + d + "/good.pcd " + out), "--hue");
  check_fails(test::run_unveil("segment --ooi-range 0 " + d + "/good.pcd " + out), "ooi_range");
  // Nothing was written, not even a temporary file.
  CHECK(files_in(out_dir) == 0);
  // A failing write (missing directory) leaves nothing either.
  check_fails(test::run_unveil("crop " + d + "/good.pcd " + d + "/no/such/dir/out.pcd"), "out.pcd");
}

TEST_CASE("cli stages: an existing output file is replaced whole or not at all", "[cli][stage]") {
  const std::string d = test::temp_dir();
  unveil::write_pcd(d + "/in.pcd", small_cloud(), true, true);
  test::write_text(d + "/out.pcd", "previous");
  test::write_text(d + "/bad.pcd", "not a pcd");
  CHECK(test::run_unveil("crop " + d + "/bad.pcd " + d + "/out.pcd").exit_code != 0);
  CHECK(unveil::read_file_bytes(d + "/out.pcd") == "previous");
  CHECK(test::run_unveil("crop " + d + "/in.pcd " + d + "/out.pcd").exit_code == 0);
  CHECK(unveil::read_pcd(d + "/out.pcd").cloud.size() == 50);
  CHECK(files_in(d) == 3);
}

TEST_CASE("cli bench: --json has every documented key", "[cli][stage][bench]") {
  const test::RunResult r = test::run_unveil("bench --json --reps 1 --brute-reps 1 --brute-reps-full 0 --no-scaling");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"pipeline_ms_5x_1t", "pipeline_ms_5x_2t", "pipeline_ms_full_2t", "brute_ms_5x", "pruned_ms_5x",
                        "brute_over_pruned_5x", "brute_over_pruned_5x_1t", "n_5x", "m_5x", "pairs_5x", "scaling",
                        "simd", "read_ms_5x_2t", "pipeline_over_read_5x_1t", "pipeline_over_read_5x_2t"})
    CHECK(j.contains(k));
  CHECK(j["n_5x"].get<int>() > 0);
  CHECK(j["pairs_5x"].get<int>() > 0);
  CHECK(!j.contains("busy_worst_2t_over_1t"));  // only with --busy
  // The 5x pipeline reads every 5th point and more: the read alone is its floor's measure.
  CHECK(j["pipeline_over_read_5x_2t"].get<double>() ==
        Approx(j["pipeline_ms_5x_2t"].get<double>() / j["read_ms_5x_2t"].get<double>()));
  // The path taken is the one the CPU supports best.
  CHECK(j["simd"].get<std::string>() == unveil::to_string(unveil::simd_path()));
}

TEST_CASE("cli bench: UNVEIL_SIMD forces the frustum kernel's path, refuses an unknown one", "[cli][stage][bench]") {
  for (unveil::SimdPath s : unveil::all_simd_paths()) {
    const std::string name = unveil::to_string(s);
    INFO(name);
    const test::RunResult r = test::run_shell("UNVEIL_SIMD=" + name +
                                              " \"$UNVEIL\" bench --json --reps 1 --brute-reps 1 --brute-reps-full 0 --no-scaling");
    if (!unveil::simd_supported(s)) {  // a path this CPU lacks: refused, one line
      CHECK(r.exit_code != 0);
      CHECK(r.err.find("UNVEIL_SIMD=" + name) != std::string::npos);
      continue;
    }
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(nlohmann::json::parse(r.out)["simd"].get<std::string>() == name);
  }
  const test::RunResult bad = test::run_shell("UNVEIL_SIMD=sse9 \"$UNVEIL\" bench --reps 1 --no-scaling");
  CHECK(bad.exit_code != 0);
  CHECK(bad.out.empty());
  CHECK(bad.err.find("UNVEIL_SIMD='sse9' is not one of auto, avx512, avx2, baseline") != std::string::npos);
  CHECK(std::count(bad.err.begin(), bad.err.end(), '\n') == 1);
}

TEST_CASE("cli bench: --busy times every row again beside a busy thread", "[cli][stage][bench]") {
  const test::RunResult r =
      test::run_unveil("bench --json --busy --reps 1 --brute-reps 1 --brute-reps-full 0 --no-scaling");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  double worst = 0.0;
  for (const auto& row : j["stages"]) {
    INFO(row["what"].get<std::string>());
    CHECK(row["ms_1t_busy"].get<double>() > 0.0);
    CHECK(row["ms_2t_busy"].get<double>() > 0.0);
    worst = std::max(worst, row["ms_2t_busy"].get<double>() / row["ms_1t_busy"].get<double>());
  }
  CHECK(j["busy_worst_2t_over_1t"].get<double>() == Approx(worst));
  // The text table shows the busy columns beside the idle ones.
  const test::RunResult t = test::run_unveil("bench --busy --reps 1 --brute-reps 1 --brute-reps-full 0 --no-scaling");
  REQUIRE(t.exit_code == 0);
  CHECK(t.out.find("2t busy") != std::string::npos);
  CHECK(t.out.find("frustum kernel: ") != std::string::npos);
}

TEST_CASE("cli bench: the growth rows cover 1/4 .. 4x points, the 1x row is the 5x frame's", "[cli][stage][bench]") {
  const test::RunResult r = test::run_unveil("bench --json --reps 1 --brute-reps 1 --brute-reps-full 0");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  const auto& s = j["scaling"];
  REQUIRE(s.size() == 5);
  const double one = s[2]["points"].get<double>();
  const double factors[] = {0.25, 0.5, 1.0, 2.0, 4.0};
  for (std::size_t k = 0; k < 5; ++k) {
    INFO("row " << k);
    CHECK(s[k]["points"].get<double>() == Approx(factors[k] * one).epsilon(0.01));
    for (const char* key : {"ms", "ms_cold", "v_c2_ms", "read_ms"}) CHECK(s[k][key].get<double>() > 0.0);
    if (k > 0) CHECK(s[k]["pairs"].get<std::size_t>() > s[k - 1]["pairs"].get<std::size_t>());
  }
  // The 1x row is the frame of the other rows: the same n, m and pairs as the 5x v_c2.
  CHECK(s[2]["n"] == j["n_5x"]);
  CHECK(s[2]["m"] == j["m_5x"]);
  CHECK(s[2]["pairs"] == j["pairs_5x"]);
  // The cost model t = a points + b pairs: at the least-squares optimum the relative residuals
  // r_k = (a points_k + b pairs_k) / t_k - 1 are orthogonal to both columns (points_k / t_k and
  // pairs_k / t_k), and the reported worst residual is the largest |r_k|.
  for (const char* kind : {"warm", "cold"}) {
    INFO(kind);
    const auto& f = j["growth_fit"][kind];
    const double a = f["ns_per_point"].get<double>() * 1e-6, b = f["ns_per_pair"].get<double>() * 1e-6;  // ms
    const char* key = std::string(kind) == "warm" ? "ms" : "ms_cold";
    double dot_points = 0.0, dot_pairs = 0.0, scale_points = 0.0, scale_pairs = 0.0, worst = 0.0;
    for (std::size_t k = 0; k < 5; ++k) {
      const double t = s[k][key].get<double>(), p = s[k]["points"].get<double>(), q = s[k]["pairs"].get<double>();
      const double res = (a * p + b * q) / t - 1.0;
      dot_points += res * p / t;
      dot_pairs += res * q / t;
      scale_points += p / t;
      scale_pairs += q / t;
      worst = std::max(worst, std::abs(res));
    }
    CHECK(std::abs(dot_points) <= 1e-9 * scale_points);
    CHECK(std::abs(dot_pairs) <= 1e-9 * scale_pairs);
    CHECK(f["max_rel_residual"].get<double>() == Approx(worst).epsilon(1e-9));
    CHECK(f["fits"].get<bool>() == (worst <= 0.10));  // within 10 %
  }
}
