// A replayed stereo camera gets the stereo detection defaults: `live
// --source sequence:SEQ` on a Bumblebee2 sequence gives the detections of
// `detect` on the same folder, and so does a recording that names itself as
// the live stereo camera does ("stereo") and carries no depth model (written
// before sequence.json had one), whose preset must be passive stereo's, not
// the Kinect's.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/file_io.h"
#include "tests/live/test_util.h"

namespace wheelsight {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using testing::CliResult;
using testing::Q;
using testing::RunWheelsight;

// frames.jsonl without the timing (which differs run to run).
std::vector<json> Lines(const fs::path& detections_dir) {
  std::vector<json> lines;
  std::istringstream in(core::ReadTextFile((detections_dir / "frames.jsonl").string()));
  for (std::string line; std::getline(in, line);) {
    json j = json::parse(line);
    j.erase("timing_ms");
    lines.push_back(j);
  }
  return lines;
}

void ExpectSameDetections(const fs::path& a, const fs::path& b) {
  const std::vector<json> la = Lines(a), lb = Lines(b);
  ASSERT_EQ(la.size(), lb.size());
  for (size_t i = 0; i < la.size(); ++i) EXPECT_EQ(la[i], lb[i]) << "frame " << i;
  // The same ground masks, byte for byte.
  for (const auto& entry : fs::directory_iterator(a / "ground")) {
    EXPECT_EQ(core::ReadTextFile(entry.path().string()),
              core::ReadTextFile((b / "ground" / entry.path().filename()).string()))
        << entry.path();
  }
}

class ReplayPreset : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir("replay_preset");
    const CliResult sim = RunWheelsight("-q simulate --trajectory " +
                                        Q(std::string(WS_SOURCE_DIR) + "/scenes/suite/dropoff_40cm.traj.json") +
                                        " --sensor bumblebee2 --frames 8 --out " + Q(*dir_ / "seq"));
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
    // The offline detections the tests compare with, made here: ctest runs
    // each test in a process of its own.
    const CliResult offline = RunWheelsight("-q detect --sequence " + Q(*dir_ / "seq") + " --out " + Q(*dir_ / "det"));
    ASSERT_EQ(offline.exit_code, 0) << offline.err;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static testing::TempDir* dir_;
};
testing::TempDir* ReplayPreset::dir_ = nullptr;

TEST_F(ReplayPreset, LiveReplayOfABumblebee2SequenceEqualsDetect) {
  const fs::path seq = *dir_ / "seq";
  const CliResult live = RunWheelsight("-q live --source sequence:" + Q(seq) + " --no-window --fast --out " +
                                       Q(*dir_ / "live"));
  ASSERT_EQ(live.exit_code, 0) << live.err;
  ExpectSameDetections(*dir_ / "det", *dir_ / "live");
  const json summary = core::ReadJsonFile((fs::path(*dir_ / "live") / "detections.json").string());
  EXPECT_EQ(summary.at("preset"), "passive_stereo/any");
  EXPECT_EQ(summary.at("options").at("detect.hazards.drop_off.frontier_options.no_return"), false);
  EXPECT_EQ(summary.at("options").at("detect.hazards.drop_off.require_frontier"), true);
  EXPECT_EQ(summary.at("options"), core::ReadJsonFile((fs::path(*dir_ / "det") / "detections.json").string()).at("options"));
}

TEST_F(ReplayPreset, AStereoRecordingWithoutADepthModelGetsTheStereoPreset) {
  // The folder as an older build's `live --source stereo:... --record` wrote it.
  const fs::path seq = *dir_ / "stereo_rec";
  fs::copy(*dir_ / "seq", seq, fs::copy_options::recursive);
  json manifest = core::ReadJsonFile((seq / "sequence.json").string());
  manifest["sensor"] = "stereo";
  manifest.erase("depth_model");
  manifest["has_ground_truth"] = false;
  std::ofstream((seq / "sequence.json").string()) << manifest.dump(2);
  fs::remove_all(seq / "gt");

  const CliResult offline = RunWheelsight("-q detect --sequence " + Q(seq) + " --out " + Q(*dir_ / "stereo_det"));
  ASSERT_EQ(offline.exit_code, 0) << offline.err;
  const CliResult live = RunWheelsight("-q live --source sequence:" + Q(seq) + " --no-window --fast --out " +
                                       Q(*dir_ / "stereo_live"));
  ASSERT_EQ(live.exit_code, 0) << live.err;
  ExpectSameDetections(*dir_ / "stereo_det", *dir_ / "stereo_live");
  const json summary = core::ReadJsonFile((fs::path(*dir_ / "stereo_live") / "detections.json").string());
  EXPECT_EQ(summary.at("preset"), "passive_stereo/any");
  EXPECT_EQ(summary.at("depth_model").at("modality"), "passive_stereo");
  EXPECT_EQ(summary.at("depth_model").at("simulated"), false);
  EXPECT_EQ(summary.at("options").at("detect.hazards.drop_off.frontier_options.no_return"), false);
  EXPECT_EQ(summary.at("options").at("detect.hazards.drop_off.require_frontier"), true);
  // The same frames as the Bumblebee2 sequence, so the same detections: the
  // real-stereo preset is the simulated one's.
  ExpectSameDetections(*dir_ / "stereo_det", *dir_ / "det");
}

TEST_F(ReplayPreset, DetectOptionsReproduceARunAndSetOverridesByName) {
  const fs::path seq = *dir_ / "seq";
  ASSERT_EQ(RunWheelsight("-q detect --sequence " + Q(seq) + " --out " + Q(*dir_ / "tuned") +
                          " --set detect.ground_plane.inlier_threshold_m=0.025 --set detect.hazards.doors=false")
                .exit_code,
            0);
  const json tuned = core::ReadJsonFile((fs::path(*dir_ / "tuned") / "detections.json").string());
  EXPECT_EQ(tuned.at("options").at("detect.ground_plane.inlier_threshold_m"), 0.025);
  EXPECT_EQ(tuned.at("options").at("detect.hazards.doors"), false);
  const CliResult again = RunWheelsight("-q detect --sequence " + Q(seq) + " --out " + Q(*dir_ / "again") +
                                        " --options " + Q(fs::path(*dir_ / "tuned") / "detections.json"));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  ExpectSameDetections(*dir_ / "tuned", *dir_ / "again");
  EXPECT_EQ(core::ReadJsonFile((fs::path(*dir_ / "again") / "detections.json").string()).at("options"), tuned.at("options"));

  const CliResult unknown = RunWheelsight("-q detect --sequence " + Q(seq) + " --out " + Q(*dir_ / "bad") +
                                          " --set detect.ground_plane.inlier_treshold_m=0.02");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("'detect.ground_plane.inlier_treshold_m': unknown option"), std::string::npos)
      << unknown.err;
  const CliResult range = RunWheelsight("-q detect --sequence " + Q(seq) + " --out " + Q(*dir_ / "bad") +
                                        " --set detect.ground_plane.ransac.confidence=1.5");
  EXPECT_EQ(range.exit_code, 2);
  EXPECT_NE(range.err.find("must be in [0, 1], got 1.5"), std::string::npos) << range.err;
  const CliResult sensor_key = RunWheelsight("-q detect --sequence " + Q(seq) + " --out " + Q(*dir_ / "bad") +
                                             " --set ambient_ir=0.2");
  EXPECT_EQ(sensor_key.exit_code, 2);
  EXPECT_NE(sensor_key.err.find("detection options only"), std::string::npos) << sensor_key.err;
}

}  // namespace
}  // namespace wheelsight
