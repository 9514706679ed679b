#include "vine_bench_summary.hpp"

#include "csv_cells.hpp"
#include "sim_summary.hpp"
#include "unveil/core/error.hpp"

namespace unveil::app {

void put_vine_bench_summary(nlohmann::json& j, const std::vector<sim::VineBenchScene>& scenes,
                            const sim::VineBenchSummary& s, bool ceiling) {
  using sim::VineBenchSummary;
  j["scenes"] = s.scenes;
  j["unreachable_starts"] = s.unreachable;  // scenes not run: no joint solution reaches their approach start
  j["seeds"] = scenes.empty() ? nlohmann::json(nullptr) : nlohmann::json::array({scenes.front().seed, scenes.back().seed});
  j["detected"] = s.detected;
  j["detected_rate"] = VineBenchSummary::rate(s.detected, s.scenes);
  j["unveiled"] = s.unveiled;
  j["unveiled_rate"] = VineBenchSummary::rate(s.unveiled, s.scenes);
  j["unveiled_rate_ci95"] = {s.unveiled_ci95.first, s.unveiled_ci95.second};
  j["lost"] = s.lost;
  j["lost_rate"] = VineBenchSummary::rate(s.lost, s.scenes);
  j["lost_rate_ci95"] = {s.lost_ci95.first, s.lost_ci95.second};
  j["settled"] = s.settled;
  j["settled_rate"] = VineBenchSummary::rate(s.settled, s.scenes);
  j["on_boundary_centred"] = s.on_boundary_centred;
  j["on_boundary_centred_rate"] = VineBenchSummary::rate(s.on_boundary_centred, s.scenes);
  j["final_visible_mean"] = s.final_visible_mean;
  j["final_visible_min"] = s.final_visible_min;
  j["min_obstacle_clearance_m"] = num_or_null(s.min_obstacle_clearance_m);
  j["limits_ok"] = s.limits_ok;
  if (ceiling) {
    j["ceiling_reached"] = s.ceiling_reached;
    j["ceiling_rate"] = VineBenchSummary::rate(s.ceiling_reached, s.scenes);
    j["ceiling_mean"] = s.ceiling_mean;
    j["final_over_ceiling_mean"] = s.ceiling_positive ? nlohmann::json(s.final_over_ceiling_mean) : nlohmann::json(nullptr);
  }
}

std::vector<std::string> vine_bench_summary_keys(bool ceiling) {
  nlohmann::json j;
  put_vine_bench_summary(j, {}, sim::VineBenchSummary{}, ceiling);
  std::vector<std::string> keys;
  for (const auto& item : j.items()) keys.push_back(item.key());
  return keys;
}

sim::VineBenchScene parse_vine_bench_csv_row(const std::string& line, bool ceiling, const std::string& where,
                                             std::string& controller) {
  const std::vector<std::string> c = split_csv_line(line);
  const std::size_t columns = ceiling ? 28 : 24;
  if (c.size() != columns)
    throw Error(where + ": " + std::to_string(c.size()) + " columns, scenes.csv rows " +
                (ceiling ? "with" : "without") + " --ceiling have " + std::to_string(columns));
  std::size_t k = 0;
  const auto real = [&](const char* column) { return parse_real_cell(c[k++], where, column); };
  const auto whole = [&](const char* column) { return parse_whole_cell(c[k++], where, column); };
  const auto count = [&](const char* column) {
    const std::uint64_t v = whole(column);
    if (v > 2147483647u) throw Error(where + ": " + column + " " + std::to_string(v) + " is too large");
    return static_cast<int>(v);
  };
  const auto flag = [&](const char* column) { return parse_flag_cell(c[k++], where, column); };
  sim::VineBenchScene s;
  s.seed = whole("seed");
  controller = c[k++];
  s.roi_radius_m = real("roi_radius_m");
  s.initial_visible_fraction = real("initial_visible");
  s.first_detection_visible_fraction = real("first_detection_visible");
  s.final_visible_fraction = real("final_visible");
  s.time_detection_s = real("time_detection_s");
  s.time_settle_s = real("time_settle_s");
  s.final_distance_m = real("final_distance_m");
  s.final_theta_rad = real("final_theta_rad");
  s.last_second_linear_m_s = real("last_second_linear_m_s");
  s.last_second_angular_rad_s = real("last_second_angular_rad_s");
  s.min_obstacle_clearance_m = real("min_obstacle_clearance_m");
  s.max_joint_speed_ratio = real("max_joint_speed_ratio");
  s.min_limit_margin_rad = real("min_limit_margin_rad");
  s.limits_ok = flag("limits_ok");
  s.frames = count("frames");
  s.detected = flag("detected");
  s.unveiled = flag("unveiled");
  s.lost = flag("lost");
  s.settled = flag("settled");
  s.on_boundary_centred = flag("on_boundary_centred");
  if (ceiling) {
    s.ceiling = real("ceiling");
    s.ceiling_candidates = count("ceiling_candidates");
    s.ceiling_ik_solves = count("ceiling_ik_solves");
    (void)real("final_over_ceiling");  // final_visible / ceiling: follows from the two
  }
  s.start_reachable = flag("start_reachable");
  s.wall_s = real("wall_s");
  // The row must be what the writer prints for these values: nothing was lost in the reading.
  if (sim::vine_bench_csv_row(s, controller, ceiling) != line + "\n")
    throw Error(where + ": not a row `unveil vine-bench` writes (it does not read back to itself)");
  return s;
}

}  // namespace unveil::app
