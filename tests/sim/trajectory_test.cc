#include "sim/trajectory.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/check.h"
#include "core/pose.h"

namespace wheelsight::sim {
namespace {

nlohmann::json Example() {
  return nlohmann::json::parse(R"({
    "scene": "corridor_dropoff.gltf", "fps": 30,
    "mount": {"height_m": 0.90, "forward_m": 0.30, "pitch_deg": -20, "roll_deg": 0},
    "path": [{"t": 0.0, "x": 0.0, "z": 0.0, "yaw_deg": 0}, {"t": 8.0, "x": 0.0, "z": -8.0, "yaw_deg": 0}]})");
}

TEST(Trajectory, ContractExampleParsesAndInterpolates) {
  const Trajectory t = ParseTrajectory(Example(), "/data/t.json");
  EXPECT_EQ(t.scene, "/data/corridor_dropoff.gltf");
  EXPECT_EQ(t.FrameCount(), 241);
  const Eigen::Vector3d base = t.WorldFromBase(2.0).translation();
  EXPECT_NEAR(base.z(), -2.0, 1e-12);
  EXPECT_NEAR(t.BaseVelocity(4.0).z(), -1.0, 1e-9);
}

TEST(Trajectory, YawZeroLooksTowardMinusZAndCameraSitsOnTheMount) {
  const Trajectory t = ParseTrajectory(Example(), "t.json");
  const core::Rigid3d world_from_cam = t.WorldFromCamera(0.0);
  // Camera centre: 0.9 m up, 0.3 m ahead (toward -Z).
  EXPECT_LT((world_from_cam.translation() - Eigen::Vector3d(0, 0.9, -0.3)).norm(), 1e-12);
  // Optical axis (OpenCV +z) pitched 20 degrees down from -Z.
  const Eigen::Vector3d axis = world_from_cam.linear() * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(axis.y(), -std::sin(20 * M_PI / 180), 1e-12);
  EXPECT_NEAR(axis.z(), -std::cos(20 * M_PI / 180), 1e-12);
  // OpenCV +y (image down) has a downward world component.
  EXPECT_LT((world_from_cam.linear() * Eigen::Vector3d::UnitY()).y(), 0.0);
  EXPECT_TRUE(core::IsValidRigid(world_from_cam));
}

TEST(Trajectory, PositiveYawTurnsLeftAndRollIsClockwiseFromBehind) {
  nlohmann::json j = Example();
  j["path"][1]["yaw_deg"] = 90;
  j["mount"]["pitch_deg"] = 0;
  j["mount"]["roll_deg"] = 10;
  const Trajectory t = ParseTrajectory(j, "t.json");
  // At yaw 90 the chair faces -X (left of -Z seen from above).
  const Eigen::Vector3d forward = t.WorldFromBase(8.0).linear() * -Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(forward.x(), -1.0, 1e-12);
  // Roll +10: the camera's right axis dips (clockwise seen from behind).
  const Eigen::Vector3d right = t.WorldFromCamera(0.0).linear() * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(right.y(), -std::sin(10 * M_PI / 180), 1e-12);
}

TEST(Trajectory, YawInterpolatesAlongTheShorterArc) {
  nlohmann::json j = Example();
  j["path"][0]["yaw_deg"] = 170;
  j["path"][1]["yaw_deg"] = -170;
  const Trajectory t = ParseTrajectory(j, "t.json");
  const Eigen::Vector3d forward = t.WorldFromBase(4.0).linear() * -Eigen::Vector3d::UnitZ();
  // Halfway between 170 and -170 the short way is 180: facing +Z.
  EXPECT_NEAR(forward.z(), 1.0, 1e-12);
}

TEST(Trajectory, MalformedFilesAreRefusedNamingTheField) {
  auto expect = [](nlohmann::json j, const std::string& fragment) {
    try {
      ParseTrajectory(j, "t.json");
      ADD_FAILURE() << "accepted: " << j.dump();
    } catch (const core::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  nlohmann::json j = Example();
  j["path"][1]["t"] = 0.0;
  expect(j, "t.json.path[1].t");
  j = Example();
  j["path"][0]["x"] = "zero";
  expect(j, "t.json.path[0].x");
  j = Example();
  j["fps"] = 0;
  expect(j, "t.json.fps");
  j = Example();
  j["mount"]["tilt"] = 3;
  expect(j, "t.json.mount.tilt: unknown key");
  j = Example();
  j["path"] = nlohmann::json::array();
  expect(j, "t.json.path");
  j = Example();
  j.erase("path");
  expect(j, "t.json.path: missing");
  j = Example();
  j["path"][0].erase("z");
  expect(j, "path[0].z: missing");
  // NaN cannot be spelled in JSON; a number too large to be finite is refused.
  EXPECT_THROW(LoadTrajectory("/nonexistent/t.json"), core::InputError);
  const std::string path = (std::filesystem::temp_directory_path() / "ws_bad_traj.json").string();
  std::ofstream(path) << R"({"path": [{"t": 0, "x": 1e999, "z": 0}]})";
  EXPECT_THROW(LoadTrajectory(path), core::InputError);
  std::ofstream(path) << "{ not json";
  EXPECT_THROW(LoadTrajectory(path), core::InputError);
  std::filesystem::remove(path);
}

TEST(Trajectory, JsonRoundTrip) {
  const Trajectory t = ParseTrajectory(Example(), "t.json");
  const Trajectory back = ParseTrajectory(TrajectoryToJson(t), "t2.json");
  EXPECT_EQ(back.FrameCount(), t.FrameCount());
  EXPECT_LT((back.WorldFromCamera(3.3).matrix() - t.WorldFromCamera(3.3).matrix()).norm(), 1e-12);
}

}  // namespace
}  // namespace wheelsight::sim
