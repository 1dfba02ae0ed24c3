#include "jobs/suite.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <map>
#include <set>

#include "core/check.h"
#include "jobs/merge.h"
#include "jobs/study.h"
#include "scenes/scene_builder.h"
#include "tests/eval/run_test_util.h"

namespace wheelsight::jobs {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using eval::testing_util::FreshDir;
using eval::testing_util::ReadFile;
using eval::testing_util::WriteSmallScene;

std::vector<std::string> RelativeFiles(const std::string& root) {
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), root).string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Timing is the one thing that differs between two runs of the same inputs:
// it lives in frames.jsonl lines, metrics.json and the report's timing table.
std::string WithoutTiming(const std::string& relative, const std::string& text) {
  if (relative.size() >= 12 && relative.compare(relative.size() - 12, 12, "frames.jsonl") == 0) {
    std::string out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
      json j = json::parse(line);
      j.erase("timing_ms");
      out += j.dump() + "\n";
    }
    return out;
  }
  if (relative.size() >= 12 && relative.compare(relative.size() - 12, 12, "metrics.json") == 0) {
    json j = json::parse(text);
    j.erase("timing_ms");
    return j.dump();
  }
  if (relative.size() >= 11 && relative.compare(relative.size() - 11, 11, "report.html") == 0) {
    const size_t a = text.find(kReportTimingBegin), b = text.find(kReportTimingEnd);
    if (a == std::string::npos || b == std::string::npos) return "<no timing markers>";
    return text.substr(0, a) + text.substr(b);
  }
  return text;
}

// Folders a and b hold the same files with the same bytes (timing aside, see above).
void ExpectSameTree(const std::string& a, const std::string& b) {
  const std::vector<std::string> fa = RelativeFiles(a), fb = RelativeFiles(b);
  ASSERT_EQ(fa, fb);
  for (const std::string& f : fa) {
    const std::string ta = ReadFile(a + "/" + f), tb = ReadFile(b + "/" + f);
    EXPECT_EQ(WithoutTiming(f, ta), WithoutTiming(f, tb)) << f;
  }
}

// --shard auto: the index and count of a Slurm job array or a Kubernetes
// Indexed Job, from a given environment.
TEST(Shard, AutoTakesSlurmArraysAndKubernetesIndexedJobs) {
  auto env = [](std::map<std::string, std::string> vars) {
    return [vars](const char* name) -> const char* {
      const auto it = vars.find(name);
      return it == vars.end() ? nullptr : it->second.c_str();
    };
  };
  auto is = [](const Shard& s, int index, int count) { return s.index == index && s.count == count; };
  // sbatch --array=0-3: ids 0..3.
  EXPECT_TRUE(is(ShardFromEnvironment(0, env({{"SLURM_ARRAY_TASK_ID", "0"}, {"SLURM_ARRAY_TASK_COUNT", "4"},
                                              {"SLURM_ARRAY_TASK_MIN", "0"}})), 1, 4));
  EXPECT_TRUE(is(ShardFromEnvironment(0, env({{"SLURM_ARRAY_TASK_ID", "3"}, {"SLURM_ARRAY_TASK_COUNT", "4"}})), 4, 4));
  // sbatch --array=1-4: ids 1..4 with SLURM_ARRAY_TASK_MIN = 1.
  EXPECT_TRUE(is(ShardFromEnvironment(0, env({{"SLURM_ARRAY_TASK_ID", "1"}, {"SLURM_ARRAY_TASK_COUNT", "4"},
                                              {"SLURM_ARRAY_TASK_MIN", "1"}})), 1, 4));
  // An Indexed Job with completions = 8: JOB_COMPLETION_INDEX 0..7.
  EXPECT_TRUE(is(ShardFromEnvironment(8, env({{"JOB_COMPLETION_INDEX", "7"}})), 8, 8));
  EXPECT_TRUE(is(ShardFromEnvironment(8, env({{"JOB_COMPLETION_INDEX", "0"}})), 1, 8));
  // Refused, naming what is wrong.
  auto refused = [](const std::function<Shard()>& f, const std::string& names) {
    try {
      f();
    } catch (const core::InputError& e) {
      return std::string(e.what()).find(names) != std::string::npos;
    }
    return false;
  };
  EXPECT_TRUE(refused([&] { return ShardFromEnvironment(0, env({})); }, "JOB_COMPLETION_INDEX with --shard-count"));
  EXPECT_TRUE(refused([&] { return ShardFromEnvironment(0, env({{"JOB_COMPLETION_INDEX", "2"}})); }, "--shard-count"));
  EXPECT_TRUE(refused([&] { return ShardFromEnvironment(4, env({{"JOB_COMPLETION_INDEX", "4"}})); }, "5 of 4"));
  EXPECT_TRUE(refused([&] { return ShardFromEnvironment(0, env({{"SLURM_ARRAY_TASK_ID", "2"}})); },
                      "SLURM_ARRAY_TASK_COUNT is not"));
  EXPECT_TRUE(refused([&] { return ShardFromEnvironment(0, env({{"SLURM_ARRAY_TASK_ID", "x"},
                                                                {"SLURM_ARRAY_TASK_COUNT", "4"}})); },
                      "SLURM_ARRAY_TASK_ID is not a whole number"));
  EXPECT_TRUE(refused([&] { return ShardFromEnvironment(3, env({{"SLURM_ARRAY_TASK_ID", "0"},
                                                                {"SLURM_ARRAY_TASK_COUNT", "4"}})); },
                      "SLURM_ARRAY_TASK_COUNT is 4"));
  EXPECT_TRUE(refused([&] { return ParseShardFlags("2/4", 4); }, "only for --shard auto"));
  EXPECT_TRUE(is(ParseShardFlags("", 0), 1, 1));
  EXPECT_TRUE(is(ParseShardFlags("2/4", 0), 2, 4));
}

