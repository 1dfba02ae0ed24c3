// Drop-off detection: three detectors and their fusion.
//  - "lines" (the seed's stereo variant, 4.2.7 and 5.4.6): nearly horizontal
//    segments of the ridge line detector whose band above is much deeper
//    than the band below, with enough ground below (the seed's FP fix).
//  - "mask" (the seed's Kinect variant, 4.3.4): nearly horizontal Hough lines
//    on the boundary of the morphologically cleaned ground mask and in the
//    depth-discontinuity map, kept when the region below lies on the ground.
//    We add one test the seed lacked: the region above must lie below the
//    floor or return nothing (else every wall base would be a drop-off).
//  - "frontier" (geometric, neither had it): per image column, the far end
//    of a run of floor points where the next readings land below the floor
//    plane, or nothing returns although the floor should be visible there
//    (a negative obstacle). The lip points are fitted with lines in the
//    floor frame (RANSAC, explicit seed); the drop height is the median
//    depth of the floor points seen beyond.
// Fusion clusters the candidates (midpoint within fuse_distance_m, directions
// within fuse_angle_deg) and keeps a cluster with a frontier member or with
// members from at least min_sources_without_frontier detectors (or only one
// with a frontier member: require_frontier); geometry comes from the frontier
// when present.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "detect/depth_geometry.h"
#include "detect/detections.h"
#include "detect/floor_frame.h"
#include "detect/hazard_geometry.h"
#include "detect/line_detector.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

