// What the detection pipeline reports for one frame (docs/detections-format.md).
// Geometry is in the wheelchair's frame on the floor: origin at the camera
// centre's vertical projection onto the detected floor, y up, z ahead (the
// optical axis projected on the floor), x right. Distances are horizontal
// (sqrt(x^2 + z^2)) except an obstacle's inside the drive corridor, which is
// z ahead, as the scoring contract's nearest_obstacle_m (docs/metrics.md).
#pragma once

#include <Eigen/Core>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace wheelsight::detect {

struct GroundPlane {
  Eigen::Vector3d normal_in_cam = Eigen::Vector3d(0, -1, 0);  // unit, pointing up (towards the camera)
  double offset_m = 0.0;              // n . X + offset = 0 for floor points X in the camera frame
  double camera_height_m = 0.0;       // = offset_m for a unit normal pointing to the camera side
  double pitch_deg = 0.0;             // optical axis above the floor plane (negative = down)
  double roll_deg = 0.0;              // positive = clockwise seen from behind
  int inliers = 0;
};

struct Segment3 {
  Eigen::Vector3d a_in_floor = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_in_floor = Eigen::Vector3d::Zero();
};

struct Obstacle {
  Eigen::Vector3d min_in_floor = Eigen::Vector3d::Zero();  // axis-aligned box in the floor frame
  Eigen::Vector3d max_in_floor = Eigen::Vector3d::Zero();
  Eigen::Vector3d nearest_in_floor = Eigen::Vector3d::Zero();
  double distance_m = 0.0;            // in_corridor: z ahead of its nearest point (k-th smallest z of its
                                      // corridor points); otherwise the horizontal distance
  bool in_corridor = false;           // inside the drive corridor
  int pixels = 0;                     // remembered: the number of its remembered points
  // Made of remembered points of earlier frames (detect/obstacles.h,
  // ObstacleTracker), not measured in this frame.
  bool remembered = false;
  // False for a remembered obstacle out of the image (below it, beside or
  // behind the chair: the blind zone); every measured obstacle is in view.
  bool in_view = true;
};

struct DropOff {
  Segment3 segment;
  double distance_m = 0.0;
  std::optional<double> drop_height_m;
  double score = 0.0;
  std::string source;                 // "lines", "mask", "frontier", "fused"
  // Measured in an earlier frame and confirmed in this one (detect/hazard_memory.h).
  bool held = false;
};

struct StairsUp {
  Segment3 segment;                   // bottom line of the first riser
  double distance_m = 0.0;
  int steps = 0;
  std::optional<double> rise_m, run_m;
  // Measured in an earlier frame and confirmed in this one (detect/hazard_memory.h).
  bool held = false;
};

struct Door {
  Segment3 segment;                   // posts at floor level (left, right)
  double distance_m = 0.0;
  double width_m = 0.0;
  bool passable = false;
  // One post is out of the measured field: the segment runs from the seen
  // post to the field's edge and width_m is a lower bound.
  bool partial = false;
};

struct EgoMotion {
  // Motion of the camera between the previous processed frame and this one,
  // in the previous camera's frame: prev_cam_from_cam.
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
  Eigen::Vector4d rotation_xyzw = Eigen::Vector4d(0, 0, 0, 1);
  double dt_s = 0.0;
  std::string method;
  std::optional<double> time_to_contact_s;
};

struct Detections {
  double timestamp_s = 0.0;
  std::optional<GroundPlane> ground_plane;
  std::vector<Obstacle> obstacles;
  // In the drive corridor, remembered obstacles out of view included.
  std::optional<double> nearest_obstacle_m;
  // nearest_obstacle_m is a remembered obstacle's (Obstacle::remembered).
  bool nearest_obstacle_remembered = false;
  // The nearest over the obstacles in view (Obstacle::in_view): what a truth
  // made of the visible pixels scores (docs/metrics.md). Whoever sets
  // nearest_obstacle_m sets this too; equal to it when nothing out of view is nearer.
  std::optional<double> nearest_obstacle_in_view_m;
  // Behind the floor frame's origin (the camera's floor point): the least -z
  // of the remembered points with |x| <= the corridor's half width, z < 0
  // (reversing; not scored, the truth has no figure behind).
  std::optional<double> nearest_obstacle_behind_m;
  std::vector<DropOff> drop_offs;
  std::vector<StairsUp> stairs_up;
  std::vector<Door> doors;
  std::optional<EgoMotion> ego_motion;
  // The other ego-motion estimators of this frame (the seed's method and
  // the alternative sound one, detect/ego_motion.h), each chained like
  // ego_motion; JSON "ego_motion_alternatives", omitted when empty.
  std::vector<EgoMotion> ego_motion_alternatives;
  std::map<std::string, double> timing_ms;    // per stage
  cv::Mat ground_mask;                        // CV_8U on the depth grid, 255 = ground; may be empty
  cv::Mat top_down;                           // CV_8UC3 top-down map; may be empty
};

// One frames.jsonl line (without images) and back.
nlohmann::json DetectionsToJson(const Detections& detections);
Detections DetectionsFromJson(const nlohmann::json& json, const std::string& where);

}  // namespace wheelsight::detect
