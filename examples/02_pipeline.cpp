// Example 2: a camera frame through the perception stages to the active-perception twist v_c2.
//
// The frame is a coloured point cloud from the virtual RealSense (data/vine/frame_1_d045.pcd: the
// mock vine seen from 0.45 m, already undersampled 5x), in the camera optical frame. The stages crop
// it to 1 m and label each point by its colour (red stalk: label 1, the object of interest; the
// rest: obstacles). v_c2 of eq. (10)-(11) then follows from the two point sets.
//
// Checks: the frame has OOI and obstacle points, and the fast v_c2 (frustum pruning) finds the same
// pairs as the brute-force evaluation over every (OOI, obstacle) pair and agrees with it to rounding.
#include <algorithm>
#include <cstdio>
#include <string>

#include "unveil/control/prune.hpp"       // unveil_velocity_pruned(): the fast v_c2
#include "unveil/control/unveil.hpp"      // unveil_velocity_brute(): the oracle
#include "unveil/core/error.hpp"          // unveil::Error, thrown on a bad file
#include "unveil/io/pcd.hpp"              // read_pcd()
#include "unveil/perception/stages.hpp"   // the stages and Pipeline

int main(int argc, char** argv) {
  const std::string path = argc > 1 ? argv[1] : UNVEIL_SOURCE_DIR "/data/vine/frame_1_d045.pcd";
  unveil::Cloud frame;
  try {
    frame = unveil::read_pcd(path).cloud;
  } catch (const unveil::Error& e) {
    std::printf("%s\n", e.what());
    return 1;
  }
  std::printf("%s: %zu points\n", path.c_str(), frame.size());

  // The stages, in order; each is a function from a cloud to a cloud.
  unveil::Pipeline pipeline;
  pipeline.then_crop(1.0)      // drop points farther than 1 m from the camera
      .then_segment();         // label by colour (HSV thresholds of SegmentParams)
  unveil::Cloud cloud = frame;
  for (const unveil::Stage& stage : pipeline.stages()) {
    cloud = stage.run(cloud);  // pipeline.run(frame) does the same in one call
    std::printf("  after %-8s %zu points\n", stage.name.c_str(), cloud.size());
  }

  // Split by label into the two point sets of the control law (camera frame, metres).
  const unveil::LabeledPoints points = unveil::split_by_label(cloud);
  std::printf("OOI points n = %zu, obstacle points m = %zu\n", points.ooi.size(), points.obstacles.size());

  const unveil::ControlParams params;  // the paper's d_c, d_0 and k
  const unveil::UnveilResult fast = unveil::unveil_velocity_pruned(points.ooi, points.obstacles, params);
  const unveil::UnveilResult brute = unveil::unveil_velocity_brute(points.ooi, points.obstacles, params);
  std::printf("v_c2 = [%.6g, %.6g, %.6g, %.6g, %.6g, %.6g] from %zu contributing pairs\n", fast.v_c2(0),
              fast.v_c2(1), fast.v_c2(2), fast.v_c2(3), fast.v_c2(4), fast.v_c2(5), fast.pairs);

  const double difference = (fast.v_c2 - brute.v_c2).norm() / std::max(brute.v_c2.norm(), 1e-300);
  const bool ok = fast.n > 0 && fast.m > 0 && fast.pairs == brute.pairs && difference < 1e-9;
  std::printf("brute force: %zu pairs, relative difference %.3g: %s\n", brute.pairs, difference, ok ? "ok" : "FAILED");
  return ok ? 0 : 1;
}
