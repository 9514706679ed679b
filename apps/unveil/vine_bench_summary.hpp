// What `unveil vine-bench` prints, shared with `unveil merge`, which rebuilds the whole run's
// summary JSON from the shards' scenes.csv: the keys that depend on the scenes, and the CSV rows
// (sim::vine_bench_csv_row, %.17g: they read back to the same doubles) parsed back.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "unveil/sim/vine_bench.hpp"

namespace unveil::app {

/// Sets the keys of `j` that the scenes determine: the counts, rates, Wilson intervals, means and
/// extremes of `s` (summarize_vine_bench of `scenes`), the seed range of `scenes`, and with
/// `ceiling` the ceiling's figures.
void put_vine_bench_summary(nlohmann::json& j, const std::vector<sim::VineBenchScene>& scenes,
                            const sim::VineBenchSummary& s, bool ceiling);
/// The keys put_vine_bench_summary() sets.
std::vector<std::string> vine_bench_summary_keys(bool ceiling);

/// One data row of scenes.csv back into a VineBenchScene (every field but the per-frame samples)
/// and its controller name; `ceiling`: the row has the ceiling's columns. Throws Error naming
/// `where` (FILE:LINE) on anything else than what sim::vine_bench_csv_row writes.
sim::VineBenchScene parse_vine_bench_csv_row(const std::string& line, bool ceiling, const std::string& where,
                                             std::string& controller);

}  // namespace unveil::app
