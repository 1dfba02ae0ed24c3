#include "eval/ego_motion_diagnosis.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <map>
#include <sstream>

#include "core/check.h"
#include "core/sequence.h"
#include "core/statistics.h"
#include "detect/detections_io.h"
#include "detect/disparity_cleanup.h"
#include "detect/floor_frame.h"
#include "detect/pipeline.h"
#include "detect/presets.h"
#include "eval/ground_truth_reader.h"
#include "eval/metrics.h"

namespace wheelsight::eval {
namespace {

constexpr int kMethods = 3;

// Bilinear depth where all four neighbours are valid; false otherwise.
bool Bilinear(const cv::Mat& depth, const Eigen::Vector2d& px, double* out) {
  const double x = px.x(), y = px.y();
  if (!(x >= 0 && y >= 0)) return false;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  if (x0 + 1 >= depth.cols || y0 + 1 >= depth.rows) return false;
  const double a = depth.at<float>(y0, x0), b = depth.at<float>(y0, x0 + 1);
  const double c = depth.at<float>(y0 + 1, x0), d = depth.at<float>(y0 + 1, x0 + 1);
  if (!(a > 0 && b > 0 && c > 0 && d > 0)) return false;
  const double fx = x - x0, fy = y - y0;
  *out = (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * c + fx * d);
  return true;
}

std::string Fixed(const std::optional<double>& v, int digits) {
  if (!v) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << *v;
  return s.str();
}

}  // namespace

bool EgoMotionDiagnosisOptions::Check(std::string* why) const {
  if (!(rpe_delta_s > 0)) return core::Fail(why, "ego-motion diagnosis: rpe_delta_s must be > 0");
  if (!(ttc_max_distance_m > 0)) return core::Fail(why, "ego-motion diagnosis: ttc_max_distance_m must be > 0");
  if (!(ttc_min_speed_mps > 0)) return core::Fail(why, "ego-motion diagnosis: ttc_min_speed_mps must be > 0");
  if (ego_motion && !ego_motion->Check(why)) return false;
  return true;
}

EgoMotionDiagnosis DiagnoseEgoMotion(const std::string& sequence_dir, const std::string& detections_dir,
                                     const EgoMotionDiagnosisOptions& options) {
  std::string why;
  if (!options.Check(&why)) core::ThrowInputError("ego-motion diagnosis options", why);
  const core::SequenceReader reader(sequence_dir);
  if (!reader.manifest().has_ground_truth) {
    core::ThrowInputError(sequence_dir, "the ego-motion diagnosis needs a sequence with ground truth (gt/)");
  }
  EgoMotionDiagnosis out;
  out.sensor = reader.manifest().sensor;
  std::optional<detect::DetectionsReader> detections;
  std::map<int64_t, int> detection_of_timestamp_us;
  if (!detections_dir.empty()) detections.emplace(detections_dir);
  // The options the detections ran with where they are recorded, else the preset.
  const detect::PipelineOptions pipeline_options =
      detections && detections->summary().contains("options")
          ? detect::OptionsFromJson(detections->summary().at("options"), detections_dir + "/detections.json",
                                    detect::PipelineOptions())
          : detect::OptionsForDepthModel(reader.manifest().depth_model);
  detect::EgoMotionOptions ego = options.ego_motion ? *options.ego_motion : pipeline_options.ego_motion;
  ego.alternatives = true;
  if (detections) {
    for (int k = 0; k < detections->size(); ++k) {
      detection_of_timestamp_us[std::llround(detections->frame(k).timestamp_s * 1e6)] = k;
    }
  }
  out.plane_source = detections ? "detections" : "truth";

  const int count = options.max_frames >= 0 ? std::min(options.max_frames, reader.size()) : reader.size();
  // Variants decided on the first frame (stereo or not).
  std::vector<std::string> variants;
  std::vector<detect::EgoMotionEstimator> estimators;
  std::vector<std::array<std::vector<std::vector<StampedPose>>, kMethods>> chains;
  std::vector<std::array<int, kMethods>> with_motion;
  std::map<std::string, std::vector<double>> depth_errors, depth_relative;
  std::vector<StampedPose> truth_poses;
  std::vector<double> tracks, points;
  std::vector<double> ttc_errors;
  int ttc_frames = 0, ttc_reported = 0;

  for (int i = 0; i < count; ++i) {
    const core::Frame frame = reader.ReadFrame(i);
    const std::string gt_dir = reader.GroundTruthDir(i);
    if (gt_dir.empty()) core::ThrowInputError(sequence_dir, "frame " + std::to_string(i) + " has no gt/ folder");
    const GroundTruthFrame truth = ReadGroundTruthFrame(gt_dir, true);
    const std::optional<core::Rigid3d> world_from_cam = reader.GroundTruthPose(i);
    if (world_from_cam) truth_poses.push_back({frame.timestamp_s, *world_from_cam});
    const bool stereo = !frame.left.empty() && frame.baseline_m > 0.0;
    if (variants.empty()) {
      variants.push_back("sensor");
      if (stereo && options.cleaned_depth) variants.push_back("cleaned");
      if (options.truth_depth) variants.push_back("truth");
      for (size_t v = 0; v < variants.size(); ++v) estimators.emplace_back(ego);
      chains.resize(variants.size());
      with_motion.assign(variants.size(), {0, 0, 0});
    }
    // The plane the pipeline saw (or the truth's).
    std::optional<detect::GroundPlane> plane;
    const detect::Detections* det = nullptr;
    if (detections) {
      auto it = detection_of_timestamp_us.find(std::llround(frame.timestamp_s * 1e6));
      if (it != detection_of_timestamp_us.end()) {
        det = &detections->frame(it->second);
        plane = det->ground_plane;
      }
    } else {
      detect::GroundPlane g;
      g.normal_in_cam = truth.floor_normal_in_cam;
      g.offset_m = truth.floor_offset_m;
      g.camera_height_m = truth.camera_height_m;
      plane = g;
    }
    for (size_t v = 0; v < variants.size(); ++v) {
      cv::Mat depth_override;
      if (variants[v] == "truth") {
        depth_override = truth.depth_m;
      } else if (variants[v] == "cleaned") {
        const detect::DisparityCleanupResult cleaned =
            detect::CleanDisparity(frame.disparity_px, pipeline_options.disparity_cleanup);
        depth_override = detect::DepthFromDisparity(cleaned.disparity_px, frame.depth_camera.fx, frame.baseline_m);
      }
      const detect::EgoMotionInput input = detect::MakeEgoMotionInput(frame, plane, ego, depth_override);
      const detect::EgoMotionResult result = estimators[v].Process(input);
      for (int m = 0; m < kMethods; ++m) {
        auto& method_chains = chains[v][m];
        if (result.by_method[m] && !method_chains.empty()) {
          method_chains.back().push_back(
              {frame.timestamp_s, method_chains.back().back().pose * detect::FromEgoMotion(*result.by_method[m])});
          ++with_motion[v][m];
        } else {
          method_chains.push_back({StampedPose{frame.timestamp_s, core::Rigid3d::Identity()}});
        }
      }
      if (v == 0) {
        tracks.push_back(result.tracks);
        points.push_back(static_cast<double>(result.points.size()));
      }
      if (variants[v] != "truth" && !truth.depth_m.empty()) {
        for (const detect::TrackedPoint& p : result.points) {
          double z_true = 0;
          if (!Bilinear(truth.depth_m, p.depth_px, &z_true)) continue;
          depth_errors[variants[v]].push_back(p.depth_m - z_true);
          depth_relative[variants[v]].push_back(std::abs(p.depth_m - z_true) / z_true);
        }
      }
    }
    // Time to contact against the truth: r / closing speed from the true poses.
    if (det && truth.nearest_obstacle_m && *truth.nearest_obstacle_m <= options.ttc_max_distance_m && i > 0 &&
        i + 1 < reader.size()) {
      const std::optional<core::Rigid3d> a = reader.GroundTruthPose(i - 1), b = reader.GroundTruthPose(i + 1);
      if (a && b && world_from_cam) {
        const double dt = reader.Timestamp(i + 1) - reader.Timestamp(i - 1);
        const Eigen::Vector3d v_cam = world_from_cam->rotation().transpose() * (b->translation() - a->translation()) / dt;
        detect::GroundPlane g;
        g.normal_in_cam = truth.floor_normal_in_cam;
        g.offset_m = truth.floor_offset_m;
        const detect::FloorFrame floor(g);
        const Eigen::Vector3d v = floor.floor_from_cam_linear() * v_cam;
        Eigen::Vector2d dir(0, 1);
        if (truth.nearest_obstacle_in_floor) {
          const Eigen::Vector2d d(truth.nearest_obstacle_in_floor->x(), truth.nearest_obstacle_in_floor->z());
          if (d.norm() > 1e-6) dir = d.normalized();
        }
        const double closing = Eigen::Vector2d(v.x(), v.z()).dot(dir);
        if (closing >= options.ttc_min_speed_mps) {
          const double ttc_true = *truth.nearest_obstacle_m / closing;
          ++ttc_frames;
          if (det->ego_motion && det->ego_motion->time_to_contact_s) {
            ++ttc_reported;
            ttc_errors.push_back(std::abs(*det->ego_motion->time_to_contact_s - ttc_true) / ttc_true);
          }
        }
      }
    }
  }
  out.frames = count;
  for (size_t v = 0; v < variants.size(); ++v) {
    for (int m = 0; m < kMethods; ++m) {
      EgoMotionRpeRow row;
      row.method = detect::EgoMotionMethodName(static_cast<detect::EgoMotionMethod>(m));
      row.depth = variants[v];
      std::vector<double> trans, rot;
      for (const auto& chain : chains[v][m]) AppendRpeErrors(chain, truth_poses, options.rpe_delta_s, &trans, &rot);
      row.pairs = static_cast<int>(trans.size());
      row.frames_with_motion = with_motion[v][m];
      if (!trans.empty()) {
        double st = 0, sr = 0;
        for (size_t k = 0; k < trans.size(); ++k) st += trans[k] * trans[k], sr += rot[k] * rot[k];
        row.rpe_trans_m = std::sqrt(st / trans.size());
        row.rpe_rot_deg = std::sqrt(sr / rot.size()) * 180.0 / M_PI;
      }
      out.rows.push_back(row);
    }
  }
  for (const auto& [name, errors] : depth_errors) {
    DepthErrorStats s;
    s.depth = name;
    s.points = static_cast<int>(errors.size());
    if (!errors.empty()) {
      std::vector<double> abs_errors;
      double sum = 0;
      int over = 0;
      for (double e : errors) abs_errors.push_back(std::abs(e)), sum += e, over += std::abs(e) > 0.05;
      s.median_abs_m = core::Quantile(abs_errors, 0.5);
      s.p90_abs_m = core::Quantile(abs_errors, 0.9);
      s.mean_signed_m = sum / errors.size();
      s.fraction_over_5cm = static_cast<double>(over) / errors.size();
      s.median_relative = core::Quantile(depth_relative[name], 0.5);
    }
    out.depth_errors.push_back(s);
  }
  if (detections) {
    TtcStats t;
    t.frames = ttc_frames;
    t.reported = ttc_reported;
    if (!ttc_errors.empty()) {
      t.median_relative_error = core::Quantile(ttc_errors, 0.5);
      t.p90_relative_error = core::Quantile(ttc_errors, 0.9);
      t.max_relative_error = *std::max_element(ttc_errors.begin(), ttc_errors.end());
    }
    out.ttc = t;
  }
  if (!tracks.empty()) {
    out.median_tracks = core::Quantile(tracks, 0.5);
    out.median_points_with_depth = core::Quantile(points, 0.5);
  }
  return out;
}

std::string EgoMotionDiagnosisMarkdown(const EgoMotionDiagnosis& d) {
  std::ostringstream s;
  s << "### Ego-motion: estimators and depth sources (" << d.sensor << ", " << d.frames << " frames)\n\n";
  s << "RPE over 1 s windows (TUM definition, as `evaluate` scores it). Depth: `sensor` = the sensor's own "
       "depth (stereo: raw disparity), `cleaned` = the pipeline's hole-filled disparity (the seed's setup), "
       "`truth` = exact depth at the same tracked points. Ground plane from the "
    << d.plane_source << ".\n\n";
  s << "| method | depth | RPE trans (m) | RPE rot (deg) | pairs |\n|---|---|---|---|---|\n";
  for (const EgoMotionRpeRow& r : d.rows) {
    s << "| " << r.method << " | " << r.depth << " | " << Fixed(r.rpe_trans_m, 4) << " | " << Fixed(r.rpe_rot_deg, 3)
      << " | " << r.pairs << " |\n";
  }
  s << "\n";
  if (!d.depth_errors.empty()) {
    s << "Depth error at the tracked points (sensor - truth):\n\n";
    s << "| depth | points | median abs (m) | p90 abs (m) | mean signed (m) | > 5 cm | median relative |\n"
         "|---|---|---|---|---|---|---|\n";
    for (const DepthErrorStats& e : d.depth_errors) {
      s << "| " << e.depth << " | " << e.points << " | " << Fixed(e.median_abs_m, 4) << " | " << Fixed(e.p90_abs_m, 4)
        << " | " << Fixed(e.mean_signed_m, 4) << " | " << Fixed(100.0 * e.fraction_over_5cm, 1) << "% | "
        << Fixed(100.0 * e.median_relative, 2) << "% |\n";
    }
    s << "\n";
  }
  if (d.ttc) {
    s << "Time to contact (eq. 3.1) against the truth, closing on the nearest corridor obstacle: " << d.ttc->frames
      << " frames, " << d.ttc->reported << " reported; relative error median " << Fixed(d.ttc->median_relative_error, 3)
      << ", p90 " << Fixed(d.ttc->p90_relative_error, 3) << ", max " << Fixed(d.ttc->max_relative_error, 3) << ".\n\n";
  }
  return s.str();
}

nlohmann::json EgoMotionDiagnosisToJson(const EgoMotionDiagnosis& d) {
  using nlohmann::json;
  auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  json rows = json::array();
  for (const EgoMotionRpeRow& r : d.rows) {
    rows.push_back({{"method", r.method}, {"depth", r.depth}, {"rpe_trans_m", opt(r.rpe_trans_m)},
                    {"rpe_rot_deg", opt(r.rpe_rot_deg)}, {"pairs", r.pairs}, {"frames_with_motion", r.frames_with_motion}});
  }
  json depth = json::array();
  for (const DepthErrorStats& e : d.depth_errors) {
    depth.push_back({{"depth", e.depth}, {"points", e.points}, {"median_abs_m", e.median_abs_m}, {"p90_abs_m", e.p90_abs_m},
                     {"mean_signed_m", e.mean_signed_m}, {"fraction_over_5cm", e.fraction_over_5cm},
                     {"median_relative", e.median_relative}});
  }
  json out = {{"sensor", d.sensor}, {"frames", d.frames}, {"plane_source", d.plane_source}, {"rpe", rows},
              {"depth_error", depth}, {"median_tracks", d.median_tracks},
              {"median_points_with_depth", d.median_points_with_depth}};
  if (d.ttc) {
    out["time_to_contact"] = {{"frames", d.ttc->frames}, {"reported", d.ttc->reported},
                              {"median_relative_error", opt(d.ttc->median_relative_error)},
                              {"p90_relative_error", opt(d.ttc->p90_relative_error)},
                              {"max_relative_error", opt(d.ttc->max_relative_error)}};
  } else {
    out["time_to_contact"] = nullptr;
  }
  return out;
}

}  // namespace wheelsight::eval
