// unveil segment: HSV thresholding (OpenCV convention) into a labeled cloud, label 1 = OOI.
#include <cmath>
#include <iostream>
#include <tuple>

#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/perception/stages.hpp"

namespace unveil::app {
namespace {

struct Options {
  std::string input = "-", output = "-", format = "binary";
  std::string hue, sat, val, ooi_range;
};

std::pair<int, int> int_pair(const std::string& text, const char* what) {
  const auto v = parse_number_list(text, 2, what);
  for (double x : v)
    if (x != std::floor(x)) throw Error(std::string(what) + ": '" + text + "' must be two integers LO,HI");
  if (std::abs(v[0]) > 1e6 || std::abs(v[1]) > 1e6) throw Error(std::string(what) + ": '" + text + "' is out of range");
  return {static_cast<int>(v[0]), static_cast<int>(v[1])};
}

int run(const Options& o) {
  const PcdFormat format = parse_pcd_format(o.format, "--format");
  SegmentParams p;
  if (!o.hue.empty()) std::tie(p.hsv.hue_lo, p.hsv.hue_hi) = int_pair(o.hue, "--hue");
  if (!o.sat.empty()) std::tie(p.hsv.sat_lo, p.hsv.sat_hi) = int_pair(o.sat, "--sat");
  if (!o.val.empty()) std::tie(p.hsv.val_lo, p.hsv.val_hi) = int_pair(o.val, "--val");
  if (!o.ooi_range.empty()) p.ooi_range_m = parse_number(o.ooi_range, "--ooi-range");
  const std::string err = p.validate();
  if (!err.empty()) throw Error("bad threshold: " + err);
  PcdCloud in = read_pcd(o.input);
  if (!in.has_rgb)
    throw Error((o.input == "-" ? std::string("<stdin>") : o.input) + ": the PCD has no rgb field (segment needs colour)");
  SegmentStats stats;
  const Cloud out = segment(std::move(in.cloud), p, &stats);
  write_pcd(o.output, out, true, true, format);
  std::cerr << "unveil segment: " << stats.ooi << " OOI points, " << stats.obstacles << " obstacle points, "
            << stats.dropped_beyond_range << " OOI-coloured points beyond --ooi-range " << p.ooi_range_m
            << " m dropped\n";
  return 0;
}

const Registrar reg("segment",
                    "HSV thresholds (OpenCV: H 0-180, wrapping through red when LO > HI) into a labeled cloud "
                    "(x y z rgb label; 1 = OOI, 0 = obstacle)",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      const SegmentParams d;
                      auto pair = [](int a, int b) { return std::to_string(a) + "," + std::to_string(b); };
                      sub.add_option("input", o->input, "input PCD with rgb, '-' for stdin");
                      sub.add_option("output", o->output, "output PCD, '-' for stdout");
                      sub.add_option("--hue", o->hue, "hue range LO,HI in 0-180 (default " + pair(d.hsv.hue_lo, d.hsv.hue_hi) + ")");
                      sub.add_option("--sat", o->sat, "saturation range LO,HI in 0-255 (default " + pair(d.hsv.sat_lo, d.hsv.sat_hi) + ")");
                      sub.add_option("--val", o->val, "value range LO,HI in 0-255 (default " + pair(d.hsv.val_lo, d.hsv.val_hi) + ")");
                      sub.add_option("--ooi-range", o->ooi_range,
                                     "OOI detection range R [m]: OOI-coloured points farther away are dropped (default 0.5)");
                      sub.add_option("--format", o->format, "output DATA kind: binary, ascii or binary_compressed");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
