// unveil crop: drops the points farther than R from the camera.
#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/perception/stages.hpp"

namespace unveil::app {
namespace {

struct Options {
  std::string input = "-", output = "-", format = "binary", max_range = "1.0";
};

int run(const Options& o) {
  const PcdFormat format = parse_pcd_format(o.format, "--format");
  const double range = parse_number(o.max_range, "--max-range");
  if (range <= 0.0) throw Error("--max-range = " + o.max_range + ": must be positive [m]");
  PcdCloud in = read_pcd(o.input);
  write_pcd(o.output, crop(std::move(in.cloud), range), in.has_rgb, in.has_label, format);
  return 0;
}

const Registrar reg("crop", "Drops the points farther than R (Euclidean distance) from the camera, and invalid points",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("input", o->input, "input PCD, '-' for stdin");
                      sub.add_option("output", o->output, "output PCD, '-' for stdout");
                      sub.add_option("--max-range", o->max_range, "largest distance R from the camera kept [m]");
                      sub.add_option("--format", o->format, "output DATA kind: binary, ascii or binary_compressed");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
