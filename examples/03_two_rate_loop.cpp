// Example 3: the two-rate loop of Section VI on a kinematic UR5e, for one second.
//
// Every robot cycle (2 ms) the loop computes v_c1 (eq. 3) from the arm's forward kinematics, adds
// the latest v_c2 that has arrived from the camera, low-pass filters the sum and moves the joints
// through the damped least-squares stepper. Here a camera "frame" is captured every 1/15 s and its
// v_c2 arrives 30 ms later; this example sends v_c2 = 0 (nothing occludes the ROI), where a real
// program sends the result of example 2.
//
// Check: after one second the camera is closer to the ROI centre and looks more directly at it.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "unveil/robot/two_rate_loop.hpp"
#include "unveil/robot/ur5e.hpp"

namespace {
// The angle [rad] between the optical axis (camera z) and the direction to p_cam (camera frame).
double off_axis(const Eigen::Vector3d& p_cam) { return std::acos(std::clamp(p_cam.z() / p_cam.norm(), -1.0, 1.0)); }

void describe(const char* when, const Eigen::Vector3d& p_cam) {
  std::printf("%s: distance to the ROI centre %.3f m, off the optical axis by %.3f rad\n", when, p_cam.norm(),
              off_axis(p_cam));
}
}  // namespace

int main() {
  const unveil::Ur5e arm;                  // UR5e with a D435 on the default mount
  const unveil::TwoRateLoopParams params;  // 2 ms cycle, pole -2.5, k_p = k_o = 5, ROI radius 0.4 m
  unveil::JointVector q0;
  q0 << 0.3, -1.9, 1.8, -1.5, -1.57, 0.2;  // joint angles [rad], base to wrist 3
  const Eigen::Vector3d p_base_roi(-0.55, 0.25, 0.05);  // ROI centre in the robot's base frame [m]

  unveil::TwoRateLoop loop(arm, params, q0, p_base_roi);
  const Eigen::Vector3d p_start = loop.T_base_cam().inverse() * p_base_roi;  // in the camera frame
  describe("start    ", p_start);

  const double camera_period = 1.0 / 15.0, latency = 0.03;
  double next_capture = 0.0;
  int frames = 0, cycles = 0, scaled_cycles = 0;
  while (loop.time() < 1.0 - 1e-9) {
    if (loop.time() >= next_capture) {  // a frame is captured now; its v_c2 arrives `latency` later
      loop.submit_v_c2(unveil::Twist::Zero(), next_capture, next_capture + latency);
      next_capture += camera_period;
      ++frames;
    }
    const unveil::LoopStep step = loop.step();  // one 2 ms robot cycle
    if (step.result.invalid) {
      std::printf("the stepper rejected a cycle: %s\n", step.result.reason);
      return 1;
    }
    ++cycles;
    scaled_cycles += step.result.scaled ? 1 : 0;  // slowed down to respect the joint speed limits
  }

  const Eigen::Vector3d p_end = loop.T_base_cam().inverse() * p_base_roi;
  describe("after 1 s", p_end);
  std::printf("%d camera frames, %d robot cycles (%d of them speed-scaled)\n", frames, cycles, scaled_cycles);
  const bool ok = p_end.norm() < p_start.norm() && off_axis(p_end) < off_axis(p_start);
  std::printf("closer to the ROI and better centred: %s\n", ok ? "ok" : "FAILED");
  return ok ? 0 : 1;
}
