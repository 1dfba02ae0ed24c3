// Where does the ego-motion error come from? (docs/ego-motion.md; the
// seed's open question in 5.4.8/5.6: its stereo motion was "unreliable
// because of the incorrectly interpolated disparity values".)
//
// Re-runs detect::EgoMotionEstimator over a simulated sequence several times
// on the same images and tracks, changing only the depth the tracked points
// read:
//   "sensor"   the sensor's own depth (stereo: the raw disparity, what the
//              pipeline's ego-motion uses by default);
//   "cleaned"  stereo only: the pipeline's hole-filled disparity (the
//              seed's setup);
//   "truth"    the exact depth gt/<ts>/depth.pfm on the depth camera's grid.
// Each variant is scored with the scorer's RPE (1 s windows) for each of the
// three estimators. The RPE left with exact depth is the tracking and
// estimator error; the difference is what wrong depth costs. It also
// measures the depth error at the tracked points (sensor vs truth) and, from
// a detections folder, the time-to-contact error against the truth.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/pose.h"
#include "detect/detections.h"
#include "detect/ego_motion.h"
#include "detect/pipeline.h"
#include "eval/ground_truth_reader.h"

namespace wheelsight::eval {

struct EgoMotionDiagnosisOptions {
  // Unset = what the detections folder's detections.json records as used,
  // else the preset of the sequence's depth model (detect::OptionsForDepthModel).
  std::optional<detect::EgoMotionOptions> ego_motion;
  double rpe_delta_s = 1.0;           // the contract's RPE window
  int max_frames = -1;                // -1 = all
  bool truth_depth = true;            // run the "truth" variant
  bool cleaned_depth = true;          // stereo: run the "cleaned" variant
  // Ground planes: from the detections folder when given, else the truth's
  // floor plane (gt.json); recorded in EgoMotionDiagnosis::plane_source.
  // Time to contact is scored over frames where the truth's nearest corridor
  // obstacle is within this distance and the true closing speed above the minimum.
  double ttc_max_distance_m = 3.0;
  double ttc_min_speed_mps = 0.2;
  bool Check(std::string* why) const;
};

struct EgoMotionRpeRow {
  std::string method;                 // "seed_flow", "rigid_ransac", "planar_ransac"
  std::string depth;                  // "sensor", "cleaned", "truth"
  std::optional<double> rpe_trans_m, rpe_rot_deg;
  int pairs = 0;
  int frames_with_motion = 0;         // frames where the method produced a motion
};

struct DepthErrorStats {
  std::string depth;                  // "sensor" or "cleaned"
  int points = 0;                     // tracked points with both depths
  double median_abs_m = 0.0, p90_abs_m = 0.0;
  double mean_signed_m = 0.0;         // sensor - truth
  double fraction_over_5cm = 0.0;
  double median_relative = 0.0;       // |error| / true depth
};

struct TtcStats {
  int frames = 0;                     // frames scored (truth within range, closing)
  int reported = 0;                   // of them, with a time to contact reported
  std::optional<double> median_relative_error, p90_relative_error, max_relative_error;
};

struct EgoMotionDiagnosis {
  std::string sensor;
  int frames = 0;
  std::string plane_source;           // "detections" or "truth"
  std::vector<EgoMotionRpeRow> rows;
  std::vector<DepthErrorStats> depth_errors;
  std::optional<TtcStats> ttc;        // when a detections folder was given
  double median_tracks = 0.0, median_points_with_depth = 0.0;
};

// A true pose and its time (the pose unset where the sequence has none).
struct PoseAt {
  double timestamp_s = 0.0;
  std::optional<core::Rigid3d> world_from_cam;
};

// The diagnosis over frames handed over in order, in memory: the pipelined
// run (jobs/run_job.cc) feeds it each frame as a reader of the files sees it,
// so its figures equal DiagnoseEgoMotion's on the written folders without
// decoding them again. DiagnoseEgoMotion is this over a sequence folder.
class EgoMotionDiagnoser {
 public:
  // `pipeline_options`: what detection ran with (its ego-motion options
  // unless options.ego_motion is set, its disparity clean-up for "cleaned").
  // `with_detections`: the planes and times to contact come from the
  // detections given to Add; else the truth's plane, and no time to contact.
  // Throws core::InputError when `options` fail their Check.
  EgoMotionDiagnoser(std::string sensor, const detect::PipelineOptions& pipeline_options,
                     const EgoMotionDiagnosisOptions& options, bool with_detections);
  ~EgoMotionDiagnoser();
  EgoMotionDiagnoser(const EgoMotionDiagnoser&) = delete;
  EgoMotionDiagnoser& operator=(const EgoMotionDiagnoser&) = delete;

  // The next frame: as read back, its truth (with depth_m), its true pose,
  // and its detections (null when there are none for it).
  void Add(const core::Frame& frame, const GroundTruthFrame& truth, const std::optional<core::Rigid3d>& world_from_cam,
           const detect::Detections* detections);
  // The summaries. `after_last`: the true pose of the frame after the last
  // one added, when the sequence goes on (the last frame's time to contact).
  EgoMotionDiagnosis Finish(const std::optional<PoseAt>& after_last = std::nullopt);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// Throws core::InputError naming the folder/file when the sequence has no
// ground truth or cannot be read.
EgoMotionDiagnosis DiagnoseEgoMotion(const std::string& sequence_dir, const std::string& detections_dir,
                                     const EgoMotionDiagnosisOptions& options);

// Markdown: the RPE table (methods x depth sources), the depth error at the
// tracked points and the time-to-contact figures.
std::string EgoMotionDiagnosisMarkdown(const EgoMotionDiagnosis& diagnosis);
// The same figures as JSON (null where a figure is undefined).
nlohmann::json EgoMotionDiagnosisToJson(const EgoMotionDiagnosis& diagnosis);

// ---- DiagnoseEgoMotion's steps, exposed for tests -----------------------------------
// The statistics of one depth source's errors at the tracked points:
// `signed_m` (tracked - true depth, m) and `relative` (|error| / true depth).
// Quantiles are core::Quantile's; all figures stay 0 for no points.
DepthErrorStats SummarizeDepthErrors(const std::string& depth, const std::vector<double>& signed_m,
                                     const std::vector<double>& relative);
// `frames` scored, `reported` of them with a time to contact, and the
// relative errors |reported - true| / true of those: median, p90
// (core::Quantile) and max; unset without errors.
TtcStats SummarizeTimeToContact(int frames, int reported, const std::vector<double>& relative_errors);
// The true time to contact (s) with the truth's nearest corridor obstacle:
// its distance over the closing speed. The camera's velocity is the central
// difference of the true positions dt_s apart (world_from_cam_before,
// world_from_cam_after), rotated into the camera by world_from_cam and into
// the truth's floor frame; the closing speed is its floor component towards
// the obstacle (straight ahead when its position is unknown). nullopt without
// an obstacle or when closing slower than min_closing_speed_mps.
std::optional<double> TrueTimeToContactS(const GroundTruthFrame& truth, const core::Rigid3d& world_from_cam,
                                         const core::Rigid3d& world_from_cam_before,
                                         const core::Rigid3d& world_from_cam_after, double dt_s,
                                         double min_closing_speed_mps);

}  // namespace wheelsight::eval
