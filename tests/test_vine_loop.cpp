// The closed loop of Section VI on the virtual rig (sim/vine_loop.hpp): a short run on the default
// scene reaches the ROI and raises the visible OOI count (and reach-only does not unveil as much);
// limits are never exceeded; the loop's defaults are the paper's gains with the documented clamps; the pipeline
// is deterministic and equals the brute-force v_c2; the IK reproduces the start pose.
#include <catch2/catch.hpp>
#include <cmath>
#include <optional>

#include "support.hpp"
#include "unveil/control/unveil.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/config.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/sim/vine_loop.hpp"

using namespace unveil;
using namespace unveil::sim;

namespace {

double rel_diff(const Twist& a, const Twist& b) { return (a - b).norm() / std::max(1e-300, std::max(a.norm(), b.norm())); }

// Checks every cycle against the stepper's limits, independently of the loop's own bookkeeping.
struct LimitChecker : VineLoopObserver {
  StepperParams limits;
  long cycles = 0, frames = 0, violations = 0;
  double max_speed_ratio = 0.0;
  JointVector prev_q;
  bool have_prev = false;
  double dt = 0.002;
  void on_cycle(const CycleRecord& c) override {
    ++cycles;
    for (int j = 0; j < 6; ++j) {
      max_speed_ratio = std::max(max_speed_ratio, std::abs(c.qdot(j)) / limits.max_joint_speed(j));
      if (c.q(j) < limits.q_min(j) || c.q(j) > limits.q_max(j)) ++violations;
      // the joints actually moved no faster than the limit between two cycle starts
      if (have_prev && std::abs(c.q(j) - prev_q(j)) > limits.max_joint_speed(j) * dt * (1 + 1e-9)) ++violations;
    }
    prev_q = c.q;
    have_prev = true;
  }
  void on_frame(const FrameRecord& f) override {
    ++frames;
    REQUIRE(f.frame != nullptr);
    REQUIRE(f.pipeline != nullptr);
    CHECK(f.t_arrival >= f.t_capture);
  }
};

}  // namespace

TEST_CASE("vine loop: a short run on the default scene reaches the ROI and raises the visible count", "[vine]") {
  const VineScene scene = default_scene();
  VineLoopConfig cfg;
  cfg.duration_s = 4.0;
  cfg.latency_s = 0.067;  // deterministic: one camera period, as the paper's ~67 ms
  LimitChecker chk;
  chk.limits = cfg.loop.stepper;
  const VineSummary s = run_vine_loop(scene, cfg, &chk);
  INFO("start " << s.start_distance_m << " m, final " << s.final_distance_m << " m, theta " << s.final_theta_rad
                << ", visible " << s.visible_first_detection << " -> " << s.visible_final);
  CHECK(s.start_distance_m > cfg.ooi_range_m + 0.3);  // starts beyond the detection range
  CHECK(s.time_detection_s > 0.0);                      // nothing detected at first ...
  CHECK(s.visible_first_detection > 0);                 // ... then the stalk comes into range
  CHECK(s.final_distance_m <= s.roi_radius_m + 0.01);   // objective 1
  CHECK(s.final_theta_rad < 0.1);                       // objective 2
  // Objective 3: at the end the pipeline sees at least three times the stalk points of the first
  // detection, and the renderer's truth agrees: a larger share of the stalk is
  // visible than at first detection, and most of it. Reach-only on the same scene ends lower.
  CHECK(s.visible_first_detection > 50);
  CHECK(s.visible_final >= 3 * s.visible_first_detection);
  CHECK(s.final_visible_fraction > s.first_detection_visible_fraction + 0.2);
  CHECK(s.final_visible_fraction > 0.8);
  CHECK(s.time_settle_s > 0.0);                         // inside the ROI and centred from then on
  VineLoopConfig reach = cfg;
  reach.controller = VineController::reach_only;
  const VineSummary r = run_vine_loop(scene, reach);
  INFO("reach-only: final visible fraction " << r.final_visible_fraction);
  CHECK(r.final_visible_fraction < s.final_visible_fraction - 0.3);
  CHECK(r.limits_ok);
  CHECK(s.frames == 60);                                // 15 fps for 4 s
  CHECK(chk.frames == 60);
  CHECK(chk.cycles == 2000);
  CHECK(chk.violations == 0);
  CHECK(chk.max_speed_ratio <= 1.0 + 1e-9);
  CHECK(s.limits_ok);
  CHECK(s.max_joint_speed_ratio <= 1.0 + 1e-9);
}

