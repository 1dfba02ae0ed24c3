// wheelsight: one program, subcommands registered by tools/cmd_*.cc.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <map>
#include <memory>
#include <oneapi/tbb/global_control.h>
#include <string>

#include "core/check.h"
#include "core/text.h"
#include "tools/command.h"

namespace wheelsight::tools {
std::vector<Command>& CommandRegistry() {
  static std::vector<Command> registry;
  return registry;
}
}  // namespace wheelsight::tools

int main(int argc, char** argv) {
  using namespace wheelsight;
  CLI::App app{"wheelsight: simulate, detect and score indoor hazards for smart wheelchairs"};
  app.require_subcommand(1);
  app.set_version_flag("--version", WHEELSIGHT_VERSION);
  tools::GlobalFlags flags;
  app.add_flag("-q,--quiet", flags.quiet, "Print only errors and the final summary");
  int threads = 0;
  app.add_option("--threads", threads, "Worker threads (default: all cores); results do not depend on it")
      ->check(CLI::Range(0, 1024));
  auto& registry = tools::CommandRegistry();
  std::sort(registry.begin(), registry.end(),
            [](const tools::Command& a, const tools::Command& b) { return a.name < b.name; });
  std::map<CLI::App*, std::function<int()>> runners;
  for (const auto& command : registry) {
    // "bench render" registers "render" under a shared "bench" group.
    CLI::App* parent = &app;
    std::string name = command.name;
    const size_t space = name.find(' ');
    if (space != std::string::npos) {
      const std::string group = name.substr(0, space);
      name = name.substr(space + 1);
      CLI::App* existing = nullptr;
      for (CLI::App* candidate : app.get_subcommands({})) {
        if (candidate->get_name() == group) existing = candidate;
      }
      if (!existing) {
        existing = app.add_subcommand(group, group + " subcommands");
        existing->require_subcommand(1);
      }
      parent = existing;
    }
    CLI::App* sub = parent->add_subcommand(name, command.description);
    sub->add_flag("-q,--quiet", flags.quiet, "Print only errors and the final summary");
    runners[sub] = command.setup(sub, &flags);
  }
  // Errors quote the input (paths, keys, values, flags), so every message is
  // printed through core::EscapeForMessage: one line, no terminal control
  // sequences, valid UTF-8, whatever the exception and the bytes it holds.
  app.failure_message([](const CLI::App* failed, const CLI::Error& e) {
    const std::string what = e.what();
    const std::string message = CLI::FailureMessage::simple(failed, e);  // what() + "\n" + a --help hint
    return core::EscapeForMessage(what) + message.substr(std::min(what.size(), message.size()));
  });
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every usage error exits 1 (docs/cli.md).
    return app.exit(e) == 0 ? 0 : 1;
  }
  std::unique_ptr<tbb::global_control> thread_limit;
  if (threads > 0) {
    thread_limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
  }
  try {
    for (auto& [sub, run] : runners) {
      if (sub->parsed()) return run();
    }
  } catch (const core::InputError& e) {
    std::fprintf(stderr, "error: %s\n", core::EscapeForMessage(e.what()).c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", core::EscapeForMessage(e.what()).c_str());
    return 3;
  }
  return 1;
}
