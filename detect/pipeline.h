// The detection pipeline: core::Frame in, detect::Detections out. One
// Options struct per stage, aggregated by PipelineOptions (every member
// settable by name through the option registry, core/options.h); per-stage
// timing into Detections::timing_ms; state across frames (the previous
// ground plane as a temporal prior, cached rays per calibration). The depth
// noise and the frame rate come from each frame's core::DepthModel; the
// defaults per kind of source from detect/presets.h.
//
// Stages, in order (timing keys in brackets):
//   stereo only: disparity cleanup, depth = f B / d        [disparity_cleanup]
//   ground plane: RANSAC or v-disparity                     [ground_plane]
//   floor frame: height / pitch / roll, per-pixel floor xyz [floor_frame]
//   ground classification                                   [ground_classification]
//   obstacles, occupancy grid, nearest in the corridor      [obstacles]
//   inverse-perspective top-down map                        [top_down]
//   lines, drop-offs, stairs up, open doors (hazard_stages.h) [lines]
//   [drop_off] [stairs_up] [doors]; open doors then go through the door
//   memory (door_memory.h, moved by the ego-motion; its time is in [doors])
//   ego-motion (LK tracks, seed / rigid / planar estimators)
//   and time to contact (detect/ego_motion.h,
//   detect/time_to_contact.h); runs without a floor too     [ego_motion]
//   and [total] for the whole frame.
#pragma once

#include <optional>
#include <string>

#include "core/frame.h"
#include "detect/depth_geometry.h"
#include "detect/detections.h"
#include "detect/disparity_cleanup.h"
#include "detect/door_memory.h"
#include "detect/ego_motion.h"
#include "detect/floor_frame.h"
#include "detect/ground_classifier.h"
#include "detect/ground_plane.h"
#include "detect/hazard_stages.h"
#include "detect/obstacles.h"
#include "detect/time_to_contact.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

struct PipelineOptions {
  // Stereo frames (Frame::disparity_px non-empty): clean the disparity first.
  bool clean_disparity = true;
  DisparityCleanupOptions disparity_cleanup;
  GroundPlaneOptions ground_plane;
  FloorPointsOptions floor_points;
  GroundClassifierOptions ground_classifier;
  ObstacleOptions obstacles;
  // Obstacles across frames (confirmation against the earlier depth images,
  // memory where the sensor has no depth now), moved by the ego-motion; runs
  // after the ego-motion stage, before time to contact [obstacle_temporal].
  bool obstacle_temporal = true;
  ObstacleTemporalOptions obstacle_tracking;
  bool top_down = true;
  TopDownOptions top_down_map;
  // Ego-motion: the primary estimator goes to Detections::ego_motion (the
  // rigid one stands in, named as such, where the planar one has no floor),
  // the others to Detections::ego_motion_alternatives; time to contact with
  // the nearest corridor obstacle in ego_motion.time_to_contact_s.
  EgoMotionOptions ego_motion;
  TimeToContactOptions time_to_contact;
  // Drop-offs, stairs up, open doors and the lines they use
  // (detect/hazard_stages.h), after the obstacles: [lines] [drop_off]
  // [stairs_up] [doors].
  HazardOptions hazards;
  // Independent stages run two at a time on the TBB pool: [floor frame,
  // ground classification, obstacles] beside [ego_motion], then [lines,
  // drop-offs, stairs, doors] beside [obstacle_temporal, time to contact,
  // top-down]. Detections are identical either way (tests/detect/
  // pipeline_concurrency_test.cc); each stage's timing_ms is its own wall
  // time, so with both branches sharing the cores the stage figures rise a
  // little while [total] falls (docs/live.md). false: one after the other.
  bool concurrent_stages = true;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect."): the names
// `--set detect.<path>=value` takes, `wheelsight options` lists and
// detections.json records.
void RegisterOptions(const std::string& prefix, PipelineOptions* options, core::OptionRegistry* registry);

// What the stages produced for the last frame (diagnostics, overlays, tests).
struct PipelineIntermediates {
  cv::Mat depth_m;               // the depth the stages used (from disparity for stereo)
  cv::Mat disparity_px;          // cleaned disparity (stereo)
  DisparityCleanupResult cleanup;
  GroundPlaneResult ground_plane;
  std::optional<FloorFrame> floor;
  cv::Mat points_in_floor;       // CV_32FC3, NaN = none
  GroundClassifierResult ground;
  ObstacleResult obstacles;
  EgoMotionResult ego_motion;
  HazardIntermediates hazards;
  cv::Mat color_on_depth;        // colour on the depth grid, when the ground refinement made it
};

class Pipeline {
 public:
  // Throws core::InputError when the options are invalid.
  explicit Pipeline(PipelineOptions options);

  // Throws core::InputError naming the frame when it carries no usable depth.
  Detections Process(const core::Frame& frame);
  // Forgets the temporal prior.
  void Reset();

