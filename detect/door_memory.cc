#include "detect/door_memory.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"
#include "core/depth_model.h"
#include "core/options.h"
#include "detect/hazard_geometry.h"

namespace wheelsight::detect {
namespace {

using core::Fail;

// The reading nearest the pixel of a camera-frame point (within 1 px), or
// nullopt when it projects outside the image or there is none.
std::optional<double> ReadingAt(const DoorMemoryInput& in, const Eigen::Vector3d& p_cam) {
  if (p_cam.z() <= 0.05) return std::nullopt;
  const Eigen::Vector2d px = in.rays->camera().Project(p_cam);
  const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
  if (u < 1 || v < 1 || u + 1 >= in.depth_m.cols || v + 1 >= in.depth_m.rows) return std::nullopt;
  for (int du : {0, -1, 1}) {
    const float z = in.depth_m.at<float>(v, u + du);
    if (z > 0) return static_cast<double>(z);
  }
  return std::nullopt;
}

struct SideCheck {
  int measured = 0, on_wall = 0;
};

// The wall beside a post: samples 0.05-0.25 m outward along the door line.
SideCheck WallBeside(const DoorMemoryInput& in, const Eigen::Vector3d& post, const Eigen::Vector3d& outward,
                     const DoorMemoryOptions& o) {
  SideCheck c;
  for (double s = 0.05; s <= 0.25 + 1e-9; s += 0.05) {
    for (double h : {0.4, 0.7, 1.0}) {
      const Eigen::Vector3d p_cam = in.floor->ToCam(post + s * outward + Eigen::Vector3d(0, h, 0));
      const std::optional<double> z = ReadingAt(in, p_cam);
      if (!z) continue;
      ++c.measured;
      if (std::abs(*z - p_cam.z()) <= o.wall_tolerance_m + o.wall_tolerance_per_m * p_cam.norm()) ++c.on_wall;
    }
  }
  return c;
}

// Is the held door (posts a, b on the floor, this frame) still there?
bool Confirm(const DoorMemoryInput& in, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const DoorMemoryOptions& o) {
  if ((b - a).norm() < 0.1) return false;
  const Eigen::Vector3d along = (b - a).normalized();
  const SideCheck left = WallBeside(in, a, -along, o), right = WallBeside(in, b, along, o);
  const bool left_seen = left.measured >= o.min_wall_samples, right_seen = right.measured >= o.min_wall_samples;
  // Exactly one side measured: with both in view the per-frame detector had
  // the whole door and found none; with neither nothing confirms it.
  if (left_seen == right_seen) return false;
  const SideCheck& seen = left_seen ? left : right;
  if (seen.on_wall < o.min_wall_fraction * seen.measured) return false;
  int measured = 0, deeper = 0;
  for (double f = 0.1; f <= 0.9 + 1e-9; f += 0.1) {
    for (double h : {0.4, 0.8, 1.2}) {
      const Eigen::Vector3d p_cam = in.floor->ToCam(a + f * (b - a) + Eigen::Vector3d(0, h, 0));
      const std::optional<double> z = ReadingAt(in, p_cam);
      if (!z) continue;
      ++measured;
      if (*z - p_cam.z() >= o.gap_depth_m * p_cam.z() / p_cam.norm()) ++deeper;
    }
  }
  return measured >= o.min_open_samples && deeper >= o.min_open_fraction * measured;
}

Eigen::Vector3d OnFloor(Eigen::Vector3d p) {
  p.y() = 0.0;
  return p;
}

}  // namespace

bool DoorMemoryOptions::Check(std::string* why) const {
  if (!(max_age_s >= 0) || !(same_door_m > 0)) return Fail(why, "door memory age or radius out of range");
  if (!(gap_depth_m > 0 && min_open_samples >= 1 && min_open_fraction > 0 && min_open_fraction <= 1))
    return Fail(why, "door memory opening options out of range");
  if (!(min_wall_samples >= 1 && min_wall_fraction > 0 && min_wall_fraction <= 1 && wall_tolerance_m > 0 &&
        wall_tolerance_per_m >= 0))
    return Fail(why, "door memory wall options out of range");
  return true;
}

std::vector<Door> DoorMemory::Process(const DoorMemoryInput& in, const DoorMemoryOptions& o) {
  WS_CHECK(in.floor && in.rays, "door memory needs the floor frame and the rays");
  WS_CHECK(in.depth_m.type() == CV_32F, "door memory depth must be CV_32F");
  if (!o.enabled) {
    held_.clear();
    return in.measured;
  }
  // Partial doors (one post out of the field) are reported but not held,
  // and yield to a held door they are part of (which keeps its full width).
  std::vector<Door> out, partial;
  for (const Door& d : in.measured) (d.partial ? partial : out).push_back(d);
  const std::vector<Door> full = out;
  // Held doors into this frame's camera; without the motion since the
  // previous frame they cannot be placed and are forgotten.
  if (in.prev_cam_from_cam && last_index_ >= 0 && in.frame_index == last_index_ + 1) {
    const core::Rigid3d cam_from_prev = in.prev_cam_from_cam->inverse();
    for (Held& h : held_) h.a_in_cam = cam_from_prev * h.a_in_cam, h.b_in_cam = cam_from_prev * h.b_in_cam;
  } else {
    held_.clear();
  }
  last_index_ = in.frame_index;
  auto midpoint = [&](const Held& h) {
    return Eigen::Vector3d(0.5 * (in.floor->ToFloor(h.a_in_cam) + in.floor->ToFloor(h.b_in_cam)));
  };
  for (const Door& d : full) {
    const Eigen::Vector3d mid = 0.5 * (d.segment.a_in_floor + d.segment.b_in_floor);
    held_.erase(std::remove_if(held_.begin(), held_.end(),
                               [&](const Held& h) {
                                 const Eigen::Vector3d m = midpoint(h) - mid;
                                 return std::hypot(m.x(), m.z()) <= o.same_door_m;
                               }),
                held_.end());
  }
  const int max_age_frames = core::FramesIn(o.max_age_s, in.frame_rate_hz);
  held_.erase(std::remove_if(held_.begin(), held_.end(),
                             [&](const Held& h) { return in.frame_index - h.measured_index > max_age_frames; }),
              held_.end());
  for (const Held& h : held_) {
    const Eigen::Vector3d a = OnFloor(in.floor->ToFloor(h.a_in_cam)), b = OnFloor(in.floor->ToFloor(h.b_in_cam));
    if (!Confirm(in, a, b, o)) continue;
    Door d;
    d.segment.a_in_floor = a;
    d.segment.b_in_floor = b;
    d.distance_m = HorizontalDistanceToSegment(d.segment);
    d.width_m = h.width_m;
    d.passable = h.passable;
    out.push_back(d);
  }
  const size_t confirmed_from = full.size();
  for (const Door& p : partial) {
    const Eigen::Vector3d mid = 0.5 * (p.segment.a_in_floor + p.segment.b_in_floor);
    bool explained = false;
    for (size_t k = confirmed_from; k < out.size() && !explained; ++k) {
      explained = HorizontalDistanceToSegment(out[k].segment, mid) <= o.same_door_m;
    }
    if (!explained) out.push_back(p);
  }
  for (const Door& d : full) {
    held_.push_back({in.floor->ToCam(d.segment.a_in_floor), in.floor->ToCam(d.segment.b_in_floor), d.width_m, d.passable,
                     in.frame_index});
  }
  return out;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, DoorMemoryOptions* o, core::OptionRegistry* r) {
  r->AddBool(prefix + "enabled", &o->enabled,
             "Keep reporting an open door measured before while one post is out of what the sensor measures and the "
             "rest is seen");
  r->AddDouble(
      prefix + "max_age_s", &o->max_age_s, 0.0, 60.0, "s",
      "A door is held at most this long (s) after it was last measured (the approach's last metre at a walking pace)");
  r->AddDouble(prefix + "same_door_m", &o->same_door_m, 0.0, 5.0, "m",
               "A measured door replaces a held one whose midpoint lies within this (m; the scorer's matching radius, "
               "docs/metrics.md)");
  r->AddDouble(prefix + "gap_depth_m", &o->gap_depth_m, 0.0, 20.0, "m",
               "Held-door confirmation: opening samples (0.4-1.2 m high) count as open when read at least this (m) "
               "behind the door line");
  r->AddInt(prefix + "min_open_samples", &o->min_open_samples, 1, 27, "",
            "Held-door confirmation: opening samples (of 27 along the door line) that must have a reading");
  r->AddDouble(
      prefix + "min_open_fraction", &o->min_open_fraction, 0.0, 1.0, "",
      "Held-door confirmation: fraction of the opening samples with a reading that must be seen behind the door line");
  r->AddInt(prefix + "min_wall_samples", &o->min_wall_samples, 1, 15, "",
            "Held-door confirmation: wall samples (of 15, 0.05-0.25 m beside a post) with a reading that mark that "
            "side as seen");
  r->AddDouble(prefix + "min_wall_fraction", &o->min_wall_fraction, 0.0, 1.0, "",
               "Held-door confirmation: fraction of the seen side's wall samples that must lie on the wall line");
  r->AddDouble(
      prefix + "wall_tolerance_m", &o->wall_tolerance_m, 0.0, 1.0, "m",
      "Held-door confirmation: a wall sample lies on the wall when within this (m) + wall_tolerance_per_m x its range");
  r->AddDouble(prefix + "wall_tolerance_per_m", &o->wall_tolerance_per_m, 0.0, 1.0, "",
               "Held-door confirmation: range-proportional part of the wall tolerance (m per m of range)");
}

}  // namespace wheelsight::detect
