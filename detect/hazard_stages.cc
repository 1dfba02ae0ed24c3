#include "detect/hazard_stages.h"

#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "core/options.h"
#include "detect/hazard_geometry.h"
#include "detect/pipeline.h"

namespace wheelsight::detect {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

bool HazardOptions::Check(std::string* why) const {
  if (!(confirmed_floor_min_width_m >= 0.0)) {
    if (why) *why = "hazards.confirmed_floor_min_width_m must be >= 0";
    return false;
  }
  if (!(held_floor_max_s >= 0.0)) {
    if (why) *why = "hazards.held_floor_max_s must be >= 0";
    return false;
  }
  return lines.Check(why) && depth_discontinuity.Check(why) && drop_off.Check(why) && stairs_up.Check(why) &&
         door.Check(why) && memory.Check(why);
}

void DropDoorsOnHazardEdges(const std::vector<Segment3>& edges, double max_m, std::vector<Door>* doors) {
  // An opening whose threshold is a drop-off's or stairs' edge found in the
  // same frame is that hazard (stairs or a drop set in a wall opening), not
  // a door onto a room.
  auto on_edge = [&](const Door& door) {
    const Eigen::Vector3d mid = 0.5 * (door.segment.a_in_floor + door.segment.b_in_floor);
    const Eigen::Vector2d dd(door.segment.b_in_floor.x() - door.segment.a_in_floor.x(),
                             door.segment.b_in_floor.z() - door.segment.a_in_floor.z());
    for (const Segment3& e : edges) {
      const Eigen::Vector2d ed(e.b_in_floor.x() - e.a_in_floor.x(), e.b_in_floor.z() - e.a_in_floor.z());
      const double n = dd.norm() * ed.norm();
      const bool parallel = n > 1e-12 && std::abs(dd.dot(ed)) / n >= std::cos(20.0 * M_PI / 180.0);
      if (parallel && HorizontalDistanceToSegment(e, mid) <= max_m) return true;
    }
    return false;
  };
  doors->erase(std::remove_if(doors->begin(), doors->end(), on_edge), doors->end());
}

void RunHazardStages(const HazardStageInput& in, const HazardOptions& options, Detections* detections,
                     HazardIntermediates* last) {
  WS_CHECK(in.frame && in.rays && in.floor && detections && last, "hazard stages need frame, rays, floor, outputs");
  const bool need_ridge = (options.drop_offs && options.drop_off.lines) ||
                          (options.stairs && options.stairs_up.method != StairsMethod::kGeometric);
  const bool need_discontinuity = (options.doors && !options.door.geometric) || (options.drop_offs && options.drop_off.mask);

  // --- lines --------------------------------------------------------------------
  auto t = Clock::now();
  if (need_ridge) {
    cv::Mat colour = in.color_on_depth;
    cv::Mat valid;
    const bool on_grid = !in.frame->left.empty() && in.frame->left.size() == in.depth_m.size();
    if (colour.empty()) colour = ColorOnDepthGrid(*in.frame, in.depth_m, *in.rays);
    // Resampled colour exists only where there is depth.
    if (!on_grid) valid = in.depth_m > 0.0f;
    if (!colour.empty()) last->ridge = DetectRidgeLines(colour, options.lines, valid);
  }
  if (need_discontinuity) {
    last->discontinuity = DepthDiscontinuityMap(in.depth_m, options.depth_discontinuity);
    last->discontinuity_lines = HoughSegments(last->discontinuity, options.depth_discontinuity.hough);
  }
  detections->timing_ms["lines"] = MsSince(t);

  // --- drop-offs, stairs up, doors: each on the lines only -------------------------
  double drop_off_ms = 0.0, stairs_ms = 0.0, doors_ms = 0.0;
  auto drop_offs = [&] {
    if (!options.drop_offs) return;
    const auto t0 = Clock::now();
    DropOffInput input;
    input.depth_m = in.depth_m;
    input.points_in_floor = in.points_in_floor;
    input.ground_mask = in.ground_mask;
    input.rays = in.rays;
    input.floor = in.floor;
    input.depth_noise_per_m = in.depth_noise_per_m;
    input.ridge_lines = last->ridge.segments;
    input.discontinuity_lines = last->discontinuity_lines;
    // Colour for the frontier's appearance lip: the Kinect's RGB camera, or
    // the stereo left image (on the depth grid).
    if (!in.frame->color_bgr.empty() && in.frame->color_bgr.type() == CV_8UC3) {
      input.color_bgr = in.frame->color_bgr;
      input.color_camera = in.frame->color_camera;
      input.color_from_depth = in.frame->depth_from_color.inverse();
    } else if (!in.frame->left.empty() && in.frame->left.size() == in.depth_m.size()) {
      if (in.frame->left.type() == CV_8UC3) input.color_bgr = in.frame->left;
      else if (in.frame->left.type() == CV_8U) cv::cvtColor(in.frame->left, input.color_bgr, cv::COLOR_GRAY2BGR);
      input.color_camera = in.frame->depth_camera;
    }
    last->drop_off = DetectDropOffs(input, options.drop_off);
    drop_off_ms = MsSince(t0);
  };
  auto stairs = [&] {
    if (!options.stairs) return;
    const auto t0 = Clock::now();
    StairsInput input;
    input.depth_m = in.depth_m;
    input.points_in_floor = in.points_in_floor;
    input.ground_mask = in.ground_mask;
    input.floor = in.floor;
    input.ridge_lines = last->ridge.segments;
    last->stairs = DetectStairsUp(input, options.stairs_up);
    stairs_ms = MsSince(t0);
  };
  auto doors = [&] {
    if (!options.doors) return;
    const auto t0 = Clock::now();
    DoorInput input;
    input.depth_m = in.depth_m;
    input.points_in_floor = in.points_in_floor;
    input.rays = in.rays;
    input.floor = in.floor;
    input.depth_noise_per_m = in.depth_noise_per_m;
    input.discontinuity_lines = last->discontinuity_lines;
    last->doors = DetectDoors(input, options.door);
    doors_ms = MsSince(t0);
  };
  if (in.concurrent) {
    tbb::parallel_invoke(drop_offs, stairs, doors);
  } else {
    drop_offs();
    stairs();
    doors();
  }
  if (options.doors && options.door_on_hazard_m > 0.0) {
    std::vector<Segment3> edges;
    if (options.drop_offs) {
      for (const DropOff& d : last->drop_off.drop_offs) edges.push_back(d.segment);
    }
    if (options.stairs) {
      for (const StairsUp& st : last->stairs.stairs) edges.push_back(st.segment);
    }
    DropDoorsOnHazardEdges(edges, options.door_on_hazard_m, &last->doors.doors);
  }
  if (options.drop_offs) {
    detections->drop_offs = last->drop_off.drop_offs;
    detections->timing_ms["drop_off"] = drop_off_ms;
  }
  if (options.stairs) {
    detections->stairs_up = last->stairs.stairs;
    detections->timing_ms["stairs_up"] = stairs_ms;
  }
  if (options.doors) {
    detections->doors = last->doors.doors;
    detections->timing_ms["doors"] = doors_ms;
  }
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, HazardOptions* o, core::OptionRegistry* r) {
  r->AddBool(prefix + "drop_offs", &o->drop_offs,
             "Run the drop-off stage: the frontier and the seed's line and mask variants, fused (drop_off.*)");
  r->AddBool(prefix + "stairs", &o->stairs,
             "Run the stairs-up stage: geometric risers and treads and/or the seed's parallel lines (stairs_up.*)");
  r->AddBool(prefix + "doors", &o->doors,
             "Run the open-door stage (door.*) and its memory across frames (door.memory.*)");
  RegisterOptions(prefix + "lines.", &o->lines, r);
  RegisterOptions(prefix + "depth_discontinuity.", &o->depth_discontinuity, r);
  RegisterOptions(prefix + "drop_off.", &o->drop_off, r);
  r->AddDouble(prefix + "door_on_hazard_m", &o->door_on_hazard_m, 0.0, 10.0, "m",
               "A door whose midpoint lies within this (m) of a drop-off's or stairs' edge of the same frame, parallel "
               "within 20 deg, is that hazard's opening and dropped; 0 = off");
  r->AddDouble(prefix + "held_floor_max_s", &o->held_floor_max_s, 0.0, 60.0, "s",
               "With no floor plane in view, run the drop-off and stairs stages on the last plane found for up to this "
               "long (s); 0 = off");
  r->AddBool(prefix + "confirmed_floor_only", &o->confirmed_floor_only,
             "Drop-offs and stairs only on a confirmed floor: a well-supported plane, one at least "
             "confirmed_floor_min_width_m wide, one gated by a well-supported reference, or one followed from a "
             "confirmed plane");
  r->AddDouble(prefix + "confirmed_floor_min_width_m", &o->confirmed_floor_min_width_m, 0.0, 20.0, "m",
               "A plane whose inliers span this much across (m, 5th-95th percentile) is a confirmed floor");
  RegisterOptions(prefix + "stairs_up.", &o->stairs_up, r);
  RegisterOptions(prefix + "door.", &o->door, r);
  RegisterOptions(prefix + "memory.", &o->memory, r);
}

}  // namespace wheelsight::detect
