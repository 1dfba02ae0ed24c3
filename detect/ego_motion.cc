#include "detect/ego_motion.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <random>

#include "core/check.h"
#include "core/depth_model.h"
#include "core/options.h"
#include "core/statistics.h"

namespace wheelsight::detect {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kRadToDeg = 180.0 / M_PI;
constexpr int kMethods = 3;

using core::Fail;

double WrapDeg(double a) {
  while (a > 180.0) a -= 360.0;
  while (a < -180.0) a += 360.0;
  return a;
}

// Rotation angle scaled, translation scaled: a constant-velocity fraction of a step.
core::Rigid3d ScaleMotion(const core::Rigid3d& step, double fraction) {
  const Eigen::AngleAxisd aa(step.rotation());
  core::Rigid3d out = core::Rigid3d::Identity();
  out.linear() = Eigen::AngleAxisd(aa.angle() * fraction, aa.axis()).toRotationMatrix();
  out.translation() = step.translation() * fraction;
  return out;
}

// Bilinear depth (or disparity) at a sub-pixel position; the four
// neighbours must all be valid and agree within max_step (relative).
bool SampleBilinear(const cv::Mat& image, const Eigen::Vector2d& px, double max_step, double* out) {
  const double x = px.x(), y = px.y();
  if (!(x >= 0.0 && y >= 0.0)) return false;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  if (x0 + 1 >= image.cols || y0 + 1 >= image.rows) return false;
  const float* r0 = image.ptr<float>(y0);
  const float* r1 = image.ptr<float>(y0 + 1);
  const double a = r0[x0], b = r0[x0 + 1], c = r1[x0], d = r1[x0 + 1];
  if (!(a > 0.0 && b > 0.0 && c > 0.0 && d > 0.0)) return false;
  const double lo = std::min({a, b, c, d}), hi = std::max({a, b, c, d});
  if (hi > lo * (1.0 + max_step)) return false;
  const double fx = x - x0, fy = y - y0;
  *out = (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * c + fx * d);
  return true;
}

// z-depth on the depth camera's grid at a depth-camera pixel.
bool DepthAt(const EgoMotionInput& in, const Eigen::Vector2d& depth_px, double max_step, double* z) {
  if (!in.disparity_px.empty()) {
    double d = 0.0;
    if (!SampleBilinear(in.disparity_px, depth_px, max_step, &d)) return false;
    *z = in.focal_baseline_px_m / d;
    return true;
  }
  return SampleBilinear(in.depth_m, depth_px, max_step, z);
}

bool SameGrid(const EgoMotionInput& in) {
  return in.depth_from_track.isApprox(core::Rigid3d::Identity(), 1e-12) && in.track_camera == in.depth_camera &&
         !in.track_camera.HasDistortion();
}

// The 3D point (depth camera frame) seen at a tracking-image pixel. With a
// separate depth camera (the Kinect's IR camera) the point is searched along
// the tracking ray: s such that the depth read where s * ray projects into
// the depth camera equals the point's depth there (fixed point; the colour-IR
// baseline is 2.5 cm, so it converges in a few steps on smooth surfaces).
bool PointAt(const EgoMotionInput& in, const EgoMotionOptions& options, bool same_grid, double fallback_depth_m,
             const Eigen::Vector2d& track_px, Eigen::Vector3d* point_in_depth, Eigen::Vector2d* depth_px) {
  const double step = options.max_relative_depth_step;
  double z = 0.0;
  if (same_grid) {
    if (!DepthAt(in, track_px, step, &z)) return false;
    if (z < options.min_depth_m || z > options.max_depth_m) return false;
    *point_in_depth = in.depth_camera.Unproject(track_px) * z;
    *depth_px = track_px;
    return true;
  }
  const Eigen::Vector3d ray = in.track_camera.Unproject(track_px);
  const Eigen::Matrix3d& r = in.depth_from_track.linear();
  const Eigen::Vector3d& t = in.depth_from_track.translation();
  const Eigen::Vector3d ray_in_depth = r * ray;
  if (ray_in_depth.z() <= 1e-6) return false;
  double s = fallback_depth_m;
  if (!in.registered_depth_m.empty()) {
    const int u = static_cast<int>(std::lround(track_px.x())), v = static_cast<int>(std::lround(track_px.y()));
    double best = 0.0;
    for (int dv = -1; dv <= 1; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= in.registered_depth_m.cols || vv >= in.registered_depth_m.rows) continue;
        const float d = in.registered_depth_m.at<float>(vv, uu);
        if (d > 0 && (best == 0.0 || d < best)) best = d;
      }
    }
    if (best > 0.0) s = best;
  }
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d x = ray_in_depth * s + t;
    if (x.z() <= 1e-6) return false;
    const Eigen::Vector2d px = in.depth_camera.Project(x);
    if (!DepthAt(in, px, step, &z)) return false;
    const double s_new = (z - t.z()) / ray_in_depth.z();
    const bool converged = std::abs(s_new - s) < 1e-5 * std::max(1.0, s);
    s = s_new;
    if (converged) {
      *point_in_depth = ray_in_depth * s + t;
      if (point_in_depth->z() < options.min_depth_m || point_in_depth->z() > options.max_depth_m) return false;
      *depth_px = in.depth_camera.Project(*point_in_depth);
      return true;
    }
  }
  return false;
}

// Planar generator: rotation about the plane's y axis by theta, translation (tx, 0, tz), in camera axes.
core::Rigid3d PlanarMotion(const Eigen::Matrix3d& plane_from_cam, double theta, double tx, double tz) {
  Eigen::Matrix3d rp;
  const double c = std::cos(theta), s = std::sin(theta);
  rp << c, 0, -s, 0, 1, 0, s, 0, c;
  core::Rigid3d out = core::Rigid3d::Identity();
  out.linear() = plane_from_cam.transpose() * rp * plane_from_cam;
  out.translation() = plane_from_cam.transpose() * Eigen::Vector3d(tx, 0, tz);
  return out;
}

core::Rigid3d Generator(const double* p, const Eigen::Matrix3d* plane_from_cam) {
  if (plane_from_cam) return PlanarMotion(*plane_from_cam, p[0], p[1], p[2]);
  const Eigen::Vector3d w(p[0], p[1], p[2]);
  core::Rigid3d out = core::Rigid3d::Identity();
  const double angle = w.norm();
  if (angle > 1e-15) out.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  out.translation() = Eigen::Vector3d(p[3], p[4], p[5]);
  return out;
}

double InlierThreshold(const PointMatch& m, const RigidRansacOptions& o) {
  const double z = std::max(m.ref_in_cam.z(), m.cur_in_cam.z());
  return o.inlier_base_m + o.inlier_per_m2 * z * z;
}

// Reprojection residuals of one match under ref_from_cur (4 numbers);
// false when a point falls behind a camera.
bool Reprojection(const PointMatch& m, const core::Rigid3d& ref_from_cur, const core::Rigid3d& cur_from_ref,
                  const TrackProjection& proj, double* r) {
  const Eigen::Vector3d a = proj.track_from_depth * (cur_from_ref * m.ref_in_cam);
  const Eigen::Vector3d b = proj.track_from_depth * (ref_from_cur * m.cur_in_cam);
  if (a.z() <= 1e-6 || b.z() <= 1e-6) return false;
  const Eigen::Vector2d pa = proj.track_camera.Project(a) - m.cur_px;
  const Eigen::Vector2d pb = proj.track_camera.Project(b) - m.ref_px;
  r[0] = pa.x(), r[1] = pa.y(), r[2] = pb.x(), r[3] = pb.y();
  return true;
}