struct FrontierOptions {
  // Scan every n-th image column.
  int column_stride_px = 2;
  // Floor points: |height| <= max(ground_tolerance_m, noise_sigmas * sigma_h)
  // with sigma_h = depth_noise_per_m * z^2 * |up . ray| (the depth noise
  // carried along the viewing ray into height).
  double ground_tolerance_m = 0.03;
  double noise_sigmas = 3.0;
  // Beyond the lip: heights below -max(min_drop_m, noise_sigmas * sigma_h).
  // 0.05 m keeps a 0.10 m curb well clear of the Kinect's height noise at 4 m.
  double min_drop_m = 0.05;
  // A lip needs this many floor pixels below it in its column (holes of up
  // to max_hole_px inside the run are bridged).
  int min_ground_run_px = 8;
  int max_hole_px = 3;
  // The decision beyond the lip uses the median height of the first
  // beyond_samples readings within max_gap_px rows above it.
  int beyond_samples = 3;
  int max_gap_px = 60;
  // The floor ended at the last floor pixel (rather than leaving the
  // sensor's range) when, before the next reading, every row would have
  // shown the floor plane within floor_visible_max_depth_m of depth, or at
  // least no_return_min_rows of them did and returned nothing. A lip with no
  // reading beyond (no_return) needs the latter. 8 rows = the Kinect's 4-row
  // half window lost at an edge (lip_extension_px) plus 4 rows of evidence.
  bool no_return = true;
  double floor_visible_max_depth_m = 4.0;
  int no_return_min_rows = 8;
  // ... and, for a lip with no reading beyond, rows where even a surface
  // sloping down by no_return_ramp_deg would have been seen: the ray meets
  // the floor at least this much steeper than at the floor's range
  // (asin(camera height / floor_visible_max_depth_m)). 0 = off (default: the
  // first-reading rule below kept the suite's ramp out at a 3.3 m floor
  // range; 9 deg did too but cost the curb's lips beyond 2 m; the
  // structured-light preset, with the floor trusted to 4.0 m: 2.8).
  double no_return_ramp_deg = 0.0;
  // A lip line with no measured drop height (most of its points had no
  // reading beyond) must cross the line of sight to its midpoint at no less
  // than this angle: the silence past a line seen nearly along the view is
  // what a side wall at grazing incidence gives, its pattern fading as the
  // far floor's does. 0 = off (structured-light preset: 30; the true
  // drop-off edges of the random training worlds cross the view at >= 41 deg).
  double no_return_min_view_angle_deg = 0.0;
  // A lip with no reading beyond also needs the first reading farther up its
  // column (if any) below the floor: past a drop one sees a far wall's base
  // below the floor level; past a ramp down that the sensor loses at grazing
  // incidence, the wall's first visible reading is above it.
  bool no_return_first_reading_below = true;
  // Readings beyond a lip below the floor must look like what lies past a
  // real drop: a lower floor (level) or a far wall (rising), seen past the
  // lip's shadow. Two tests refuse the rest (beyond_shape = false: off):
  //  - descending: the first beyond_shape_samples readings (within
  //    max_gap_px rows) fall away from the lip steeper than
  //    beyond_max_descent_deg (Theil-Sen slope, the median of the pairwise
  //    slopes of height over horizontal distance, over >= 0.05 m: robust to
  //    the mixed reading at the lip's depth edge, which a least-squares
  //    slope was not);
  //  - hovering: farther up the column, beyond_hover_min_run consecutive
  //    readings on or above the floor level (h >= -max(min_drop_m, 3 sigma))
  //    lie nearer than the readings beyond by beyond_hover_margin_m yet
  //    farther than the lip: a surface over the supposed void.
  // A continuous surface rising from the floor that the matcher got wrong
  // (stereo one period off on a ramp's repetitive anti-slip dots: a smooth
  // surface sinking along the viewing rays, mixed with true ramp readings
  // above the floor) fails one or the other; a lower floor seen past a drop
  // passes both. Default off (on in the passive-stereo preset, detect/presets.h).
  // beyond_shape_seed_variants: the seed's "lines" and "mask" variants apply
  // the same test to each sample they pass (off: it clears the ramp but loses
  // most real drops, docs/hazards.md "Stereo on the ramp: the beyond-shape
  // test"; stereo requires a frontier member instead,
  // DropOffOptions::require_frontier).
  bool beyond_shape = false;
  bool beyond_shape_seed_variants = false;
  int beyond_shape_samples = 6;
  double beyond_max_descent_deg = 10.0;
  int beyond_hover_min_run = 3;
  double beyond_hover_margin_m = 0.3;
  // The descent test starts this many rows past the first reading beyond the
  // lip: a window matcher's window straddling the lip blends the two levels
  // (a smear over about half its window, Scharstein & Szeliski 2002), so a
  // real drop's first readings descend steeply onto the lower floor and only
  // the readings past the smear are level; the matcher's sinking surface on
  // a ramp keeps descending past it. 0 = from the first reading.
  int beyond_skip_px = 0;
  // A floor run that starts at the image's bottom row may be shorter than
  // min_ground_run_px, and a column whose first reading lies below the floor
  // gives a lip at the bottom row's floor point (the chair stands at the
  // edge and the floor before it has left the view).
  bool truncated_lips = true;
  // The lips at the bottom row's floor point are a bound (the edge lies at or
  // before them), not the edge: with truncated_lips_alone they are fitted
  // only in a frame where the measured lips give no line. Fitted with the
  // measured lips of an oblique edge whose near part has left the view they
  // turn its line towards the image's bottom row.
  bool truncated_lips_alone = true;
  // ... and a measured line runs on over the bottom-row columns whose
  // bearing it crosses at or before their bound (contiguous, gaps <= 0.3 m
  // along it): the edge's part below the view. The reported distance (the
  // segment's nearest point) is then the edge's, as the truth's is.
  bool truncated_lips_extend = true;
  // Lower levels: past a drop-off of measured height >= lower_level_min_drop_m
  // (heights within lower_level_merge_m are one level), the lower level's
  // floor runs are scanned as the floor's are; a run at least
  // lower_level_min_run_m long (a landing; a stair's tread is 0.25-0.35 m)
  // ending in readings at least lower_level_min_drop_m farther below gives a
  // drop-off beyond the first (a landing's own edge). Only lips with readings
  // beyond count there.
  bool lower_levels = true;
  double lower_level_min_drop_m = 0.10;
  double lower_level_merge_m = 0.05;
  double lower_level_min_run_m = 0.40;
  // Appearance lip: when the readings beyond lie well below the floor
  // (median < -max(appearance_min_drop_m, noise_sigmas * sigma_h)) and far
  // beyond (>= appearance_min_beyond_m past the lip), but the floor may have
  // left the sensor's range before them (the simulated Kinect sees no floor
  // beyond ~3.45 m of depth), the lip is where the floor's colour ends: along
  // the column, the first of appearance_rows consecutive rows (sampled where
  // their rays meet the floor plane, a appearance_half_width_px * 2 + 1 wide
  // mean) whose colour differs from the median of the appearance_model_rows
  // floor pixels below by more than max(appearance_min_delta,
  // appearance_sigmas * their robust spread, 1.4826 x the median distance to
  // that median: a textured floor's flecks and grout lines are outliers).
  // Needs DropOffInput::color_bgr.
  bool appearance = true;
  double appearance_min_drop_m = 0.10;
  double appearance_min_beyond_m = 0.5;
  int appearance_rows = 4;
  int appearance_half_width_px = 3;
  int appearance_model_rows = 12;
  double appearance_min_delta = 30.0;   // BGR distance, 8-bit units
  double appearance_sigmas = 3.0;
  // Bracketed lip: when the floor may have left the sensor's range before
  // the next reading (the gap is not known to be floor-free) but that
  // reading lies below the floor, the lip is still bracketed by geometry.
  // The ray to a reading below the floor crosses the floor's level where
  // there is no floor (had the floor gone on, the ray would have ended
  // there), so the edge lies between the last floor pixel and that
  // crossing. When the two are at most bracket_max_m apart (horizontal) the
  // lip is taken as in a closed gap (extended by lip_extension_px, never
  // past the crossing). Past a drop the first reading beyond is the lower
  // level's nearest visible point, whose ray grazes the edge, so the
  // bracket is narrow at any range the sensor reads the lower level at;
  // a floor that faded out well before its edge gives a wide one (then
  // the appearance lip decides). 0 = off (structured-light preset: 0.3).
  double bracket_max_m = 0.0;
  // A depth sensor that loses readings next to a depth edge (the Kinect's
  // 9x9 correlation window: about half a window) ends the floor run early;
  // when no reading follows the last floor pixel for this many rows, the lip
  // is put that many rows on, where its ray meets the floor plane. 0 = off.
  int lip_extension_px = 0;
  // Lip points farther than this (horizontal) are ignored.
  double max_distance_m = 6.0;
  // Line fit of the lip points in the floor's (x, z): inlier band
  // fit_inlier_m + fit_inlier_per_m * distance, support, length, count.
  double fit_inlier_m = 0.03;
  double fit_inlier_per_m = 0.01;
  int min_support = 12;
  // Inliers per scanned column over the line's column span: a real lip is
  // found in most columns it crosses, a chance alignment of noise is not.
  double min_column_density = 0.5;
  double min_length_m = 0.25;
  int max_lines = 3;
  int ransac_iterations = 150;
  uint64_t seed = 7;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, FrontierOptions* options, core::OptionRegistry* registry);

