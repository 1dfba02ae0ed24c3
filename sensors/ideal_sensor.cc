#include "sensors/ideal_sensor.h"

#include "core/check.h"
#include "core/image_io.h"
#include "sensors/sensor_options.h"
#include "sim/ground_truth.h"

namespace wheelsight::sensors {

std::vector<core::StreamInfo> IdealSensor::Streams() const {
  return {core::StreamInfo{"depth", options_.camera, core::Rigid3d::Identity()},
          core::StreamInfo{"rgb", options_.camera, core::Rigid3d::Identity()}};
}

nlohmann::json IdealSensor::Parameters() const {
  nlohmann::json camera = options_.camera;
  return {{"camera", camera},
          {"range_min_m", options_.range_min_m},
          {"range_max_m", options_.range_max_m},
          {"ambient", options_.render.ambient.x()}};
}

core::DepthModel IdealSensor::DescribeDepth() const {
  core::DepthModel m;
  m.modality = core::DepthModality::kIdeal;
  m.simulated = true;
  m.focal_px = options_.camera.fx;
  m.noise_law = core::DepthNoiseLaw::kNone;  // exact z, quantised only by the depth PNG
  m.range_min_m = options_.range_min_m;
  m.range_max_m = options_.range_max_m;
  m.no_return = core::NoReturnMeaning::kFar;  // no hit within range_max_m
  return m;
}

namespace {

// The frame from a render holding depth_m and color_bgr.
core::Frame FrameFromRender(const IdealSensorOptions& options, const std::string& name, const CaptureContext& context,
                            const sim::RenderBuffers& buffers) {
  core::Frame frame;
  frame.timestamp_s = context.timestamp_s;
  frame.index = context.frame_index;
  frame.sensor = name;
  frame.depth_camera = options.camera;
  frame.color_camera = options.camera;
  // Working range: readings outside are "no reading" (0), as a device reports
  // (compared in float, as cv::compare does with a scalar on a CV_32F image).
  frame.depth_m = buffers.depth_m.clone();
  const float range_min = static_cast<float>(options.range_min_m), range_max = static_cast<float>(options.range_max_m);
  for (int v = 0; v < frame.depth_m.rows; ++v) {
    float* z = frame.depth_m.ptr<float>(v);
    for (int u = 0; u < frame.depth_m.cols; ++u)
      if (z[u] < range_min || z[u] > range_max) z[u] = 0.0f;
  }
  frame.color_bgr = buffers.color_bgr;
  frame.gravity_in_cam = context.world_from_rig.linear().transpose() * context.gravity_in_world.normalized();
  return frame;
}

}  // namespace

core::Frame IdealSensor::Capture(const CaptureContext& context) const {
  WS_CHECK(context.caster != nullptr, "CaptureContext without a ray-caster");
  sim::RenderOptions render = options_.render;
  render.buffers = sim::kBufferDepth;  // plus colour: all the frame holds
  const sim::RenderBuffers buffers = context.caster->Render(options_.camera, context.world_from_rig, render);
  core::Frame frame = FrameFromRender(options_, Name(), context, buffers);
  frame.depth_model = DescribeDepth();
  return frame;
}

bool IdealSensor::CaptureWithTruthView(const CaptureContext& context, core::Frame* frame,
                                       sim::RenderBuffers* view) const {
  WS_CHECK(context.caster != nullptr, "CaptureContext without a ray-caster");
  sim::RenderOptions render = options_.render;
  render.buffers = sim::kGroundTruthBuffers;  // includes depth_m; plus colour
  if (!sim::RenderServesGroundTruth(render)) {
    *frame = Capture(context);
    return false;
  }
  context.caster->Render(options_.camera, context.world_from_rig, render, view);
  *frame = FrameFromRender(options_, Name(), context, *view);
  frame->depth_model = DescribeDepth();
  return true;
}

std::unique_ptr<Sensor> MakeIdealSensor(const nlohmann::json& json) {
  SensorOptionReader reader(json, "ideal");
  IdealSensorOptions options;
  core::PinholeCamera& c = options.camera;
  c.width = reader.Integer("width", c.width, 1, core::kMaxImageEdgeForSensors);
  c.height = reader.Integer("height", c.height, 1, core::kMaxImageEdgeForSensors);
  const double hfov_deg = reader.Number("hfov_deg", 0.0, 0.0, 170.0);
  if (hfov_deg > 0) {
    c = core::PinholeCamera::FromHorizontalFov(c.width, c.height, hfov_deg);
  } else {
    c.fx = reader.Number("fx", c.fx * c.width / 640.0, 1.0, 1e5);
    c.fy = reader.Number("fy", c.fy * c.width / 640.0, 1.0, 1e5);
    c.cx = reader.Number("cx", 0.5 * (c.width - 1), -1e5, 1e5);
    c.cy = reader.Number("cy", 0.5 * (c.height - 1), -1e5, 1e5);
  }
  options.range_min_m = reader.Number("range_min_m", options.range_min_m, 0.0, 1e3);
  options.range_max_m = reader.Number("range_max_m", options.range_max_m, 0.0, 1e4);
  const double ambient = reader.Number("ambient", options.render.ambient.x(), 0.0, 10.0);
  options.render.ambient = Eigen::Vector3f::Constant(static_cast<float>(ambient));
  reader.String("mode", "physical", {"physical", "analytic"});  // accepted for a uniform CLI; ideal has one mode
  reader.Finish();
  if (options.range_max_m <= options.range_min_m) core::ThrowInputError("ideal option 'range_max_m'", "must exceed range_min_m");
  return std::make_unique<IdealSensor>(std::move(options));
}

}  // namespace wheelsight::sensors
