// unveil merge: the output of a whole run from its shards' outputs, for the three commands that
// take --shard I/K:
//   `unveil sim --shard I/K --out DIR`        DIR: summary.json and scenes.csv;
//   `unveil vine-bench --shard I/K --out DIR` DIR: summary.json and scenes.csv;
//   `unveil replay REC --shard I/K > FILE`    FILE: the JSON lines (replay_lines.hpp).
// The kind is told by what is given (a directory and its summary.json's keys, or a file), and all
// must be of one kind. The shards must be of one run: for sim and vine-bench every key of
// summary.json that is not a figure of the scenes or of the shard itself is the same (seed or
// first seed, controller, preset, latency, duration, parameters, the scenes' count), for replay
// every line names the same recording and has the same keys; and together they cover the whole
// run's scenes (frames) once each, without gap or overlap.
// Printed: for sim and vine-bench the summary JSON the whole run prints, computed by the same code
// from the scenes in index order, with "shard" "1/1", "jobs" the largest of the shards' and the
// wall time the sum of theirs; for replay the whole run's lines in its order (each line as its
// shard printed it).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "registry.hpp"
#include "sim_summary.hpp"
#include "unveil/core/error.hpp"
#include "unveil/sim/paper_sim.hpp"
#include "unveil/sim/vine_bench.hpp"
#include "vine_bench_summary.hpp"

namespace unveil::app {
namespace {

namespace fs = std::filesystem;

enum class Kind { sim, vine_bench, replay };

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::sim: return "an `unveil sim --out` directory";
    case Kind::vine_bench: return "an `unveil vine-bench --out` directory";
    case Kind::replay: return "a file of `unveil replay` lines";
  }
  return "";
}

std::string slurp(const fs::path& p, const char* what) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw Error(p.string() + ": cannot read (is this " + what + " of a finished run?)");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

std::uint64_t whole_number(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.contains(key) || !j[key].is_number_unsigned())
    throw Error(where + ": no whole number '" + key + "'");
  return j[key].get<std::uint64_t>();
}

std::string string_key(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.contains(key) || !j[key].is_string()) throw Error(where + ": no '" + key + "'");
  return j[key].get<std::string>();
}

nlohmann::json read_json_file(const fs::path& p, const char* what) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(slurp(p, what));
  } catch (const nlohmann::json::exception& e) {
    throw Error(p.string() + ": not JSON: " + e.what());
  }
  if (!j.is_object()) throw Error(p.string() + ": not a JSON object");
  return j;
}

Kind kind_of(const std::string& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) return Kind::replay;
  if (!fs::is_directory(path, ec)) throw Error(path + ": no such file or directory");
  const fs::path summary = fs::path(path) / "summary.json";
  const nlohmann::json j = read_json_file(summary, "an `unveil sim` or `unveil vine-bench` --out directory");
  if (j.contains("success_rate") && j.contains("first_scene")) return Kind::sim;
  if (j.contains("unveiled_rate") && j.contains("latency_ms")) return Kind::vine_bench;
  throw Error(summary.string() + ": neither an `unveil sim` nor an `unveil vine-bench` summary");
}

// ------------------------------------------------------------------------------------------------
// sim and vine-bench: a directory per shard

struct Shard {
  std::string dir;
  nlohmann::json summary;
  std::uint64_t first = 0, scenes = 0;  ///< the shard's scenes [first, first + scenes) of the run
  std::vector<SceneResult> sim;
  std::vector<sim::VineBenchScene> vine;
};

/// The lines of DIR/scenes.csv but a first line equal to one of `headers`, with their FILE:LINE.
std::vector<std::pair<std::string, std::string>> csv_rows(const std::string& dir, const std::vector<std::string>& headers) {
  const std::string path = (fs::path(dir) / "scenes.csv").string();
  std::istringstream csv(slurp(path, "an --out directory"));
  std::vector<std::pair<std::string, std::string>> rows;
  std::string line;
  for (std::size_t n = 1; std::getline(csv, line); ++n) {
    if (line.empty()) continue;
    if (n == 1 && std::find(headers.begin(), headers.end(), line + "\n") != headers.end()) continue;
    rows.emplace_back(line, path + ":" + std::to_string(n));
  }
  return rows;
}

