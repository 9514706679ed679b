// Example 1: the control law u_c = v_c1 + v_c2 of eq. (1) on a hand-made scene.
//
// Everything is in the camera optical frame (z forward, x right, y down), in metres. The object of
// interest (OOI) is a short vertical stalk 0.45 m in front of the camera; a small patch of a leaf
// (obstacle points) hangs 0.15 m in front of it, 6-8 mm beside the rays from the camera to the stalk.
// The ROI (region of interest) is a sphere of radius 0.4 m centred 0.6 m ahead, a little to the side.
//
// Links only unveil::control (Eigen). Checks: u_c equals v_c1 + v_c2, v_c1 equals roi_velocity(),
// and v_c2 is not zero (the leaf is near enough to the rays to push the camera). The paper's v_c2
// grows fast as an obstacle nears a ray; the closed loops filter it (and the vine loop saturates it).
#include <cstdio>
#include <iostream>
#include <string>

#include "unveil/control/roi.hpp"     // roi_velocity(): v_c1, eq. (3)
#include "unveil/control/unveil.hpp"  // control_law(): u_c, eq. (1), with v_c2 of eq. (10)-(11)

int main() {
  const unveil::ControlParams params;  // the paper's values: d_c = 1 mm, d_0 = 1 cm, k = 0.05, ...
  if (const std::string bad = params.validate(); !bad.empty()) {
    std::printf("bad parameters: %s\n", bad.c_str());
    return 1;
  }

  // OOI points: 3 points along the stalk, 1 cm apart.
  unveil::Points ooi;
  for (int i = 0; i < 3; ++i) ooi.emplace_back(0.0, -0.01 + 0.01 * i, 0.45);
  // Obstacle points: a 3 x 3 patch, 1 mm apart, at z = 0.3 m. The rays to the stalk cross z = 0.3 m
  // at x = 0, so the patch, 6-8 mm to the right, lies within d_c + d_0 = 11 mm of them (eq. 6).
  unveil::Points obstacles;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) obstacles.emplace_back(0.006 + 0.001 * i, -0.001 + 0.001 * j, 0.3);

  const Eigen::Vector3d p_r(0.05, 0.0, 0.6);  // the ROI centre, seen from the camera

  const unveil::ControlOutput out = unveil::control_law(p_r, ooi, obstacles, params);
  const Eigen::IOFormat row(6, 0, ", ", ", ", "", "", "[", "]");
  std::printf("OOI points n = %zu, obstacle points m = %zu, contributing pairs = %zu\n", out.n, out.m, out.pairs);
  std::cout << "v_c1 (reach and centre the ROI, eq. 3) = " << out.v_c1.transpose().format(row) << "\n"
            << "v_c2 (unveil the OOI, eq. 11)          = " << out.v_c2.transpose().format(row) << "\n"
            << "u_c  (the camera twist [v; w], eq. 1)  = " << out.u_c.transpose().format(row) << std::endl;

  // The checks this example states.
  const double sum_error = (out.u_c - (out.v_c1 + out.v_c2)).norm();
  const double v_c1_error = (out.v_c1 - unveil::roi_velocity(p_r, params)).norm();
  const bool ok = sum_error == 0.0 && v_c1_error == 0.0 && out.pairs > 0 && out.v_c2.norm() > 0.0;
  std::printf("|u_c - (v_c1 + v_c2)| = %g, |v_c1 - roi_velocity| = %g: %s\n", sum_error, v_c1_error,
              ok ? "ok" : "FAILED");
  return ok ? 0 : 1;
}
