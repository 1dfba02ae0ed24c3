// Bad input everywhere (docs/hardening.md "Bad input"): every
// subcommand refuses a missing or malformed input with exit code 2 and one
// line "error: <file or flag>: <rule>"; a sequence with a missing or
// truncated frame stops `detect` naming that frame and leaves no
// detections.json (the folder reads as incomplete, never as a shorter
// complete run); NaN/inf and all-invalid depth give no ground and no hazards
// instead of errors or phantom obstacles; a camera looking at the ceiling
// finds no ground and no hazards; absurd image sizes are refused before any
// allocation; unknown keys in config files are refused naming the key.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/check.h"
#include "core/image_io.h"
#include "core/sequence.h"
#include "detect/detections_io.h"
#include "detect/pipeline.h"
#include "live/stereo.h"
#include "tests/core/message_test_util.h"
#include "tests/detect/synthetic_scene.h"
#include "tests/tools/cli_runner.h"
#include "tests/detect/preset_for.h"

namespace wheelsight {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using testing::CliResult;
using testing::ReadFile;
using testing::RunWheelsight;
using testing::TempDir;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

std::string Q(const std::string& path) { return "'" + path + "'"; }

// A refusal: exit 2 (4: `live` source fault), stderr exactly one line "error: ..." that contains `names`.
::testing::AssertionResult Refused(const CliResult& r, const std::string& names, int exit_code = 2) {
  if (r.exit_code != exit_code) {
    return ::testing::AssertionFailure() << "exit " << r.exit_code << ", stderr: " << r.err << " stdout: " << r.out;
  }
  std::string err = r.err;
  // Lines before the error (progress, notices) are allowed; the error is the last line, one line.
  while (!err.empty() && err.back() == '\n') err.pop_back();
  const size_t last = err.rfind('\n');
  const std::string line = last == std::string::npos ? err : err.substr(last + 1);
  if (line.rfind("error: ", 0) != 0) return ::testing::AssertionFailure() << "last stderr line is not 'error: ...': " << r.err;
  if (line.find(names) == std::string::npos) {
    return ::testing::AssertionFailure() << "error does not name '" << names << "': " << line;
  }
  return ::testing::AssertionSuccess();
}

void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

// One small simulated run (ideal sensor, the built-in drop-off corridor,
// 3 frames) shared by the tests that corrupt copies of it.
class BadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    base_ = new TempDir("bad_input_base");
    const CliResult r = RunWheelsight("run --sensor ideal --frames 3 --no-report --out " + Q(*base_ / "run"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    delete base_;
    base_ = nullptr;
  }
  // A copy of the base sequence in `dir`/seq.
  static std::string CopySequence(const TempDir& dir) {
    const fs::path to = dir.path() / "seq";
    fs::copy(base_->path() / "run" / "sequence", to, fs::copy_options::recursive);
    return to.string();
  }
  static std::string BaseScene() { return *base_ / "run/scene/default_dropoff.gltf"; }
  static std::string BaseTrajectory() { return *base_ / "run/scene/default_dropoff.traj.json"; }
  static std::vector<std::string> DepthFrames(const std::string& seq) {
    const core::SequenceReader reader(seq);
    std::vector<std::string> out;
    for (int i = 0; i < reader.size(); ++i) out.push_back(seq + "/depth/" + core::FormatTimestamp(reader.Timestamp(i)) + ".png");
    return out;
  }
  static TempDir* base_;
};
TempDir* BadInput::base_ = nullptr;

// --- truncated and missing frames ------------------------------------------

TEST_F(BadInput, MissingFrameStopsDetectNamingItAndLeavesNoSummary) {
  TempDir dir("bad_missing");
  const std::string seq = CopySequence(dir);
  const auto frames = DepthFrames(seq);
  ASSERT_EQ(frames.size(), 3u);
  fs::remove(frames[1]);
  const CliResult r = RunWheelsight("detect --sequence " + Q(seq) + " --out " + Q(dir / "det"));
  EXPECT_TRUE(Refused(r, frames[1] + ": missing frame"));
  // No detections.json: the folder is an interrupted run, refused by every reader.
  EXPECT_FALSE(fs::exists(dir / "det/detections.json"));
  EXPECT_THROW(detect::DetectionsReader(dir / "det"), core::InputError);
  const CliResult e = RunWheelsight("evaluate --sequence " + Q(seq) + " --detections " + Q(dir / "det") + " --out " +
                                    Q(dir / "m.json"));
  EXPECT_TRUE(Refused(e, "detections.json"));
  EXPECT_FALSE(fs::exists(dir / "m.json"));
}

TEST_F(BadInput, TruncatedFrameStopsDetectNamingIt) {
  TempDir dir("bad_truncated");
  const std::string seq = CopySequence(dir);
  const auto frames = DepthFrames(seq);
  const std::string bytes = ReadFile(frames[2]);
  WriteText(frames[2], bytes.substr(0, bytes.size() / 2));
  const CliResult r = RunWheelsight("detect --sequence " + Q(seq) + " --out " + Q(dir / "det"));
  EXPECT_TRUE(Refused(r, frames[2]));
  EXPECT_FALSE(fs::exists(dir / "det/detections.json"));
  // An empty frame file too.
  WriteText(frames[2], "");
  EXPECT_TRUE(Refused(RunWheelsight("detect --sequence " + Q(seq) + " --out " + Q(dir / "det")), frames[2] + ": empty file"));
}

TEST_F(BadInput, SequenceJsonClaimingMoreFramesThanListedIsRefused) {
  TempDir dir("bad_count");
  const std::string seq = CopySequence(dir);
  json manifest = json::parse(ReadFile(seq + "/sequence.json"));
  manifest["frame_count"] = 4;
  WriteText(seq + "/sequence.json", manifest.dump());
  EXPECT_TRUE(Refused(RunWheelsight("detect --sequence " + Q(seq) + " --out " + Q(dir / "det")), "frame_count"));
  fs::remove(seq + "/sequence.json");  // interrupted simulate: no sequence.json; the TUM lists alone are a TUM folder
  manifest["frame_count"] = 3;
}

TEST_F(BadInput, MissingGroundTruthStopsEvaluateNamingTheFile) {
  TempDir dir("bad_gt");
  const std::string seq = CopySequence(dir);
  ASSERT_EQ(RunWheelsight("detect --sequence " + Q(seq) + " --out " + Q(dir / "det")).exit_code, 0);
  const core::SequenceReader reader(seq);
  const std::string gt = reader.GroundTruthDir(1) + "/gt.json";
  ASSERT_TRUE(fs::exists(gt));
  fs::remove(gt);
  const CliResult r = RunWheelsight("evaluate --sequence " + Q(seq) + " --detections " + Q(dir / "det") + " --out " +
                                    Q(dir / "m.json"));
  EXPECT_TRUE(Refused(r, "gt.json"));
  EXPECT_FALSE(fs::exists(dir / "m.json"));
}

// --- NaN / inf / all-invalid depth -------------------------------------------

detect::Detections Process(const core::Frame& frame) {
  detect::Pipeline pipeline(detect::PresetFor("kinect_v1"));
  return pipeline.Process(frame);
}

void ExpectNoGroundNoHazards(const detect::Detections& d, const std::string& what) {
  EXPECT_FALSE(d.ground_plane.has_value()) << what;
  EXPECT_FALSE(d.nearest_obstacle_m.has_value()) << what;
  EXPECT_TRUE(d.obstacles.empty()) << what;
  EXPECT_TRUE(d.drop_offs.empty()) << what;
  EXPECT_TRUE(d.stairs_up.empty()) << what;
  EXPECT_TRUE(d.doors.empty()) << what;
}

TEST(BadDepth, AllInvalidNaNAndInfFramesGiveNoGroundAndNoHazards) {
  const core::Frame clean = detect::testing::RenderSynthetic({}).frame;
  for (const auto& [name, value] : std::vector<std::pair<std::string, float>>{
           {"zero (Kinect 2047 = no reading)", 0.0f}, {"NaN", kNaN}, {"+inf", kInf}, {"-inf", -kInf}, {"-1 m", -1.0f}}) {
    core::Frame frame = clean;
    frame.depth_m = cv::Mat(clean.depth_m.size(), CV_32F, cv::Scalar(value));
    detect::Detections d;
    try {
      d = Process(frame);
    } catch (const core::InputError& e) {
      ADD_FAILURE() << name << ": a frame without readings must be processed (no ground), not refused: " << e.what();
      continue;
    }
    ExpectNoGroundNoHazards(d, name);
  }
}

TEST(BadDepth, NaNAndInfSprinkledOverAFloorDoNotCreateHazards) {
  detect::testing::SyntheticScene scene;
  scene.wall_ahead_m = 4.0;
  const core::Frame clean = detect::testing::RenderSynthetic(scene).frame;
  core::Frame dirty = clean;
  for (int v = 0; v < dirty.depth_m.rows; ++v) {
    for (int u = 0; u < dirty.depth_m.cols; ++u) {
      float& z = dirty.depth_m.at<float>(v, u);
      if (u % 3 == 0) z = kNaN;
      else if (v % 5 == 0) z = (u % 2) ? kInf : -kInf;
    }
  }
  const detect::Detections a = Process(clean), b = Process(dirty);
  ASSERT_TRUE(a.ground_plane.has_value());
  ASSERT_TRUE(b.ground_plane.has_value()) << "NaN/inf pixels must be skipped, the rest still finds the floor";
  EXPECT_NEAR(b.ground_plane->camera_height_m, 0.9, 0.02);
  EXPECT_NEAR(b.ground_plane->pitch_deg, -20.0, 1.0);
  EXPECT_LE(b.drop_offs.size(), a.drop_offs.size());
  EXPECT_LE(b.stairs_up.size(), a.stairs_up.size());
  EXPECT_LE(b.doors.size(), a.doors.size());
  if (b.nearest_obstacle_m) {
    ASSERT_TRUE(a.nearest_obstacle_m.has_value()) << "an obstacle appeared from NaN/inf only";
    EXPECT_GT(*b.nearest_obstacle_m, *a.nearest_obstacle_m - 0.1);
  }
  for (const auto& o : b.obstacles) EXPECT_TRUE(std::isfinite(o.distance_m));
}

TEST_F(BadInput, AllInvalidFramesInASequenceAreDetectedAsNoGround) {
  TempDir dir("bad_invalid");
  const std::string seq = CopySequence(dir);
  for (const std::string& path : DepthFrames(seq)) {
    const cv::Mat png = core::ReadImage(path);
    core::WriteImageAtomic(path, cv::Mat::zeros(png.size(), CV_16UC1));  // 0 = no reading (Kinect 2047)
  }
  const CliResult r = RunWheelsight("detect --sequence " + Q(seq) + " --out " + Q(dir / "det"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const detect::DetectionsReader det(dir / "det");
  ASSERT_EQ(det.size(), 3);
  for (int i = 0; i < det.size(); ++i) ExpectNoGroundNoHazards(det.frame(i), "frame " + std::to_string(i));
  const CliResult e = RunWheelsight("evaluate --sequence " + Q(seq) + " --detections " + Q(dir / "det") + " --out " +
                                    Q(dir / "m.json"));
  EXPECT_EQ(e.exit_code, 0) << e.err;
}

// --- a camera looking at the ceiling ------------------------------------------

TEST(Ceiling, SyntheticCameraLookingUpFindsNoGroundAndNoHazards) {
  detect::testing::SyntheticScene scene;
  scene.pitch_deg = 60.0;
  scene.ceiling_m = 2.5;
  scene.side_wall_m = 1.5;
  scene.wall_ahead_m = 5.0;
  ExpectNoGroundNoHazards(Process(detect::testing::RenderSynthetic(scene).frame), "pitch +60");
}

TEST_F(BadInput, SimulatedCameraLookingAtTheCeilingFindsNoGroundAndNoHazards) {
  TempDir dir("bad_ceiling");
  json trajectory = json::parse(ReadFile(BaseTrajectory()));
  trajectory["mount"]["pitch_deg"] = 70.0;
  trajectory.erase("scene");
  WriteText(dir.path() / "up.json", trajectory.dump());
  const CliResult r = RunWheelsight("run --sensor ideal --frames 3 --no-report --scene " + Q(BaseScene()) +
                                    " --trajectory " + Q(dir / "up.json") + " --out " + Q(dir / "run"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const detect::DetectionsReader det(dir / "run/detections");
  ASSERT_EQ(det.size(), 3);
  for (int i = 0; i < det.size(); ++i) ExpectNoGroundNoHazards(det.frame(i), "frame " + std::to_string(i));
}

// --- absurd image sizes --------------------------------------------------------

std::string PngHeaderClaiming(uint32_t width, uint32_t height) {
  std::string png = "\x89PNG\r\n\x1a\n";
  png += std::string("\0\0\0\x0dIHDR", 8);
  for (uint32_t v : {width, height}) {
    for (int s = 24; s >= 0; s -= 8) png += static_cast<char>((v >> s) & 0xff);
  }
  png += std::string("\x10\0\0\0\0\0\0\0\0", 9);  // 16-bit grey, CRC not checked before the size
  return png;
}

TEST(AbsurdSizes, ImageReadersRefuseBeforeAllocating) {
  TempDir dir("bad_sizes");
  WriteText(dir.path() / "huge.png", PngHeaderClaiming(100000, 100000));
  WriteText(dir.path() / "huge.pgm", "P5 16384 16384 65535\n" + std::string(64, '\0'));
  WriteText(dir.path() / "huge2.pgm", "P5 20000 1 255\n" + std::string(20000, '\0'));
  WriteText(dir.path() / "huge.pfm", "Pf 16384 16384 -1\n" + std::string(64, '\0'));
  WriteText(dir.path() / "neg.ppm", "P6 -4 4 255\n" + std::string(64, '\0'));
  for (const char* name : {"huge.png", "huge.pgm", "huge2.pgm", "huge.pfm", "neg.ppm"}) {
    try {
      core::ReadImage(dir / name);
      ADD_FAILURE() << name << " accepted";
    } catch (const core::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(core::ReadFakenectPgm(dir / "huge.pgm"), core::InputError);
}

TEST_F(BadInput, AbsurdSizesAreRefusedByTheSubcommands) {
  TempDir dir("bad_sizes_cli");
  const std::string seq = CopySequence(dir);
  WriteText(DepthFrames(seq)[0], PngHeaderClaiming(100000, 100000));
  EXPECT_TRUE(Refused(RunWheelsight("detect --sequence " + Q(seq) + " --out " + Q(dir / "det")), "outside 1..16384"));
  EXPECT_TRUE(Refused(RunWheelsight("simulate --sensor ideal --set width=100000 --trajectory " + Q(BaseTrajectory()) +
                                    " --scene " + Q(BaseScene()) + " --out " + Q(dir / "s")),
                      "width"));
  EXPECT_TRUE(Refused(RunWheelsight("simulate --sensor bumblebee2 --set height=1000000 --trajectory " +
                                    Q(BaseTrajectory()) + " --scene " + Q(BaseScene()) + " --out " + Q(dir / "s")),
                      "height"));
  WriteText(dir.path() / "huge.png", PngHeaderClaiming(70000, 3));
  EXPECT_TRUE(Refused(RunWheelsight("stereo-eval --gt " + Q(dir / "huge.png") + " --disparity " + Q(dir / "huge.png")),
                      "huge.png"));
  // A manifest claiming an absurd camera.
  json manifest = json::parse(ReadFile(seq + "/sequence.json"));
  manifest["streams"]["depth"]["width"] = 1000000;
  WriteText(seq + "/sequence.json", manifest.dump());
  EXPECT_TRUE(Refused(RunWheelsight("detect --sequence " + Q(seq) + " --out " + Q(dir / "det")), "sequence.json"));
}

// --- unknown keys in config files -----------------------------------------------

TEST_F(BadInput, UnknownKeysInConfigFilesAreRefusedNamingTheKey) {
  TempDir dir("bad_keys");
  json trajectory = json::parse(ReadFile(BaseTrajectory()));
  trajectory["speeed"] = 1;
  WriteText(dir.path() / "t1.json", trajectory.dump());
  EXPECT_TRUE(Refused(RunWheelsight("simulate --sensor ideal --trajectory " + Q(dir / "t1.json") + " --scene " +
                                    Q(BaseScene()) + " --out " + Q(dir / "s")),
                      "speeed"));
  trajectory.erase("speeed");
  trajectory["mount"]["tilt_deg"] = 1;
  WriteText(dir.path() / "t2.json", trajectory.dump());
  EXPECT_TRUE(Refused(RunWheelsight("simulate --sensor ideal --trajectory " + Q(dir / "t2.json") + " --scene " +
                                    Q(BaseScene()) + " --out " + Q(dir / "s")),
                      "tilt_deg"));
  for (const char* sensor : {"ideal", "kinect_v1", "bumblebee2"}) {
    EXPECT_TRUE(Refused(RunWheelsight(std::string("simulate --sensor ") + sensor + " --set no_such_knob=1 --trajectory " +
                                      Q(BaseTrajectory()) + " --scene " + Q(BaseScene()) + " --out " + Q(dir / "s")),
                        "no_such_knob"))
        << sensor;
  }
  EXPECT_TRUE(Refused(RunWheelsight("scene build --type corridor --param no_such_param=1 --out " + Q(dir / "c.gltf")),
                      "no_such_param"));
  WriteText(dir.path() / "calib.yml",
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\nbaseline_mm: 120\n");
  try {
    live::ReadStereoCalibration(dir / "calib.yml");
    ADD_FAILURE() << "calibration with an unknown key accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("baseline_mm"), std::string::npos) << e.what();
  }
}

// --- every subcommand: a missing input is refused naming it --------------------

TEST_F(BadInput, EverySubcommandRefusesMissingInputsNamingThem) {
  TempDir dir("bad_cli");
  const std::string none = dir / "does_not_exist";
  struct Case {
    std::string args, names;
    int exit_code = 2;
  };
  const std::vector<Case> cases = {
      {"simulate --sensor ideal --trajectory " + Q(none) + " --out " + Q(dir / "o1"), none},
      {"simulate --sensor ideal --trajectory " + Q(BaseTrajectory()) + " --scene " + Q(none) + " --out " + Q(dir / "o2"), none},
      {"simulate --sensor no_such_sensor --trajectory " + Q(BaseTrajectory()) + " --out " + Q(dir / "o3"), "no_such_sensor"},
      {"detect --sequence " + Q(none) + " --out " + Q(dir / "o4"), none},
      {"evaluate --oracle --sequence " + Q(none) + " --out " + Q(dir / "o5.json"), none},
      {"run --sensor ideal --scene " + Q(none) + " --out " + Q(dir / "o6"), none},
      {"suite --scenes " + Q(none) + " --out " + Q(dir / "o7"), none},
      {"study --sweep ambient_ir=0:1:3 --metric drop_off.tp_rate --scenes " + Q(none) + " --out " + Q(dir / "o8"), none},
      {"merge --out " + Q(dir / "o9") + " " + Q(none), none},
      {"scene build --type no_such_type --out " + Q(dir / "o10.gltf"), "no_such_type"},
      {"stereo-eval --gt " + Q(none) + " --disparity " + Q(none), none},
      {"bench render --scene " + Q(none), none},
      {"bench sensor --sensor no_such_sensor", "no_such_sensor"},
      {"bench soak --sequence " + Q(none), none},
      {"bench live --sequence " + Q(none), none},
      {"live --no-window --source sequence:" + Q(none) + " --out " + Q(dir / "o11"), none, 4},  // a source fault
      {"live --no-window --source stereo:" + Q(none) + " --out " + Q(dir / "o12"), none},
  };
  for (const Case& c : cases) {
    EXPECT_TRUE(Refused(RunWheelsight(c.args), c.names, c.exit_code)) << c.args;
  }
  for (const char* out : {"o1", "o2", "o3", "o4", "o6", "o7", "o8", "o9", "o11", "o12"}) {
    EXPECT_FALSE(fs::exists(dir.path() / out / "sequence.json")) << out;
    EXPECT_FALSE(fs::exists(dir.path() / out / "detections.json")) << out;
  }
}

// --- raw bytes in an input reach the terminal escaped --------------------------

// stderr is exactly one line "error: ..." of valid UTF-8 without control bytes
// (each raw byte of the input shown as \xNN) that contains `names`.
::testing::AssertionResult RefusedOnOneSafeLine(const CliResult& r, const std::string& names, int exit_code) {
  if (r.exit_code != exit_code) return ::testing::AssertionFailure() << "exit " << r.exit_code << ", stderr: " << r.err;
  if (r.err.rfind("error: ", 0) != 0 || r.err.empty() || r.err.back() != '\n') {
    return ::testing::AssertionFailure() << "stderr is not 'error: ...\\n': " << r.err;
  }
  const std::string line = r.err.substr(0, r.err.size() - 1);
  const ::testing::AssertionResult safe = testing::IsOneSafeLine(line);
  if (!safe) return ::testing::AssertionFailure() << safe.message() << ": " << r.err;
  if (line.find(names) == std::string::npos) return ::testing::AssertionFailure() << "does not name '" << names << "': " << line;
  return ::testing::AssertionSuccess();
}

TEST_F(BadInput, RawBytesInAnInputAreEscapedOnTheTerminal) {
  TempDir dir("bad_bytes");
  // A glTF whose key and value hold broken UTF-8 and an ANSI colour, in a file whose name holds one too.
  const std::string bytes = "\xc3\x28\xff\x1b[31m";
  const std::string scene = dir / "scene\x1b[31m.gltf";
  WriteText(scene, "{\"asset\": {\"version\": \"2.0\"}, \"extras\": {\"" + bytes + "\": \"" + bytes + "\"}}");
  const std::string shown = dir / "scene\\x1b[31m.gltf: JSON: at byte 44: ";
  const std::string read = "last read: '\"\\xc3('";
  const CliResult simulate = RunWheelsight("simulate --sensor ideal --trajectory " + Q(BaseTrajectory()) + " --scene " +
                                           Q(scene) + " --out " + Q(dir / "sim"));
  EXPECT_TRUE(RefusedOnOneSafeLine(simulate, shown, 2));
  EXPECT_TRUE(RefusedOnOneSafeLine(simulate, read, 2));
  const CliResult run = RunWheelsight("run --sensor ideal --scene " + Q(scene) + " --trajectory " + Q(BaseTrajectory()) +
                                      " --no-report --out " + Q(dir / "run"));
  EXPECT_TRUE(RefusedOnOneSafeLine(run, shown, 2));
  EXPECT_TRUE(RefusedOnOneSafeLine(run, read, 2));
  // A flag value (InputError), a live source (LiveFault, exit 4).
  EXPECT_TRUE(RefusedOnOneSafeLine(RunWheelsight("simulate --sensor '" + bytes + "' --trajectory " + Q(BaseTrajectory()) +
                                                 " --out " + Q(dir / "sim")),
                                   "\\xc3(\\xff\\x1b[31m", 2));
  EXPECT_TRUE(RefusedOnOneSafeLine(RunWheelsight("live --no-window --source " + Q("sequence:" + (dir / bytes)) + " --out " +
                                                 Q(dir / "live")),
                                   dir / "\\xc3(\\xff\\x1b[31m", 4));
  // A usage error (CLI11, exit 1): the argument is quoted escaped, the --help hint follows on its own line.
  const CliResult usage = RunWheelsight("simulate --trajectory " + Q(BaseTrajectory()) + " --out " + Q(dir / "sim") +
                                        " 'extra" + bytes + "'");
  EXPECT_EQ(usage.exit_code, 1) << usage.err;
  EXPECT_EQ(usage.err.substr(0, usage.err.find('\n')),
            "The following argument was not expected: extra\\xc3(\\xff\\x1b[31m");
}

}  // namespace
}  // namespace wheelsight
