// unveil stress: numerical stress of the control law and of the UR5e stepper, the command-line
// front end of run_stress() (unveil/render/stress.hpp, which says what is generated and checked).
// Prints one JSON object on stdout (--json) or a table on stderr; exit 1 when any check failed.
#include <cstdio>
#include <iostream>
#include <memory>

#include "common.hpp"
#include "registry.hpp"
#include "unveil/control/prune.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/render/stress.hpp"

namespace unveil::app {
namespace {

struct Options {
  std::string clouds = "1000000";
  std::string steps = "200000";
  std::string seed = "1";
  bool json = false;
  std::string kdtree_every = "8";
  std::string pruned_every = "1";
  long dump = -1;
};

long parse_count(const std::string& text, const std::string& what) { return parse_integer(text, what, 0, 1e12); }

/// --dump-cloud: the case's points, parameters and v_c2 by method, as one JSON line on stderr.
void dump_case(const StressCase& c) {
  nlohmann::json d;
  const ControlParams& p = c.params;
  d["params"] = {p.d_c, p.d_0, p.k, p.k_p, p.k_o, p.roi_radius, p.r_hat_min, p.lever_min};
  d["p_r"] = vec_json(c.p_r);
  for (const auto& q : c.ooi) d["ooi"].push_back(vec_json(q));
  for (const auto& q : c.obstacles) d["obstacles"].push_back(vec_json(q));
  for (PruneMethod m : all_prune_methods()) {
    const UnveilResult v = unveil_velocity_pruned(c.ooi, c.obstacles, p, m, 1);
    d[to_string(m)] = {{"v_c2", vec_json(v.v_c2)}, {"pairs", v.pairs}};
  }
  d["oracle"] = vec_json(unveil_velocity_brute(c.ooi, c.obstacles, p).v_c2);
  std::cerr << d.dump() << std::endl;
}

nlohmann::json stress_json(const StressConfig& cfg, const StressReport& rep) {
  const StressLawStats& law = rep.law;
  const StressStepStats& stp = rep.stepper;
  const long* kinds = rep.scale_kinds;
  nlohmann::json j;
  j["ok"] = rep.ok();
  j["seed"] = static_cast<long>(cfg.seed);
  j["clouds"] = cfg.clouds;
  j["evaluations"] = law.evaluations;
  j["non_finite"] = law.non_finite;
  j["bound_violations"] = law.violations;
  j["first_violation"] = law.first_violation;
  j["max_ratio"] = {{"v_c2_angular", law.v_c2_angular},
                    {"v_c2_linear", law.v_c2_linear},
                    {"u_c_angular", law.u_c_angular},
                    {"u_c_linear", law.u_c_linear},
                    {"v_c2_angular_pairs", law.v_c2_angular_pairs},
                    {"v_c2_linear_pairs", law.v_c2_linear_pairs}};
  j["pair_count_mismatches"] = law.pair_mismatches;
  j["max_pruned_vs_brute"] = law.max_rel_diff;
  j["max_pruned_vs_brute_where"] = law.max_diff_where;
  j["kdtree_skipped"] = rep.kdtree_skipped;
  j["pruned_every"] = cfg.pruned_every;
  j["kdtree_every"] = cfg.kdtree_every;
  j["scales"] = {{"metres", kinds[0]}, {"tiny_1e-9", kinds[1]}, {"huge_x300", kinds[2]}, {"log_uniform_to_1e3", kinds[3]},
                 {"beyond_limit_1e6", kinds[4]}};
  j["clouds_with_a_single_or_no_point_set"] = rep.single_or_none;
  j["clouds_with_an_empty_set"] = rep.empty;
  j["invalid_points"] = rep.invalid_points;
  j["law_wall_s"] = rep.law_wall_s;
  j["stepper"] = {{"steps", stp.steps},
                  {"non_finite", stp.non_finite},
                  {"speed_violations", stp.speed_violations},
                  {"position_violations", stp.position_violations},
                  {"gain_violations", stp.gain_violations},
                  {"invalid", stp.invalid},
                  {"near_singularity", stp.near_singular},
                  {"scaled", stp.scaled},
                  {"max_speed_ratio", stp.max_speed_ratio},
                  {"max_gain_ratio", stp.max_gain_ratio},
                  {"max_sigma_min_exact_singular", stp.max_sigma_exact},
                  {"min_sigma_min", stp.min_sigma},
                  {"first_violation", stp.first_violation}};
  j["wall_s"] = rep.wall_s;
  return j;
}

void print_table(const StressConfig& cfg, const StressReport& rep) {
  const StressLawStats& law = rep.law;
  const StressStepStats& stp = rep.stepper;
  std::fprintf(stderr,
               "unveil stress: %ld clouds (%ld evaluations) in %.1f s: %ld non-finite, %ld beyond the bound\n"
               "  max |x| / bound: v_c2 angular %.6f linear %.6f, u_c angular %.6f linear %.6f (n m bounds)\n"
               "                   v_c2 angular %.6f linear %.6f (pair-count bounds)\n"
               "  pruned vs brute: %ld pair-count mismatches, max diff %.3g of the bound; kdtree skipped %ld\n"
               "  stepper: %ld steps at/near singularities, %ld non-finite, %ld over the speed limit, "
               "max speed ratio %.15f, max DLS gain ratio %.6f\n",
               cfg.clouds, law.evaluations, rep.law_wall_s, law.non_finite, law.violations, law.v_c2_angular,
               law.v_c2_linear, law.u_c_angular, law.u_c_linear, law.v_c2_angular_pairs, law.v_c2_linear_pairs,
               law.pair_mismatches, law.max_rel_diff, rep.kdtree_skipped, stp.steps, stp.non_finite,
               stp.speed_violations, stp.max_speed_ratio, stp.max_gain_ratio);
  if (!law.first_violation.empty()) std::fprintf(stderr, "  first violation: %s\n", law.first_violation.c_str());
  if (!stp.first_violation.empty()) std::fprintf(stderr, "  first stepper violation: %s\n", stp.first_violation.c_str());
}

int run(const Options& o) {
  StressConfig cfg;
  cfg.clouds = parse_count(o.clouds, "--clouds");
  cfg.steps = parse_count(o.steps, "--steps");
  cfg.seed = static_cast<std::uint64_t>(parse_count(o.seed, "--seed"));
  cfg.kdtree_every = parse_count(o.kdtree_every, "--kdtree-every");
  cfg.pruned_every = parse_count(o.pruned_every, "--pruned-every");
  const auto on_case = [&](long i, const StressCase& c) {
    if (i == o.dump) dump_case(c);
  };
  double last_print = 0.0;
  const auto progress = [&](long done, double elapsed_s) {
    if (o.json || elapsed_s - last_print <= 10.0) return;
    last_print = elapsed_s;
    std::fprintf(stderr, "unveil stress: %ld/%ld clouds, %.0f s\n", done, cfg.clouds, last_print);
  };
  const StressReport rep = run_stress(cfg, on_case, progress);
  const nlohmann::json j = stress_json(cfg, rep);
  if (!o.json) print_table(cfg, rep);
  std::cout << j.dump() << std::endl;
  return rep.ok() ? 0 : 1;
}

const Registrar reg("stress",
                    "Numerical stress: random degenerate clouds and parameters through eq. (1)-(11) (brute and pruned) "
                    "against the bounds of control/bounds.hpp, and the stepper at and around singularities",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("--clouds", o->clouds, "random labeled clouds (default 1000000)")->type_name("INT");
                      sub.add_option("--steps", o->steps, "stepper steps at and around singularities (default 200000)")->type_name("INT");
                      sub.add_option("--seed", o->seed, "random seed (default 1)")->type_name("INT");
                      sub.add_flag("--json", o->json, "only the JSON summary on stdout (no table, no progress)");
                      sub.add_option("--dump-cloud", o->dump, "print cloud I (its points, parameters, v_c2 by method) on stderr");
                      sub.add_option("--pruned-every", o->pruned_every,
                                     "run the pruned brute and frustum methods on every N-th cloud, 0: never (default "
                                     "1; the brute-force law runs on every cloud)")->type_name("INT");
                      sub.add_option("--kdtree-every", o->kdtree_every,
                                     "run the kdtree method (the slowest per cloud) on every N-th cloud, 0: never "
                                     "(default 8)")->type_name("INT");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
