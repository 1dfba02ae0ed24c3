// Drop-offs and stairs up across frames. The per-frame detectors miss a
// hazard they found a moment before (a noisy frame, a lip smeared by the
// stereo matcher, a riser in the Kinect's IR shadow): on the random training
// worlds nine in ten of the Kinect's missed stairs frames, and half of the
// stereo pair's missed drop-off frames, followed a detection of the same
// hazard within the last second. A hazard measured before stays reported
// while the ego-motion places it where this frame's depth still shows it:
//  - the floor before its edge is measured on the floor plane (the edge is
//    in view, and the floor there has not changed);
//  - drop-off: the rays aimed at the floor just beyond the edge go past it
//    (read deeper than that floor point, or, where no return means "far",
//    return nothing), and few of them find floor there;
//  - stairs up: the first riser's face is measured where it stood, and few
//    rays find floor beyond its foot.
// A held hazard is reported with `held` set and yields to any measured one
// of its type within same_hazard_m. Only a hazard measured in
// *_min_measurements consecutive frames is held; it is forgotten max_age_s
// after its last measurement, or at once when the ego-motion is missing.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/pose.h"
#include "detect/depth_geometry.h"
#include "detect/detections.h"
#include "detect/floor_frame.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

struct HazardMemoryOptions {
  bool drop_offs = true;
  bool stairs = true;
  // Held at most this long (s) after the hazard was last measured; counted
  // in frames of the source's nominal rate.
  double max_age_s = 1.0;
  // Held only once measured in this many consecutive frames. Drop-offs: 2,
  // so the frontier's one-frame fragments beside a real edge are not carried
  // on (with 1, the Kinect's held drop-offs on the training worlds were two
  // thirds false). Stairs: 1 (the geometric stairs test rarely fires on
  // anything else: on the training worlds 338 of 353 held Kinect stairs and
  // all 125 held stereo ones matched real stairs).
  int drop_off_min_measurements = 2;
  int stairs_min_measurements = 1;
  // A measured hazard replaces a held one of its type whose midpoint lies
  // within this (m) of it, parallel within 20 deg (the scorer's match,
  // docs/metrics.md).
  double same_hazard_m = 0.30;
  // Samples along the edge every sample_step_m (at least 3); at each, the
  // floor near_offset_m before the edge, and for a drop-off the floor
  // far_near_m, midway and far_far_m beyond it (past the stereo matcher's
  // smear over the lip); for stairs the riser's face at 0.04 and 0.08 m up, 0.01 m
  // beyond the foot line, and the floor riser_beyond_m beyond it.
  double sample_step_m = 0.10;
  double near_offset_m = 0.15;
  double far_near_m = 0.25;
  double far_far_m = 0.60;
  double riser_beyond_m = 0.20;
  // A reading agrees with a point when within tolerance_m + 3 sigma of the
  // depth model's noise (sigma = k z^2) of its depth.
  double tolerance_m = 0.03;
  // The floor before the edge: at least min_near_samples read, and
  // min_near_fraction of them on the floor.
  int min_near_samples = 3;
  double min_near_fraction = 0.7;
  // Beyond: at least min_beyond_samples read (drop-off: silent ones count
  // where no return means "far"), min_beyond_fraction of them confirming
  // (deeper than the floor beyond; on the riser's face), and at most
  // max_floor_fraction of them on the floor beyond the edge.
  int min_beyond_samples = 3;
  double min_beyond_fraction = 0.6;
  double max_floor_fraction = 0.2;
  // Set from core::DepthModel (detect/presets.cc): no reading means
  // nothing within range (an active sensor), so a silent ray beyond a lip
  // went past it.
  bool no_return_far = false;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, HazardMemoryOptions* options, core::OptionRegistry* registry);

struct HazardMemoryInput {
  std::vector<DropOff> drop_offs;                  // this frame's (floor frame)
  std::vector<StairsUp> stairs_up;
  const FloorFrame* floor = nullptr;               // this frame's floor frame
  const RayTable* rays = nullptr;                  // the depth camera
  cv::Mat depth_m;                                 // CV_32F, 0 = no reading
  double depth_noise_per_m = 0.0;                  // k of sigma_z = k z^2
  std::optional<core::Rigid3d> prev_cam_from_cam;  // ego-motion since the previous frame
  int64_t frame_index = 0;
  double frame_rate_hz = 30.0;                     // the source's nominal rate (core::DepthModel)
};

struct HazardMemoryOutput {
  std::vector<DropOff> drop_offs;  // measured, then the confirmed held ones
  std::vector<StairsUp> stairs_up;
};

class HazardMemory {
 public:
  HazardMemoryOutput Process(const HazardMemoryInput& input, const HazardMemoryOptions& options);
  void Reset() {
    drop_offs_.clear();
    stairs_.clear();
    last_index_ = -1;
  }

 private:
  struct Held {
    Eigen::Vector3d a_in_cam, b_in_cam;  // the edge's ends at floor level, this frame's camera
    int64_t measured_index = 0;
    int measurements = 1;  // consecutive frames it was measured in, up to measured_index
  };
  struct HeldDropOff : Held {
    DropOff hazard;
  };
  struct HeldStairs : Held {
    StairsUp hazard;
  };
  std::vector<HeldDropOff> drop_offs_;
  std::vector<HeldStairs> stairs_;
  int64_t last_index_ = -1;
};

namespace internal {
enum class HeldKind { kDropOff, kStairsUp };
// The confirmation of a held edge (ends a, b on the floor, this frame's
// floor frame) against this frame's depth (HazardMemory's rules above).
bool ConfirmHeldEdge(const HazardMemoryInput& input, const Eigen::Vector3d& a, const Eigen::Vector3d& b, HeldKind kind,
                     const HazardMemoryOptions& options);
}  // namespace internal

}  // namespace wheelsight::detect
