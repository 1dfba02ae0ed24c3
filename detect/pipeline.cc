#include "detect/pipeline.h"

#include <tbb/parallel_invoke.h>

#include <chrono>
#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "core/options.h"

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
  return disparity_cleanup.Check(why) && ground_plane.Check(why) && floor_points.Check(why) &&
         ground_classifier.Check(why) && obstacles.Check(why) && obstacle_tracking.Check(why) &&
         top_down_map.Check(why) && ego_motion.Check(why) && time_to_contact.Check(why) && hazards.Check(why);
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
  floor_confirmed_ = false;
  ego_motion_->Reset();
  time_to_contact_->Reset();
  obstacle_tracker_.Reset();
  door_memory_.Reset();
  hazard_memory_.Reset();
}

template <typename A, typename B>
void Pipeline::RunBoth(const A& a, const B& b) const {
  if (options_.concurrent_stages) {
    tbb::parallel_invoke(a, b);
  } else {
    a();
    b();
  }
}

bool Pipeline::RunEgoMotion(const FrameContext& c, Detections* detections) {
  if (!options_.ego_motion.enabled) return false;
  const auto t = Clock::now();
  const core::Frame& frame = *c.frame;
  const cv::Mat depth_override = c.stereo && !options_.ego_motion.stereo_raw_disparity ? last_.depth_m : cv::Mat();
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

Pipeline::FrameContext Pipeline::PrepareDepth(const core::Frame& frame, Detections* detections) {
  FrameContext c;
  c.frame = &frame;
  c.where = "frame " + std::to_string(frame.index) + " (t=" + std::to_string(frame.timestamp_s) + ")";
  const core::PinholeCamera& camera = frame.depth_camera;
  camera.Validate(c.where + " depth camera");
  frame.depth_model.Validate(c.where);
  c.depth_noise_per_m = frame.depth_model.DepthNoisePerM();
  c.frame_rate_hz = frame.depth_model.frame_rate_hz;
  c.stereo = !frame.disparity_px.empty() && frame.baseline_m > 0.0;
  auto check_grid = [&](const cv::Mat& image, const char* what) {
    if (image.type() != CV_32F || image.cols != camera.width || image.rows != camera.height) {
      core::ThrowInputError(c.where, std::string(what) + " is not CV_32F on the depth camera's " +
                                         std::to_string(camera.width) + "x" + std::to_string(camera.height) + " grid");
    }
  };
  if (c.stereo) {
    check_grid(frame.disparity_px, "disparity");
    const auto t = Clock::now();
    if (options_.clean_disparity) {
      last_.cleanup = CleanDisparity(frame.disparity_px, options_.disparity_cleanup);
      last_.disparity_px = last_.cleanup.disparity_px;
    } else {
      last_.disparity_px = frame.disparity_px;
    }
    last_.depth_m = DepthFromDisparity(last_.disparity_px, camera.fx, frame.baseline_m);
    detections->timing_ms["disparity_cleanup"] = MsSince(t);
  } else {
    if (frame.depth_m.empty()) core::ThrowInputError(c.where, "has neither depth nor stereo disparity");
    check_grid(frame.depth_m, "depth");
    last_.depth_m = frame.depth_m;
  }
  c.rays = &Rays(camera);
  return c;
}

void Pipeline::EstimatePlane(const FrameContext& c, Detections* detections) {
  const core::Frame& frame = *c.frame;
  const auto t = Clock::now();
  PlanePrior prior;
  if (frame.gravity_in_cam && frame.gravity_in_cam->norm() > 1e-9) {
    prior.up_from_gravity_in_cam = -frame.gravity_in_cam->normalized();
  }
  const GroundPlaneOptions& o = options_.ground_plane;
  if (previous_plane_ && frame.index > previous_index_ &&
      frame.index - previous_index_ <= core::FramesIn(o.max_prior_age_s, c.frame_rate_hz)) {
    prior.previous = previous_plane_;
  }
  if (reference_height_m_ && frame.index > reference_index_ &&
      frame.index - reference_index_ <= core::FramesIn(o.max_reference_age_s, c.frame_rate_hz)) {
    prior.reference_height_m = reference_height_m_;
    prior.reference_normal_in_cam = reference_normal_in_cam_;
  }
  if (c.stereo && o.method == GroundPlaneMethod::kVDisparity) {
    last_.ground_plane = EstimateGroundPlaneVDisparity(last_.disparity_px, last_.depth_m, *c.rays, prior, o);
  } else {
    last_.ground_plane = EstimateGroundPlaneRansac(last_.depth_m, *c.rays, prior, frame.index, o);
  }
  detections->timing_ms["ground_plane"] = MsSince(t);
  detections->ground_plane = last_.ground_plane.plane;
  if (detections->ground_plane) {
    previous_plane_ = detections->ground_plane;
    previous_index_ = frame.index;
    // The reference plane follows well-supported planes only, slowly; any plane keeps it alive.
    const bool gated_by_reference = prior.reference_normal_in_cam.has_value();
    const bool well_supported =
        UpdatePlaneReference(last_.ground_plane, o, &reference_height_m_, &reference_normal_in_cam_);
    reference_index_ = frame.index;
    // Confirmation carries over to a plane followed from a confirmed one
    // (the previous-plane prior's gates): at an edge approached obliquely
    // the floor strip in view narrows below the chair's width.
    const bool followed = prior.previous.has_value() && last_.ground_plane.prior_used == "previous";
    floor_confirmed_ = well_supported || gated_by_reference || (followed && floor_confirmed_) ||
                       last_.ground_plane.lateral_extent_m >= options_.hazards.confirmed_floor_min_width_m;
  }
}

HazardStageInput Pipeline::MakeHazardInput(const FrameContext& c, const FloorFrame& floor,
                                           const cv::Mat& points_in_floor, const cv::Mat& ground_mask) const {
  HazardStageInput input;
  input.frame = c.frame;
  input.depth_m = last_.depth_m;
  input.points_in_floor = points_in_floor;
  input.ground_mask = ground_mask;
  input.rays = c.rays;
  input.floor = &floor;
  input.depth_noise_per_m = c.depth_noise_per_m;
  return input;
}

void Pipeline::ProcessWithoutFloor(const FrameContext& c, Detections* detections) {
  const core::Frame& frame = *c.frame;
  detections->ground_mask = cv::Mat::zeros(last_.depth_m.size(), CV_8U);
  obstacle_tracker_.Reset();  // no floor frame to keep the obstacles in
  // Drop-offs and stairs on the last plane found
  // (HazardOptions::held_floor_max_s; rigid mount): at the edge only the
  // floor below is in view, and stopped 1 m before stairs no floor at all
  // (the Kinect's lowest ray meets the floor 1.02 m ahead).
  const HazardOptions& hazards = options_.hazards;
  // floor_confirmed_ is the last plane's (this frame has none).
  if (previous_plane_ && (hazards.drop_offs || hazards.stairs) && frame.index > previous_index_ &&
      (floor_confirmed_ || !hazards.confirmed_floor_only) &&
      frame.index - previous_index_ <= core::FramesIn(hazards.held_floor_max_s, c.frame_rate_hz)) {
    const FloorFrame held(*previous_plane_);
    const cv::Mat points = ComputeFloorPoints(last_.depth_m, *c.rays, held, options_.floor_points);
    HazardOptions held_options = hazards;
    held_options.doors = false;  // a doorway needs its wall beside it, in view with the floor
    RunHazardStages(MakeHazardInput(c, held, points, detections->ground_mask), held_options, detections,
                    &last_.hazards);
    if (RunEgoMotion(c, detections)) RunTimeToContact(detections);
    RememberHazards(c, held, detections);
    return;
  }
  hazard_memory_.Reset();  // no floor frame to keep the hazards in
  if (RunEgoMotion(c, detections)) RunTimeToContact(detections);
}

void Pipeline::ClassifyFloor(const FrameContext& c, Detections* detections) {
  const core::Frame& frame = *c.frame;
  const cv::Mat& depth = last_.depth_m;
  auto t = Clock::now();
  last_.floor.emplace(*detections->ground_plane);
  last_.points_in_floor = ComputeFloorPoints(depth, *c.rays, *last_.floor, options_.floor_points);
  detections->timing_ms["floor_frame"] = MsSince(t);

  t = Clock::now();
  const GroundClassifierOptions& o = options_.ground_classifier;
  GroundClassifierInput input;
  input.depth_m = depth;
  input.points_in_floor = last_.points_in_floor;
  input.fx = frame.depth_camera.fx;
  input.fy = frame.depth_camera.fy;
  input.cx = frame.depth_camera.cx;
  input.plane = *detections->ground_plane;
  input.depth_noise_per_m = c.depth_noise_per_m;
  if (o.refinement != RegionRefinement::kNone) input.color_bgr = ColorOnDepthGrid(frame, depth, *c.rays);
  if (c.stereo && o.untextured_edge_test && frame.left.size() == depth.size()) {
    // The edge-fattening test: the left image and where the matcher itself found a disparity.
    if (frame.left.type() == CV_8UC3) cv::cvtColor(frame.left, input.grey, cv::COLOR_BGR2GRAY);
    else if (frame.left.type() == CV_8U) input.grey = frame.left;
    input.measured = frame.disparity_px > 0.0f;
  }
  last_.ground = ClassifyGround(input, o);
  last_.color_on_depth = input.color_bgr;
  detections->ground_mask = last_.ground.mask;
  detections->timing_ms["ground_classification"] = MsSince(t);

  t = Clock::now();
  last_.obstacles = DetectObstacles(depth, last_.points_in_floor, detections->ground_mask, options_.obstacles);
  detections->obstacles = last_.obstacles.obstacles;
  detections->nearest_obstacle_m = last_.obstacles.nearest_in_corridor_m;
  detections->nearest_obstacle_in_view_m = last_.obstacles.nearest_in_view_m;
  detections->timing_ms["obstacles"] = MsSince(t);
}

void Pipeline::TrackObstacles(const FrameContext& c, Detections* detections) {
  if (!options_.obstacle_temporal) return;
  const auto t = Clock::now();
  ObstacleTemporalInput temporal;
  temporal.depth_m = last_.depth_m;
  temporal.points_in_floor = last_.points_in_floor;
  temporal.rays = c.rays;
  temporal.floor = &*last_.floor;
  temporal.frame_rate_hz = c.frame_rate_hz;
  if (detections->ego_motion) temporal.prev_cam_from_cam = PrevCamFromCam(*detections->ego_motion);
  if (c.stereo) {
    temporal.disparity_scale = c.frame->depth_camera.fx * c.frame->baseline_m;
    if (options_.clean_disparity) temporal.measured = last_.cleanup.measured;
  }
  obstacle_tracker_.Process(temporal, options_.obstacles, &last_.obstacles);
  detections->obstacles = last_.obstacles.obstacles;
  detections->nearest_obstacle_m = last_.obstacles.nearest_in_corridor_m;
  detections->nearest_obstacle_remembered = last_.obstacles.nearest_remembered;
  detections->nearest_obstacle_in_view_m = last_.obstacles.nearest_in_view_m;
  detections->nearest_obstacle_behind_m = last_.obstacles.nearest_behind_m;
  detections->timing_ms["obstacle_temporal"] = MsSince(t);
}

void Pipeline::RenderTopDownMap(const FrameContext& c, Detections* detections) {
  if (!options_.top_down) return;
  const auto t = Clock::now();
  const core::Frame& frame = *c.frame;
  const cv::Mat& occupancy = last_.obstacles.occupancy;
  if (!frame.color_bgr.empty() && frame.color_bgr.type() == CV_8UC3) {
    detections->top_down = RenderTopDown(frame.color_bgr, frame.color_camera, frame.depth_from_color.inverse(),
                                         *last_.floor, occupancy, options_.top_down_map);
  } else {
    // Stereo: the left image on the depth camera; no image: the occupancy alone.
    detections->top_down = RenderTopDown(frame.left, frame.depth_camera,
                                         core::Rigid3d::Identity(), *last_.floor, occupancy, options_.top_down_map);
  }
  detections->timing_ms["top_down"] = MsSince(t);
}

void Pipeline::RememberDoors(const FrameContext& c, Detections* detections, Detections* hazard_out) {
  if (!options_.hazards.doors) return;
  // A door measured before stays while a post is out of what the sensor measures (detect/door_memory.h).
  const auto t = Clock::now();
  DoorMemoryInput memory;
  memory.measured = std::move(detections->doors);
  memory.floor = &*last_.floor;
  memory.rays = c.rays;
  memory.depth_m = last_.depth_m;
  memory.frame_index = c.frame->index;
  memory.frame_rate_hz = c.frame_rate_hz;
  if (detections->ego_motion) memory.prev_cam_from_cam = PrevCamFromCam(*detections->ego_motion);
  detections->doors = door_memory_.Process(memory, options_.hazards.door.memory);
  hazard_out->timing_ms["doors"] += MsSince(t);
}

void Pipeline::ProcessWithFloor(const FrameContext& c, Detections* detections) {
  // Two branches at a time on the TBB pool (PipelineOptions::concurrent_stages):
  // [floor frame, ground classification, obstacles] beside [ego-motion], then
  // [lines, drop-offs, stairs, doors] beside [obstacles across frames, time to
  // contact, top-down map]. Each branch writes its own Detections (merged
  // below) and its own members of last_; the results do not depend on the order.
  Detections ego_out;  // RunEgoMotion reads the ground plane from it
  ego_out.ground_plane = detections->ground_plane;
  bool ego_motion_ran = false;
  RunBoth([&] { ClassifyFloor(c, detections); },
          // The ego-motion needs only the depth, the images and the ground plane.
          [&] { ego_motion_ran = RunEgoMotion(c, &ego_out); });
  detections->ego_motion = ego_out.ego_motion;
  detections->ego_motion_alternatives = std::move(ego_out.ego_motion_alternatives);
  for (const auto& [stage, ms] : ego_out.timing_ms) detections->timing_ms[stage] = ms;

  Detections hazard_out;
  RunBoth(
      [&] {
        HazardStageInput input = MakeHazardInput(c, *last_.floor, last_.points_in_floor, detections->ground_mask);
        if (!last_.color_on_depth.empty()) input.color_on_depth = last_.color_on_depth;
        input.concurrent = options_.concurrent_stages;
        if (options_.hazards.confirmed_floor_only && !floor_confirmed_) {
          HazardOptions unconfirmed = options_.hazards;  // no floor to measure a drop or a riser from
          unconfirmed.drop_offs = unconfirmed.stairs = false;
          RunHazardStages(input, unconfirmed, &hazard_out, &last_.hazards);
        } else {
          RunHazardStages(input, options_.hazards, &hazard_out, &last_.hazards);
        }
      },
      [&] {
        TrackObstacles(c, detections);
        if (ego_motion_ran) RunTimeToContact(detections);
        RenderTopDownMap(c, detections);
      });
  detections->drop_offs = std::move(hazard_out.drop_offs);
  detections->stairs_up = std::move(hazard_out.stairs_up);
  detections->doors = std::move(hazard_out.doors);
  RememberDoors(c, detections, &hazard_out);
  for (const auto& [stage, ms] : hazard_out.timing_ms) detections->timing_ms[stage] = ms;
  RememberHazards(c, *last_.floor, detections);
}

void Pipeline::RememberHazards(const FrameContext& c, const FloorFrame& floor, Detections* detections) {
  const HazardMemoryOptions& o = options_.hazards.memory;
  if (!(o.drop_offs && options_.hazards.drop_offs) && !(o.stairs && options_.hazards.stairs)) {
    hazard_memory_.Reset();
    return;
  }
  const auto t = Clock::now();
  HazardMemoryInput memory;
  memory.drop_offs = std::move(detections->drop_offs);
  memory.stairs_up = std::move(detections->stairs_up);
  memory.floor = &floor;
  memory.rays = c.rays;
  memory.depth_m = last_.depth_m;
  memory.depth_noise_per_m = c.depth_noise_per_m;
  memory.frame_index = c.frame->index;
  memory.frame_rate_hz = c.frame_rate_hz;
  if (detections->ego_motion) memory.prev_cam_from_cam = PrevCamFromCam(*detections->ego_motion);
  HazardMemoryOptions options = o;
  options.drop_offs = o.drop_offs && options_.hazards.drop_offs;
  options.stairs = o.stairs && options_.hazards.stairs;
  HazardMemoryOutput out = hazard_memory_.Process(memory, options);
  detections->drop_offs = std::move(out.drop_offs);
  detections->stairs_up = std::move(out.stairs_up);
  detections->timing_ms["hazard_memory"] = MsSince(t);
}

Detections Pipeline::Process(const core::Frame& frame) {
  const auto start = Clock::now();
  Detections detections;
  detections.timestamp_s = frame.timestamp_s;
  last_ = PipelineIntermediates();
  const FrameContext context = PrepareDepth(frame, &detections);
  EstimatePlane(context, &detections);
  if (detections.ground_plane) {
    ProcessWithFloor(context, &detections);
  } else {
    ProcessWithoutFloor(context, &detections);
  }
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

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, PipelineOptions* o, core::OptionRegistry* r) {
  r->AddBool(prefix + "clean_disparity", &o->clean_disparity,
             "Stereo frames: clean the disparity (small regions, hole filling, median; disparity_cleanup.*) before "
             "depth = f B / d");
  RegisterOptions(prefix + "disparity_cleanup.", &o->disparity_cleanup, r);
  RegisterOptions(prefix + "ground_plane.", &o->ground_plane, r);
  RegisterOptions(prefix + "floor_points.", &o->floor_points, r);
  RegisterOptions(prefix + "ground_classifier.", &o->ground_classifier, r);
  RegisterOptions(prefix + "obstacles.", &o->obstacles, r);
  r->AddBool(prefix + "obstacle_temporal", &o->obstacle_temporal,
             "Confirm and remember obstacles across frames (obstacle_tracking.*), moved by the ego-motion; runs after "
             "the ego-motion stage");
  RegisterOptions(prefix + "obstacle_tracking.", &o->obstacle_tracking, r);
  r->AddBool(prefix + "top_down", &o->top_down,
             "Render the inverse-perspective top-down map of the floor with the occupancy grid drawn over it "
             "(top_down_map.*)");
  RegisterOptions(prefix + "top_down_map.", &o->top_down_map, r);
  RegisterOptions(prefix + "ego_motion.", &o->ego_motion, r);
  RegisterOptions(prefix + "time_to_contact.", &o->time_to_contact, r);
  RegisterOptions(prefix + "hazards.", &o->hazards, r);
  r->AddBool(prefix + "concurrent_stages", &o->concurrent_stages,
             "Run independent stages two at a time on the TBB pool (identical detections, lower total time); false: "
             "one after the other");
}

}  // namespace wheelsight::detect
