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

// The truth's floor plane as a detected one (unit normal towards the camera).
detect::GroundPlane TruthGroundPlane(const GroundTruthFrame& truth) {
  detect::GroundPlane g;
  g.normal_in_cam = truth.floor_normal_in_cam;
  g.offset_m = truth.floor_offset_m;
  g.camera_height_m = truth.camera_height_m;
  return g;
}

// The detections folder, when one is given, with its frames by timestamp.
struct DiagnosisDetections {
  std::optional<detect::DetectionsReader> reader;
  std::map<int64_t, int> frame_of_timestamp_us;  // llround(timestamp_s * 1e6) -> frame
  // The frame's detections at `timestamp_s`; null without a folder or without that frame.
  const detect::Detections* At(double timestamp_s) const {
    if (!reader) return nullptr;
    const auto it = frame_of_timestamp_us.find(std::llround(timestamp_s * 1e6));
    return it == frame_of_timestamp_us.end() ? nullptr : &reader->frame(it->second);
  }
};

// Opens `detections_dir` ("" = none) and indexes its frames by timestamp.
DiagnosisDetections OpenDiagnosisDetections(const std::string& detections_dir) {
  DiagnosisDetections d;
  if (detections_dir.empty()) return d;
  d.reader.emplace(detections_dir);
  for (int k = 0; k < d.reader->size(); ++k) {
    d.frame_of_timestamp_us[std::llround(d.reader->frame(k).timestamp_s * 1e6)] = k;
  }
  return d;
}

// The pipeline options the detections recorded in detections.json, else the
// preset of the sequence's depth model.
detect::PipelineOptions DiagnosisPipelineOptions(const core::SequenceReader& reader,
                                                 const DiagnosisDetections& detections,
                                                 const std::string& detections_dir) {
  if (detections.reader && detections.reader->summary().contains("options")) {
    return detect::OptionsFromJson(detections.reader->summary().at("options"), detections_dir + "/detections.json",
                                   detect::PipelineOptions());
  }
  return detect::OptionsForDepthModel(reader.manifest().depth_model);
}

// One depth source's estimator and the trajectories it produced.
struct VariantRun {
  std::string depth;  // "sensor", "cleaned", "truth"
  detect::EgoMotionEstimator estimator;
  // Per method, chains of world_from_cam poses; a chain ends where the method
  // gives no motion and the next starts at identity.
  std::array<std::vector<std::vector<StampedPose>>, kMethods> chains;
  std::array<int, kMethods> with_motion{0, 0, 0};
};

// The depth sources to run: "sensor", then "cleaned" (stereo frames only,
// when enabled), then "truth" (when enabled); each with a fresh estimator.
std::vector<VariantRun> MakeVariantRuns(bool stereo, const detect::EgoMotionOptions& ego,
                                        const EgoMotionDiagnosisOptions& options) {
  std::vector<std::string> depths = {"sensor"};
  if (stereo && options.cleaned_depth) depths.push_back("cleaned");
  if (options.truth_depth) depths.push_back("truth");
  std::vector<VariantRun> runs;
  for (const std::string& depth : depths) runs.push_back(VariantRun{depth, detect::EgoMotionEstimator(ego), {}, {0, 0, 0}});
  return runs;
}

// The depth the variant's tracked points read: empty for "sensor" (the
// frame's own), the hole-filled disparity's depth for "cleaned", the exact
// depth for "truth".
cv::Mat VariantDepth(const std::string& depth, const core::Frame& frame, const GroundTruthFrame& truth,
                     const detect::DisparityCleanupOptions& cleanup) {
  if (depth == "truth") return truth.depth_m;
  if (depth == "cleaned") {
    const detect::DisparityCleanupResult cleaned = detect::CleanDisparity(frame.disparity_px, cleanup);
    return detect::DepthFromDisparity(cleaned.disparity_px, frame.depth_camera.fx, frame.baseline_m);
  }
  return cv::Mat();
}

// Extends each method's last chain by the motion it found in `result`, or
// starts a new chain at identity where it found none.
void ExtendChains(const detect::EgoMotionResult& result, double timestamp_s, VariantRun* run) {
  for (int m = 0; m < kMethods; ++m) {
    auto& method_chains = run->chains[m];
    if (result.by_method[m] && !method_chains.empty()) {
      method_chains.back().push_back(
          {timestamp_s, method_chains.back().back().pose * detect::FromEgoMotion(*result.by_method[m])});
      ++run->with_motion[m];
    } else {
      method_chains.push_back({StampedPose{timestamp_s, core::Rigid3d::Identity()}});
    }
  }
}

