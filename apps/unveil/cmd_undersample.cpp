// unveil undersample: the paper's uniform undersampling (Section VI), keeping every K-th point.
#include "registry.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/perception/stages.hpp"

namespace unveil::app {
namespace {

struct Options {
  std::string input = "-", output = "-", format = "binary";
  int every = 5;
};

int run(const Options& o) {
  const PcdFormat format = parse_pcd_format(o.format, "--format");
  if (o.every < 1) throw Error("--every = " + std::to_string(o.every) + ": must be an integer >= 1");
  const PcdCloud in = read_pcd(o.input);
  write_pcd(o.output, undersample(in.cloud, o.every), in.has_rgb, in.has_label, format);
  return 0;
}

const Registrar reg("undersample",
                    "Keeps every K-th point of a PCD (the paper's uniform undersampling) and drops invalid points",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("input", o->input, "input PCD, '-' for stdin");
                      sub.add_option("output", o->output, "output PCD, '-' for stdout");
                      sub.add_option("--every", o->every, "keep the points whose index is a multiple of K");
                      sub.add_option("--format", o->format, "output DATA kind: binary, ascii or binary_compressed");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
