// unveil render: one frame of the virtual RealSense D435 looking at the mock vine, as a PCD, with
// the ground truth about the stalk (the object of interest) as JSON on stdout.
#include <iostream>
#include <memory>

#include "common.hpp"
#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/render/realsense.hpp"
#include "unveil/render/vine_scene.hpp"

namespace unveil::app {
namespace {

struct Options {
  std::string scene_file;
  std::string random_seed;
  std::string pose, look_at, target;
  std::string time = "0";
  std::string noise;
  std::string seed = "0";
  std::string invalid = "zero";
  std::string intrinsics, range, depth_unit;
  std::string every = "1";
  std::string save_scene;
  bool truth = false, ascii = false, compressed = false;
  std::string out;
};

std::uint64_t parse_seed(const std::string& text, const std::string& what) {
  const double v = parse_number(text, what);
  if (v < 0 || v != std::floor(v) || v > 9.007199254740992e15) throw Error(what + ": '" + text + "' is not a non-negative integer");
  return static_cast<std::uint64_t>(v);
}

sim::VineScene load_scene(const Options& o, std::string* description) {
  if (!o.scene_file.empty() && !o.random_seed.empty()) throw Error("give --scene or --random-scene, not both");
  if (!o.scene_file.empty()) {
    *description = o.scene_file;
    return sim::load_scene_yaml(o.scene_file);
  }
  if (!o.random_seed.empty()) {
    const std::uint64_t s = parse_seed(o.random_seed, "--random-scene");
    *description = "random:" + std::to_string(s);
    return sim::random_scene(s);
  }
  *description = "default";
  return sim::default_scene();
}

int run(const Options& o) {
  std::string scene_name;
  const sim::VineScene scene = load_scene(o, &scene_name);
  if (!o.save_scene.empty()) write_file_atomic(o.save_scene, sim::scene_to_yaml(scene));

  sim::RenderParams rp;
  rp.time_s = parse_number(o.time, "--time");
  if (!o.noise.empty()) rp.noise_c = parse_number(o.noise, "--noise");
  rp.seed = parse_seed(o.seed, "--seed");
  if (o.invalid == "zero") rp.invalid = sim::InvalidMode::zero;
  else if (o.invalid == "nan") rp.invalid = sim::InvalidMode::nan;
  else throw Error("--invalid: '" + o.invalid + "' must be zero or nan");
  if (!o.intrinsics.empty()) {
    const auto v = parse_number_list(o.intrinsics, 6, "--intrinsics");
    rp.intrinsics.fx = v[0];
    rp.intrinsics.fy = v[1];
    rp.intrinsics.cx = v[2];
    rp.intrinsics.cy = v[3];
    if (v[4] != std::floor(v[4]) || v[5] != std::floor(v[5]) || v[4] < 1 || v[5] < 1 || v[4] > 8192 || v[5] > 8192)
      throw Error("--intrinsics: width and height must be integers in [1, 8192]");
    rp.intrinsics.width = static_cast<int>(v[4]);
    rp.intrinsics.height = static_cast<int>(v[5]);
  }
  if (!o.range.empty()) {
    const auto v = parse_number_list(o.range, 2, "--range");
    rp.intrinsics.min_depth = v[0];
    rp.intrinsics.max_depth = v[1];
  }
  if (!o.depth_unit.empty()) rp.intrinsics.depth_unit = parse_number(o.depth_unit, "--depth-unit");
  if (const std::string e = rp.validate(); !e.empty()) throw Error("bad parameter: " + e);
  const double every_d = parse_number(o.every, "--every");
  if (every_d < 1 || every_d != std::floor(every_d) || every_d > 1e6) throw Error("--every: '" + o.every + "' must be an integer >= 1");
  const int every = static_cast<int>(every_d);
  if (o.ascii && o.compressed) throw Error("give --ascii or --compressed, not both");

  Eigen::Isometry3d T_world_cam;
  if (!o.pose.empty() && (!o.look_at.empty() || !o.target.empty())) throw Error("give --pose or --look-at/--target, not both");
  if (!o.pose.empty()) {
    const auto v = parse_number_list(o.pose, 6, "--pose");
    Eigen::Matrix<double, 6, 1> x;
    for (int i = 0; i < 6; ++i) x(i) = v[static_cast<std::size_t>(i)];
    T_world_cam = sim::pose_from_vector(x);
  } else if (!o.look_at.empty() || !o.target.empty()) {
    if (o.look_at.empty() || o.target.empty()) throw Error("--look-at and --target go together");
    const auto e = parse_number_list(o.look_at, 3, "--look-at");
    const auto t = parse_number_list(o.target, 3, "--target");
    const Eigen::Vector3d eye(e[0], e[1], e[2]), target(t[0], t[1], t[2]);
    if ((target - eye).norm() < 1e-9) throw Error("--look-at and --target must differ");
    T_world_cam = sim::look_at(eye, target);
  } else {
    T_world_cam = scene.T_world_cam_start();
  }

  sim::VirtualRealSense cam(scene, rp);
  const sim::Frame& frame = cam.render(T_world_cam);
  const Cloud out_cloud = every == 1 ? frame.cloud : sim::undersample_every(frame.cloud, every);
  const PcdFormat fmt = o.ascii ? PcdFormat::ascii : (o.compressed ? PcdFormat::binary_compressed : PcdFormat::binary);
  write_pcd(o.out, out_cloud, true, o.truth, fmt);
  if (o.out == "-") return 0;

  long valid = 0, stalk_points = 0;
  for (const auto& p : out_cloud.points) {
    if (!is_valid(p)) continue;
    ++valid;
    if (p.label == kOoiLabel) ++stalk_points;
  }
  const Eigen::Vector3d p_cam_world = T_world_cam.translation();
  nlohmann::json j;
  j["T_world_cam"] = mat_json(T_world_cam.matrix());
  j["roi_center"] = vec_json(scene.roi_center_world());
  j["roi_radius"] = scene.roi_radius;
  j["stalk_pixels_visible"] = frame.truth.stalk_pixels_visible;
  j["stalk_pixels_unoccluded"] = frame.truth.stalk_pixels_unoccluded;
  j["visible_fraction"] = frame.truth.visible_fraction;
  j["ms"] = frame.ms;
  j["scene"] = scene_name;
  j["stalk"] = {vec_json(scene.stalk.p0_world), vec_json(scene.stalk.p1_world)};
  j["distance_to_stalk"] = (scene.stalk_center_world() - p_cam_world).norm();
  j["distance_to_roi"] = (scene.roi_center_world() - p_cam_world).norm();
  j["time"] = rp.time_s;
  j["noise_c"] = rp.noise_c;
  j["seed"] = rp.seed;
  j["invalid"] = o.invalid;
  const auto& K = rp.intrinsics;
  j["intrinsics"] = {{"fx", K.fx}, {"fy", K.fy}, {"cx", K.cx}, {"cy", K.cy}, {"width", K.width},
                     {"height", K.height}, {"min_depth", K.min_depth}, {"max_depth", K.max_depth},
                     {"depth_unit", K.depth_unit}};
  j["every"] = every;
  j["width"] = out_cloud.width;
  j["height"] = out_cloud.height;
  j["points_valid"] = valid;
  j["stalk_points"] = stalk_points;
  std::cout << j.dump() << std::endl;
  return 0;
}

const Registrar reg(
    "render",
    "Render the mock vine through a virtual RealSense D435 (organized XYZRGB[L] PCD, camera optical frame); "
    "JSON ground truth on stdout when OUT is a file",
    [](CLI::App& sub) -> std::function<int()> {
      auto o = std::make_shared<Options>();
      const sim::RenderParams def;
      sub.add_option("--scene", o->scene_file, "scene YAML (default: the built-in scene = data/vine/scene.yaml)");
      sub.add_option("--random-scene", o->random_seed, "a seeded random vine instead of --scene")->type_name("INT");
      sub.add_option("--pose", o->pose, "camera pose in the world X,Y,Z,RX,RY,RZ (translation [m], rotation vector [rad])");
      sub.add_option("--look-at", o->look_at, "camera eye EX,EY,EZ in the world (with --target; image down ~ world -z)");
      sub.add_option("--target", o->target, "point TX,TY,TZ the camera looks at (with --look-at)");
      sub.add_option("--time", o->time, "scene time for the wind [s]");
      sub.add_option("--noise", o->noise, "depth noise c: sigma = c z^2 [1/m], 0 = off (default " +
                                              CLI::detail::to_string(def.noise_c) + ")");
      sub.add_option("--seed", o->seed, "noise seed (same seed, pose and time: the same frame)")->type_name("INT");
      sub.add_option("--invalid", o->invalid, "invalid pixels as zero (0,0,0; librealsense) or nan");
      sub.add_option("--intrinsics", o->intrinsics, "FX,FY,CX,CY,WIDTH,HEIGHT (default 910,910,640,360,1280,720)");
      sub.add_option("--range", o->range, "valid depth MIN,MAX [m] (default 0.1,3)");
      sub.add_option("--depth-unit", o->depth_unit, "depth quantization step [m] (default 0.001, the D435's Z16 unit; 0 = off)");
      sub.add_option("--every", o->every, "keep every N-th point of the organized frame (5 = the paper's undersampling); "
                                          "stays organized (W/N x H) when N divides the width")
          ->type_name("INT");
      sub.add_flag("--truth", o->truth, "add the label field: 1 on stalk pixels, 0 elsewhere");
      sub.add_flag("--ascii", o->ascii, "ascii PCD");
      sub.add_flag("--compressed", o->compressed, "binary_compressed PCD");
      sub.add_option("--save-scene", o->save_scene, "also write the scene as YAML to this file");
      sub.add_option("out", o->out, "output PCD file, or - for stdout (then no JSON)")->required();
      return [o] { return run(*o); };
    });

}  // namespace
}  // namespace unveil::app
