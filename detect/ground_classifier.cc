#include "detect/ground_classifier.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/check.h"
#include "core/options.h"

namespace wheelsight::detect {
namespace {

constexpr double kRadPerDeg = M_PI / 180.0;

using core::Fail;

// Distance-to-plane labelling with the local slope test.
cv::Mat LabelCandidates(const GroundClassifierInput& in, const GroundClassifierOptions& o) {
  const cv::Mat& pts = in.points_in_floor;
  cv::Mat mask = cv::Mat::zeros(pts.size(), CV_8U);
  const float base = static_cast<float>(o.height_threshold_m);
  const float noise = static_cast<float>(o.noise_sigmas * in.depth_noise_per_m);
  const float camera_height = static_cast<float>(in.plane.camera_height_m);
  const float tan_max = static_cast<float>(std::tan(o.max_slope_deg * kRadPerDeg));
  const float min_rise = static_cast<float>(o.slope_min_rise_m);
  const float probe_px_m = static_cast<float>(o.slope_probe_m * in.fy);
  const float keep_height = static_cast<float>(o.slope_keep_height_m);
  cv::parallel_for_(cv::Range(0, pts.rows), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      const cv::Vec3f* p = pts.ptr<cv::Vec3f>(v);
      const float* d = in.depth_m.ptr<float>(v);
      uint8_t* m = mask.ptr<uint8_t>(v);
      for (int u = 0; u < pts.cols; ++u) {
        const float h = p[u][1];
        if (!(h == h)) continue;  // NaN: no depth
        const float z = d[u];
        // |dh/dz| = |h - H| / z: a depth error moves the point along its ray.
        const float noise_band = noise * z * std::abs(h - camera_height);
        const float threshold = std::max(base, noise_band);
        if (std::abs(h) > threshold) continue;
        // Near the floor itself the slope test does not apply (the floor in
        // front of a wall base has the wall above it).
        if (o.slope_test && (!(keep_height > 0.0f) || std::abs(h) > std::max(keep_height, noise_band))) {
          const int step = std::clamp(static_cast<int>(std::lround(probe_px_m / z)), 1, 32);
          if (v - step >= 0) {
            const cv::Vec3f& q = pts.ptr<cv::Vec3f>(v - step)[u];
            const float rise = q[1] - h;
            if (rise > min_rise) {  // also false for NaN
              const float run = std::hypot(q[0] - p[u][0], q[2] - p[u][2]);
              if (rise > tan_max * run) continue;
            }
          }
        }
        m[u] = 255;
      }
    }
  });
  return mask;
}

// Manduchi's test on the boundary band: a mask pixel p is an obstacle when a
// point q in its upper projected cone rises h_min..h_max above it steeper
// than theta_max. The cone projects to a triangle of height H_max f / p_z and
// base 2 H_max f / (tan(theta_max) p_z cos(nu)), nu = atan(p_x / p_z).
int ManduchiBoundaryTest(const GroundClassifierInput& in, const ManduchiOptions& o, cv::Mat* mask) {
  const int band = 2 * o.band_px + 1;
  cv::Mat eroded;
  cv::erode(*mask, eroded, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(band, band)));
  const cv::Mat& pts = in.points_in_floor;
  const double tan_max = std::tan(o.theta_max_deg * kRadPerDeg);
  const int stride = o.scan_stride_px;
  std::vector<cv::Point> removed;
  for (int v = 0; v < mask->rows; ++v) {
    const uint8_t* m = mask->ptr<uint8_t>(v);
    const uint8_t* e = eroded.ptr<uint8_t>(v);
    const float* d = in.depth_m.ptr<float>(v);
    for (int u = 0; u < mask->cols; ++u) {
      if (!m[u] || e[u]) continue;
      const float pz = d[u];
      const cv::Vec3f& p = pts.ptr<cv::Vec3f>(v)[u];
      if (!(p[1] == p[1]) || !(pz > 0.0f)) continue;
      const double px = (u - in.cx) / in.fx * pz;
      const double nu = std::atan2(px, pz);
      const int height_px = static_cast<int>(o.h_max_m * in.fy / pz);
      const double half_base_px = o.h_max_m * in.fx / (tan_max * pz * std::cos(nu));
      bool obstacle = false;
      for (int r = 1; r <= height_px && !obstacle; r += stride) {
        const int qv = v - r;
        if (qv < 0) break;
        const int half = static_cast<int>(half_base_px * r / std::max(height_px, 1));
        const cv::Vec3f* row = pts.ptr<cv::Vec3f>(qv);
        for (int du = -half; du <= half; du += stride) {
          const int qu = u + du;
          if (qu < 0 || qu >= mask->cols) continue;
          const cv::Vec3f& q = row[qu];
          const double rise = q[1] - p[1];
          if (!(rise >= o.h_min_m && rise <= o.h_max_m)) continue;
          const double run = std::hypot(q[0] - p[0], q[2] - p[2]);
          if (rise > tan_max * run) {
            obstacle = true;
            break;
          }
        }
      }
      if (obstacle) removed.emplace_back(u, v);
    }
  }
  for (const cv::Point& pt : removed) mask->at<uint8_t>(pt) = 0;
  return static_cast<int>(removed.size());
}