struct SeedLineDropOptions {
  // Nearly horizontal: within this angle of the image rows.
  double max_slope_deg = 20.0;
  // Bands above and below the line (rows) and their offset from it.
  int band_px = 8;
  int offset_px = 3;
  // "Depth above much greater than below": above >= below * depth_ratio and
  // above - below >= min_depth_jump_m (medians over the bands).
  double depth_ratio = 1.08;
  double min_depth_jump_m = 0.20;
  // Share of the line's samples that must show the jump.
  double min_jump_fraction = 0.6;
  // The seed's FP fix: share of ground-mask pixels in the band below.
  double min_ground_fraction = 0.6;
  int sample_step_px = 4;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, SeedLineDropOptions* options, core::OptionRegistry* registry);

struct SeedMaskDropOptions {
  double max_slope_deg = 20.0;
  int band_px = 8;
  int offset_px = 3;
  // Mean height of the band below must be within this of the floor.
  double max_below_height_m = 0.04;
  // Our addition: the band above must lie below the floor by min_drop_m or
  // return nothing, on at least this share of the samples.
  bool require_drop_above = true;
  double min_drop_m = 0.05;
  double min_drop_fraction = 0.6;
  int sample_step_px = 4;
  // Canny + Hough on the ground mask's boundary (the seed's Fig. 5.26 c, d).
  HoughOptions hough{1.0, 1.0, 25, 30.0, 6.0};
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, SeedMaskDropOptions* options, core::OptionRegistry* registry);

struct DropOffOptions {
  bool frontier = true;
  bool lines = true;   // needs ridge lines in the input
  bool mask = true;
  FrontierOptions frontier_options;
  SeedLineDropOptions lines_options;
  SeedMaskDropOptions mask_options;
  // Fusion (see the file comment).
  double fuse_distance_m = 0.35;
  double fuse_angle_deg = 20.0;
  int min_sources_without_frontier = 2;
  // Keep only clusters with a frontier member (min_sources_without_frontier
  // then does not apply). The seed's variants both judge the jump in the
  // same depth map, so their agreement is no independent evidence where that
  // depth is wrong (stereo one period off on a ramp's repetitive anti-slip
  // dots: 35% of its frames); only the frontier checks that the readings
  // beyond look like what lies past a drop (FrontierOptions::beyond_shape).
  // Default off (the seed's fusion); on in the passive-stereo preset (detect/presets.h).
  bool require_frontier = false;
  // Reported drop-offs only this close (horizontal, m): far lips carry the
  // sensor's large depth error (stereo at 7 m) and the scoring stops at 4 m.
  double max_distance_m = 4.5;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, DropOffOptions* options, core::OptionRegistry* registry);

struct DropOffInput {
  cv::Mat depth_m;                 // CV_32F on the depth grid, 0 = none
  cv::Mat points_in_floor;         // CV_32FC3, NaN = none
  cv::Mat ground_mask;             // CV_8U, 255 = ground
  const RayTable* rays = nullptr;
  const FloorFrame* floor = nullptr;
  // Depth noise k of sigma_z = k z^2 (1/m): the source's
  // core::DepthModel::DepthNoisePerM; 0 = exact depth.
  double depth_noise_per_m = 0.0;
  // Colour for the frontier's appearance lip (may be empty): BGR image on
  // color_camera's grid and the depth camera's pose in it.
  cv::Mat color_bgr;
  core::PinholeCamera color_camera;
  core::Rigid3d color_from_depth = core::Rigid3d::Identity();
  std::vector<LineSegment2> ridge_lines;          // for "lines" (may be empty)
  std::vector<LineSegment2> discontinuity_lines;  // for "mask" (may be empty)
};

struct DropOffResult {
  std::vector<DropOff> drop_offs;               // fused
  std::vector<DropOff> frontier, lines, mask;   // each detector's candidates
  std::vector<cv::Point> lip_pixels;            // frontier lip pixels (diagnostics, overlays)
};

DropOffResult DetectDropOffs(const DropOffInput& input, const DropOffOptions& options);

}  // namespace wheelsight::detect
