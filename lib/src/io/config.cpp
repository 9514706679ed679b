#include "unveil/io/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"

namespace unveil {

namespace {
double as_number(const YAML::Node& node, const std::string& name, const std::string& key) {
  if (!node.IsScalar()) throw Error(name + ": " + key + " must be a number");
  try {
    const double v = node.as<double>();
    if (!std::isfinite(v)) throw Error(name + ": " + key + " must be finite");
    return v;
  } catch (const YAML::Exception&) {
    throw Error(name + ": " + key + " = '" + quote_for_message(node.Scalar()) + "' is not a number");
  }
}

// Whether the text holds more than one YAML document: a "---" marker after content or after
// another "---", or content after a "..." end marker. Markers are only recognised at column 0,
// where the YAML spec allows nothing else to start with them.
bool has_second_document(const std::string& text) {
  bool started = false, content = false, ended = false;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    const std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    auto marker = [&](const char* m) {
      return line.compare(0, 3, m) == 0 && (line.size() == 3 || line[3] == ' ' || line[3] == '\t' || line[3] == '\r');
    };
    auto has_content = [](const std::string& l, std::size_t from) {
      const std::size_t i = l.find_first_not_of(" \t\r", from);
      return i != std::string::npos && l[i] != '#';
    };
    if (marker("---")) {
      if (started || content) return true;
      started = true;
      content = has_content(line, 3);
    } else if (marker("...")) {
      ended = true;
    } else if (has_content(line, 0) && !(line[0] == '%' && !started && !content)) {
      if (ended) return true;
      content = true;
    }
  }
  return false;
}

bool as_bool(const YAML::Node& node, const std::string& name, const std::string& key) {
  if (node.IsScalar()) {
    const std::string& t = node.Scalar();
    if (t == "true") return true;
    if (t == "false") return false;
  }
  throw Error(name + ": " + key + " must be true or false");
}

// The `persistent:` section: PersistentParams' fields by name.
void apply_persistent(const YAML::Node& map, const std::string& name, PersistentParams& p) {
  if (!map.IsMap()) throw Error(name + ": persistent must be a mapping of parameter names to values");
  struct Num { const char* key; double* dst; };
  struct Flag { const char* key; bool* dst; };
  struct Int { const char* key; int* dst; };
  const Num nums[] = {{"memory_voxel", &p.memory_voxel}, {"memory_see_through", &p.memory_see_through},
                      {"kernel", &p.kernel}, {"neighbour", &p.neighbour}, {"v_max", &p.v_max},
                      {"dead_zone", &p.dead_zone}, {"standoff_depth", &p.standoff_depth},
                      {"standoff_gain", &p.standoff_gain}, {"upright_gain", &p.upright_gain}, {"limit_avoid_gain", &p.limit_avoid_gain},
                      {"limit_avoid_dead_zone", &p.limit_avoid_dead_zone}, {"limit_avoid_park_near", &p.limit_avoid_park_near}, {"clearance", &p.clearance},
                      {"clearance_zone", &p.clearance_zone}, {"clearance_speed", &p.clearance_speed},
                      {"budget_s", &p.budget_s}, {"hold_gain", &p.hold_gain}, {"hold_servo_gain", &p.hold_servo_gain},
                      {"hold_sway_fraction", &p.hold_sway_fraction}, {"hold_sway_radius", &p.hold_sway_radius},
                      {"hold_sway_near", &p.hold_sway_near}, {"hold_bin", &p.hold_bin}, {"hold_axis_radius", &p.hold_axis_radius}, {"search_voxel", &p.search_voxel},
                      {"search_radius", &p.search_radius}, {"search_max_angle", &p.search_max_angle},
                      {"search_extend", &p.search_extend}, {"search_margin", &p.search_margin},
                      {"search_speed", &p.search_speed}, {"search_gain", &p.search_gain},
                      {"search_band_elevation", &p.search_band_elevation}, {"search_band_min_azimuth", &p.search_band_min_azimuth},
                      {"search_band_step", &p.search_band_step}, {"search_reach", &p.search_reach}, {"search_sweep_margin", &p.search_sweep_margin},
                      {"singular_threshold", &p.singular_threshold},
                      {"limit_resolve_roll_weight", &p.limit_resolve_roll_weight},
                      {"limit_resolve_length", &p.limit_resolve_length}};
  const Flag flags[] = {{"memory", &p.memory}, {"standoff", &p.standoff}, {"patience", &p.patience}, {"hold_by_length", &p.hold_by_length}, {"hold_by_area", &p.hold_by_area}, {"hold_clear", &p.hold_clear}, {"hold_servo", &p.hold_servo}, {"hold_sway", &p.hold_sway}, {"mean_over_pushed", &p.mean_over_pushed}, {"search", &p.search}, {"search_band", &p.search_band}, {"search_sweep", &p.search_sweep}, {"limit_avoid_soft", &p.limit_avoid_soft}, {"limit_avoid_park", &p.limit_avoid_park}, {"limit_resolve", &p.limit_resolve}};
  const Int ints[] = {{"memory_max_voxels", &p.memory_max_voxels}, {"memory_contradictions", &p.memory_contradictions},
                      {"search_frames", &p.search_frames}, {"search_rings", &p.search_rings},
                      {"hold_sway_frames", &p.hold_sway_frames}, {"hold_sway_max", &p.hold_sway_max}};
  std::vector<std::string> seen;
  for (const auto& kv : map) {
    std::string key;
    try { key = kv.first.as<std::string>(); } catch (const YAML::Exception&) { throw Error(name + ": a key is not a string"); }
    const std::string full = "persistent." + key;
    if (std::find(seen.begin(), seen.end(), key) != seen.end())
      throw Error(name + ": key '" + quote_for_message(full) + "' is given twice");
    seen.push_back(key);
    bool known = false;
    for (const Num& f : nums)
      if (key == f.key) { *f.dst = as_number(kv.second, name, full); known = true; }
    for (const Flag& f : flags)
      if (key == f.key) { *f.dst = as_bool(kv.second, name, full); known = true; }
    for (const Int& f : ints)
      if (key == f.key) {
        const double v = as_number(kv.second, name, full);
        if (v != std::floor(v) || std::abs(v) > 1e9) throw Error(name + ": " + full + " must be an integer");
        *f.dst = static_cast<int>(v);
        known = true;
      }
    if (!known) throw Error(name + ": unknown key '" + quote_for_message(full) + "'");
  }
}

}  // namespace

