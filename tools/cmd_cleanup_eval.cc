// wheelsight cleanup-eval --sequence SEQ... [--frames N] [--json]
// The disparity cleanup's effect against the truth, step by step: changed
// pixels, wrong ones, and fills that bridge two foreground objects
// (eval/cleanup_eval.h).
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/check.h"
#include "eval/cleanup_eval.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct CleanupEvalFlags {
  std::vector<std::string> sequences;
  int frames = 0;
  double bad_px = 1.0;
  bool json = false;
};

int RunCleanupEvalCommand(const CleanupEvalFlags& flags) {
  if (flags.frames < 0) core::ThrowInputError("--frames", "must be >= 0");
  if (!(flags.bad_px > 0.0)) core::ThrowInputError("--bad-px", "must be > 0");
  eval::CleanupEvalOptions options;
  options.max_frames = flags.frames;
  options.bad_px = flags.bad_px;
  std::vector<eval::CleanupEvalResult> results;
  for (const std::string& seq : flags.sequences) results.push_back(eval::RunCleanupEval(seq, options));
  if (flags.json) {
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& r : results) rows.push_back(eval::CleanupEvalToJson(r, options));
    std::printf("%s\n", rows.dump(2).c_str());
  } else {
    std::printf("%s", eval::CleanupEvalMarkdown(results).c_str());
  }
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "cleanup-eval", "Measure each disparity cleanup step against the true disparity of stereo sequences",
    [](CLI::App* app, const GlobalFlags*) -> std::function<int()> {
      auto flags = std::make_shared<CleanupEvalFlags>();
      app->add_option("--sequence", flags->sequences, "Stereo sequence folder(s) with ground truth")->required();
      app->add_option("--frames", flags->frames, "Only the first N frames of each (default all)");
      app->add_option("--bad-px", flags->bad_px, "A disparity more than this off the truth is wrong (default 1)");
      app->add_flag("--json", flags->json, "JSON instead of a Markdown table");
      return [flags] { return RunCleanupEvalCommand(*flags); };
    }});

}  // namespace
}  // namespace wheelsight::tools
