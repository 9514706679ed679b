// unveil velocity: the control law u_c = v_c1 + v_c2, eq. (1)-(11), on one labeled cloud.
#include <iostream>

#include "common.hpp"
#include "registry.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/control/prune.hpp"

namespace unveil::app {
namespace {

struct Options {
  std::string input = "-";
  std::string roi;
  std::string prune = to_string(kFastestPrune);
  int threads = 0;
  ControlOptions control;
};

int run(const Options& o) {
  const PruneMethod method = parse_prune_method(o.prune, "--prune");
  if (o.threads < 0) throw Error("--threads = " + std::to_string(o.threads) + ": must be >= 0 (0: all)");
  std::optional<Eigen::Vector3d> roi_file;
  const ControlParams params = o.control.resolve(&roi_file);
  Eigen::Vector3d p_r;
  if (!o.roi.empty()) {
    const auto v = parse_number_list(o.roi, 3, "--roi");
    p_r = Eigen::Vector3d(v[0], v[1], v[2]);
  } else if (roi_file) {
    p_r = *roi_file;
  } else {
    throw Error("--roi X,Y,Z is required (or roi: [x, y, z] in --config)");
  }
  const PcdCloud in = read_pcd(o.input);
  if (!in.has_label) throw Error((o.input == "-" ? std::string("<stdin>") : o.input) + ": the PCD has no label field");
  const LabeledPoints pts = split_by_label(in.cloud);
  // Same pairs and v_c2 (to ~1e-15 relative) as the brute-force control_law(), see prune.hpp.
  const ControlOutput out = control_law_pruned(p_r, pts.ooi, pts.obstacles, params, method, o.threads);
  nlohmann::json j;
  j["v_c1"] = vec_json(out.v_c1);
  j["v_c2"] = vec_json(out.v_c2);
  j["u_c"] = vec_json(out.u_c);
  j["n"] = out.n;
  j["m"] = out.m;
  j["pairs"] = out.pairs;
  std::cout << j.dump() << std::endl;
  return 0;
}

const Registrar reg("velocity", "The twist u_c = v_c1 + v_c2 of eq. (1)-(11) for a labeled PCD (camera frame); JSON on stdout",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("input", o->input, "labeled PCD (fields x y z label; label 1 = OOI), '-' for stdin");
                      sub.add_option("--roi", o->roi, "ROI centre p_r in the camera frame, X,Y,Z [m]");
                      sub.add_option("--prune", o->prune,
                                     "how candidate (ray, obstacle) pairs of eq. (9) are found: brute, kdtree or frustum "
                                     "(all give the same pairs; frustum is the fastest)");
                      sub.add_option("--threads", o->threads, "OpenMP threads (0: OMP_NUM_THREADS or all cores)");
                      o->control.add_to(sub);
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
