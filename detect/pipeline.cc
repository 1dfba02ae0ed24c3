#include "detect/pipeline.h"

#include <tbb/parallel_invoke.h>

#include <chrono>
#include <opencv2/imgproc.hpp>

#include "core/check.h"

namespace wheelsight::detect {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The previous camera's pose in this one, from this frame's ego-motion.
core::Rigid3d PrevCamFromCam(const EgoMotion& e) {
  core::Rigid3d prev_cam_from_cam = core::Rigid3d::Identity();
  prev_cam_from_cam.linear() =
      Eigen::Quaterniond(e.rotation_xyzw[3], e.rotation_xyzw[0], e.rotation_xyzw[1], e.rotation_xyzw[2])
          .normalized()
          .toRotationMatrix();
  prev_cam_from_cam.translation() = e.translation_m;
  return prev_cam_from_cam;
}

}  // namespace

bool PipelineOptions::Check(std::string* why) const {
  if (!(stereo_disparity_sigma_px >= 0.0)) {
    if (why) *why = "stereo_disparity_sigma_px must be >= 0";
    return false;
  }
  return disparity_cleanup.Check(why) && ground_plane.Check(why) && floor_points.Check(why) &&
         ground_classifier.Check(why) && obstacles.Check(why) && obstacle_tracking.Check(why) && top_down_map.Check(why) && ego_motion.Check(why) &&
         time_to_contact.Check(why) && hazards.Check(why);
}

PipelineOptions PipelineOptions::ForSensor(const std::string& sensor) {
  PipelineOptions options;
  if (sensor == "bumblebee2" || sensor.rfind("stereo", 0) == 0) {
    // Stereo: noisier depth, a wider inlier band for the plane fit.
    options.ground_plane.inlier_threshold_m = 0.03;
    // The truth's ground band is 2 cm (a 5 deg ramp's foot); the stereo
    // height noise is below 1 cm within 3 m, the noise term widens it beyond:
    // 2.5 cm labelled 2-5 mm more of the ramp (FP 1.7 % on ramp, 0.3 % at 2 cm).
    options.ground_classifier.height_threshold_m = 0.02;
    // Window matching puts the floor's disparity on the untextured wall base.
    options.ground_classifier.untextured_edge_test = true;
    options.ground_classifier.slope_keep_height_m = 0.0;
    // Stereo mismatch blobs flicker at near-constant disparity: nothing
    // unconfirmed is reported (ObstacleTemporalOptions).
    options.obstacle_tracking.confirm_drop_without_history = true;
  } else if (sensor == "tum" || sensor.rfind("live", 0) == 0) {
    // Real, uncalibrated Kinect depth (TUM RGB-D at the default intrinsics, a
    // live device): its systematic depth distortion bends the floor by
    // several cm towards the image edges (Smisek et al. 2011; Herrera et al.
    // 2012), beyond the simulated sensor's random noise.
    options.ground_classifier.height_threshold_m = 0.05;
    options.ground_plane.inlier_threshold_m = 0.03;
    // With a 5 cm band the slope test is what keeps furniture feet off the
    // floor: test every candidate (with the exemption near the plane, TUM's
    // desk and chairs took 0.3-0.4 % ground, NYU's box and table 4-5 %).
    options.ground_classifier.slope_keep_height_m = 0.0;
    // The hole-tolerant opening keeps the simulated Kinect's far-floor dots;
    // on real frames the holes sit at object edges, and keeping the islands
    // there left slivers on TUM's desk (0.19 % of it ground; plain opening 0).
    options.ground_classifier.opening_ignores_holes = false;
  }
  options.hazards = HazardOptions::ForSensor(sensor);
  return options;
}

Pipeline::Pipeline(PipelineOptions options) : options_(std::move(options)) {
  std::string why;
  if (!options_.Check(&why)) core::ThrowInputError("pipeline options", why);
  ego_motion_.emplace(options_.ego_motion);
  time_to_contact_.emplace(options_.time_to_contact);
  obstacle_tracker_ = ObstacleTracker(options_.obstacle_tracking);
}

void Pipeline::Reset() {
  previous_plane_.reset();
  reference_height_m_.reset();
  reference_normal_in_cam_.reset();
  ego_motion_->Reset();
  time_to_contact_->Reset();
  obstacle_tracker_.Reset();
  door_memory_.Reset();
}

