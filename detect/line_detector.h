// Straight-line extraction (seed thesis 4.2.6): the standard-deviation ridge
// line detector (Hidayat & Green 2009, "Real-time texture boundary detection
// from ridges in the standard deviation space", seed eq. 4.9)
//   b_k(I) = r_k(g_k(s_k(I))) - ||g_k(s_k(I))||
// on the CIELAB image, binarised, thinned to one-pixel edges (Zhang-Suen,
// opencv-contrib ximgproc, the 8-neighbour rule of the seed's Fig. 4.14),
// short edges removed by their traversal length, then probabilistic Hough
// segments; and the baseline the seed compared it with, Canny + Hough.
// Also the depth-discontinuity map of the seed's Kinect variant (4.3.4,
// Fig. 5.26 e) and its Hough lines, used by the drop-off and door detectors.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace wheelsight::core {
class OptionRegistry;
}  // namespace wheelsight::core

namespace wheelsight::detect {

// An image segment in pixels of the grid it was found on.
struct LineSegment2 {
  cv::Point2f a, b;
  double LengthPx() const;
  // Angle of the segment to the image rows, degrees in [0, 90] (0 = horizontal).
  double AngleToHorizontalDeg() const;
};

struct HoughOptions {
  // cv::HoughLinesP resolution: 1 px, 1 degree.
  double rho_px = 1.0;
  double theta_deg = 1.0;
  // Accumulator votes needed (pixels on the line), minimum segment length and
  // the largest gap bridged within one segment (pixels of the full-size grid).
  int votes = 30;
  double min_length_px = 30.0;
  double max_gap_px = 5.0;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, HoughOptions* options, core::OptionRegistry* registry);

struct RidgeLineOptions {
  // Scale k of the detector (Hidayat & Green's k; the seed's Fig. 4.13 uses
  // k = 8): the standard deviation window is k x k, the gradient and ridge
  // probes are k/2 pixels apart. On the working (possibly downsampled) grid.
  int scale_k = 6;
  // Work on the image shrunk by this factor (the seed ran at 320x240; 2
  // halves a 640x480 frame), segments scaled back to the input grid.
  int downsample = 2;
  // Binarisation of the boundary image b_k (CIELAB units, like s_k).
  double boundary_threshold = 1.5;
  // Edges (8-connected skeleton components) with fewer pixels than this are
  // removed ("edges with short lengths were removed"), working-grid pixels.
  int min_edge_length_px = 15;
  HoughOptions hough;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, RidgeLineOptions* options, core::OptionRegistry* registry);

struct CannyLineOptions {
  // The baseline: cv::Canny on the grey image (3x3 Sobel, L1 gradient),
  // then the same Hough step; the seed's watershed thresholds (40/120).
  double low = 40.0;
  double high = 120.0;
  // Gaussian pre-blur sigma in pixels (0 = none).
  double blur_sigma_px = 1.0;
  HoughOptions hough;
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, CannyLineOptions* options, core::OptionRegistry* registry);

struct RidgeLineResult {
  std::vector<LineSegment2> segments;   // on the input grid
  // Stages on the working grid (diagnostics, tests, the report):
  cv::Mat stddev;        // CV_32F s_k
  cv::Mat boundary;      // CV_32F b_k
  cv::Mat edges;         // CV_8U binarised, thinned, short edges removed
  int edges_removed = 0; // skeleton components dropped as short
};

// `image`: CV_8UC3 BGR or CV_8U grey. Pixels masked out by `valid` (CV_8U,
// 0 = no image there, may be empty) produce no edges.
RidgeLineResult DetectRidgeLines(const cv::Mat& image, const RidgeLineOptions& options,
                                 const cv::Mat& valid = cv::Mat());

struct CannyLineResult {
  std::vector<LineSegment2> segments;
  cv::Mat edges;  // CV_8U Canny edges
};
CannyLineResult DetectCannyLines(const cv::Mat& image, const CannyLineOptions& options,
                                 const cv::Mat& valid = cv::Mat());

// The pieces, exposed for tests.
// Local standard deviation over a k x k window, summed over the channels as
// sqrt(sum_c var_c) (CIELAB for colour input).
cv::Mat LocalStdDev(const cv::Mat& image_float, int k);
// b = r(g) - ||g|| on a CV_32F image s with probe distance h = max(1, k/2).
cv::Mat RidgeBoundary(const cv::Mat& s, int k);
// Zhang-Suen thinning (the two-subiteration 8-neighbour rule of the seed's
// Fig. 4.14), identical in result to cv::ximgproc::thinning(THINNING_ZHANGSUEN)
// but visiting only foreground pixels, so its cost follows the edge count
// instead of (iterations x image size). `binary`: CV_8U, non-zero = edge;
// returns 0/255.
cv::Mat ThinZhangSuen(const cv::Mat& binary);
// Skeleton components with fewer than min_pixels pixels set to 0; returns how many were removed.
int RemoveShortEdges(cv::Mat* edges, int min_pixels);
std::vector<LineSegment2> HoughSegments(const cv::Mat& edges, const HoughOptions& options, double scale = 1.0);

struct DepthDiscontinuityOptions {
  // A pixel is a discontinuity when a neighbour `probe_px` away differs in
  // depth by more than threshold_m + threshold_per_m * z (the seed's map
  // marks changes > 0.5 m; a relative term keeps the Kinect's far
  // quantisation steps out). Pixels without depth next to valid ones are
  // discontinuities too when mark_holes is set.
  int probe_px = 2;
  // Sensors lose readings next to depth edges (the Kinect projector's shadow,
  // 10-40 px wide beside a door jamb at 2-4 m, and its correlation
  // window): the far side is looked for across up to this many pixels
  // without a reading.
  int max_hole_px = 48;
  double threshold_m = 0.15;
  double threshold_per_m = 0.04;
  bool mark_holes = false;
  HoughOptions hough{1.0, 1.0, 25, 25.0, 6.0};
  bool Check(std::string* why) const;
};
// Registers every member under `prefix` ("detect.<path>."; core/options.h).
void RegisterOptions(const std::string& prefix, DepthDiscontinuityOptions* options, core::OptionRegistry* registry);

// CV_8U map, 255 = discontinuity, marked on the NEAR side of each jump (the
// foreground pixel), so a line in it lies on the occluding edge.
cv::Mat DepthDiscontinuityMap(const cv::Mat& depth_m, const DepthDiscontinuityOptions& options);

}  // namespace wheelsight::detect
