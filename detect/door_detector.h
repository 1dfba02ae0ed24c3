// Open doors (seed thesis 4.3.5, 5.5.5, 5.6.4): nearly vertical Hough lines
// in the depth-discontinuity map, merged when close and parallel (the seed's
// Fig. 4.26), classed by which side is deeper (Type 1: the right side deeper,
// a left jamb; Type 2: the left side deeper, a right jamb), sorted and
// paired left to right (a Type 1 with the next Type 2), kept when the depth
// step at each jamb lies in [min_step_m, max_step_m] (the seed: 0.5-2 m).
// Added: the jambs are located in the floor frame (the near-side edge pixel,
// moved half a pixel onto the edge), both near sides must belong to one wall
// (similar distance), the jambs must stand on the floor and be tall enough,
// the width between them must be door-like; width and a `passable` flag
// (clear width >= passable_width_m) are reported.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "detect/depth_geometry.h"
#include "detect/detections.h"
#include "detect/door_memory.h"
#include "detect/floor_frame.h"
#include "detect/hazard_geometry.h"
#include "detect/line_detector.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

struct DoorOptions {
  // true: the wall-gap method (below, default); false: the seed's pairing of
  // Type 1 / Type 2 discontinuity lines only.
  bool geometric = true;
  // Wall-gap method: every column_step_px-th image column gives one point,
  // the median (x, z) of its floor-frame points between band_min_height_m and
  // band_max_height_m (above skirting boards and low furniture; the camera at
  // 0.9 m pitched down 20 deg sees little above 1 m far away).
  int column_step_px = 2;
  int min_band_points = 4;
  double band_min_height_m = 0.25;
  double band_max_height_m = 1.9;
  // Walls: sequential RANSAC lines through the column points (inlier
  // wall_inlier_m + wall_inlier_per_m * range), facing the camera (normal
  // within max_wall_view_angle_deg of the line of sight; a doorway in a side
  // wall seen at grazing incidence is left alone).
  double wall_inlier_m = 0.04;
  double wall_inlier_per_m = 0.01;
  int min_wall_columns = 12;
  int max_walls = 3;
  double max_wall_view_angle_deg = 65.0;
  // A gap: columns at least min_gap_depth_m behind the wall line (or with no
  // reading in the band), between wall columns on both sides; at least
  // min_deeper_fraction of its columns seen behind the wall, at least
  // min_side_columns on the wall on each side next to it.
  double min_gap_depth_m = 0.4;
  // A column with no reading in the band is seen behind the wall when its
  // farthest floor point (|height| <= floor_band_m) lies min_gap_depth_m
  // behind the wall line: the floor goes on through the doorway.
  double floor_band_m = 0.05;
  // A column with no reading in the band is also seen behind the wall when
  // no_return_opening (set from core::DepthModel: no return means "far", an
  // active sensor) and at least no_return_min_fraction of its pixels whose
  // rays meet the wall between the band's heights returned nothing: a
  // doorway onto a room beyond the sensor's range (the Kinect sees no floor
  // beyond about 3.5 m at a low mount) where a wall would have answered.
  bool no_return_opening = false;
  double no_return_min_fraction = 0.9;
  // ... and its floor reaches the wall: its farthest floor point at most
  // no_return_max_floor_gap_m short of the wall line (a stairwell or a drop
  // seen past a wall's end is silent too, but its floor ends at the edge).
  double no_return_max_floor_gap_m = 0.5;
  double min_deeper_fraction = 0.5;
  // A gap is no door when more than max_down_fraction of its deeper columns
  // see, behind the wall line, points more than below_floor_m under the
  // floor: the opening gives onto a lower level (stairs down set in a wall
  // opening, a drop), which the drop-off and stairs detectors report.
  double below_floor_m = 0.10;
  double max_down_fraction = 0.3;
  // ... and when more than max_up_fraction of them see step-high surfaces
  // (step_min_height_m up to the band) at the wall line or behind it, with
  // no floor reaching up_floor_through_m behind it: stairs up rising from
  // the wall line (a stairwell whose first riser is flush with the wall),
  // which the stairs detector reports. A doorway shows the floor going on.
  double step_min_height_m = 0.08;
  double up_floor_through_m = 0.10;
  double max_up_fraction = 0.5;
  int min_side_columns = 3;
  // The wall columns on either side of the gap reach at least this high (a
  // wall beside a doorway does; furniture tops end lower) or, where the
  // column's view (its highest ray at the wall's range) ends lower, to
  // within jamb_view_margin_m of the view's top.
  double min_jamb_top_m = 0.85;
  // A door whose one post lies out of the measured field (the image's edge
  // or a band the sensor does not measure): a wall's end with a post as
  // above, and the opening seen from it to the field's edge, at least
  // partial_min_width_m of it, the last column there seen behind the wall.
  // Reported with `partial` set: its width is the width seen, a lower bound.
  // Partial doors are judged only near (a post leaves the image as the
  // chair comes close; far off the whole doorway is in view), on walls
  // facing the camera within partial_max_view_angle_deg, and one whose
  // midpoint lies within partial_overlap_m of a whole door's segment is
  // that door's piece and dropped.
  bool partial = true;
  double partial_min_width_m = 0.35;
  double partial_max_distance_m = 3.0;
  double partial_max_view_angle_deg = 50.0;
  double partial_overlap_m = 0.30;
  double jamb_view_margin_m = 0.10;
  // ... judged over the wall columns within jamb_reach_m of the post along
  // the wall (and at least 2 min_side_columns of them): with the camera
  // pitched down, a post leans in the image (by up to about 0.3 m at 1.5 m
  // for a -35 deg pitch at the image's side), and the columns just beside
  // its foot look through the opening higher up.
  double jamb_reach_m = 0.4;
  // The wall beside a gap runs on from the post for at least
  // min_post_wall_m along the line (its wall columns, passing over columns
  // off the line, such as something in front of it or the wall turning at a
  // corner, up to the first column seen min_gap_depth_m behind the line), or
  // on out of the measured field: a wall beside a doorway does.
  // The legs of a table and of chairs standing in a row, or a pole, fit a
  // "wall" line by chance, the room's back wall seen between them as its
  // gaps, and each such "post" ends within centimetres.
  double min_post_wall_m = 0.15;
  // Edges: how far (pixels) a depth edge lies inside the opening because the
  // sensor's matcher fattens the foreground (stereo block matching: about
  // half its correlation window; 0 = none corrected).
  double edge_fattening_px = 0.0;
  // Line method (geometric = false):
  // Nearly vertical: within this angle of the image columns.
  double max_tilt_deg = 20.0;
  // Merging (Fig. 4.26): parallel within merge_angle_deg, perpendicular
  // distance below merge_distance_px, vertical gap below merge_gap_px.
  double merge_angle_deg = 6.0;
  double merge_distance_px = 8.0;
  double merge_gap_px = 40.0;
  // Side bands for the depth of each side: band_px columns starting offset_px from the line.
  int side_offset_px = 4;
  int side_band_px = 8;
  // ... the first side_band_px readings within side_reach_px of the offset
  // (crossing the band of no readings a Kinect leaves beside a jamb).
  int side_reach_px = 56;
  int sample_step_px = 4;
  // Share of samples that must agree on the type.
  double min_type_fraction = 0.6;
  // Depth step across a jamb (seed: 0.5-2 m).
  double min_step_m = 0.5;
  double max_step_m = 2.0;
  // Both jambs' near sides on one wall: horizontal distances within this.
  double max_wall_difference_m = 0.35;
  // Door-like widths and the wheelchair's clear-width minimum (a common
  // accessibility minimum, e.g. ADA 2010 404.2.3: 32 in = 0.815 m; 0.80 m in
  // many European codes).
  double min_width_m = 0.55;
  double max_width_m = 1.60;
  double passable_width_m = 0.80;
  // A jamb's visible part spans at least min_jamb_height_m and starts below
  // max_jamb_bottom_m (it stands on the floor) unless it leaves the image.
  double min_jamb_height_m = 0.20;
  double max_jamb_bottom_m = 1.20;
  double max_distance_m = 6.0;
  // A gap is judged only where the sensor's depth noise (sigma_z =
  // DoorInput::depth_noise_per_m * range^2) is at most this share of the
  // wall's inlier band (wall_inlier_m + wall_inlier_per_m * range): beyond,
  // a few noisy readings fall on any line by chance and "wall" and "gap"
  // cannot be told apart. Stereo (Bumblebee2, 0.25 px / (f B) = 4.2e-3 per m)
  // reaches that at 4.5 m; the Kinect (1.425e-3 per m) beyond 9 m.
  double max_noise_to_wall_band = 1.0;
  // Across frames (the pipeline's DoorMemory).
  DoorMemoryOptions memory;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, DoorOptions* options, core::OptionRegistry* registry);

