#include "eval/cleanup_eval.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "core/check.h"
#include "core/sequence.h"
#include "detect/pipeline.h"
#include "detect/presets.h"
#include "eval/ground_truth_reader.h"

namespace wheelsight::eval {
using json = nlohmann::json;

namespace {

const char* kSteps[4] = {"raw", "remove_small_regions", "fill_holes", "median"};

// The two disparities a filled value was interpolated between: the row pair
// or the column pair, whichever linear interpolation reproduces it.
bool FillEndpoints(const cv::Mat& before, const detect::ValidNeighbours& n, int y, int x, float filled, float* e1, float* e2) {
  const int a = n.left.at<int>(y, x), b = n.right.at<int>(y, x);
  const int c = n.up.at<int>(y, x), d = n.down.at<int>(y, x);
  float best = INFINITY;
  bool found = false;
  if (a >= 0 && b >= 0) {
    const float da = before.at<float>(y, a), db = before.at<float>(y, b);
    const float v = da + static_cast<float>(x - a) / (b - a) * (db - da);
    best = std::abs(v - filled);
    *e1 = da, *e2 = db;
    found = true;
  }
  if (c >= 0 && d >= 0) {
    const float dc = before.at<float>(c, x), dd = before.at<float>(d, x);
    const float v = dc + static_cast<float>(y - c) / (d - c) * (dd - dc);
    if (std::abs(v - filled) < best) *e1 = dc, *e2 = dd, found = true;
  }
  return found;
}

void CountStep(const cv::Mat& before, const cv::Mat& after, const cv::Mat& truth_px, const cv::Mat& true_depth_m,
               double fb, const CleanupEvalOptions& options, bool bridges, CleanupStepCounts* c) {
  detect::ValidNeighbours n;
  if (bridges) n = detect::FindValidNeighbours(before);
  for (int y = 0; y < after.rows; ++y) {
    const float* b = before.ptr<float>(y);
    const float* a = after.ptr<float>(y);
    const float* t = truth_px.ptr<float>(y);
    const float* z = true_depth_m.ptr<float>(y);
    for (int x = 0; x < after.cols; ++x) {
      if (!(t[x] > 0.0f)) continue;
      ++c->pixels;
      const bool valid_before = b[x] > 0.0f, valid_after = a[x] > 0.0f;
      const bool bad_before = valid_before && std::abs(b[x] - t[x]) > options.bad_px;
      const bool bad_after = valid_after && std::abs(a[x] - t[x]) > options.bad_px;
      c->valid_after += valid_after;
      c->bad_after += bad_after;
      if (b[x] == a[x]) continue;
      ++c->changed;
      c->changed_bad_before += bad_before;
      c->changed_bad_after += bad_after;
      if (valid_before && !valid_after) {
        ++c->cleared;
        c->cleared_bad += bad_before;
      }
      if (!valid_before && valid_after) {
        ++c->filled;
        c->filled_bad += bad_after;
        float e1 = 0, e2 = 0;
        if (bridges && FillEndpoints(before, n, y, x, a[x], &e1, &e2) && e1 > 0.0f && e2 > 0.0f) {
          const double far_m = fb / std::min(e1, e2);  // the farther endpoint
          if (z[x] > options.bridge_min_depth_ratio * far_m && z[x] - far_m > options.bridge_min_depth_gap_m) {
            ++c->filled_bridge;
          }
        }
      }
    }
  }
}

}  // namespace

bool CleanupEvalOptions::Check(std::string* why) const {
  if (!(bad_px > 0.0 && std::isfinite(bad_px))) {
    if (why) *why = "bad_px must be > 0";
    return false;
  }
  if (!(bridge_min_depth_ratio >= 1.0) || !(bridge_min_depth_gap_m >= 0.0)) {
    if (why) *why = "bridge_min_depth_ratio must be >= 1 and bridge_min_depth_gap_m >= 0";
    return false;
  }
  if (max_frames < 0) {
    if (why) *why = "max_frames must be >= 0";
    return false;
  }
  return true;
}

void AddCleanupFrame(const cv::Mat& disparity_px, const cv::Mat& true_depth_m, double fb,
                     const detect::DisparityCleanupOptions& cleanup, const CleanupEvalOptions& options,
                     std::vector<CleanupStepCounts>* steps) {
  WS_CHECK(disparity_px.type() == CV_32F && true_depth_m.type() == CV_32F && disparity_px.size() == true_depth_m.size(),
           "AddCleanupFrame: CV_32F disparity and true depth of one size");
  WS_CHECK(fb > 0.0, "AddCleanupFrame: fx * baseline must be > 0");
  if (steps->empty()) {
    for (int k = 0; k < 4; ++k) {
      CleanupStepCounts c;
      c.step = kSteps[k];
      c.enabled = k == 0 || (k == 1 ? cleanup.remove_small_regions : k == 2 ? cleanup.fill_holes : cleanup.median);
      steps->push_back(c);
    }
  }
  WS_CHECK(steps->size() == 4, "AddCleanupFrame: steps must hold the 4 steps");
  cv::Mat truth_px(true_depth_m.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < truth_px.rows; ++y) {
    const float* z = true_depth_m.ptr<float>(y);
    float* t = truth_px.ptr<float>(y);
    for (int x = 0; x < truth_px.cols; ++x) t[x] = std::isfinite(z[x]) && z[x] > 0.0f ? static_cast<float>(fb / z[x]) : 0.0f;
  }
  // Every step applied in the pipeline's order, each on the previous one's output.
  const cv::Mat raw = disparity_px;
  CountStep(raw, raw, truth_px, true_depth_m, fb, options, false, &(*steps)[0]);
  cv::Mat removed = raw.clone();
  detect::RemoveSmallRegions(&removed, cleanup.region_max_step_px, cleanup.min_region_px);
  CountStep(raw, removed, truth_px, true_depth_m, fb, options, false, &(*steps)[1]);
  cv::Mat filled = removed.clone();
  detect::FillHolesLinear(&filled, cleanup.max_hole_px);
  CountStep(removed, filled, truth_px, true_depth_m, fb, options, true, &(*steps)[2]);
  const cv::Mat median = detect::MedianOfValid(filled, cleanup.median_size, cleanup.median_quantum_per_px);
  CountStep(filled, median, truth_px, true_depth_m, fb, options, false, &(*steps)[3]);
}

CleanupEvalResult RunCleanupEval(const std::string& sequence_dir, const CleanupEvalOptions& options) {
  std::string why;
  if (!options.Check(&why)) core::ThrowInputError("cleanup-eval options", why);
  const core::SequenceReader reader(sequence_dir);
  if (reader.size() == 0) core::ThrowInputError(sequence_dir, "has no frames");
  CleanupEvalResult result;
  result.sequence_dir = sequence_dir;
  result.sensor = reader.manifest().sensor;
  result.cleanup =
      options.cleanup.value_or(detect::OptionsForDepthModel(reader.manifest().depth_model).disparity_cleanup);
  if (!result.cleanup.Check(&why)) core::ThrowInputError("disparity cleanup options", why);
  const int n = options.max_frames > 0 ? std::min(options.max_frames, reader.size()) : reader.size();
  for (int i = 0; i < n; ++i) {
    const core::Frame frame = reader.ReadFrame(i);
    const std::string where = sequence_dir + " frame " + std::to_string(i);
    if (frame.disparity_px.empty() || frame.baseline_m <= 0.0) {
      core::ThrowInputError(where, "has no stereo disparity (cleanup-eval needs a stereo sequence)");
    }
    const std::string gt_dir = reader.GroundTruthDir(i);
    if (gt_dir.empty()) core::ThrowInputError(where, "has no gt/ (truth needed)");
    const GroundTruthFrame truth = ReadGroundTruthFrame(gt_dir, /*load_images=*/true);
    if (truth.depth_m.size() != frame.disparity_px.size()) {
      core::ThrowInputError(gt_dir, "true depth is not on the disparity's grid");
    }
    AddCleanupFrame(frame.disparity_px, truth.depth_m, frame.depth_camera.fx * frame.baseline_m, result.cleanup,
                    options, &result.steps);
    ++result.frames;
  }
  return result;
}

json CleanupEvalToJson(const CleanupEvalResult& result, const CleanupEvalOptions& options) {
  json steps = json::array();
  for (const CleanupStepCounts& c : result.steps) {
    steps.push_back({{"step", c.step},
                     {"enabled", c.enabled},
                     {"pixels", c.pixels},
                     {"changed_px", c.changed},
                     {"changed_share", c.Share(c.changed, c.pixels)},
                     {"changed_bad_before_share", c.Share(c.changed_bad_before, c.changed)},
                     {"changed_bad_after_share", c.Share(c.changed_bad_after, c.changed)},
                     {"cleared_px", c.cleared},
                     {"cleared_bad_share", c.Share(c.cleared_bad, c.cleared)},
                     {"filled_px", c.filled},
                     {"filled_bad_share", c.Share(c.filled_bad, c.filled)},
                     {"filled_bridge_px", c.filled_bridge},
                     {"filled_bridge_share", c.Share(c.filled_bridge, c.filled)},
                     {"density_after", c.Share(c.valid_after, c.pixels)},
                     {"bad_after_share_of_valid", c.Share(c.bad_after, c.valid_after)}});
  }
  const detect::DisparityCleanupOptions& o = result.cleanup;
  return {{"sequence", result.sequence_dir},
          {"sensor", result.sensor},
          {"frames", result.frames},
          {"bad_px", options.bad_px},
          {"bridge_min_depth_ratio", options.bridge_min_depth_ratio},
          {"bridge_min_depth_gap_m", options.bridge_min_depth_gap_m},
          {"cleanup",
           {{"remove_small_regions", o.remove_small_regions}, {"region_max_step_px", o.region_max_step_px},
            {"min_region_px", o.min_region_px}, {"fill_holes", o.fill_holes}, {"max_hole_px", o.max_hole_px},
            {"median", o.median}, {"median_size", o.median_size}}},
          {"steps", steps}};
}

std::string CleanupEvalMarkdown(const std::vector<CleanupEvalResult>& results) {
  auto pct = [](double x) {
    std::ostringstream o;
    o.setf(std::ios::fixed);
    o.precision(2);
    o << 100.0 * x;
    return o.str();
  };
  std::ostringstream o;
  o << "| sequence | step | on by default | changed % | of changed: bad before / after % | cleared % (of them bad %) | "
       "filled % (of them bad % / bridging %) | density after % | bad after % of valid |\n";
  o << "|---|---|---|---|---|---|---|---|---|\n";
  for (const CleanupEvalResult& r : results) {
    const std::string name = std::filesystem::path(r.sequence_dir).filename().string().empty()
                                 ? std::filesystem::path(r.sequence_dir).parent_path().filename().string()
                                 : std::filesystem::path(r.sequence_dir).filename().string();
    for (const CleanupStepCounts& c : r.steps) {
      o << "| " << name << " | " << c.step << " | " << (c.enabled ? "yes" : "no") << " | ";
      if (c.step == "raw") {
        o << "- | - | - | - | ";
      } else {
        o << pct(c.Share(c.changed, c.pixels)) << " | " << pct(c.Share(c.changed_bad_before, c.changed)) << " / "
          << pct(c.Share(c.changed_bad_after, c.changed)) << " | " << pct(c.Share(c.cleared, c.pixels)) << " ("
          << pct(c.Share(c.cleared_bad, c.cleared)) << ") | " << pct(c.Share(c.filled, c.pixels)) << " ("
          << pct(c.Share(c.filled_bad, c.filled)) << " / "
          << (c.step == "fill_holes" ? pct(c.Share(c.filled_bridge, c.filled)) : std::string("-")) << ") | ";
      }
      o << pct(c.Share(c.valid_after, c.pixels)) << " | " << pct(c.Share(c.bad_after, c.valid_after)) << " |\n";
    }
  }
  return o.str();
}

}  // namespace wheelsight::eval
