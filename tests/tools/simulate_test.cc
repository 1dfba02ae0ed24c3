// End-to-end: `wheelsight simulate` through the real binary.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/image_io.h"
#include "core/sequence.h"
#include "scenes/scene_builder.h"
#include "scenes/scene_loader.h"
#include "tests/tools/cli_runner.h"

namespace wheelsight {
namespace {
namespace fs = std::filesystem;
using testing::RunWheelsight;
using testing::TempDir;

// A scene written by hand, not by our builder: a 4 x 10 m floor and a box,
// the buffer embedded as base64. Proves simulate works on any conforming scene.
const char* kHandWrittenScene = R"({
  "asset": {"version": "2.0", "generator": "hand"},
  "scene": 0,
  "scenes": [{"nodes": [0, 1], "extras": {"hazards": []}}],
  "nodes": [
    {"name": "floor", "mesh": 0, "extras": {"class": "floor"}},
    {"name": "box", "mesh": 0, "scale": [0.25, 1, 0.1], "translation": [0, 0.5, -3], "rotation": [0.7071068, 0, 0, 0.7071068]}
  ],
  "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
  "buffers": [{"byteLength": 60, "uri": "data:application/octet-stream;base64,AAAAwAAAAAAAACDBAAAAQAAAAAAAACDBAAAAQAAAAAAAAKBAAAAAwAAAAAAAAKBAAAABAAIAAAACAAMA"}],
  "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
  "accessors": [
    {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-2, 0, -10], "max": [2, 0, 5]},
    {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}
  ]
})";

const char* kTrajectory = R"({"fps": 10, "mount": {"height_m": 1.0, "forward_m": 0.3, "pitch_deg": -25},
  "path": [{"t": 0, "x": 0, "z": 0}, {"t": 0.4, "x": 0, "z": -0.4}]})";

TEST(Simulate, WorksOnAHandWrittenSceneAndIsDeterministic) {
  TempDir dir("simulate");
  std::ofstream(dir / "hand.gltf") << kHandWrittenScene;
  std::ofstream(dir / "t.json") << kTrajectory;
  const std::string base = "simulate --trajectory " + (dir / "t.json") + " --scene " + (dir / "hand.gltf") +
                           " --sensor ideal --seed 5 --out ";
  const auto first = RunWheelsight("--threads 1 " + base + (dir / "a"));
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const auto second = RunWheelsight("--threads 2 " + base + (dir / "b"));
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_NE(first.out.find("simulated 5 frames"), std::string::npos) << first.out;

  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(dir.path() / "a")) {
    if (!entry.is_regular_file()) continue;
    const fs::path relative = fs::relative(entry.path(), dir.path() / "a");
    ASSERT_TRUE(fs::exists(dir.path() / "b" / relative)) << relative;
    if (relative == "sequence.json") continue;  // names its own scene path, the same here anyway
    EXPECT_EQ(testing::ReadFile(entry.path()), testing::ReadFile(dir.path() / "b" / relative))
        << relative << " differs between 1 and 2 threads";
    ++files;
  }
  EXPECT_GT(files, 5 * 6);

  // The ideal sensor's depth is the exact truth (to the PNG's 0.2 mm), and the
  // manifest carries the scene's hash and the seed.
  const core::SequenceReader reader((dir.path() / "a").string());
  ASSERT_EQ(reader.size(), 5);
  EXPECT_EQ(reader.manifest().scene_sha256, scenes::Sha256OfFile(dir / "hand.gltf"));
  EXPECT_EQ(reader.manifest().seed, 5u);
  for (int i = 0; i < reader.size(); ++i) {
    const core::Frame frame = reader.ReadFrame(i);
    const cv::Mat truth = core::ReadPfm(reader.GroundTruthDir(i) + "/depth.pfm");
    cv::Mat difference;
    cv::absdiff(frame.depth_m, truth, difference);
    double worst = 0;
    cv::minMaxLoc(difference, nullptr, &worst);
    EXPECT_LE(worst, 0.5 / core::kTumDepthScale + 1e-6) << "frame " << i;
    EXPECT_GT(cv::countNonZero(frame.depth_m), 640 * 480 / 4) << "the floor fills the lower image";
    ASSERT_TRUE(reader.GroundTruthPose(i).has_value());
    EXPECT_NEAR(reader.GroundTruthPose(i)->translation().y(), 1.0, 1e-9);
  }
}

TEST(Simulate, BuiltInSceneRuns) {
  TempDir dir("simulate_builtin");
  const scenes::WrittenScene written = scenes::BuildDefaultScene(dir / "scene");
  const auto result = RunWheelsight("-q simulate --trajectory " + written.trajectory_path +
                                    " --sensor ideal --frames 2 --out " + (dir / "seq"));
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_TRUE(fs::exists(dir.path() / "seq" / "sequence.json"));
}

TEST(Simulate, BadInputsFailWithOneLineAndLeaveNoCompleteLookingFolder) {
  TempDir dir("simulate_bad");
  std::ofstream(dir / "t.json") << kTrajectory;
  std::ofstream(dir / "broken.gltf") << "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [";
  struct Case {
    std::string args, fragment;
  };
  const Case cases[] = {
      {"simulate --trajectory " + (dir / "missing.json") + " --sensor ideal --out " + (dir / "o1"), "missing.json"},
      {"simulate --trajectory " + (dir / "t.json") + " --sensor ideal --out " + (dir / "o2"), "names no scene"},
      {"simulate --trajectory " + (dir / "t.json") + " --scene " + (dir / "broken.gltf") + " --sensor ideal --out " +
           (dir / "o3"),
       "broken.gltf"},
      {"simulate --trajectory " + (dir / "t.json") + " --scene " + (dir / "broken.gltf") + " --sensor nosuch --out " +
           (dir / "o4"),
       "broken.gltf"},
  };
  for (const Case& c : cases) {
    const auto result = RunWheelsight(c.args);
    EXPECT_EQ(result.exit_code, 2) << c.args << "\n" << result.err;
    EXPECT_NE(result.err.find(c.fragment), std::string::npos) << result.err;
    EXPECT_EQ(std::count(result.err.begin(), result.err.end(), '\n'), 1) << "one line: " << result.err;
  }
  for (const char* out : {"o1", "o2", "o3", "o4"}) {
    EXPECT_FALSE(fs::exists(dir.path() / out / "sequence.json")) << out;
  }
  // An unknown sensor option is refused naming it.
  std::ofstream(dir / "hand.gltf") << kHandWrittenScene;
  const auto unknown = RunWheelsight("simulate --trajectory " + (dir / "t.json") + " --scene " + (dir / "hand.gltf") +
                                     " --sensor ideal --set wobble=3 --out " + (dir / "o5"));
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("wobble"), std::string::npos) << unknown.err;
}

}  // namespace
}  // namespace wheelsight