bool Pipeline::RunEgoMotion(const core::Frame& frame, Detections* detections) {
  if (!options_.ego_motion.enabled) return false;
  const auto t = Clock::now();
  const bool stereo = !frame.disparity_px.empty() && frame.baseline_m > 0.0;
  const cv::Mat depth_override = stereo && !options_.ego_motion.stereo_raw_disparity ? last_.depth_m : cv::Mat();
  const std::optional<EgoMotionInput> input =
      TryMakeEgoMotionInput(frame, detections->ground_plane, options_.ego_motion, depth_override, nullptr);
  if (!input) {
    // Nothing to track on (e.g. depth only): no motion, tracking restarts.
    ego_motion_->Reset();
    time_to_contact_->Reset();
    detections->timing_ms["ego_motion"] = MsSince(t);
    return false;
  }
  last_.ego_motion = ego_motion_->Process(*input);
  const int primary = static_cast<int>(options_.ego_motion.primary);
  const int rigid = static_cast<int>(EgoMotionMethod::kRigid);
  int chosen = primary;
  if (!last_.ego_motion.by_method[primary] && options_.ego_motion.primary == EgoMotionMethod::kPlanar) chosen = rigid;
  detections->ego_motion = last_.ego_motion.by_method[chosen];
  for (int m = 0; m < 3; ++m) {
    if (m != chosen && options_.ego_motion.alternatives && last_.ego_motion.by_method[m]) {
      detections->ego_motion_alternatives.push_back(*last_.ego_motion.by_method[m]);
    }
  }
  detections->timing_ms["ego_motion"] = MsSince(t);
  return true;
}

void Pipeline::RunTimeToContact(Detections* detections) {
  const auto t = Clock::now();
  // Time to contact (eq. 3.1) with the nearest corridor obstacle.
  if (last_.floor) {
    std::optional<Eigen::Vector3d> nearest_point;
    for (const Obstacle& o : detections->obstacles) {
      if (o.in_corridor && detections->nearest_obstacle_m && o.distance_m == *detections->nearest_obstacle_m) {
        nearest_point = o.nearest_in_floor;
      }
    }
    const std::optional<double> ttc = time_to_contact_->Update(
        detections->ego_motion, last_.floor->floor_from_cam_linear(), detections->nearest_obstacle_m, nearest_point);
    if (detections->ego_motion) detections->ego_motion->time_to_contact_s = ttc;
  } else {
    time_to_contact_->Reset();
  }
  detections->timing_ms["ego_motion"] += MsSince(t);
}

const RayTable& Pipeline::Rays(const core::PinholeCamera& camera) {
  if (!rays_.Matches(camera)) rays_ = RayTable(camera);
  return rays_;
}

cv::Mat ColorOnDepthGrid(const core::Frame& frame, const cv::Mat& depth_m, const RayTable& rays) {
  const cv::Size grid = depth_m.size();
  if (!frame.left.empty() && frame.left.size() == grid) {
    if (frame.left.type() == CV_8UC3) return frame.left;
    cv::Mat bgr;
    if (frame.left.type() == CV_8U) cv::cvtColor(frame.left, bgr, cv::COLOR_GRAY2BGR);
    return bgr;
  }
  if (frame.color_bgr.empty() || frame.color_bgr.type() != CV_8UC3) return cv::Mat();
  if (frame.color_bgr.size() == grid && frame.color_camera == frame.depth_camera &&
      frame.depth_from_color.isApprox(core::Rigid3d::Identity(), 1e-12)) {
    return frame.color_bgr;
  }
  const core::Rigid3d color_from_depth = frame.depth_from_color.inverse();
  cv::Mat out = cv::Mat::zeros(grid, CV_8UC3);
  for (int v = 0; v < grid.height; ++v) {
    const float* d = depth_m.ptr<float>(v);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(v);
    for (int u = 0; u < grid.width; ++u) {
      if (!(d[u] > 0.0f)) continue;
      const Eigen::Vector3d in_color = color_from_depth * rays.Point(u, v, d[u]);
      if (in_color.z() <= 0.0) continue;
      const Eigen::Vector2d px = frame.color_camera.Project(in_color);
      const int cu = static_cast<int>(std::lround(px.x())), cv_ = static_cast<int>(std::lround(px.y()));
      if (cu < 0 || cv_ < 0 || cu >= frame.color_bgr.cols || cv_ >= frame.color_bgr.rows) continue;
      o[u] = frame.color_bgr.at<cv::Vec3b>(cv_, cu);
    }
  }
  return out;
}

