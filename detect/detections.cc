// frames.jsonl line schema (docs/detections-format.md, contract
// run-and-metrics.md "Detections folder"). Writing refuses non-finite numbers
// (a detector bug); reading is strict about everything the scorer uses and
// names the line and the field in every error. Unknown keys are ignored: the
// contract lets producers add fields.
#include "detect/detections.h"

#include <cmath>
#include <string>

#include "core/check.h"
#include "core/sequence.h"

namespace wheelsight::detect {
namespace {

using nlohmann::json;

json Vec3(const Eigen::Vector3d& v) {
  WS_CHECK(v.allFinite(), "non-finite vector in detections: " << v.transpose());
  return json::array({v.x(), v.y(), v.z()});
}

json Finite(double value, const char* what) {
  WS_CHECK(std::isfinite(value), "non-finite " << what << " in detections");
  return value;
}

json Optional(const std::optional<double>& value, const char* what) {
  if (!value) return nullptr;
  return Finite(*value, what);
}

json SegmentJson(const Segment3& s) { return json::array({Vec3(s.a_in_floor), Vec3(s.b_in_floor)}); }

// ---- strict reading -------------------------------------------------------

struct Reader {
  const std::string& where;  // "DET/frames.jsonl:12"

  [[noreturn]] void Fail(const std::string& field, const std::string& what) const {
    core::InputErrorAt{where}(field, what);
  }
  const json& Field(const json& object, const std::string& key, const std::string& path) const {
    if (!object.is_object()) Fail(path.empty() ? std::string("line") : path, "expected a JSON object");
    auto it = object.find(key);
    if (it == object.end()) Fail(Join(path, key), "missing");
    return *it;
  }
  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }
  double Number(const json& value, const std::string& field) const {
    if (!value.is_number()) Fail(field, "expected a finite number, got " + value.dump());
    const double x = value.get<double>();
    if (!std::isfinite(x)) Fail(field, "expected a finite number");
    return x;
  }
  double NonNegative(const json& value, const std::string& field) const {
    const double x = Number(value, field);
    if (x < 0.0) Fail(field, "must be >= 0, got " + value.dump());
    return x;
  }
  std::optional<double> OptionalNumber(const json& object, const std::string& key,
                                       const std::string& path) const {
    auto it = object.find(key);
    if (it == object.end() || it->is_null()) return std::nullopt;
    return Number(*it, Join(path, key));
  }
  Eigen::Vector3d Vector3(const json& value, const std::string& field) const {
    if (!value.is_array() || value.size() != 3) Fail(field, "expected [x, y, z]");
    return {Number(value[0], field + "[0]"), Number(value[1], field + "[1]"),
            Number(value[2], field + "[2]")};
  }
  Segment3 Segment(const json& object, const std::string& path) const {
    const json& value = Field(object, "segment", path);
    const std::string field = Join(path, "segment");
    if (!value.is_array() || value.size() != 2) Fail(field, "expected [[x, y, z], [x, y, z]]");
    Segment3 segment;
    segment.a_in_floor = Vector3(value[0], field + "[0]");
    segment.b_in_floor = Vector3(value[1], field + "[1]");
    return segment;
  }
  const json& List(const json& object, const std::string& key) const {
    const json& value = Field(object, key, "");
    if (!value.is_array()) Fail(key, "expected a list");
    return value;
  }
  bool Bool(const json& object, const std::string& key, const std::string& path, bool fallback) const {
    auto it = object.find(key);
    if (it == object.end() || it->is_null()) return fallback;
    if (!it->is_boolean()) Fail(Join(path, key), "expected true or false");
    return it->get<bool>();
  }
  int Int(const json& object, const std::string& key, const std::string& path, int fallback) const {
    auto it = object.find(key);
    if (it == object.end() || it->is_null()) return fallback;
    if (!it->is_number_integer() || it->get<int64_t>() < 0 || it->get<int64_t>() > (1 << 30)) {
      Fail(Join(path, key), "expected a non-negative integer");
    }
    return it->get<int>();
  }
  std::string String(const json& object, const std::string& key, const std::string& path) const {
    auto it = object.find(key);
    if (it == object.end() || it->is_null()) return "";
    if (!it->is_string()) Fail(Join(path, key), "expected a string");
    return it->get<std::string>();
  }
};

double HorizontalLength(const Segment3& s) {
  const Eigen::Vector3d d = s.b_in_floor - s.a_in_floor;
  return std::hypot(d.x(), d.z());
}

}  // namespace