// Gauss-Newton with Huber weights on the reprojection errors of the masked matches.
core::Rigid3d RefineReprojection(const std::vector<PointMatch>& matches, const std::vector<uint8_t>& mask,
                                 core::Rigid3d ref_from_cur, const Eigen::Matrix3d* plane_from_cam,
                                 const TrackProjection& proj, const RigidRansacOptions& o, int iterations) {
  const int k = plane_from_cam ? 3 : 6;
  const double h = 1e-6;
  for (int it = 0; it < iterations; ++it) {
    Eigen::MatrixXd hess = Eigen::MatrixXd::Zero(k, k);
    Eigen::VectorXd grad = Eigen::VectorXd::Zero(k);
    const core::Rigid3d cur_from_ref = ref_from_cur.inverse();
    // Perturbed poses for the numeric Jacobian: T * G(h e_j).
    std::vector<core::Rigid3d> t_plus(k), t_plus_inv(k);
    for (int j = 0; j < k; ++j) {
      double p[6] = {0, 0, 0, 0, 0, 0};
      p[j] = h;
      t_plus[j] = ref_from_cur * Generator(p, plane_from_cam);
      t_plus_inv[j] = t_plus[j].inverse();
    }
    int used = 0;
    for (size_t i = 0; i < matches.size(); ++i) {
      if (!mask[i]) continue;
      double r0[4];
      if (!Reprojection(matches[i], ref_from_cur, cur_from_ref, proj, r0)) continue;
      double jac[4][6];
      bool ok = true;
      for (int j = 0; j < k && ok; ++j) {
        double r1[4];
        ok = Reprojection(matches[i], t_plus[j], t_plus_inv[j], proj, r1);
        for (int q = 0; q < 4; ++q) jac[q][j] = (r1[q] - r0[q]) / h;
      }
      if (!ok) continue;
      ++used;
      for (int q = 0; q < 4; q += 2) {
        const double e = std::hypot(r0[q], r0[q + 1]);
        const double w = e <= o.huber_px ? 1.0 : o.huber_px / e;
        for (int qq = q; qq < q + 2; ++qq) {
          for (int a = 0; a < k; ++a) {
            grad(a) += w * jac[qq][a] * r0[qq];
            for (int b = 0; b < k; ++b) hess(a, b) += w * jac[qq][a] * jac[qq][b];
          }
        }
      }
    }
    if (used < 3) break;
    const Eigen::VectorXd delta = hess.ldlt().solve(-grad);
    if (!delta.allFinite()) break;
    double p[6] = {0, 0, 0, 0, 0, 0};
    for (int j = 0; j < k; ++j) p[j] = delta(j);
    ref_from_cur = ref_from_cur * Generator(p, plane_from_cam);
    if (delta.norm() < 1e-9) break;
  }
  // Re-orthonormalise the rotation.
  ref_from_cur.linear() = Eigen::Quaterniond(ref_from_cur.rotation()).normalized().toRotationMatrix();
  return ref_from_cur;
}

}  // namespace

const char* EgoMotionMethodName(EgoMotionMethod method) {
  switch (method) {
    case EgoMotionMethod::kSeedFlow: return "seed_flow";
    case EgoMotionMethod::kRigid: return "rigid_ransac";
    case EgoMotionMethod::kPlanar: return "planar_ransac";
  }
  return "?";
}

bool ParseEgoMotionMethod(const std::string& name, EgoMotionMethod* out) {
  for (EgoMotionMethod m : {EgoMotionMethod::kSeedFlow, EgoMotionMethod::kRigid, EgoMotionMethod::kPlanar}) {
    if (name == EgoMotionMethodName(m)) {
      *out = m;
      return true;
    }
  }
  return false;
}

bool FeatureTrackerOptions::Check(std::string* why) const {
  if (max_features < 8) return Fail(why, "ego_motion.tracker.max_features must be >= 8");
  if (min_features < 3 || min_features > max_features) {
    return Fail(why, "ego_motion.tracker.min_features must be in [3, max_features]");
  }
  if (!(corner_quality > 0.0 && corner_quality < 1.0)) return Fail(why, "ego_motion.tracker.corner_quality must be in (0, 1)");
  if (!(corner_min_distance_px >= 0.0)) return Fail(why, "ego_motion.tracker.corner_min_distance_px must be >= 0");
  if (corner_block_size < 3) return Fail(why, "ego_motion.tracker.corner_block_size must be >= 3");
  if (lk_window_px < 5 || lk_window_px % 2 == 0) return Fail(why, "ego_motion.tracker.lk_window_px must be odd and >= 5");
  if (lk_max_level < 0 || lk_max_level > 6) return Fail(why, "ego_motion.tracker.lk_max_level must be in [0, 6]");
  if (lk_max_iterations < 1) return Fail(why, "ego_motion.tracker.lk_max_iterations must be >= 1");
  if (!(lk_epsilon_px > 0.0)) return Fail(why, "ego_motion.tracker.lk_epsilon_px must be > 0");
  if (!(max_forward_backward_px > 0.0)) return Fail(why, "ego_motion.tracker.max_forward_backward_px must be > 0");
  if (border_px < 0) return Fail(why, "ego_motion.tracker.border_px must be >= 0");
  return true;
}

bool FlowPruningOptions::Check(std::string* why) const {
  if (!(iqr_factor >= 0.0)) return Fail(why, "ego_motion.pruning.iqr_factor must be >= 0");
  if (!(max_direction_deviation_deg > 0.0 && max_direction_deviation_deg <= 180.0)) {
    return Fail(why, "ego_motion.pruning.max_direction_deviation_deg must be in (0, 180]");
  }
  if (min_vectors_per_region < 1) return Fail(why, "ego_motion.pruning.min_vectors_per_region must be >= 1");
  if (!(min_length_for_direction_px >= 0.0)) return Fail(why, "ego_motion.pruning.min_length_for_direction_px must be >= 0");
  return true;
}

bool RigidRansacOptions::Check(std::string* why) const {
  if (iterations < 1) return Fail(why, "ego_motion.ransac.iterations must be >= 1");
  if (min_iterations < 1 || min_iterations > iterations) {
    return Fail(why, "ego_motion.ransac.min_iterations must be in [1, iterations]");
  }
  if (!(inlier_base_m > 0.0)) return Fail(why, "ego_motion.ransac.inlier_base_m must be > 0");
  if (!(inlier_per_m2 >= 0.0)) return Fail(why, "ego_motion.ransac.inlier_per_m2 must be >= 0");
  if (min_inliers < 3) return Fail(why, "ego_motion.ransac.min_inliers must be >= 3");
  if (refit_iterations < 0) return Fail(why, "ego_motion.ransac.refit_iterations must be >= 0");
  if (refinement_iterations < 0) return Fail(why, "ego_motion.ransac.refinement_iterations must be >= 0");
  if (!(huber_px > 0.0)) return Fail(why, "ego_motion.ransac.huber_px must be > 0");
  if (!(max_reprojection_px > 0.0)) return Fail(why, "ego_motion.ransac.max_reprojection_px must be > 0");
  return true;
}