TEST(Shard, ParsesAndPartitionsTheJobs) {
  const Shard s = ParseShard("2/3");
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 3);
  for (const char* bad : {"0/3", "4/3", "3", "a/b", "1/0", "-1/2", "1/2/3", ""}) {
    EXPECT_THROW(ParseShard(bad), core::InputError) << bad;
  }
  // Every job in exactly one shard, for several N.
  for (int n = 1; n <= 5; ++n) {
    for (int job = 0; job < 17; ++job) {
      int owners = 0;
      for (int i = 1; i <= n; ++i) owners += Shard{i, n}.Takes(job);
      EXPECT_EQ(owners, 1);
    }
  }
}

TEST(Suite, JobsAreSortedAndScenesNeedTrajectories) {
  const std::string dir = FreshDir("suite_list");
  WriteSmallScene(dir, "b_corridor", scenes::SceneType::kCorridor, {{"length_m", 6}, {"travel_m", 2}, {"side_opening_m", 0}});
  WriteSmallScene(dir, "a_drop", scenes::SceneType::kDropOff);
  SuiteOptions options;
  options.scenes_dir = dir;
  options.sensors = {"kinect_v1", "ideal"};
  const std::vector<SuiteJob> jobs = ListSuiteJobs(options);
  ASSERT_EQ(jobs.size(), 4u);
  EXPECT_EQ(jobs[0].id, "a_drop__ideal");
  EXPECT_EQ(jobs[1].id, "a_drop__kinect_v1");
  EXPECT_EQ(jobs[2].id, "b_corridor__ideal");
  EXPECT_EQ(jobs[3].id, "b_corridor__kinect_v1");
  options.sensors = {"ideal", "ideal"};
  EXPECT_THROW(ListSuiteJobs(options), core::InputError);
  options.sensors = {"ideal"};
  options.scene_names = {"nope"};
  EXPECT_THROW(ListSuiteJobs(options), core::InputError);
  fs::remove(dir + "/a_drop.traj.json");
  options.scene_names.clear();
  EXPECT_THROW(ListSuiteJobs(options), core::InputError);
  EXPECT_THROW(ListSuiteScenes(dir + "/missing"), core::InputError);
}

