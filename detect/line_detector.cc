#include "detect/line_detector.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "core/options.h"

namespace wheelsight::detect {
namespace {

using core::Fail;

// s shifted by (dx, dy): out(x, y) = s(x + dx, y + dy), borders replicated.
cv::Mat Shifted(const cv::Mat& padded, int pad, int dx, int dy, cv::Size size) {
  return padded(cv::Rect(pad + dx, pad + dy, size.width, size.height));
}

cv::Mat ToWorkingFloat(const cv::Mat& image, int downsample, bool lab) {
  cv::Mat small;
  if (downsample > 1) {
    cv::resize(image, small, cv::Size(image.cols / downsample, image.rows / downsample), 0, 0, cv::INTER_AREA);
  } else {
    small = image;
  }
  cv::Mat f;
  if (small.type() == CV_8UC3 && lab) {
    small.convertTo(f, CV_32FC3, 1.0 / 255.0);
    cv::cvtColor(f, f, cv::COLOR_BGR2Lab);  // L in [0, 100], a, b in about [-127, 127]
  } else if (small.type() == CV_8UC3) {
    cv::cvtColor(small, f, cv::COLOR_BGR2GRAY);
    f.convertTo(f, CV_32F);
  } else {
    small.convertTo(f, CV_32F, 100.0 / 255.0);  // grey onto the L scale
  }
  return f;
}

cv::Mat WorkingMask(const cv::Mat& valid, cv::Size size, int erode_px) {
  if (valid.empty()) return cv::Mat();
  WS_CHECK(valid.type() == CV_8U, "valid mask must be CV_8U");
  cv::Mat m;
  cv::resize(valid, m, size, 0, 0, cv::INTER_NEAREST);
  m = m != 0;
  if (erode_px > 0) cv::erode(m, m, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * erode_px + 1, 2 * erode_px + 1)));
  return m;
}

}  // namespace

double LineSegment2::LengthPx() const { return std::hypot(b.x - a.x, b.y - a.y); }

double LineSegment2::AngleToHorizontalDeg() const {
  const double dx = std::abs(b.x - a.x), dy = std::abs(b.y - a.y);
  return std::atan2(dy, dx) * 180.0 / M_PI;
}

bool HoughOptions::Check(std::string* why) const {
  if (!(rho_px > 0 && theta_deg > 0)) return Fail(why, "hough rho_px and theta_deg must be > 0");
  if (votes < 1) return Fail(why, "hough.votes must be >= 1");
  if (!(min_length_px >= 0 && max_gap_px >= 0)) return Fail(why, "hough min_length_px and max_gap_px must be >= 0");
  return true;
}

bool RidgeLineOptions::Check(std::string* why) const {
  if (scale_k < 2 || scale_k > 64) return Fail(why, "lines.scale_k must lie in [2, 64]");
  if (downsample < 1 || downsample > 8) return Fail(why, "lines.downsample must lie in [1, 8]");
  if (!(boundary_threshold > 0)) return Fail(why, "lines.boundary_threshold must be > 0");
  if (min_edge_length_px < 0) return Fail(why, "lines.min_edge_length_px must be >= 0");
  return hough.Check(why);
}

bool CannyLineOptions::Check(std::string* why) const {
  if (!(low >= 0 && high >= low)) return Fail(why, "canny thresholds must satisfy 0 <= low <= high");
  if (!(blur_sigma_px >= 0)) return Fail(why, "canny.blur_sigma_px must be >= 0");
  return hough.Check(why);
}

bool DepthDiscontinuityOptions::Check(std::string* why) const {
  if (probe_px < 1 || probe_px > 32) return Fail(why, "depth_discontinuity.probe_px must lie in [1, 32]");
  if (max_hole_px < 0 || max_hole_px > 64) return Fail(why, "depth_discontinuity.max_hole_px must lie in [0, 64]");
  if (!(threshold_m > 0 && threshold_per_m >= 0)) return Fail(why, "depth_discontinuity thresholds must be > 0, >= 0");
  return hough.Check(why);
}

