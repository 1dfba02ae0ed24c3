// Subcommand registration: each tools/cmd_*.cc defines one subcommand and
// registers it with a static CommandRegistrar; main() builds the CLI from them.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace wheelsight::tools {

struct GlobalFlags {
  bool quiet = false;
};

struct Command {
  std::string name;
  std::string description;
  // Adds options to `app` and returns the function that runs the command
  // (returns the process exit code). Runs after parsing.
  std::function<std::function<int()>(CLI::App* app, const GlobalFlags* flags)> setup;
};

std::vector<Command>& CommandRegistry();

struct CommandRegistrar {
  explicit CommandRegistrar(Command command) { CommandRegistry().push_back(std::move(command)); }
};

}  // namespace wheelsight::tools