// Appends, for each tracked point where the true depth is valid (bilinear,
// four valid neighbours), its signed error (tracked - true, m) and relative
// error (|tracked - true| / true).
void AppendDepthErrors(const std::vector<detect::TrackedPoint>& points, const cv::Mat& true_depth_m,
                       std::vector<double>* signed_m, std::vector<double>* relative) {
  for (const detect::TrackedPoint& p : points) {
    double z_true = 0;
    if (!Bilinear(true_depth_m, p.depth_px, &z_true)) continue;
    signed_m->push_back(p.depth_m - z_true);
    relative->push_back(std::abs(p.depth_m - z_true) / z_true);
  }
}

// Everything gathered over the frames, summarised at the end.
struct DiagnosisSamples {
  std::vector<VariantRun> runs;                                  // decided on the first frame
  std::map<std::string, std::vector<double>> depth_errors_m;     // by depth source: signed errors
  std::map<std::string, std::vector<double>> depth_relative;     // by depth source: relative errors
  std::vector<StampedPose> truth_poses;
  std::vector<double> tracks, points_with_depth;                 // per frame, of the "sensor" run
  int ttc_frames = 0, ttc_reported = 0;
  std::vector<double> ttc_relative_errors;
};

// Runs every depth source's estimator on one frame (the same image and
// tracks, a different depth) and collects the depth errors at the tracked points.
void RunVariantsOnFrame(const core::Frame& frame, const GroundTruthFrame& truth,
                        const std::optional<detect::GroundPlane>& plane, const detect::EgoMotionOptions& ego,
                        const detect::DisparityCleanupOptions& cleanup, DiagnosisSamples* samples) {
  for (size_t v = 0; v < samples->runs.size(); ++v) {
    VariantRun& run = samples->runs[v];
    const cv::Mat depth_override = VariantDepth(run.depth, frame, truth, cleanup);
    const detect::EgoMotionInput input = detect::MakeEgoMotionInput(frame, plane, ego, depth_override);
    const detect::EgoMotionResult result = run.estimator.Process(input);
    ExtendChains(result, frame.timestamp_s, &run);
    if (v == 0) {
      samples->tracks.push_back(result.tracks);
      samples->points_with_depth.push_back(static_cast<double>(result.points.size()));
    }
    if (run.depth != "truth" && !truth.depth_m.empty()) {
      AppendDepthErrors(result.points, truth.depth_m, &samples->depth_errors_m[run.depth],
                        &samples->depth_relative[run.depth]);
    }
  }
}

// A frame whose time to contact waits for the next frame's true pose.
struct PendingTimeToContact {
  GroundTruthFrame truth;
  std::optional<core::Rigid3d> world_from_cam;
  std::optional<PoseAt> before;             // unset for the first frame
  std::optional<double> reported_ttc_s;     // what the detections reported
};

// Scores a frame's reported time to contact against the truth's, over
// frames with a true obstacle within range, both neighbouring true poses and
// a closing speed above the minimum.
void ScoreTimeToContact(const PendingTimeToContact& p, const PoseAt& after, const EgoMotionDiagnosisOptions& options,
                        DiagnosisSamples* samples) {
  const bool in_range = p.truth.nearest_obstacle_m && *p.truth.nearest_obstacle_m <= options.ttc_max_distance_m;
  if (!in_range || !p.before) return;
  if (!p.before->world_from_cam || !after.world_from_cam || !p.world_from_cam) return;
  const std::optional<double> ttc_true =
      TrueTimeToContactS(p.truth, *p.world_from_cam, *p.before->world_from_cam, *after.world_from_cam,
                         after.timestamp_s - p.before->timestamp_s, options.ttc_min_speed_mps);
  if (!ttc_true) return;
  ++samples->ttc_frames;
  if (p.reported_ttc_s) {
    ++samples->ttc_reported;
    samples->ttc_relative_errors.push_back(std::abs(*p.reported_ttc_s - *ttc_true) / *ttc_true);
  }
}

// sqrt(mean(x^2)); nullopt for no values.
std::optional<double> RootMeanSquare(const std::vector<double>& values) {
  if (values.empty()) return std::nullopt;
  double sum = 0;
  for (const double x : values) sum += x * x;
  return std::sqrt(sum / values.size());
}

// One RPE row per (depth source, method): the RMS of the RPE over every chain.
std::vector<EgoMotionRpeRow> RpeRows(const std::vector<VariantRun>& runs, const std::vector<StampedPose>& truth_poses,
                                     double rpe_delta_s) {
  std::vector<EgoMotionRpeRow> rows;
  for (const VariantRun& run : runs) {
    for (int m = 0; m < kMethods; ++m) {
      EgoMotionRpeRow row;
      row.method = detect::EgoMotionMethodName(static_cast<detect::EgoMotionMethod>(m));
      row.depth = run.depth;
      std::vector<double> trans, rot;
      for (const auto& chain : run.chains[m]) AppendRpeErrors(chain, truth_poses, rpe_delta_s, &trans, &rot);
      row.pairs = static_cast<int>(trans.size());
      row.frames_with_motion = run.with_motion[m];
      row.rpe_trans_m = RootMeanSquare(trans);
      if (const std::optional<double> rot_rad = RootMeanSquare(rot)) row.rpe_rot_deg = *rot_rad * 180.0 / M_PI;
      rows.push_back(row);
    }
  }
  return rows;
}

}  // namespace

