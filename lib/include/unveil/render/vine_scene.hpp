/// @file
/// The mock vine of the paper's experiment (Section VI), as analytic primitives in a world frame
/// with z up, metres: canes (cordon) and trellis wires as brown / grey cylinders, vine leaves on
/// stems (petioles), a purple grape cluster of packed spheres and the object of interest, the red
/// stalk (an ~8 mm x 60 mm tube from the cane to the top of the cluster). The ROI is a sphere of
/// radius roi_radius (0.4 m in the paper) at the cluster centre. Wind sways the leaves about their
/// stem bases as a deterministic function of time; nothing else moves.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

/// The simulated rig: the vine scene, the virtual RealSense, and the closed-loop experiments of
/// Sections V and VI with their recording.
namespace unveil::sim {

/// An 8-bit colour.
struct Rgb {
  /// Red, green and blue.
  ///@{
  std::uint8_t r = 0, g = 0, b = 0;
  ///@}
  /// Same three channels.
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
};

/// A straight cylinder with flat caps from p0_world to p1_world: a cane, a wire or the stalk.
struct Rod {
  /// One end of the axis [m].
  Eigen::Vector3d p0_world = Eigen::Vector3d::Zero();
  /// The other end [m].
  Eigen::Vector3d p1_world = Eigen::Vector3d::UnitX();
  double radius = 0.01;  ///< metres
  /// Surface colour.
  Rgb color;
  /// Empty when valid, else "<name>.<field> = <value>: <why>".
  std::string validate(const std::string& name) const;
};

/// A vine leaf: a stem (petiole, a thin cylinder) from base_world to base_world + stem_world, then a
/// blade (flat, or a spherical cap when curvature != 0) with a five-lobed outline that starts at
/// the stem's end and extends `length` along axis_world and `width` across it.
struct Leaf {
  Eigen::Vector3d base_world = Eigen::Vector3d::Zero();  ///< where the stem leaves the cane
  Eigen::Vector3d stem_world = Eigen::Vector3d(0, -0.05, -0.03);  ///< base -> blade base
  Eigen::Vector3d axis_world = Eigen::Vector3d(0, 0, -1);  ///< in the blade, blade base -> tip
  Eigen::Vector3d normal_world = Eigen::Vector3d(0, -1, 0);  ///< blade normal (orthogonalised to axis)
  double length = 0.14;       ///< blade extent along axis [m]
  double width = 0.14;        ///< blade extent across axis [m]
  double curvature = 0.0;     ///< 1/m, signed along the normal; 0 = flat
  double lobe = 0.2;          ///< depth of the five lobe notches, 0 = an ellipse; [0, 0.6]
  double stem_radius = 0.0015;  ///< petiole radius [m]; 0 = no visible stem
  /// Blade and stem colour.
  Rgb color{62, 128, 42};
  double phase = 0.0;         ///< wind phase [rad]
  /// Empty when valid, else a message naming `name`, the field and the value.
  std::string validate(const std::string& name) const;
};

/// Tens of berries (spheres) packed in a cone whose base (the top of the cluster) is at top_world
/// and whose apex is `length` along axis_world. Positions come from a seeded packing.
struct Cluster {
  /// Centre of the cone's base, the top of the cluster [m].
  Eigen::Vector3d top_world = Eigen::Vector3d(0, 0, 1.2);
  Eigen::Vector3d axis_world = Eigen::Vector3d(0, 0, -1);  ///< top -> apex
  double length = 0.14;        ///< [m]
  double top_radius = 0.05;    ///< cone radius at the top [m]
  double berry_radius = 0.009; ///< [m]
  int berries = 60;            ///< wanted count; the packing may place fewer if they do not fit
  /// Seed of the packing.
  std::uint64_t seed = 1;
  Rgb color{72, 30, 88};       ///< purple: a realistic trap for a red threshold
  /// Empty when valid, else a message naming `name`, the field and the value.
  std::string validate(const std::string& name) const;
  /// Deterministic berry centres (world), at least 1.75 radii apart, inside the cone.
  std::vector<Eigen::Vector3d> berry_centers_world() const;
};

/// Leaves sway about their stem bases: swing theta(t) = amplitude sin(2 pi frequency t + phase)
/// about the horizontal axis across the stem, and a twist of half that about the stem itself.
struct Wind {
  double amplitude = 0.08;  ///< rad; 0 = no wind
  double frequency = 0.5;   ///< Hz
  /// Empty when valid, else a message naming the field and the value.
  std::string validate() const;
};

/// The camera's pose where an approach starts: either eye/target (look-at, image down as close
/// to world -z as possible; target defaults to the ROI centre) or a pose X,Y,Z,RX,RY,RZ.
struct ApproachStart {
  /// Camera position [m].
  Eigen::Vector3d eye_world = Eigen::Vector3d(0.05, -0.95, 1.2);
  /// Point the camera looks at (unset: the ROI centre).
  std::optional<Eigen::Vector3d> target_world;
  std::optional<Eigen::Matrix<double, 6, 1>> pose;  ///< translation, rotation vector; wins if set
};

/// The whole mock vine, world frame (z up, metres), and where the approach starts.
struct VineScene {
  std::vector<Rod> canes;  ///< brown
  std::vector<Rod> wires;  ///< grey
  Rod stalk;               ///< red: the object of interest (label 1)
  /// The grape cluster.
  Cluster cluster;
  /// The leaves, each on its stem.
  std::vector<Leaf> leaves;
  /// How the leaves sway.
  Wind wind;
  double roi_radius = 0.4;  ///< [m], the paper's r
  /// The camera pose at the start of an approach.
  ApproachStart approach_start;

  /// Empty when valid, else a message naming the field and the value.
  std::string validate() const;
  /// ROI centre = the centroid of the berry centres (the stalk's lower end if there are none).
  Eigen::Vector3d roi_center_world() const;
  /// The camera pose of approach_start.
  Eigen::Isometry3d T_world_cam_start() const;
  /// The stalk's midpoint.
  Eigen::Vector3d stalk_center_world() const { return 0.5 * (stalk.p0_world + stalk.p1_world); }
};

/// A leaf as it is at `time_s` seconds under `wind`: stem, axis and normal rotated about base_world.
Leaf leaf_at_time(const Leaf& leaf, const Wind& wind, double time_s);

/// The built-in default (the same scene as data/vine/scene.yaml when that file is regenerated).
VineScene default_scene();
/// A seeded variation: 10-30 leaves (1-3 of them partly in front of the stalk as seen from the
/// approach start), sizes, poses, cluster size and position, stalk length 50-70 mm.
VineScene random_scene(std::uint64_t seed);

/// Loads a scene YAML (see data/vine/scene.yaml for the keys). Throws unveil::Error naming the
/// file and the key (e.g. "scene.yaml: leaves[3].normal: expected a list of 3 numbers").
VineScene load_scene_yaml(const std::string& path);
/// The same from the YAML text itself; `name` is the file name the messages give.
VineScene parse_scene_yaml(const std::string& text, const std::string& name);
/// The YAML text of a scene (parse_scene_yaml reads it back to the same values).
std::string scene_to_yaml(const VineScene& scene);

}  // namespace unveil::sim