TEST(Suite, MetricPaths) {
  EXPECT_TRUE(ValidMetricPath("drop_off.tp_rate"));
  EXPECT_TRUE(ValidMetricPath("ground.fp"));
  EXPECT_TRUE(ValidMetricPath("drop_off.distance_abs_error_m.0-1"));
  EXPECT_TRUE(ValidMetricPath("timing_ms.ground_plane.median"));
  EXPECT_FALSE(ValidMetricPath("drop_off"));          // an object, not a figure
  EXPECT_FALSE(ValidMetricPath("drop_off.tp_rat"));
  EXPECT_FALSE(ValidMetricPath("sensor"));            // a string
  EXPECT_FALSE(ValidMetricPath(""));
  const json m = {{"a", {{"b", 0.5}, {"c", nullptr}}}};
  EXPECT_EQ(MetricAt(m, "a.b"), 0.5);
  EXPECT_TRUE(MetricAt(m, "a.c").is_null());
  EXPECT_TRUE(MetricAt(m, "a.x").is_null());
}

// Unsharded vs 2 shards + merge on a 3-job suite (ideal sensor, 3 frames):
// byte-identical summary files, job folders identical up to their timing figures.
TEST(Merge, TwoShardsMergeIntoExactlyTheUnshardedSuite) {
  const std::string dir = FreshDir("merge");
  const std::string scenes = dir + "/scenes";
  fs::create_directories(scenes);
  WriteSmallScene(scenes, "corridor", scenes::SceneType::kCorridor, {{"length_m", 6}, {"travel_m", 2}, {"side_opening_m", 0}});
  WriteSmallScene(scenes, "door", scenes::SceneType::kDoor);
  WriteSmallScene(scenes, "drop", scenes::SceneType::kDropOff);
  SuiteOptions options;
  options.scenes_dir = scenes;
  options.sensors = {"ideal"};
  options.max_frames = 3;
  options.report.strip_frames = 2;
  const SuiteResult whole = RunSuite(options, dir + "/whole");
  EXPECT_EQ(whole.jobs_total, 3);
  options.shard = {1, 2};
  const SuiteResult s1 = RunSuite(options, dir + "/s1");
  options.shard = {2, 2};
  const SuiteResult s2 = RunSuite(options, dir + "/s2");
  EXPECT_EQ(s1.job_ids, (std::vector<std::string>{"corridor__ideal", "drop__ideal"}));
  EXPECT_EQ(s2.job_ids, (std::vector<std::string>{"door__ideal"}));
  EXPECT_NE(ReadFile(dir + "/s1/summary.json"), ReadFile(dir + "/whole/summary.json"));

  const MergeResult merged = MergeShards({dir + "/s2", dir + "/s1"}, dir + "/merged");  // any order
  EXPECT_EQ(merged.kind, "suite");
  EXPECT_EQ(merged.jobs, 3);
  EXPECT_EQ(ReadFile(dir + "/merged/summary.json"), ReadFile(dir + "/whole/summary.json"));
  EXPECT_EQ(ReadFile(dir + "/merged/summary.md"), ReadFile(dir + "/whole/summary.md"));
  ExpectSameTree(dir + "/whole", dir + "/merged");

  // The summary: one row per job with the key metrics, no timing, no absolute path.
  const json summary = json::parse(ReadFile(dir + "/whole/summary.json"));
  ASSERT_EQ(summary["rows"].size(), 3u);
  EXPECT_EQ(summary["rows"][2]["id"], "drop__ideal");
  EXPECT_EQ(summary["rows"][2]["metrics"]["frames"], 3);
  EXPECT_EQ(summary["rows"][2]["metrics"]["drop_off.frames_with_gt"], 3);
  EXPECT_TRUE(summary["rows"][0]["metrics"]["drop_off.tp_rate"].is_null());  // no drop-off in the corridor
  const std::string text = ReadFile(dir + "/whole/summary.json") + ReadFile(dir + "/whole/summary.md");
  EXPECT_EQ(text.find("timing"), std::string::npos);
  EXPECT_EQ(text.find(dir), std::string::npos);
  EXPECT_NE(ReadFile(dir + "/whole/summary.md").find("| drop__ideal | 3 |"), std::string::npos);

  // Refusals, with nothing written.
  EXPECT_THROW(MergeShards({dir + "/s1"}, dir + "/bad1"), core::InputError);                 // shard 2 missing
  EXPECT_THROW(MergeShards({dir + "/s1", dir + "/s1", dir + "/s2"}, dir + "/bad2"), core::InputError);  // twice
  EXPECT_THROW(MergeShards({dir + "/s1", dir + "/nothing"}, dir + "/bad3"), core::InputError);
  options.shard = {2, 2};
  options.max_frames = 2;  // another configuration
  RunSuite(options, dir + "/other");
  EXPECT_THROW(MergeShards({dir + "/s1", dir + "/other"}, dir + "/bad4"), core::InputError);
  for (const char* bad : {"/bad1", "/bad2", "/bad3", "/bad4"}) EXPECT_FALSE(fs::exists(dir + bad)) << bad;
}

