// The live runner in process: the warm-up on the first frame leaves the
// detections bit-identical, a paced replay re-anchors its clock after it
// (LiveSource::Resync), and the drop bookkeeping (dropped_indices) agrees
// with the counts whatever the timing.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/sequence.h"
#include "detect/detections_io.h"
#include "live/runner.h"
#include "live/sequence.h"
#include "tests/live/test_util.h"

namespace wheelsight {
namespace {

namespace fs = std::filesystem;
using testing::CliResult;
using testing::RunWheelsight;
using testing::TempDir;

using testing::Q;
std::string Simulate(const TempDir& dir, int frames) {
  const std::string out = dir / "seq";
  const CliResult sim = RunWheelsight("-q simulate --trajectory " +
                                      Q(std::string(WS_SOURCE_DIR) + "/scenes/suite/dropoff_40cm.traj.json") +
                                      " --sensor ideal --frames " + std::to_string(frames) + " --out " + Q(out));
  EXPECT_EQ(sim.exit_code, 0) << sim.err;
  return out;
}

// frames.jsonl without the per-stage timings (a measurement, not a result).
std::vector<nlohmann::json> Results(const std::string& det_dir) {
  std::vector<nlohmann::json> rows;
  std::ifstream in(fs::path(det_dir) / "frames.jsonl");
  for (std::string line; std::getline(in, line);) {
    nlohmann::json j = nlohmann::json::parse(line);
    j.erase("timing_ms");
    rows.push_back(j);
  }
  return rows;
}

live::LiveRunResult Replay(const std::string& seq, const std::string& out, bool warm_up, bool lossless,
                              int queue) {
  live::LiveSourceOptions source_options;
  source_options.realtime = false;
  source_options.preload = true;
  live::SequenceSource source(seq, source_options);
  live::LiveRunOptions options;
  options.out_dir = out;
  options.warm_up = warm_up;
  options.lossless = lossless;
  options.queue_capacity = queue;
  return live::RunLive(source, options);
}

TEST(LiveRunner, WarmUpLeavesTheDetectionsBitIdentical) {
  TempDir dir("live_runner_warm");
  const std::string seq = Simulate(dir, 5);
  const live::LiveRunResult cold = Replay(seq, dir / "cold", false, true, 2);
  const live::LiveRunResult warm = Replay(seq, dir / "warm", true, true, 2);
  EXPECT_EQ(cold.warm_up_ms, 0.0);
  EXPECT_GT(warm.warm_up_ms, 0.0);
  for (const auto* r : {&cold, &warm}) {
    EXPECT_TRUE(r->fault.empty()) << r->fault;
    EXPECT_EQ(r->captured, 5);
    EXPECT_EQ(r->processed, 5);
    EXPECT_EQ(r->dropped, 0);
    EXPECT_TRUE(r->dropped_indices.empty());
    EXPECT_EQ(r->warm_up_discarded, 0);
  }
  const auto a = Results(dir / "cold"), b = Results(dir / "warm");
  ASSERT_EQ(a.size(), 5u);
  ASSERT_EQ(b.size(), 5u);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]) << "frame " << i;
  // The ground masks (PNG) too, byte for byte.
  for (const auto& e : fs::directory_iterator(fs::path(dir / "cold") / "ground")) {
    EXPECT_EQ(testing::ReadFile(e.path()), testing::ReadFile(fs::path(dir / "warm") / "ground" / e.path().filename()))
        << e.path().filename();
  }
  // The summary records the warm-up.
  const detect::DetectionsReader d(dir / "warm");
  EXPECT_GT(d.summary().at("live").at("warm_up_ms").get<double>(), 0.0);
  EXPECT_TRUE(d.summary().at("live").at("dropped_indices").empty());
}

