// Each subcommand registers itself from its own file with a namespace-scope Registrar (below),
// e.g. `const Registrar reg("crop", "help", [](CLI::App& sub) { ...; return [o] { return run(*o); }; });`
// in an anonymous namespace, so adding one never touches main.cpp.
#pragma once
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace unveil::app {

/// Declares the subcommand's options on `sub` and returns the function that runs it (its exit
/// code). Runtime errors are thrown as exceptions; main() prints them as one line on stderr.
using Setup = std::function<std::function<int()>(CLI::App& sub)>;

struct Subcommand {
  std::string name;
  std::string help;
  Setup setup;
};

std::vector<Subcommand>& registry();

struct Registrar {
  Registrar(std::string name, std::string help, Setup setup) {
    registry().push_back({std::move(name), std::move(help), std::move(setup)});
  }
};

}  // namespace unveil::app
