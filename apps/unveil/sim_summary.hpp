// What `unveil sim` writes and prints, shared with `unveil merge`, which rebuilds the whole run's
// summary from the shards' scenes.csv: the CSV rows (written with as many significant digits as it
// takes, up to 17, to read back to the same doubles) and the summary keys of the JSON.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "unveil/sim/paper_sim.hpp"

namespace unveil::app {

std::string sim_csv_header();
std::string sim_csv_row(const SceneResult& r, SimController c);
/// One data row of scenes.csv back into a SceneResult (the fields the CSV holds) and its controller
/// name; throws Error naming `where` (FILE:LINE) on anything else than what sim_csv_row writes.
SceneResult parse_sim_csv_row(const std::string& line, const std::string& where, std::string& controller);

/// v as a JSON number, or null when it is not finite (JSON has no NaN).
nlohmann::json num_or_null(double v);

/// Sets the keys of `j` that summarize() determines (scenes, successes, rates, means, ...).
void put_summary(nlohmann::json& j, const Summary& s);
/// The keys put_summary() sets.
const std::vector<std::string>& summary_keys();

}  // namespace unveil::app