TEST(LiveRunner, DroppedIndicesMatchTheCountsWhateverTheTiming) {
  // Frames delivered as fast as the source reads them, the drop policy on:
  // how many drop depends on the machine; the bookkeeping must not.
  TempDir dir("live_runner_drops");
  const std::string seq = Simulate(dir, 12);
  for (const int queue : {1, 2}) {
    const live::LiveRunResult r = Replay(seq, dir / ("q" + std::to_string(queue)), true, false, queue);
    EXPECT_TRUE(r.fault.empty()) << r.fault;
    EXPECT_EQ(r.captured, 12);
    EXPECT_EQ(r.processed + r.dropped, r.captured) << "queue " << queue;
    ASSERT_EQ(static_cast<int>(r.dropped_indices.size()), r.dropped);
    for (size_t i = 1; i < r.dropped_indices.size(); ++i) EXPECT_LT(r.dropped_indices[i - 1], r.dropped_indices[i]);
    // The newest frame is never stale: the last one is always processed, and
    // the processed frames are exactly the ones not dropped.
    const core::SequenceReader reader(seq);
    const auto rows = Results(dir / ("q" + std::to_string(queue)));
    ASSERT_EQ(static_cast<int>(rows.size()), r.processed);
    size_t next_drop = 0;
    size_t row = 0;
    for (int i = 0; i < 12; ++i) {
      if (next_drop < r.dropped_indices.size() && r.dropped_indices[next_drop] == i) {
        ++next_drop;
        continue;
      }
      ASSERT_LT(row, rows.size());
      EXPECT_NEAR(rows[row++].at("timestamp").get<double>(), reader.Timestamp(i), 1e-6) << "frame " << i;
    }
    EXPECT_EQ(row, rows.size());
    EXPECT_TRUE(r.dropped_indices.empty() || r.dropped_indices.back() < 11);
  }
}

TEST(LiveRunner, TimingSummaryOfKnownTimes) {
  using Ms = std::chrono::milliseconds;
  const live::LiveTimings::Clock::time_point t0{std::chrono::seconds(100)};
  live::LiveTimings t;
  t.first_capture = t0;
  t.last_capture = t0 + Ms(300);  // 4 captures over 0.3 s: 10 frames/s
  t.first_done = t0 + Ms(50);
  t.last_done = t0 + Ms(450);     // 3 completions over 0.4 s: 5 frames/s
  t.latencies_ms = {50, 90, 70};
  t.pipeline_ms = {30, 20, 40};
  t.cpu_at_first_capture_ms = 100.0;
  live::LiveRunResult r;
  live::SummarizeLiveTimings(t, 4, 3, 400.0, &r);
  EXPECT_NEAR(r.wall_s, 0.45, 1e-12);
  EXPECT_NEAR(r.capture_fps, 10.0, 1e-9);
  EXPECT_NEAR(r.fps, 5.0, 1e-9);
  EXPECT_EQ(r.cpu_ms_per_frame, 100.0);  // 300 ms of CPU over 3 frames
  // Nearest rank of 3 values: p50 the 2nd smallest, p95 and max the largest.
  EXPECT_EQ(r.latency_p50_ms, 70.0);
  EXPECT_EQ(r.latency_p95_ms, 90.0);
  EXPECT_EQ(r.latency_max_ms, 90.0);
  EXPECT_EQ(r.pipeline_p50_ms, 30.0);
  EXPECT_EQ(r.pipeline_p95_ms, 40.0);
}

TEST(LiveRunner, TimingSummaryWithoutEnoughFramesLeavesZeros) {
  const live::LiveTimings::Clock::time_point t0{std::chrono::seconds(100)};
  // One frame captured and none processed (a fault on the first frame).
  live::LiveTimings t;
  t.first_capture = t.last_capture = t0;
  live::LiveRunResult r;
  live::SummarizeLiveTimings(t, 1, 0, 400.0, &r);
  EXPECT_EQ(r.wall_s, 0.0);
  EXPECT_EQ(r.capture_fps, 0.0);
  EXPECT_EQ(r.fps, 0.0);
  EXPECT_EQ(r.cpu_ms_per_frame, 0.0);
  EXPECT_EQ(r.latency_p50_ms, 0.0);
  EXPECT_EQ(r.pipeline_p95_ms, 0.0);
  // One frame processed: a wall time and a CPU figure, no rates.
  t.first_done = t.last_done = t0 + std::chrono::milliseconds(40);
  t.latencies_ms = {40};
  t.pipeline_ms = {35};
  live::SummarizeLiveTimings(t, 1, 1, 400.0, &r);
  EXPECT_NEAR(r.wall_s, 0.04, 1e-12);
  EXPECT_EQ(r.capture_fps, 0.0);
  EXPECT_EQ(r.fps, 0.0);
  EXPECT_EQ(r.cpu_ms_per_frame, 400.0);
  EXPECT_EQ(r.latency_max_ms, 40.0);
  EXPECT_EQ(r.pipeline_p50_ms, 35.0);
}

