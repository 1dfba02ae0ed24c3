// Reads one frame's exact truth from gt/<ts>/ as the simulator writes it
// (sim/ground_truth.h WriteGroundTruth). The scorer needs only these files:
//   gt.json    camera_height_m, pitch_deg, roll_deg, floor_normal_in_cam [3],
//              floor_offset_m, hazards [visible ones], all_hazards [optional:
//              every annotated hazard], nearest_obstacle_m (number or null),
//              nearest_obstacle_in_floor ([3] or null, optional),
//              nearest_obstacle_all_m / _in_floor (optional: the corridor
//              over the whole scene, in view or not).
//              Each hazard: type ("drop_off", "stairs_up", "stairs_down",
//              "door_open", "door_closed", "ramp"), id, a_in_floor [3],
//              b_in_floor [3], distance_m, visible_fraction.
//   depth.pfm  exact z-depth (float, 0 = nothing hit); depth.png (TUM 5000/m) if no PFM
//   class.png  8-bit class ids (contract)
//   ground.png 8-bit ground mask, 255 = ground
// eval links only core: it reads the files, never the simulator's types.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace wheelsight::eval {

struct GtHazard {
  std::string type;                   // scene-format hazard type name
  int id = -1;
  Eigen::Vector3d a_in_floor = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_in_floor = Eigen::Vector3d::Zero();
  double distance_m = 0.0;            // horizontal, camera floor point to nearest segment point
  double visible_fraction = 0.0;      // share of the segment inside the image, unoccluded
};

struct GroundTruthFrame {
  double camera_height_m = 0.0, pitch_deg = 0.0, roll_deg = 0.0;
  Eigen::Vector3d floor_normal_in_cam = Eigen::Vector3d(0, -1, 0);
  double floor_offset_m = 0.0;
  // Every annotated hazard when gt.json has all_hazards, else its visible list;
  // the scorer applies the visibility rule itself (EvaluateOptions).
  std::vector<GtHazard> hazards;
  std::optional<double> nearest_obstacle_m;
  std::optional<Eigen::Vector3d> nearest_obstacle_in_floor;
  // The drive corridor over the whole scene, in view or not; known only
  // when gt.json has the key (has_nearest_obstacle_all).
  bool has_nearest_obstacle_all = false;
  std::optional<double> nearest_obstacle_all_m;
  std::optional<Eigen::Vector3d> nearest_obstacle_all_in_floor;
  cv::Mat depth_m;      // CV_32F
  cv::Mat class_id;     // CV_8U
  cv::Mat ground_mask;  // CV_8U, 255 = ground
};

// Throws InputError naming the file and field. With load_images false only
// gt.json is read.
GroundTruthFrame ReadGroundTruthFrame(const std::string& dir, bool load_images = true);
// The non-image part of a frame's truth from gt.json's content (`where`
// names it in errors): what ReadGroundTruthFrame reads, for a truth held in
// memory (the caller sets depth_m, class_id and ground_mask).
GroundTruthFrame GroundTruthFromJson(const nlohmann::json& gt, const std::string& where);

}  // namespace wheelsight::eval
