// Ground plane estimation: RANSAC on depth points (3-point hypotheses, an
// up-direction constraint so walls are never taken, early exit at a
// consensus threshold, least-squares refinement on the inliers) and
// v-disparity with a Hough line for stereo (seed thesis, section 4.2.2).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "detect/depth_geometry.h"
#include "detect/detections.h"

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

struct RansacOptions {
  // N points drawn at random from the subsampled cloud to score hypotheses
  // (the seed's step 1: "randomly select N points").
  int sample_points = 2000;
  // Hypothesis budget; adaptive termination usually stops far earlier.
  int max_iterations = 400;
  // Stop when the chance of having missed an all-floor triple falls below 1 - confidence.
  double confidence = 0.999;
  // Early exit as soon as a hypothesis explains this fraction of the sample
  // (the seed's "number of fitting points greater than a specified threshold").
  double early_exit_inlier_fraction = 0.60;
  // The strongest distinct hypotheses kept and refined in turn: the first
  // whose least-squares plane is still an admissible floor wins.
  int hypotheses_refined = 5;
  // Every other hypothesis draws its 2nd and 3rd points within this many grid
  // cells of the 1st (local sampling, NAPSAC, Torr et al. 2002); 0 = global only.
  int local_radius_cells = 10;
  // Seed of the hypothesis generator (combined with the frame index).
  uint64_t seed = 0x5eed;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, RansacOptions* options, core::OptionRegistry* registry);

struct VDisparityOptions {
  // Disparity bin width of the v-disparity image in pixels.
  double bin_px = 0.5;
  // Ignore disparities below this (far points; the floor line is ill-defined there).
  double min_disparity_px = 2.0;
  // Hough accumulator resolution: angle step in degrees and rho step in pixels.
  double hough_theta_step_deg = 0.5;
  double hough_rho_step_px = 1.0;
  // A pixel belongs to the floor line when its disparity is within this of the line.
  double line_tolerance_px = 1.0;
  // Cells of the v-disparity image below this count are treated as empty.
  int min_cell_count = 3;
  // Strongest Hough lines tried in turn until one yields an admissible floor.
  int max_lines_tried = 5;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, VDisparityOptions* options, core::OptionRegistry* registry);

enum class GroundPlaneMethod { kRansac, kVDisparity };
const char* ToString(GroundPlaneMethod method);
GroundPlaneMethod GroundPlaneMethodFromString(const std::string& name, const std::string& where);

