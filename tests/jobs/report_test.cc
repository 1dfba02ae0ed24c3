#include "jobs/report.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "core/sequence.h"
#include "detect/detections_io.h"
#include "jobs/run_job.h"
#include "jobs/svg_plot.h"
#include "sensors/simulate.h"
#include "sim/trajectory.h"
#include "tests/eval/run_test_util.h"
#include "tests/jobs/report_test_util.h"

namespace wheelsight::jobs {
namespace {

namespace fs = std::filesystem;
using eval::testing_util::FreshDir;
using eval::testing_util::ReadFile;
using eval::testing_util::WriteSmallScene;
using eval::Evaluate;
using eval::EvaluateInput;
using eval::EvaluateOptions;
using eval::GroundTruthFrame;
using eval::Metrics;
using eval::OracleDetections;
using eval::ReadGroundTruthFrame;
using eval::StampedPose;

using testing_util::Base64Decode;

// The src of every <img> (std::regex recurses per character: no use on megabyte pages).
std::vector<std::string> ImageSources(const std::string& html) {
  std::vector<std::string> out;
  for (size_t p = html.find("<img"); p != std::string::npos; p = html.find("<img", p + 1)) {
    const size_t a = html.find("src=\"", p);
    const size_t b = a == std::string::npos ? a : html.find('"', a + 5);
    out.push_back(b == std::string::npos ? "" : html.substr(a + 5, b - a - 5));
  }
  return out;
}

TEST(Report, Base64MatchesRfc4648TestVectors) {
  EXPECT_EQ(Base64Encode(""), "");
  EXPECT_EQ(Base64Encode("f"), "Zg==");
  EXPECT_EQ(Base64Encode("fo"), "Zm8=");
  EXPECT_EQ(Base64Encode("foo"), "Zm9v");
  EXPECT_EQ(Base64Encode("foob"), "Zm9vYg==");
  EXPECT_EQ(Base64Encode("fooba"), "Zm9vYmE=");
  EXPECT_EQ(Base64Encode("foobar"), "Zm9vYmFy");
  std::string all;
  for (int i = 0; i < 256; ++i) all += static_cast<char>(i);
  EXPECT_EQ(Base64Decode(Base64Encode(all)), all);
}

TEST(Report, PngDataUriDecodesToTheSameImage) {
  cv::Mat image(7, 5, CV_8UC3);
  cv::randu(image, 0, 255);
  const std::string uri = PngDataUri(image);
  ASSERT_EQ(uri.rfind("data:image/png;base64,", 0), 0u);
  const std::string bytes = Base64Decode(uri.substr(22));
  const cv::Mat back = cv::imdecode(std::vector<uchar>(bytes.begin(), bytes.end()), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(back.size(), image.size());
  EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0);
}

TEST(Report, SampleFramesSpreadsEvenlyWithBothEnds) {
  EXPECT_EQ(SampleFrames(0, 6), std::vector<int>{});
  EXPECT_EQ(SampleFrames(10, 0), std::vector<int>{});
  EXPECT_EQ(SampleFrames(3, 6), (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(SampleFrames(10, 1), std::vector<int>{0});
  EXPECT_EQ(SampleFrames(10, 2), (std::vector<int>{0, 9}));
  EXPECT_EQ(SampleFrames(240, 5), (std::vector<int>{0, 60, 120, 179, 239}));  // 179.25 -> 179
}

TEST(Report, ColorMapDepthIsBlackWithoutReading) {
  cv::Mat depth(2, 3, CV_32F, cv::Scalar(2.0f));
  depth.at<float>(0, 0) = 0.0f;
  depth.at<float>(1, 2) = std::numeric_limits<float>::quiet_NaN();
  const cv::Mat c = ColorMapDepth(depth, 4.0);
  ASSERT_EQ(c.type(), CV_8UC3);
  EXPECT_EQ(c.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(c.at<cv::Vec3b>(1, 2), cv::Vec3b(0, 0, 0));
  EXPECT_NE(c.at<cv::Vec3b>(0, 1), cv::Vec3b(0, 0, 0));
}

TEST(Report, MarkdownTablesAndHeadingsBecomeEscapedHtml) {
  const std::string html = MarkdownToHtml("### A & B\n\n| x | y<z |\n|---|---|\n| 1 | 2 |\n| 3 | 4 |\n\nsome text\nmore\n");
  EXPECT_NE(html.find("<h3>A &amp; B</h3>"), std::string::npos) << html;
  EXPECT_NE(html.find("<thead><tr><th>x</th><th>y&lt;z</th></tr></thead>"), std::string::npos) << html;
  EXPECT_NE(html.find("<tr><td>3</td><td>4</td></tr>"), std::string::npos) << html;
  EXPECT_NE(html.find("<p>some text more</p>"), std::string::npos) << html;
}

TEST(Report, RunSectionListsTheRunInfoThenTheFrames) {
  Metrics metrics;
  metrics.frames = 8;
  metrics.frames_with_gt = 6;
  metrics.frames_detected = 7;
  // Keys in order, text escaped, non-strings as JSON; the sequence's sensor when the info has none.
  EXPECT_EQ(RenderRunSection({{"seed", 3}, {"scene", "a<b"}}, metrics, "kinect_v1"),
            "<h2>Run</h2>\n<table><tbody>\n"
            "<tr><th>scene</th><td>a&lt;b</td></tr>\n"
            "<tr><th>seed</th><td>3</td></tr>\n"
            "<tr><th>frames</th><td>8 (6 with truth, 7 detected)</td></tr>\n"
            "<tr><th>sensor</th><td>kinect_v1</td></tr>\n"
            "</tbody></table>\n");
  EXPECT_EQ(RenderRunSection({{"sensor", "bumblebee2"}}, metrics, "kinect_v1"),
            "<h2>Run</h2>\n<table><tbody>\n"
            "<tr><th>sensor</th><td>bumblebee2</td></tr>\n"
            "<tr><th>frames</th><td>8 (6 with truth, 7 detected)</td></tr>\n"
            "</tbody></table>\n");
}

TEST(Report, ThesisSectionMarksTheTimingsOnly) {
  EXPECT_EQ(RenderThesisSection("### Ground\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n### Timings\n\n| stage | ms |\n"
                                "|---|---|\n| total | 3 |\n"),
            "<h2>Results against the seed thesis</h2>\n"
            "<h3>Ground</h3>\n<table>\n<thead><tr><th>a</th><th>b</th></tr></thead>\n<tbody>\n"
            "<tr><td>1</td><td>2</td></tr>\n</tbody></table>\n"
            "<!-- timing:begin -->\n"
            "<h3>Timings</h3>\n<table>\n<thead><tr><th>stage</th><th>ms</th></tr></thead>\n<tbody>\n"
            "<tr><td>total</td><td>3</td></tr>\n</tbody></table>\n"
            "<!-- timing:end -->\n");
  // No timings: the markers stay, with nothing between them.
  EXPECT_EQ(RenderThesisSection("### Ground\n\nSome text.\n"),
            "<h2>Results against the seed thesis</h2>\n<h3>Ground</h3>\n<p>Some text.</p>\n"
            "<!-- timing:begin -->\n<!-- timing:end -->\n");
}

TEST(Report, TimelineCountsTableHasOneRowPerHazardType) {
  HazardFrameStatus matched, missed, false_only, nothing, door;
  matched.visible = matched.matched = true;
  missed.visible = true;
  false_only.false_detection = true;
  door.visible = door.matched = door.false_detection = true;
  const std::map<std::string, std::vector<HazardFrameStatus>> timeline = {
      {"drop_off", {matched, missed, false_only, nothing}}, {"door_open", {door}}};
  EXPECT_EQ(RenderTimelineCounts(timeline),
            "<table id=\"timeline-counts\"><thead><tr><th>hazard</th><th>frames</th><th>truth visible</th>"
            "<th>matched (TP)</th><th>missed (FN)</th><th>unmatched detection (FP)</th></tr></thead><tbody>\n"
            "<tr id=\"timeline-counts-drop_off\"><td>Drop-offs</td><td>4</td><td>2</td><td>1</td><td>1</td>"
            "<td>1</td></tr>\n"
            "<tr id=\"timeline-counts-stairs_up\"><td>Stairs up</td><td>0</td><td>0</td><td>0</td><td>0</td>"
            "<td>0</td></tr>\n"
            "<tr id=\"timeline-counts-door_open\"><td>Open doors</td><td>1</td><td>1</td><td>1</td><td>0</td>"
            "<td>1</td></tr>\n"
            "</tbody></table>\n");
}

TEST(Report, SvgPlotHasTicksSeriesAndGaps) {
  EXPECT_EQ(NiceTicks(0.0, 1.0, 5), (std::vector<double>{0, 0.2, 0.4, 0.6, 0.8, 1.0}));
  EXPECT_EQ(NiceTicks(0.3, 4.1, 4), (std::vector<double>{0, 1, 2, 3, 4, 5}));
  PlotSeries s;
  s.label = "a<b";
  s.x = {0, 1, 2, 3};
  s.y = {0, 1, std::nan(""), 3};
  PlotOptions o;
  o.id = "t";
  const std::string svg = SvgLinePlot({s}, o);
  EXPECT_EQ(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0), 0u);
  EXPECT_NE(svg.find("a&lt;b"), std::string::npos);
  // The NaN breaks the line: two sub-paths (M ... L ... M ...), three dots.
  const std::smatch m = [&] {
    std::smatch r;
    std::regex_search(svg, r, std::regex("<path d=\"([^\"]*)\""));
    return r;
  }();
  ASSERT_FALSE(m.empty());
  const std::string d = m[1];
  EXPECT_EQ(std::count(d.begin(), d.end(), 'M'), 2) << d;
  EXPECT_EQ(std::count(d.begin(), d.end(), 'L'), 1) << d;
  size_t circles = 0;
  for (size_t p = svg.find("<circle"); p != std::string::npos; p = svg.find("<circle", p + 1)) ++circles;
  EXPECT_EQ(circles, 3u);
}

// A drop-off sequence from the ideal sensor, with oracle detections and empty ones.
class ReportData_ : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = FreshDir("report_data");
    const auto scene = WriteSmallScene(dir_, "drop", scenes::SceneType::kDropOff);
    sensors::SimulateOptions sim;
    sim.sensor = "ideal";
    sim.max_frames = 5;
    sensors::Simulate(sim::LoadTrajectory(scene.trajectory_path), sim, dir_ + "/seq");
    const core::SequenceReader reader(dir_ + "/seq");
    detect::DetectionsWriter oracle(dir_ + "/oracle"), empty(dir_ + "/empty");
    std::optional<StampedPose> previous;
    for (int i = 0; i < reader.size(); ++i) {
      const GroundTruthFrame truth = ReadGroundTruthFrame(reader.GroundTruthDir(i));
      const auto pose = reader.GroundTruthPose(i);
      oracle.Write(OracleDetections(&truth, reader.Timestamp(i), previous, pose, EvaluateOptions{}));
      previous = StampedPose{reader.Timestamp(i), *pose};
      detect::Detections nothing;
      nothing.timestamp_s = reader.Timestamp(i);
      empty.Write(nothing);
    }
    oracle.Finish();
    empty.Finish();
  }
  static std::string dir_;
};
std::string ReportData_::dir_;

TEST_F(ReportData_, OracleDetectionsMatchEveryVisibleFrameAtZeroDistanceError) {
  const ReportData data = CollectReportData(dir_ + "/seq", dir_ + "/oracle", EvaluateOptions{});
  ASSERT_EQ(data.timeline.at("drop_off").size(), 5u);
  int visible = 0;
  for (const HazardFrameStatus& f : data.timeline.at("drop_off")) {
    EXPECT_TRUE(f.has_truth);
    visible += f.visible;
    EXPECT_EQ(f.matched, f.visible);
    EXPECT_FALSE(f.false_detection);
  }
  EXPECT_EQ(visible, 5);  // the lip is 3 m ahead
  for (const auto& type : {"stairs_up", "door_open"}) {
    for (const HazardFrameStatus& f : data.timeline.at(type)) EXPECT_FALSE(f.visible || f.matched || f.false_detection);
  }
  int drop_samples = 0;
  for (const DistanceSample& s : data.distances) {
    EXPECT_NEAR(s.measured_m, s.true_m, 1e-9) << s.type;
    drop_samples += s.type == "drop_off";
  }
  EXPECT_EQ(drop_samples, 5);
  // The same counts as the scorer's.
  EvaluateInput input{dir_ + "/seq", dir_ + "/oracle", false};
  const Metrics m = Evaluate(input, EvaluateOptions{});
  EXPECT_EQ(m.drop_off.frames_with_gt, visible);
  EXPECT_EQ(m.drop_off.tp_frames, visible);
}

TEST_F(ReportData_, NothingDetectedMissesEveryVisibleFrame) {
  const ReportData data = CollectReportData(dir_ + "/seq", dir_ + "/empty", EvaluateOptions{});
  for (const HazardFrameStatus& f : data.timeline.at("drop_off")) {
    EXPECT_TRUE(f.visible);
    EXPECT_FALSE(f.matched);
    EXPECT_EQ(f.detections, 0);
  }
  EXPECT_TRUE(data.distances.empty());
}

TEST_F(ReportData_, PageIsSelfContainedAndEveryImageDecodes) {
  EvaluateInput input{dir_ + "/seq", dir_ + "/oracle", false};
  const Metrics m = Evaluate(input, EvaluateOptions{});
  ReportInput report;
  report.sequence_dir = dir_ + "/seq";
  report.detections_dir = dir_ + "/oracle";
  report.metrics = &m;
  report.run_info = {{"scene", "drop.gltf"}};
  ReportOptions options;
  options.strip_frames = 3;
  const std::string html = RenderReportHtml(report, options);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  // The only URL is the SVG namespace (never fetched).
  for (size_t p = html.find("http"); p != std::string::npos; p = html.find("http", p + 1)) {
    EXPECT_EQ(html.compare(p, 26, "http://www.w3.org/2000/svg"), 0) << html.substr(p, 60);
  }
  EXPECT_NE(html.find("Table 5.5"), std::string::npos);
  EXPECT_NE(html.find("Figure 5.30"), std::string::npos);
  EXPECT_NE(html.find("id=\"timeline-drop_off\""), std::string::npos);
  EXPECT_NE(html.find(kReportTimingBegin), std::string::npos);
  EXPECT_LT(html.find(kReportTimingBegin), html.find(kReportTimingEnd));
  // Every image is a PNG data URI that decodes: 3 strips x (colour, depth, overlay, top-down map).
  int images = 0;
  const std::string prefix = "data:image/png;base64,";
  for (const std::string& src : ImageSources(html)) {
    ASSERT_EQ(src.rfind(prefix, 0), 0u) << src.substr(0, 80);
    const std::string bytes = Base64Decode(src.substr(prefix.size()));
    const cv::Mat decoded = cv::imdecode(std::vector<uchar>(bytes.begin(), bytes.end()), cv::IMREAD_UNCHANGED);
    EXPECT_FALSE(decoded.empty());
    ++images;
  }
  EXPECT_GE(images, 9);
}

// The report of a real run in headless Chromium: loads, no console errors, every image resolves.
TEST(ReportBrowser, RendersInHeadlessChromium) {
  const char* chromium = "/usr/bin/chromium";
  if (!fs::exists(chromium)) GTEST_SKIP() << "chromium not installed (apt-get install chromium); browser check skipped";
  const std::string dir = FreshDir("browser");
  const auto scene = WriteSmallScene(dir, "drop", scenes::SceneType::kDropOff);
  RunOptions run;
  run.scene_path = scene.scene_path;
  run.sensor = "ideal";
  run.max_frames = 3;
  run.out_dir = dir + "/run";
  const RunResult r = RunJob(run);
  // A copy with a checker appended: after load, it records how many images decoded.
  std::string html = ReadFile(r.report_path);
  const std::string checker =
      "<script>window.addEventListener('load',function(){var n=0,bad=0;"
      "for(const i of document.images){n++;if(!(i.complete&&i.naturalWidth>0))bad++;}"
      "document.body.setAttribute('data-images',n);document.body.setAttribute('data-bad-images',bad);});</script>";
  const size_t body_end = html.rfind("</body>");
  ASSERT_NE(body_end, std::string::npos);
  html.insert(body_end, checker);
  const std::string checked = dir + "/checked.html";
  { std::ofstream(checked) << html; }
  const std::string profile = dir + "/profile";
  fs::create_directories(profile);
  auto run_chromium = [&](const std::string& page, const std::string& out, const std::string& err) {
    const std::string command =
        std::string("timeout 120 ") + chromium +
        " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking"
        " --disable-component-update --disable-sync --user-data-dir=" + profile +
        " --enable-logging=stderr --v=0 --dump-dom file://" + page + " >" + out + " 2>" + err;
    return std::system(command.c_str());
  };
  ASSERT_EQ(run_chromium(checked, dir + "/dom.html", dir + "/stderr.txt"), 0) << ReadFile(dir + "/stderr.txt");
  const std::string dom = ReadFile(dir + "/dom.html");
  const std::string log = ReadFile(dir + "/stderr.txt");
  EXPECT_EQ(log.find("Uncaught"), std::string::npos) << log;
  EXPECT_EQ(log.find("ERROR:CONSOLE"), std::string::npos) << log;
  auto attribute = [&](const std::string& name) {
    const size_t p = dom.find(name + "=\"");
    if (p == std::string::npos) return -1;
    return std::atoi(dom.c_str() + p + name.size() + 2);
  };
  EXPECT_GE(attribute("data-images"), 9) << dom.substr(0, 2000);
  EXPECT_EQ(attribute("data-bad-images"), 0);
  EXPECT_NE(dom.find("Distance to detected features"), std::string::npos);
  // The untouched report too: it loads without console errors.
  ASSERT_EQ(run_chromium(r.report_path, dir + "/dom2.html", dir + "/stderr2.txt"), 0);
  const std::string log2 = ReadFile(dir + "/stderr2.txt");
  EXPECT_EQ(log2.find("Uncaught"), std::string::npos) << log2;
  EXPECT_EQ(log2.find("ERROR:CONSOLE"), std::string::npos) << log2;
  EXPECT_NE(ReadFile(dir + "/dom2.html").find("</svg>"), std::string::npos);
}

}  // namespace
}  // namespace wheelsight::jobs