// Hue distance on the circular hue axis (in bins).
double HueDistance(double a, double b, int hue_bins) {
  const double d = std::abs(a - b);
  return std::min(d, hue_bins - d);
}

}  // namespace

bool WatershedOptions::Check(std::string* why) const {
  if (!(canny_low >= 0.0 && canny_high > canny_low))
    return Fail(why, "watershed Canny thresholds must satisfy 0 <= canny_low < canny_high");
  if (!(marker_min_edge_distance_px > 0.0)) return Fail(why, "watershed.marker_min_edge_distance_px must be > 0");
  return true;
}

bool KMeansOptions::Check(std::string* why) const {
  if (hue_bins < 2 || saturation_bins < 2 || value_bins < 1) return Fail(why, "kmeans bin counts too small");
  if (max_clusters < 1) return Fail(why, "kmeans.max_clusters must be >= 1");
  if (!(min_centroid_distance > 0.0)) return Fail(why, "kmeans.min_centroid_distance must be > 0");
  if (max_iterations < 1) return Fail(why, "kmeans.max_iterations must be >= 1");
  return true;
}

bool ManduchiOptions::Check(std::string* why) const {
  if (!(theta_max_deg > 0.0 && theta_max_deg < 90.0)) return Fail(why, "manduchi.theta_max_deg must be in (0, 90)");
  if (!(h_min_m > 0.0 && h_max_m > h_min_m)) return Fail(why, "manduchi heights must satisfy 0 < h_min_m < h_max_m");
  if (band_px < 1) return Fail(why, "manduchi.band_px must be >= 1");
  if (scan_stride_px < 1) return Fail(why, "manduchi.scan_stride_px must be >= 1");
  return true;
}

bool GroundClassifierOptions::Check(std::string* why) const {
  if (!(height_threshold_m > 0.0)) return Fail(why, "ground_classifier.height_threshold_m must be > 0");
  if (!(noise_sigmas >= 0.0)) return Fail(why, "ground_classifier.noise_sigmas must be >= 0");
  if (!(slope_probe_m > 0.0)) return Fail(why, "ground_classifier.slope_probe_m must be > 0");
  if (!(max_slope_deg > 0.0 && max_slope_deg < 90.0)) return Fail(why, "ground_classifier.max_slope_deg must be in (0, 90)");
  if (!(slope_min_rise_m >= 0.0)) return Fail(why, "ground_classifier.slope_min_rise_m must be >= 0");
  if (!(slope_keep_height_m >= 0.0)) return Fail(why, "ground_classifier.slope_keep_height_m must be >= 0");
  if (open_size_px < 1 || close_size_px < 1 || open_size_px % 2 == 0 || close_size_px % 2 == 0)
    return Fail(why, "ground_classifier morphology sizes must be odd and >= 1");
  if (fattening_px < 0) return Fail(why, "ground_classifier.fattening_px must be >= 0");
  if (texture_window_px < 1 || texture_window_px % 2 == 0)
    return Fail(why, "ground_classifier.texture_window_px must be odd and >= 1");
  if (!(min_texture_std >= 0.0)) return Fail(why, "ground_classifier.min_texture_std must be >= 0");
  if (!(floor_hole_ground_fraction >= 0.0 && floor_hole_ground_fraction <= 1.0))
    return Fail(why, "ground_classifier.floor_hole_ground_fraction must be in [0, 1]");
  if (!(region_ground_fraction > 0.0 && region_ground_fraction < 1.0))
    return Fail(why, "ground_classifier.region_ground_fraction must be in (0, 1)");
  return watershed.Check(why) && kmeans.Check(why) && manduchi_options.Check(why);
}