void apply_control_yaml_text(const std::string& text, const std::string& name, ControlParams& params,
                             std::optional<Eigen::Vector3d>* roi, PersistentParams* persistent) {
  YAML::Node root;
  try {
    // YAML::Load reads the first document only; a second one would be ignored without a word.
    // (YAML::LoadAll cannot tell: yaml-cpp 0.7's loops forever on some malformed input.)
    if (has_second_document(text)) throw Error(name + ": more than one YAML document");
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    // yaml-cpp's message can quote the offending byte (a NUL, a newline): keep the error one line.
    std::string where;
    if (!e.mark.is_null()) where = " at line " + std::to_string(e.mark.line + 1) + ", column " + std::to_string(e.mark.column + 1);
    throw Error(name + ": malformed YAML" + where + ": " + quote_for_message(e.msg));
  }
  if (root.IsNull()) return;  // an empty file sets nothing
  if (!root.IsMap()) throw Error(name + ": expected a mapping of parameter names to values");
  struct Field { const char* key; double* dst; };
  const Field fields[] = {{"d_c", &params.d_c},           {"d_0", &params.d_0},
                          {"k", &params.k},               {"k_p", &params.k_p},
                          {"k_o", &params.k_o},           {"roi_radius", &params.roi_radius},
                          {"r_hat_min", &params.r_hat_min}, {"lever_min", &params.lever_min}};
  std::vector<std::string> seen;
  for (const auto& kv : root) {
    std::string key;
    try { key = kv.first.as<std::string>(); } catch (const YAML::Exception&) { throw Error(name + ": a key is not a string"); }
    // yaml-cpp keeps both of "k: 1" and "k: 2"; which one wins would be an accident of the order.
    if (std::find(seen.begin(), seen.end(), key) != seen.end())
      throw Error(name + ": key '" + quote_for_message(key) + "' is given twice");
    seen.push_back(key);
    bool known = false;
    for (const Field& f : fields) {
      if (key == f.key) { *f.dst = as_number(kv.second, name, key); known = true; }
    }
    if (key == "roi" && roi != nullptr) {
      const YAML::Node& v = kv.second;
      if (!v.IsSequence() || v.size() != 3) throw Error(name + ": roi must be a list of 3 numbers [x, y, z]");
      *roi = Eigen::Vector3d(as_number(v[0], name, "roi[0]"), as_number(v[1], name, "roi[1]"),
                             as_number(v[2], name, "roi[2]"));
      known = true;
    }
    if (key == "persistent" && persistent != nullptr) {
      apply_persistent(kv.second, name, *persistent);
      known = true;
    }
    if (!known) throw Error(name + ": unknown key '" + quote_for_message(key) + "'");
  }
}

void apply_control_yaml(const std::string& path, ControlParams& params, std::optional<Eigen::Vector3d>* roi,
                        PersistentParams* persistent) {
  apply_control_yaml_text(read_file_bytes(path), path, params, roi, persistent);
}

}  // namespace unveil
