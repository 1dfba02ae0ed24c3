// The sensor interface: a model turns the ray-caster's exact view into what a
// real device would deliver, as a core::Frame. Ideal rendering and noise are
// separate steps; zero noise reproduces the ideal output exactly.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/frame.h"
#include "core/options.h"
#include "core/sequence.h"
#include "sim/raycaster.h"

namespace wheelsight::sensors {

// What a sensor needs to capture one frame.
struct CaptureContext {
  const sim::RayCaster* caster = nullptr;
  core::Rigid3d world_from_rig = core::Rigid3d::Identity();  // rig = the depth camera (OpenCV axes)
  Eigen::Vector3d velocity_in_world = Eigen::Vector3d::Zero();   // m/s (motion blur)
  Eigen::Vector3d angular_velocity_in_world = Eigen::Vector3d::Zero();  // rad/s
  double timestamp_s = 0.0;
  int64_t frame_index = 0;
  uint64_t seed = 0;          // run seed; per-frame streams derive from (seed, frame_index)
  Eigen::Vector3d gravity_in_world = Eigen::Vector3d(0, -1, 0);
};

class Sensor {
 public:
  virtual ~Sensor() = default;
  virtual std::string Name() const = 0;
  // The camera whose grid depth and the ground truth live on (rig frame).
  virtual core::PinholeCamera DepthCamera() const = 0;
  // Working range for the truth's "within range" rule.
  virtual double RangeMinM() const = 0;
  virtual double RangeMaxM() const = 0;
  // What the depth source is (core/depth_model.h), for sequence.json and
  // every frame: the detection pipeline picks its preset and derives its
  // noise and time constants from it. frame_rate_hz is the sensor's nominal
  // rate; Simulate replaces it by the trajectory's.
  virtual core::DepthModel DescribeDepth() const = 0;
  // Streams with their cameras and rig poses, for sequence.json.
  virtual std::vector<core::StreamInfo> Streams() const = 0;
  // Every parameter (for sequence.json and studies).
  virtual nlohmann::json Parameters() const = 0;
  // Disparity PNG units per pixel (stereo); ignored otherwise.
  virtual double DisparityScale() const { return 16.0; }
  // Captures one frame. Deterministic in (context.seed, context.frame_index),
  // whatever the thread count.
  virtual core::Frame Capture(const CaptureContext& context) const = 0;
};

// Makes a sensor by name ("ideal", "kinect_v1", "bumblebee2") from options
// given as JSON (parameter name -> value, a string parsed as --set gives it;
// "mode": "physical"|"analytic"). Each sensor parses them with a
// core::OptionRegistry: defaults, then every key, then its rules across keys.
// Unknown names or keys throw core::InputError naming them.
std::unique_ptr<Sensor> MakeSensor(const std::string& name, const nlohmann::json& options);
std::vector<std::string> SensorNames();
// Every parameter the named sensor takes by name, as its option registry
// lists it (type, unit, range, doc), with the values `options` give it
// (`wheelsight options --sensor S`). Throws as parsing the options does
// (MakeSensor also refuses what only the built sensor can check, e.g. a
// range its disparity search cannot cover).
std::vector<core::OptionInfo> SensorOptionInfo(const std::string& name, const nlohmann::json& options);

// What MakeSensor and SensorOptionInfo call for a name (sensors/sensor.cc
// lists them): the sensor's factory and its option listing.
using SensorFactory = std::unique_ptr<Sensor> (*)(const nlohmann::json& options);
using SensorOptionLister = std::vector<core::OptionInfo> (*)(const nlohmann::json& options);

}  // namespace wheelsight::sensors