cv::Mat WatershedSegments(const cv::Mat& color_bgr, const WatershedOptions& o, int* count) {
  WS_CHECK(color_bgr.type() == CV_8UC3, "watershed needs a CV_8UC3 image");
  cv::Mat grey, edges, not_edges, distance;
  cv::cvtColor(color_bgr, grey, cv::COLOR_BGR2GRAY);
  cv::Canny(grey, edges, o.canny_low, o.canny_high);
  cv::bitwise_not(edges, not_edges);
  cv::distanceTransform(not_edges, distance, cv::DIST_L2, 3);
  cv::Mat seeds = distance >= o.marker_min_edge_distance_px;
  cv::Mat markers;
  const int n = cv::connectedComponents(seeds, markers, 4, CV_32S);  // 0 = unknown, 1..n-1 blobs
  if (n <= 1) {  // no edges-free blob at all: one segment
    *count = 1;
    return cv::Mat::zeros(color_bgr.size(), CV_32S);
  }
  cv::watershed(color_bgr, markers);
  // Boundary pixels (-1) join their left (or upper, or right) neighbour's segment.
  for (int v = 0; v < markers.rows; ++v) {
    int* row = markers.ptr<int>(v);
    for (int u = 0; u < markers.cols; ++u) {
      if (row[u] > 0) continue;
      int label = 1;
      if (u > 0 && row[u - 1] > 0) label = row[u - 1];
      else if (v > 0 && markers.ptr<int>(v - 1)[u] > 0) label = markers.ptr<int>(v - 1)[u];
      else if (u + 1 < markers.cols && row[u + 1] > 0) label = row[u + 1];
      row[u] = label;
    }
  }
  markers -= 1;
  *count = n - 1;
  return markers;
}

