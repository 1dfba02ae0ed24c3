#include "sensors/simulate.h"

#include <tbb/parallel_invoke.h>
#include <tbb/parallel_pipeline.h>

#include <cmath>
#include <memory>
#include <optional>

#include "core/check.h"
#include "core/sequence.h"
#include "scenes/scene_loader.h"
#include "sensors/truth_view.h"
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
  // The device runs at the rate the trajectory is sampled at.
  manifest.depth_model = sensor->DescribeDepth();
  manifest.depth_model.frame_rate_hz = trajectory.fps;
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
  const auto* truth_view_sensor = dynamic_cast<const TruthViewSensor*>(sensor.get());

  // A bounded two-stage pipeline: frame i + 1 is captured (and its truth
  // computed) while frame i's files are encoded and written. Both stages are
  // serial and in order, so frames are written in index order exactly as a
  // plain loop writes them; each frame's bytes depend only on (seed, index,
  // pose), never on the overlap or the thread count.
  struct Job {
    int index = 0;
    double t = 0.0;
    core::Rigid3d world_from_rig = core::Rigid3d::Identity();
    core::Frame frame;
    std::optional<sim::FrameTruth> truth;
  };
  constexpr size_t kFramesInFlight = 2;  // one capturing, one writing (bounded memory: ~2 frames)
  int next = 0;
  tbb::parallel_pipeline(
      kFramesInFlight,
      tbb::make_filter<void, std::shared_ptr<Job>>(
          tbb::filter_mode::serial_in_order,
          [&](tbb::flow_control& control) -> std::shared_ptr<Job> {
            if (next >= total) {
              control.stop();
              return nullptr;
            }
            auto job = std::make_shared<Job>();
            const int i = next++;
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
            // The sensor's own render serves as the truth's when it is the
            // same view (ideal sensor, undistorted stereo left view): one
            // ray-cast fewer per frame, the same truth bytes.
            sim::RenderBuffers view;
            bool have_view = false;
            if (truth_view_sensor && options.write_ground_truth) {
              have_view = truth_view_sensor->CaptureWithTruthView(context, &job->frame, &view);
            } else {
              job->frame = sensor->Capture(context);
            }
            job->frame.timestamp_s = t;
            job->frame.index = i;
            job->frame.depth_model = manifest.depth_model;
            if (options.write_ground_truth) {
              job->truth = have_view ? sim::ComputeGroundTruth(caster, sensor->DepthCamera(), context.world_from_rig,
                                                               floor_height_m, t, truth_options, view)
                                     : sim::ComputeGroundTruth(caster, sensor->DepthCamera(), context.world_from_rig,
                                                               floor_height_m, t, truth_options);
            }
            job->index = i;
            job->t = t;
            job->world_from_rig = context.world_from_rig;
            return job;
          }) &
          tbb::make_filter<std::shared_ptr<Job>, void>(
              tbb::filter_mode::serial_in_order, [&](const std::shared_ptr<Job>& job) {
                // The frame's and the truth's images are encoded concurrently
                // (different files; the writer's lists are touched by one task).
                std::string truth_dir;
                if (job->truth) truth_dir = writer.GroundTruthDir(job->t);
                tbb::parallel_invoke([&] { writer.WriteFrame(job->frame); },
                                     [&] {
                                       if (job->truth) sim::WriteGroundTruth(truth_dir, *job->truth);
                                     });
                if (job->truth) writer.WriteGroundTruthPose(job->t, job->world_from_rig);
                if (options.progress) options.progress(job->index + 1, total);
              }));
  writer.Finish();
  return SimulateResult{total, out_dir};
}

}  // namespace wheelsight::sensors
