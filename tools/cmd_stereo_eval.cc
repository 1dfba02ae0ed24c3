// wheelsight stereo-eval: score our Triclops-style matcher, OpenCV StereoBM
// (defaults, same window) and StereoSGBM on a rectified pair with ground
// truth; or score a given disparity image (--disparity).
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/check.h"
#include "core/image_io.h"
#include "eval/stereo_eval.h"
#include "sensors/stereo_matcher.h"
#include "tools/command.h"

namespace wheelsight::tools {
namespace {

struct StereoEvalFlags {
  std::string left, right, gt, mask, disparity;
  double gt_scale = 1.0;
  double disp_scale = 0.0;  // 0 = same as --gt-scale
  int window = 11;
  int num_disparities = 0;  // 0 = from the truth's maximum
  std::string matcher_options;  // JSON object for our matcher
  bool json = false;
};

void PrintRow(const char* name, const eval::StereoScore& s) {
  std::printf("%-12s %7.2f %7.2f %7.2f %13.2f %8.2f\n", name, 100 * s.bad05, 100 * s.bad1, 100 * s.bad2,
              100 * s.bad2_matched, 100 * s.density);
}

int Run(const StereoEvalFlags& f) {
  const cv::Mat truth = eval::ReadDisparityImage(f.gt, f.gt_scale);
  cv::Mat mask;
  if (!f.mask.empty()) {
    mask = eval::ReadEvalMask(f.mask);
    eval::RequireSameSize(mask, f.mask, truth.size(), f.gt);
  }
  nlohmann::json out;
  std::vector<std::pair<std::string, eval::StereoScore>> rows;
  auto add = [&](const std::string& key, const eval::StereoScore& score) {
    rows.emplace_back(key, score);
    out[key] = score;
  };
  if (!f.disparity.empty()) {
    const cv::Mat d = eval::ReadDisparityImage(f.disparity, f.disp_scale > 0 ? f.disp_scale : f.gt_scale);
    eval::RequireSameSize(d, f.disparity, truth.size(), f.gt);
    add("disparity", eval::ScoreDisparity(d, truth, mask));
  } else {
    if (f.left.empty() || f.right.empty()) core::ThrowInputError("stereo-eval", "--left and --right are required without --disparity");
    const cv::Mat left = core::ReadImage(f.left), right = core::ReadImage(f.right);
    for (const auto* p : {&left, &right}) {
      const std::string& path = p == &left ? f.left : f.right;
      if (p->depth() != CV_8U) core::ThrowInputError(path, "stereo images must be 8-bit");
      eval::RequireSameSize(*p, path, truth.size(), f.gt);
    }
    sensors::StereoMatcherOptions ours;
    ours.mask_size = f.window;
    if (f.num_disparities > 0) {
      ours.num_disparities = f.num_disparities;
    } else {
      double max_px = 0;
      cv::minMaxLoc(truth, nullptr, &max_px);
      ours.num_disparities = 16 * static_cast<int>(std::ceil((max_px + 1.0) / 16.0));
    }
    if (!f.matcher_options.empty()) {
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(f.matcher_options);
      } catch (const nlohmann::json::exception&) {
        core::ThrowInputError("--matcher-options", "not valid JSON");
      }
      sensors::UpdateFromJson(j, "--matcher-options", &ours);
    }
    ours.Validate("--matcher-options");
    add("ours", eval::ScoreDisparity(sensors::MatchStereo(left, right, ours), truth, mask));
    add("opencv_bm", eval::ScoreDisparity(
        sensors::MatchStereoOpenCvBmDefaults(left, right, ours.mask_size, 0, ours.num_disparities), truth, mask));
    const int sgbm_window = 5;  // OpenCV's SGBM sample window
    add("opencv_sgbm", eval::ScoreDisparity(
        sensors::MatchStereoOpenCvSgbm(left, right, sgbm_window, 0, ours.num_disparities), truth, mask));
    out["window"] = ours.mask_size;
    out["num_disparities"] = ours.num_disparities;
  }
  if (f.json) {
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  std::printf("%-12s %7s %7s %7s %13s %8s   (percent)\n", "matcher", "bad05", "bad1", "bad2", "bad2_matched", "density");
  for (const auto& [key, score] : rows) PrintRow(key.c_str(), score);
  return 0;
}

}  // namespace
}  // namespace wheelsight::tools

namespace wheelsight::tools {
namespace {
CommandRegistrar stereo_eval_registrar(Command{
    "stereo-eval", "Score stereo matchers (ours, OpenCV BM, SGBM) or a disparity image against ground truth",
    [](CLI::App* app, const GlobalFlags*) -> std::function<int()> {
      auto flags = std::make_shared<StereoEvalFlags>();
      app->add_option("--left", flags->left, "Rectified left image");
      app->add_option("--right", flags->right, "Rectified right image");
      app->add_option("--gt", flags->gt, "Ground-truth disparity (PNG/PGM/PFM; 0 or inf = unknown)")->required();
      app->add_option("--gt-scale", flags->gt_scale, "Ground-truth units per pixel (Tsukuba 16, Venus 8, Teddy/Cones 4; PFM 1)");
      app->add_option("--mask", flags->mask, "Evaluation mask (255 = evaluate)");
      app->add_option("--disparity", flags->disparity, "Score this disparity image instead of running matchers");
      app->add_option("--disp-scale", flags->disp_scale, "Units per pixel of --disparity (default: --gt-scale)");
      app->add_option("--window", flags->window, "Correlation window (our stereo mask; StereoBM's blockSize)");
      app->add_option("--num-disparities", flags->num_disparities, "Disparity range, multiple of 16 (default: from the truth)");
      app->add_option("--matcher-options", flags->matcher_options, "JSON object of our matcher's options");
      app->add_flag("--json", flags->json, "Print JSON");
      return [flags] { return Run(*flags); };
    }});
}  // namespace
}  // namespace wheelsight::tools