bool EgoMotionOptions::Check(std::string* why) const {
  if (track_every_n_frames < 1) return Fail(why, "ego_motion.track_every_n_frames must be >= 1");
  if (!(max_keyframe_age_s > 0.0)) return Fail(why, "ego_motion.max_keyframe_age_s must be > 0");
  if (!(min_depth_m > 0.0 && max_depth_m > min_depth_m)) {
    return Fail(why, "ego_motion depth range must satisfy 0 < min_depth_m < max_depth_m");
  }
  if (!(max_relative_depth_step >= 0.0)) return Fail(why, "ego_motion.max_relative_depth_step must be >= 0");
  if (!(max_gap_s > 0.0)) return Fail(why, "ego_motion.max_gap_s must be > 0");
  if (!(plane_average_s > 0.0)) return Fail(why, "ego_motion.plane_average_s must be > 0");
  if (!(max_plane_change_deg > 0.0)) return Fail(why, "ego_motion.max_plane_change_deg must be > 0");
  return tracker.Check(why) && pruning.Check(why) && ransac.Check(why);
}

std::optional<EgoMotionInput> TryMakeEgoMotionInput(const core::Frame& frame, const std::optional<GroundPlane>& plane,
                                                    const EgoMotionOptions& options, const cv::Mat& depth_override_m,
                                                    std::string* why) {
  EgoMotionInput in;
  in.timestamp_s = frame.timestamp_s;
  in.index = frame.index;
  in.frame_rate_hz = frame.depth_model.frame_rate_hz;
  in.plane = plane;
  in.depth_camera = frame.depth_camera;
  auto fail = [&](const std::string& message) {
    if (why) *why = "ego-motion: " + message;
    return std::nullopt;
  };
  auto to_gray = [&](const cv::Mat& image, cv::Mat* gray) {
    if (image.type() == CV_8U) *gray = image;
    else if (image.type() == CV_8UC3) cv::cvtColor(image, *gray, cv::COLOR_BGR2GRAY);
    else return false;
    return true;
  };
  const bool stereo = !frame.disparity_px.empty() && frame.baseline_m > 0.0;
  const cv::Size depth_grid(frame.depth_camera.width, frame.depth_camera.height);
  if (stereo) {
    // The rectified left image (or a colour image on the same grid).
    const cv::Mat& image = !frame.left.empty() ? frame.left : frame.color_bgr;
    if (image.empty() || image.size() != depth_grid) return fail("stereo frame without a left image on the depth grid");
    if (!to_gray(image, &in.gray)) return fail("image is neither CV_8U nor CV_8UC3");
    in.track_camera = frame.depth_camera;
    if (!depth_override_m.empty()) {
      in.depth_m = depth_override_m;
    } else {
      in.disparity_px = frame.disparity_px;
      in.focal_baseline_px_m = frame.depth_camera.fx * frame.baseline_m;
    }
  } else {
    if (!frame.color_bgr.empty()) {
      if (!to_gray(frame.color_bgr, &in.gray)) return fail("image is neither CV_8U nor CV_8UC3");
      in.track_camera = frame.color_camera;
      in.depth_from_track = frame.depth_from_color;
      if (depth_override_m.empty()) in.registered_depth_m = frame.registered_depth_m;
    } else if (!frame.left.empty() && frame.left.size() == depth_grid) {
      if (!to_gray(frame.left, &in.gray)) return fail("image is neither CV_8U nor CV_8UC3");
      in.track_camera = frame.depth_camera;
    } else {
      return fail("no image to track");
    }
    in.depth_m = depth_override_m.empty() ? frame.depth_m : depth_override_m;
  }
  (void)options;
  if (in.depth_m.empty() && in.disparity_px.empty()) return fail("no depth or disparity");
  const cv::Mat& d = in.disparity_px.empty() ? in.depth_m : in.disparity_px;
  if (d.type() != CV_32F || d.size() != depth_grid) return fail("depth/disparity is not CV_32F on the depth camera's grid");
  if (in.gray.cols != in.track_camera.width || in.gray.rows != in.track_camera.height) {
    return fail("image size differs from its camera");
  }
  return in;
}

EgoMotionInput MakeEgoMotionInput(const core::Frame& frame, const std::optional<GroundPlane>& plane,
                                  const EgoMotionOptions& options, const cv::Mat& depth_override_m) {
  std::string why;
  std::optional<EgoMotionInput> in = TryMakeEgoMotionInput(frame, plane, options, depth_override_m, &why);
  if (!in) {
    core::ThrowInputError("frame " + std::to_string(frame.index) + " (t=" + std::to_string(frame.timestamp_s) + ")", why);
  }
  return std::move(*in);
}

int FlowRegion(const Eigen::Vector2d& px, int width, int height) {
  const int col = std::clamp(static_cast<int>(std::floor(3.0 * (px.x() + 0.5) / width)), 0, 2);
  const int row = std::clamp(static_cast<int>(std::floor(3.0 * (px.y() + 0.5) / height)), 0, 2);
  return col * 3 + row;
}

int PruneFlowSeed(std::vector<FlowVector>* flow, int width, int height, const FlowPruningOptions& options) {
  // Step 1: length and direction.
  for (FlowVector& f : *flow) {
    const Eigen::Vector2d d = f.curr_px - f.prev_px;
    f.length_px = d.norm();
    f.direction_deg = std::atan2(d.y(), d.x()) * kRadToDeg;
    f.region = FlowRegion(f.curr_px, width, height);
    f.kept = true;
  }
  // Steps 2-3 on a subset: quartile fences on the length.
  auto prune_lengths = [&](const std::vector<FlowVector*>& set) {
    if (static_cast<int>(set.size()) < options.min_vectors_per_region) return;
    std::vector<double> lengths;
    for (const FlowVector* f : set) lengths.push_back(f->length_px);
    const double lq = core::Quantile(lengths, 0.25), uq = core::Quantile(lengths, 0.75);
    const double iqr = uq - lq;
    const double lo = lq - options.iqr_factor * iqr, hi = uq + options.iqr_factor * iqr;
    for (FlowVector* f : set) {
      if (f->length_px < lo || f->length_px > hi) f->kept = false;
    }
  };
  std::vector<FlowVector*> all;
  for (FlowVector& f : *flow) all.push_back(&f);
  prune_lengths(all);
  // Steps 4-5: per region.
  std::vector<FlowVector*> regions[9];
  for (FlowVector& f : *flow) {
    if (f.kept) regions[f.region].push_back(&f);
  }
  for (auto& region : regions) {
    prune_lengths(region);
    region.erase(std::remove_if(region.begin(), region.end(), [](const FlowVector* f) { return !f->kept; }), region.end());
  }
  // Step 6: direction against the region's mean direction.
  for (auto& region : regions) {
    if (static_cast<int>(region.size()) < options.min_vectors_per_region) continue;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    double mean_length = 0.0;
    for (const FlowVector* f : region) {
      sum += (f->curr_px - f->prev_px) / std::max(f->length_px, 1e-12);
      mean_length += f->length_px;
    }
    mean_length /= region.size();
    if (mean_length < options.min_length_for_direction_px || sum.norm() < 1e-9) continue;
    const double mean_deg = std::atan2(sum.y(), sum.x()) * kRadToDeg;
    for (FlowVector* f : region) {
      if (std::abs(WrapDeg(f->direction_deg - mean_deg)) > options.max_direction_deviation_deg) f->kept = false;
    }
  }
  int kept = 0;
  for (const FlowVector& f : *flow) kept += f.kept ? 1 : 0;
  return kept;
}

Eigen::Matrix3d PlaneFromCamRotation(const Eigen::Vector3d& up_in_cam) {
  const Eigen::Vector3d up = up_in_cam.normalized();
  Eigen::Vector3d ahead = Eigen::Vector3d::UnitZ() - up.z() * up;
  if (ahead.norm() < 1e-6) ahead = Eigen::Vector3d::UnitY() - up.y() * up;  // looking straight down/up
  ahead.normalize();
  const Eigen::Vector3d down = -up;
  const Eigen::Vector3d right = down.cross(ahead);
  Eigen::Matrix3d m;
  m.row(0) = right.transpose();
  m.row(1) = down.transpose();
  m.row(2) = ahead.transpose();
  return m;
}

