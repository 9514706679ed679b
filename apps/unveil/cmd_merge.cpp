// unveil merge: the summary of a whole `unveil sim` run from its shards' output directories
// (`unveil sim --shard I/K --out DIR`). Reads each DIR/summary.json and DIR/scenes.csv, checks
// that the shards are one run (every key of summary.json that is not a per-shard figure is the
// same: seed, controller, preset, parameters, scenes_total) and that their scenes tile
// 0..scenes_total-1 without gap or overlap, then runs the same summarize() on the scenes in index
// order and prints the JSON the whole run prints: the same keys and values, but "shard" "1/1",
// "jobs" the largest of the shards' and "wall_time_s" the sum of theirs.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>

#include "registry.hpp"
#include "sim_summary.hpp"
#include "unveil/core/error.hpp"

namespace unveil::app {
namespace {

namespace fs = std::filesystem;

struct Shard {
  std::string dir;
  nlohmann::json summary;
  std::uint64_t first = 0, scenes = 0;
  std::vector<SceneResult> results;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw Error(p.string() + ": cannot read (is this an `unveil sim --out` directory of a finished run?)");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

std::uint64_t whole_number(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.contains(key) || !j[key].is_number_unsigned())
    throw Error(where + ": no whole number '" + key + "' (not an `unveil sim` summary)");
  return j[key].get<std::uint64_t>();
}

Shard read_shard(const std::string& dir) {
  Shard s;
  s.dir = dir;
  const std::string json_path = (fs::path(dir) / "summary.json").string();
  try {
    s.summary = nlohmann::json::parse(slurp(json_path));
  } catch (const nlohmann::json::exception& e) {
    throw Error(json_path + ": not JSON: " + e.what());
  }
  if (!s.summary.is_object()) throw Error(json_path + ": not a JSON object");
  s.first = whole_number(s.summary, "first_scene", json_path);
  s.scenes = whole_number(s.summary, "scenes", json_path);
  whole_number(s.summary, "scenes_total", json_path);
  if (!s.summary.contains("controller") || !s.summary["controller"].is_string())
    throw Error(json_path + ": no 'controller' (not an `unveil sim` summary)");
  const std::string controller = s.summary["controller"].get<std::string>();

  const std::string csv_path = (fs::path(dir) / "scenes.csv").string();
  std::istringstream csv(slurp(csv_path));
  std::string line;
  for (std::size_t n = 1; std::getline(csv, line); ++n) {
    if (line.empty()) continue;
    if (n == 1 && line + "\n" == sim_csv_header()) continue;
    const std::string where = csv_path + ":" + std::to_string(n);
    std::string row_controller;
    SceneResult r = parse_sim_csv_row(line, where, row_controller);
    if (row_controller != controller)
      throw Error(where + ": controller '" + row_controller + "', the summary says '" + controller + "'");
    if (r.index != s.first + s.results.size())
      throw Error(where + ": scene " + std::to_string(r.index) + ", expected " +
                  std::to_string(s.first + s.results.size()));
    s.results.push_back(r);
  }
  if (s.results.size() != s.scenes)
    throw Error(csv_path + ": " + std::to_string(s.results.size()) + " scenes, summary.json says " +
                std::to_string(s.scenes));
  return s;
}

/// summary.json without the keys that differ from shard to shard: what makes the shards one run.
nlohmann::json run_identity(nlohmann::json j) {
  for (const auto& k : summary_keys()) j.erase(k);
  for (const char* k : {"shard", "first_scene", "jobs", "wall_time_s"}) j.erase(k);
  return j;
}

std::string scene_range(std::uint64_t first, std::uint64_t end) {
  return end > first ? std::to_string(first) + ".." + std::to_string(end - 1) : "none";
}

int run(const std::vector<std::string>& dirs) {
  std::vector<Shard> shards;
  for (const auto& d : dirs) shards.push_back(read_shard(d));
  const nlohmann::json identity = run_identity(shards.front().summary);
  for (const auto& s : shards) {
    const nlohmann::json other = run_identity(s.summary);
    if (other == identity) continue;
    for (const auto& item : identity.items()) {
      if (!other.contains(item.key()) || other[item.key()] != item.value())
        throw Error(s.dir + ": not the same run as " + shards.front().dir + ": " + item.key() + " " +
                    (other.contains(item.key()) ? other[item.key()].dump() : "missing") + " vs " + item.value().dump());
    }
    throw Error(s.dir + ": not the same run as " + shards.front().dir + " (its summary.json has other keys)");
  }
  std::stable_sort(shards.begin(), shards.end(), [](const Shard& a, const Shard& b) { return a.first < b.first; });
  const std::uint64_t total = identity["scenes_total"].get<std::uint64_t>();
  std::uint64_t next = 0;
  for (const auto& s : shards) {
    if (s.first > next)
      throw Error("scenes " + scene_range(next, s.first) + " are in none of the shards (the next, " + s.dir +
                  ", starts at " + std::to_string(s.first) + ")");
    if (s.first < next)
      throw Error(s.dir + ": scenes " + scene_range(s.first, std::min(next, s.first + s.scenes)) +
                  " are also in another shard");
    next = s.first + s.scenes;
  }
  if (next != total)
    throw Error("scenes " + scene_range(next, total) + " of " + std::to_string(total) + " are in none of the shards");

  std::vector<SceneResult> all;
  all.reserve(total);
  double wall = 0.0;
  std::int64_t jobs = 0;
  for (const auto& s : shards) {
    all.insert(all.end(), s.results.begin(), s.results.end());
    if (s.summary.contains("wall_time_s") && s.summary["wall_time_s"].is_number())
      wall += s.summary["wall_time_s"].get<double>();
    if (s.summary.contains("jobs") && s.summary["jobs"].is_number_integer())
      jobs = std::max(jobs, s.summary["jobs"].get<std::int64_t>());
  }
  nlohmann::json j = identity;
  put_summary(j, summarize(all));
  j["shard"] = "1/1";
  j["first_scene"] = std::uint64_t{0};
  j["jobs"] = jobs;
  j["wall_time_s"] = wall;
  std::cout << j.dump() << std::endl;
  return 0;
}

const Registrar reg(
    "merge",
    "The summary JSON of a whole `unveil sim` run from its shards' --out directories (refuses shards of "
    "different runs, overlaps and gaps)",
    [](CLI::App& sub) -> std::function<int()> {
      auto dirs = std::make_shared<std::vector<std::string>>();
      sub.add_option("DIR", *dirs, "the `unveil sim --shard I/K --out DIR` directories, in any order")->required();
      return [dirs] { return run(*dirs); };
    });

}  // namespace
}  // namespace unveil::app
