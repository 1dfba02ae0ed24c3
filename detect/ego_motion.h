// Ego-motion from vision (seed thesis 4.2.9 and 5.4.8; docs/ego-motion.md).
//
// Features: Shi-Tomasi corners (cv::goodFeaturesToTrack) tracked by pyramidal
// Lucas-Kanade (cv::calcOpticalFlowPyrLK) every Nth frame (the seed used
// every fifth), with minimum/maximum feature counts and re-detection when
// tracks are lost. Each tracked point gets its 3D position from depth (the
// Kinect's depth image, or stereo disparity) in the depth camera's frame.
//
// Three estimators run on the same tracks:
//   seed_flow      the seed's method: quartile pruning of the flow vectors
//                  globally, then in the nine image regions by length and by
//                  direction (4.2.9 steps 1-6); forward motion from the
//                  regions' mean distances and the turning angle from the
//                  left regions (0, 1, 2) against the right ones (6, 7, 8)
//                  projected onto the ground (Figure 4.18).
//   rigid_ransac   3D-3D rigid alignment (Kabsch/Umeyama inside RANSAC,
//                  3-point samples, depth-noise-scaled inlier test), then a
//                  Gauss-Newton refinement of the reprojection errors in
//                  both images (depth errors then scale the motion instead
//                  of adding to it).
//   planar_ransac  the same, constrained to planar motion on the detected
//                  ground plane (x, z and yaw: a wheelchair's motion).
// Motion is estimated against a keyframe (the frame where the tracks were
// last anchored), so errors do not accumulate from frame to frame between
// re-detections; each frame reports the motion since the previous frame.
//
// Output: EgoMotion = prev_cam_from_cam of the DEPTH camera (the camera
// groundtruth.txt poses), as the scorer chains it (docs/metrics.md).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/frame.h"
#include "core/pose.h"
#include "detect/detections.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

enum class EgoMotionMethod { kSeedFlow, kRigid, kPlanar };
// "seed_flow", "rigid_ransac", "planar_ransac" (the EgoMotion::method strings).
const char* EgoMotionMethodName(EgoMotionMethod method);
bool ParseEgoMotionMethod(const std::string& name, EgoMotionMethod* out);

struct FeatureTrackerOptions {
  // The seed defined a maximum and a minimum feature count (5.4.8) without
  // giving them: at most this many tracks, re-detection below the minimum.
  int max_features = 300;
  int min_features = 150;
  // Shi-Tomasi (Shi and Tomasi 1994, the seed's [66]): minimum eigenvalue
  // relative to the best corner, spacing between corners, structure window.
  double corner_quality = 0.005;
  double corner_min_distance_px = 12.0;
  int corner_block_size = 5;
  // Pyramidal Lucas-Kanade (Bouguet 2000, the seed's [67]): window, levels
  // above the base, stop criteria. The tracks start from the position the
  // constant-velocity motion predicts, so 2 levels suffice at 30 fps (1 fails
  // where the drive starts turning); a 15 px window tracks as accurately as
  // OpenCV's default 21 on the drive at half the cost (docs/ego-motion.md).
  int lk_window_px = 15;
  int lk_max_level = 2;
  int lk_max_iterations = 20;
  double lk_epsilon_px = 0.03;
  // Forward-backward consistency (Kalal et al. 2010): a track is dropped
  // when tracking it back lands farther than this from where it started.
  double max_forward_backward_px = 0.5;
  // Detect the corners on the 2x downsampled image (4x cheaper; the
  // tracking itself runs at full resolution).
  bool detect_at_half_resolution = false;
  // Corners closer than this to the border are not detected.
  int border_px = 10;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, FeatureTrackerOptions* options, core::OptionRegistry* registry);

struct FlowPruningOptions {
  // Seed 4.2.9 step 3: keep lengths in [LQ - k IQR, UQ + k IQR].
  double iqr_factor = 1.5;
  // Step 6 removes vectors whose direction "differs from the computed
  // average" of their region; the seed gives no tolerance: this one.
  double max_direction_deviation_deg = 30.0;
  // Regions with fewer vectors keep them all (no statistics).
  int min_vectors_per_region = 4;
  // Direction pruning needs flow: regions whose mean length is below this keep their vectors.
  double min_length_for_direction_px = 1.0;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, FlowPruningOptions* options, core::OptionRegistry* registry);

