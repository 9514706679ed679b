// Small helpers shared by the subcommands: JSON of Eigen values, control-parameter options.
#pragma once
#include <cstddef>
#include <string>
#include <utility>
#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "unveil/control/params.hpp"
#include "unveil/control/types.hpp"

namespace unveil::app {

/// --shard I/K as (I, K), 1 <= I <= K (1, 1 when `shard` is empty); throws Error (one line) otherwise.
std::pair<std::size_t, std::size_t> parse_shard(const std::string& shard);

nlohmann::json vec_json(const Eigen::VectorXd& v);
nlohmann::json mat_json(const Eigen::MatrixXd& m);  ///< row-major nested arrays

/// The control-law options shared by every subcommand that runs the controller:
/// --dc --d0 --k --kp --ko --radius --r-hat-min --lever-min --config. Flags win over the file.
struct ControlOptions {
  std::optional<double> d_c, d_0, k, k_p, k_o, radius, r_hat_min, lever_min;
  std::string config;
  void add_to(CLI::App& app);
  /// Defaults, then the YAML file, then the flags; validated (throws Error naming the field).
  ControlParams resolve(std::optional<Eigen::Vector3d>* roi_from_file) const;
};

}  // namespace unveil::app