cv::Mat LocalStdDev(const cv::Mat& image_float, int k) {
  WS_CHECK(image_float.depth() == CV_32F, "LocalStdDev wants a float image");
  cv::Mat mean, sq, mean_sq;
  const cv::Size window(k, k);
  cv::boxFilter(image_float, mean, CV_32F, window, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::boxFilter(image_float.mul(image_float), mean_sq, CV_32F, window, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::Mat var = mean_sq - mean.mul(mean);
  cv::Mat total;
  if (var.channels() > 1) {
    total = var.reshape(1, static_cast<int>(var.total()));
    cv::reduce(total, total, 1, cv::REDUCE_SUM);
    total = total.reshape(1, var.rows);
  } else {
    total = var;
  }
  cv::max(total, 0.0, total);
  cv::sqrt(total, total);
  return total;
}

cv::Mat RidgeBoundary(const cv::Mat& s, int k) {
  WS_CHECK(s.type() == CV_32F, "RidgeBoundary wants CV_32F");
  const int h = std::max(1, k / 2);
  const cv::Size size = s.size();
  // Gradient g = (s(x + h) - s(x - h)) / 2 along x and y.
  cv::Mat ps;
  cv::copyMakeBorder(s, ps, h, h, h, h, cv::BORDER_REPLICATE);
  cv::Mat gx = (Shifted(ps, h, h, 0, size) - Shifted(ps, h, -h, 0, size)) * 0.5;
  cv::Mat gy = (Shifted(ps, h, 0, h, size) - Shifted(ps, h, 0, -h, size)) * 0.5;
  cv::Mat mag;
  cv::magnitude(gx, gy, mag);
  // Ridge: gradients on either side pointing at each other. For each probe
  // direction e, r_e = (g(p - h e) . e - g(p + h e) . e) / 2, clamped at 0.
  cv::Mat pgx, pgy;
  cv::copyMakeBorder(gx, pgx, h, h, h, h, cv::BORDER_REPLICATE);
  cv::copyMakeBorder(gy, pgy, h, h, h, h, cv::BORDER_REPLICATE);
  cv::Mat ridge = cv::Mat::zeros(size, CV_32F);
  const float inv_sqrt2 = static_cast<float>(1.0 / std::sqrt(2.0));
  const int dirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
  for (const auto& d : dirs) {
    const int dx = d[0] * h, dy = d[1] * h;
    const float ex = d[1] == 0 ? 1.0f : (d[0] == 0 ? 0.0f : inv_sqrt2);
    const float ey = d[0] == 0 ? 1.0f : (d[1] == 0 ? 0.0f : d[1] * inv_sqrt2);
    cv::Mat before = Shifted(pgx, h, -dx, -dy, size) * ex + Shifted(pgy, h, -dx, -dy, size) * ey;
    cv::Mat after = Shifted(pgx, h, dx, dy, size) * ex + Shifted(pgy, h, dx, dy, size) * ey;
    cv::Mat r = (before - after) * 0.5;
    cv::max(ridge, r, ridge);
  }
  return ridge - mag;
}

cv::Mat ThinZhangSuen(const cv::Mat& binary) {
  WS_CHECK(binary.type() == CV_8U, "thinning wants CV_8U");
  cv::Mat img = (binary != 0) / 255;  // 0/1
  const int rows = img.rows, cols = img.cols;
  std::vector<cv::Point> active;
  for (int v = 1; v < rows - 1; ++v) {
    const uint8_t* r = img.ptr<uint8_t>(v);
    for (int u = 1; u < cols - 1; ++u) if (r[u]) active.emplace_back(u, v);
  }
  std::vector<cv::Point> marked, keep;
  bool changed = true;
  while (changed) {
    changed = false;
    for (int iter = 0; iter < 2; ++iter) {
      marked.clear();
      keep.clear();
      for (const cv::Point& p : active) {
        const uint8_t* up = img.ptr<uint8_t>(p.y - 1);
        const uint8_t* mid = img.ptr<uint8_t>(p.y);
        const uint8_t* dn = img.ptr<uint8_t>(p.y + 1);
        const int p2 = up[p.x], p3 = up[p.x + 1], p4 = mid[p.x + 1], p5 = dn[p.x + 1];
        const int p6 = dn[p.x], p7 = dn[p.x - 1], p8 = mid[p.x - 1], p9 = up[p.x - 1];
        const int a = (p2 == 0 && p3 == 1) + (p3 == 0 && p4 == 1) + (p4 == 0 && p5 == 1) + (p5 == 0 && p6 == 1) +
                      (p6 == 0 && p7 == 1) + (p7 == 0 && p8 == 1) + (p8 == 0 && p9 == 1) + (p9 == 0 && p2 == 1);
        const int b = p2 + p3 + p4 + p5 + p6 + p7 + p8 + p9;
        const int m1 = iter == 0 ? p2 * p4 * p6 : p2 * p4 * p8;
        const int m2 = iter == 0 ? p4 * p6 * p8 : p2 * p6 * p8;
        if (a == 1 && b >= 2 && b <= 6 && m1 == 0 && m2 == 0) marked.push_back(p);
        else keep.push_back(p);
      }
      for (const cv::Point& p : marked) img.at<uint8_t>(p) = 0;
      if (!marked.empty()) changed = true;
      active.swap(keep);
    }
  }
  return img * 255;
}

int RemoveShortEdges(cv::Mat* edges, int min_pixels) {
  if (min_pixels <= 1) return 0;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(*edges, labels, stats, centroids, 8, CV_32S);
  std::vector<uint8_t> keep(n, 1);
  int removed = 0;
  keep[0] = 0;
  for (int i = 1; i < n; ++i) {
    if (stats.at<int>(i, cv::CC_STAT_AREA) < min_pixels) keep[i] = 0, ++removed;
  }
  for (int v = 0; v < edges->rows; ++v) {
    const int* l = labels.ptr<int>(v);
    uint8_t* e = edges->ptr<uint8_t>(v);
    for (int u = 0; u < edges->cols; ++u) e[u] = keep[l[u]] ? 255 : 0;
  }
  return removed;
}

std::vector<LineSegment2> HoughSegments(const cv::Mat& edges, const HoughOptions& options, double scale) {
  std::vector<cv::Vec4i> lines;
  const int votes = std::max(1, static_cast<int>(std::lround(options.votes / scale)));
  cv::HoughLinesP(edges, lines, options.rho_px, options.theta_deg * M_PI / 180.0, votes, options.min_length_px / scale,
                  options.max_gap_px / scale);
  std::vector<LineSegment2> out;
  out.reserve(lines.size());
  const float s = static_cast<float>(scale);
  // Working-grid pixel centres at integers map to (x + 0.5) * s - 0.5 on the input grid.
  const float o = 0.5f * (s - 1.0f);
  for (const cv::Vec4i& l : lines) {
    out.push_back({cv::Point2f(l[0] * s + o, l[1] * s + o), cv::Point2f(l[2] * s + o, l[3] * s + o)});
  }
  return out;
}

RidgeLineResult DetectRidgeLines(const cv::Mat& image, const RidgeLineOptions& options, const cv::Mat& valid) {
  WS_CHECK(image.type() == CV_8UC3 || image.type() == CV_8U, "ridge lines want CV_8UC3 or CV_8U");
  RidgeLineResult result;
  const cv::Mat f = ToWorkingFloat(image, options.downsample, true);
  result.stddev = LocalStdDev(f, options.scale_k);
  result.boundary = RidgeBoundary(result.stddev, options.scale_k);
  cv::Mat binary = result.boundary > options.boundary_threshold;
  const cv::Mat mask = WorkingMask(valid, binary.size(), options.scale_k / 2 + 1);
  if (!mask.empty()) binary.setTo(0, mask == 0);
  result.edges = ThinZhangSuen(binary);
  result.edges_removed = RemoveShortEdges(&result.edges, options.min_edge_length_px);
  result.segments = HoughSegments(result.edges, options.hough, options.downsample);
  return result;
}

CannyLineResult DetectCannyLines(const cv::Mat& image, const CannyLineOptions& options, const cv::Mat& valid) {
  WS_CHECK(image.type() == CV_8UC3 || image.type() == CV_8U, "canny lines want CV_8UC3 or CV_8U");
  CannyLineResult result;
  cv::Mat grey;
  if (image.type() == CV_8UC3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else grey = image;
  if (options.blur_sigma_px > 0) cv::GaussianBlur(grey, grey, cv::Size(0, 0), options.blur_sigma_px);
  cv::Canny(grey, result.edges, options.low, options.high, 3, false);
  const cv::Mat mask = WorkingMask(valid, grey.size(), 2);
  if (!mask.empty()) result.edges.setTo(0, mask == 0);
  result.segments = HoughSegments(result.edges, options.hough, 1.0);
  return result;
}

cv::Mat DepthDiscontinuityMap(const cv::Mat& depth_m, const DepthDiscontinuityOptions& options) {
  WS_CHECK(depth_m.type() == CV_32F, "depth must be CV_32F");
  const int rows = depth_m.rows, cols = depth_m.cols, p = options.probe_px, holes = options.max_hole_px;
  cv::Mat out = cv::Mat::zeros(depth_m.size(), CV_8U);
  const float t0 = static_cast<float>(options.threshold_m), t1 = static_cast<float>(options.threshold_per_m);
  const bool mark_holes = options.mark_holes;
  const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
  cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      const float* d = depth_m.ptr<float>(v);
      uint8_t* o = out.ptr<uint8_t>(v);
      for (int u = 0; u < cols; ++u) {
        const float z = d[u];
        if (!(z > 0.0f)) continue;
        const float limit = z + t0 + t1 * z;
        for (int k = 0; k < 4 && !o[u]; ++k) {
          // The first reading at >= p pixels, skipping up to `holes` pixels without one.
          for (int s = p, skipped = 0; s <= p + holes; ++s) {
            const int uu = u + du[k] * s, vv = v + dv[k] * s;
            if (uu < 0 || vv < 0 || uu >= cols || vv >= rows) break;
            const float q = depth_m.at<float>(vv, uu);
            if (q > 0.0f) {
              if (q > limit) o[u] = 255;
              break;
            }
            if (mark_holes) {
              o[u] = 255;
              break;
            }
            if (++skipped > holes) break;
          }
        }
      }
    }
  });
  return out;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, HoughOptions* o, core::OptionRegistry* r) {
  r->AddDouble(
      prefix + "rho_px", &o->rho_px, 0.0, 100.0, "px",
      "Distance resolution (px) of the probabilistic Hough transform (cv::HoughLinesP) that extracts the segments");
  r->AddDouble(
      prefix + "theta_deg", &o->theta_deg, 0.0, 90.0, "deg",
      "Angle resolution (deg) of the probabilistic Hough transform (cv::HoughLinesP) that extracts the segments");
  r->AddInt(prefix + "votes", &o->votes, 1, 10000, "",
            "Accumulator votes (edge pixels on the line, counted on the full-size grid) a Hough segment needs");
  r->AddDouble(prefix + "min_length_px", &o->min_length_px, 0.0, 4096.0, "px",
               "Shortest Hough segment kept, in pixels of the full-size grid; shorter segments are dropped");
  r->AddDouble(prefix + "max_gap_px", &o->max_gap_px, 0.0, 4096.0, "px",
               "Largest gap between edge pixels (px of the full-size grid) bridged within one Hough segment");
}

