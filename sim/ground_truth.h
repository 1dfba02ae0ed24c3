// Exact ground truth for one frame, as written to gt/<ts>/ (see
// docs/sequence-format.md): depth, class, instance and ground images, and
// gt.json with the pose, camera height/pitch/roll, visible hazards and the
// nearest obstacle in the drive corridor.
//
// Definitions (docs/scene-format.md and the run-and-metrics contract; where
// the contract leaves room, the choice is stated here and the scorer uses
// the same one):
// - Ground: the pixel sees class floor or ramp, its surface point lies within
//   ground_height_tolerance_m of floor_height_m, and its normal is within
//   ground_normal_tolerance_deg of +Y; for class ramp the normal may tilt by
//   (the largest slope_deg of the scene's ramp hazards + the tolerance).
// - Camera pitch = elevation of the optical axis (negative = down); roll =
//   rotation about the optical axis applied after yaw and pitch, positive
//   clockwise seen from behind: roll = atan2(-R(1,0), -R(1,1)) with R =
//   world_from_cam's rotation (equivalently from the floor normal in the
//   camera frame n: pitch = asin(n.z), roll = atan2(-n.x, -n.y)).
// - Hazard visibility: hazard_samples points at the midpoints of equal
//   sub-segments; a sample counts when it lies in front of the camera, its
//   z-depth is within [range_min_m, range_max_m], it projects inside the image
//   and the segment camera -> sample (shortened by 1 cm at the sample end,
//   since the sample lies on geometry) is unoccluded (glass does not occlude).
//   The hazard is visible when the counted fraction >= hazard_visible_fraction
//   and its distance <= hazard_max_distance_m. A visible stairs_down is listed
//   twice: as stairs_down and as a drop_off entry ("derived_from":
//   "stairs_down", same id), since the contract says it also counts as one.
// - Distance = horizontal (x, z) distance from the camera's floor point to the
//   nearest point of the segment.
// - Nearest obstacle: over the pixels of the exact render, world points with
//   height above floor_height_m in (obstacle_min_height_m, obstacle_max_height_m),
//   excluding walkable surfaces (floor/ramp pixels that pass the ground normal
//   test, e.g. the top of a raised floor), whose floor-frame position has
//   |x| <= corridor_half_width_m and 0 < z <= corridor_length_m. Its distance
//   is z (ahead along the floor frame), the point is reported in the floor frame.
// - Nearest obstacle, all (nearest_obstacle_all_*): the same corridor box and
//   height band over the whole scene geometry, in view or not (below the
//   image, beside the chair): each triangle that is not walkable (the normal
//   test above, its normal turned towards the camera) clipped to the box; the
//   least z of the clipped polygons' vertices and centroids that are exposed
//   (the horizontal segment from the point towards the vertical through the
//   camera's floor point is unobstructed: faces inside or against other
//   solids do not count). The two figures differ by the pixel sampling
//   (millimetres) when the nearest point is in view. The scorer's
//   obstacle_all (docs/metrics.md).
//
// gt.json schema:
// {
//   "timestamp": s,
//   "world_from_cam": {"translation": [x, y, z], "quaternion_xyzw": [qx, qy, qz, qw]},
//   "floor_height_m": h,
//   "camera": {"height_m": ..., "pitch_deg": ..., "roll_deg": ...},
//   "floor_plane_in_cam": {"normal": [nx, ny, nz], "offset_m": d},   // n . X + d = 0, n up
//   "hazards": [ {"type": "drop_off" | "stairs_up" | "stairs_down" | "door_open" | "door_closed" | "ramp",
//                 "id": scene hazard index,
//                 "segment_world": [[x, y, z], [x, y, z]],
//                 "segment_floor": [[x, y, z], [x, y, z]],           // FloorFromWorld frame
//                 "distance_m": ..., "visible_fraction": ...,
//                 drop_off: "depth_m"; stairs: "steps", "rise_m", "run_m";
//                 doors: "height_m", "width_m"; ramp: "slope_deg";
//                 drop_off derived from stairs_down: "derived_from": "stairs_down"} ],
//   "nearest_obstacle": {"distance_m": z, "point_in_floor": [x, y, z]} | null,
//   "nearest_obstacle_all_m": z | null, "nearest_obstacle_all_in_floor": [x, y, z] | null
// }
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/image_io.h"
#include "core/pose.h"
#include "scenes/scene.h"
#include "sim/raycaster.h"

