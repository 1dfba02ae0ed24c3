// wheelsight evaluate --sequence SEQ --detections DET --out METRICS.json [--oracle]
#include <cstdio>
#include <optional>
#include <string>

#include "core/check.h"
#include "eval/metrics.h"
#include "eval/thesis_tables.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct EvaluateFlags {
  std::string sequence, detections, out;
  bool oracle = false;
  std::optional<double> range_min_m, range_max_m;
};

int RunEvaluate(const EvaluateFlags& flags, const GlobalFlags& global) {
  if (flags.oracle && !flags.detections.empty()) {
    core::ThrowInputError("--detections", "--oracle scores the truth against itself; give one or the other");
  }
  if (!flags.oracle && flags.detections.empty()) {
    core::ThrowInputError("--detections", "required (or --oracle)");
  }
  eval::EvaluateOptions options;
  options.range_min_m = flags.range_min_m;
  options.range_max_m = flags.range_max_m;
  eval::EvaluateInput input;
  input.sequence_dir = flags.sequence;
  input.detections_dir = flags.detections;
  input.oracle = flags.oracle;
  const eval::Metrics metrics = eval::Evaluate(input, options);
  eval::WriteMetricsJson(flags.out, metrics, options);
  if (!global.quiet) std::fputs(eval::ThesisTablesMarkdown(metrics, options).c_str(), stdout);
  std::printf("evaluate: %d frames (%d with truth, %d detected)%s -> %s\n", metrics.frames, metrics.frames_with_gt,
              metrics.frames_detected, metrics.oracle ? ", oracle" : "", flags.out.c_str());
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "evaluate", "Score a detections folder against a sequence's exact truth (metrics.json)",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<EvaluateFlags>();
      app->add_option("--sequence", flags->sequence, "Sequence folder (simulate's output)")->required();
      app->add_option("--detections", flags->detections, "Detections folder (detect's output)");
      app->add_option("--out", flags->out, "metrics.json to write")->required();
      app->add_flag("--oracle", flags->oracle, "Score detections built from the truth itself (must be exact)");
      app->add_option("--range-min-m", flags->range_min_m, "Working range override (default: sequence.json)");
      app->add_option("--range-max-m", flags->range_max_m, "Working range override (default: sequence.json)");
      return [flags, global] { return RunEvaluate(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
