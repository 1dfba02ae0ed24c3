// Trajectory files (docs/trajectory-format.md): keyframed wheelchair base
// poses on the floor plus the camera mount.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/pose.h"

namespace wheelsight::sim {

struct CameraMount {
  double height_m = 0.90;    // optical centre above the floor
  double forward_m = 0.30;   // ahead of the base origin
  double pitch_deg = -20.0;  // negative = looking down
  double roll_deg = 0.0;     // positive = clockwise seen from behind
};

struct Keyframe {
  double t_s = 0.0;
  double x_m = 0.0;
  double z_m = 0.0;
  double yaw_deg = 0.0;      // 0 drives toward -Z; positive turns left (about +Y)
};

struct Trajectory {
  std::string file;          // where it was read from ("" if built in code)
  std::string scene;         // scene path resolved against the file's folder ("" if absent)
  double fps = 30.0;
  CameraMount mount;
  std::vector<Keyframe> path;
  nlohmann::json source;     // the parsed JSON, for the sequence manifest

  double StartTime() const { return path.front().t_s; }
  double EndTime() const { return path.back().t_s; }
  // Frames from the first to the last t inclusive at fps.
  int FrameCount() const;
  double FrameTime(int index) const { return StartTime() + index / fps; }

  // Base pose on the floor (glTF axes: x right, y up, looking toward -Z),
  // linearly interpolated, yaw along the shorter arc. y = floor_height_m.
  core::Rigid3d WorldFromBase(double t_s, double floor_height_m = 0.0) const;
  // Camera pose in OpenCV axes (x right, y down, z forward).
  core::Rigid3d WorldFromCamera(double t_s, double floor_height_m = 0.0) const;
  // Base velocity (m/s, world) and yaw rate (deg/s) at t (finite differences).
  Eigen::Vector3d BaseVelocity(double t_s) const;
};

// Parses and validates; throws core::InputError "<file>: <field>: <rule>"
// (missing keys, NaN/inf, t not increasing, fps <= 0, unknown keys...).
Trajectory ParseTrajectory(const nlohmann::json& json, const std::string& file);
Trajectory LoadTrajectory(const std::string& path);
nlohmann::json TrajectoryToJson(const Trajectory& trajectory);

// The camera's mount rotation relative to the base, OpenCV camera axes:
// base_from_cam.
core::Rigid3d BaseFromCamera(const CameraMount& mount);

}  // namespace wheelsight::sim