struct GroundPlaneOptions {
  GroundPlaneMethod method = GroundPlaneMethod::kRansac;
  // Subsampling grid of the depth image (every n-th pixel in u and v): keeps
  // the fit O(pixels / n^2); 4 gives 19200 candidates at 640x480.
  int grid_stride_px = 4;
  // Depth range of the points used for the fit (Kinect v1 works from ~0.5 m;
  // far points are noisy: sigma_z ~ 1.4e-3 z^2, Khoshelham & Elberink 2012).
  double min_depth_m = 0.3;
  double max_depth_m = 5.0;
  // Inlier distance to the plane; ~3x the floor-height noise of a Kinect at 4 m.
  double inlier_threshold_m = 0.02;
  // Up-direction constraint (walls are large planes too; seed 4.2.2).
  // With the accelerometer's gravity: maximum angle between the plane normal
  // and "up": the chair stands on a level floor or an accessible ramp (at
  // most 1:12, 4.8 deg; ADA 2010 405.2) and the mount vibrates by about a
  // degree. 12 deg let a stereo pair on untextured floors (no floor depth,
  // only mismatches) report planes 10 deg off (pitch p95 15 deg on those
  // training worlds; 6 deg: 1.5-5 deg, the textured ones unchanged). Checked
  // under every prior: a plane followed from frame to frame (each within
  // max_tilt_from_previous_deg of the last) must not drift off gravity (a
  // stereo pair on an untextured floor walked a wrong plane 18 deg away).
  double max_tilt_from_gravity_deg = 6.0;
  // With a plane from the previous frame: maximum change of the normal and of
  // the camera height between frames (a wheelchair at 30 fps moves little).
  double max_tilt_from_previous_deg = 8.0;
  double max_height_change_from_previous_m = 0.15;
  // A previous plane older than this (s) is not used as a prior; counted in
  // frames of the source's nominal rate (5 at 30 Hz).
  double max_prior_age_s = 0.17;
  // Reference camera height: the camera sits at a fixed height above the
  // floor under the wheels (ramps included), so a plane much lower than the
  // height of the last well-supported floor is the lower floor beyond a
  // drop-off (the demo's 40 cm drop: once the near floor leaves the view the
  // lower floor is the largest plane), not the floor we stand on. Gate on
  // the reference height; 0.05 m is below the suite's smallest drop-off
  // (0.12 m) and above the plane noise of a thin floor strip. The reference expires after
  // max_reference_age_s without any plane.
  double max_height_change_from_reference_m = 0.05;
  double max_reference_age_s = 10.0;
  // The reference is a whole plane (normal and height of the floor under
  // the chair in the camera frame, fixed by the rigid mount; on a ramp the
  // chair tilts with the floor it stands on, so it stays the same): a plane
  // whose normal is more than this from the reference's is not admissible.
  // Without it the previous-plane prior lets the plane walk, a few degrees a
  // frame, onto a tilted plane bridging the near floor and the lower floor
  // beyond a curb, then onto the lower floor itself. 1 deg: above the plane
  // noise of a 1 m floor strip (< 0.1 deg on the suite), below the bridging
  // planes (3-12 deg at the curb; 1.5 deg over the floor and the foot of the
  // 5 deg ramp, which a 2 deg gate lets through). docs/detect.md, "The
  // reference plane", has the figures.
  double max_tilt_from_reference_deg = 1.0;
  // The reference follows well-supported planes (inliers spanning at least
  // weak_support_forward_extent_m ahead) that lie within
  // reference_update_max_tilt_deg and reference_update_max_height_m of it,
  // slowly: exponential average with this weight per frame (0: fixed at the
  // first well-supported plane), so no sequence of small steps can walk it
  // onto another plane (a faster rate with wider gates walks it onto a
  // bridging plane at a curb: docs/detect.md, "The reference plane").
  double reference_update_rate = 0.02;
  double reference_update_max_tilt_deg = 0.5;
  double reference_update_max_height_m = 0.01;
  // The reference plane itself is scored as a hypothesis in every frame
  // (with the previous plane), and where its refinement fails (a 5 deg ramp
  // filling the view: the least-squares plane of the band is the ramp's)
  // it is kept as it is when at least min_inliers points support it: the
  // floor under the chair has not moved, and the pixels within the band
  // (the ramp's foot) are ground.
  bool keep_reference_plane = true;
  // Weak support: when the floor inliers confirmed by their local normal
  // span less than this ahead (5th to 95th percentile of their forward
  // coordinate), the plane's tilt is set by a few depth quantisation steps
  // (Kinect v1 at 1.3 m: ~5 mm per 1/8 px of disparity, so a 0.25 m strip
  // tilts by up to ~4 deg, measured on the demo); the normal is then taken
  // from the previous plane (not gravity: ramps, accelerometer error) and
  // only the offset fitted (median). 0 = off.
  double weak_support_forward_extent_m = 1.0;
  // Without any prior: the camera-down assumption of a wheelchair mount,
  // the plane's implied pitch (negative = looking down) and roll ranges.
  double min_pitch_deg = -75.0;
  double max_pitch_deg = 15.0;
  double max_abs_roll_deg = 20.0;
  // Camera height range of a wheelchair mount (table tops under a low camera are rejected).
  double min_camera_height_m = 0.25;
  double max_camera_height_m = 2.5;
  // Minimum support: fraction of the valid grid points and absolute count.
  // A frame whose best admissible plane has less reports no plane.
  double min_inlier_fraction = 0.04;
  int min_inliers = 150;
  // Least-squares (PCA) re-fits on the inliers of the grid, each with a fresh
  // inlier set (>= 1: a hypothesis must survive its own least-squares fit).
  int refine_iterations = 2;
  // Then re-fits with the band tightened to tighten_sigmas x the inliers' rms
  // distance (not below min_inlier_threshold_m): wall bases pull less.
  int tighten_iterations = 2;
  double tighten_sigmas = 2.5;
  double min_inlier_threshold_m = 0.004;
  // A point supports a plane only if its local normal (grid neighbours) is
  // within this angle of the plane's; computed for points nearer than
  // normal_check_max_depth_m (farther, Kinect noise swamps the normal), 0 = off.
  // Keeps slanted planes through wall-floor corners from collecting both.
  double max_normal_deviation_deg = 30.0;
  double normal_check_max_depth_m = 3.0;
  // Without a gravity or previous-plane prior: reject a plane when more than
  // this ratio of points lie more than below_distance_m below it than on it
  // (a slanted plane through a wall-floor corner has the wall behind it;
  // only a drop-off puts much below the real floor). 0 = off.
  double max_below_to_inlier_ratio = 1.0;
  double below_distance_m = 0.06;
  RansacOptions ransac;
  VDisparityOptions v_disparity;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, GroundPlaneOptions* options, core::OptionRegistry* registry);