void check_row_controller(const std::string& row, const std::string& summary, const std::string& where) {
  if (row != summary) throw Error(where + ": controller '" + row + "', the summary says '" + summary + "'");
}

void check_row_count(const Shard& s, std::size_t rows) {
  if (rows != s.scenes)
    throw Error((fs::path(s.dir) / "scenes.csv").string() + ": " + std::to_string(rows) + " scenes, summary.json says " +
                std::to_string(s.scenes));
}

Shard read_sim_shard(const std::string& dir) {
  Shard s;
  s.dir = dir;
  const std::string json_path = (fs::path(dir) / "summary.json").string();
  s.summary = read_json_file(json_path, "an `unveil sim --out` directory");
  s.first = whole_number(s.summary, "first_scene", json_path);
  s.scenes = whole_number(s.summary, "scenes", json_path);
  whole_number(s.summary, "scenes_total", json_path);
  const std::string controller = string_key(s.summary, "controller", json_path);
  for (const auto& [line, where] : csv_rows(dir, {sim_csv_header()})) {
    std::string row_controller;
    SceneResult r = parse_sim_csv_row(line, where, row_controller);
    check_row_controller(row_controller, controller, where);
    if (r.index != s.first + s.sim.size())
      throw Error(where + ": scene " + std::to_string(r.index) + ", expected " + std::to_string(s.first + s.sim.size()));
    s.sim.push_back(r);
  }
  check_row_count(s, s.sim.size());
  return s;
}

/// "I/K" of a summary.json.
std::pair<std::size_t, std::size_t> shard_of(const nlohmann::json& j, const std::string& where) {
  const std::string text = string_key(j, "shard", where);
  std::size_t i = 0, k = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%zu/%zu%c", &i, &k, &tail) != 2 || i < 1 || i > k)
    throw Error(where + ": shard '" + text + "' is not I/K with 1 <= I <= K");
  return {i, k};
}

Shard read_vine_bench_shard(const std::string& dir) {
  Shard s;
  s.dir = dir;
  const std::string json_path = (fs::path(dir) / "summary.json").string();
  s.summary = read_json_file(json_path, "an `unveil vine-bench --out` directory");
  const std::uint64_t total = whole_number(s.summary, "scenes_total", json_path);
  const std::uint64_t first_seed = whole_number(s.summary, "first", json_path);
  const auto [i, k] = shard_of(s.summary, json_path);
  const auto [begin, end] = shard_range(total, i, k);  // the slice `unveil vine-bench --shard I/K` ran
  s.first = begin;
  s.scenes = end - begin;
  const std::string controller = string_key(s.summary, "controller", json_path);
  const bool ceiling = s.summary.contains("ceiling_reached");
  for (const auto& [line, where] : csv_rows(dir, {sim::vine_bench_csv_header(ceiling)})) {
    std::string row_controller;
    sim::VineBenchScene r = parse_vine_bench_csv_row(line, ceiling, where, row_controller);
    check_row_controller(row_controller, controller, where);
    const std::uint64_t expected = first_seed + s.first + s.vine.size();
    if (r.seed != expected)
      throw Error(where + ": seed " + std::to_string(r.seed) + ", expected " + std::to_string(expected));
    s.vine.push_back(std::move(r));
  }
  check_row_count(s, s.vine.size());
  return s;
}

/// summary.json without the keys that differ from shard to shard: what makes the shards one run.
nlohmann::json run_identity(nlohmann::json j, Kind kind) {
  if (kind == Kind::sim) {
    for (const auto& k : summary_keys()) j.erase(k);
    for (const char* k : {"shard", "first_scene", "jobs", "wall_time_s"}) j.erase(k);
  } else {
    const bool ceiling = j.contains("ceiling_reached");
    for (const auto& k : vine_bench_summary_keys(true)) j.erase(k);
    for (const char* k : {"shard", "jobs", "wall_s"}) j.erase(k);
    j["--ceiling"] = ceiling;  // compared like the others, not printed
  }
  return j;
}

