// Ground classification on the depth grid (seed thesis 4.2.4, 4.3.2):
// distance-to-plane labelling with a local slope test, morphology (opening
// 5x5 then closing 3x3, the seed's Kinect variant), region refinement by
// watershed segmentation with the seed's 20% rule (its stereo variant) or by
// the seed's HSV K-means (the baseline), and Manduchi et al.'s cone test on
// the boundary of the mask (theta_max 40 deg, H_min 20 mm, H_max 100 mm).
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "detect/detections.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

enum class RegionRefinement { kNone, kWatershed, kKMeans };

struct WatershedOptions {
  // Canny thresholds on the grey image (the seed runs watershed on Canny edges, Fig. 5.8).
  double canny_low = 40.0;
  double canny_high = 120.0;
  // Markers: pixels at least this far (px) from any edge, one marker per connected blob.
  double marker_min_edge_distance_px = 4.0;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, WatershedOptions* options, core::OptionRegistry* registry);

struct KMeansOptions {
  // Soquet et al.'s quantisation (seed 4.2.4): 30 hue x 8 saturation x 8
  // value bins, the lowest saturation bin kept as 8 grey bins.
  int hue_bins = 30;
  int saturation_bins = 8;
  int value_bins = 8;
  // Upper bound on K and the distance (in bin units) below which no further centroid is added (Th_max).
  int max_clusters = 12;
  double min_centroid_distance = 3.0;
  int max_iterations = 20;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, KMeansOptions* options, core::OptionRegistry* registry);

struct ManduchiOptions {
  // Manduchi et al. 2005 as used by the seed (4.3.2): two points are
  // compatible (an obstacle) when their height difference is in
  // [h_min_m, h_max_m] and the segment between them rises more than theta_max.
  double theta_max_deg = 40.0;
  double h_min_m = 0.020;
  double h_max_m = 0.100;
  // Only mask pixels this close (px) to its boundary are tested (the seed's simplification).
  int band_px = 8;
  // Scan every n-th row and column of each projected cone (speed).
  int scan_stride_px = 2;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, ManduchiOptions* options, core::OptionRegistry* registry);

struct GroundClassifierOptions {
  // Height band of ground pixels: |height| <= max(height_threshold_m,
  // noise_sigmas * sigma_h), with the height noise of a depth reading
  // sigma_h = k z^2 |dh/dz|, k = GroundClassifierInput::depth_noise_per_m
  // (the source's core::DepthModel::DepthNoisePerM).
  double height_threshold_m = 0.02;
  double noise_sigmas = 3.0;
  // Local slope test (a short-range cone test on every candidate): compare
  // with the pixel `slope_probe_m` higher in the image's metric scale; reject
  // when the rise exceeds slope_min_rise_m at more than max_slope_deg.
  // Removes the band where a wall meets the floor, which opening keeps.
  bool slope_test = true;
  double slope_probe_m = 0.03;
  double max_slope_deg = 40.0;        // Manduchi's theta_max
  double slope_min_rise_m = 0.008;
  // ... except for pixels within max(slope_keep_height_m, the noise band's
  // noise_sigmas sigma_h) of the plane: the floor in front of a wall or a
  // door has the wall above it, and rejecting it removes a band 3 cm deep
  // (in the image's metric scale) before every wall base. 0 = off (every
  // candidate is tested; the stereo default: its median-smoothed wall bases
  // read as floor to within a few mm). Both effects are measured in
  // docs/detect.md, "Ground classification changes".
  double slope_keep_height_m = 0.004;
  // Morphology: opening then closing (the seed's Kinect variant, 5x5 and 3x3).
  bool morphology = true;
  int open_size_px = 5;
  int close_size_px = 3;
  // The opening's erosion treats pixels without depth as "don't know" (not
  // as non-ground): where the floor's readings thin out (the simulated
  // Kinect's floor fades out at 3-4 m in scattered dots) a plain opening
  // erases every dot, floor the sensor did read (docs/detect.md, "Ground
  // classification changes"). Islands of candidates bordered only by holes
  // survive; islands bordered by depth that failed the height test still go.
  bool opening_ignores_holes = true;
  // Stereo edge fattening: a window matcher gives the untextured pixels next
  // to a textured surface that surface's disparity (foreground fattening,
  // Scharstein & Szeliski 2002), so the base of a white wall reads as floor:
  // in an untextured corridor, most of the false ground the thesis protocol
  // counts (docs/detect.md, "Ground classification changes"). A ground pixel
  // is dropped when its own texture_window_px window of the grey image has a
  // standard deviation below min_texture_std (grey levels; the sensor's noise
  // on a blank wall is 1-2 DN) and it lies within fattening_px of a pixel
  // without a disparity (half the Triclops 11 px stereo mask, + 1). Needs
  // GroundClassifierInput::grey and ::measured; off when either is empty.
  bool untextured_edge_test = false;
  int fattening_px = 6;
  int texture_window_px = 5;
  double min_texture_std = 2.0;
  // ... except near holes the floor encloses: on a floor of sparse texture
  // (coarse flecks, tiles with grout, planks) the matcher finds the floor
  // only around its texture, and the untextured rims of those islands are
  // floor read at the floor's own disparity, not a wall base. A hole (a
  // connected region without disparity, 8-neighbours) is enclosed by floor
  // when at least floor_hole_ground_fraction of the measured pixels on its
  // border (4-neighbours) are ground candidates and it does not reach the
  // top of the image (blank walls leave the view there; the floor continues
  // below and beside it). The matcher's invalid band (whole columns without
  // a disparity at either side) is no hole. An untextured pixel whose only
  // holes within fattening_px are such holes is kept. 0 disables the
  // exemption (every hole counts, the test as it was).
  double floor_hole_ground_fraction = 0.9;
  // Region refinement on the colour image with the seed's rule: a region
  // with more than region_ground_fraction ground pixels becomes ground.
  RegionRefinement refinement = RegionRefinement::kNone;
  double region_ground_fraction = 0.20;
  WatershedOptions watershed;
  KMeansOptions kmeans;
  // Manduchi's cone test on the boundary band of the mask.
  bool manduchi = false;
  ManduchiOptions manduchi_options;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, GroundClassifierOptions* options, core::OptionRegistry* registry);