nlohmann::json DetectionsToJson(const Detections& d) {
  json j;
  j["timestamp"] = Finite(d.timestamp_s, "timestamp");
  if (d.ground_plane) {
    const GroundPlane& g = *d.ground_plane;
    j["ground_plane"] = {{"normal_in_cam", Vec3(g.normal_in_cam)},
                         {"offset_m", Finite(g.offset_m, "offset_m")},
                         {"camera_height_m", Finite(g.camera_height_m, "camera_height_m")},
                         {"pitch_deg", Finite(g.pitch_deg, "pitch_deg")},
                         {"roll_deg", Finite(g.roll_deg, "roll_deg")},
                         {"inliers", g.inliers}};
  } else {
    j["ground_plane"] = nullptr;
  }
  json obstacles = json::array();
  for (const Obstacle& o : d.obstacles) {
    obstacles.push_back({{"box", json::array({Vec3(o.min_in_floor), Vec3(o.max_in_floor)})},
                         {"nearest", Vec3(o.nearest_in_floor)},
                         {"distance_m", Finite(o.distance_m, "obstacle distance_m")},
                         {"in_corridor", o.in_corridor},
                         {"pixels", o.pixels},
                         {"remembered", o.remembered},
                         {"in_view", o.in_view}});
  }
  j["obstacles"] = std::move(obstacles);
  j["nearest_obstacle_m"] = Optional(d.nearest_obstacle_m, "nearest_obstacle_m");
  j["nearest_obstacle_remembered"] = d.nearest_obstacle_remembered;
  j["nearest_obstacle_in_view_m"] = Optional(d.nearest_obstacle_in_view_m, "nearest_obstacle_in_view_m");
  j["nearest_obstacle_behind_m"] = Optional(d.nearest_obstacle_behind_m, "nearest_obstacle_behind_m");
  json drop_offs = json::array();
  for (const DropOff& h : d.drop_offs) {
    drop_offs.push_back({{"segment", SegmentJson(h.segment)},
                         {"distance_m", Finite(h.distance_m, "drop_off distance_m")},
                         {"drop_height_m", Optional(h.drop_height_m, "drop_height_m")},
                         {"score", Finite(h.score, "drop_off score")},
                         {"source", h.source},
                         {"held", h.held}});
  }
  j["drop_offs"] = std::move(drop_offs);
  json stairs = json::array();
  for (const StairsUp& h : d.stairs_up) {
    stairs.push_back({{"segment", SegmentJson(h.segment)},
                      {"distance_m", Finite(h.distance_m, "stairs_up distance_m")},
                      {"steps", h.steps},
                      {"rise_m", Optional(h.rise_m, "rise_m")},
                      {"run_m", Optional(h.run_m, "run_m")},
                      {"held", h.held}});
  }
  j["stairs_up"] = std::move(stairs);
  json doors = json::array();
  for (const Door& h : d.doors) {
    doors.push_back({{"segment", SegmentJson(h.segment)},
                     {"distance_m", Finite(h.distance_m, "door distance_m")},
                     {"width_m", Finite(h.width_m, "door width_m")},
                     {"passable", h.passable},
                     {"partial", h.partial}});
  }
  j["doors"] = std::move(doors);
  auto ego_json = [](const EgoMotion& e) {
    return json{{"translation_m", Vec3(e.translation_m)},
                {"rotation_xyzw", json::array({Finite(e.rotation_xyzw[0], "rotation"),
                                               Finite(e.rotation_xyzw[1], "rotation"),
                                               Finite(e.rotation_xyzw[2], "rotation"),
                                               Finite(e.rotation_xyzw[3], "rotation")})},
                {"dt_s", Finite(e.dt_s, "dt_s")},
                {"method", e.method},
                {"time_to_contact_s", Optional(e.time_to_contact_s, "time_to_contact_s")}};
  };
  j["ego_motion"] = d.ego_motion ? ego_json(*d.ego_motion) : json(nullptr);
  if (!d.ego_motion_alternatives.empty()) {
    json alternatives = json::array();
    for (const EgoMotion& e : d.ego_motion_alternatives) alternatives.push_back(ego_json(e));
    j["ego_motion_alternatives"] = std::move(alternatives);
  }
  json timing = json::object();
  for (const auto& [stage, ms] : d.timing_ms) timing[stage] = Finite(ms, "timing_ms");
  j["timing_ms"] = std::move(timing);
  const std::string ts = core::FormatTimestamp(d.timestamp_s);
  j["ground_mask"] = d.ground_mask.empty() ? json(nullptr) : json("ground/" + ts + ".png");
  j["top_down"] = d.top_down.empty() ? json(nullptr) : json("top_down/" + ts + ".png");
  return j;
}