std::optional<SeedMotion> EstimateSeedMotion(const std::vector<FlowVector>& flow, const Eigen::Vector3d& up_in_cam) {
  const Eigen::Matrix3d s = PlaneFromCamRotation(up_in_cam);
  // Figure 4.18: bearing change of the points projected on the ground, left
  // side (regions 0-2) against right side (6-8): forward motion moves them
  // apart (opposite signs), a turn moves both the same way.
  double sum_left = 0, sum_right = 0;
  int n_left = 0, n_right = 0;
  for (const FlowVector& f : flow) {
    if (!f.kept || !f.has_3d) continue;
    const int col = f.region / 3;
    if (col == 1) continue;
    const Eigen::Vector3d p = s * f.prev_in_cam, c = s * f.curr_in_cam;
    const double change = std::atan2(c.x(), c.z()) - std::atan2(p.x(), p.z());
    if (col == 0) sum_left += change, ++n_left;
    else sum_right += change, ++n_right;
  }
  if (n_left == 0 || n_right == 0) return std::nullopt;
  const double turn = 0.5 * (sum_left / n_left + sum_right / n_right);  // radians, positive = left
  // Forward motion: the regions' mean distance ahead before and after
  // (current points turned back into the previous orientation).
  const double c = std::cos(turn), sn = std::sin(turn);
  double sum_p[9] = {0}, sum_c[9] = {0};
  int count[9] = {0};
  for (const FlowVector& f : flow) {
    if (!f.kept || !f.has_3d) continue;
    const Eigen::Vector3d p = s * f.prev_in_cam, q = s * f.curr_in_cam;
    const double z_back = sn * q.x() + c * q.z();  // ahead coordinate of q rotated by `turn` (PlanarMotion's convention)
    sum_p[f.region] += p.z();
    sum_c[f.region] += z_back;
    ++count[f.region];
  }
  double forward = 0.0;
  int regions = 0;
  for (int r = 0; r < 9; ++r) {
    if (count[r] == 0) continue;
    forward += (sum_p[r] - sum_c[r]) / count[r];
    ++regions;
  }
  forward /= regions;
  SeedMotion out;
  out.forward_m = forward;
  out.turn_left_deg = turn * kRadToDeg;
  out.prev_from_cur = PlanarMotion(s, turn, 0.0, forward);
  return out;
}

std::optional<core::Rigid3d> FitRigid(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                                      const std::vector<double>& weights, const Eigen::Matrix3d* plane_from_cam) {
  WS_CHECK(src.size() == dst.size() && src.size() == weights.size(), "FitRigid: size mismatch");
  const size_t need = plane_from_cam ? 2 : 3;
  if (src.size() < need) return std::nullopt;
  double wsum = 0;
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cd = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < src.size(); ++i) {
    cs += weights[i] * src[i];
    cd += weights[i] * dst[i];
    wsum += weights[i];
  }
  if (!(wsum > 0)) return std::nullopt;
  cs /= wsum;
  cd /= wsum;
  core::Rigid3d out = core::Rigid3d::Identity();
  if (plane_from_cam) {
    const Eigen::Matrix3d& s = *plane_from_cam;
    double sc = 0, ss = 0;
    for (size_t i = 0; i < src.size(); ++i) {
      const Eigen::Vector3d a = s * (src[i] - cs), b = s * (dst[i] - cd);
      sc += weights[i] * (a.x() * b.x() + a.z() * b.z());
      ss += weights[i] * (a.x() * b.z() - a.z() * b.x());
    }
    if (std::abs(sc) + std::abs(ss) < 1e-18) return std::nullopt;
    const double theta = std::atan2(ss, sc);
    const double c = std::cos(theta), sn = std::sin(theta);
    const Eigen::Vector3d a = s * cs, b = s * cd;
    // b = R a + t in the plane frame (x, z); no translation along the normal.
    const double tx = b.x() - (c * a.x() - sn * a.z());
    const double tz = b.z() - (sn * a.x() + c * a.z());
    return PlanarMotion(s, theta, tx, tz);
  }
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < src.size(); ++i) h += weights[i] * (src[i] - cs) * (dst[i] - cd).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (svd.singularValues()(1) < 1e-12 * std::max(1.0, svd.singularValues()(0))) return std::nullopt;
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  out.linear() = svd.matrixV() * d * svd.matrixU().transpose();
  out.translation() = cd - out.linear() * cs;
  return out;
}

std::optional<RigidFit> EstimateRigidRansac(const std::vector<PointMatch>& matches, const RigidRansacOptions& o,
                                            const Eigen::Matrix3d* plane_from_cam, const TrackProjection* projection) {
  const int n = static_cast<int>(matches.size());
  if (n < o.min_inliers) return std::nullopt;
  std::vector<double> threshold(n);
  for (int i = 0; i < n; ++i) threshold[i] = InlierThreshold(matches[i], o);
  auto residual = [&](const core::Rigid3d& t, int i) { return (t * matches[i].cur_in_cam - matches[i].ref_in_cam).norm(); };
  auto score = [&](const core::Rigid3d& t, std::vector<uint8_t>* mask) {
    // MSAC: truncated quadratic cost; lower is better.
    double cost = 0;
    int inliers = 0;
    for (int i = 0; i < n; ++i) {
      const double e = residual(t, i) / threshold[i];
      const bool in = e < 1.0;
      if (mask) (*mask)[i] = in;
      cost += in ? e * e : 1.0;
      inliers += in;
    }
    return std::make_pair(cost, inliers);
  };
  std::mt19937_64 rng(o.seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  const int sample_size = plane_from_cam ? 2 : 3;
  double best_cost = std::numeric_limits<double>::infinity();
  core::Rigid3d best = core::Rigid3d::Identity();
  bool found = false;
  std::vector<Eigen::Vector3d> src, dst;
  std::vector<double> w;
  // Adaptive stopping (Hartley and Zisserman, 4.7.1): enough samples for a
  // 99% chance of one all-inlier sample at the best inlier ratio so far.
  int needed = o.iterations;
  for (int it = 0; it < std::min(needed, o.iterations); ++it) {
    int idx[3];
    for (int k = 0; k < sample_size; ++k) idx[k] = pick(rng);
    if (idx[0] == idx[1] || (sample_size == 3 && (idx[2] == idx[0] || idx[2] == idx[1]))) continue;
    const Eigen::Vector3d& a = matches[idx[0]].cur_in_cam;
    const Eigen::Vector3d& b = matches[idx[1]].cur_in_cam;
    if ((a - b).norm() < 0.05) continue;
    if (sample_size == 3) {
      const Eigen::Vector3d& c = matches[idx[2]].cur_in_cam;
      if ((b - a).cross(c - a).norm() < 0.05 * 0.05) continue;  // nearly collinear
    }
    src.clear(), dst.clear(), w.assign(sample_size, 1.0);
    for (int k = 0; k < sample_size; ++k) {
      src.push_back(matches[idx[k]].cur_in_cam);
      dst.push_back(matches[idx[k]].ref_in_cam);
    }
    const std::optional<core::Rigid3d> t = FitRigid(src, dst, w, plane_from_cam);
    if (!t) continue;
    const auto [cost, inliers] = score(*t, nullptr);
    if (cost < best_cost) {
      best_cost = cost, best = *t, found = true;
      const double w = static_cast<double>(inliers) / n;
      const double all_in = std::pow(w, sample_size);
      if (all_in > 1.0 - 1e-12) {
        needed = std::max(it + 1, o.min_iterations);
      } else if (all_in > 1e-12) {
        needed = std::max(o.min_iterations, static_cast<int>(std::ceil(std::log(0.01) / std::log(1.0 - all_in))));
      }
    }
  }
  if (!found) return std::nullopt;
  RigidFit fit;
  fit.inlier_mask.assign(n, 0);
  fit.ref_from_cur = best;
  fit.inliers = score(best, &fit.inlier_mask).second;
  for (int r = 0; r < o.refit_iterations && fit.inliers >= sample_size; ++r) {
    src.clear(), dst.clear(), w.clear();
    for (int i = 0; i < n; ++i) {
      if (!fit.inlier_mask[i]) continue;
      src.push_back(matches[i].cur_in_cam);
      dst.push_back(matches[i].ref_in_cam);
      w.push_back(1.0 / (threshold[i] * threshold[i]));
    }
    const std::optional<core::Rigid3d> t = FitRigid(src, dst, w, plane_from_cam);
    if (!t) break;
    fit.ref_from_cur = *t;
    fit.inliers = score(*t, &fit.inlier_mask).second;
  }
  if (fit.inliers < o.min_inliers) return std::nullopt;
  if (projection && o.reprojection_refinement && o.refinement_iterations > 0) {
    fit.ref_from_cur = RefineReprojection(matches, fit.inlier_mask, fit.ref_from_cur, plane_from_cam, *projection, o,
                                          o.refinement_iterations);
    // Gate on the reprojection error, then polish on the survivors.
    const core::Rigid3d inv = fit.ref_from_cur.inverse();
    int kept = 0;
    for (int i = 0; i < n; ++i) {
      if (!fit.inlier_mask[i]) continue;
      double r[4];
      const bool ok = Reprojection(matches[i], fit.ref_from_cur, inv, *projection, r) &&
                      std::hypot(r[0], r[1]) < o.max_reprojection_px && std::hypot(r[2], r[3]) < o.max_reprojection_px;
      fit.inlier_mask[i] = ok;
      kept += ok;
    }
    if (kept < o.min_inliers) return std::nullopt;
    fit.inliers = kept;
    fit.ref_from_cur = RefineReprojection(matches, fit.inlier_mask, fit.ref_from_cur, plane_from_cam, *projection, o, 2);
    const core::Rigid3d inv2 = fit.ref_from_cur.inverse();
    double sum = 0;
    int terms = 0;
    for (int i = 0; i < n; ++i) {
      double r[4];
      if (!fit.inlier_mask[i] || !Reprojection(matches[i], fit.ref_from_cur, inv2, *projection, r)) continue;
      sum += r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3];
      terms += 2;
    }
    fit.rms_reprojection_px = terms ? std::sqrt(sum / terms) : 0.0;
  }
  return fit;
}