bool EgoMotionDiagnosisOptions::Check(std::string* why) const {
  if (!(rpe_delta_s > 0)) return core::Fail(why, "ego-motion diagnosis: rpe_delta_s must be > 0");
  if (!(ttc_max_distance_m > 0)) return core::Fail(why, "ego-motion diagnosis: ttc_max_distance_m must be > 0");
  if (!(ttc_min_speed_mps > 0)) return core::Fail(why, "ego-motion diagnosis: ttc_min_speed_mps must be > 0");
  if (ego_motion && !ego_motion->Check(why)) return false;
  return true;
}

DepthErrorStats SummarizeDepthErrors(const std::string& depth, const std::vector<double>& signed_m,
                                     const std::vector<double>& relative) {
  DepthErrorStats s;
  s.depth = depth;
  s.points = static_cast<int>(signed_m.size());
  if (signed_m.empty()) return s;
  std::vector<double> abs_errors;
  double sum = 0;
  int over = 0;
  for (double e : signed_m) abs_errors.push_back(std::abs(e)), sum += e, over += std::abs(e) > 0.05;
  s.median_abs_m = core::Quantile(abs_errors, 0.5);
  s.p90_abs_m = core::Quantile(abs_errors, 0.9);
  s.mean_signed_m = sum / signed_m.size();
  s.fraction_over_5cm = static_cast<double>(over) / signed_m.size();
  s.median_relative = core::Quantile(relative, 0.5);
  return s;
}

TtcStats SummarizeTimeToContact(int frames, int reported, const std::vector<double>& relative_errors) {
  TtcStats t;
  t.frames = frames;
  t.reported = reported;
  if (!relative_errors.empty()) {
    t.median_relative_error = core::Quantile(relative_errors, 0.5);
    t.p90_relative_error = core::Quantile(relative_errors, 0.9);
    t.max_relative_error = *std::max_element(relative_errors.begin(), relative_errors.end());
  }
  return t;
}

std::optional<double> TrueTimeToContactS(const GroundTruthFrame& truth, const core::Rigid3d& world_from_cam,
                                         const core::Rigid3d& world_from_cam_before,
                                         const core::Rigid3d& world_from_cam_after, double dt_s,
                                         double min_closing_speed_mps) {
  if (!truth.nearest_obstacle_m) return std::nullopt;
  const Eigen::Vector3d v_cam =
      world_from_cam.rotation().transpose() * (world_from_cam_after.translation() - world_from_cam_before.translation()) /
      dt_s;
  const detect::FloorFrame floor(TruthGroundPlane(truth));
  const Eigen::Vector3d v = floor.floor_from_cam_linear() * v_cam;
  Eigen::Vector2d dir(0, 1);
  if (truth.nearest_obstacle_in_floor) {
    const Eigen::Vector2d d(truth.nearest_obstacle_in_floor->x(), truth.nearest_obstacle_in_floor->z());
    if (d.norm() > 1e-6) dir = d.normalized();
  }
  const double closing = Eigen::Vector2d(v.x(), v.z()).dot(dir);
  if (!(closing >= min_closing_speed_mps)) return std::nullopt;
  return *truth.nearest_obstacle_m / closing;
}

struct EgoMotionDiagnoser::State {
  std::string sensor;
  EgoMotionDiagnosisOptions options;
  detect::EgoMotionOptions ego;
  detect::DisparityCleanupOptions cleanup;
  bool with_detections = false;
  int frames = 0;
  DiagnosisSamples samples;
  std::optional<PoseAt> last_pose;               // the previous frame's
  std::optional<PendingTimeToContact> pending;   // the previous frame's, when it had detections
};

EgoMotionDiagnoser::EgoMotionDiagnoser(std::string sensor, const detect::PipelineOptions& pipeline_options,
                                       const EgoMotionDiagnosisOptions& options, bool with_detections)
    : state_(std::make_unique<State>()) {
  std::string why;
  if (!options.Check(&why)) core::ThrowInputError("ego-motion diagnosis options", why);
  State& s = *state_;
  s.sensor = std::move(sensor);
  s.options = options;
  s.ego = options.ego_motion ? *options.ego_motion : pipeline_options.ego_motion;
  s.ego.alternatives = true;
  s.cleanup = pipeline_options.disparity_cleanup;
  s.with_detections = with_detections;
}