void RegisterOptions(const std::string& prefix, RidgeLineOptions* o, core::OptionRegistry* r) {
  r->AddInt(prefix + "scale_k", &o->scale_k, 2, 64, "",
            "Scale k of the ridge line detector (Hidayat & Green 2009): k x k deviation window, probes k/2 px apart "
            "(seed: 8)");
  r->AddInt(
      prefix + "downsample", &o->downsample, 1, 8, "",
      "The ridge detector runs on the image shrunk by this factor (the seed ran at 320x240); segments are scaled back");
  r->AddDouble(
      prefix + "boundary_threshold", &o->boundary_threshold, 0.0, 100.0, "",
      "Binarisation threshold of the ridge boundary image b_k (seed eq. 4.9; CIELAB units, like the deviation s_k)");
  r->AddInt(prefix + "min_edge_length_px", &o->min_edge_length_px, 0, 4096, "px",
            "Thinned edges of fewer pixels (working grid) than this are removed (the seed: \"edges with short lengths "
            "were removed\")");
  RegisterOptions(prefix + "hough.", &o->hough, r);
}

void RegisterOptions(const std::string& prefix, CannyLineOptions* o, core::OptionRegistry* r) {
  r->AddDouble(
      prefix + "low", &o->low, 0.0, 2040.0, "",
      "Lower Canny threshold (grey-level gradient, 3x3 Sobel, L1) of the baseline line detector (the seed's 40)");
  r->AddDouble(
      prefix + "high", &o->high, 0.0, 2040.0, "",
      "Upper Canny threshold (grey-level gradient, 3x3 Sobel, L1) of the baseline line detector (the seed's 120)");
  r->AddDouble(prefix + "blur_sigma_px", &o->blur_sigma_px, 0.0, 20.0, "px",
               "Sigma (px) of the Gaussian blur before the baseline's Canny edges; 0 = no blur");
  RegisterOptions(prefix + "hough.", &o->hough, r);
}