TEST_CASE("vine loop: the defaults are the paper's gains, the filter on v_c2 and the loop's lever clamp", "[vine]") {
  const VineLoopConfig cfg;
  const ControlParams lib;
  const ControlParams& c = cfg.loop.control;
  CHECK(c.d_c == 1e-3);  // Section VI
  CHECK(c.d_0 == 0.01);
  CHECK(c.k == 0.05);
  CHECK(c.k_p == 5.0);
  CHECK(c.k_o == 5.0);
  CHECK(c.roi_radius == 0.4);
  CHECK(cfg.loop.low_pass_pole == -2.5);
  CHECK(cfg.loop.low_pass_input == LowPassInput::v_c2);
  CHECK(c.r_hat_min == lib.r_hat_min);
  CHECK(c.lever_min > lib.lever_min);  // the loop's choice (docs/results.md), not the library default
  CHECK(c.lever_min < c.roi_radius);
  CHECK(c.validate().empty());
  CHECK(lib.r_hat_min <= 0.05 * lib.d_0);  // the library default stays a numerical guard
}

TEST_CASE("vine loop: reach-only moves on v_c1 alone", "[vine]") {
  struct V2Zero : VineLoopObserver {
    double max_v_c2 = 0.0;
    void on_cycle(const CycleRecord& c) override { max_v_c2 = std::max(max_v_c2, c.v_c2.norm()); }
  } obs;
  VineLoopConfig cfg;
  cfg.duration_s = 2.5;
  cfg.controller = VineController::reach_only;
  cfg.latency_s = 0.067;
  const VineSummary s = run_vine_loop(default_scene(), cfg, &obs);
  CHECK(obs.max_v_c2 == 0.0);
  CHECK(s.controller == "reach-only");
  CHECK(s.limits_ok);
  CHECK(s.final_distance_m < s.start_distance_m - 0.3);
}