void check_one_run(const std::vector<Shard>& shards, const nlohmann::json& identity, Kind kind) {
  for (const auto& s : shards) {
    const nlohmann::json other = run_identity(s.summary, kind);
    if (other == identity) continue;
    for (const auto& item : identity.items()) {
      if (!other.contains(item.key()) || other[item.key()] != item.value())
        throw Error(s.dir + ": not the same run as " + shards.front().dir + ": " + item.key() + " " +
                    (other.contains(item.key()) ? other[item.key()].dump() : "missing") + " vs " + item.value().dump());
    }
    throw Error(s.dir + ": not the same run as " + shards.front().dir + " (its summary.json has other keys)");
  }
}

std::string index_range(std::uint64_t first, std::uint64_t end) {
  if (end <= first) return "none";
  return end == first + 1 ? std::to_string(first) : std::to_string(first) + ".." + std::to_string(end - 1);
}

/// `shards` sorted by their first scene cover [0, total) once: else the gap or the overlap.
void check_tiling(const std::vector<Shard>& shards, std::uint64_t total) {
  std::uint64_t next = 0;
  for (const auto& s : shards) {
    if (s.first > next)
      throw Error("scenes " + index_range(next, s.first) + " are in none of the shards (the next, " + s.dir +
                  ", starts at " + std::to_string(s.first) + ")");
    if (s.first < next)
      throw Error(s.dir + ": scenes " + index_range(s.first, std::min(next, s.first + s.scenes)) +
                  " are also in another shard");
    next = s.first + s.scenes;
  }
  if (next != total)
    throw Error("scenes " + index_range(next, total) + " of " + std::to_string(total) + " are in none of the shards");
}

int merge_scene_dirs(const std::vector<std::string>& dirs, Kind kind) {
  std::vector<Shard> shards;
  for (const auto& d : dirs) shards.push_back(kind == Kind::sim ? read_sim_shard(d) : read_vine_bench_shard(d));
  nlohmann::json identity = run_identity(shards.front().summary, kind);
  check_one_run(shards, identity, kind);
  std::stable_sort(shards.begin(), shards.end(), [](const Shard& a, const Shard& b) { return a.first < b.first; });
  check_tiling(shards, identity["scenes_total"].get<std::uint64_t>());

  std::vector<SceneResult> sim_all;
  std::vector<sim::VineBenchScene> vine_all;
  double wall = 0.0;
  std::int64_t jobs = 0;
  const char* wall_key = kind == Kind::sim ? "wall_time_s" : "wall_s";
  for (const auto& s : shards) {
    sim_all.insert(sim_all.end(), s.sim.begin(), s.sim.end());
    vine_all.insert(vine_all.end(), s.vine.begin(), s.vine.end());
    if (s.summary.contains(wall_key) && s.summary[wall_key].is_number()) wall += s.summary[wall_key].get<double>();
    if (s.summary.contains("jobs") && s.summary["jobs"].is_number_integer())
      jobs = std::max(jobs, s.summary["jobs"].get<std::int64_t>());
  }
  nlohmann::json j = identity;
  if (kind == Kind::sim) {
    put_summary(j, summarize(sim_all));
    j["first_scene"] = std::uint64_t{0};
  } else {
    const bool ceiling = j["--ceiling"].get<bool>();
    j.erase("--ceiling");
    put_vine_bench_summary(j, vine_all, sim::summarize_vine_bench(vine_all, sim::VineBenchThresholds{}), ceiling);
  }
  j["shard"] = "1/1";
  j["jobs"] = jobs;
  j[wall_key] = wall;
  std::cout << j.dump() << std::endl;
  return 0;
}

// ------------------------------------------------------------------------------------------------
// replay: a file of JSON lines per shard

struct ReplayLine {
  std::uint64_t seq = 0;
  std::string text, where;
};

std::vector<std::string> key_names(const nlohmann::json& j) {
  std::vector<std::string> k;
  for (const auto& item : j.items()) k.push_back(item.key());
  return k;
}

