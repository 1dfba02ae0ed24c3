// The hazard stages of the pipeline (issue 7), run after the obstacles:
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
#include "detect/drop_off_detector.h"
#include "detect/floor_frame.h"
#include "detect/line_detector.h"
#include "detect/stairs_detector.h"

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
  // stairs stages on the last plane found, for up to this many frames (the
  // camera is rigidly mounted, so the floor the chair stands on is where it
  // was; at a drop-off's edge that floor has left the view and only the floor
  // below is seen, which the plane's reference-height gate rightly refuses;
  // stopped 1 m before stairs no floor is in view at all). 150 = 5 s at 30
  // fps. 0 = off.
  int held_floor_max_frames = 150;
  StairsOptions stairs_up;
  DoorOptions door;
  bool Check(std::string* why) const;

  // Defaults per sensor. kinect_v1: no ridge lines (its seed variant used
  // depth only: "mask"), the frontier's floor is trusted to 3.3 m of depth
  // (the simulated Kinect's floor readings fade out at about 3.45 m at the
  // usual 20 degree pitch) and lips are extended by the 9x9 matcher's half
  // window (4 px). Stereo (bumblebee2): ridge lines on the left image.
  static HazardOptions ForSensor(const std::string& sensor);
};

struct HazardStageInput {
  const core::Frame* frame = nullptr;
  cv::Mat depth_m;            // the depth the stages use (CV_32F)
  cv::Mat points_in_floor;    // CV_32FC3
  cv::Mat ground_mask;        // CV_8U
  const RayTable* rays = nullptr;
  const FloorFrame* floor = nullptr;
  double depth_noise_per_m = 1.425e-3;  // sigma_z = k z^2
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