EgoMotion ToEgoMotion(const core::Rigid3d& prev_from_cur, double dt_s, const std::string& method) {
  EgoMotion e;
  e.translation_m = prev_from_cur.translation();
  const Eigen::Quaterniond q = Eigen::Quaterniond(prev_from_cur.rotation()).normalized();
  e.rotation_xyzw = Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
  e.dt_s = dt_s;
  e.method = method;
  return e;
}

core::Rigid3d FromEgoMotion(const EgoMotion& motion) {
  core::Rigid3d t = core::Rigid3d::Identity();
  const Eigen::Vector4d& q = motion.rotation_xyzw;
  t.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
  t.translation() = motion.translation_m;
  return t;
}

// ---- the estimator -------------------------------------------------------------

EgoMotionEstimator::EgoMotionEstimator(EgoMotionOptions options) : options_(std::move(options)) {
  std::string why;
  if (!options_.Check(&why)) core::ThrowInputError("ego-motion options", why);
  Reset();
}

void EgoMotionEstimator::Reset() {
  started_ = false;
  tracks_.clear();
  prev_pyramid_.clear();
  frames_since_tracked_ = 0;
  keyframe_age_ = 0;
  for (int m = 0; m < kMethods; ++m) {
    kf_from_last_[m] = core::Rigid3d::Identity();
    predicted_since_tracked_[m] = core::Rigid3d::Identity();
    step_[m].reset();
    step_dt_s_[m] = 0.0;
  }
  up_in_cam_.reset();
}

void EgoMotionEstimator::Detect(const EgoMotionInput& input, int wanted) {
  if (wanted <= 0) return;
  const FeatureTrackerOptions& t = options_.tracker;
  cv::Mat mask(input.gray.size(), CV_8U, cv::Scalar(0));
  const int b = t.border_px;
  if (input.gray.cols > 2 * b && input.gray.rows > 2 * b) {
    mask(cv::Rect(b, b, input.gray.cols - 2 * b, input.gray.rows - 2 * b)).setTo(255);
  }
  const int radius = std::max(1, static_cast<int>(std::lround(t.corner_min_distance_px)));
  for (const Track& tr : tracks_) cv::circle(mask, cv::Point(cvRound(tr.px.x()), cvRound(tr.px.y())), radius, 0, -1);
  std::vector<cv::Point2f> corners;
  if (t.detect_at_half_resolution) {
    // Shi-Tomasi on the 2x downsampled image (a quarter of the work); the
    // corners are scaled back to full-resolution pixel coordinates.
    cv::Mat half, half_mask;
    cv::pyrDown(input.gray, half);
    cv::resize(mask, half_mask, half.size(), 0, 0, cv::INTER_NEAREST);
    cv::goodFeaturesToTrack(half, corners, wanted, t.corner_quality, 0.5 * t.corner_min_distance_px, half_mask,
                            t.corner_block_size, false);
    for (cv::Point2f& c : corners) c = cv::Point2f(2.0f * c.x + 0.5f, 2.0f * c.y + 0.5f);
  } else {
    cv::goodFeaturesToTrack(input.gray, corners, wanted, t.corner_quality, t.corner_min_distance_px, mask,
                            t.corner_block_size, false);
  }
  for (const cv::Point2f& c : corners) {
    Track tr;
    tr.px = tr.prev_px = tr.ref_px = Eigen::Vector2f(c.x, c.y);
    tracks_.push_back(tr);
  }
}

namespace {

// The EgoMotion::method string of method index m (EgoMotionMethod order).
std::string MethodName(int m) { return EgoMotionMethodName(static_cast<EgoMotionMethod>(m)); }

// Depth assumed where a track's pixel has none (PointAt's fallback).
constexpr double kFallbackDepthM = 2.0;

}  // namespace

bool EgoMotionEstimator::PointOf(const EgoMotionInput& in, bool same_grid, const Eigen::Vector2f& px,
                                 Eigen::Vector3d* p, Eigen::Vector2d* dpx) const {
  return PointAt(in, options_, same_grid, kFallbackDepthM, px.cast<double>(), p, dpx);
}

void EgoMotionEstimator::BuildPyramid(const EgoMotionInput& in, std::vector<cv::Mat>* pyramid) const {
  cv::buildOpticalFlowPyramid(in.gray, *pyramid, cv::Size(options_.tracker.lk_window_px, options_.tracker.lk_window_px),
                              options_.tracker.lk_max_level, true);
}

void EgoMotionEstimator::AverageUp(const EgoMotionInput& in) {
  if (!in.plane) return;
  const Eigen::Vector3d n = in.plane->normal_in_cam.normalized();
  if (!up_in_cam_ || std::acos(std::clamp(up_in_cam_->dot(n), -1.0, 1.0)) * kRadToDeg > options_.max_plane_change_deg) {
    up_in_cam_ = n;
  } else {
    const double a = std::min(1.0, 1.0 / (options_.plane_average_s * in.frame_rate_hz));
    up_in_cam_ = ((1.0 - a) * *up_in_cam_ + a * n).normalized();
  }
}

