// The `ideal` sensor: exact depth and lit colour from one pinhole camera, no
// noise. The reference every other sensor is compared with.
#pragma once

#include "sensors/sensor.h"
#include "sensors/truth_view.h"

namespace wheelsight::sensors {

struct IdealSensorOptions {
  // Same intrinsics as the TUM RGB-D defaults (a Kinect-like 640x480 camera).
  core::PinholeCamera camera;     // 640x480, fx = fy = 525, cx = 319.5, cy = 239.5
  double range_min_m = 0.0;       // no near limit
  double range_max_m = 10.0;      // depth beyond is reported as no reading (0)
  sim::RenderOptions render;      // lighting of the colour image
};

// Thread safety: Capture keeps no state between calls (fresh buffers per
// frame; RayCaster's allocator policy makes them as cheap as reused ones), so
// concurrent captures are safe and deterministic.
class IdealSensor : public Sensor, public TruthViewSensor {
 public:
  explicit IdealSensor(IdealSensorOptions options) : options_(std::move(options)) {}
  std::string Name() const override { return "ideal"; }
  core::PinholeCamera DepthCamera() const override { return options_.camera; }
  double RangeMinM() const override { return options_.range_min_m; }
  double RangeMaxM() const override { return options_.range_max_m; }
  std::vector<core::StreamInfo> Streams() const override;
  nlohmann::json Parameters() const override;
  core::DepthModel DescribeDepth() const override;
  core::Frame Capture(const CaptureContext& context) const override;
  // Renders once for the frame and the truth (the ideal camera is the
  // truth's camera; shares unless options_.render sees through glass).
  bool CaptureWithTruthView(const CaptureContext& context, core::Frame* frame,
                            sim::RenderBuffers* view) const override;

 private:
  IdealSensorOptions options_;
};

// Options (flat JSON, through a core::OptionRegistry): width, height, fx,
// fy, cx, cy (or hfov_deg), range_min_m, range_max_m, ambient, mode.
std::unique_ptr<Sensor> MakeIdealSensor(const nlohmann::json& options);
// Every option with the values `options` give it (SensorOptionInfo).
std::vector<core::OptionInfo> IdealSensorOptionInfo(const nlohmann::json& options);

}  // namespace wheelsight::sensors