TEST_CASE("vine loop: PersistentFrames on the recorded frames reproduces the live persistent-unveil v_c2", "[vine]") {
  // The live loop's frames, poses and persistent-unveil steps, copied as they come.
  struct Copy : VineLoopObserver {
    struct F {
      Cloud frame;
      PipelineResult pipeline;
      Eigen::Isometry3d T_world_cam;
      JointVector q;
      double t = 0.0;
      long index = 0;
      Twist v_c2;
      std::size_t memory = 0;
      bool searching = false;
      std::optional<Eigen::Vector3d> hold;
    };
    std::vector<F> frames;
    void on_frame(const FrameRecord& f) override {
      REQUIRE(f.persistent != nullptr);
      frames.push_back(F{*f.frame, *f.pipeline, f.T_world_cam, f.q, f.t_capture, f.index, f.persistent->v_c2,
                         f.persistent->memory_size, f.persistent->searching, f.persistent->p_world_hold});
    }
  } live;
  VineLoopConfig cfg;
  cfg.duration_s = 6.0;  // past the first detection (0.6 s) and into the hold (4-5 s later)
  cfg.controller = VineController::persistent;
  cfg.latency_s = 0.05;
  cfg.full_truth = false;
  // The shipped arc and sweep configurations; the search's reach test takes the shoulder, and the
  // sweep the joint margin at capture, given as the live loop gives them.
  const std::string file = GENERATE(as<std::string>{}, "data/config/persistent-arc.yaml", "data/config/persistent-sweep.yaml");
  INFO(file);
  ControlParams unused;
  apply_control_yaml(test::source_path(file), unused, nullptr, &cfg.persistent);
  REQUIRE(cfg.persistent.search_reach > 0.0);
  const VineScene scene = default_scene();
  (void)run_vine_loop(scene, cfg, &live);
  REQUIRE(live.frames.size() > 50);
  PersistentFrames replay(cfg.persistent, cfg.loop.control.d_c, scene.roi_center_world(), scene.roi_radius, cfg.ooi_range_m,
                          cfg.render.intrinsics, cfg.every);
  replay.set_shoulder(arm_shoulder_world(cfg.T_world_base));
  std::size_t moving = 0, remembered = 0, searching = 0, held = 0;
  for (const auto& f : live.frames) {
    replay.set_joint_margin(joint_limit_margin(f.q, cfg.loop.stepper));
    const PersistentStep ps = replay.step(f.pipeline, f.frame, f.T_world_cam, f.t, f.index);
    INFO("frame " << f.index);
    CHECK(ps.v_c2 == f.v_c2);
    CHECK(ps.memory_size == f.memory);
    CHECK(ps.searching == f.searching);
    CHECK(ps.p_world_hold == f.hold);
    held += f.hold ? 1 : 0;
    moving += f.v_c2.norm() > 1e-3 ? 1 : 0;
    remembered = std::max(remembered, f.memory);
    searching += f.searching ? 1 : 0;
  }
  CHECK(moving > 10);       // v_c2 is not zero throughout: the comparison means something
  CHECK(remembered > 20);   // nor is the memory empty
  if (cfg.persistent.search_sweep) CHECK(searching > 10);  // nor the sweep idle
  if (cfg.persistent.hold_servo) CHECK(held > 3);           // and the hold handed its view to the loop
  // A controller that has not seen the frames before gives another v_c2 on the last one.
  PersistentFrames fresh(cfg.persistent, cfg.loop.control.d_c, scene.roi_center_world(), scene.roi_radius, cfg.ooi_range_m,
                         cfg.render.intrinsics, cfg.every);
  const auto& last = live.frames.back();
  CHECK(fresh.step(last.pipeline, last.frame, last.T_world_cam, last.t, last.index).memory_size < last.memory);
}

TEST_CASE("vine loop: the camera IK reproduces the approach start inside the limits", "[vine]") {
  const Ur5e arm;
  const StepperParams limits;
  const VineScene scene = default_scene();
  const Eigen::Isometry3d T_base_cam = default_T_world_base().inverse() * scene.T_world_cam_start();
  const JointVector q = solve_camera_ik(arm, T_base_cam, limits);
  const Eigen::Isometry3d T = arm.fk_cam(q);
  CHECK((T.translation() - T_base_cam.translation()).norm() < 1e-9);
  CHECK((T.linear() - T_base_cam.linear()).norm() < 1e-9);
  for (int j = 0; j < 6; ++j) {
    CHECK(q(j) > limits.q_min(j) + limits.limit_margin);
    CHECK(q(j) < limits.q_max(j) - limits.limit_margin);
  }
  // An unreachable pose is an error, not a wrong answer.
  Eigen::Isometry3d far = T_base_cam;
  far.translation() += Eigen::Vector3d(3, 0, 0);
  CHECK_THROWS_AS(solve_camera_ik(arm, far, limits), Error);
}

TEST_CASE("vine pipeline: deterministic across threads and equal to the brute-force v_c2", "[vine]") {
  const PcdCloud in = read_pcd(test::source_path("data/vine/frame_3_d032.pcd"));  // 0.32 m, partly occluded
  VinePipelineParams p;
  p.threads = 1;
  const PipelineResult a = run_vine_pipeline(in.cloud, p);
  p.threads = 2;
  const PipelineResult b = run_vine_pipeline(in.cloud, p);
  REQUIRE(a.v2.n > 0);
  REQUIRE(a.v2.pairs > 0);
  CHECK(a.v2.v_c2 == b.v2.v_c2);  // bit for bit
  CHECK(a.v2.pairs == b.v2.pairs);
  const UnveilResult brute = unveil_velocity_brute(a.ooi, a.obstacles, p.control);
  CHECK(brute.pairs == a.v2.pairs);
  CHECK(rel_diff(brute.v_c2, a.v2.v_c2) < 1e-9);
  // The clamp study's own sum over pairs is the same v_c2, and its groups are consistent.
  const ClampShare c = clamp_share(a.ooi, a.obstacles, p.control);
  CHECK(c.pairs == a.v2.pairs);
  CHECK(c.r_hat_clamped == a.v2.r_hat_clamped);
  CHECK(c.lever_clamped == a.v2.lever_clamped);
  CHECK(rel_diff(c.v_c2, a.v2.v_c2) < 1e-9);
  CHECK(c.w_sum_clamped <= c.w_sum * (1 + 1e-12));
  CHECK(c.either_clamped <= c.r_hat_clamped + c.lever_clamped);
  // Every OOI point within the 0.5 m range: the pipeline's detection range.
  for (const auto& p_i : a.ooi) CHECK(p_i.norm() <= 0.5 + 1e-6);
}

