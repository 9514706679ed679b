/// @file
/// YAML configuration files that map 1:1 onto the parameter structs.
#pragma once
#include <Eigen/Core>
#include <optional>
#include <string>

#include "unveil/control/params.hpp"
#include "unveil/control/persistent.hpp"

namespace unveil {

/// Reads a YAML mapping whose keys are the fields of ControlParams (d_c, d_0, k, k_p, k_o,
/// roi_radius, r_hat_min, lever_min) and optionally `roi: [x, y, z]` (the ROI centre in the
/// camera frame), and sets what it names. Throws Error naming the file and the key on unknown
/// keys, non-numeric values or malformed YAML. Does not validate the values (call validate()).
/// With `persistent` given, a key `persistent:` holding a mapping of PersistentParams' fields (same
/// names; booleans as true/false) is read into it; without, that key is unknown.
void apply_control_yaml(const std::string& path, ControlParams& params, std::optional<Eigen::Vector3d>* roi,
                        PersistentParams* persistent = nullptr);

/// The same, from YAML text; `name` is used in messages.
void apply_control_yaml_text(const std::string& text, const std::string& name, ControlParams& params,
                             std::optional<Eigen::Vector3d>* roi, PersistentParams* persistent = nullptr);

}  // namespace unveil