// The random suite: worlds generated into DIR/scenes/, rows that carry what
// pooling needs, and shards that merge into the unsharded bytes, the
// "random" block and summary.html included.
TEST(RandomSuite, ShardsMergeIntoTheUnshardedRunWithItsPooledBlock) {
  const std::string dir = FreshDir("random_suite");
  SuiteOptions options;
  options.sensors = {"ideal"};
  options.max_frames = 4;
  options.write_reports = false;
  options.keep_sequences = false;
  options.random = RandomSuite{41, 3, 10.0};
  const SuiteResult whole = RunSuite(options, dir + "/whole");
  EXPECT_EQ(whole.job_ids, (std::vector<std::string>{"random_00000041__ideal", "random_00000042__ideal",
                                                     "random_00000043__ideal"}));
  for (const char* f : {"random_00000041.gltf", "random_00000042.traj.json", "random_00000043.describe.json"}) {
    EXPECT_TRUE(fs::exists(dir + "/whole/scenes/" + f)) << f;
  }
  options.shard = {1, 2};
  RunSuite(options, dir + "/s1");
  options.shard = {2, 2};
  RunSuite(options, dir + "/s2");
  MergeShards({dir + "/s1", dir + "/s2"}, dir + "/merged");
  for (const char* f : {"summary.json", "summary.md", "summary.html"}) {
    EXPECT_EQ(ReadFile(dir + "/merged/" + f), ReadFile(dir + "/whole/" + f)) << f;
  }
  for (const char* f : {"random_00000041.gltf", "random_00000042.gltf", "random_00000043.gltf"}) {
    EXPECT_EQ(ReadFile(dir + "/merged/scenes/" + f), ReadFile(dir + "/whole/scenes/" + f)) << f;
  }
  const json summary = json::parse(ReadFile(dir + "/whole/summary.json"));
  const json& random = summary.at("random");
  EXPECT_EQ(random.at("seed_first"), 41);
  EXPECT_EQ(random.at("count"), 3);
  const json& all = random.at("sensors").at("ideal").at("all");
  EXPECT_EQ(all.at("scenes"), 3);
  // Pooled as metrics.json pools frames: the sums of the rows' counts.
  int64_t frames = 0, true_ground = 0;
  for (const json& row : summary.at("rows")) {
    frames += row.at("pool").at("obstacle").at("frames").get<int64_t>();
    true_ground += row.at("pool").at("ground").at("true_ground_px").get<int64_t>();
    EXPECT_TRUE(row.at("random").at("params").contains("floor_family"));
  }
  EXPECT_EQ(frames, 12);
  EXPECT_EQ(all.at("obstacle").at("frames"), 12);
  EXPECT_EQ(all.at("ground").at("true_ground_px"), true_ground);
  for (const char* block : {"ground", "camera", "drop_off", "stairs_up", "door_open", "obstacle"}) {
    EXPECT_TRUE(all.contains(block)) << block;
  }
  EXPECT_TRUE(all.at("camera").contains("height_abs_error_m_p95"));
  EXPECT_TRUE(all.at("door_open").contains("width_abs_error_m_p95"));
  ASSERT_FALSE(random.at("failures").empty());
  EXPECT_EQ(random.at("failures")[0].at("metric"), "ground.tp");
  EXPECT_LE(random.at("failures")[0].at("worst").size(), 20u);
  EXPECT_NE(ReadFile(dir + "/whole/summary.html").find("<svg"), std::string::npos);
  // Resuming a finished run reruns nothing and writes the same summary.
  options.shard = {};
  options.resume = true;
  const std::string before = ReadFile(dir + "/whole/summary.json");
  RunSuite(options, dir + "/whole");
  EXPECT_EQ(ReadFile(dir + "/whole/summary.json"), before);
  // Bad ranges are refused before anything runs.
  options.random = RandomSuite{0, 0, 10.0};
  EXPECT_THROW(RunSuite(options, dir + "/bad"), core::InputError);
  options.random = RandomSuite{UINT64_MAX, 2, 10.0};
  EXPECT_THROW(RunSuite(options, dir + "/bad"), core::InputError);
}