struct GroundClassifierInput {
  cv::Mat depth_m;          // CV_32F, the depth grid
  cv::Mat points_in_floor;  // CV_32FC3 from ComputeFloorPoints, NaN = none
  cv::Mat color_bgr;        // CV_8UC3 on the depth grid (for refinement); may be empty
  cv::Mat grey;             // CV_8U on the depth grid (stereo: the left image); may be empty
  cv::Mat measured;         // CV_8U, != 0 where the sensor measured depth (stereo: raw disparity > 0); may be empty
  double fx = 525.0, fy = 525.0;  // depth camera focal lengths (px)
  double cx = 319.5;
  GroundPlane plane;
  // Depth noise k of sigma_z = k z^2 (1/m): core::DepthModel::DepthNoisePerM
  // of the frame's source; 0 = exact depth.
  double depth_noise_per_m = 0.0;
};

struct GroundClassifierResult {
  cv::Mat mask;            // CV_8U, 255 = ground
  cv::Mat candidates;      // after labelling and the slope test, before morphology
  int regions = 0;         // segments used by the refinement (0 when none)
  int manduchi_removed = 0;
  int untextured_edge_removed = 0;  // dropped by the edge-fattening test
};

GroundClassifierResult ClassifyGround(const GroundClassifierInput& input, const GroundClassifierOptions& options);

// Segmentations used by the refinement (exposed for tests): CV_32S labels
// 0..count-1 (watershed boundaries merged into a neighbour).
cv::Mat WatershedSegments(const cv::Mat& color_bgr, const WatershedOptions& options, int* count);
cv::Mat HsvKMeansSegments(const cv::Mat& color_bgr, const KMeansOptions& options, int* clusters, int* count);
// The edge-fattening test's rejection mask (CV_8U 255 = untextured pixel
// within fattening_px of an unmeasured pixel outside the holes the floor
// encloses). `ground` (CV_8U, may be empty) holds the ground candidates that
// decide which holes those are (floor_hole_ground_fraction); empty = every
// hole counts.
cv::Mat UntexturedEdgeMask(const cv::Mat& grey, const cv::Mat& measured, const GroundClassifierOptions& options,
                           const cv::Mat& ground = cv::Mat());
// Holes (CV_8U 255: unmeasured pixels) that the floor encloses: see
// GroundClassifierOptions::floor_hole_ground_fraction.
cv::Mat EnclosedFloorHoles(const cv::Mat& measured, const cv::Mat& ground, double min_ground_fraction);
// Regions with more than `fraction` of their pixels in `mask` become ground.
cv::Mat ApplyRegionRule(const cv::Mat& segments, int count, const cv::Mat& mask, double fraction);

}  // namespace wheelsight::detect