Detections DetectionsFromJson(const nlohmann::json& j, const std::string& where) {
  const Reader r{where};
  if (!j.is_object()) core::ThrowInputError(where, "expected one JSON object per line");
  Detections d;
  d.timestamp_s = r.NonNegative(r.Field(j, "timestamp", ""), "timestamp");

  const json& plane = r.Field(j, "ground_plane", "");
  if (!plane.is_null()) {
    if (!plane.is_object()) r.Fail("ground_plane", "expected an object or null");
    GroundPlane g;
    g.normal_in_cam = r.Vector3(r.Field(plane, "normal_in_cam", "ground_plane"), "ground_plane.normal_in_cam");
    const double norm = g.normal_in_cam.norm();
    if (std::abs(norm - 1.0) > 1e-3) {
      r.Fail("ground_plane.normal_in_cam", "must be a unit vector (norm " + std::to_string(norm) + ")");
    }
    if (std::abs(norm - 1.0) > 1e-12) g.normal_in_cam /= norm;  // keep exact round trips exact
    g.offset_m = r.Number(r.Field(plane, "offset_m", "ground_plane"), "ground_plane.offset_m");
    g.camera_height_m = r.Number(r.Field(plane, "camera_height_m", "ground_plane"), "ground_plane.camera_height_m");
    g.pitch_deg = r.Number(r.Field(plane, "pitch_deg", "ground_plane"), "ground_plane.pitch_deg");
    g.roll_deg = r.Number(r.Field(plane, "roll_deg", "ground_plane"), "ground_plane.roll_deg");
    g.inliers = r.Int(plane, "inliers", "ground_plane", 0);
    d.ground_plane = g;
  }

  const json& obstacles = r.List(j, "obstacles");
  bool any_corridor_flag = false;
  for (size_t i = 0; i < obstacles.size(); ++i) {
    const std::string path = "obstacles[" + std::to_string(i) + "]";
    const json& item = obstacles[i];
    if (!item.is_object()) r.Fail(path, "expected an object");
    Obstacle o;
    if (item.contains("box")) {
      const json& box = item.at("box");
      if (!box.is_array() || box.size() != 2) r.Fail(path + ".box", "expected [[min x, y, z], [max x, y, z]]");
      o.min_in_floor = r.Vector3(box[0], path + ".box[0]");
      o.max_in_floor = r.Vector3(box[1], path + ".box[1]");
    } else if (item.contains("segment")) {
      const Segment3 s = r.Segment(item, path);
      o.min_in_floor = s.a_in_floor.cwiseMin(s.b_in_floor);
      o.max_in_floor = s.a_in_floor.cwiseMax(s.b_in_floor);
    } else {
      r.Fail(path, "missing: needs a box or a segment");
    }
    if ((o.max_in_floor.array() < o.min_in_floor.array()).any()) r.Fail(path + ".box", "max below min");
    o.nearest_in_floor = item.contains("nearest") ? r.Vector3(item.at("nearest"), path + ".nearest")
                                                  : o.min_in_floor.cwiseMax(Eigen::Vector3d::Zero()).cwiseMin(o.max_in_floor);
    o.distance_m = r.NonNegative(r.Field(item, "distance_m", path), path + ".distance_m");
    any_corridor_flag |= item.contains("in_corridor");
    o.in_corridor = r.Bool(item, "in_corridor", path, false);
    o.pixels = r.Int(item, "pixels", path, 0);
    o.remembered = r.Bool(item, "remembered", path, false);
    o.in_view = r.Bool(item, "in_view", path, true);
    d.obstacles.push_back(o);
  }
  if (j.contains("nearest_obstacle_m")) {
    d.nearest_obstacle_m = r.OptionalNumber(j, "nearest_obstacle_m", "");
    if (d.nearest_obstacle_m && *d.nearest_obstacle_m < 0) r.Fail("nearest_obstacle_m", "must be >= 0");
  } else if (any_corridor_flag) {
    // A producer that lists obstacles but not the nearest one: derive it.
    for (const Obstacle& o : d.obstacles) {
      if (o.in_corridor && (!d.nearest_obstacle_m || o.distance_m < *d.nearest_obstacle_m)) {
        d.nearest_obstacle_m = o.distance_m;
      }
    }
  }
  // Files without the key (older producers): everything they report counts as in view.
  if (j.contains("nearest_obstacle_in_view_m")) {
    d.nearest_obstacle_in_view_m = r.OptionalNumber(j, "nearest_obstacle_in_view_m", "");
    if (d.nearest_obstacle_in_view_m && *d.nearest_obstacle_in_view_m < 0) {
      r.Fail("nearest_obstacle_in_view_m", "must be >= 0");
    }
  } else {
    d.nearest_obstacle_in_view_m = d.nearest_obstacle_m;
  }
  d.nearest_obstacle_remembered = r.Bool(j, "nearest_obstacle_remembered", "", false);
  d.nearest_obstacle_behind_m = r.OptionalNumber(j, "nearest_obstacle_behind_m", "");
  if (d.nearest_obstacle_behind_m && *d.nearest_obstacle_behind_m < 0) {
    r.Fail("nearest_obstacle_behind_m", "must be >= 0");
  }

  const json& drop_offs = r.List(j, "drop_offs");
  for (size_t i = 0; i < drop_offs.size(); ++i) {
    const std::string path = "drop_offs[" + std::to_string(i) + "]";
    if (!drop_offs[i].is_object()) r.Fail(path, "expected an object");
    DropOff h;
    h.segment = r.Segment(drop_offs[i], path);
    h.distance_m = r.NonNegative(r.Field(drop_offs[i], "distance_m", path), path + ".distance_m");
    h.drop_height_m = r.OptionalNumber(drop_offs[i], "drop_height_m", path);
    h.score = r.OptionalNumber(drop_offs[i], "score", path).value_or(0.0);
    h.source = r.String(drop_offs[i], "source", path);
    h.held = r.Bool(drop_offs[i], "held", path, false);
    d.drop_offs.push_back(h);
  }
  const json& stairs = r.List(j, "stairs_up");
  for (size_t i = 0; i < stairs.size(); ++i) {
    const std::string path = "stairs_up[" + std::to_string(i) + "]";
    if (!stairs[i].is_object()) r.Fail(path, "expected an object");
    StairsUp h;
    h.segment = r.Segment(stairs[i], path);
    h.distance_m = r.NonNegative(r.Field(stairs[i], "distance_m", path), path + ".distance_m");
    h.steps = r.Int(stairs[i], "steps", path, 0);
    h.rise_m = r.OptionalNumber(stairs[i], "rise_m", path);
    h.run_m = r.OptionalNumber(stairs[i], "run_m", path);
    h.held = r.Bool(stairs[i], "held", path, false);
    d.stairs_up.push_back(h);
  }
  const json& doors = r.List(j, "doors");
  for (size_t i = 0; i < doors.size(); ++i) {
    const std::string path = "doors[" + std::to_string(i) + "]";
    if (!doors[i].is_object()) r.Fail(path, "expected an object");
    Door h;
    h.segment = r.Segment(doors[i], path);
    h.distance_m = r.NonNegative(r.Field(doors[i], "distance_m", path), path + ".distance_m");
    // Width defaults to the post-to-post distance when a producer omits it.
    h.width_m = doors[i].contains("width_m") ? r.NonNegative(doors[i].at("width_m"), path + ".width_m")
                                             : HorizontalLength(h.segment);
    h.passable = r.Bool(doors[i], "passable", path, false);
    h.partial = r.Bool(doors[i], "partial", path, false);
    d.doors.push_back(h);
  }

  auto read_ego = [&](const json& ego, const std::string& path) {
    if (!ego.is_object()) r.Fail(path, "expected an object or null");
    EgoMotion e;
    e.translation_m = r.Vector3(r.Field(ego, "translation_m", path), path + ".translation_m");
    const json& q = r.Field(ego, "rotation_xyzw", path);
    if (!q.is_array() || q.size() != 4) r.Fail(path + ".rotation_xyzw", "expected [qx, qy, qz, qw]");
    for (int k = 0; k < 4; ++k) e.rotation_xyzw[k] = r.Number(q[k], path + ".rotation_xyzw[" + std::to_string(k) + "]");
    const double norm = e.rotation_xyzw.norm();
    if (std::abs(norm - 1.0) > 1e-3) {
      r.Fail(path + ".rotation_xyzw", "must be a unit quaternion (norm " + std::to_string(norm) + ")");
    }
    if (std::abs(norm - 1.0) > 1e-12) e.rotation_xyzw /= norm;
    e.dt_s = r.OptionalNumber(ego, "dt_s", path).value_or(0.0);
    e.method = r.String(ego, "method", path);
    e.time_to_contact_s = r.OptionalNumber(ego, "time_to_contact_s", path);
    return e;
  };
  const json& ego = r.Field(j, "ego_motion", "");
  if (!ego.is_null()) d.ego_motion = read_ego(ego, "ego_motion");
  if (j.contains("ego_motion_alternatives")) {
    const json& alternatives = j.at("ego_motion_alternatives");
    if (!alternatives.is_array()) r.Fail("ego_motion_alternatives", "expected an array");
    for (size_t i = 0; i < alternatives.size(); ++i) {
      d.ego_motion_alternatives.push_back(read_ego(alternatives[i], "ego_motion_alternatives[" + std::to_string(i) + "]"));
    }
  }

  const json& timing = r.Field(j, "timing_ms", "");
  if (!timing.is_object()) r.Fail("timing_ms", "expected an object {stage: milliseconds}");
  for (auto it = timing.begin(); it != timing.end(); ++it) {
    d.timing_ms[it.key()] = r.NonNegative(it.value(), "timing_ms." + it.key());
  }
  return d;
}

}  // namespace wheelsight::detect
