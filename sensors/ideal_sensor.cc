#include "sensors/ideal_sensor.h"

#include "core/check.h"
#include "core/image_io.h"
#include "core/options.h"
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
  sim::ApplySceneLighting(context.caster->scene(), &render);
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
  sim::ApplySceneLighting(context.caster->scene(), &render);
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

namespace {

// What a user sets by name: the options' camera and range, plus keys that
// are not members of them.
struct IdealSettings {
  IdealSensorOptions options;
  // > 0: the camera becomes the pinhole of this horizontal FOV (fx, fy, cx,
  // cy cannot be given then).
  double hfov_deg = 0.0;
  // The renderer's ambient light, all three channels (options.render.ambient).
  double ambient = options.render.ambient.x();
  // Accepted for a CLI uniform across sensors; the ideal sensor has one mode.
  std::string mode = "physical";
};

void RegisterOptions(IdealSettings* s, core::OptionRegistry* r) {
  core::PinholeCamera& c = s->options.camera;
  r->AddInt("width", &c.width, 1, core::kMaxImageEdgeForSensors, "px",
            "Image width (640x480: the TUM RGB-D defaults, a Kinect-like camera)");
  r->AddInt("height", &c.height, 1, core::kMaxImageEdgeForSensors, "px", "Image height");
  r->AddDouble("hfov_deg", &s->hfov_deg, 0.0, 170.0, "deg",
               "Horizontal field of view: > 0 gives the pinhole of this FOV in place of fx, fy, cx, cy (0 = use them)");
  r->AddDouble("fx", &c.fx, 1.0, 1e5, "px", "Focal length x (default 525 x width / 640: the TUM RGB-D camera, scaled)");
  r->AddDouble("fy", &c.fy, 1.0, 1e5, "px", "Focal length y (default 525 x width / 640)");
  r->AddDouble("cx", &c.cx, -1e5, 1e5, "px", "Principal point x (default the image centre, (width - 1) / 2)");
  r->AddDouble("cy", &c.cy, -1e5, 1e5, "px", "Principal point y (default the image centre, (height - 1) / 2)");
  r->AddDouble("range_min_m", &s->options.range_min_m, 0.0, 1e3, "m",
               "Working range, near end: depth nearer is no reading (0 = no near limit)");
  r->AddDouble("range_max_m", &s->options.range_max_m, 0.0, 1e4, "m",
               "Working range, far end: depth farther is no reading (0); must exceed range_min_m");
  r->AddDouble("ambient", &s->ambient, 0.0, 10.0, "", "Ambient light of the colour image (renderer, all channels)");
  // Choices in alphabetical order, as the refusal lists them.
  r->AddString("mode", &s->mode, {"analytic", "physical"},
               "Accepted for a CLI uniform across sensors; the ideal sensor has one mode");
}

// Defaults, every key of `json` through the registry, then what the keys
// imply: the camera of hfov_deg, or the defaults of fx, fy, cx, cy for the
// image size; the ambient light; range_max_m above range_min_m.
IdealSettings ParseIdealSettings(const nlohmann::json& json) {
  IdealSettings s;
  core::OptionRegistry registry("ideal option");
  registry.set_unknown_hint("");
  RegisterOptions(&s, &registry);
  registry.Apply(json);
  auto given = [&](const char* key) { return json.is_object() && json.contains(key); };
  core::PinholeCamera& c = s.options.camera;
  if (s.hfov_deg > 0) {
    for (const char* key : {"cx", "cy", "fx", "fy"}) {
      if (given(key)) core::ThrowInputError(std::string("ideal option '") + key + "'", "cannot be given with hfov_deg");
    }
    c = core::PinholeCamera::FromHorizontalFov(c.width, c.height, s.hfov_deg);
  } else {
    // The default camera (640 px wide) scaled to the width.
    if (!given("fx")) c.fx = c.fx * c.width / 640.0;
    if (!given("fy")) c.fy = c.fy * c.width / 640.0;
    if (!given("cx")) c.cx = 0.5 * (c.width - 1);
    if (!given("cy")) c.cy = 0.5 * (c.height - 1);
  }
  s.options.render.ambient = Eigen::Vector3f::Constant(static_cast<float>(s.ambient));
  if (s.options.range_max_m <= s.options.range_min_m) {
    core::ThrowInputError("ideal option 'range_max_m'", "must exceed range_min_m");
  }
  return s;
}

}  // namespace

std::unique_ptr<Sensor> MakeIdealSensor(const nlohmann::json& json) {
  return std::make_unique<IdealSensor>(ParseIdealSettings(json).options);
}

std::vector<core::OptionInfo> IdealSensorOptionInfo(const nlohmann::json& json) {
  IdealSettings s = ParseIdealSettings(json);
  core::OptionRegistry registry("ideal option");
  RegisterOptions(&s, &registry);
  return registry.List();
}

}  // namespace wheelsight::sensors
