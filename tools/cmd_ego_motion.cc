// wheelsight ego-motion --sequence SEQ [--detections DET] [--every N] [--frames N] [--json OUT]:
// the ego-motion diagnosis (eval/ego_motion_diagnosis.h): the three
// estimators with sensor, hole-filled (stereo) and exact depth, RPE over 1 s
// windows, depth error at the tracked points, and, with a detections folder,
// the time to contact against the truth.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "core/check.h"
#include "core/sequence.h"
#include "detect/pipeline.h"
#include "detect/presets.h"
#include "eval/ego_motion_diagnosis.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct EgoMotionFlags {
  std::string sequence, detections, json;
  int every = 0;       // 0 = the sensor's default
  int frames = -1;
  bool no_keyframes = false;
};

int RunEgoMotion(const EgoMotionFlags& flags, const GlobalFlags& global) {
  eval::EgoMotionDiagnosisOptions options;
  options.max_frames = flags.frames;
  if (flags.every != 0 || flags.no_keyframes) {
    if (flags.every < 0) core::ThrowInputError("--every", "must be >= 1");
    const core::SequenceReader reader(flags.sequence);
    detect::EgoMotionOptions ego = detect::OptionsForDepthModel(reader.manifest().depth_model).ego_motion;
    if (flags.every > 0) ego.track_every_n_frames = flags.every;
    if (flags.no_keyframes) ego.keyframes = false;
    options.ego_motion = ego;
  }
  const eval::EgoMotionDiagnosis d = eval::DiagnoseEgoMotion(flags.sequence, flags.detections, options);
  if (!global.quiet) std::fputs(eval::EgoMotionDiagnosisMarkdown(d).c_str(), stdout);
  if (!flags.json.empty()) {
    const std::string tmp = flags.json + ".tmp";
    {
      std::ofstream out(tmp);
      if (!out) core::ThrowInputError(flags.json, "cannot write");
      out << eval::EgoMotionDiagnosisToJson(d).dump(2) << "\n";
      if (!out) core::ThrowInputError(flags.json, "write failed");
    }
    if (std::rename(tmp.c_str(), flags.json.c_str()) != 0) core::ThrowInputError(flags.json, "cannot rename into place");
  }
  std::printf("ego-motion: %d frames of %s%s\n", d.frames, d.sensor.c_str(),
              flags.json.empty() ? "" : (" -> " + flags.json).c_str());
  return 0;
}

const CommandRegistrar kRegistrar(Command{
    "ego-motion", "Ego-motion diagnosis: estimators x depth sources (sensor, hole-filled, exact) against the truth",
    [](CLI::App* app, const GlobalFlags* global) -> std::function<int()> {
      auto flags = std::make_shared<EgoMotionFlags>();
      app->add_option("--sequence", flags->sequence, "Simulated sequence folder with ground truth")->required();
      app->add_option("--detections", flags->detections,
                      "Detections folder: its ground planes and time to contact (default: the truth's plane)");
      app->add_option("--every", flags->every, "Track every Nth frame (the seed: 5; default: the sensor's)");
      app->add_flag("--no-keyframes", flags->no_keyframes, "Estimate against the previous tracked frame");
      app->add_option("--frames", flags->frames, "At most N frames (default: all)");
      app->add_option("--json", flags->json, "Write the figures as JSON");
      return [flags, global] { return RunEgoMotion(*flags, *global); };
    }});

}  // namespace
}  // namespace wheelsight::tools