TEST(LiveSequence, ResyncReanchorsThePacedClockAfterTheWarmUp) {
  TempDir dir("live_runner_resync");
  const std::string seq = Simulate(dir, 3);
  live::LiveSourceOptions source_options;
  source_options.realtime = true;
  source_options.preload = true;
  live::SequenceSource source(seq, source_options);
  source.Open();
  ASSERT_EQ(source.Next(1.0).kind, live::LiveResult::Kind::kFrame);
  // The consumer is busy for 4 frame periods (a warm-up) ...
  std::this_thread::sleep_for(std::chrono::milliseconds(140));
  EXPECT_EQ(source.Resync(false), 0);
  // ... and frame 1 is then due one frame period (1/30 s) later, not at once
  // (sleep_until never returns early, so this bound holds on any machine).
  const auto t0 = std::chrono::steady_clock::now();
  const live::LiveResult r = source.Next(1.0);
  const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.kind, live::LiveResult::Kind::kFrame);
  EXPECT_EQ(r.frame.index, 1);
  EXPECT_GE(waited_s, 1.0 / 30.0 - 0.002);
}

}  // namespace
}  // namespace wheelsight

namespace wheelsight {
namespace {

// A camera that delivers `frames` frames of a sequence, then goes silent:
// every Next() after them times out, as an unplugged USB camera does.
class SilentAfterSource : public live::LiveSource {
 public:
  SilentAfterSource(const std::string& seq, int frames) : inner_(seq, Options()), frames_(frames) {}
  std::string Name() const override { return "silent"; }
  std::string SensorModel() const override { return inner_.SensorModel(); }
  core::DepthModel DescribeDepth() const override { return inner_.DescribeDepth(); }
  void Open() override { inner_.Open(); }
  live::LiveResult Next(double timeout_s) override {
    if (delivered_ < frames_) {
      ++delivered_;
      return inner_.Next(timeout_s);
    }
    ++timeouts_;
    std::this_thread::sleep_for(std::chrono::duration<double>(timeout_s));
    return live::LiveResult::Timeout("silent: no frame for " + std::to_string(timeout_s) + " s");
  }
  core::SequenceManifest RecordingManifest() const override { return inner_.RecordingManifest(); }
  int timeouts() const { return timeouts_; }

 private:
  static live::LiveSourceOptions Options() {
    live::LiveSourceOptions o;
    o.realtime = false;
    return o;
  }
  live::SequenceSource inner_;
  int frames_ = 0, delivered_ = 0, timeouts_ = 0;
};

TEST(LiveRunner, ATimeoutIsWaitedOutThenReportedAsUnpluggedOrStalled) {
  TempDir dir("live_runner_timeout");
  const std::string seq = Simulate(dir, 3);
  for (int frames : {0, 2}) {
    SilentAfterSource source(seq, frames);
    live::LiveRunOptions options;
    options.out_dir = dir / ("out" + std::to_string(frames));
    options.frame_timeout_s = 0.6;
    const live::LiveRunResult r = live::RunLive(source, options);
    EXPECT_EQ(r.end, "fault");
    EXPECT_EQ(r.captured, frames);
    // Waited in slices (Next gets at most 0.25 s) until the runner's own timeout.
    EXPECT_GE(source.timeouts(), 3);
    const std::string expected = "silent: no frame for 0.6 s (unplugged or stalled?)";
    EXPECT_EQ(r.fault, frames == 0 ? expected + "; nothing was captured" : expected);
  }
}

}  // namespace
}  // namespace wheelsight