  const PipelineOptions& options() const { return options_; }
  const PipelineIntermediates& last() const { return last_; }
  // The obstacles across frames (its memory, for tests and diagnostics).
  const ObstacleTracker& obstacle_tracker() const { return obstacle_tracker_; }

 private:
  // What the stages of one frame share.
  struct FrameContext {
    const core::Frame* frame = nullptr;
    std::string where;              // "frame 12 (t=0.400000)", for errors
    bool stereo = false;            // disparity given: depth is f B / d of the cleaned disparity
    const RayTable* rays = nullptr;
    double depth_noise_per_m = 0.0; // k of sigma_z = k z^2, from the frame's depth model
    double frame_rate_hz = 30.0;    // the source's nominal rate, for the time windows
  };

  const RayTable& Rays(const core::PinholeCamera& camera);
  // Checks the frame's depth (or disparity) and fills last_.depth_m; stereo:
  // the disparity cleanup first [disparity_cleanup].
  FrameContext PrepareDepth(const core::Frame& frame, Detections* detections);
  // The ground plane with the temporal priors, which it updates [ground_plane].
  void EstimatePlane(const FrameContext& context, Detections* detections);
  // No floor in view: no ground or obstacles; drop-offs and stairs on the
  // last plane found for a while (the mount is rigid); ego-motion.
  void ProcessWithoutFloor(const FrameContext& context, Detections* detections);
  // The floor frame, ground and obstacles beside the ego-motion, then the
  // hazards beside the obstacle memory, time to contact and the top-down
  // map, then the door memory.
  void ProcessWithFloor(const FrameContext& context, Detections* detections);
  // Floor points, ground classification and obstacles
  // [floor_frame] [ground_classification] [obstacles].
  void ClassifyFloor(const FrameContext& context, Detections* detections);
  // Obstacles across frames (needs this frame's ego-motion) [obstacle_temporal].
  void TrackObstacles(const FrameContext& context, Detections* detections);
  // The inverse-perspective top-down map [top_down].
  void RenderTopDownMap(const FrameContext& context, Detections* detections);
  // Open doors measured before, kept while a post is out of view (time in [doors]).
  void RememberDoors(const FrameContext& context, Detections* detections, Detections* hazard_out);
  // Drop-offs and stairs across frames (detect/hazard_memory.h), on `floor`.
  void RememberHazards(const FrameContext& context, const FloorFrame& floor, Detections* detections);
  // The hazard stages' input on a floor frame.
  HazardStageInput MakeHazardInput(const FrameContext& context, const FloorFrame& floor,
                                   const cv::Mat& points_in_floor, const cv::Mat& ground_mask) const;
  // The ego-motion stage (also on frames without a floor); false when it did
  // not run (disabled, or nothing to track on: tracking restarted).
  bool RunEgoMotion(const FrameContext& context, Detections* detections);
  // Time to contact with the nearest corridor obstacle (after the obstacles are
  // final); only after RunEgoMotion returned true.
  void RunTimeToContact(Detections* detections);
  // Runs a and b on the TBB pool (PipelineOptions::concurrent_stages) or in turn.
  template <typename A, typename B>
  void RunBoth(const A& a, const B& b) const;

  PipelineOptions options_;
  RayTable rays_;
  std::optional<GroundPlane> previous_plane_;
  int64_t previous_index_ = 0;
  // Camera height of the last well-supported floor (PlanePrior::reference_height_m).
  std::optional<double> reference_height_m_;
  std::optional<Eigen::Vector3d> reference_normal_in_cam_;
  int64_t reference_index_ = 0;
  // The last plane found is a confirmed floor (HazardOptions::confirmed_floor_only):
  // well supported, the chair's width, gated by the reference, or followed
  // from a confirmed plane.
  bool floor_confirmed_ = false;
  PipelineIntermediates last_;
  std::optional<EgoMotionEstimator> ego_motion_;
  std::optional<TimeToContactEstimator> time_to_contact_;
  ObstacleTracker obstacle_tracker_;
  DoorMemory door_memory_;  // open doors across frames (detect/door_memory.h)
  HazardMemory hazard_memory_;  // drop-offs and stairs across frames (detect/hazard_memory.h)
};

// The colour image resampled onto the depth grid (nearest neighbour through
// each depth pixel's 3D point); the colour image itself when it already is
// on that grid. Stereo: the left image. Empty when the frame has no colour.
cv::Mat ColorOnDepthGrid(const core::Frame& frame, const cv::Mat& depth_m, const RayTable& rays);

// The seed's Figure 5.10 overlay: ground tinted green, obstacles red.
cv::Mat RenderOverlay(const cv::Mat& base_bgr, const cv::Mat& ground_mask, const cv::Mat& obstacle_mask);

}  // namespace wheelsight::detect
