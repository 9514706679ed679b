// unveil view CLOUD.pcd OUT.png: a picture of one classified frame (render/frame_view.hpp): the
// camera image rebuilt from the cloud, the OOI points highlighted, the obstacle points that push
// on a ray of eq. (5)-(9) tinted, v_c2 of eq. (11) as an arrow; a JSON line of what it drew on stdout.
#include <cmath>
#include <iostream>

#include "common.hpp"
#include "registry.hpp"
#include "unveil/control/prune.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/perception/stages.hpp"
#include "unveil/render/frame_view.hpp"

namespace unveil::app {
namespace {

struct Options {
  std::string input, output, roi, intrinsics;
  int every = 0;
  ControlOptions control;
};

sim::Intrinsics parse_intrinsics(const std::string& text) {
  sim::Intrinsics K;
  if (text.empty()) return K;
  const auto v = parse_number_list(text, 6, "--intrinsics");
  for (const double size : {v[4], v[5]})
    if (size != std::floor(size) || size < 1 || size > 8192)
      throw Error("--intrinsics: width and height must be integers in [1, 8192]");
  K.fx = v[0];
  K.fy = v[1];
  K.cx = v[2];
  K.cy = v[3];
  K.width = static_cast<int>(v[4]);
  K.height = static_cast<int>(v[5]);
  if (const std::string e = K.validate(); !e.empty()) throw Error("--intrinsics: " + e);
  return K;
}

int run(const Options& o) {
  if (o.output == "-") throw Error("out: '-': the PNG goes to a file (stdout carries the JSON line)");
  FrameViewParams params;
  params.intrinsics = parse_intrinsics(o.intrinsics);
  if (o.every < 0 || o.every > 64) throw Error("--every = " + std::to_string(o.every) + ": must be in [0, 64] (0: auto)");
  params.every = o.every;
  std::optional<Eigen::Vector3d> roi;
  params.control = o.control.resolve(&roi);
  if (!o.roi.empty()) {
    const auto v = parse_number_list(o.roi, 3, "--roi");
    roi = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  const PcdCloud in = read_pcd(o.input);
  if (in.cloud.points.empty()) throw Error(o.input + ": the cloud is empty");
  if (!in.has_label && !in.has_rgb)
    throw Error(o.input + ": the cloud has neither a label nor an rgb field (segmentation needs colour)");
  // Unlabelled: the segment stage with its default options, as unveil replay does.
  const LabeledPoints pts = split_by_label(in.has_label ? in.cloud : segment(in.cloud));
  const UnveilResult v2 = unveil_velocity_pruned(pts.ooi, pts.obstacles, params.control);
  const ControlOutput out = combine_control(roi ? *roi : Eigen::Vector3d::Zero(), v2, params.control);
  const FrameImage img = draw_frame_view(in.cloud, pts.ooi, pts.obstacles, out, roi, params);
  write_png(o.output, img);
  nlohmann::json j;
  j["out"] = o.output;
  j["width"] = img.width;
  j["height"] = img.height;
  j["every"] = img.every;
  j["organized"] = in.cloud.height > 1;
  j["labelled"] = in.has_label;
  j["n"] = out.n;
  j["m"] = out.m;
  j["pairs"] = out.pairs;
  j["pushing"] = img.pushing;
  j["v_c2"] = vec_json(out.v_c2);
  j["v_c1"] = roi ? vec_json(out.v_c1) : nlohmann::json(nullptr);
  std::cout << j.dump() << std::endl;
  return 0;
}

const Registrar reg(
    "view",
    "A PNG of one classified frame: the camera image rebuilt from the cloud, OOI points highlighted, obstacle points "
    "that push (r_hat < d_0, eq. (5)-(9)) tinted, the v_c2 arrow; a JSON line on stdout",
    [](CLI::App& sub) -> std::function<int()> {
      auto o = std::make_shared<Options>();
      sub.add_option("cloud", o->input,
                     "PCD: labeled (label 1 = OOI, used as is) or with rgb only (then the segment stage runs with its "
                     "default options, as unveil replay does for unlabelled clouds)")
          ->required();
      sub.add_option("out", o->output, "the PNG file to write (through a temporary name and a rename; not -, stdout carries the JSON line)")->required();
      sub.add_option("--roi", o->roi,
                     "ROI centre X,Y,Z [m] in the camera frame: drawn as a cross, and v_c1 of eq. (3) in the legend. "
                     "Default: roi: of --config; without either no ROI is drawn (v_c2 and the tint do not depend on it)");
      sub.add_option("--intrinsics", o->intrinsics,
                     "FX,FY,CX,CY,WIDTH,HEIGHT of the camera that projects an unorganized cloud, and the image size "
                     "(default 910,910,640,360,1280,720, the D435 of render/realsense.hpp)");
      sub.add_option("--every", o->every,
                     "the cloud's undersampling stride K: an organized cloud's point (j, v) fills pixels K j .. K j + "
                     "K-1 of row v; an unorganized cloud's point fills the K x K square around the pixel it projects "
                     "to, the nearest point winning (z-buffer). 0 (default): auto, WIDTH / the cloud's width for an "
                     "organized cloud of HEIGHT rows whose width divides WIDTH, else 1; 5 for an unorganized cloud");
      o->control.add_to(sub);
      return [o] { return run(*o); };
    });

}  // namespace
}  // namespace unveil::app