cv::Mat HsvKMeansSegments(const cv::Mat& color_bgr, const KMeansOptions& o, int* clusters, int* count) {
  WS_CHECK(color_bgr.type() == CV_8UC3, "k-means needs a CV_8UC3 image");
  cv::Mat hsv;
  cv::cvtColor(color_bgr, hsv, cv::COLOR_BGR2HSV);  // H 0..179, S, V 0..255
  // Bins: grey bins 0..V-1 (lowest saturation bin, by value), then colour bins
  // hue x (saturation 1..S-1). Colour bins keep their pixels' mean value.
  const int nh = o.hue_bins, ns = o.saturation_bins, nv = o.value_bins;
  const int n_grey = nv, n_bins = nv + nh * (ns - 1);
  std::vector<double> weight(n_bins, 0.0), value_sum(n_bins, 0.0);
  cv::Mat bin_of(hsv.size(), CV_16U);
  for (int v = 0; v < hsv.rows; ++v) {
    const cv::Vec3b* p = hsv.ptr<cv::Vec3b>(v);
    uint16_t* b = bin_of.ptr<uint16_t>(v);
    for (int u = 0; u < hsv.cols; ++u) {
      const int h = std::min(nh - 1, p[u][0] * nh / 180);
      const int s = std::min(ns - 1, p[u][1] * ns / 256);
      const double value = (p[u][2] + 0.5) * nv / 256.0;
      const int bin = s == 0 ? std::min(nv - 1, static_cast<int>(value)) : n_grey + h * (ns - 1) + (s - 1);
      b[u] = static_cast<uint16_t>(bin);
      weight[bin] += 1.0;
      value_sum[bin] += value;
    }
  }
  struct Point3 { bool has_hue; double h, s, v; };
  std::vector<Point3> bins(n_bins);
  for (int i = 0; i < n_bins; ++i) {
    const double mean_v = weight[i] > 0 ? value_sum[i] / weight[i] : 0.0;
    if (i < n_grey) bins[i] = {false, 0.0, 0.0, i + 0.5};
    else {
      const int c = i - n_grey;
      bins[i] = {true, c / (ns - 1) + 0.5, c % (ns - 1) + 1.5, mean_v};
    }
  }
  auto distance = [&](const Point3& a, const Point3& b) {
    const double ds = a.s - b.s, dv = a.v - b.v;
    const double dh = (a.has_hue && b.has_hue) ? HueDistance(a.h, b.h, nh) : 0.0;
    return std::sqrt(dh * dh + ds * ds + dv * dv);
  };
  // Initial centroids: the fullest bin, then repeatedly the bin farthest from its
  // nearest centroid, until max_clusters or the distance drops below Th_max.
  std::vector<Point3> centroids;
  const int first = static_cast<int>(std::max_element(weight.begin(), weight.end()) - weight.begin());
  centroids.push_back(bins[first]);
  while (static_cast<int>(centroids.size()) < o.max_clusters) {
    double best = -1.0;
    int best_bin = -1;
    for (int i = 0; i < n_bins; ++i) {
      if (weight[i] <= 0) continue;
      double nearest = 1e300;
      for (const auto& c : centroids) nearest = std::min(nearest, distance(bins[i], c));
      if (nearest > best) { best = nearest; best_bin = i; }
    }
    if (best_bin < 0 || best < o.min_centroid_distance) break;
    centroids.push_back(bins[best_bin]);
  }
  // K-means on the histogram bins (eq. 4.6-4.8): hue averaged as offsets relative
  // to the centroid's hue, saturation and value over all member pixels.
  std::vector<int> assign(n_bins, 0);
  for (int iteration = 0; iteration < o.max_iterations; ++iteration) {
    bool changed = false;
    for (int i = 0; i < n_bins; ++i) {
      if (weight[i] <= 0) continue;
      int best = 0;
      double best_d = 1e300;
      for (size_t j = 0; j < centroids.size(); ++j) {
        const double dj = distance(bins[i], centroids[j]);
        if (dj < best_d) { best_d = dj; best = static_cast<int>(j); }
      }
      if (assign[i] != best) {
        changed = true;
        assign[i] = best;
      }
    }
    if (!changed && iteration > 0) break;
    for (size_t j = 0; j < centroids.size(); ++j) {
      double wh = 0, sh = 0, w = 0, ss = 0, sv = 0;
      for (int i = 0; i < n_bins; ++i) {
        if (weight[i] <= 0 || assign[i] != static_cast<int>(j)) continue;
        if (bins[i].has_hue) {
          double rel = bins[i].h - centroids[j].h;
          if (rel > nh / 2.0) rel -= nh;
          if (rel < -nh / 2.0) rel += nh;
          sh += rel * weight[i];
          wh += weight[i];
        }
        ss += bins[i].s * weight[i];
        sv += bins[i].v * weight[i];
        w += weight[i];
      }
      if (w <= 0) continue;
      if (wh > 0) {
        double h = centroids[j].h + sh / wh;
        if (h < 0) h += nh;
        if (h >= nh) h -= nh;
        centroids[j].h = h;
        centroids[j].has_hue = true;
      }
      centroids[j].s = ss / w;
      centroids[j].v = sv / w;
    }
  }
  *clusters = static_cast<int>(centroids.size());
  // Segments: connected regions of one cluster.
  cv::Mat cluster(hsv.size(), CV_8U);
  for (int v = 0; v < hsv.rows; ++v) {
    const uint16_t* b = bin_of.ptr<uint16_t>(v);
    uint8_t* c = cluster.ptr<uint8_t>(v);
    for (int u = 0; u < hsv.cols; ++u) c[u] = static_cast<uint8_t>(assign[b[u]]);
  }
  cv::Mat segments = cv::Mat::zeros(hsv.size(), CV_32S);
  int total = 0;
  for (int j = 0; j < *clusters; ++j) {
    cv::Mat labels;
    const int n = cv::connectedComponents(cluster == j, labels, 4, CV_32S);
    for (int v = 0; v < hsv.rows; ++v) {
      const int* l = labels.ptr<int>(v);
      int* s = segments.ptr<int>(v);
      for (int u = 0; u < hsv.cols; ++u) {
        if (l[u] > 0) s[u] = total + l[u] - 1;
      }
    }
    total += n - 1;
  }
  *count = total;
  return segments;
}

