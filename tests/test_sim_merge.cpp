// `unveil merge`: the summary of a whole `unveil sim` run rebuilt from its shards' --out
// directories must be the whole run's own summary, key for key and value for value (all but the
// wall time and the thread count), and shards that are not one run, overlap or leave a gap are
// refused with one line on stderr.
#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <string>

#include "support.hpp"

namespace {

/// The sim run of these tests; `other` replaces one of its options.
std::string sim_args(const std::string& seed = "--seed 5", const std::string& controller = "--controller paper",
                     const std::string& extra = "") {
  return "sim --scenes 37 " + seed + " " + controller + " --no-figures " + extra;
}
const std::string kRun = sim_args();

/// Runs the 4 shards of kRun into DIR/s1..s4 under GNU parallel; returns the shell's exit code
/// (non-zero if any shard failed).
int run_shards(const std::string& dir) {
  return test::run_four_shards_under_parallel("\"$UNVEIL\" " + kRun + " --jobs 1 --shard {}/4 --out \"" + dir +
                                              "/s{}\" > /dev/null");
}

nlohmann::json without_timing(nlohmann::json j) {
  j.erase("wall_time_s");
  j.erase("jobs");
  return j;
}

}  // namespace

TEST_CASE("merge: four sim shards merge into the whole run's summary", "[sim][cli][merge]") {
  const std::string d = test::temp_dir();
  const auto whole = test::run_unveil(kRun + " --jobs 2 --out '" + d + "/whole'");
  REQUIRE(whole.exit_code == 0);
  REQUIRE(run_shards(d) == 0);
  // Given in any order.
  const auto merged = test::run_unveil("merge '" + d + "/s3' '" + d + "/s1' '" + d + "/s4' '" + d + "/s2'");
  INFO(merged.err);
  REQUIRE(merged.exit_code == 0);
  const nlohmann::json m = nlohmann::json::parse(merged.out);
  const nlohmann::json w = nlohmann::json::parse(whole.out);
  CHECK(without_timing(m) == without_timing(w));
  CHECK(m["scenes"] == 37);
  CHECK(m["shard"] == "1/1");
  CHECK(m["jobs"] == 1);
  // The shards' rows, concatenated in shard order, are the whole run's scenes.csv (shard 1 writes
  // the header).
  std::string rows;
  for (const char* s : {"/s1", "/s2", "/s3", "/s4"}) rows += test::read_file(d + s + "/scenes.csv");
  CHECK(rows == test::read_file(d + "/whole/scenes.csv"));
  // Not a trivially equal pair: the shards alone summarize differently from the whole.
  const nlohmann::json s1 = nlohmann::json::parse(test::read_file(d + "/s1/summary.json"));
  CHECK(s1["scenes"] != w["scenes"]);
  CHECK(s1["initial_visible_mean"] != w["initial_visible_mean"]);

  // A single shard, or the whole run alone, merges to itself.
  const auto self = test::run_unveil("merge '" + d + "/whole'");
  REQUIRE(self.exit_code == 0);
  CHECK(without_timing(nlohmann::json::parse(self.out)) == without_timing(w));
}

TEST_CASE("merge: refuses gaps, overlaps and shards of other runs", "[sim][cli][merge]") {
  const std::string d = test::temp_dir();
  REQUIRE(run_shards(d) == 0);
  const std::string s1 = "'" + d + "/s1'", s2 = "'" + d + "/s2'", s3 = "'" + d + "/s3'", s4 = "'" + d + "/s4'";

  const auto gap = test::run_unveil("merge " + s1 + " " + s2 + " " + s4);
  CHECK(gap.exit_code == 1);
  CHECK(gap.err.find("in none of the shards") != std::string::npos);
  const auto tail = test::run_unveil("merge " + s1 + " " + s2 + " " + s3);
  CHECK(tail.exit_code == 1);
  CHECK(tail.err.find("of 37 are in none of the shards") != std::string::npos);
  const auto twice = test::run_unveil("merge " + s1 + " " + s2 + " " + s2 + " " + s3 + " " + s4);
  CHECK(twice.exit_code == 1);
  CHECK(twice.err.find("also in another shard") != std::string::npos);

  // A whole run of the same scenes overlaps every shard.
  REQUIRE(test::run_unveil(kRun + " --out '" + d + "/whole'").exit_code == 0);
  const auto overlap = test::run_unveil("merge " + s1 + " '" + d + "/whole'");
  CHECK(overlap.exit_code == 1);
  CHECK(overlap.err.find("also in another shard") != std::string::npos);

  // Shard 2 of another seed, of another controller, of another parameter.
  for (const std::string& other : {sim_args("--seed 6"), sim_args("--seed 5", "--controller reach-only"),
                                   sim_args("--seed 5", "--controller paper", "--r-hat-min 0.02"),
                                   sim_args("--seed 5", "--controller paper", "--dt 0.001")}) {
    const std::string od = d + "/other";
    std::filesystem::remove_all(od);
    INFO(other);
    REQUIRE(test::run_unveil(other + " --shard 2/4 --out '" + od + "'").exit_code == 0);
    const auto mixed = test::run_unveil("merge " + s1 + " '" + od + "' " + s3 + " " + s4);
    CHECK(mixed.exit_code == 1);
    CHECK(mixed.err.find("not the same run") != std::string::npos);
    CHECK(std::count(mixed.err.begin(), mixed.err.end(), '\n') == 1);
  }

  // A shard that did not finish (no summary.json) and a scenes.csv cut short.
  std::filesystem::remove(d + "/s4/summary.json");
  const auto unfinished = test::run_unveil("merge " + s1 + " " + s2 + " " + s3 + " " + s4);
  CHECK(unfinished.exit_code == 1);
  CHECK(unfinished.err.find("summary.json") != std::string::npos);
  const std::string csv = test::read_file(d + "/s3/scenes.csv");
  test::write_text(d + "/s3/scenes.csv", csv.substr(0, csv.size() / 2));
  const auto torn = test::run_unveil("merge " + s1 + " " + s2 + " " + s3);
  CHECK(torn.exit_code == 1);
  CHECK(torn.err.find("scenes.csv") != std::string::npos);
}
