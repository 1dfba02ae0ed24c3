// Trajectory JSON: the input is traj.json. An accepted trajectory is also
// evaluated (frame count, poses at its ends and middle, velocity), so a
// file the reader lets through cannot make the simulator misbehave.
#include <cmath>

#include "fuzz/fuzz_util.h"
#include "sim/trajectory.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace wheelsight;
  const std::string path = fuzz::WriteInput("traj.json", {reinterpret_cast<const char*>(data), size});
  return fuzz::RunAcceptingInputError([&] {
    const sim::Trajectory trajectory = sim::LoadTrajectory(path);
    const int frames = trajectory.FrameCount();
    if (frames < 1) std::abort();  // an accepted trajectory yields at least its first frame
    for (const double t : {trajectory.StartTime(), 0.5 * (trajectory.StartTime() + trajectory.EndTime()),
                           trajectory.FrameTime(frames - 1), trajectory.EndTime()}) {
      const core::Rigid3d pose = trajectory.WorldFromCamera(t);
      if (!pose.matrix().allFinite()) std::abort();  // accepted input must give finite poses
      (void)trajectory.BaseVelocity(t);
    }
    (void)sim::TrajectoryToJson(trajectory).dump();
  });
}