// What the pipeline knows before looking at the frame.
struct PlanePrior {
  std::optional<Eigen::Vector3d> up_from_gravity_in_cam;  // unit, pointing up
  std::optional<GroundPlane> previous;                    // the last frame's plane
  std::optional<double> reference_height_m;               // last well-supported camera height
  std::optional<Eigen::Vector3d> reference_normal_in_cam; // and floor normal (unit, up)
};


struct GroundPlaneResult {
  std::optional<GroundPlane> plane;
  std::string prior_used;      // "previous", "gravity", "mount" ("reference" when the reference plane was kept as is)
  int valid_points = 0;        // grid points with depth in range
  int iterations = 0;          // hypotheses drawn
  double inlier_rms_m = 0.0;   // rms distance of the final inliers
  double forward_extent_m = 0.0;  // 5th-95th percentile span of the inliers ahead
  double lateral_extent_m = 0.0;  // and across (on the plane, square to ahead)
  bool normal_from_prior = false; // weak support: normal taken from the prior
  bool reference_kept = false;    // the reference plane reported as it is (keep_reference_plane)
  std::string failure;         // why no plane, when none
};

// Updates the reference (PlanePrior::reference_height_m / reference_normal_in_cam)
// with a frame's result: set by the first well-supported plane (before it,
// the height of the first plane of any support), then an exponential average
// (GroundPlaneOptions::reference_update_rate) of the well-supported planes.
// Returns true when the result was well supported.
bool UpdatePlaneReference(const GroundPlaneResult& result, const GroundPlaneOptions& options,
                          std::optional<double>* reference_height_m,
                          std::optional<Eigen::Vector3d>* reference_normal_in_cam);

// Fills camera height, pitch and roll of a plane from its normal and offset
// (normal pointing up towards the camera, offset = camera height).
void SetPlaneAngles(GroundPlane* plane);
// Up direction in the camera frame for a camera pitched by pitch_deg (negative
// = down) and rolled by roll_deg (positive = clockwise seen from behind).
Eigen::Vector3d UpInCamFromPitchRoll(double pitch_deg, double roll_deg);

// RANSAC on the depth image (CV_32F metres, 0 = none); `rays` matches its grid.
GroundPlaneResult EstimateGroundPlaneRansac(const cv::Mat& depth_m, const RayTable& rays,
                                            const PlanePrior& prior, int64_t frame_index,
                                            const GroundPlaneOptions& options);

// v-disparity (stereo): floor line by a Hough transform on the v-disparity
// image, floor pixels near it, then a least-squares plane on their depth
// points with the same admissibility checks as RANSAC.
GroundPlaneResult EstimateGroundPlaneVDisparity(const cv::Mat& disparity_px, const cv::Mat& depth_m,
                                                const RayTable& rays, const PlanePrior& prior,
                                                const GroundPlaneOptions& options);

namespace internal {
// EstimateGroundPlaneRansac's list of the strongest distinct plane
// hypotheses, strongest (most inliers) first, at most `capacity`; planes
// within 2 deg and 5 cm of each other are similar. Ties keep the earlier.
class StrongestPlanes {
 public:
  struct Hypothesis {
    int count;  // inliers
    Plane3 plane;
  };
  explicit StrongestPlanes(size_t capacity) : capacity_(capacity) {}
  // Adds a plane unless a similar one is listed (the prior planes).
  void AddUnlessSimilar(int count, const Plane3& plane);
  // Adds a plane that beats the weakest of a full list and every similar
  // one (which it replaces); returns whether it was added.
  bool Add(int count, const Plane3& plane);
  const std::vector<Hypothesis>& hypotheses() const { return top_; }

 private:
  static bool Distinct(const Plane3& a, const Plane3& b);
  void Insert(int count, const Plane3& plane);  // at its rank; the weakest drops beyond capacity
  size_t capacity_;
  std::vector<Hypothesis> top_;
};
}  // namespace internal

}  // namespace wheelsight::detect