struct RigidRansacOptions {
  // At most this many samples; fewer when the inlier ratio found so far
  // makes an all-inlier sample 99% certain, but at least min_iterations.
  int iterations = 200;
  int min_iterations = 30;
  // Inlier test on the 3D residual: base + per_m2 * z^2 (z of the farther
  // point). The residual of a pair of points carries both points' depth
  // noise, about sqrt(2) x 1.425e-3 z^2 for the Kinect (Khoshelham & Oude
  // Elberink 2012): 0.01 is about 5 sigma there; a tuned threshold
  // (docs/ego-motion.md), not derived from the depth model.
  double inlier_base_m = 0.01;
  double inlier_per_m2 = 0.01;
  int min_inliers = 12;
  // Least-squares re-fits on the inliers (weights 1 / threshold^2).
  int refit_iterations = 2;
  // Gauss-Newton on the reprojection errors in both images after the 3D fit.
  bool reprojection_refinement = true;
  int refinement_iterations = 6;
  // Huber threshold and final inlier gate of the reprojection error (px).
  double huber_px = 1.0;
  double max_reprojection_px = 3.0;
  uint64_t seed = 1;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, RigidRansacOptions* options, core::OptionRegistry* registry);

struct EgoMotionOptions {
  bool enabled = true;
  // Reported as Detections::ego_motion; the other two go to
  // Detections::ego_motion_alternatives when `alternatives` is set.
  // Planar is the default: it is the most accurate on both sensors
  // (docs/ego-motion.md has the table).
  EgoMotionMethod primary = EgoMotionMethod::kPlanar;
  bool alternatives = true;
  // Track every Nth frame (the seed: 5, section 5.4.8); frames in between
  // report the constant-velocity prediction, corrected at the next tracked
  // frame so the chained trajectory passes through every measurement.
  int track_every_n_frames = 1;
  // Estimate against the keyframe (see the header comment); false = against
  // the previous tracked frame. A new keyframe is taken when fewer than
  // tracker.min_features tracks survive or it is older than this.
  bool keyframes = true;
  double max_keyframe_age_s = 1.5;
  // Depth range of the points used (the seed pruned far flow points).
  double min_depth_m = 0.4;
  double max_depth_m = 5.0;
  // A point's depth is bilinear between its 4 neighbours, which must agree
  // within this fraction (rejects depth edges, where a corner often sits).
  double max_relative_depth_step = 0.03;
  // A time step longer than this (or a frame index jump) restarts tracking.
  double max_gap_s = 0.5;
  // Planar: the ground normal is averaged over frames (the mount is rigid)
  // with this time constant (s; exponential, weight 1 / (time constant x
  // rate) per frame); a change above max_plane_change_deg restarts the
  // average (a ramp).
  double plane_average_s = 1.0;
  double max_plane_change_deg = 3.0;
  // Stereo: depth from the sensor's raw disparity (true) or from the given
  // depth (the pipeline's hole-filled one): interpolated disparities are
  // what made the seed's stereo motion unreliable (5.6).
  bool stereo_raw_disparity = true;
  FeatureTrackerOptions tracker;
  FlowPruningOptions pruning;
  RigidRansacOptions ransac;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, EgoMotionOptions* options, core::OptionRegistry* registry);

// What the estimator needs of one frame. Tracking runs on `gray` (the
// colour camera's image for the Kinect, the left image for stereo); depth
// lives on the depth camera's grid, either as depth or as disparity.
struct EgoMotionInput {
  double timestamp_s = 0.0;
  int64_t index = 0;
  cv::Mat gray;                          // CV_8U, track_camera's grid
  core::PinholeCamera track_camera;
  core::Rigid3d depth_from_track = core::Rigid3d::Identity();
  core::PinholeCamera depth_camera;
  cv::Mat depth_m;                       // CV_32F, 0 = none (used when disparity_px is empty)
  cv::Mat disparity_px;                  // CV_32F, 0 = none; z = focal_baseline / d
  double focal_baseline_px_m = 0.0;      // fx * baseline
  cv::Mat registered_depth_m;            // optional: depth on track_camera's grid (start of the depth search)
  std::optional<GroundPlane> plane;      // in the depth camera's frame
  double frame_rate_hz = 30.0;           // the source's nominal rate (core::DepthModel)
};

// From a frame: Kinect/ideal: colour image + depth (+ registered depth);
// stereo (disparity and a baseline): the left image (or a colour image on
// the depth grid) + raw disparity. A non-empty `depth_override_m` (depth
// camera grid) replaces the frame's depth for every sensor: the pipeline's
// cleaned stereo depth, or the exact depth in the diagnosis. Throws
// core::InputError naming the frame when it has no image or no depth.
EgoMotionInput MakeEgoMotionInput(const core::Frame& frame, const std::optional<GroundPlane>& plane,
                                  const EgoMotionOptions& options, const cv::Mat& depth_override_m = cv::Mat());
