// One simulated frame of a trajectory through a sensor, with its exact truth,
// for the detect tests that run the whole pipeline on rendered scenes.
#pragma once

#include <Eigen/Core>

#include "core/frame.h"
#include "sensors/sensor.h"
#include "sim/ground_truth.h"
#include "sim/raycaster.h"
#include "sim/trajectory.h"

namespace wheelsight::detect::testing {

struct SimulatedFrame {
  core::Frame frame;
  sim::FrameTruth truth;
};

// Truth options with the sensor's working range (as `simulate` sets them).
inline sim::GroundTruthOptions TruthOptionsFor(const sensors::Sensor& sensor) {
  sim::GroundTruthOptions options;
  options.range_min_m = sensor.RangeMinM();
  options.range_max_m = sensor.RangeMaxM();
  return options;
}

// Frame i of the trajectory: the camera on the floor under the base, the
// sensor's capture and the truth in its depth camera.
inline SimulatedFrame CaptureFrame(const sim::RayCaster& caster, const sim::Trajectory& trajectory,
                                   const sensors::Sensor& sensor, const sim::GroundTruthOptions& truth_options,
                                   int i) {
  const double t = trajectory.FrameTime(i);
  const Eigen::Vector3d base = trajectory.WorldFromBase(t).translation();
  const double floor_height_m = sim::FloorHeightAt(caster, base.x(), base.z());
  sensors::CaptureContext context;
  context.caster = &caster;
  context.world_from_rig = trajectory.WorldFromCamera(t, floor_height_m);
  context.velocity_in_world = trajectory.BaseVelocity(t);
  context.timestamp_s = t;
  context.frame_index = i;
  SimulatedFrame out;
  out.frame = sensor.Capture(context);
  out.frame.index = i;
  out.frame.timestamp_s = t;
  out.truth = sim::ComputeGroundTruth(caster, sensor.DepthCamera(), context.world_from_rig, floor_height_m, t,
                                      truth_options);
  return out;
}

}  // namespace wheelsight::detect::testing