TEST(RandomSuite, PoolingSumsCountsAndTakesTheP95OfAllSamples) {
  const json a = {{"ground", {{"true_ground_px", 100}, {"true_non_ground_px", 50}, {"tp_px", 90}, {"fp_px", 5}}},
                  {"camera", {{"frames_with_gt", 2}, {"frames_with_plane", 2}, {"roll_abs_error_deg", 0.5}}},
                  {"drop_off", {{"frames", 10}, {"frames_with_gt", 4}, {"tp_frames", 3}, {"fp_frames", 1},
                                {"distance_abs_error_m", {{"0-1", 0.05}, {"1-2", nullptr}}}}},
                  {"error_samples", {{"camera.height_abs_error_m", {0.01, 0.03}},
                                     {"drop_off.distance_abs_error_m", {0.0, 0.1}}}}};
  const json b = {{"ground", {{"true_ground_px", 300}, {"true_non_ground_px", 150}, {"tp_px", 300}, {"fp_px", 0}}},
                  {"camera", {{"frames_with_gt", 2}, {"frames_with_plane", 2}, {"roll_abs_error_deg", 1.5}}},
                  {"drop_off", {{"frames", 10}, {"frames_with_gt", 6}, {"tp_frames", 6}, {"fp_frames", 0},
                                {"distance_abs_error_m", {{"0-1", 0.02}, {"1-2", 0.2}}}}},
                  {"error_samples", {{"camera.height_abs_error_m", {0.02, 0.04}},
                                     {"drop_off.distance_abs_error_m", {0.2, 0.3, 0.4}}}}};
  const json pooled = PoolMetricBlocks({&a, &b});
  EXPECT_EQ(pooled.at("scenes"), 2);
  EXPECT_DOUBLE_EQ(pooled.at("ground").at("tp").get<double>(), 390.0 / 400.0);
  EXPECT_DOUBLE_EQ(pooled.at("ground").at("fp").get<double>(), 5.0 / 200.0);
  EXPECT_DOUBLE_EQ(pooled.at("camera").at("height_abs_error_m").get<double>(), 0.025);
  EXPECT_DOUBLE_EQ(pooled.at("camera").at("roll_abs_error_deg").get<double>(), 1.0);
  EXPECT_NEAR(pooled.at("camera").at("height_abs_error_m_p95").get<double>(), 0.0385, 1e-9);  // of 0.01..0.04
  EXPECT_DOUBLE_EQ(pooled.at("drop_off").at("tp_rate").get<double>(), 0.9);
  EXPECT_DOUBLE_EQ(pooled.at("drop_off").at("fp_rate").get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(pooled.at("drop_off").at("distance_abs_error_m").at("0-1").get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(pooled.at("drop_off").at("distance_abs_error_m").at("1-2").get<double>(), 0.2);
  EXPECT_NEAR(pooled.at("drop_off").at("distance_abs_error_m_p95").get<double>(), 0.38, 1e-9);  // of 0, .1, .2, .3, .4
  EXPECT_TRUE(pooled.at("stairs_up").at("tp_rate").is_null());  // no block, no frames
}

TEST(Study, SweepParsing) {
  const Sweep s = ParseSweep("ambient_ir=0:4:5");
  EXPECT_EQ(s.param, "ambient_ir");
  EXPECT_EQ(s.Values(), (std::vector<double>{0, 1, 2, 3, 4}));
  EXPECT_EQ(ParseSweep("x=0.1:0.3:3").Values().back(), 0.3);  // the end exactly
  EXPECT_EQ(ParseSweep("x=2:2:1").Values(), std::vector<double>{2});
  for (const char* bad : {"x", "=0:1:2", "x=0:1", "x=0:1:0", "x=0:1:2.5", "x=a:1:2", "x=0:1:2:3", "x=0:1:1"}) {
    EXPECT_THROW(ParseSweep(bad), core::InputError) << bad;
  }
}

TEST(Study, SweepsASensorParameterWritesCsvAndPlotsAndMergesExactly) {
  const std::string dir = FreshDir("study");
  const std::string scenes = dir + "/scenes";
  fs::create_directories(scenes);
  WriteSmallScene(scenes, "drop", scenes::SceneType::kDropOff);
  StudyOptions options;
  options.sweeps = {ParseSweep("range_max_m=2:8:3")};  // the ideal sensor's working range
  options.metrics = {"drop_off.frames_with_gt", "ground.tp"};
  options.suite.scenes_dir = scenes;
  options.suite.sensors = {"ideal"};
  options.suite.max_frames = 2;
  const StudyResult whole = RunStudy(options, dir + "/whole");
  EXPECT_EQ(whole.jobs_total, 3);
  const std::string csv = ReadFile(whole.csv_path);
  std::vector<std::vector<std::string>> cells;
  {
    std::istringstream in(csv);
    for (std::string line; std::getline(in, line);) {
      cells.emplace_back();
      std::istringstream ls(line);
      for (std::string cell; std::getline(ls, cell, ',');) cells.back().push_back(cell);
    }
  }
  ASSERT_EQ(cells.size(), 4u) << csv;
  EXPECT_EQ(cells[0], (std::vector<std::string>{"sensor", "scene", "range_max_m", "drop_off.frames_with_gt", "ground.tp"}));
  const char* ranges[3] = {"2", "5", "8"};
  for (int r = 1; r <= 3; ++r) {
    ASSERT_EQ(cells[r].size(), 5u) << csv;
    EXPECT_EQ(cells[r][0], "ideal");
    EXPECT_EQ(cells[r][1], "drop");
    EXPECT_EQ(cells[r][2], ranges[r - 1]);
    EXPECT_DOUBLE_EQ(std::stod(cells[r][4]), whole.rows[r - 1]["metrics"]["ground.tp"].get<double>());
  }
  // The lip is ~3 m ahead: beyond a 2 m working range it is never visible, within 5 m it is.
  EXPECT_EQ(cells[1][3], "0");
  EXPECT_EQ(cells[2][3], "2");
  EXPECT_EQ(cells[3][3], "2");
  const std::string html = ReadFile(whole.html_path);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("drop_off.frames_with_gt against range_max_m"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);

  options.suite.shard = {1, 2};
  RunStudy(options, dir + "/s1");
  options.suite.shard = {2, 2};
  RunStudy(options, dir + "/s2");
  const MergeResult merged = MergeShards({dir + "/s1", dir + "/s2"}, dir + "/merged");
  EXPECT_EQ(merged.kind, "study");
  for (const char* f : {"/study.json", "/study.csv", "/study.html"}) {
    EXPECT_EQ(ReadFile(dir + "/merged" + f), ReadFile(dir + "/whole" + f)) << f;
  }

  // A parameter the sensor does not have is refused by the sensor, naming it, before any job.
  options.suite.shard = {};
  options.sweeps = {ParseSweep("ambient_ir=0:1:2")};
  try {
    RunStudy(options, dir + "/bad");
    FAIL() << "ideal has no ambient_ir";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ambient_ir"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir + "/bad"));
  options.sweeps = {ParseSweep("range_max_m=2:8:3")};
  options.metrics = {"drop_off.tp_rat"};
  EXPECT_THROW(RunStudy(options, dir + "/bad"), core::InputError);
}

// The reduced suite as a regression test: every scene of scenes/suite through
// both sensors, analytic mode, the first 8 frames of each trajectory. Accuracy
// thresholds only (never timing): a change that makes detection worse fails.
// Thresholds: the project's accuracy targets where the pipeline meets them
// (ground Kinect TP >= 99.0% / FP <= 0.5%, stereo TP >= 98.6% / FP <= 0.8%;
// height 2 cm, pitch/roll 1 deg; corridor obstacle within 3 m: 0.10 m Kinect,
// 0.20 m stereo), the seed's published rates as the bound for hazard false
// positives (drop-off 14%, stairs 30%, doors 6%). One documented exception:
// the untextured corridor is stereo's failure case (nothing to match on the
// walls), its ground FP bound is 5%. Two more: the analytic Kinect reads the
// floor out to 5.7 m and misses more of the far floor in clutter's first
// frames (98.4 %; physical 99.3 %), bound 98 % there; stereo reports an
// obstacle only once a second frame confirms it
// (ObstacleTemporalOptions), so 7 of 8 frames is the most it can detect.
struct Threshold {
  double ground_tp_min, ground_fp_max, obstacle_error_max_m;
};

TEST(SuiteRegression, ReducedSuiteMeetsTheAccuracyThresholds) {
  std::string scenes = std::string(WS_SOURCE_DIR) + "/scenes/suite";
  if (!fs::exists(scenes + "/corridor.gltf")) {
    scenes = FreshDir("regression_scenes");
    scenes::BuildSuite(scenes);  // the same files, regenerated
  }
  const std::string dir = FreshDir("regression");
  SuiteOptions options;
  options.scenes_dir = scenes;
  options.sensors = {"bumblebee2", "kinect_v1"};
  options.max_frames = 8;
  options.sensor_options = {{"mode", "analytic"}};
  options.write_reports = false;
  const SuiteResult result = RunSuite(options, dir);
  ASSERT_GE(result.jobs_total, 20);
  const std::map<std::string, Threshold> by_sensor = {{"kinect_v1", {0.990, 0.005, 0.10}},
                                                       {"bumblebee2", {0.986, 0.008, 0.20}}};
  auto number = [](const json& v, double fallback) { return v.is_number() ? v.get<double>() : fallback; };
  for (const json& row : result.rows) {
    const std::string id = row["id"], sensor = row["sensor"], scene = row["scene"];
    const json& m = row["metrics"];
    const Threshold t = by_sensor.at(sensor);
    SCOPED_TRACE(id);
    EXPECT_EQ(m["frames"], 8);
    EXPECT_EQ(m["frames_detected"], 8);
    ASSERT_TRUE(m["ground.tp"].is_number());
    const double tp_min = (sensor == "kinect_v1" && scene == "clutter") ? 0.98 : t.ground_tp_min;
    EXPECT_GE(m["ground.tp"].get<double>(), tp_min);
    const double fp_max = (sensor == "bumblebee2" && scene == "corridor_white") ? 0.05 : t.ground_fp_max;
    EXPECT_LE(number(m["ground.fp"], 0.0), fp_max);
    ASSERT_TRUE(m["camera.height_abs_error_m"].is_number());
    EXPECT_LE(m["camera.height_abs_error_m"].get<double>(), 0.02);
    EXPECT_LE(m["camera.pitch_abs_error_deg"].get<double>(), 1.0);
    EXPECT_LE(m["camera.roll_abs_error_deg"].get<double>(), 1.0);
    EXPECT_LE(number(m["obstacle.distance_abs_error_m.max_within_3m"], 0.0), t.obstacle_error_max_m);
    if (number(m["obstacle.frames_with_gt"], 0) > 0) {
      EXPECT_GE(number(m["obstacle.detected_rate"], 0.0), sensor == "bumblebee2" ? 0.875 : 0.9);
    }
    EXPECT_LE(number(m["drop_off.fp_rate"], 0.0), 0.14);
    EXPECT_LE(number(m["stairs_up.fp_rate"], 0.0), 0.30);
    EXPECT_LE(number(m["door_open.fp_rate"], 0.0), 0.06);
  }
}

// The regression worlds: training seeds (below 100000, docs/random-worlds.md).
constexpr uint64_t kRegressionFirstSeed = 200;
struct RegressionLimits {
  double ground_tp_min, ground_fp_max, height_p95_max, pitch_p95_max, drop_tp_min, drop_fp_max, door_tp_min,
      door_fp_max, obstacle_p95_max;
};
// Measured (30 frames of seeds 200-211, physical, 2026-12-25): Kinect ground
// 0.9946 / 0.0029, height / pitch p95 0.003 m / 0.107 deg, drop-off 0.179 /
// 0.011, doors 0.79 / 0.05, nearest obstacle p95 0.051 m; Bumblebee2 0.984 /
// 0.023, 0.183 m / 3.87 deg (untextured floors), 0.339 / 0.039, 0.53 /
// 0.006, 0.092 m. The limits leave a margin for other platforms' floating
// point.
const std::map<std::string, RegressionLimits> kRegressionLimits = {
    {"kinect_v1", {0.985, 0.006, 0.01, 0.3, 0.12, 0.03, 0.6, 0.10, 0.15}},
    {"bumblebee2", {0.975, 0.035, 0.30, 6.0, 0.28, 0.08, 0.35, 0.12, 0.30}},
};

// A fixed set of random worlds (training seeds), both sensors, physical
// mode, the first 30 frames (3 s) of each drive; thresholds on the figures
// pooled per sensor (docs/random-worlds.md). The shipped-suite regression
// above stays as it is.
TEST(RandomRegression, FixedWorldsMeetThePooledThresholds) {
  const std::string dir = FreshDir("random_regression");
  SuiteOptions options;
  options.sensors = {"bumblebee2", "kinect_v1"};
  options.max_frames = 30;
  options.write_reports = false;
  options.keep_sequences = false;
  options.random = RandomSuite{kRegressionFirstSeed, 12, 10.0};
  RunSuite(options, dir);
  const json summary = json::parse(ReadFile(dir + "/summary.json"));
  for (const auto& [sensor, l] : kRegressionLimits) {
    SCOPED_TRACE(sensor);
    const json& all = summary.at("random").at("sensors").at(sensor).at("all");
    EXPECT_EQ(all.at("scenes"), 12);
    auto number = [&](const char* block, const char* key) {
      const json& v = all.at(block).at(key);
      EXPECT_TRUE(v.is_number()) << block << "." << key;
      return v.is_number() ? v.get<double>() : std::nan("");
    };
    EXPECT_GE(number("ground", "tp"), l.ground_tp_min);
    EXPECT_LE(number("ground", "fp"), l.ground_fp_max);
    EXPECT_LE(number("camera", "height_abs_error_m_p95"), l.height_p95_max);
    EXPECT_LE(number("camera", "pitch_abs_error_deg_p95"), l.pitch_p95_max);
    EXPECT_GE(number("drop_off", "tp_rate"), l.drop_tp_min);
    EXPECT_LE(number("drop_off", "fp_rate"), l.drop_fp_max);
    EXPECT_GE(number("door_open", "tp_rate"), l.door_tp_min);
    EXPECT_LE(number("door_open", "fp_rate"), l.door_fp_max);
    EXPECT_LE(number("obstacle", "distance_abs_error_m_p95"), l.obstacle_p95_max);
  }
}

}  // namespace
}  // namespace wheelsight::jobs