/// Appends the lines of `file` to `out`; the first line of all (`first_line`, null until read)
/// sets the recording, the frame count and the keys, which every other line must repeat.
void read_replay_file(const std::string& file, std::vector<ReplayLine>& out, nlohmann::json& first_line) {
  std::istringstream in(slurp(file, "a file of `unveil replay` lines"));
  std::string text;
  for (std::size_t n = 1; std::getline(in, text); ++n) {
    if (text.empty()) continue;
    const std::string where = file + ":" + std::to_string(n);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception&) {
      throw Error(where + ": not a JSON line (not `unveil replay` output)");
    }
    if (!j.is_object() || !j.contains("recording") || !j["recording"].is_string() || !j.contains("seq") ||
        !j["seq"].is_array() || j["seq"].size() != 2 || !j["seq"][0].is_number_unsigned() ||
        !j["seq"][1].is_number_unsigned() || j["seq"][0].get<std::uint64_t>() >= j["seq"][1].get<std::uint64_t>())
      throw Error(where + ": no \"recording\" and \"seq\": [k, N] (not an `unveil replay` line)");
    if (first_line.is_null()) first_line = j;
    if (j["recording"] != first_line["recording"])
      throw Error(where + ": recording " + j["recording"].dump() + ", not the same recording as the first line's, " +
                  first_line["recording"].dump());
    if (j["seq"][1] != first_line["seq"][1])
      throw Error(where + ": of " + j["seq"][1].dump() + " frames, the first line's of " + first_line["seq"][1].dump());
    if (key_names(j) != key_names(first_line))
      throw Error(where + ": other keys than the first line's (replayed with other options, e.g. --clamps)");
    out.push_back({j["seq"][0].get<std::uint64_t>(), text, where});
  }
}

int merge_replay(const std::vector<std::string>& files) {
  std::vector<ReplayLine> lines;
  nlohmann::json first_line;
  for (const auto& f : files) read_replay_file(f, lines, first_line);
  if (lines.empty()) throw Error("no `unveil replay` line in any of the files");
  std::stable_sort(lines.begin(), lines.end(), [](const ReplayLine& a, const ReplayLine& b) { return a.seq < b.seq; });
  const std::uint64_t total = first_line["seq"][1].get<std::uint64_t>();
  std::uint64_t next = 0;
  for (const auto& l : lines) {
    if (l.seq < next) throw Error(l.where + ": frame " + std::to_string(l.seq) + " of " + std::to_string(total) + " is in two of the lines (shards that overlap)");
    if (l.seq > next)
      throw Error("frames " + index_range(next, l.seq) + " of " + std::to_string(total) +
                  " are in none of the files (a missing shard, or frames that failed)");
    next = l.seq + 1;
  }
  if (next != total)
    throw Error("frames " + index_range(next, total) + " of " + std::to_string(total) + " are in none of the files");
  for (const auto& l : lines) std::cout << l.text << '\n';
  std::cout << std::flush;
  return 0;
}

int run(const std::vector<std::string>& paths) {
  const Kind kind = kind_of(paths.front());
  for (const auto& p : paths) {
    const Kind k = kind_of(p);
    if (k != kind)
      throw Error(p + " is " + kind_name(k) + ", " + paths.front() + " " + kind_name(kind) +
                  ": the shards of one run are of one kind");
  }
  return kind == Kind::replay ? merge_replay(paths) : merge_scene_dirs(paths, kind);
}

const Registrar reg(
    "merge",
    "The output of a whole `unveil sim`, `unveil vine-bench` or `unveil replay` run from its --shard I/K outputs "
    "(refuses shards of different runs or kinds, overlaps and gaps)",
    [](CLI::App& sub) -> std::function<int()> {
      auto paths = std::make_shared<std::vector<std::string>>();
      sub.add_option("PATH", *paths,
                     "in any order: the `unveil sim --shard I/K --out DIR` or `unveil vine-bench --shard I/K --out DIR` "
                     "directories (prints the whole run's summary JSON), or the files holding the stdout of "
                     "`unveil replay REC --shard I/K` (prints the whole run's lines in frame order)")
          ->required();
      sub.footer(
          "The shards must be of one run: sim and vine-bench compare every key of summary.json but the figures of "
          "the scenes, \"shard\", \"jobs\" and the wall time; replay lines must name the same recording (\"recording\") "
          "and have the same keys. Together they must cover every scene (every frame) once.");
      return [paths] { return run(*paths); };
    });

}  // namespace
}  // namespace unveil::app