void EgoMotionEstimator::Start(const EgoMotionInput& in, bool same_grid, EgoMotionResult* result) {
  BuildPyramid(in, &prev_pyramid_);
  prev_size_ = in.gray.size();
  Detect(in, options_.tracker.max_features);
  result->detected = static_cast<int>(tracks_.size());
  for (Track& tr : tracks_) {
    Eigen::Vector2d dpx;
    tr.has_ref = tr.has_prev = PointOf(in, same_grid, tr.px, &tr.ref_in_cam, &dpx);
    tr.prev_in_cam = tr.ref_in_cam;
    if (tr.has_ref) result->points.push_back({tr.px.cast<double>(), dpx, tr.ref_in_cam.z()});
  }
  result->new_keyframe = result->tracked = true;
  result->tracks = static_cast<int>(tracks_.size());
  started_ = true;
  last_timestamp_s_ = last_tracked_timestamp_s_ = in.timestamp_s;
  last_index_ = in.index;
}

void EgoMotionEstimator::Predict(double dt, EgoMotionResult* result) {
  for (int m = 0; m < kMethods; ++m) {
    core::Rigid3d pred = core::Rigid3d::Identity();
    if (step_[m] && step_dt_s_[m] > 0) pred = ScaleMotion(*step_[m], dt / step_dt_s_[m]);
    predicted_since_tracked_[m] = predicted_since_tracked_[m] * pred;
    result->by_method[m] = ToEgoMotion(pred, dt, MethodName(m));
  }
  result->tracks = static_cast<int>(tracks_.size());
}

std::vector<cv::Point2f> EgoMotionEstimator::PredictedPositions(const EgoMotionInput& in, double tracked_dt) const {
  // The constant velocity of the primary method, else of the first method
  // (planar, rigid, seed flow) that has one.
  const int primary = static_cast<int>(options_.primary);
  std::optional<core::Rigid3d> cur_from_prev_pred;
  for (int m : {primary, 2, 1, 0}) {
    if (step_[m] && step_dt_s_[m] > 0) {
      cur_from_prev_pred = ScaleMotion(*step_[m], tracked_dt / step_dt_s_[m]).inverse();
      break;
    }
  }
  const core::Rigid3d track_from_depth = in.depth_from_track.inverse();
  std::vector<cv::Point2f> p1;
  for (const Track& tr : tracks_) {
    Eigen::Vector2d guess = tr.px.cast<double>();
    if (cur_from_prev_pred) {
      const Eigen::Vector3d x_prev = tr.has_prev ? tr.prev_in_cam
                                                 : Eigen::Vector3d(in.depth_from_track * (in.track_camera.Unproject(tr.px.cast<double>()) * 3.0));
      const Eigen::Vector3d x = track_from_depth * (*cur_from_prev_pred * x_prev);
      if (x.z() > 0.1) {
        const Eigen::Vector2d g = in.track_camera.Project(x);
        if (in.track_camera.InImage(g)) guess = g;
      }
    }
    p1.emplace_back(static_cast<float>(guess.x()), static_cast<float>(guess.y()));
  }
  return p1;
}

void EgoMotionEstimator::TrackFeatures(const EgoMotionInput& in, const std::vector<cv::Mat>& pyramid, double tracked_dt) {
  const FeatureTrackerOptions& to = options_.tracker;
  const cv::Size win(to.lk_window_px, to.lk_window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, to.lk_max_iterations, to.lk_epsilon_px);
  std::vector<cv::Point2f> p0, pb;
  p0.reserve(tracks_.size());
  for (const Track& tr : tracks_) p0.emplace_back(tr.px.x(), tr.px.y());
  std::vector<cv::Point2f> p1 = PredictedPositions(in, tracked_dt);
  std::vector<uint8_t> status, status_back;
  std::vector<float> err;
  if (!p0.empty()) {
    cv::calcOpticalFlowPyrLK(prev_pyramid_, pyramid, p0, p1, status, err, win, to.lk_max_level, criteria,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    pb = p0;
    cv::calcOpticalFlowPyrLK(pyramid, prev_pyramid_, p1, pb, status_back, err, win, to.lk_max_level, criteria,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
  }
  std::vector<Track> alive;
  alive.reserve(tracks_.size());
  const double max_u = in.gray.cols - 1.0, max_v = in.gray.rows - 1.0;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (!status[i] || !status_back[i]) continue;
    const double fb = std::hypot(pb[i].x - p0[i].x, pb[i].y - p0[i].y);
    if (!(fb <= to.max_forward_backward_px)) continue;
    if (!(p1[i].x >= 0 && p1[i].y >= 0 && p1[i].x <= max_u && p1[i].y <= max_v)) continue;
    Track tr = tracks_[i];
    tr.px = Eigen::Vector2f(p1[i].x, p1[i].y);
    alive.push_back(tr);
  }
  tracks_.swap(alive);
}

void EgoMotionEstimator::MeasureTracks(const EgoMotionInput& in, bool same_grid, TrackPoints* points,
                                       EgoMotionResult* result) const {
  points->cur.resize(tracks_.size());
  points->has_cur.assign(tracks_.size(), 0);
  std::vector<Eigen::Vector3d>& cur = points->cur;
  std::vector<uint8_t>& has_cur = points->has_cur;
  std::vector<FlowVector>& flow = result->flow;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    const Track& tr = tracks_[i];
    Eigen::Vector2d dpx;
    has_cur[i] = PointOf(in, same_grid, tr.px, &cur[i], &dpx);
    if (has_cur[i]) result->points.push_back({tr.px.cast<double>(), dpx, cur[i].z()});
    FlowVector f;
    f.prev_px = tr.prev_px.cast<double>();
    f.curr_px = tr.px.cast<double>();
    f.has_3d = has_cur[i] && tr.has_prev;
    if (f.has_3d) f.prev_in_cam = tr.prev_in_cam, f.curr_in_cam = cur[i];
    flow.push_back(f);
    if (!has_cur[i]) continue;
    if (tr.has_ref) points->matches.push_back({tr.ref_in_cam, cur[i], tr.ref_px.cast<double>(), tr.px.cast<double>()});
    if (tr.has_prev)
      points->prev_matches.push_back({tr.prev_in_cam, cur[i], tr.prev_px.cast<double>(), tr.px.cast<double>()});
  }
}

bool EgoMotionEstimator::Wanted(int m) const {
  return options_.alternatives || static_cast<int>(options_.primary) == m;
}

void EgoMotionEstimator::EstimateMotions(const EgoMotionInput& in, const TrackPoints& points, EgoMotionResult* result,
                                         std::optional<core::Rigid3d>* since_tracked) {
  if (Wanted(0) && up_in_cam_) {
    result->seed_kept = PruneFlowSeed(&result->flow, in.gray.cols, in.gray.rows, options_.pruning);
    if (const std::optional<SeedMotion> s = EstimateSeedMotion(result->flow, *up_in_cam_)) {
      since_tracked[0] = s->prev_from_cur;
      result->inliers[0] = result->seed_kept;
    }
  }
  TrackProjection projection;
  projection.track_camera = in.track_camera;
  projection.track_from_depth = in.depth_from_track.inverse();
  const Eigen::Matrix3d plane_from_cam = up_in_cam_ ? PlaneFromCamRotation(*up_in_cam_) : Eigen::Matrix3d::Identity();
  for (int m = 1; m <= 2; ++m) {
    if (!Wanted(m) || (m == 2 && !up_in_cam_)) continue;
    const std::vector<PointMatch>& set = options_.keyframes ? points.matches : points.prev_matches;
    const std::optional<RigidFit> fit =
        EstimateRigidRansac(set, options_.ransac, m == 2 ? &plane_from_cam : nullptr, &projection);
    if (!fit) continue;
    result->inliers[m] = fit->inliers;
    since_tracked[m] = options_.keyframes ? kf_from_last_[m].inverse() * fit->ref_from_cur : fit->ref_from_cur;
    if (options_.keyframes) kf_from_last_[m] = fit->ref_from_cur;
  }
}

