#include "sim_summary.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "csv_cells.hpp"
#include "unveil/core/error.hpp"

namespace unveil::app {
namespace {

/// The shortest of %.15g, %.16g, %.17g that reads back to v (17 digits always do).
std::string exact(double v) {
  if (std::isnan(v)) return "nan";
  char buf[40];
  for (int digits = 15; digits < 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) return buf;
  }
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

nlohmann::json num_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::string sim_csv_header() {
  return "scene,controller,initial_visible,final_visible,success,settled,duration_s,path_length_m,"
         "final_distance_roi_m,max_distance_roi_m,stayed_in_roi,end_time_s,steps,v_c2_evaluations,"
         "clamped_evaluations\n";
}

std::string sim_csv_row(const SceneResult& r, SimController c) {
  std::ostringstream os;
  os << r.index << ',' << controller_name(c) << ',' << exact(r.initial_visible) << ',' << exact(r.final_visible)
     << ',' << (r.success ? 1 : 0) << ',' << (r.settled ? 1 : 0) << ',' << exact(r.duration) << ','
     << exact(r.path_length) << ',' << exact(r.final_distance_roi) << ',' << exact(r.max_distance_roi) << ','
     << (r.stayed_in_roi ? 1 : 0) << ',' << exact(r.end_time) << ',' << r.steps << ',' << r.v_c2_evaluations << ','
     << r.clamped_evaluations << '\n';
  return os.str();
}

SceneResult parse_sim_csv_row(const std::string& line, const std::string& where, std::string& controller) {
  const std::vector<std::string> c = split_csv_line(line);
  if (c.size() != 15) throw Error(where + ": " + std::to_string(c.size()) + " columns, scenes.csv rows have 15");
  SceneResult r;
  r.index = parse_whole_cell(c[0], where, "scene");
  controller = c[1];
  r.initial_visible = parse_real_cell(c[2], where, "initial_visible");
  r.final_visible = parse_real_cell(c[3], where, "final_visible");
  r.success = parse_flag_cell(c[4], where, "success");
  r.settled = parse_flag_cell(c[5], where, "settled");
  r.duration = parse_real_cell(c[6], where, "duration_s");
  r.path_length = parse_real_cell(c[7], where, "path_length_m");
  r.final_distance_roi = parse_real_cell(c[8], where, "final_distance_roi_m");
  r.max_distance_roi = parse_real_cell(c[9], where, "max_distance_roi_m");
  r.stayed_in_roi = parse_flag_cell(c[10], where, "stayed_in_roi");
  r.end_time = parse_real_cell(c[11], where, "end_time_s");
  r.steps = parse_whole_cell(c[12], where, "steps");
  r.v_c2_evaluations = parse_whole_cell(c[13], where, "v_c2_evaluations");
  r.clamped_evaluations = parse_whole_cell(c[14], where, "clamped_evaluations");
  return r;
}

void put_summary(nlohmann::json& j, const Summary& s) {
  j["scenes"] = s.scenes;
  j["successes"] = s.successes;
  j["success_rate"] = s.success_rate;
  j["success_rate_ci95"] = {s.success_rate_ci95.first, s.success_rate_ci95.second};
  j["initial_visible_mean"] = s.initial_visible_mean;
  j["final_visible_mean"] = s.final_visible_mean;
  j["duration_mean_s"] = num_or_null(s.duration_mean_s);
  j["duration_median_s"] = num_or_null(s.duration_median_s);
  j["settled"] = s.settled;
  j["zero_initial"] = s.zero_initial;
  j["success_rate_visible_start"] = s.success_rate_visible_start;
  j["success_rate_visible_start_ci95"] = {s.success_rate_visible_start_ci95.first,
                                          s.success_rate_visible_start_ci95.second};
  j["path_length_mean_m"] = s.path_length_mean;
  j["final_distance_roi_mean_m"] = s.final_distance_roi_mean;
  j["stayed_in_roi_rate"] = s.stayed_in_roi_rate;
  j["scenes_with_clamping"] = s.scenes_with_clamping;
  j["v_c2_evaluations_mean"] = s.v_c2_evaluations_mean;
  j["steps_mean"] = s.steps_mean;
}

const std::vector<std::string>& summary_keys() {
  static const std::vector<std::string> keys = [] {
    nlohmann::json j;
    put_summary(j, Summary{});
    std::vector<std::string> k;
    for (const auto& item : j.items()) k.push_back(item.key());
    return k;
  }();
  return keys;
}

}  // namespace unveil::app