// The same without throwing: nullopt and the reason in `why`.
std::optional<EgoMotionInput> TryMakeEgoMotionInput(const core::Frame& frame, const std::optional<GroundPlane>& plane,
                                                    const EgoMotionOptions& options, const cv::Mat& depth_override_m,
                                                    std::string* why);

// One flow vector (the seed's Figure 4.17 OpticalFlowVector).
struct FlowVector {
  Eigen::Vector2d prev_px = Eigen::Vector2d::Zero(), curr_px = Eigen::Vector2d::Zero();
  double length_px = 0.0;
  double direction_deg = 0.0;       // atan2(dv, du)
  int region = -1;                  // 0..8: column-major, 0-2 = left column top to bottom
  bool kept = true;                 // survived the pruning
  bool has_3d = false;
  Eigen::Vector3d prev_in_cam = Eigen::Vector3d::Zero(), curr_in_cam = Eigen::Vector3d::Zero();  // depth camera
};

// Region (0..8) of a pixel in a width x height image: column-major 3x3 grid.
int FlowRegion(const Eigen::Vector2d& px, int width, int height);
// Seed 4.2.9 steps 1-6 on `flow` (sets region and kept). Returns the number kept.
int PruneFlowSeed(std::vector<FlowVector>* flow, int width, int height, const FlowPruningOptions& options);

// Right-handed frame on the ground plane: x right, y down (-normal), z
// ahead (the optical axis projected). plane_from_cam rotation.
Eigen::Matrix3d PlaneFromCamRotation(const Eigen::Vector3d& up_in_cam);

// The seed's motion (Figure 4.18): forward motion and turning angle on the
// ground plane from the kept flow vectors with 3D. Returns prev_cam_from_cam
// (rotation about the up axis, translation along the ahead axis); nullopt
// when the left or right side has no vector.
struct SeedMotion {
  double forward_m = 0.0;
  double turn_left_deg = 0.0;       // positive = turning left (seen from above)
  core::Rigid3d prev_from_cur = core::Rigid3d::Identity();
};
std::optional<SeedMotion> EstimateSeedMotion(const std::vector<FlowVector>& flow, const Eigen::Vector3d& up_in_cam);

// A 3D-3D correspondence: ref ~= ref_from_cur * cur (depth camera frames),
// with the tracked pixels in the tracking image.
struct PointMatch {
  Eigen::Vector3d ref_in_cam, cur_in_cam;
  Eigen::Vector2d ref_px, cur_px;
};

// Projection of depth-camera points into the tracking image, for the
// reprojection refinement.
struct TrackProjection {
  core::PinholeCamera track_camera;
  core::Rigid3d track_from_depth = core::Rigid3d::Identity();
};

struct RigidFit {
  core::Rigid3d ref_from_cur = core::Rigid3d::Identity();
  int inliers = 0;
  double rms_reprojection_px = 0.0;
  std::vector<uint8_t> inlier_mask;
};

// RANSAC + refinement. `plane_from_cam` non-null: planar motion in that
// frame (rotation about its y axis, translation in x and z). `projection`
// null: no reprojection refinement. nullopt when too few inliers.
std::optional<RigidFit> EstimateRigidRansac(const std::vector<PointMatch>& matches, const RigidRansacOptions& options,
                                            const Eigen::Matrix3d* plane_from_cam, const TrackProjection* projection);

// Weighted Kabsch (Umeyama without scale): dst ~= T * src. Planar when
// plane_from_cam is non-null. nullopt for fewer than 3 (planar: 2) points.
std::optional<core::Rigid3d> FitRigid(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                                      const std::vector<double>& weights, const Eigen::Matrix3d* plane_from_cam);

// One depth-camera point used in the last estimate (diagnosis).
struct TrackedPoint {
  Eigen::Vector2d track_px = Eigen::Vector2d::Zero();  // in the tracking image
  Eigen::Vector2d depth_px = Eigen::Vector2d::Zero();  // where its depth was read
  double depth_m = 0.0;
};

struct EgoMotionResult {
  // Motion since the previous frame, one per method; nullopt where it failed.
  std::optional<EgoMotion> by_method[3];
  bool tracked = false;          // LK ran on this frame (every Nth)
  bool new_keyframe = false;     // the tracks were re-anchored on this frame
  int tracks = 0;                // live tracks after this frame
  int detected = 0;              // corners added on this frame
  int with_depth = 0;            // matches with 3D at both ends
  int seed_kept = 0;             // flow vectors kept by the seed's pruning
  int inliers[3] = {0, 0, 0};
  std::vector<FlowVector> flow;  // this frame's flow (tracked frames)
  std::vector<TrackedPoint> points;  // current frame's points with depth
};