namespace wheelsight::sim {

struct GroundTruthOptions {
  double range_min_m = 0.0;          // sensor working range, for "within range"
  double range_max_m = 10.0;
  double ground_height_tolerance_m = 0.02;  // contract: within 0.02 m of the floor under the chair
  double ground_normal_tolerance_deg = 10.0;// contract: normal within 10 deg of +Y
  double hazard_visible_fraction = 0.30;    // contract: >= 30% of the segment visible
  double hazard_max_distance_m = 4.0;       // contract: nearest point within 4 m
  int hazard_samples = 64;                  // points along a segment for the visibility test
  double corridor_half_width_m = 0.40;      // contract: drive corridor |lateral| <= 0.40 m
  double corridor_length_m = 5.0;           // ahead <= 5 m
  double obstacle_min_height_m = 0.02;      // above floor + 0.02 m
  double obstacle_max_height_m = 1.5;       // below 1.5 m
};

// The wheelchair's frame on the floor (the frame detections use): origin at
// the camera centre's vertical projection onto the floor under the chair, y
// up, z the optical axis projected on the floor (ahead; the image's up
// direction when looking straight down), x right (= z x y, horizontal).
// NOTE: x right / y up / z ahead is a mirror frame (det = -1, like the OpenCV
// camera frame with y flipped): use it to map points, not to extract
// quaternions.
core::Rigid3d FloorFromWorld(const core::Rigid3d& world_from_cam, double floor_height_m);

struct VisibleHazard {
  const scenes::Hazard* hazard = nullptr;
  scenes::HazardType type = scenes::HazardType::kDropOff;  // hazard->type, or kDropOff for a stairs_down's drop-off entry
  bool derived_from_stairs_down = false;
  Eigen::Vector3d a_in_world, b_in_world;
  Eigen::Vector3d a_in_floor, b_in_floor;   // in FloorFromWorld's frame
  double distance_m = 0.0;                  // horizontal, camera floor point to nearest segment point
  double visible_fraction = 0.0;
};

struct FrameTruth {
  double timestamp_s = 0.0;
  core::Rigid3d world_from_cam = core::Rigid3d::Identity();
  double floor_height_m = 0.0;
  double camera_height_m = 0.0, pitch_deg = 0.0, roll_deg = 0.0;
  // Floor plane in the camera frame: n . X + d = 0, n pointing up (towards the camera side).
  Eigen::Vector3d floor_normal_in_cam = Eigen::Vector3d::Zero();
  double floor_offset_m = 0.0;
  cv::Mat depth_m;        // CV_32F exact z-depth, 0 = nothing
  cv::Mat class_id;       // CV_8U
  cv::Mat instance_id;    // CV_16U
  cv::Mat ground_mask;    // CV_8U, 255 = ground (derived per the contract)
  std::vector<VisibleHazard> hazards;       // visible ones only
  std::vector<VisibleHazard> all_hazards;   // every annotated hazard with its fraction (diagnostics)
  std::optional<double> nearest_obstacle_m; // drive corridor
  std::optional<Eigen::Vector3d> nearest_obstacle_in_floor;
  // The drive corridor over the whole scene, in view or not.
  std::optional<double> nearest_obstacle_all_m;
  std::optional<Eigen::Vector3d> nearest_obstacle_all_in_floor;
  nlohmann::json ToJson() const;
};

// Floor height under a base position: the highest floor/ramp surface below
// (x, y_probe, z); 0 if none.
double FloorHeightAt(const RayCaster& caster, double x_m, double z_m, double y_probe_m = 1.0);

FrameTruth ComputeGroundTruth(const RayCaster& caster, const core::PinholeCamera& camera,
                              const core::Rigid3d& world_from_cam, double floor_height_m,
                              double timestamp_s, const GroundTruthOptions& options);

// The render the truth is made from: glass seen (skip_transparent = false),
// no colour, sim::kGroundTruthBuffers only, default max_distance_m.
RenderOptions GroundTruthRenderOptions();
// True when a render made with `options` (of the truth's camera at the
// truth's pose) gives the truth's geometry buffers byte for byte: glass seen
// and the same max_distance_m (colour, lights and shadows change only
// color_bgr). It must also hold sim::kGroundTruthBuffers.
bool RenderServesGroundTruth(const RenderOptions& options);

// Same as above, from `view`: a render the caller already made of `camera`
// at `world_from_cam` with options for which RenderServesGroundTruth holds
// (e.g. the ideal sensor's own render), so nothing is rendered twice. The
// result is byte-identical to the overload above; depth_m, class_id and
// instance_id share `view`'s memory (no copy). Throws std::logic_error when
// a needed buffer is missing or not on the camera's grid.
FrameTruth ComputeGroundTruth(const RayCaster& caster, const core::PinholeCamera& camera,
                              const core::Rigid3d& world_from_cam, double floor_height_m,
                              double timestamp_s, const GroundTruthOptions& options, const RenderBuffers& view);

// Writes depth.png (TUM 5000/m; depths beyond 65535/5000 = 13.1 m are 0
// there), depth.pfm (exact float), class.png, instance.png (16-bit),
// ground.png and, last, gt.json (via a temporary file) into `dir`.
void WriteGroundTruth(const std::string& dir, const FrameTruth& truth,
                      int png_compression = core::kDefaultPngCompression);

// One frame's truth files, encoded (depth.png, depth.pfm, class.png,
// instance.png, ground.png, in parallel) and gt.json's text: what
// WriteEncodedGroundTruth puts in gt/<ts>/. Thread-safe.
struct EncodedTruth {
  std::vector<std::pair<std::string, std::vector<unsigned char>>> files;  // file name, bytes
  std::string json_text;
};
EncodedTruth EncodeGroundTruth(const FrameTruth& truth, int png_compression = core::kDefaultPngCompression);
// Writes the files (each through a temporary and a rename), gt.json last:
// its presence marks a complete folder.
void WriteEncodedGroundTruth(const std::string& dir, const EncodedTruth& truth);

}  // namespace wheelsight::sim