void RegisterOptions(const std::string& prefix, DepthDiscontinuityOptions* o, core::OptionRegistry* r) {
  r->AddInt(prefix + "probe_px", &o->probe_px, 1, 32, "px",
            "A pixel is a depth discontinuity when the reading this many pixels away lies deeper than the threshold "
            "(seed 4.3.4)");
  r->AddInt(prefix + "max_hole_px", &o->max_hole_px, 0, 64, "px",
            "The far side of a discontinuity is looked for across up to this many pixels without a reading (the "
            "Kinect's shadow)");
  r->AddDouble(prefix + "threshold_m", &o->threshold_m, 0.0, 5.0, "m",
               "Depth jump (m) that marks a discontinuity, plus threshold_per_m x depth (the seed's map marks jumps "
               "over 0.5 m)");
  r->AddDouble(
      prefix + "threshold_per_m", &o->threshold_per_m, 0.0, 1.0, "",
      "Depth-proportional part of the discontinuity threshold (m per m of depth); keeps far quantisation steps out");
  r->AddBool(prefix + "mark_holes", &o->mark_holes,
             "Mark a pixel whose probe meets no reading as a discontinuity too, instead of looking past the hole");
  RegisterOptions(prefix + "hough.", &o->hough, r);
}

}  // namespace wheelsight::detect