class EgoMotionEstimator {
 public:
  // Throws core::InputError when the options are invalid.
  explicit EgoMotionEstimator(EgoMotionOptions options);
  EgoMotionResult Process(const EgoMotionInput& input);
  void Reset();
  const EgoMotionOptions& options() const { return options_; }

 private:
  struct Track {
    Eigen::Vector2f px;                 // current position (tracking image)
    Eigen::Vector2f prev_px;            // at the previous tracked frame
    Eigen::Vector2f ref_px;             // at the keyframe
    bool has_ref = false, has_prev = false;
    Eigen::Vector3d ref_in_cam, prev_in_cam;
  };
  void Detect(const EgoMotionInput& input, int wanted);
  void Anchor(const EgoMotionInput& input);  // current frame becomes the keyframe
  // Process's steps.
  // The live tracks' 3D at the current frame and their matches with 3D at both ends.
  struct TrackPoints {
    std::vector<Eigen::Vector3d> cur;
    std::vector<uint8_t> has_cur;
    std::vector<PointMatch> matches, prev_matches;  // from the keyframe / the previous tracked frame
  };
  // PointAt for a tracking-image pixel (2 m where the depth has none); false without a point.
  bool PointOf(const EgoMotionInput& input, bool same_grid, const Eigen::Vector2f& px, Eigen::Vector3d* point,
               Eigen::Vector2d* depth_px) const;
  // The LK image pyramid of input.gray into *pyramid.
  void BuildPyramid(const EgoMotionInput& input, std::vector<cv::Mat>* pyramid) const;
  // Folds the input's ground normal into up_in_cam_ (restarts it after a jump).
  void AverageUp(const EgoMotionInput& input);
  // The first frame: detects the tracks and anchors them (the keyframe) into *result.
  void Start(const EgoMotionInput& input, bool same_grid, EgoMotionResult* result);
  // An untracked frame: every method's constant-velocity motion over dt into *result.
  void Predict(double dt_s, EgoMotionResult* result);
  // Per track, where the predicted motion over tracked_dt_s moves it (LK's initial flow).
  std::vector<cv::Point2f> PredictedPositions(const EgoMotionInput& input, double tracked_dt_s) const;
  // Moves the tracks into this frame (LK forward, backward check); drops the lost ones.
  void TrackFeatures(const EgoMotionInput& input, const std::vector<cv::Mat>& pyramid, double tracked_dt_s);
  // The tracks' 3D now, into *points; their flow and points into *result.
  void MeasureTracks(const EgoMotionInput& input, bool same_grid, TrackPoints* points, EgoMotionResult* result) const;
  // Whether method m (EgoMotionMethod order) runs: the primary, or all with alternatives.
  bool Wanted(int m) const;
  // Per wanted method, the motion since the last tracked frame (nullopt: failed) into since_tracked[m].
  void EstimateMotions(const EgoMotionInput& input, const TrackPoints& points, EgoMotionResult* result,
                       std::optional<core::Rigid3d>* since_tracked);
  // The per-frame motions and velocities from since_tracked; returns whether a wanted method failed.
  bool ApplyMotions(const std::optional<core::Rigid3d>* since_tracked, double dt_s, double tracked_dt_s,
                    EgoMotionResult* result);
  // Makes this the tracks' previous tracked frame, and the keyframe when due; returns whether it is.
  bool AdvanceTracks(const TrackPoints& points, bool failed, EgoMotionResult* result);
  // Tops the tracks up with new corners (anchored on this frame) when they run short.
  void Redetect(const EgoMotionInput& input, bool same_grid, EgoMotionResult* result);

  EgoMotionOptions options_;
  bool started_ = false;
  double last_timestamp_s_ = 0.0, last_tracked_timestamp_s_ = 0.0;
  int64_t last_index_ = 0;
  int frames_since_tracked_ = 0, keyframe_age_ = 0;
  double frame_rate_hz_ = 30.0;  // the current input's (EgoMotionInput::frame_rate_hz)
  std::vector<cv::Mat> prev_pyramid_;
  cv::Size prev_size_;
  std::vector<Track> tracks_;
  // Per method: keyframe_from_last_tracked, the motion output since the last
  // tracked frame (predictions), and the last measured velocity.
  core::Rigid3d kf_from_last_[3];
  core::Rigid3d predicted_since_tracked_[3];
  std::optional<core::Rigid3d> step_[3];
  double step_dt_s_[3] = {0, 0, 0};
  std::optional<Eigen::Vector3d> up_in_cam_;
};

// prev_from_cur as an EgoMotion record.
EgoMotion ToEgoMotion(const core::Rigid3d& prev_from_cur, double dt_s, const std::string& method);
core::Rigid3d FromEgoMotion(const EgoMotion& motion);

}  // namespace wheelsight::detect
