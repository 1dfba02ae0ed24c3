#include "sensors/simulate.h"

#include <cmath>

#include "core/check.h"
#include "core/sequence.h"
#include "scenes/scene_loader.h"
#include "sim/ground_truth.h"

namespace wheelsight::sensors {

SimulateResult Simulate(const sim::Trajectory& trajectory, const SimulateOptions& options, const std::string& out_dir) {
  const std::string scene_path = options.scene_path.empty() ? trajectory.scene : options.scene_path;
  if (scene_path.empty()) {
    core::ThrowInputError(trajectory.file.empty() ? "trajectory" : trajectory.file, "names no scene; pass --scene");
  }
  if (trajectory.path.empty()) core::ThrowInputError(trajectory.file, "path is empty");
  // Everything that can fail on user input is checked before the output folder is touched.
  const scenes::Scene scene = scenes::LoadScene(scene_path);
  const std::unique_ptr<Sensor> sensor = MakeSensor(options.sensor, options.sensor_options);
  const sim::RayCaster caster(scene);

  core::SequenceManifest manifest;
  manifest.program_version = WHEELSIGHT_VERSION;
  manifest.sensor = sensor->Name();
  manifest.sensor_parameters = sensor->Parameters();
  manifest.streams = sensor->Streams();
  manifest.scene_path = scene_path;
  manifest.scene_sha256 = scene.sha256;
  manifest.trajectory = trajectory.source.is_null() ? sim::TrajectoryToJson(trajectory) : trajectory.source;
  manifest.seed = options.seed;
  manifest.fps = trajectory.fps;
  manifest.disparity_scale = sensor->DisparityScale();
  manifest.has_ground_truth = options.write_ground_truth;
  manifest.extra["range_m"] = {sensor->RangeMinM(), sensor->RangeMaxM()};
  core::SequenceWriter writer(out_dir, manifest);

  sim::GroundTruthOptions truth_options;
  truth_options.range_min_m = sensor->RangeMinM();
  truth_options.range_max_m = sensor->RangeMaxM();

  const int total = options.max_frames >= 0 ? std::min(options.max_frames, trajectory.FrameCount())
                                            : trajectory.FrameCount();
  for (int i = 0; i < total; ++i) {
    const double t = trajectory.FrameTime(i);
    const Eigen::Vector3d base = trajectory.WorldFromBase(t).translation();
    const double floor_height_m = sim::FloorHeightAt(caster, base.x(), base.z());
    CaptureContext context;
    context.caster = &caster;
    context.world_from_rig = trajectory.WorldFromCamera(t, floor_height_m);
    context.velocity_in_world = trajectory.BaseVelocity(t);
    {
      const double h = 0.5 / trajectory.fps;
      const Eigen::Matrix3d r0 = trajectory.WorldFromBase(std::max(trajectory.StartTime(), t - h)).linear();
      const Eigen::Matrix3d r1 = trajectory.WorldFromBase(std::min(trajectory.EndTime(), t + h)).linear();
      const Eigen::AngleAxisd delta(r1 * r0.transpose());
      const double dt = std::min(trajectory.EndTime(), t + h) - std::max(trajectory.StartTime(), t - h);
      if (dt > 0) context.angular_velocity_in_world = delta.axis() * delta.angle() / dt;
    }
    context.timestamp_s = t;
    context.frame_index = i;
    context.seed = options.seed;
    core::Frame frame = sensor->Capture(context);
    frame.timestamp_s = t;
    frame.index = i;
    writer.WriteFrame(frame);
    if (options.write_ground_truth) {
      const sim::FrameTruth truth = sim::ComputeGroundTruth(caster, sensor->DepthCamera(), context.world_from_rig,
                                                            floor_height_m, t, truth_options);
      sim::WriteGroundTruth(writer.GroundTruthDir(t), truth);
      writer.WriteGroundTruthPose(t, context.world_from_rig);
    }
    if (options.progress) options.progress(i + 1, total);
  }
  writer.Finish();
  return SimulateResult{total, out_dir};
}

}  // namespace wheelsight::sensors
