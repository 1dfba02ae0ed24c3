#include "detect/hazard_memory.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"
#include "core/depth_model.h"
#include "core/options.h"
#include "detect/hazard_geometry.h"

namespace wheelsight::detect {
namespace {

using core::Fail;
using internal::HeldKind;

// What the depth says at the pixel of a camera-frame point.
enum class Reading { kOutside, kSilent, kNearer, kAgrees, kDeeper };

Reading ReadAt(const HazardMemoryInput& in, const Eigen::Vector3d& p_cam, const HazardMemoryOptions& o) {
  if (p_cam.z() <= 0.05) return Reading::kOutside;
  const Eigen::Vector2d px = in.rays->camera().Project(p_cam);
  const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
  if (u < 1 || v < 1 || u + 1 >= in.depth_m.cols || v + 1 >= in.depth_m.rows) return Reading::kOutside;
  double z = 0.0;
  for (int du : {0, -1, 1}) {
    const float r = in.depth_m.at<float>(v, u + du);
    if (r > 0) {
      z = r;
      break;
    }
  }
  if (z <= 0) return Reading::kSilent;
  const double expected = p_cam.z();
  const double sigma = in.depth_noise_per_m * expected * expected;
  const double tol = o.tolerance_m + 3.0 * sigma;
  if (z > expected + tol) return Reading::kDeeper;
  if (z < expected - tol) return Reading::kNearer;
  return Reading::kAgrees;
}

Eigen::Vector3d OnFloor(Eigen::Vector3d p) {
  p.y() = 0.0;
  return p;
}

Eigen::Vector2d Horizontal(const Eigen::Vector3d& p) { return Eigen::Vector2d(p.x(), p.z()); }

// Do two edges stand for the same hazard: either's midpoint within max_m of
// the other, parallel within 20 deg (the scorer's match).
bool SameEdge(const Segment3& a, const Segment3& b, double max_m) {
  const Eigen::Vector2d da = Horizontal(a.b_in_floor - a.a_in_floor), db = Horizontal(b.b_in_floor - b.a_in_floor);
  const double n = da.norm() * db.norm();
  if (n < 1e-12 || std::abs(da.dot(db)) / n < std::cos(20.0 * M_PI / 180.0)) return false;
  return HorizontalDistanceToSegment(a, 0.5 * (b.a_in_floor + b.b_in_floor)) <= max_m ||
         HorizontalDistanceToSegment(b, 0.5 * (a.a_in_floor + a.b_in_floor)) <= max_m;
}

// One hazard type's memory: held ones moved into this frame (done by the
// caller), those a measured one replaces or that are too old dropped, the
// confirmed rest appended to *out (held = true), this frame's measured
// ones held.
template <typename HeldT, typename HazardT>
void Carry(const HazardMemoryInput& in, const HazardMemoryOptions& o, bool enabled, int min_measurements, HeldKind kind,
           const std::vector<HazardT>& measured, std::vector<HeldT>* held, std::vector<HazardT>* out) {
  if (!enabled) {
    held->clear();
    return;
  }
  const int max_age_frames = core::FramesIn(o.max_age_s, in.frame_rate_hz);
  auto floor_segment = [&](const HeldT& h) {
    Segment3 s;
    s.a_in_floor = OnFloor(in.floor->ToFloor(h.a_in_cam));
    s.b_in_floor = OnFloor(in.floor->ToFloor(h.b_in_cam));
    return s;
  };
  // Each measured hazard's count of consecutive measurements: one more than
  // the held one it replaces.
  std::vector<int> measurements(measured.size(), 1);
  held->erase(std::remove_if(held->begin(), held->end(),
                             [&](const HeldT& h) {
                               if (in.frame_index - h.measured_index > max_age_frames) return true;
                               const Segment3 s = floor_segment(h);
                               bool replaced = false;
                               for (size_t i = 0; i < measured.size(); ++i) {
                                 if (!SameEdge(measured[i].segment, s, o.same_hazard_m)) continue;
                                 if (h.measured_index == in.frame_index - 1) {
                                   measurements[i] = std::max(measurements[i], h.measurements + 1);
                                 }
                                 replaced = true;
                               }
                               return replaced;
                             }),
              held->end());
  for (const HeldT& h : *held) {
    if (h.measurements < min_measurements) continue;
    const Segment3 s = floor_segment(h);
    if (!internal::ConfirmHeldEdge(in, s.a_in_floor, s.b_in_floor, kind, o)) continue;
    HazardT hazard = h.hazard;
    hazard.segment = s;
    hazard.distance_m = HorizontalDistanceToSegment(s);
    hazard.held = true;
    out->push_back(hazard);
  }
  for (size_t i = 0; i < measured.size(); ++i) {
    const HazardT& m = measured[i];
    HeldT h;
    h.measurements = measurements[i];
    h.a_in_cam = in.floor->ToCam(OnFloor(m.segment.a_in_floor));
    h.b_in_cam = in.floor->ToCam(OnFloor(m.segment.b_in_floor));
    h.measured_index = in.frame_index;
    h.hazard = m;
    held->push_back(h);
  }
}

}  // namespace

namespace internal {

bool ConfirmHeldEdge(const HazardMemoryInput& in, const Eigen::Vector3d& a, const Eigen::Vector3d& b, HeldKind kind,
                     const HazardMemoryOptions& o) {
  const Eigen::Vector3d ab = b - a;
  const double length = std::hypot(ab.x(), ab.z());
  if (length < 0.05) return false;
  const Eigen::Vector3d dir(ab.x() / length, 0.0, ab.z() / length);
  // The side away from the camera (the floor frame's origin is below it).
  Eigen::Vector3d beyond(-dir.z(), 0.0, dir.x());
  if (beyond.dot(0.5 * (a + b)) < 0) beyond = -beyond;
  const Eigen::Vector3d up(0.0, 1.0, 0.0);
  const int samples = std::max(3, static_cast<int>(std::ceil(length / o.sample_step_m)) + 1);
  int near_read = 0, near_floor = 0, beyond_read = 0, beyond_confirms = 0, floor_read = 0, floor_found = 0;
  auto cam = [&](const Eigen::Vector3d& p_floor) { return in.floor->ToCam(p_floor); };
  for (int i = 0; i < samples; ++i) {
    const Eigen::Vector3d p = a + ab * (static_cast<double>(i) / (samples - 1));
    const Reading near = ReadAt(in, cam(p - o.near_offset_m * beyond), o);
    if (near != Reading::kOutside && near != Reading::kSilent) {
      ++near_read;
      if (near == Reading::kAgrees) ++near_floor;
    }
    if (kind == HeldKind::kDropOff) {
      for (double d : {o.far_near_m, 0.5 * (o.far_near_m + o.far_far_m), o.far_far_m}) {
        const Reading r = ReadAt(in, cam(p + d * beyond), o);
        if (r == Reading::kOutside || (r == Reading::kSilent && !o.no_return_far)) continue;
        ++beyond_read, ++floor_read;
        if (r == Reading::kDeeper || r == Reading::kSilent) ++beyond_confirms;
        if (r == Reading::kAgrees) ++floor_found;
      }
    } else {
      for (double h : {0.04, 0.08}) {
        const Reading r = ReadAt(in, cam(p + 0.01 * beyond + h * up), o);
        if (r == Reading::kOutside || r == Reading::kSilent) continue;
        ++beyond_read;
        if (r == Reading::kAgrees) ++beyond_confirms;
      }
      const Reading f = ReadAt(in, cam(p + o.riser_beyond_m * beyond), o);
      if (f != Reading::kOutside && f != Reading::kSilent) {
        ++floor_read;
        if (f == Reading::kAgrees) ++floor_found;
      }
    }
  }
  if (near_read < o.min_near_samples || near_floor < o.min_near_fraction * near_read) return false;
  if (beyond_read < o.min_beyond_samples || beyond_confirms < o.min_beyond_fraction * beyond_read) return false;
  return floor_found <= o.max_floor_fraction * floor_read;
}

}  // namespace internal

bool HazardMemoryOptions::Check(std::string* why) const {
  if (!(max_age_s >= 0) || !(same_hazard_m > 0) || drop_off_min_measurements < 1 ||
      stairs_min_measurements < 1)
    return Fail(why, "hazard memory age, radius or measurement count out of range");
  if (!(sample_step_m > 0 && near_offset_m > 0 && far_near_m > 0 && far_far_m >= far_near_m && riser_beyond_m > 0))
    return Fail(why, "hazard memory sample offsets out of range");
  if (!(tolerance_m > 0 && min_near_samples >= 1 && min_near_fraction >= 0 && min_near_fraction <= 1 &&
        min_beyond_samples >= 1 && min_beyond_fraction >= 0 && min_beyond_fraction <= 1 && max_floor_fraction >= 0 &&
        max_floor_fraction <= 1))
    return Fail(why, "hazard memory confirmation options out of range");
  return true;
}

HazardMemoryOutput HazardMemory::Process(const HazardMemoryInput& in, const HazardMemoryOptions& o) {
  WS_CHECK(in.floor && in.rays, "hazard memory needs the floor frame and the rays");
  WS_CHECK(in.depth_m.type() == CV_32F, "hazard memory depth must be CV_32F");
  HazardMemoryOutput out{in.drop_offs, in.stairs_up};
  // Held hazards into this frame's camera; without the motion since the
  // previous frame they cannot be placed and are forgotten.
  if (in.prev_cam_from_cam && last_index_ >= 0 && in.frame_index == last_index_ + 1) {
    const core::Rigid3d cam_from_prev = in.prev_cam_from_cam->inverse();
    for (HeldDropOff& h : drop_offs_) h.a_in_cam = cam_from_prev * h.a_in_cam, h.b_in_cam = cam_from_prev * h.b_in_cam;
    for (HeldStairs& h : stairs_) h.a_in_cam = cam_from_prev * h.a_in_cam, h.b_in_cam = cam_from_prev * h.b_in_cam;
  } else {
    drop_offs_.clear();
    stairs_.clear();
  }
  last_index_ = in.frame_index;
  Carry(in, o, o.drop_offs, o.drop_off_min_measurements, HeldKind::kDropOff, in.drop_offs, &drop_offs_, &out.drop_offs);
  Carry(in, o, o.stairs, o.stairs_min_measurements, HeldKind::kStairsUp, in.stairs_up, &stairs_, &out.stairs_up);
  return out;
}

// ------------------------------------------------------------ options

void RegisterOptions(const std::string& prefix, HazardMemoryOptions* o, core::OptionRegistry* r) {
  r->AddBool(prefix + "drop_offs", &o->drop_offs,
             "Keep reporting a drop-off measured before while this frame's depth still shows it where the ego-motion "
             "puts it");
  r->AddBool(prefix + "stairs", &o->stairs,
             "Keep reporting stairs up measured before while this frame's depth still shows the first riser where the "
             "ego-motion puts it");
  r->AddDouble(prefix + "max_age_s", &o->max_age_s, 0.0, 60.0, "s",
               "A held hazard is forgotten this long after its last measurement");
  r->AddInt(prefix + "drop_off_min_measurements", &o->drop_off_min_measurements, 1, 1000, "frames",
            "A drop-off is held only once measured in this many consecutive frames (a one-frame fragment is not)");
  r->AddInt(prefix + "stairs_min_measurements", &o->stairs_min_measurements, 1, 1000, "frames",
            "Stairs up are held only once measured in this many consecutive frames");
  r->AddDouble(prefix + "same_hazard_m", &o->same_hazard_m, 0.01, 5.0, "m",
               "A measured hazard replaces a held one of its type whose midpoint lies within this of it (parallel "
               "within 20 deg)");
  r->AddDouble(prefix + "sample_step_m", &o->sample_step_m, 0.01, 1.0, "m",
               "Confirmation samples along a held edge every this (at least 3)");
  r->AddDouble(prefix + "near_offset_m", &o->near_offset_m, 0.01, 1.0, "m",
               "The floor sampled this far before the edge, on the camera's side");
  r->AddDouble(prefix + "far_near_m", &o->far_near_m, 0.01, 3.0, "m",
               "Drop-off: the nearest of the three floor points sampled beyond the lip");
  r->AddDouble(prefix + "far_far_m", &o->far_far_m, 0.01, 3.0, "m",
               "Drop-off: the farthest of the three floor points sampled beyond the lip");
  r->AddDouble(prefix + "riser_beyond_m", &o->riser_beyond_m, 0.01, 1.0, "m",
               "Stairs: the floor sampled this far beyond the first riser's foot must not be measured");
  r->AddDouble(prefix + "tolerance_m", &o->tolerance_m, 0.001, 1.0, "m",
               "A reading agrees with a sampled point within this plus 3 sigma of the depth noise");
  r->AddInt(prefix + "min_near_samples", &o->min_near_samples, 1, 1000, "samples",
            "Readings of the floor before the edge a held hazard needs");
  r->AddDouble(prefix + "min_near_fraction", &o->min_near_fraction, 0.0, 1.0, "fraction",
               "Share of the floor readings before the edge on the floor");
  r->AddInt(prefix + "min_beyond_samples", &o->min_beyond_samples, 1, 1000, "samples",
            "Readings beyond the edge (drop-off) or on the riser (stairs) a held hazard needs");
  r->AddDouble(prefix + "min_beyond_fraction", &o->min_beyond_fraction, 0.0, 1.0, "fraction",
               "Share of those that confirm: past the lip (drop-off), on the riser's face (stairs)");
  r->AddDouble(prefix + "max_floor_fraction", &o->max_floor_fraction, 0.0, 1.0, "fraction",
               "At most this share of the readings beyond the edge may find the floor continuing");
  r->AddBool(prefix + "no_return_far", &o->no_return_far,
             "A silent ray beyond a lip went past it (set from the depth model: no return means far)");
}

}  // namespace wheelsight::detect