cv::Mat EnclosedFloorHoles(const cv::Mat& measured, const cv::Mat& ground, double min_ground_fraction) {
  WS_CHECK(measured.type() == CV_8U && ground.type() == CV_8U && measured.size() == ground.size(),
           "enclosed floor holes need CV_8U measured and ground images of one size");
  // The matcher's invalid band (whole columns without a disparity at the left
  // and right of the image) is no hole of the scene: it is left out, so the
  // floor's holes that reach it are judged by their other borders.
  const int rows = measured.rows, cols = measured.cols;
  cv::Mat column_measured;
  cv::reduce(measured, column_measured, 0, cv::REDUCE_MAX);
  int u0 = 0, u1 = cols;
  while (u0 < cols && column_measured.at<uint8_t>(0, u0) == 0) ++u0;
  while (u1 > u0 && column_measured.at<uint8_t>(0, u1 - 1) == 0) --u1;
  cv::Mat holes = measured == 0;
  holes.colRange(0, u0).setTo(0);
  holes.colRange(u1, cols).setTo(0);
  cv::Mat labels;
  const int count = cv::connectedComponents(holes, labels, 8, CV_32S);
  // Per hole: measured border pixels (4-neighbours of the hole, counted once
  // per hole they touch), how many of them are ground, and whether the hole
  // reaches the top of the image (walls leave the view there; the floor
  // continues below the image and beside it).
  std::vector<int> border(count, 0), border_ground(count, 0);
  std::vector<uint8_t> open(count, 0);
  {
    const int* l = labels.ptr<int>(0);
    for (int u = 0; u < cols; ++u) open[l[u]] = 1;
  }
  for (int v = 0; v < rows; ++v) {
    const int* l = labels.ptr<int>(v);
    const uint8_t* g = ground.ptr<uint8_t>(v);
    const uint8_t* m = measured.ptr<uint8_t>(v);
    for (int u = u0; u < u1; ++u) {
      if (m[u] == 0) continue;
      int seen[4];
      int n = 0;
      auto touch = [&](int label) {
        if (label == 0) return;
        for (int i = 0; i < n; ++i) {
          if (seen[i] == label) return;
        }
        seen[n++] = label;
        ++border[label];
        border_ground[label] += g[u] != 0;
      };
      if (u > 0) touch(l[u - 1]);
      if (u + 1 < cols) touch(l[u + 1]);
      if (v > 0) touch(labels.ptr<int>(v - 1)[u]);
      if (v + 1 < rows) touch(labels.ptr<int>(v + 1)[u]);
    }
  }
  std::vector<uint8_t> enclosed(count, 0);
  for (int k = 1; k < count; ++k) {
    enclosed[k] = !open[k] && border[k] > 0 && border_ground[k] >= min_ground_fraction * border[k] ? 255 : 0;
  }
  cv::Mat out(measured.size(), CV_8U);
  for (int v = 0; v < rows; ++v) {
    const int* l = labels.ptr<int>(v);
    uint8_t* o = out.ptr<uint8_t>(v);
    for (int u = 0; u < cols; ++u) o[u] = enclosed[l[u]];
  }
  return out;
}

cv::Mat UntexturedEdgeMask(const cv::Mat& grey, const cv::Mat& measured, const GroundClassifierOptions& o,
                           const cv::Mat& ground) {
  WS_CHECK(grey.type() == CV_8U && measured.type() == CV_8U && grey.size() == measured.size(),
           "untextured edge test needs CV_8U grey and measured images of one size");
  cv::Mat g, mean, mean_sq;
  grey.convertTo(g, CV_32F);
  const cv::Size window(o.texture_window_px, o.texture_window_px);
  cv::boxFilter(g, mean, CV_32F, window);
  cv::boxFilter(g.mul(g), mean_sq, CV_32F, window);
  // variance < t^2 <=> std < t
  const cv::Mat flat = (mean_sq - mean.mul(mean)) < o.min_texture_std * o.min_texture_std;
  // The holes that count: every unmeasured pixel, less the holes the floor encloses.
  cv::Mat counted = measured != 0;
  if (!ground.empty() && o.floor_hole_ground_fraction > 0.0) {
    counted |= EnclosedFloorHoles(measured, ground, o.floor_hole_ground_fraction);
  }
  // Distance (px) to the nearest counted hole.
  cv::Mat distance;
  cv::distanceTransform(counted, distance, cv::DIST_L2, 3);
  const cv::Mat near_hole = distance <= o.fattening_px;
  return flat & near_hole;
}