bool EgoMotionEstimator::ApplyMotions(const std::optional<core::Rigid3d>* since_tracked, double dt, double tracked_dt,
                                      EgoMotionResult* result) {
  bool failed = false;
  for (int m = 0; m < kMethods; ++m) {
    if (!Wanted(m)) continue;
    if (!since_tracked[m]) {
      failed = true;
      step_[m].reset();
      predicted_since_tracked_[m] = core::Rigid3d::Identity();
      continue;
    }
    const core::Rigid3d out = predicted_since_tracked_[m].inverse() * *since_tracked[m];
    result->by_method[m] = ToEgoMotion(out, dt, MethodName(m));
    step_[m] = *since_tracked[m];
    step_dt_s_[m] = tracked_dt;
    predicted_since_tracked_[m] = core::Rigid3d::Identity();
  }
  return failed;
}

bool EgoMotionEstimator::AdvanceTracks(const TrackPoints& points, bool failed, EgoMotionResult* result) {
  int with_ref = 0;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    Track& tr = tracks_[i];
    tr.prev_px = tr.px;
    tr.has_prev = points.has_cur[i];
    if (points.has_cur[i]) tr.prev_in_cam = points.cur[i];
    with_ref += (tr.has_ref && points.has_cur[i]) ? 1 : 0;
  }
  const bool anchor = !options_.keyframes || failed || with_ref < options_.tracker.min_features ||
                      keyframe_age_ >= std::max(1, core::FramesIn(options_.max_keyframe_age_s, frame_rate_hz_));
  if (!anchor) return false;
  // The current frame becomes the keyframe: tracks re-anchored on their current 3D.
  for (size_t i = 0; i < tracks_.size(); ++i) {
    Track& tr = tracks_[i];
    tr.ref_px = tr.px;
    tr.has_ref = points.has_cur[i];
    if (points.has_cur[i]) tr.ref_in_cam = points.cur[i];
  }
  for (int m = 0; m < kMethods; ++m) kf_from_last_[m] = core::Rigid3d::Identity();
  keyframe_age_ = 0;
  result->new_keyframe = true;
  return true;
}

void EgoMotionEstimator::Redetect(const EgoMotionInput& in, bool same_grid, EgoMotionResult* result) {
  const FeatureTrackerOptions& to = options_.tracker;
  const int have = static_cast<int>(tracks_.size());
  if (!(options_.keyframes ? have < to.max_features : have < to.min_features)) return;
  Detect(in, to.max_features - have);
  result->detected = static_cast<int>(tracks_.size()) - have;
  for (size_t i = have; i < tracks_.size(); ++i) {
    Track& tr = tracks_[i];
    Eigen::Vector2d dpx;
    tr.has_ref = tr.has_prev = PointOf(in, same_grid, tr.px, &tr.ref_in_cam, &dpx);
    tr.prev_in_cam = tr.ref_in_cam;
  }
}

EgoMotionResult EgoMotionEstimator::Process(const EgoMotionInput& in) {
  EgoMotionResult result;
  frame_rate_hz_ = in.frame_rate_hz;
  WS_CHECK(in.gray.type() == CV_8U, "ego-motion input image must be CV_8U");
  const bool same_grid = SameGrid(in);
  const double dt = in.timestamp_s - last_timestamp_s_;
  if (started_ && (in.index != last_index_ + 1 || !(dt > 0.0) || dt > options_.max_gap_s ||
                   in.gray.size() != prev_size_)) {
    Reset();
  }
  AverageUp(in);  // the ground normal averaged over frames (rigid mount)
  if (!started_) {
    Start(in, same_grid, &result);
    return result;
  }
  last_timestamp_s_ = in.timestamp_s;
  last_index_ = in.index;
  ++frames_since_tracked_;
  if (frames_since_tracked_ < options_.track_every_n_frames) {
    Predict(dt, &result);  // not a tracked frame: constant-velocity prediction
    return result;
  }
  const double tracked_dt = in.timestamp_s - last_tracked_timestamp_s_;
  frames_since_tracked_ = 0;
  ++keyframe_age_;
  result.tracked = true;
  // Track (LK forward, backward check), 3D at the current frame, the motion
  // since the last tracked frame per method.
  std::vector<cv::Mat> pyramid;
  BuildPyramid(in, &pyramid);
  TrackFeatures(in, pyramid, tracked_dt);
  TrackPoints points;
  MeasureTracks(in, same_grid, &points, &result);
  result.with_depth = static_cast<int>(options_.keyframes ? points.matches.size() : points.prev_matches.size());
  std::optional<core::Rigid3d> since_tracked[kMethods];
  EstimateMotions(in, points, &result, since_tracked);
  const bool failed = ApplyMotions(since_tracked, dt, tracked_dt, &result);
  // Bookkeeping: previous tracked frame, keyframe, re-detection (the seed's
  // minimum feature count; with keyframes every new keyframe is topped up to
  // the maximum).
  if (AdvanceTracks(points, failed, &result)) Redetect(in, same_grid, &result);
  prev_pyramid_.swap(pyramid);
  prev_size_ = in.gray.size();
  last_tracked_timestamp_s_ = in.timestamp_s;
  result.tracks = static_cast<int>(tracks_.size());
  return result;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, FeatureTrackerOptions* o, core::OptionRegistry* r) {
  r->AddInt(prefix + "max_features", &o->max_features, 8, 100000, "",
            "Most feature tracks kept; each new keyframe is topped up to this many Shi-Tomasi corners (seed 5.4.8)");
  r->AddInt(prefix + "min_features", &o->min_features, 3, 100000, "",
            "Corners are re-detected (a new keyframe) when fewer tracks than this survive; at most max_features (seed "
            "5.4.8)");
  r->AddDouble(
      prefix + "corner_quality", &o->corner_quality, 0.0, 1.0, "",
      "Shi-Tomasi corners (Shi and Tomasi 1994): least minimum eigenvalue relative to the best corner's, in (0, 1)");
  r->AddDouble(prefix + "corner_min_distance_px", &o->corner_min_distance_px, 0.0, 512.0, "px",
               "Least spacing (px) between detected corners, and between new corners and existing tracks");
  r->AddInt(prefix + "corner_block_size", &o->corner_block_size, 3, 63, "px",
            "Side (px) of the window over which the Shi-Tomasi corner measure is computed");
  r->AddInt(prefix + "lk_window_px", &o->lk_window_px, 5, 255, "px",
            "Side (px, odd) of the pyramidal Lucas-Kanade window (Bouguet 2000); 15 tracks as well as OpenCV's 21 at "
            "half the cost");
  r->AddInt(prefix + "lk_max_level", &o->lk_max_level, 0, 6, "",
            "Pyramid levels above the base for Lucas-Kanade tracking; 2 suffice at 30 fps with the constant-velocity "
            "prediction");
  r->AddInt(prefix + "lk_max_iterations", &o->lk_max_iterations, 1, 1000, "",
            "Most Lucas-Kanade iterations per track and pyramid level (with lk_epsilon_px, the stop criteria)");
  r->AddDouble(prefix + "lk_epsilon_px", &o->lk_epsilon_px, 0.0, 1.0, "px",
               "Lucas-Kanade stops iterating on a track once its update is smaller than this (px)");
  r->AddDouble(
      prefix + "max_forward_backward_px", &o->max_forward_backward_px, 0.0, 100.0, "px",
      "A track is dropped when tracking it back lands farther than this (px) from its start (Kalal et al. 2010)");
  r->AddBool(
      prefix + "detect_at_half_resolution", &o->detect_at_half_resolution,
      "Detect corners on the 2x downsampled image (4x cheaper); the tracking itself still runs at full resolution");
  r->AddInt(prefix + "border_px", &o->border_px, 0, 512, "px",
            "No corners are detected within this distance (px) of the image border");
}

