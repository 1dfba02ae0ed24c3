// frames.jsonl schema round trips, strict reading, and the detections folder.
#include "detect/detections.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <functional>
#include <fstream>

#include "core/check.h"
#include "core/sequence.h"
#include "detect/detections_io.h"

namespace wheelsight::detect {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

Detections Full() {
  Detections d;
  d.timestamp_s = 1.0 / 3.0;
  GroundPlane g;
  g.normal_in_cam = Eigen::Vector3d(0, -0.94, -0.342).normalized();
  g.offset_m = 0.9;
  g.camera_height_m = 0.9;
  g.pitch_deg = -20.0;
  g.roll_deg = 0.5;
  g.inliers = 1234;
  d.ground_plane = g;
  Obstacle o;
  o.min_in_floor = Eigen::Vector3d(-0.2, 0.0, 1.5);
  o.max_in_floor = Eigen::Vector3d(0.3, 0.8, 1.9);
  o.nearest_in_floor = Eigen::Vector3d(0.0, 0.1, 1.5);
  o.distance_m = 1.5;
  o.in_corridor = true;
  o.pixels = 321;
  d.obstacles = {o};
  d.nearest_obstacle_m = d.nearest_obstacle_in_view_m = 1.5;
  DropOff drop;
  drop.segment.a_in_floor = Eigen::Vector3d(-1, 0, 2);
  drop.segment.b_in_floor = Eigen::Vector3d(1, 0, 2.1);
  drop.distance_m = 2.0;
  drop.drop_height_m = 0.3;
  drop.score = 0.75;
  drop.source = "fused";
  d.drop_offs = {drop};
  StairsUp stairs;
  stairs.segment = drop.segment;
  stairs.distance_m = 2.5;
  stairs.steps = 3;
  stairs.rise_m = 0.17;
  d.stairs_up = {stairs};
  Door door;
  door.segment.a_in_floor = Eigen::Vector3d(-0.45, 0, 3);
  door.segment.b_in_floor = Eigen::Vector3d(0.45, 0, 3);
  door.distance_m = 3.0;
  door.width_m = 0.9;
  door.passable = true;
  Door partial = door;
  partial.segment.b_in_floor = Eigen::Vector3d(0.0, 0, 3);
  partial.width_m = 0.45;
  partial.passable = false;
  partial.partial = true;
  d.doors = {door, partial};
  EgoMotion e;
  e.translation_m = Eigen::Vector3d(0.01, 0, 0.05);
  e.rotation_xyzw = Eigen::Vector4d(0, 0.0087265, 0, 0.9999619).normalized();
  e.dt_s = 1.0 / 30;
  e.method = "rigid";
  e.time_to_contact_s = 4.2;
  d.ego_motion = e;
  d.timing_ms = {{"ground_plane", 2.5}, {"doors", 1.25}};
  return d;
}

TEST(DetectionsJson, RoundTripIsExact) {
  const Detections d = Full();
  const json j = DetectionsToJson(d);
  // The contract's fields, by name.
  for (const char* key : {"timestamp", "ground_plane", "obstacles", "drop_offs", "stairs_up", "doors", "ego_motion",
                          "timing_ms"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["drop_offs"][0]["segment"].dump(), "[[-1.0,0.0,2.0],[1.0,0.0,2.1]]");
  for (const char* key : {"normal_in_cam", "offset_m", "camera_height_m", "pitch_deg", "roll_deg"}) {
    EXPECT_TRUE(j["ground_plane"].contains(key)) << key;
  }
  const Detections r = DetectionsFromJson(json::parse(j.dump()), "test");
  EXPECT_EQ(r.timestamp_s, d.timestamp_s);
  EXPECT_EQ(r.ground_plane->normal_in_cam, d.ground_plane->normal_in_cam);
  EXPECT_EQ(r.ground_plane->pitch_deg, -20.0);
  EXPECT_EQ(r.ground_plane->inliers, 1234);
  EXPECT_EQ(r.obstacles[0].max_in_floor, d.obstacles[0].max_in_floor);
  EXPECT_TRUE(r.obstacles[0].in_corridor);
  EXPECT_EQ(*r.nearest_obstacle_m, 1.5);
  EXPECT_EQ(r.drop_offs[0].segment.b_in_floor, d.drop_offs[0].segment.b_in_floor);
  EXPECT_EQ(*r.drop_offs[0].drop_height_m, 0.3);
  EXPECT_EQ(r.drop_offs[0].source, "fused");
  EXPECT_EQ(r.stairs_up[0].steps, 3);
  EXPECT_FALSE(r.stairs_up[0].run_m);
  EXPECT_EQ(r.doors[0].width_m, 0.9);
  EXPECT_TRUE(r.doors[0].passable);
  EXPECT_FALSE(r.doors[0].partial);
  ASSERT_EQ(r.doors.size(), 2u);
  EXPECT_TRUE(r.doors[1].partial);
  EXPECT_EQ(r.doors[1].width_m, 0.45);
  EXPECT_EQ(r.ego_motion->translation_m, d.ego_motion->translation_m);
  EXPECT_NEAR((r.ego_motion->rotation_xyzw - d.ego_motion->rotation_xyzw).norm(), 0.0, 1e-15);
  EXPECT_EQ(*r.ego_motion->time_to_contact_s, 4.2);
  EXPECT_EQ(r.timing_ms, d.timing_ms);

  // Nothing detected: nulls and empty lists.
  Detections empty;
  empty.timestamp_s = 2.0;
  const json e = DetectionsToJson(empty);
  EXPECT_TRUE(e["ground_plane"].is_null());
  EXPECT_TRUE(e["ego_motion"].is_null());
  EXPECT_TRUE(e["drop_offs"].is_array() && e["drop_offs"].empty());
  const Detections re = DetectionsFromJson(e, "test");
  EXPECT_FALSE(re.ground_plane);
  EXPECT_FALSE(re.nearest_obstacle_m);
}

// The obstacle memory's keys: added to each line, absent from older files.
TEST(DetectionsJson, RememberedObstacleKeysRoundTripAndOldLinesStillParse) {
  Detections d = Full();
  Obstacle below = d.obstacles[0];
  below.min_in_floor = Eigen::Vector3d(-0.2, 0.0, 0.66);
  below.max_in_floor = Eigen::Vector3d(0.2, 0.22, 0.74);
  below.nearest_in_floor = Eigen::Vector3d(0.0, 0.1, 0.66);
  below.distance_m = 0.66;
  below.remembered = true;
  below.in_view = false;
  d.obstacles.push_back(below);
  d.nearest_obstacle_m = 0.66;
  d.nearest_obstacle_remembered = true;
  d.nearest_obstacle_in_view_m = 1.5;
  d.nearest_obstacle_behind_m = 0.8;
  const json j = DetectionsToJson(d);
  EXPECT_EQ(j["obstacles"][1]["remembered"], true);
  EXPECT_EQ(j["obstacles"][1]["in_view"], false);
  EXPECT_EQ(j["obstacles"][0]["remembered"], false);
  EXPECT_EQ(j["nearest_obstacle_remembered"], true);
  const Detections r = DetectionsFromJson(json::parse(j.dump()), "test");
  ASSERT_EQ(r.obstacles.size(), 2u);
  EXPECT_FALSE(r.obstacles[0].remembered);
  EXPECT_TRUE(r.obstacles[0].in_view);
  EXPECT_TRUE(r.obstacles[1].remembered);
  EXPECT_FALSE(r.obstacles[1].in_view);
  EXPECT_EQ(*r.nearest_obstacle_m, 0.66);
  EXPECT_TRUE(r.nearest_obstacle_remembered);
  EXPECT_EQ(*r.nearest_obstacle_in_view_m, 1.5);
  EXPECT_EQ(*r.nearest_obstacle_behind_m, 0.8);
  // A line of an older producer: no such keys. Nothing remembered, everything in view.
  json old = DetectionsToJson(Full());
  for (const char* key : {"nearest_obstacle_remembered", "nearest_obstacle_in_view_m", "nearest_obstacle_behind_m"}) {
    old.erase(key);
  }
  old["obstacles"][0].erase("remembered");
  old["obstacles"][0].erase("in_view");
  const Detections o = DetectionsFromJson(old, "old");
  EXPECT_FALSE(o.obstacles[0].remembered);
  EXPECT_TRUE(o.obstacles[0].in_view);
  EXPECT_FALSE(o.nearest_obstacle_remembered);
  ASSERT_TRUE(o.nearest_obstacle_in_view_m);
  EXPECT_EQ(*o.nearest_obstacle_in_view_m, 1.5);
  EXPECT_FALSE(o.nearest_obstacle_behind_m);
  // Bad values are refused naming the field.
  json bad = j;
  bad["obstacles"][1]["in_view"] = "no";
  EXPECT_THROW(DetectionsFromJson(bad, "x"), core::InputError);
  bad = j;
  bad["nearest_obstacle_in_view_m"] = -1;
  try {
    DetectionsFromJson(bad, "DET/frames.jsonl:3");
    ADD_FAILURE() << "a negative distance was accepted";
  } catch (const core::InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("DET/frames.jsonl:3: nearest_obstacle_in_view_m: must be >= 0", 0), 0u)
        << e.what();
  }
}

std::string ErrorOf(const json& j) {
  try {
    DetectionsFromJson(j, "DET/frames.jsonl:7");
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(DetectionsJson, StrictReadingNamesLineAndField) {
  const json good = DetectionsToJson(Full());
  struct Case {
    std::function<void(json&)> edit;
    std::string message;
  };
  const std::vector<Case> cases = {
      {[](json& j) { j.erase("timestamp"); }, "DET/frames.jsonl:7: timestamp: missing"},
      {[](json& j) { j.erase("ego_motion"); }, "DET/frames.jsonl:7: ego_motion: missing"},
      {[](json& j) { j["drop_offs"][0]["segment"] = json::array({1, 2, 3}); },
       "DET/frames.jsonl:7: drop_offs[0].segment: expected [[x, y, z], [x, y, z]]"},
      {[](json& j) { j["drop_offs"][0]["segment"] = json::array({1, 2}); },
       "DET/frames.jsonl:7: drop_offs[0].segment[0]: expected [x, y, z]"},
      {[](json& j) { j["drop_offs"][0]["segment"][1][2] = "far"; },
       "DET/frames.jsonl:7: drop_offs[0].segment[1][2]: expected a finite number"},
      {[](json& j) { j["doors"][0].erase("distance_m"); }, "DET/frames.jsonl:7: doors[0].distance_m: missing"},
      {[](json& j) { j["stairs_up"] = 3; }, "DET/frames.jsonl:7: stairs_up: expected a list"},
      {[](json& j) { j["ground_plane"]["normal_in_cam"] = {0, -2, 0}; },
       "DET/frames.jsonl:7: ground_plane.normal_in_cam: must be a unit vector"},
      {[](json& j) { j["ego_motion"]["rotation_xyzw"] = {0, 0, 0, 0}; },
       "DET/frames.jsonl:7: ego_motion.rotation_xyzw: must be a unit quaternion"},
      {[](json& j) { j["timing_ms"]["ground_plane"] = -1; }, "DET/frames.jsonl:7: timing_ms.ground_plane: must be >= 0"},
      {[](json& j) { j["obstacles"][0].erase("box"); }, "DET/frames.jsonl:7: obstacles[0]: missing: needs a box"},
      {[](json& j) { j["drop_offs"][0]["distance_m"] = -0.5; }, "DET/frames.jsonl:7: drop_offs[0].distance_m: must be >= 0"},
      {[](json& j) { j = json::array(); }, "DET/frames.jsonl:7: expected one JSON object per line"},
  };
  for (const Case& c : cases) {
    json j = good;
    c.edit(j);
    const std::string message = ErrorOf(j);
    EXPECT_EQ(message.rfind(c.message, 0), 0u) << "got: " << message << "\nwanted: " << c.message;
  }
  // Additions by other producers are allowed; a door without width takes the post distance.
  json extra = good;
  extra["my_field"] = 1;
  extra["doors"][0].erase("width_m");
  extra.erase("nearest_obstacle_m");
  const Detections d = DetectionsFromJson(extra, "x");
  EXPECT_DOUBLE_EQ(d.doors[0].width_m, 0.9);
  EXPECT_EQ(*d.nearest_obstacle_m, 1.5);  // derived from the corridor obstacle
}

std::string FreshDir(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / ("ws_det_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir.string();
}

TEST(DetectionsFolder, WriteReadWithMasksAndFinalMarker) {
  const std::string dir = FreshDir("folder");
  {
    DetectionsWriter writer(dir);
    for (int i = 0; i < 3; ++i) {
      Detections d = Full();
      d.timestamp_s = 0.1 * i;
      if (i != 1) {
        d.ground_mask = cv::Mat::zeros(4, 6, CV_8U);
        d.ground_mask.row(3).setTo(255);
      }
      writer.Write(d);
    }
    EXPECT_FALSE(fs::exists(fs::path(dir) / "detections.json"));  // not complete before Finish
    EXPECT_THROW(DetectionsReader{dir}, core::InputError);
    writer.Finish({{"sequence", "SEQ"}});
  }
  const DetectionsReader reader(dir);
  ASSERT_EQ(reader.size(), 3);
  EXPECT_EQ(reader.summary()["format"], kDetectionsFormat);
  EXPECT_EQ(reader.summary()["sequence"], "SEQ");
  EXPECT_EQ(reader.summary()["stages"], json::array({"doors", "ground_plane"}));
  EXPECT_DOUBLE_EQ(reader.frame(2).timestamp_s, 0.2);
  const cv::Mat mask = reader.LoadGroundMask(0);
  ASSERT_EQ(mask.size(), cv::Size(6, 4));
  EXPECT_EQ(cv::countNonZero(mask), 6);
  EXPECT_TRUE(reader.LoadGroundMask(1).empty());
  EXPECT_TRUE(fs::exists(fs::path(dir) / "ground" / (core::FormatTimestamp(0.2) + ".png")));

  // A listed mask that vanished, and a line count that disagrees with the summary.
  fs::remove(fs::path(dir) / "ground" / (core::FormatTimestamp(0.2) + ".png"));
  try {
    DetectionsReader{dir};
    ADD_FAILURE() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frames.jsonl:3: ground_mask: file 'ground/0.200000.png' is missing"),
              std::string::npos)
        << e.what();
  }
  std::ofstream(fs::path(dir) / "frames.jsonl", std::ios::trunc) << DetectionsToJson(Full()).dump() << "\n";
  try {
    DetectionsReader{dir};
    ADD_FAILURE() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("holds 1 frames but"), std::string::npos) << e.what();
  }
}

TEST(DetectionsFolder, RefusesFramesOutOfOrderAndBadLines) {
  const std::string dir = FreshDir("order");
  DetectionsWriter writer(dir);
  Detections d;
  d.timestamp_s = 1.0;
  writer.Write(d);
  EXPECT_THROW(writer.Write(d), core::InputError);
  writer.Finish();
  std::ofstream(fs::path(dir) / "frames.jsonl", std::ios::app) << "{not json\n";
  try {
    DetectionsReader{dir};
    ADD_FAILURE() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frames.jsonl:2: invalid JSON"), std::string::npos) << e.what();
  }
  EXPECT_THROW(DetectionsReader{FreshDir("absent")}, core::InputError);
}

}  // namespace
}  // namespace wheelsight::detect