cv::Mat ApplyRegionRule(const cv::Mat& segments, int count, const cv::Mat& mask, double fraction) {
  std::vector<int> total(count, 0), ground(count, 0);
  for (int v = 0; v < segments.rows; ++v) {
    const int* s = segments.ptr<int>(v);
    const uint8_t* m = mask.ptr<uint8_t>(v);
    for (int u = 0; u < segments.cols; ++u) {
      ++total[s[u]];
      ground[s[u]] += m[u] != 0;
    }
  }
  cv::Mat out(segments.size(), CV_8U);
  for (int v = 0; v < segments.rows; ++v) {
    const int* s = segments.ptr<int>(v);
    uint8_t* o = out.ptr<uint8_t>(v);
    for (int u = 0; u < segments.cols; ++u) {
      o[u] = ground[s[u]] > fraction * total[s[u]] ? 255 : 0;
    }
  }
  return out;
}

GroundClassifierResult ClassifyGround(const GroundClassifierInput& in, const GroundClassifierOptions& o) {
  WS_CHECK(in.points_in_floor.type() == CV_32FC3, "points_in_floor must be CV_32FC3");
  WS_CHECK(in.depth_m.type() == CV_32F && in.depth_m.size() == in.points_in_floor.size(), "depth grid mismatch");
  GroundClassifierResult result;
  result.candidates = LabelCandidates(in, o);
  cv::Mat mask = result.candidates.clone();
  if (o.morphology) {
    const cv::Mat open_kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(o.open_size_px, o.open_size_px));
    if (o.opening_ignores_holes) {
      // Erode candidates-or-holes, dilate, keep the candidates.
      cv::Mat holes = cv::Mat::zeros(mask.size(), CV_8U);
      for (int v = 0; v < mask.rows; ++v) {
        const float* d = in.depth_m.ptr<float>(v);
        uint8_t* h = holes.ptr<uint8_t>(v);
        for (int u = 0; u < mask.cols; ++u) h[u] = d[u] > 0.0f ? 0 : 255;
      }
      cv::Mat eroded;
      cv::erode(mask | holes, eroded, open_kernel);
      cv::dilate(eroded, eroded, open_kernel);
      mask &= eroded;
    } else {
      cv::morphologyEx(mask, mask, cv::MORPH_OPEN, open_kernel);
    }
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_RECT, cv::Size(o.close_size_px, o.close_size_px)));
  }
  if (o.refinement != RegionRefinement::kNone && !in.color_bgr.empty()) {
    WS_CHECK(in.color_bgr.size() == mask.size(), "colour image must be on the depth grid");
    int count = 0, clusters = 0;
    const cv::Mat segments = o.refinement == RegionRefinement::kWatershed
                                 ? WatershedSegments(in.color_bgr, o.watershed, &count)
                                 : HsvKMeansSegments(in.color_bgr, o.kmeans, &clusters, &count);
    result.regions = count;
    if (count > 0) mask = ApplyRegionRule(segments, count, mask, o.region_ground_fraction);
  }
  if (o.manduchi) result.manduchi_removed = ManduchiBoundaryTest(in, o.manduchi_options, &mask);
  if (o.untextured_edge_test && !in.grey.empty() && !in.measured.empty()) {
    WS_CHECK(in.grey.size() == mask.size() && in.measured.size() == mask.size(), "grey/measured must be on the depth grid");
    const cv::Mat reject = UntexturedEdgeMask(in.grey, in.measured, o, result.candidates) & mask;
    result.untextured_edge_removed = cv::countNonZero(reject);
    mask.setTo(0, reject);
  }
  result.mask = mask;
  return result;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, WatershedOptions* o, core::OptionRegistry* r) {
  r->AddDouble(prefix + "canny_low", &o->canny_low, 0.0, 2040.0, "",
               "Lower Canny threshold (grey-level gradient) of the edges the watershed refinement segments on (seed "
               "Fig. 5.8: 40)");
  r->AddDouble(prefix + "canny_high", &o->canny_high, 0.0, 2040.0, "",
               "Upper Canny threshold (grey-level gradient) of the edges the watershed refinement segments on (seed "
               "Fig. 5.8: 120)");
  r->AddDouble(
      prefix + "marker_min_edge_distance_px", &o->marker_min_edge_distance_px, 0.0, 256.0, "px",
      "Watershed markers: blobs of pixels at least this far (px) from any Canny edge, one marker per connected blob");
}

