#include "unveil/robot/ur5e.hpp"

#include <cmath>

namespace unveil {

namespace {

// T_{i-1,i} = Rz(q) Tz(d) Tx(a) Rx(alpha), written out.
Eigen::Isometry3d dh_transform(const DhRow& row, double q) {
  const double cq = std::cos(q), sq = std::sin(q);
  const double ca = std::cos(row.alpha), sa = std::sin(row.alpha);
  Eigen::Matrix4d m;
  m << cq, -sq * ca, sq * sa, row.a * cq,
       sq, cq * ca, -cq * sa, row.a * sq,
       0.0, sa, ca, row.d,
       0.0, 0.0, 0.0, 1.0;
  Eigen::Isometry3d t;
  t.matrix() = m;
  return t;
}
}  // namespace

const std::array<DhRow, 6>& ur5e_dh() {
  static const std::array<DhRow, 6> table = {{
      {0.0, 0.1625, kPi / 2},
      {-0.425, 0.0, 0.0},
      {-0.3922, 0.0, 0.0},
      {0.0, 0.1333, kPi / 2},
      {0.0, 0.0997, -kPi / 2},
      {0.0, 0.0996, 0.0},
  }};
  return table;
}

Eigen::Isometry3d mount_from_xyz_rotvec(double x, double y, double z, double rx, double ry, double rz) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d rv(rx, ry, rz);
  const double angle = rv.norm();
  if (angle > 0.0) t.linear() = Eigen::AngleAxisd(angle, rv / angle).toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

std::array<double, 6> default_d435_mount_xyz_rotvec() { return {0.0, -0.065, 0.03, 0.0, 0.0, 0.0}; }

Eigen::Isometry3d default_d435_mount() {
  const auto m = default_d435_mount_xyz_rotvec();
  return mount_from_xyz_rotvec(m[0], m[1], m[2], m[3], m[4], m[5]);
}

Ur5e::Ur5e(const Eigen::Isometry3d& T_flange_cam) : T_flange_cam_(T_flange_cam) {}

std::array<Eigen::Isometry3d, 7> Ur5e::joint_frames(const JointVector& q) const {
  std::array<Eigen::Isometry3d, 7> frames;
  frames[0] = Eigen::Isometry3d::Identity();
  const auto& dh = ur5e_dh();
  for (int i = 0; i < 6; ++i) frames[i + 1] = frames[i] * dh_transform(dh[i], q(i));
  return frames;
}

Eigen::Isometry3d Ur5e::fk_flange(const JointVector& q) const { return joint_frames(q)[6]; }

Eigen::Isometry3d Ur5e::fk_cam(const JointVector& q) const { return fk_flange(q) * T_flange_cam_; }

Jacobian6 Ur5e::jacobian_base(const JointVector& q) const {
  const auto frames = joint_frames(q);
  const Eigen::Vector3d p_base_cam = (frames[6] * T_flange_cam_).translation();
  Jacobian6 J_base;
  for (int i = 0; i < 6; ++i) {
    // Revolute joint i+1 turns about z_{i} through o_{i} (both in base coordinates).
    const Eigen::Vector3d z = frames[i].linear().col(2);
    const Eigen::Vector3d o = frames[i].translation();
    J_base.block<3, 1>(0, i) = z.cross(p_base_cam - o);
    J_base.block<3, 1>(3, i) = z;
  }
  return J_base;
}

Jacobian6 Ur5e::jacobian_cam(const JointVector& q) const {
  const Eigen::Matrix3d R_base_cam = fk_cam(q).linear();
  const Jacobian6 J_base = jacobian_base(q);
  Jacobian6 J_cam;
  J_cam.topRows<3>() = R_base_cam.transpose() * J_base.topRows<3>();
  J_cam.bottomRows<3>() = R_base_cam.transpose() * J_base.bottomRows<3>();
  return J_cam;
}

}  // namespace unveil
