// The hazard stages of the pipeline, run after the obstacles:
//   lines      ridge lines on the colour image (resampled onto the depth
//              grid), the depth-discontinuity map and its Hough lines
//   drop_off   DetectDropOffs (frontier + the seed's two variants, fused)
//   stairs_up  DetectStairsUp
//   doors      DetectDoors
// each timed under its name in Detections::timing_ms.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/frame.h"
#include "detect/depth_geometry.h"
#include "detect/detections.h"
#include "detect/door_detector.h"
#include "detect/hazard_memory.h"
#include "detect/drop_off_detector.h"
#include "detect/floor_frame.h"
#include "detect/line_detector.h"
#include "detect/stairs_detector.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

struct HazardOptions {
  bool drop_offs = true;
  bool stairs = true;
  bool doors = true;
  // Ridge lines are computed when a stage that uses them is on (the seed's
  // drop-off "lines" variant, the stairs "lines"/"both" methods).
  RidgeLineOptions lines;
  DepthDiscontinuityOptions depth_discontinuity;
  DropOffOptions drop_off;
  // Frames without a floor plane: the pipeline still runs the drop-off and
  // stairs stages on the last plane found, for up to this long (the
  // camera is rigidly mounted, so the floor the chair stands on is where it
  // was; at a drop-off's edge that floor has left the view and only the floor
  // below is seen, which the plane's reference-height gate rightly refuses;
  // stopped 1 m before stairs no floor is in view at all). Seconds, counted
  // in frames of the source's nominal rate; 0 = off.
  double held_floor_max_s = 5.0;
  // Drop-offs and stairs only on a confirmed floor: a plane that is itself
  // well supported (GroundPlaneOptions::weak_support_forward_extent_m), or
  // whose inliers span at least confirmed_floor_min_width_m across (the
  // floor a chair drives on is wider than the chair: 0.7 m), or one
  // admitted while a well-supported reference plane exists (the reference
  // gates then hold it to that floor), or one followed from a confirmed
  // plane by the previous-plane prior (at an edge approached obliquely the
  // strip in view narrows below the chair's width). Without one there is no floor to
  // measure a drop from: a stereo pair on an untextured floor fits the one
  // textured horizontal surface in view (a box top, 0.3 m up, 0.4 m wide),
  // and every lip found on it is false. A Kinect 1.6 m from a drop sees a
  // floor strip only 0.6 m deep but 1.2 m wide. The ground mask and the
  // obstacles still use the plane.
  bool confirmed_floor_only = true;
  double confirmed_floor_min_width_m = 0.8;
  StairsOptions stairs_up;
  DoorOptions door;
  // A door whose midpoint lies within door_on_hazard_m of a drop-off's or
  // stairs' edge found in the same frame (parallel within 20 deg) is that
  // hazard's opening (stairs or a drop set in a wall opening): dropped.
  // 0 = off.
  double door_on_hazard_m = 0.30;
  // Drop-offs and stairs measured in earlier frames, reported while this
  // frame's depth still shows them (detect/hazard_memory.h; run by the
  // pipeline after these stages, with the ego-motion).
  HazardMemoryOptions memory;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, HazardOptions* options, core::OptionRegistry* registry);

// HazardOptions::door_on_hazard_m: removes from `doors` each door whose
// midpoint lies within max_m (horizontal) of one of `edges` (drop-off and
// stairs edges of the same frame) and runs parallel to it within 20 deg.
void DropDoorsOnHazardEdges(const std::vector<Segment3>& edges, double max_m, std::vector<Door>* doors);

struct HazardStageInput {
  const core::Frame* frame = nullptr;
  cv::Mat depth_m;            // the depth the stages use (CV_32F)
  cv::Mat points_in_floor;    // CV_32FC3
  cv::Mat ground_mask;        // CV_8U
  const RayTable* rays = nullptr;
  const FloorFrame* floor = nullptr;
  double depth_noise_per_m = 0.0;  // k of sigma_z = k z^2 (core::DepthModel::DepthNoisePerM)
  cv::Mat color_on_depth;     // CV_8UC3 on the depth grid; empty = computed here when needed
  // After the lines, drop-offs, stairs and doors run side by side on the TBB
  // pool (they share only the lines); the results are the same as one after
  // the other (PipelineOptions::concurrent_stages).
  bool concurrent = false;
};

struct HazardIntermediates {
  RidgeLineResult ridge;
  cv::Mat discontinuity;                       // CV_8U
  std::vector<LineSegment2> discontinuity_lines;
  DropOffResult drop_off;
  StairsResult stairs;
  DoorResult doors;
};

// Fills detections->drop_offs, stairs_up, doors and timing_ms.
void RunHazardStages(const HazardStageInput& input, const HazardOptions& options, Detections* detections,
                     HazardIntermediates* intermediates);

}  // namespace wheelsight::detect