void RegisterOptions(const std::string& prefix, KMeansOptions* o, core::OptionRegistry* r) {
  r->AddInt(
      prefix + "hue_bins", &o->hue_bins, 2, 180, "",
      "Hue bins of the HSV histogram the K-means refinement clusters (Soquet et al.'s quantisation, seed 4.2.4: 30)");
  r->AddInt(
      prefix + "saturation_bins", &o->saturation_bins, 2, 256, "",
      "Saturation bins of the HSV histogram; the lowest is split by value into grey bins instead (seed 4.2.4: 8)");
  r->AddInt(prefix + "value_bins", &o->value_bins, 1, 256, "",
            "Value bins of the grey (lowest-saturation) part of the HSV histogram (seed 4.2.4: 8)");
  r->AddInt(
      prefix + "max_clusters", &o->max_clusters, 1, 256, "",
      "Upper bound on K, the colour clusters of the K-means refinement (fewer when min_centroid_distance stops it)");
  r->AddDouble(prefix + "min_centroid_distance", &o->min_centroid_distance, 0.0, 256.0, "",
               "No centroid is added once the farthest bin lies closer than this (histogram bin units) to one (Th_max, "
               "seed 4.2.4)");
  r->AddInt(prefix + "max_iterations", &o->max_iterations, 1, 100000, "",
            "Most K-means iterations on the histogram bins; it stops earlier once no bin changes cluster");
}

void RegisterOptions(const std::string& prefix, ManduchiOptions* o, core::OptionRegistry* r) {
  r->AddDouble(prefix + "theta_max_deg", &o->theta_max_deg, 0.0, 90.0, "deg",
               "Cone test (Manduchi et al. 2005, seed 4.3.2): a point pair is an obstacle when it rises steeper than "
               "this (deg)");
  r->AddDouble(
      prefix + "h_min_m", &o->h_min_m, 0.0, 2.0, "m",
      "Cone test (Manduchi et al. 2005): smallest height difference (m) of an obstacle point pair (seed 4.3.2: 20 mm)");
  r->AddDouble(prefix + "h_max_m", &o->h_max_m, 0.0, 2.0, "m",
               "Cone test (Manduchi et al. 2005): largest height difference (m) of an obstacle pair; sets the cone's "
               "size (seed: 100 mm)");
  r->AddInt(prefix + "band_px", &o->band_px, 1, 512, "px",
            "Cone test only on ground-mask pixels within this distance (px) of the mask's boundary (the seed's "
            "simplification)");
  r->AddInt(prefix + "scan_stride_px", &o->scan_stride_px, 1, 64, "px",
            "The cone test scans every n-th row and column (px) of each projected cone; larger is faster and coarser");
}