struct DoorInput {
  cv::Mat depth_m;                                 // CV_32F
  cv::Mat points_in_floor;                         // CV_32FC3
  const RayTable* rays = nullptr;
  const FloorFrame* floor = nullptr;
  std::vector<LineSegment2> discontinuity_lines;   // Hough lines of the depth-discontinuity map
  // Depth noise k of sigma_z = k z^2 (1/m): the source's
  // core::DepthModel::DepthNoisePerM; 0 = exact depth.
  double depth_noise_per_m = 0.0;
};

struct DoorJamb {
  LineSegment2 line;            // merged image line (a = top)
  int type = 0;                 // 1: right side deeper; 2: left side deeper; 0: neither
  double near_depth_m = 0, far_depth_m = 0;
  Eigen::Vector2d edge_xz = Eigen::Vector2d::Zero();  // floor-frame x, z of the edge
  double bottom_m = 0, top_m = 0;                     // heights spanned
};

struct DoorResult {
  std::vector<Door> doors;
  std::vector<DoorJamb> jambs;  // every merged vertical line with its type
};

DoorResult DetectDoors(const DoorInput& input, const DoorOptions& options);

// The seed's Fig. 4.26 merging of near-vertical lines (exposed for tests).
std::vector<LineSegment2> MergeVerticalLines(const std::vector<LineSegment2>& lines, const DoorOptions& options);

}  // namespace wheelsight::detect
