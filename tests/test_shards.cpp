// `unveil vine-bench` and `unveil replay` shards run under GNU parallel: their rows (lines) are
// the whole run's, and `unveil merge` of the four gives what the whole run prints (the summary
// JSON for vine-bench, key for key and value for value but the wall time and the thread count;
// the lines for replay, but the timing "ms"); shards of other runs or kinds, overlaps and gaps
// are refused with one line on stderr. (`unveil sim` shards: test_sim_merge.cpp.)
#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "support.hpp"

namespace fs = std::filesystem;

namespace {

/// A few short scenes: five scenes of 1.5 s, enough for the stalk to be detected in some; `run`
/// replaces the run's parameters (--first, --duration, --latency, --controller).
std::string vine_bench_args(const std::string& extra = "",
                            const std::string& run = "--first 1000 --duration 1.5 --latency 50") {
  return "vine-bench --scenes 5 " + run + " --no-figures --quiet --json " + extra;
}

/// scenes.csv without its last column (wall_s, the scene's own wall time).
std::string without_wall(const std::string& csv) {
  std::istringstream in(csv);
  std::string line, out;
  while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

nlohmann::json without_timing(nlohmann::json j) {
  j.erase("wall_s");
  j.erase("jobs");
  return j;
}

std::string without_ms(const std::string& out) { return test::json_lines_without(out, {"ms"}); }

/// `unveil merge ARGS` refused with one line on stderr containing `what`.
void check_refused(const std::string& args, const std::string& what) {
  const auto r = test::run_unveil("merge " + args);
  INFO("merge " << args << "\n" << r.err);
  CHECK(r.exit_code == 1);
  CHECK(r.out.empty());
  CHECK(r.err.find(what) != std::string::npos);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
}

}  // namespace

TEST_CASE("shards: four vine-bench shards under GNU parallel merge into the whole run", "[vine][cli][merge]") {
  const std::string d = test::temp_dir();
  const auto whole = test::run_unveil(vine_bench_args("--jobs 2 --out '" + d + "/whole'"));
  INFO(whole.err);
  REQUIRE(whole.exit_code == 0);
  REQUIRE(test::run_four_shards_under_parallel("\"$UNVEIL\" " + vine_bench_args() + " --shard {}/4 --out \"" + d +
                                               "/s{}\" > \"" + d + "/s{}.json\"") == 0);
  std::string rows;
  for (const char* s : {"/s1", "/s2", "/s3", "/s4"}) rows += test::read_file(d + s + "/scenes.csv");
  CHECK(without_wall(rows) == without_wall(test::read_file(d + "/whole/scenes.csv")));

  const std::string s1 = "'" + d + "/s1'", s2 = "'" + d + "/s2'", s3 = "'" + d + "/s3'", s4 = "'" + d + "/s4'";
  const auto merged = test::run_unveil("merge " + s4 + " " + s2 + " " + s1 + " " + s3);
  INFO(merged.err);
  REQUIRE(merged.exit_code == 0);
  const nlohmann::json m = nlohmann::json::parse(merged.out);
  const nlohmann::json w = nlohmann::json::parse(whole.out);
  CHECK(without_timing(m) == without_timing(w));
  CHECK(m["shard"] == "1/1");
  CHECK(m["jobs"] == 1);
  CHECK(m["seeds"] == nlohmann::json::array({1000, 1004}));
  // Not a trivially equal pair: a shard alone summarizes differently, and the scenes differ.
  const nlohmann::json one = nlohmann::json::parse(test::read_file(d + "/s2.json"));
  CHECK(one["scenes"] != w["scenes"]);
  CHECK(one["final_visible_mean"] != w["final_visible_mean"]);
  CHECK(w["detected"].get<int>() > 0);
  // The whole run's directory merges to itself.
  const auto self = test::run_unveil("merge '" + d + "/whole'");
  REQUIRE(self.exit_code == 0);
  CHECK(without_timing(nlohmann::json::parse(self.out)) == without_timing(w));

  check_refused(s1 + " " + s2 + " " + s4, "are in none of the shards");
  check_refused(s1 + " " + s2 + " " + s3, "of 5 are in none of the shards");
  check_refused(s1 + " " + s2 + " " + s3 + " " + s3 + " " + s4, "also in another shard");
  check_refused(s1 + " '" + d + "/whole'", "also in another shard");
  // Shard 2 of a run with another duration, latency, controller or first seed (run two at a time).
  const std::vector<std::string> others = {"--first 1000 --duration 1 --latency 50",
                                           "--first 1000 --duration 1.5 --latency 40",
                                           "--first 1000 --duration 1.5 --latency 50 --controller reach-only",
                                           "--first 1001 --duration 1.5 --latency 50"};
  std::string jobs;
  for (std::size_t k = 0; k < others.size(); ++k)
    jobs += "\"$UNVEIL\" " + vine_bench_args("--shard 2/4 --out '" + d + "/other" + std::to_string(k) + "' > /dev/null", others[k]) +
            (k % 2 == 0 ? " & " : "; wait; ");
  REQUIRE(test::run_shell(jobs).exit_code == 0);
  for (std::size_t k = 0; k < others.size(); ++k) {
    INFO(others[k]);
    REQUIRE(fs::exists(d + "/other" + std::to_string(k) + "/summary.json"));
    check_refused(s1 + " '" + d + "/other" + std::to_string(k) + "' " + s3 + " " + s4, "not the same run");
  }
  // A scenes.csv row written otherwise than vine-bench writes it (the same double, in fewer digits).
  std::string csv = test::read_file(d + "/s3/scenes.csv");
  const std::size_t radius = csv.find(",0.40000000000000002,");
  REQUIRE(radius != std::string::npos);
  csv.replace(radius, 21, ",0.4,");
  test::write_text(d + "/s3/scenes.csv", csv);
  check_refused(s1 + " " + s2 + " " + s3 + " " + s4, "does not read back to itself");
}

TEST_CASE("shards: four replay shards under GNU parallel merge into the whole run's lines", "[replay][cli][merge]") {
  const std::string d = test::temp_dir();
  const std::string rec = test::source_path("data/vine_run");
  const auto whole = test::run_unveil("replay '" + rec + "'");
  REQUIRE(whole.exit_code == 0);
  REQUIRE(test::run_four_shards_under_parallel("\"$UNVEIL\" replay '" + rec + "' --shard {}/4 > \"" + d +
                                               "/r{}.jsonl\"") == 0);
  const std::string r1 = "'" + d + "/r1.jsonl'", r2 = "'" + d + "/r2.jsonl'", r3 = "'" + d + "/r3.jsonl'",
                    r4 = "'" + d + "/r4.jsonl'";
  std::string cat;
  for (const char* r : {"/r1.jsonl", "/r2.jsonl", "/r3.jsonl", "/r4.jsonl"}) cat += test::read_file(d + r);
  CHECK(without_ms(cat) == without_ms(whole.out));
  const auto merged = test::run_unveil("merge " + r3 + " " + r1 + " " + r4 + " " + r2);
  INFO(merged.err);
  REQUIRE(merged.exit_code == 0);
  CHECK(without_ms(merged.out) == without_ms(whole.out));
  CHECK(merged.out == cat);  // each line as its shard printed it
  const auto lines = test::json_lines(whole.out);
  REQUIRE(lines.size() >= 4);
  for (std::size_t k = 0; k < lines.size(); ++k) CHECK(lines[k]["seq"] == nlohmann::json::array({k, lines.size()}));

  check_refused(r1 + " " + r2 + " " + r4, "are in none of the files");
  check_refused(r1 + " " + r2 + " " + r3, "of " + std::to_string(lines.size()) + " are in none of the files");
  check_refused(r1 + " " + r2 + " " + r2 + " " + r3 + " " + r4, "in two of the lines");
  // A shard of the same recording replayed with other options, and one of another recording
  // (a copy with one frame's row changed).
  REQUIRE(test::run_unveil("replay '" + rec + "' --clamps --shard 2/4 > '" + d + "/clamps.jsonl'").exit_code == 0);
  check_refused(r1 + " '" + d + "/clamps.jsonl' " + r3 + " " + r4, "other keys");
  const std::string copy = d + "/copy";
  fs::copy(rec, copy, fs::copy_options::recursive);
  std::string frames = test::read_file(copy + "/frames.csv");
  const std::size_t unwritten = frames.find("\n1,,0.068");  // frame 1 has no file: not replayed
  REQUIRE(unwritten != std::string::npos);
  frames.replace(unwritten, 9, "\n1,,0.069");
  test::write_text(copy + "/frames.csv", frames);
  REQUIRE(test::run_unveil("replay '" + copy + "' --shard 2/4 > '" + d + "/copy.jsonl'").exit_code == 0);
  check_refused(r1 + " '" + d + "/copy.jsonl' " + r3 + " " + r4, "not the same recording");
  // Mixed kinds.
  REQUIRE(test::run_unveil("sim --scenes 4 --no-figures --out '" + d + "/sim' > /dev/null").exit_code == 0);
  check_refused(r1 + " '" + d + "/sim'", "of one kind");
}
