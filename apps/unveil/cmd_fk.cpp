// unveil fk: forward kinematics of the UR5e flange and of the camera through the mount transform.
#include <iostream>
#include <sstream>

#include "common.hpp"
#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/robot/ur5e.hpp"

namespace unveil::app {
namespace {

std::string default_mount_text() {
  std::ostringstream os;
  const auto m = default_d435_mount_xyz_rotvec();
  for (std::size_t i = 0; i < m.size(); ++i) os << (i ? "," : "") << m[i];
  return os.str();
}

struct Options {
  std::string q;
  std::string mount = default_mount_text();
};

int run(const Options& o) {
  const auto qv = parse_number_list(o.q, 6, "--q");
  const auto mv = parse_number_list(o.mount, 6, "--mount");
  const Ur5e arm(mount_from_xyz_rotvec(mv[0], mv[1], mv[2], mv[3], mv[4], mv[5]));
  const JointVector q = Eigen::Map<const JointVector>(qv.data());
  nlohmann::json j;
  j["T_base_flange"] = mat_json(arm.fk_flange(q).matrix());
  j["T_base_cam"] = mat_json(arm.fk_cam(q).matrix());
  std::cout << j.dump() << std::endl;
  return 0;
}

const Registrar reg("fk", "UR5e forward kinematics (DH base frame): T_base_flange and T_base_cam as 4x4 JSON",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("--q", o->q, "joint angles Q1,...,Q6 [rad], base to wrist 3")->required();
                      sub.add_option("--mount", o->mount,
                                     "flange-to-camera transform X,Y,Z [m],RX,RY,RZ [rotation vector, rad] in the "
                                     "flange frame; the default is a RealSense D435 bracket, 0,0,0,0,0,0 makes the camera the flange");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
