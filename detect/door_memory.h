// Open doors across frames: a door measured in an earlier frame stays
// reported while one of its posts has left what the sensor measures (the
// image's edge, or the left band of a stereo matcher's disparity range,
// 128 px on the Bumblebee2, where it returns nothing) and the rest of it is
// still seen where the ego-motion puts it: the other post with the wall
// beside it, the opening deeper than the wall between them. Driving up to a
// doorway the camera loses a post first (stopped 1 m before the suite's
// 0.90 m door, stereo measures no wall left of it at all), while the door is
// still ahead. Held doors keep the width measured when both posts were seen.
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

struct DoorMemoryOptions {
  bool enabled = true;
  // Held at most this long (s) after the door was last measured (the
  // approach's last metre at a walking pace); counted in frames of the
  // source's nominal rate.
  double max_age_s = 2.0;
  // A measured door replaces a held one whose midpoint is within this
  // (the scorer's matching radius, docs/metrics.md).
  double same_door_m = 0.30;
  // Confirmation in this frame: samples of the opening (along the door line,
  // heights 0.4-1.2 m) with a reading, at least min_open_samples of them and
  // min_open_fraction seen at least gap_depth_m behind the door line; samples
  // of the wall beside the measured post (0.05-0.25 m outward), at least
  // min_wall_samples with a reading and min_wall_fraction of them within
  // wall_tolerance_m + wall_tolerance_per_m * range of the wall line.
  double gap_depth_m = 0.4;
  int min_open_samples = 6;
  double min_open_fraction = 0.8;
  int min_wall_samples = 4;
  double min_wall_fraction = 0.6;
  double wall_tolerance_m = 0.04;
  double wall_tolerance_per_m = 0.02;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, DoorMemoryOptions* options, core::OptionRegistry* registry);

struct DoorMemoryInput {
  std::vector<Door> measured;                      // this frame's doors (floor frame)
  const FloorFrame* floor = nullptr;               // this frame's floor frame
  const RayTable* rays = nullptr;                  // the depth camera
  cv::Mat depth_m;                                 // CV_32F, 0 = no reading
  std::optional<core::Rigid3d> prev_cam_from_cam;  // ego-motion since the previous frame
  int64_t frame_index = 0;
  double frame_rate_hz = 30.0;                     // the source's nominal rate (core::DepthModel)
};

class DoorMemory {
 public:
  // The measured doors plus the confirmed held ones (floor frame).
  std::vector<Door> Process(const DoorMemoryInput& input, const DoorMemoryOptions& options);
  void Reset() { held_.clear(); }

 private:
  struct Held {
    Eigen::Vector3d a_in_cam, b_in_cam;  // posts at floor level, this frame's camera
    double width_m = 0.0;
    bool passable = false;
    int64_t measured_index = 0;
  };
  std::vector<Held> held_;
  int64_t last_index_ = -1;
};

}  // namespace wheelsight::detect