void RegisterOptions(const std::string& prefix, FlowPruningOptions* o, core::OptionRegistry* r) {
  r->AddDouble(prefix + "iqr_factor", &o->iqr_factor, 0.0, 10.0, "",
               "Seed flow pruning (4.2.9 step 3): keep flow lengths within [LQ - k IQR, UQ + k IQR], k = this");
  r->AddDouble(prefix + "max_direction_deviation_deg", &o->max_direction_deviation_deg, 0.0, 180.0, "deg",
               "Seed flow pruning (step 6): drop vectors whose direction differs from their region's mean by more than "
               "this (deg)");
  r->AddInt(
      prefix + "min_vectors_per_region", &o->min_vectors_per_region, 1, 10000, "",
      "Seed flow pruning: image regions with fewer flow vectors than this keep them all (too few for statistics)");
  r->AddDouble(prefix + "min_length_for_direction_px", &o->min_length_for_direction_px, 0.0, 100.0, "px",
               "Seed flow pruning: regions whose mean flow is shorter than this (px) skip the direction test");
}

void RegisterOptions(const std::string& prefix, RigidRansacOptions* o, core::OptionRegistry* r) {
  r->AddInt(prefix + "iterations", &o->iterations, 1, 100000, "",
            "Most RANSAC samples of the rigid and planar estimators; fewer once an all-inlier sample is 99% certain");
  r->AddInt(prefix + "min_iterations", &o->min_iterations, 1, 100000, "",
            "Fewest RANSAC samples of the rigid and planar estimators, whatever the inlier ratio; at most iterations");
  r->AddDouble(prefix + "inlier_base_m", &o->inlier_base_m, 0.0, 1.0, "m",
               "3D inlier test: a track's residual within this (m) + inlier_per_m2 x depth^2 (of the farther point)");
  r->AddDouble(
      prefix + "inlier_per_m2", &o->inlier_per_m2, 0.0, 1.0, "1/m",
      "3D inlier test, depth-squared part: 0.01 = 3.5 sigma of Kinect depth noise (Khoshelham & Oude Elberink 2012)");
  r->AddInt(prefix + "min_inliers", &o->min_inliers, 3, 10000, "",
            "A motion needs at least this many inlier tracks (after RANSAC and the reprojection gate), else none is "
            "reported");
  r->AddInt(prefix + "refit_iterations", &o->refit_iterations, 0, 100, "",
            "Weighted least-squares re-fits of the motion on its inliers (weights 1 / threshold^2)");
  r->AddBool(prefix + "reprojection_refinement", &o->reprojection_refinement,
             "Refine the motion by Gauss-Newton on the reprojection errors in both images after the 3D fit");
  r->AddInt(prefix + "refinement_iterations", &o->refinement_iterations, 0, 100, "",
            "Gauss-Newton iterations of the reprojection refinement; 0 = no refinement");
  r->AddDouble(prefix + "huber_px", &o->huber_px, 0.0, 100.0, "px",
               "Huber threshold (px) of the robust weights in the reprojection refinement");
  r->AddDouble(
      prefix + "max_reprojection_px", &o->max_reprojection_px, 0.0, 100.0, "px",
      "After the refinement, tracks whose reprojection error exceeds this (px) in either image are not inliers");
  r->AddUInt64(prefix + "seed", &o->seed, "Seed of the RANSAC sampler of the rigid and planar ego-motion estimators");
}

void RegisterOptions(const std::string& prefix, EgoMotionOptions* o, core::OptionRegistry* r) {
  r->AddBool(prefix + "enabled", &o->enabled,
             "Estimate the ego-motion from tracked image features with depth (used by obstacle tracking, door memory, "
             "time to contact)");
  r->AddEnum<EgoMotionMethod>(prefix + "primary", &o->primary,
                              {{"seed_flow", EgoMotionMethod::kSeedFlow},
                               {"rigid_ransac", EgoMotionMethod::kRigid},
                               {"planar_ransac", EgoMotionMethod::kPlanar}},
                              "Estimator reported as ego_motion (the others go to ego_motion_alternatives); planar "
                              "falls back to rigid without a floor");
  r->AddBool(prefix + "alternatives", &o->alternatives,
             "Also run the other two estimators and report their motions in ego_motion_alternatives");
  r->AddInt(prefix + "track_every_n_frames", &o->track_every_n_frames, 1, 1000, "",
            "Track features every n-th frame (the seed: 5, 5.4.8); frames in between report the constant-velocity "
            "prediction");
  r->AddBool(prefix + "keyframes", &o->keyframes,
             "Estimate against the keyframe where the tracks were last anchored (no drift between re-detections); "
             "false: the previous frame");
  r->AddDouble(prefix + "max_keyframe_age_s", &o->max_keyframe_age_s, 0.01, 60.0, "s",
               "A new keyframe is taken at the latest when the keyframe is this old (s, in frames of the source's rate)");
  r->AddDouble(prefix + "min_depth_m", &o->min_depth_m, 0.0, 20.0, "m",
               "Tracks nearer than this depth (m) get no 3D point and take no part in the motion estimate");
  r->AddDouble(prefix + "max_depth_m", &o->max_depth_m, 0.0, 20.0, "m",
               "Tracks farther than this depth (m) get no 3D point and take no part in the motion estimate (the seed "
               "pruned them)");
  r->AddDouble(prefix + "max_relative_depth_step", &o->max_relative_depth_step, 0.0, 1.0, "",
               "A track's depth is bilinear in 4 neighbours that must agree within this fraction; rejects corners on "
               "depth edges");
  r->AddDouble(prefix + "max_gap_s", &o->max_gap_s, 0.0, 10.0, "s",
               "A time step longer than this (s) between frames, or a skipped frame index, restarts the tracking");
  r->AddDouble(prefix + "plane_average_s", &o->plane_average_s, 0.01, 60.0, "s",
               "Planar estimator: time constant (s) of the running average of the ground normal (the mount is rigid)");
  r->AddDouble(
      prefix + "max_plane_change_deg", &o->max_plane_change_deg, 0.0, 90.0, "deg",
      "Planar estimator: a ground normal more than this (deg) from the average (a ramp) restarts the running average");
  r->AddBool(prefix + "stereo_raw_disparity", &o->stereo_raw_disparity,
             "Stereo: track depths from the sensor's raw disparity, not the cleaned hole-filled one (interpolation "
             "hurt the seed, 5.6)");
  RegisterOptions(prefix + "tracker.", &o->tracker, r);
  RegisterOptions(prefix + "pruning.", &o->pruning, r);
  RegisterOptions(prefix + "ransac.", &o->ransac, r);
}

}  // namespace wheelsight::detect
