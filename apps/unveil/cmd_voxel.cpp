// unveil voxel: voxel-grid undersampling with PCL's VoxelGrid.
#include "registry.hpp"
#include "unveil/io/cli_parse.hpp"
#include "unveil/core/error.hpp"
#include "unveil/io/pcd.hpp"
#include "unveil/perception/stages.hpp"

namespace unveil::app {
namespace {

struct Options {
  std::string input = "-", output = "-", format = "binary", leaf = "0.005";
};

int run(const Options& o) {
  const PcdFormat format = parse_pcd_format(o.format, "--format");
  const double leaf = parse_number(o.leaf, "--leaf");
  if (leaf <= 0.0) throw Error("--leaf = " + o.leaf + ": must be positive [m]");
  const PcdCloud in = read_pcd(o.input);
  write_pcd(o.output, voxel(in.cloud, leaf), in.has_rgb, in.has_label, format);
  return 0;
}

const Registrar reg("voxel",
                    "Voxel-grid undersampling (PCL VoxelGrid: centroid, mean colour, majority label per voxel)",
                    [](CLI::App& sub) -> std::function<int()> {
                      auto o = std::make_shared<Options>();
                      sub.add_option("input", o->input, "input PCD, '-' for stdin");
                      sub.add_option("output", o->output, "output PCD, '-' for stdout");
                      sub.add_option("--leaf", o->leaf, "voxel edge L [m]");
                      sub.add_option("--format", o->format, "output DATA kind: binary, ascii or binary_compressed");
                      return [o] { return run(*o); };
                    });

}  // namespace
}  // namespace unveil::app