Detections Pipeline::Process(const core::Frame& frame) {
  const auto start = Clock::now();
  const std::string where = "frame " + std::to_string(frame.index) + " (t=" + std::to_string(frame.timestamp_s) + ")";
  Detections detections;
  detections.timestamp_s = frame.timestamp_s;
  last_ = PipelineIntermediates();
  const core::PinholeCamera& camera = frame.depth_camera;
  camera.Validate(where + " depth camera");

  // --- depth (stereo: cleanup of the disparity, then z = f B / d) -----------
  const bool stereo = !frame.disparity_px.empty() && frame.baseline_m > 0.0;
  GroundClassifierOptions classifier_options = options_.ground_classifier;
  if (stereo) {
    if (frame.disparity_px.type() != CV_32F || frame.disparity_px.cols != camera.width ||
        frame.disparity_px.rows != camera.height) {
      core::ThrowInputError(where, "disparity is not CV_32F on the depth camera's " + std::to_string(camera.width) +
                                       "x" + std::to_string(camera.height) + " grid");
    }
    const auto t = Clock::now();
    if (options_.clean_disparity) {
      last_.cleanup = CleanDisparity(frame.disparity_px, options_.disparity_cleanup);
      last_.disparity_px = last_.cleanup.disparity_px;
    } else {
      last_.disparity_px = frame.disparity_px;
    }
    last_.depth_m = DepthFromDisparity(last_.disparity_px, camera.fx, frame.baseline_m);
    classifier_options.depth_noise_per_m = options_.stereo_disparity_sigma_px / (camera.fx * frame.baseline_m);
    detections.timing_ms["disparity_cleanup"] = MsSince(t);
  } else {
    if (frame.depth_m.empty()) core::ThrowInputError(where, "has neither depth nor stereo disparity");
    if (frame.depth_m.type() != CV_32F || frame.depth_m.cols != camera.width || frame.depth_m.rows != camera.height) {
      core::ThrowInputError(where, "depth is not CV_32F on the depth camera's " + std::to_string(camera.width) + "x" +
                                       std::to_string(camera.height) + " grid");
    }
    last_.depth_m = frame.depth_m;
  }
  const cv::Mat& depth = last_.depth_m;
  const RayTable& rays = Rays(camera);

  // --- ground plane ---------------------------------------------------------
  auto t = Clock::now();
  PlanePrior prior;
  if (frame.gravity_in_cam && frame.gravity_in_cam->norm() > 1e-9) {
    prior.up_from_gravity_in_cam = -frame.gravity_in_cam->normalized();
  }
  if (previous_plane_ && frame.index > previous_index_ &&
      frame.index - previous_index_ <= options_.ground_plane.max_prior_age_frames) {
    prior.previous = previous_plane_;
  }
  if (reference_height_m_ && frame.index > reference_index_ &&
      frame.index - reference_index_ <= options_.ground_plane.max_reference_age_frames) {
    prior.reference_height_m = reference_height_m_;
    prior.reference_normal_in_cam = reference_normal_in_cam_;
  }
  if (stereo && options_.ground_plane.method == GroundPlaneMethod::kVDisparity) {
    last_.ground_plane = EstimateGroundPlaneVDisparity(last_.disparity_px, depth, rays, prior, options_.ground_plane);
  } else {
    last_.ground_plane = EstimateGroundPlaneRansac(depth, rays, prior, frame.index, options_.ground_plane);
  }
  detections.timing_ms["ground_plane"] = MsSince(t);
  detections.ground_plane = last_.ground_plane.plane;
  if (detections.ground_plane) {
    previous_plane_ = detections.ground_plane;
    previous_index_ = frame.index;
    // The reference plane follows well-supported planes only, slowly; any plane keeps it alive.
    UpdatePlaneReference(last_.ground_plane, options_.ground_plane, &reference_height_m_, &reference_normal_in_cam_);
    reference_index_ = frame.index;
  }

  if (!detections.ground_plane) {
    // No floor in view: no ground, no floor frame, no obstacles in it.
    detections.ground_mask = cv::Mat::zeros(depth.size(), CV_8U);
    obstacle_tracker_.Reset();  // no floor frame to keep the obstacles in
    // Drop-offs and stairs on the last plane found
    // (HazardOptions::held_floor_max_frames; rigid mount): at the edge only
    // the floor below is in view, and stopped 1 m before stairs no floor at
    // all (the Kinect's lowest ray meets the floor 1.02 m ahead).
    if (previous_plane_ && (options_.hazards.drop_offs || options_.hazards.stairs) && frame.index > previous_index_ &&
        frame.index - previous_index_ <= options_.hazards.held_floor_max_frames) {
      const FloorFrame held(*previous_plane_);
      HazardStageInput hazard_input;
      hazard_input.frame = &frame;
      hazard_input.depth_m = depth;
      hazard_input.points_in_floor = ComputeFloorPoints(depth, rays, held, options_.floor_points);
      hazard_input.ground_mask = detections.ground_mask;
      hazard_input.rays = &rays;
      hazard_input.floor = &held;
      hazard_input.depth_noise_per_m = classifier_options.depth_noise_per_m;
      HazardOptions held_options = options_.hazards;
      held_options.doors = false;  // a doorway needs its wall beside it, in view with the floor
      RunHazardStages(hazard_input, held_options, &detections, &last_.hazards);
    }
    if (RunEgoMotion(frame, &detections)) RunTimeToContact(&detections);
    detections.timing_ms["total"] = MsSince(start);
    return detections;
  }

  // Two branches at a time on the TBB pool (PipelineOptions::concurrent_stages):
  // [floor frame, ground classification, obstacles] beside [ego-motion], then
  // [lines, drop-offs, stairs, doors] beside [obstacles across frames, time to
  // contact, top-down map]. Each branch writes its own Detections (merged
  // below) and its own members of last_; the results do not depend on the order.
  auto run_both = [&](const auto& a, const auto& b) {
    if (options_.concurrent_stages) {
      tbb::parallel_invoke(a, b);
    } else {
      a();
      b();
    }
  };
  GroundClassifierInput input;
  Detections ego_out;  // RunEgoMotion reads the ground plane from it
  ego_out.ground_plane = detections.ground_plane;
  bool ego_motion_ran = false;
  run_both(
      [&] {
        // --- floor frame ----------------------------------------------------------
        auto t = Clock::now();
        last_.floor.emplace(*detections.ground_plane);
        last_.points_in_floor = ComputeFloorPoints(depth, rays, *last_.floor, options_.floor_points);
        detections.timing_ms["floor_frame"] = MsSince(t);

        // --- ground classification -----------------------------------------------
        t = Clock::now();
        input.depth_m = depth;
        input.points_in_floor = last_.points_in_floor;
        input.fx = camera.fx;
        input.fy = camera.fy;
        input.cx = camera.cx;
        input.plane = *detections.ground_plane;
        if (classifier_options.refinement != RegionRefinement::kNone) input.color_bgr = ColorOnDepthGrid(frame, depth, rays);
        if (stereo && classifier_options.untextured_edge_test && frame.left.size() == depth.size()) {
          // The edge-fattening test: the left image and where the matcher itself found a disparity.
          if (frame.left.type() == CV_8UC3) cv::cvtColor(frame.left, input.grey, cv::COLOR_BGR2GRAY);
          else if (frame.left.type() == CV_8U) input.grey = frame.left;
          input.measured = frame.disparity_px > 0.0f;
        }
        last_.ground = ClassifyGround(input, classifier_options);
        detections.ground_mask = last_.ground.mask;
        detections.timing_ms["ground_classification"] = MsSince(t);

        // --- obstacles ------------------------------------------------------------
        t = Clock::now();
        last_.obstacles = DetectObstacles(depth, last_.points_in_floor, detections.ground_mask, options_.obstacles);
        detections.obstacles = last_.obstacles.obstacles;
        detections.nearest_obstacle_m = last_.obstacles.nearest_in_corridor_m;
        detections.timing_ms["obstacles"] = MsSince(t);
      },
      // --- ego-motion (needs only the depth, the images and the ground plane) ---
      [&] { ego_motion_ran = RunEgoMotion(frame, &ego_out); });
  detections.ego_motion = ego_out.ego_motion;
  detections.ego_motion_alternatives = std::move(ego_out.ego_motion_alternatives);
  for (const auto& [stage, ms] : ego_out.timing_ms) detections.timing_ms[stage] = ms;

  Detections hazard_out;
  run_both(
      [&] {
        // --- drop-offs, stairs up, open doors (issue 7) -----------------------------
        HazardStageInput hazard_input;
        hazard_input.frame = &frame;
        hazard_input.depth_m = depth;
        hazard_input.points_in_floor = last_.points_in_floor;
        hazard_input.ground_mask = detections.ground_mask;
        hazard_input.rays = &rays;
        hazard_input.floor = &*last_.floor;
        hazard_input.depth_noise_per_m = classifier_options.depth_noise_per_m;
        if (!input.color_bgr.empty()) hazard_input.color_on_depth = input.color_bgr;
        hazard_input.concurrent = options_.concurrent_stages;
        RunHazardStages(hazard_input, options_.hazards, &hazard_out, &last_.hazards);
      },
      [&] {
        // --- obstacles across frames (needs this frame's ego-motion) ---------------
        if (options_.obstacle_temporal) {
          const auto t = Clock::now();
          ObstacleTemporalInput temporal;
          temporal.depth_m = depth;
          temporal.points_in_floor = last_.points_in_floor;
          temporal.rays = &rays;
          temporal.floor = &*last_.floor;
          if (detections.ego_motion) temporal.prev_cam_from_cam = PrevCamFromCam(*detections.ego_motion);
          if (stereo) {
      temporal.disparity_scale = camera.fx * frame.baseline_m;
      if (options_.clean_disparity) temporal.measured = last_.cleanup.measured;
    }
          obstacle_tracker_.Process(temporal, options_.obstacles, &last_.obstacles);
          detections.obstacles = last_.obstacles.obstacles;
          detections.nearest_obstacle_m = last_.obstacles.nearest_in_corridor_m;
          detections.timing_ms["obstacle_temporal"] = MsSince(t);
        }
        if (ego_motion_ran) RunTimeToContact(&detections);

        // --- top-down map ---------------------------------------------------------
        if (options_.top_down) {
          const auto t = Clock::now();
          if (!frame.color_bgr.empty() && frame.color_bgr.type() == CV_8UC3) {
            detections.top_down = RenderTopDown(frame.color_bgr, frame.color_camera, frame.depth_from_color.inverse(),
                                                *last_.floor, last_.obstacles.occupancy, options_.top_down_map);
          } else if (!frame.left.empty()) {
            detections.top_down = RenderTopDown(frame.left, camera, core::Rigid3d::Identity(), *last_.floor,
                                                last_.obstacles.occupancy, options_.top_down_map);
          } else {
            detections.top_down = RenderTopDown(cv::Mat(), camera, core::Rigid3d::Identity(), *last_.floor,
                                                last_.obstacles.occupancy, options_.top_down_map);
          }
          detections.timing_ms["top_down"] = MsSince(t);
        }
      });
  detections.drop_offs = std::move(hazard_out.drop_offs);
  detections.stairs_up = std::move(hazard_out.stairs_up);
  detections.doors = std::move(hazard_out.doors);
  if (options_.hazards.doors) {
    // A door measured before stays while a post is out of what the sensor measures (detect/door_memory.h).
    const auto t = Clock::now();
    DoorMemoryInput memory;
    memory.measured = std::move(detections.doors);
    memory.floor = &*last_.floor;
    memory.rays = &rays;
    memory.depth_m = depth;
    memory.frame_index = frame.index;
    if (detections.ego_motion) memory.prev_cam_from_cam = PrevCamFromCam(*detections.ego_motion);
    detections.doors = door_memory_.Process(memory, options_.hazards.door.memory);
    hazard_out.timing_ms["doors"] += MsSince(t);
  }
  for (const auto& [stage, ms] : hazard_out.timing_ms) detections.timing_ms[stage] = ms;
  detections.timing_ms["total"] = MsSince(start);
  return detections;
}

