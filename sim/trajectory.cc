#include "sim/trajectory.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/check.h"

namespace wheelsight::sim {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// Strict JSON field access for a config file: unknown keys are refused.
class Fields {
 public:
  Fields(const nlohmann::json& j, std::string where, std::set<std::string> allowed) : j_(j), where_(std::move(where)) {
    if (!j_.is_object()) core::ThrowInputError(where_, "expected a JSON object");
    for (const auto& [key, value] : j_.items()) {
      if (!allowed.count(key)) core::ThrowInputError(where_ + "." + key, "unknown key");
    }
  }
  double Number(const char* key, double fallback, bool required, double lo, double hi) const {
    const std::string field = where_ + "." + key;
    if (!j_.contains(key)) {
      if (required) core::ThrowInputError(field, "missing");
      return fallback;
    }
    const auto& v = j_.at(key);
    if (!v.is_number()) core::ThrowInputError(field, "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) core::ThrowInputError(field, "must be finite");
    if (x < lo || x > hi) {
      std::ostringstream range;
      range << "must be in [" << lo << ", " << hi << "], got " << x;
      core::ThrowInputError(field, range.str());
    }
    return x;
  }

 private:
  const nlohmann::json& j_;
  std::string where_;
};

double WrapDeg(double a) {
  a = std::fmod(a + 180.0, 360.0);
  if (a < 0) a += 360.0;
  return a - 180.0;
}

}  // namespace

int Trajectory::FrameCount() const {
  if (path.empty()) return 0;
  return static_cast<int>(std::floor((EndTime() - StartTime()) * fps + 1e-9)) + 1;
}

core::Rigid3d Trajectory::WorldFromBase(double t_s, double floor_height_m) const {
  WS_CHECK(!path.empty(), "empty trajectory");
  double x = path.front().x_m, z = path.front().z_m, yaw = path.front().yaw_deg;
  if (t_s >= path.back().t_s) {
    x = path.back().x_m; z = path.back().z_m; yaw = path.back().yaw_deg;
  } else if (t_s > path.front().t_s) {
    size_t k = 1;
    while (path[k].t_s < t_s) ++k;
    const Keyframe& a = path[k - 1];
    const Keyframe& b = path[k];
    const double s = (t_s - a.t_s) / (b.t_s - a.t_s);
    x = a.x_m + s * (b.x_m - a.x_m);
    z = a.z_m + s * (b.z_m - a.z_m);
    yaw = a.yaw_deg + s * WrapDeg(b.yaw_deg - a.yaw_deg);  // the shorter arc
  }
  core::Rigid3d world_from_base = core::Rigid3d::Identity();
  world_from_base.linear() = Eigen::AngleAxisd(yaw * kDegToRad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  world_from_base.translation() = Eigen::Vector3d(x, floor_height_m, z);
  return world_from_base;
}

core::Rigid3d BaseFromCamera(const CameraMount& mount) {
  // Base axes: x right, y up, forward = -z. Pitch about +x (positive looks up),
  // roll about the forward axis (-z; positive = clockwise seen from behind),
  // then OpenCV's camera axes (y down, z forward).
  core::Rigid3d base_from_cam = core::Rigid3d::Identity();
  base_from_cam.linear() = Eigen::AngleAxisd(mount.pitch_deg * kDegToRad, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                           Eigen::AngleAxisd(mount.roll_deg * kDegToRad, -Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                           core::GltfFromOpenCvRotation();
  base_from_cam.translation() = Eigen::Vector3d(0.0, mount.height_m, -mount.forward_m);
  return base_from_cam;
}

core::Rigid3d Trajectory::WorldFromCamera(double t_s, double floor_height_m) const {
  return WorldFromBase(t_s, floor_height_m) * BaseFromCamera(mount);
}

Eigen::Vector3d Trajectory::BaseVelocity(double t_s) const {
  const double h = 1e-3;
  const double t0 = std::max(StartTime(), t_s - h);
  const double t1 = std::min(EndTime(), t_s + h);
  if (t1 <= t0) return Eigen::Vector3d::Zero();
  return (WorldFromBase(t1).translation() - WorldFromBase(t0).translation()) / (t1 - t0);
}

Trajectory ParseTrajectory(const nlohmann::json& json, const std::string& file) {
  Trajectory trajectory;
  trajectory.file = file;
  trajectory.source = json;
  const Fields top(json, file, {"scene", "fps", "mount", "path", "description", "name"});
  if (json.contains("scene")) {
    if (!json.at("scene").is_string() || json.at("scene").get<std::string>().empty()) {
      core::ThrowInputError(file + ".scene", "must be a non-empty string");
    }
    const std::filesystem::path scene(json.at("scene").get<std::string>());
    const std::filesystem::path folder = std::filesystem::path(file).parent_path();
    trajectory.scene = (scene.is_absolute() || folder.empty() ? scene : folder / scene).string();
  }
  trajectory.fps = top.Number("fps", 30.0, false, 0.1, 1000.0);
  if (json.contains("mount")) {
    const Fields mount(json.at("mount"), file + ".mount", {"height_m", "forward_m", "pitch_deg", "roll_deg"});
    trajectory.mount.height_m = mount.Number("height_m", trajectory.mount.height_m, false, 0.01, 10.0);
    trajectory.mount.forward_m = mount.Number("forward_m", trajectory.mount.forward_m, false, -5.0, 5.0);
    trajectory.mount.pitch_deg = mount.Number("pitch_deg", trajectory.mount.pitch_deg, false, -90.0, 90.0);
    trajectory.mount.roll_deg = mount.Number("roll_deg", trajectory.mount.roll_deg, false, -90.0, 90.0);
  }
  if (!json.contains("path")) core::ThrowInputError(file + ".path", "missing");
  const auto& path = json.at("path");
  if (!path.is_array() || path.empty()) core::ThrowInputError(file + ".path", "must be a non-empty array of keyframes");
  if (path.size() > 1000000) core::ThrowInputError(file + ".path", "too many keyframes");
  for (size_t i = 0; i < path.size(); ++i) {
    const std::string where = file + ".path[" + std::to_string(i) + "]";
    const Fields key(path[i], where, {"t", "x", "z", "yaw_deg"});
    Keyframe k;
    k.t_s = key.Number("t", 0.0, true, -1e9, 1e9);
    k.x_m = key.Number("x", 0.0, true, -1e6, 1e6);
    k.z_m = key.Number("z", 0.0, true, -1e6, 1e6);
    k.yaw_deg = key.Number("yaw_deg", 0.0, false, -1e6, 1e6);
    if (!trajectory.path.empty() && !(k.t_s > trajectory.path.back().t_s)) {
      core::ThrowInputError(where + ".t", "times must increase");
    }
    trajectory.path.push_back(k);
  }
  const double duration = trajectory.EndTime() - trajectory.StartTime();
  if (duration * trajectory.fps > 10'000'000) core::ThrowInputError(file, "trajectory would have over 10 million frames");
  return trajectory;
}

Trajectory LoadTrajectory(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) core::ThrowInputError(path, "no such trajectory file");
  std::ifstream in(path, std::ios::binary);
  if (!in) core::ThrowInputError(path, "cannot open for reading");
  std::ostringstream text;
  text << in.rdbuf();
  if (text.str().empty()) core::ThrowInputError(path, "empty file");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::exception& e) {  // parse errors and number overflow
    core::ThrowInputError(path, std::string("invalid JSON: ") + e.what());
  }
  return ParseTrajectory(json, path);
}

nlohmann::json TrajectoryToJson(const Trajectory& trajectory) {
  nlohmann::json path = nlohmann::json::array();
  for (const Keyframe& k : trajectory.path) {
    path.push_back({{"t", k.t_s}, {"x", k.x_m}, {"z", k.z_m}, {"yaw_deg", k.yaw_deg}});
  }
  nlohmann::json j = {{"fps", trajectory.fps},
                      {"mount",
                       {{"height_m", trajectory.mount.height_m},
                        {"forward_m", trajectory.mount.forward_m},
                        {"pitch_deg", trajectory.mount.pitch_deg},
                        {"roll_deg", trajectory.mount.roll_deg}}},
                      {"path", path}};
  if (!trajectory.scene.empty()) j["scene"] = std::filesystem::path(trajectory.scene).filename().string();
  return j;
}

}  // namespace wheelsight::sim
