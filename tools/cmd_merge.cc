// wheelsight merge DIR... --out DIR: combine the shard folders of a suite or study.
#include <cstdio>

#include "jobs/merge.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct MergeFlags {
  std::vector<std::string> inputs;
  std::string out;
};

const CommandRegistrar kRegistrar(Command{
    "merge", "Combine the shard folders of a suite or study into the unsharded result",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<MergeFlags>();
      app->add_option("dirs", flags->inputs, "Shard output folders")->required();
      app->add_option("--out", flags->out, "Output folder")->required();
      return [flags, global] {
        const jobs::MergeResult result = jobs::MergeShards(flags->inputs, flags->out);
        std::printf("merge: %d %s shards, %d jobs -> %s\n", result.shards, result.kind.c_str(), result.jobs,
                    flags->out.c_str());
        return 0;
      };
    }});

}  // namespace
}  // namespace wheelsight::tools
