// The `unveil` tool: one executable, one subcommand per file in this folder.
#include <algorithm>
#include <iostream>

#include "registry.hpp"
#include "unveil/version.hpp"

namespace unveil::app {
std::vector<Subcommand>& registry() {
  static std::vector<Subcommand> r;
  return r;
}
}  // namespace unveil::app

int main(int argc, char** argv) {
  using unveil::app::registry;
  CLI::App app{"unveil: reach a region of interest and unveil a partly occluded object of interest\n"
               "from the classified point cloud of an eye-in-hand camera (Papageorgiou, Koutras, Doulgeri)."};
  app.set_version_flag("--version", "unveil " UNVEIL_VERSION_STRING);
  app.option_defaults()->always_capture_default();
  app.require_subcommand(1);
  auto subs = registry();
  std::sort(subs.begin(), subs.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::vector<std::pair<CLI::App*, std::function<int()>>> runs;
  for (auto& s : subs) {
    CLI::App* sub = app.add_subcommand(s.name, s.help);
    runs.emplace_back(sub, s.setup(*sub));
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  for (auto& [sub, run] : runs) {
    if (!sub->parsed()) continue;
    try {
      return run();
    } catch (const std::exception& e) {
      std::cerr << "unveil " << sub->get_name() << ": " << e.what() << '\n';
      return 1;
    }
  }
  return 2;
}
