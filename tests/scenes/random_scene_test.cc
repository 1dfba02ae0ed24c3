// The random worlds: determinism, the contract, the documented ranges, and
// drives that stay on the floor and stop short of every drop.
#include "scenes/random_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "core/check.h"
#include "scenes/scene_loader.h"

namespace wheelsight::scenes {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

RandomScene Make(uint64_t seed, std::optional<RandomType> type = std::nullopt) {
  RandomSceneOptions o;
  o.seed = seed;
  o.type = type;
  o.texture_px = 64;  // small textures: the geometry and the draws do not depend on it
  return BuildRandomScene(o);
}

std::string TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("ws_random_scene_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

// The footprint's corners (WheelchairFootprint) at a base pose.
std::vector<Eigen::Vector2d> Corners(double x, double z, double yaw_deg) {
  const WheelchairFootprint f;
  const double yaw = yaw_deg * M_PI / 180.0;
  const Eigen::Vector2d h(-std::sin(yaw), -std::cos(yaw)), l(-std::cos(yaw), std::sin(yaw)), b(x, z);
  return {b + f.front_m * h + f.half_width_m * l, b + f.front_m * h - f.half_width_m * l,
          b - f.rear_m * h - f.half_width_m * l, b - f.rear_m * h + f.half_width_m * l};
}

double SegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

TEST(RandomScene, TheSameSeedGivesTheSameBytesAndSeedsDiffer) {
  const RandomScene a = Make(42), b = Make(42), c = Make(43);
  EXPECT_EQ(a.built.gltf.dump(), b.built.gltf.dump());
  EXPECT_EQ(a.built.trajectory.dump(), b.built.trajectory.dump());
  EXPECT_EQ(a.description.dump(), b.description.dump());
  EXPECT_NE(a.built.gltf.dump(), c.built.gltf.dump());
  // --describe draws the same parameters without making the textures.
  RandomSceneOptions o;
  o.seed = 42;
  o.texture_px = 64;
  EXPECT_EQ(DescribeRandomScene(o).dump(), a.description.dump());
  // The texture size changes the images only, not the world.
  o.texture_px = 128;
  EXPECT_EQ(BuildRandomScene(o).description.dump(), a.description.dump());
}

TEST(RandomScene, EveryTypeIsDrawnAndNamesParse) {
  std::set<std::string> seen;
  for (uint64_t seed = 0; seed < 200; ++seed) seen.insert(RandomTypeName(RandomTypeOfSeed(seed)));
  EXPECT_EQ(seen.size(), AllRandomTypes().size());
  for (RandomType t : AllRandomTypes()) {
    RandomType parsed;
    ASSERT_TRUE(ParseRandomType(RandomTypeName(t), &parsed));
    EXPECT_EQ(parsed, t);
  }
  RandomType unused;
  EXPECT_FALSE(ParseRandomType("stairs", &unused));
  RandomSceneOptions bad;
  bad.fps = 0.0;
  EXPECT_THROW(BuildRandomScene(bad), core::InputError);
  bad.fps = 10.0;
  bad.texture_px = 100;
  EXPECT_THROW(BuildRandomScene(bad), core::InputError);
}

// Written and loaded back through the contract's loader: every type, several
// seeds; the hazards are the ones the type promises.
TEST(RandomScene, EveryTypeLoadsWithTheHazardsItPromises) {
  const std::string dir = TempDir("load");
  for (RandomType type : AllRandomTypes()) {
    for (uint64_t seed : {1u, 2u, 3u}) {
      const RandomScene scene = Make(seed * 7919u, type);
      const std::string name = std::string(RandomTypeName(type)) + std::to_string(seed);
      SCOPED_TRACE(name);
      const std::string path = dir + "/" + name + ".gltf";
      WriteBuiltScene(scene.built, path, dir + "/" + name + ".traj.json");
      const Scene loaded = LoadScene(path);
      ASSERT_TRUE(loaded.lighting.has_value());
      std::map<HazardType, int> count;
      for (const Hazard& h : loaded.hazards) ++count[h.type];
      switch (type) {
        case RandomType::kDropOff:
        case RandomType::kCurb: {
          ASSERT_GE(count[HazardType::kDropOff], 1);
          const double drop = loaded.hazards[0].depth_m;
          if (type == RandomType::kCurb) {
            EXPECT_GE(drop, 0.05 - 1e-9);
            EXPECT_LE(drop, 0.20 + 1e-9);
          } else {
            EXPECT_GE(drop, 0.20 - 1e-9);
            EXPECT_LE(drop, 1.0 + 1e-9);
          }
          break;
        }
        case RandomType::kStairsUp:
        case RandomType::kStairsDown: {
          const HazardType want = type == RandomType::kStairsUp ? HazardType::kStairsUp : HazardType::kStairsDown;
          ASSERT_EQ(count[want], 1);
          for (const Hazard& h : loaded.hazards) {
            EXPECT_GE(h.steps, 2);
            EXPECT_LE(h.steps, 14);
            EXPECT_GE(h.rise_m, 0.13 - 1e-9);
            EXPECT_LE(h.rise_m, 0.20 + 1e-9);
            EXPECT_GE(h.run_m, 0.25 - 1e-9);
            EXPECT_LE(h.run_m, 0.35 + 1e-9);
            const double width = (h.b - h.a).norm();
            EXPECT_GE(width, 0.9 - 1e-9);
            EXPECT_LE(width, 3.0 + 1e-9);
          }
          break;
        }
        case RandomType::kDoor: {
          ASSERT_EQ(count[HazardType::kDoorOpen], 1);
          for (const Hazard& h : loaded.hazards) {
            const double width = (h.b - h.a).norm();
            EXPECT_GE(width, 0.70 - 1e-9);
            EXPECT_LE(width, 1.20 + 1e-9);
          }
          break;
        }
        case RandomType::kRamp: {
          ASSERT_EQ(count[HazardType::kRamp], 1);
          EXPECT_GE(loaded.hazards[0].slope_deg, 2.0 - 1e-9);
          EXPECT_LE(loaded.hazards[0].slope_deg, 10.0 + 1e-9);
          break;
        }
        case RandomType::kClutter:
        case RandomType::kCorridor: EXPECT_TRUE(loaded.hazards.empty()); break;
        case RandomType::kMixed: EXPECT_GE(loaded.hazards.size(), 1u); break;
      }
    }
  }
}

// Over many seeds: the drawn parameters stay in their documented ranges, the
// drive's footprint stays on the free floor, and it never comes within
// 0.5 m of a drop-off or the top of a flight down.
TEST(RandomScene, DrivesStayOnTheFloorAndStopShortOfDrops) {
  for (uint64_t seed = 1000; seed < 1090; ++seed) {
    RandomSceneOptions o;
    o.seed = seed;
    o.texture_px = 32;
    const RandomScene scene = BuildRandomScene(o);
    SCOPED_TRACE("seed " + std::to_string(seed) + " " + RandomTypeName(scene.type));
    const json& d = scene.description;
    const json& mount = d.at("mount");
    EXPECT_GE(mount.at("height_m").get<double>(), 0.7);
    EXPECT_LE(mount.at("height_m").get<double>(), 1.3);
    EXPECT_GE(mount.at("pitch_deg").get<double>(), -35.0);
    EXPECT_LE(mount.at("pitch_deg").get<double>(), -10.0);
    EXPECT_LE(std::abs(mount.at("roll_deg").get<double>()), 3.0);
    const double speed = d.at("drive").at("speed_mps").get<double>();
    EXPECT_GE(speed, 0.2);
    EXPECT_LE(speed, 1.2);
    EXPECT_LE(d.at("drive").at("edge_angle_deg").get<double>(), 40.0);
    EXPECT_EQ(scene.built.trajectory.at("mount"), mount);
    // Sample the path like the simulator interpolates it.
    const json& path = scene.built.trajectory.at("path");
    ASSERT_GE(path.size(), 2u);
    std::vector<std::array<double, 3>> poses;
    for (size_t i = 0; i + 1 < path.size(); ++i) {
      const json &a = path[i], &b = path[i + 1];
      EXPECT_GT(b.at("t").get<double>(), a.at("t").get<double>());
      for (int k = 0; k < 10; ++k) {
        const double s = k / 10.0;
        poses.push_back({a["x"].get<double>() + s * (b["x"].get<double>() - a["x"].get<double>()),
                         a["z"].get<double>() + s * (b["z"].get<double>() - a["z"].get<double>()),
                         a["yaw_deg"].get<double>() + s * (b["yaw_deg"].get<double>() - a["yaw_deg"].get<double>())});
      }
    }
    const json& last = path.back();
    poses.push_back({last["x"].get<double>(), last["z"].get<double>(), last["yaw_deg"].get<double>()});
    double nearest_drop = 1e9;
    for (const auto& p : poses) {
      for (const Eigen::Vector2d& c : Corners(p[0], p[1], p[2])) {
        bool inside = false;
        for (const Eigen::Vector4d& r : scene.built.free_space) {
          inside = inside || (c.x() >= r[0] - 1e-6 && c.x() <= r[2] + 1e-6 && c.y() >= r[1] - 1e-6 && c.y() <= r[3] + 1e-6);
        }
        EXPECT_TRUE(inside) << "footprint corner (" << c.x() << ", " << c.y() << ") off the floor at pose (" << p[0]
                            << ", " << p[1] << ", " << p[2] << ")";
        for (const Hazard& h : scene.built.hazards) {
          if (h.type != HazardType::kDropOff && h.type != HazardType::kStairsDown) continue;
          nearest_drop = std::min(nearest_drop, SegmentDistance(c, {h.a.x(), h.a.z()}, {h.b.x(), h.b.z()}));
        }
      }
    }
    EXPECT_GE(nearest_drop, 0.5 - 1e-6);
    // Objects stand clear of the footprint (their boxes do not contain a corner).
    for (const BuiltObject& object : scene.built.objects) {
      if (object.semantic != SemanticClass::kObstacle) continue;
      for (const auto& p : poses) {
        for (const Eigen::Vector2d& c : Corners(p[0], p[1], p[2])) {
          const bool hit = c.x() > object.bounds.min().x() && c.x() < object.bounds.max().x() &&
                           c.y() > object.bounds.min().z() && c.y() < object.bounds.max().z() &&
                           object.bounds.min().y() < 1.0;
          EXPECT_FALSE(hit) << object.name;
        }
      }
    }
  }
}

TEST(SceneLighting, TheLoaderReadsAndChecksIt) {
  const std::string dir = TempDir("lighting");
  RandomScene scene = Make(5);
  auto write = [&](const json& lighting) {
    json gltf = scene.built.gltf;
    gltf["scenes"][0]["extras"]["lighting"] = lighting;
    const std::string path = dir + "/s.gltf";
    std::ofstream(path) << gltf.dump();
    return path;
  };
  const Scene ok = LoadScene(write({{"direction", {0, -2, 0}}, {"intensity", 0.5}, {"ambient", 1.5}}));
  ASSERT_TRUE(ok.lighting);
  EXPECT_NEAR(ok.lighting->direction.y(), -1.0f, 1e-6f);
  EXPECT_FLOAT_EQ(ok.lighting->intensity, 0.5f);
  EXPECT_FLOAT_EQ(ok.lighting->ambient, 1.5f);
  for (const json& bad : {json{{"direction", {0, 0, 0}}}, json{{"intensity", -1}}, json{{"ambient", 11}},
                          json{{"colour", {1, 1, 1}}}, json("bright")}) {
    SCOPED_TRACE(bad.dump());
    try {
      LoadScene(write(bad));
      ADD_FAILURE() << "accepted";
    } catch (const core::InputError& e) {
      EXPECT_NE(std::string(e.what()).find("extras.lighting"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace wheelsight::scenes
