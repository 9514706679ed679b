#include "common.hpp"

#include "unveil/io/config.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/cli_parse.hpp"

namespace unveil::app {

nlohmann::json vec_json(const Eigen::VectorXd& v) {
  nlohmann::json j = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) j.push_back(v(i));
  return j;
}

nlohmann::json mat_json(const Eigen::MatrixXd& m) {
  nlohmann::json j = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    j.push_back(row);
  }
  return j;
}

void ControlOptions::add_to(CLI::App& app) {
  const ControlParams def;
  auto num = [&](const char* flag, std::optional<double>& dst, double dflt, const std::string& what) {
    app.add_option(flag, dst, what + " (default " + CLI::detail::to_string(dflt) + ")");
  };
  num("--dc", d_c, def.d_c, "obstacle point radius d_c [m], eq. (6)");
  num("--d0", d_0, def.d_0, "barrier influence distance d_0 [m], eq. (6)-(8)");
  num("--k", k, def.k, "gain k of v_c2, eq. (11)");
  num("--kp", k_p, def.k_p, "translational gain k_p of v_c1, eq. (3)");
  num("--ko", k_o, def.k_o, "orientation gain k_o of v_c1, eq. (3)");
  num("--radius", radius, def.roi_radius, "ROI radius r [m], eq. (2)");
  num("--r-hat-min", r_hat_min, def.r_hat_min, "smallest r_hat the barrier is evaluated at [m]");
  num("--lever-min", lever_min, def.lever_min, "smallest lever arm |p_hat - p_i| in eq. (9) [m]");
  app.add_option("--config", config, "YAML file with the same parameters (keys d_c d_0 k k_p k_o roi_radius "
                                     "r_hat_min lever_min roi); flags given on the command line win");
}

ControlParams ControlOptions::resolve(std::optional<Eigen::Vector3d>* roi_from_file) const {
  ControlParams p;
  if (!config.empty()) apply_control_yaml(config, p, roi_from_file);
  auto set = [](double& dst, const std::optional<double>& v) { if (v) dst = *v; };
  set(p.d_c, d_c); set(p.d_0, d_0); set(p.k, k); set(p.k_p, k_p); set(p.k_o, k_o);
  set(p.roi_radius, radius); set(p.r_hat_min, r_hat_min); set(p.lever_min, lever_min);
  const std::string err = p.validate();
  if (!err.empty()) throw Error("bad parameter: " + err);
  return p;
}

std::pair<std::size_t, std::size_t> parse_shard(const std::string& shard) {
  if (shard.empty()) return {1, 1};
  const auto slash = shard.find('/');
  if (slash == std::string::npos) throw Error("--shard '" + shard + "': must be I/K, e.g. 2/8");
  const auto i = static_cast<std::size_t>(parse_integer(shard.substr(0, slash), "--shard I", 1, 1e9));
  const auto k = static_cast<std::size_t>(parse_integer(shard.substr(slash + 1), "--shard K", 1, 1e9));
  if (i > k) throw Error("--shard '" + shard + "': I must be between 1 and K");
  return {i, k};
}

}  // namespace unveil::app