void RegisterOptions(const std::string& prefix, GroundClassifierOptions* o, core::OptionRegistry* r) {
  r->AddDouble(
      prefix + "height_threshold_m", &o->height_threshold_m, 0.0, 0.5, "m",
      "Ground pixels lie within max(this, noise_sigmas x the reading's height noise) of the plane (m; seed 4.2.4)");
  r->AddDouble(
      prefix + "noise_sigmas", &o->noise_sigmas, 0.0, 10.0, "",
      "Ground band in standard deviations of each reading's height noise (from the depth model's sigma_z = k z^2)");
  r->AddBool(prefix + "slope_test", &o->slope_test,
             "Reject ground candidates with a steep rise just above them in the image (a short-range cone test; "
             "removes wall bases)");
  r->AddDouble(prefix + "slope_probe_m", &o->slope_probe_m, 0.0, 1.0, "m",
               "Slope test: each candidate is compared with the pixel this far (m, in the image's metric scale) higher "
               "in the image");
  r->AddDouble(prefix + "max_slope_deg", &o->max_slope_deg, 0.0, 90.0, "deg",
               "Slope test: a candidate is rejected when the rise to its probe pixel is steeper than this (deg; "
               "Manduchi's theta_max)");
  r->AddDouble(prefix + "slope_min_rise_m", &o->slope_min_rise_m, 0.0, 0.5, "m",
               "Slope test: rises (m) up to this to the probe pixel are ignored, however steep (depth noise)");
  r->AddDouble(prefix + "slope_keep_height_m", &o->slope_keep_height_m, 0.0, 0.5, "m",
               "Candidates within max(this, the noise band) of the plane skip the slope test (the floor before a wall, "
               "m); 0 = test all");
  r->AddBool(prefix + "morphology", &o->morphology,
             "Clean the ground mask with an opening then a closing (the seed's Kinect variant: 5x5 and 3x3)");
  r->AddInt(prefix + "open_size_px", &o->open_size_px, 1, 63, "px",
            "Side (px, odd) of the square opening kernel of the ground mask; removes thin and isolated false ground");
  r->AddInt(prefix + "close_size_px", &o->close_size_px, 1, 63, "px",
            "Side (px, odd) of the square closing kernel of the ground mask; fills small gaps in the ground");
  r->AddBool(
      prefix + "opening_ignores_holes", &o->opening_ignores_holes,
      "The opening treats pixels without depth as unknown, not as non-ground, so sparse far floor readings survive it");
  r->AddBool(prefix + "untextured_edge_test", &o->untextured_edge_test,
             "Stereo: drop untextured ground near pixels without disparity (window matchers fatten wall bases, "
             "Scharstein & Szeliski 2002)");
  r->AddDouble(prefix + "floor_hole_ground_fraction", &o->floor_hole_ground_fraction, 0.0, 1.0, "",
               "Edge-fattening test: holes whose measured border is at least this fraction ground candidates, and "
               "which do not reach the top of the image, are the floor's own (sparse floor texture) "
               "and do not count; 0 = every hole counts");
  r->AddInt(prefix + "fattening_px", &o->fattening_px, 0, 64, "px",
            "Edge-fattening test: untextured ground within this distance (px) of a pixel without disparity is dropped");
  r->AddInt(prefix + "texture_window_px", &o->texture_window_px, 1, 63, "px",
            "Edge-fattening test: side (px, odd) of the window whose grey-level standard deviation measures texture");
  r->AddDouble(prefix + "min_texture_std", &o->min_texture_std, 0.0, 128.0, "",
               "Edge-fattening test: a pixel is untextured when its window's grey-level standard deviation is below "
               "this (8-bit levels)");
  r->AddEnum<RegionRefinement>(prefix + "refinement", &o->refinement,
                               {{"none", RegionRefinement::kNone},
                                {"watershed", RegionRefinement::kWatershed},
                                {"kmeans", RegionRefinement::kKMeans}},
                               "Refine the ground mask by colour regions: none, watershed segments (the seed's stereo "
                               "variant) or HSV K-means clusters");
  r->AddDouble(prefix + "region_ground_fraction", &o->region_ground_fraction, 0.0, 1.0, "",
               "Region refinement: a region with more than this fraction of ground pixels becomes ground as a whole "
               "(seed: 0.20)");
  RegisterOptions(prefix + "watershed.", &o->watershed, r);
  RegisterOptions(prefix + "kmeans.", &o->kmeans, r);
  r->AddBool(
      prefix + "manduchi", &o->manduchi,
      "Run Manduchi et al.'s (2005) cone test on the boundary band of the ground mask, removing obstacle pixels");
  RegisterOptions(prefix + "manduchi_options.", &o->manduchi_options, r);
}

}  // namespace wheelsight::detect
