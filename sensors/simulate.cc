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

Simulation::Simulation(const sim::Trajectory& trajectory, const SimulateOptions& options)
    : trajectory_(trajectory), options_(options) {
  const std::string scene_path = options.scene_path.empty() ? trajectory.scene : options.scene_path;
  if (scene_path.empty()) {
    core::ThrowInputError(trajectory.file.empty() ? "trajectory" : trajectory.file, "names no scene; pass --scene");
  }
  if (trajectory.path.empty()) core::ThrowInputError(trajectory.file, "path is empty");
  scene_ = std::make_unique<scenes::Scene>(scenes::LoadScene(scene_path));
  sensor_ = MakeSensor(options.sensor, options.sensor_options);
  caster_ = std::make_unique<sim::RayCaster>(*scene_);

  manifest_.program_version = WHEELSIGHT_VERSION;
  manifest_.sensor = sensor_->Name();
  manifest_.sensor_parameters = sensor_->Parameters();
  // The device runs at the rate the trajectory is sampled at.
  manifest_.depth_model = sensor_->DescribeDepth();
  manifest_.depth_model.frame_rate_hz = trajectory.fps;
  manifest_.streams = sensor_->Streams();
  manifest_.scene_path = scene_path;
  manifest_.scene_sha256 = scene_->sha256;
  manifest_.trajectory = trajectory.source.is_null() ? sim::TrajectoryToJson(trajectory) : trajectory.source;
  manifest_.seed = options.seed;
  manifest_.fps = trajectory.fps;
  manifest_.disparity_scale = sensor_->DisparityScale();
  manifest_.has_ground_truth = options.write_ground_truth;
  manifest_.extra["range_m"] = {sensor_->RangeMinM(), sensor_->RangeMaxM()};

  truth_options_.range_min_m = sensor_->RangeMinM();
  truth_options_.range_max_m = sensor_->RangeMaxM();
  frame_count_ = options.max_frames >= 0 ? std::min(options.max_frames, trajectory.FrameCount())
                                         : trajectory.FrameCount();
}

CapturedFrame Simulation::Capture(int i, bool truth) const {
  CapturedFrame out;
  const sim::Trajectory& trajectory = trajectory_;
  const double t = trajectory.FrameTime(i);
  const Eigen::Vector3d base = trajectory.WorldFromBase(t).translation();
  const double floor_height_m = sim::FloorHeightAt(*caster_, base.x(), base.z());
  CaptureContext context;
  context.caster = caster_.get();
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
  context.seed = options_.seed;
  // The sensor's own render serves as the truth's when it is the same view
  // (ideal sensor, undistorted stereo left view, Kinect IR view in a scene
  // without glass): one ray-cast fewer per frame, the same truth bytes.
  const auto* truth_view_sensor = dynamic_cast<const TruthViewSensor*>(sensor_.get());
  sim::RenderBuffers view;
  bool have_view = false;
  if (truth_view_sensor && truth) {
    have_view = truth_view_sensor->CaptureWithTruthView(context, &out.frame, &view);
  } else {
    out.frame = sensor_->Capture(context);
  }
  out.frame.timestamp_s = t;
  out.frame.index = i;
  out.frame.depth_model = manifest_.depth_model;
  if (truth) {
    out.truth = have_view ? sim::ComputeGroundTruth(*caster_, sensor_->DepthCamera(), context.world_from_rig,
                                                    floor_height_m, t, truth_options_, view)
                          : sim::ComputeGroundTruth(*caster_, sensor_->DepthCamera(), context.world_from_rig,
                                                    floor_height_m, t, truth_options_);
  }
  out.index = i;
  out.timestamp_s = t;
  out.world_from_rig = context.world_from_rig;
  return out;
}

SimulateResult Simulate(const sim::Trajectory& trajectory, const SimulateOptions& options, const std::string& out_dir) {
  // Everything that can fail on user input is checked before the output folder is touched.
  const Simulation simulation(trajectory, options);
  core::SequenceWriterOptions writer_options;
  writer_options.streams = options.streams;
  if (!options.write_ground_truth) writer_options.streams.erase("gt");
  writer_options.png_compression = options.png_compression;
  const bool truth = writer_options.streams.count("gt") > 0;
  core::SequenceManifest manifest = simulation.manifest();
  manifest.has_ground_truth = truth;
  core::SequenceWriter writer(out_dir, manifest, writer_options);
  const int total = simulation.frame_count();

  // A bounded pipeline: frame i + 1 is captured (and its truth computed)
  // while frames are encoded (several at once, each frame's images side by
  // side) and frame i's files are written. Capture and writing are serial
  // and in order, so frames are written in index order exactly as a plain
  // loop writes them; each frame's bytes depend only on (seed, index, pose),
  // never on the overlap or the thread count.
  struct Job {
    CapturedFrame captured;
    core::EncodedFrame frame;
    std::optional<sim::EncodedTruth> truth;
  };
  constexpr size_t kFramesInFlight = 4;  // bounded memory: a few frames
  int next = 0;
  tbb::parallel_pipeline(
      kFramesInFlight,
      tbb::make_filter<void, std::shared_ptr<Job>>(tbb::filter_mode::serial_in_order,
                                                   [&](tbb::flow_control& control) -> std::shared_ptr<Job> {
                                                     if (next >= total) {
                                                       control.stop();
                                                       return nullptr;
                                                     }
                                                     auto job = std::make_shared<Job>();
                                                     job->captured = simulation.Capture(next++, truth);
                                                     return job;
                                                   }) &
          tbb::make_filter<std::shared_ptr<Job>, std::shared_ptr<Job>>(
              tbb::filter_mode::parallel,
              [&](std::shared_ptr<Job> job) {
                // The frame's and the truth's images are encoded concurrently.
                tbb::parallel_invoke([&] { job->frame = writer.Encode(job->captured.frame); },
                                     [&] {
                                       if (job->captured.truth) {
                                         job->truth = sim::EncodeGroundTruth(*job->captured.truth,
                                                                             writer_options.png_compression);
                                       }
                                     });
                return job;
              }) &
          tbb::make_filter<std::shared_ptr<Job>, void>(
              tbb::filter_mode::serial_in_order, [&](const std::shared_ptr<Job>& job) {
                const CapturedFrame& c = job->captured;
                writer.Write(job->frame);
                if (job->truth) {
                  sim::WriteEncodedGroundTruth(writer.GroundTruthDir(c.timestamp_s), *job->truth);
                  writer.WriteGroundTruthPose(c.timestamp_s, c.world_from_rig);
                }
                if (options.progress) options.progress(c.index + 1, total);
              }));
  writer.Finish();
  return SimulateResult{total, out_dir};
}

}  // namespace wheelsight::sensors