EgoMotionDiagnoser::~EgoMotionDiagnoser() = default;

void EgoMotionDiagnoser::Add(const core::Frame& frame, const GroundTruthFrame& truth,
                             const std::optional<core::Rigid3d>& world_from_cam, const detect::Detections* det) {
  State& s = *state_;
  const PoseAt pose{frame.timestamp_s, world_from_cam};
  if (world_from_cam) s.samples.truth_poses.push_back({frame.timestamp_s, *world_from_cam});
  // The depth sources, decided on the first frame (stereo or not).
  if (s.samples.runs.empty()) {
    s.samples.runs = MakeVariantRuns(!frame.left.empty() && frame.baseline_m > 0.0, s.ego, s.options);
  }
  // The plane the pipeline saw (none where it lacks the frame), else the truth's.
  const std::optional<detect::GroundPlane> plane =
      s.with_detections ? (det ? det->ground_plane : std::nullopt) : std::optional(TruthGroundPlane(truth));
  RunVariantsOnFrame(frame, truth, plane, s.ego, s.cleanup, &s.samples);
  // The previous frame's time to contact, now that its next pose is known.
  if (s.pending) ScoreTimeToContact(*s.pending, pose, s.options, &s.samples);
  s.pending.reset();
  if (det) {
    PendingTimeToContact p;
    p.truth = truth;
    p.truth.depth_m = p.truth.class_id = p.truth.ground_mask = cv::Mat();  // only its numbers are needed
    p.world_from_cam = world_from_cam;
    p.before = s.last_pose;
    if (det->ego_motion) p.reported_ttc_s = det->ego_motion->time_to_contact_s;
    s.pending = std::move(p);
  }
  s.last_pose = pose;
  ++s.frames;
}

EgoMotionDiagnosis EgoMotionDiagnoser::Finish(const std::optional<PoseAt>& after_last) {
  State& s = *state_;
  if (s.pending && after_last) ScoreTimeToContact(*s.pending, *after_last, s.options, &s.samples);
  s.pending.reset();
  // The summaries: RPE per depth source and method, depth errors, time to contact.
  EgoMotionDiagnosis out;
  out.sensor = s.sensor;
  out.plane_source = s.with_detections ? "detections" : "truth";
  out.frames = s.frames;
  out.rows = RpeRows(s.samples.runs, s.samples.truth_poses, s.options.rpe_delta_s);
  for (const auto& [depth, errors] : s.samples.depth_errors_m) {
    out.depth_errors.push_back(SummarizeDepthErrors(depth, errors, s.samples.depth_relative[depth]));
  }
  if (s.with_detections) {
    out.ttc = SummarizeTimeToContact(s.samples.ttc_frames, s.samples.ttc_reported, s.samples.ttc_relative_errors);
  }
  if (!s.samples.tracks.empty()) {
    out.median_tracks = core::Quantile(s.samples.tracks, 0.5);
    out.median_points_with_depth = core::Quantile(s.samples.points_with_depth, 0.5);
  }
  return out;
}

EgoMotionDiagnosis DiagnoseEgoMotion(const std::string& sequence_dir, const std::string& detections_dir,
                                     const EgoMotionDiagnosisOptions& options) {
  std::string why;
  if (!options.Check(&why)) core::ThrowInputError("ego-motion diagnosis options", why);
  const core::SequenceReader reader(sequence_dir);
  if (!reader.manifest().has_ground_truth) {
    core::ThrowInputError(sequence_dir, "the ego-motion diagnosis needs a sequence with ground truth (gt/)");
  }
  // The detections (their planes and time to contact) and the options they ran with.
  const DiagnosisDetections detections = OpenDiagnosisDetections(detections_dir);
  EgoMotionDiagnoser diagnoser(reader.manifest().sensor, DiagnosisPipelineOptions(reader, detections, detections_dir),
                               options, detections.reader.has_value());
  const int count = options.max_frames >= 0 ? std::min(options.max_frames, reader.size()) : reader.size();
  for (int i = 0; i < count; ++i) {
    // The frame, its truth (images included) and its true pose.
    const core::Frame frame = reader.ReadFrame(i);
    const std::string gt_dir = reader.GroundTruthDir(i);
    if (gt_dir.empty()) core::ThrowInputError(sequence_dir, "frame " + std::to_string(i) + " has no gt/ folder");
    diagnoser.Add(frame, ReadGroundTruthFrame(gt_dir, true), reader.GroundTruthPose(i),
                  detections.At(frame.timestamp_s));
  }
  std::optional<PoseAt> after_last;
  if (count < reader.size()) after_last = PoseAt{reader.Timestamp(count), reader.GroundTruthPose(count)};
  return diagnoser.Finish(after_last);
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