TEST_CASE("vine loop: bad configuration is reported by field", "[vine]") {
  VineLoopConfig cfg;
  cfg.duration_s = -1;
  CHECK_THROWS_WITH(run_vine_loop(default_scene(), cfg), Catch::Contains("duration_s"));
  cfg = VineLoopConfig{};
  cfg.latency_s = -0.1;
  CHECK_THROWS_WITH(run_vine_loop(default_scene(), cfg), Catch::Contains("latency_s"));
  CHECK_THROWS_WITH(parse_v2_rate("fast"), Catch::Contains("paper or every-cycle"));
  CHECK_THROWS_WITH(parse_vine_controller("x"), Catch::Contains("reach-only"));
}

TEST_CASE("vine loop: persistent-unveil's damped inverse threshold frees a camera stalled at the wrist singularity",
          "[vine]") {
  // Seed 2037: the camera reaches the ROI looking nearly along joint 2's axis (q5 near 0). With the
  // stepper's threshold of 0.04 the damping takes the motion along the optical axis, and the
  // camera stays outside the ROI boundary; with 0.02 it reaches the boundary and settles.
  const VineScene scene = random_scene(2037);
  VineLoopConfig cfg;
  cfg.duration_s = 6.0;
  cfg.controller = VineController::persistent;
  cfg.latency_s = 0.05;
  const VineSummary stalled = run_vine_loop(scene, cfg);
  cfg.persistent.singular_threshold = 0.02;
  const VineSummary freed = run_vine_loop(scene, cfg);
  CHECK(stalled.final_distance_m > scene.roi_radius + 0.02);
  CHECK(freed.final_distance_m <= scene.roi_radius + 0.005);
  CHECK(freed.final_distance_m >= scene.roi_radius - 0.1);
  CHECK(freed.time_settle_s >= 0.0);
  CHECK(freed.singular_cycles < stalled.singular_cycles);
  CHECK(stalled.limits_ok);
  CHECK(freed.limits_ok);
  // The paper's law keeps the stepper's own threshold whatever the persistent section says.
  cfg.controller = VineController::paper;
  cfg.duration_s = 2.0;
  const VineSummary paper_set = run_vine_loop(scene, cfg);
  cfg.persistent = PersistentParams{};
  const VineSummary paper = run_vine_loop(scene, cfg);
  CHECK(paper_set.final_distance_m == paper.final_distance_m);
  CHECK(paper_set.singular_cycles == paper.singular_cycles);
  CHECK(paper_set.q_final == paper.q_final);
}

TEST_CASE("vine loop: the joint-limit margin is the nearest joint's distance from its limit", "[vine]") {
  const StepperParams sp;
  JointVector q = JointVector::Zero();
  CHECK(joint_limit_margin(q, sp) == Approx(kPi));  // the elbow's range is +-pi, the others' +-2 pi
  q(3) = 2.0 * kPi - 0.3;                             // wrist 1 0.3 rad below its limit
  CHECK(joint_limit_margin(q, sp) == Approx(0.3));
  q(0) = -2.0 * kPi + 0.1;                            // the base 0.1 rad above its lower limit
  CHECK(joint_limit_margin(q, sp) == Approx(0.1));
}
