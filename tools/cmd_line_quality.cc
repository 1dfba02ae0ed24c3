// wheelsight line-quality --sequence SEQ... [--stride N] [--json]
// The line-quality table of docs/hazards.md: the standard-deviation ridge
// line detector and Canny + Hough scored against the exact boundary image.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/check.h"
#include "eval/line_quality.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct LineQualityFlags {
  std::vector<std::string> sequences;
  int stride = 10;
  bool json = false;
};

int RunLineQuality(const LineQualityFlags& flags) {
  if (flags.stride < 1) core::ThrowInputError("--stride", "must be >= 1");
  eval::LineQualityRunOptions options;
  options.stride = flags.stride;
  nlohmann::json rows = nlohmann::json::array();
  if (!flags.json) {
    std::printf("| sequence | sensor | frames | ridge precision | ridge recall | ridge segments | canny precision | canny recall | canny segments |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
  }
  for (const std::string& seq : flags.sequences) {
    const eval::LineQualityRun r = eval::MeasureLineQuality(seq, options);
    if (flags.json) {
      rows.push_back({{"sequence", seq}, {"sensor", r.sensor}, {"frames", r.frames},
                      {"ridge", {{"precision", r.ridge.Precision()}, {"recall", r.ridge.Recall()}, {"segments", r.ridge.segments}}},
                      {"canny", {{"precision", r.canny.Precision()}, {"recall", r.canny.Recall()}, {"segments", r.canny.segments}}}});
    } else {
      std::printf("| %s | %s | %d | %.3f | %.3f | %d | %.3f | %.3f | %d |\n", seq.c_str(), r.sensor.c_str(), r.frames,
                  r.ridge.Precision(), r.ridge.Recall(), r.ridge.segments, r.canny.Precision(), r.canny.Recall(),
                  r.canny.segments);
    }
  }
  if (flags.json) std::printf("%s\n", rows.dump(2).c_str());
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "line-quality", "Score the ridge line detector and Canny + Hough against the exact boundaries of sequences",
    [](CLI::App* app, const GlobalFlags*) -> std::function<int()> {
      auto flags = std::make_shared<LineQualityFlags>();
      app->add_option("--sequence", flags->sequences, "Sequence folder(s) with ground truth")->required();
      app->add_option("--stride", flags->stride, "Every n-th frame (default 10)");
      app->add_flag("--json", flags->json, "JSON instead of a Markdown table");
      return [flags] { return RunLineQuality(*flags); };
    }});

}  // namespace
}  // namespace wheelsight::tools