cv::Mat RenderOverlay(const cv::Mat& base_bgr, const cv::Mat& ground_mask, const cv::Mat& obstacle_mask) {
  cv::Mat out;
  if (base_bgr.type() == CV_8U) cv::cvtColor(base_bgr, out, cv::COLOR_GRAY2BGR);
  else out = base_bgr.clone();
  WS_CHECK(out.type() == CV_8UC3, "overlay base must be CV_8U or CV_8UC3");
  auto tint = [&](const cv::Mat& mask, const cv::Vec3b& colour) {
    if (mask.empty()) return;
    WS_CHECK(mask.size() == out.size(), "overlay mask size differs from the image");
    for (int v = 0; v < out.rows; ++v) {
      const uint8_t* m = mask.ptr<uint8_t>(v);
      cv::Vec3b* o = out.ptr<cv::Vec3b>(v);
      for (int u = 0; u < out.cols; ++u) {
        if (!m[u]) continue;
        for (int c = 0; c < 3; ++c) o[u][c] = static_cast<uint8_t>((o[u][c] + colour[c]) / 2);
      }
    }
  };
  tint(ground_mask, cv::Vec3b(0, 255, 0));
  tint(obstacle_mask, cv::Vec3b(0, 0, 255));
  return out;
}

}  // namespace wheelsight::detect
