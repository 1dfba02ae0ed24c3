// The disparity cleanup's effect against the truth (docs/detect.md): each
// step of detect/disparity_cleanup (small-region removal, linear hole
// filling, the median) applied in the pipeline's order to the sensor's
// disparity, and every pixel compared with the true disparity f B / z_true
// before and after the step. Besides the share of pixels a step changes and
// how many of them are wrong (> bad_px off), it counts the fills that invent
// depth: a filled pixel whose true depth is much greater than both pixels
// the fill interpolated between (background seen between two foreground
// objects, bridged by the fill), as the seed warns in section 4.2.1.
#pragma once

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "detect/disparity_cleanup.h"

namespace wheelsight::eval {

struct CleanupEvalOptions {
  // A disparity is wrong when it is more than this off the true one (the
  // usual stereo benchmark's bad-pixel threshold, e.g. Middlebury's 1 px).
  double bad_px = 1.0;
  // A fill bridges two foreground objects when the filled pixel's true depth
  // exceeds the farther fill endpoint's depth by both this ratio and this
  // gap (20 % and 0.3 m: beyond the Bumblebee2's depth noise at 5 m,
  // ~0.25 m for 0.25 px of disparity noise).
  double bridge_min_depth_ratio = 1.2;
  double bridge_min_depth_gap_m = 0.3;
  // Frames used (from the first); 0 = all.
  int max_frames = 0;
  // The step parameters; by default the preset's (detect::OptionsForDepthModel
  // of the sequence's depth model).
  // Every step is measured whether switched on there or not (`enabled` says).
  std::optional<detect::DisparityCleanupOptions> cleanup;
  bool Check(std::string* why) const;
};

// Counts of one step over the frames (pixels with a finite true depth only).
struct CleanupStepCounts {
  std::string step;          // "raw", "remove_small_regions", "fill_holes", "median"
  bool enabled = true;       // switched on in the sensor's pipeline defaults
  int64_t pixels = 0;        // evaluated pixels (true depth known)
  int64_t changed = 0;       // disparity differs from before the step (set, cleared or moved)
  int64_t changed_bad_before = 0, changed_bad_after = 0;  // of the changed: wrong before / after (none = not counted)
  int64_t cleared = 0;       // valid before, none after
  int64_t cleared_bad = 0;   // of those, wrong before (removing them was right)
  int64_t filled = 0;        // none before, valid after
  int64_t filled_bad = 0;    // of those, wrong after
  int64_t filled_bridge = 0; // of those, bridging two foreground objects (fill_holes only)
  int64_t valid_after = 0, bad_after = 0;  // density and wrong pixels after the step

  double Share(int64_t part, int64_t whole) const { return whole > 0 ? static_cast<double>(part) / whole : 0.0; }
};

struct CleanupEvalResult {
  std::string sequence_dir, sensor;
  int frames = 0;
  detect::DisparityCleanupOptions cleanup;
  std::vector<CleanupStepCounts> steps;   // raw, remove_small_regions, fill_holes, median
};

// One frame's steps added to `steps` (4 entries, created when empty).
// disparity_px: the sensor's (CV_32F, 0 = none); true_depth_m: CV_32F
// (0 / non-finite = unknown, not evaluated); fb = fx * baseline (px m).
void AddCleanupFrame(const cv::Mat& disparity_px, const cv::Mat& true_depth_m, double fb,
                     const detect::DisparityCleanupOptions& cleanup, const CleanupEvalOptions& options,
                     std::vector<CleanupStepCounts>* steps);

// Throws core::InputError naming the folder when it has no stereo frames or no truth.
CleanupEvalResult RunCleanupEval(const std::string& sequence_dir, const CleanupEvalOptions& options);

nlohmann::json CleanupEvalToJson(const CleanupEvalResult& result, const CleanupEvalOptions& options);
// One Markdown row per step (with the sequence's name in the first column).
std::string CleanupEvalMarkdown(const std::vector<CleanupEvalResult>& results);

}  // namespace wheelsight::eval
