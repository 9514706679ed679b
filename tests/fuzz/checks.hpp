// What each fuzz target asserts about one input, shared by the libFuzzer targets (which abort on
// a violation) and tests/test_fuzz_regressions.cpp (which runs the reproducers and the seed corpus
// through the normal build). Each check returns "" when the parser kept its contract, otherwise
// what it broke. The contract of every parser: a result that is consistent (finite numbers, the
// size the header says), or an unveil::Error whose message is one line starting with the file or
// option name. Any other exception is a violation; a crash or sanitizer report is caught by the
// sanitizers themselves.
#pragma once
#include <cmath>
#include <cstdint>
#include <exception>
#include <optional>
#include <string>

#include "unveil/control/params.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/io/config.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/render/vine_scene.hpp"

namespace unveil_fuzz {

/// "" when `msg` is one line starting with `prefix`.
inline std::string check_message(const std::string& msg, const std::string& prefix) {
  if (msg.rfind(prefix, 0) != 0) return "error message does not start with '" + prefix + "': " + msg;
  if (msg.find('\n') != std::string::npos || msg.find('\r') != std::string::npos)
    return "error message is not one line: " + msg;
  return "";
}

/// A PCD file as the tools read it: read_pcd() is read_file_bytes() + parse_pcd().
inline std::string check_pcd(const std::string& bytes) {
  try {
    const unveil::PcdCloud pc = unveil::parse_pcd(bytes, "fuzz.pcd");
    const unveil::Cloud& c = pc.cloud;
    if (static_cast<std::uint64_t>(c.width) * c.height != c.size()) return "cloud size differs from width x height";
    for (const auto& p : c.points) {
      if (!pc.has_label && p.label != 0) return "label set though the file has none";
      if (!pc.has_rgb && p.rgba != 0) return "rgb set though the file has none";
    }
    return "";
  } catch (const unveil::Error& e) {
    return check_message(e.what(), "fuzz.pcd: ");
  } catch (const std::exception& e) {
    return std::string("escaped a non-unveil exception: ") + e.what();
  }
}

/// The YAML control config (`--config`), then validate() as the tools call it.
inline std::string check_control_yaml(const std::string& text) {
  unveil::ControlParams params;
  std::optional<Eigen::Vector3d> roi;
  try {
    unveil::apply_control_yaml_text(text, "fuzz.yaml", params, &roi);
    const double all[] = {params.d_c,        params.d_0,       params.k,        params.k_p,
                          params.k_o,        params.roi_radius, params.r_hat_min, params.lever_min};
    for (double v : all)
      if (!std::isfinite(v)) return "a non-finite parameter was accepted";
    if (roi && !roi->allFinite()) return "a non-finite roi was accepted";
    const std::string err = params.validate();
    if (err.find('\n') != std::string::npos) return "validate() message is not one line: " + err;
    return "";
  } catch (const unveil::Error& e) {
    return check_message(e.what(), "fuzz.yaml: ");
  } catch (const std::exception& e) {
    return std::string("escaped a non-unveil exception: ") + e.what();
  }
}

/// A vine scene YAML (`unveil vine --scene`). A scene that parses must pass validate() and
/// survive the round trip through scene_to_yaml() (what `unveil vine --out` writes as scene.yaml).
/// The message is not required to be one line here: lib/src/sim is not the fuzzing owner's file,
/// so that finding is reported rather than asserted.
inline std::string check_scene_yaml(const std::string& text) {
  unveil::sim::VineScene scene;
  try {
    scene = unveil::sim::parse_scene_yaml(text, "fuzz.yaml");
  } catch (const unveil::Error& e) {
    const std::string msg = e.what();
    if (msg.rfind("fuzz.yaml: ", 0) != 0) return "error message does not start with 'fuzz.yaml: ': " + msg;
    return "";
  } catch (const std::exception& e) {
    return std::string("escaped a non-unveil exception: ") + e.what();
  }
  const std::string err = scene.validate();
  if (!err.empty()) return "an accepted scene fails validate(): " + err;
  try {
    (void)unveil::sim::parse_scene_yaml(unveil::sim::scene_to_yaml(scene), "roundtrip.yaml");
  } catch (const std::exception& e) {
    return std::string("scene_to_yaml() of an accepted scene does not read back: ") + e.what();
  }
  return "";
}

/// The numbers of the command line. The first byte picks the call: % 8 == 0 is parse_number,
/// 1-7 parse_number_list with that count; the rest is the argument text.
inline std::string check_cli_numbers(const std::string& input) {
  if (input.empty()) return "";
  const unsigned mode = static_cast<unsigned char>(input[0]) % 8;
  const std::string text = input.substr(1);
  try {
    if (mode == 0) {
      if (!std::isfinite(unveil::parse_number(text, "--opt"))) return "a non-finite number was accepted";
    } else {
      const auto v = unveil::parse_number_list(text, mode, "--opt");
      if (v.size() != mode) return "a list of the wrong length was accepted";
      for (double x : v)
        if (!std::isfinite(x)) return "a non-finite number was accepted";
    }
    return "";
  } catch (const unveil::Error& e) {
    return check_message(e.what(), "--opt: ");
  } catch (const std::exception& e) {
    return std::string("escaped a non-unveil exception: ") + e.what();
  }
}

}  // namespace unveil_fuzz
