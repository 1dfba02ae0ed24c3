// The report's hazard sections on a constructed run: a 5-frame drop-off
// sequence (ideal sensor) with detections written by hand, so every count of
// the per-hazard timeline and every segment of the hazard overlay is known.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/sequence.h"
#include "detect/detections_io.h"
#include "detect/floor_frame.h"
#include "jobs/report.h"
#include "sensors/simulate.h"
#include "sim/trajectory.h"
#include "tests/eval/run_test_util.h"
#include "tests/jobs/report_test_util.h"

namespace wheelsight::jobs {
namespace {

using eval::testing_util::FreshDir;
using eval::testing_util::WriteSmallScene;
using eval::Evaluate;
using eval::EvaluateInput;
using eval::EvaluateOptions;
using eval::GroundTruthFrame;
using eval::Metrics;
using eval::OracleDetections;
using eval::ReadGroundTruthFrame;

using testing_util::Base64Decode;

// The opening tag starting at the first occurrence of `marker`, up to '>'.
std::string TagWith(const std::string& html, const std::string& marker, size_t from = 0) {
  const size_t p = html.find(marker, from);
  if (p == std::string::npos) return "";
  const size_t start = html.rfind('<', p);
  return html.substr(start, html.find('>', p) - start + 1);
}

int Attribute(const std::string& tag, const std::string& name) {
  const size_t p = tag.find(" " + name + "=\"");
  if (p == std::string::npos) return -1;
  return std::stoi(tag.substr(p + name.size() + 3));
}

// The element from `marker`'s tag to its closing </svg>.
std::string SvgWith(const std::string& html, const std::string& marker) {
  const size_t p = html.find(marker);
  if (p == std::string::npos) return "";
  const size_t start = html.rfind("<svg", p);
  return html.substr(start, html.find("</svg>", p) - start);
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// A drop-off seen from the side: the lip runs along x, this one along z, so
// it matches no annotated drop-off (directions 90 degrees apart).
detect::DropOff FalseDropOff() {
  detect::DropOff d;
  d.segment.a_in_floor = Eigen::Vector3d(0.0, 0.0, 1.0);
  d.segment.b_in_floor = Eigen::Vector3d(0.0, 0.0, 1.6);
  d.distance_m = 1.0;
  d.source = "test";
  return d;
}

class ReportHazards : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = FreshDir("report_hazards");
    const auto scene = WriteSmallScene(dir_, "drop", scenes::SceneType::kDropOff);
    sensors::SimulateOptions sim;
    sim.sensor = "ideal";
    sim.max_frames = 5;
    sensors::Simulate(sim::LoadTrajectory(scene.trajectory_path), sim, dir_ + "/seq");
    const core::SequenceReader reader(dir_ + "/seq");
    ASSERT_EQ(reader.size(), 5);
    // Frame 0, 1: the truth (matched); frame 1 also a door where there is
    // none; frame 2: the truth and a false drop-off; frame 3: nothing
    // (missed); frame 4: only the false drop-off (missed and false).
    detect::DetectionsWriter writer(dir_ + "/det");
    for (int i = 0; i < reader.size(); ++i) {
      const GroundTruthFrame truth = ReadGroundTruthFrame(reader.GroundTruthDir(i));
      detect::Detections oracle = OracleDetections(&truth, reader.Timestamp(i), std::nullopt, std::nullopt,
                                                   EvaluateOptions{});
      ASSERT_EQ(oracle.drop_offs.size(), 1u) << "frame " << i;
      true_distance_m_.push_back(oracle.drop_offs[0].distance_m);
      detect::Detections d;
      d.timestamp_s = reader.Timestamp(i);
      d.ground_plane = oracle.ground_plane;
      if (i <= 2) d.drop_offs = oracle.drop_offs;
      if (i == 1) {
        detect::Door door;
        door.segment.a_in_floor = Eigen::Vector3d(-0.5, 0.0, 2.0);
        door.segment.b_in_floor = Eigen::Vector3d(0.5, 0.0, 2.0);
        door.distance_m = 2.0;
        door.width_m = 1.0;
        d.doors.push_back(door);
      }
      if (i == 2 || i == 4) d.drop_offs.push_back(FalseDropOff());
      writer.Write(d);
    }
    writer.Finish();
    metrics_ = Evaluate(EvaluateInput{dir_ + "/seq", dir_ + "/det", false}, EvaluateOptions{});
  }
  static std::string dir_;
  static std::vector<double> true_distance_m_;
  static Metrics metrics_;
};
std::string ReportHazards::dir_;
std::vector<double> ReportHazards::true_distance_m_;
Metrics ReportHazards::metrics_;

TEST_F(ReportHazards, TimelineCountsAndDistancesFollowTheConstructedDetections) {
  const ReportData data = CollectReportData(dir_ + "/seq", dir_ + "/det", EvaluateOptions{});
  const auto& drop = data.timeline.at("drop_off");
  ASSERT_EQ(drop.size(), 5u);
  const HazardTimelineCounts c = CountTimeline(drop);
  EXPECT_EQ(c.frames, 5);
  EXPECT_EQ(c.visible, 5);
  EXPECT_EQ(c.matched, 3);
  EXPECT_EQ(c.missed, 2);
  EXPECT_EQ(c.false_detection, 2);
  const std::vector<int> matched = {1, 1, 1, 0, 0}, unmatched = {0, 0, 1, 0, 1};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(drop[i].matched_detections, matched[i]) << i;
    EXPECT_EQ(drop[i].unmatched_detections, unmatched[i]) << i;
    ASSERT_TRUE(drop[i].true_distance_m) << i;
    EXPECT_NEAR(*drop[i].true_distance_m, true_distance_m_[i], 1e-9);
    EXPECT_EQ(drop[i].matched_distance_m.has_value(), i <= 2) << i;
    if (i <= 2) EXPECT_NEAR(*drop[i].matched_distance_m, true_distance_m_[i], 1e-9);
    EXPECT_EQ(drop[i].detected_distance_m.has_value(), i != 3) << i;
  }
  // The false drop-off (1.0 m) is nearer than the lip (3 m ahead).
  EXPECT_NEAR(*drop[2].detected_distance_m, 1.0, 1e-12);
  EXPECT_NEAR(*drop[4].detected_distance_m, 1.0, 1e-12);
  const HazardTimelineCounts doors = CountTimeline(data.timeline.at("door_open"));
  EXPECT_EQ(doors.visible, 0);
  EXPECT_EQ(doors.false_detection, 1);
  EXPECT_EQ(CountTimeline(data.timeline.at("stairs_up")).false_detection, 0);
  // The same figures as the scorer's.
  EXPECT_EQ(metrics_.drop_off.frames_with_gt, c.visible);
  EXPECT_EQ(metrics_.drop_off.tp_frames, c.matched);
  EXPECT_EQ(metrics_.drop_off.fp_frames, c.false_detection);
  EXPECT_EQ(metrics_.door_open.fp_frames, doors.false_detection);
}

TEST_F(ReportHazards, PageCarriesTheTimelineCountsAndTheHazardOverlays) {
  ReportInput input;
  input.sequence_dir = dir_ + "/seq";
  input.detections_dir = dir_ + "/det";
  input.metrics = &metrics_;
  ReportOptions options;
  options.strip_frames = 5;
  options.ego_motion_diagnosis = false;
  const core::SequenceReader reader(dir_ + "/seq");
  const core::Frame first = reader.ReadFrame(0);
  const core::PinholeCamera camera = first.depth_camera;
  options.thumbnail_width_px = camera.width;  // overlays at full size: pixels are the camera's
  const std::string html = RenderReportHtml(input, options);

  // The timelines: counts as attributes, one cell per frame in its row.
  const std::string drop_tag = TagWith(html, "id=\"timeline-drop_off\"");
  EXPECT_EQ(Attribute(drop_tag, "data-frames"), 5) << drop_tag;
  EXPECT_EQ(Attribute(drop_tag, "data-visible"), 5);
  EXPECT_EQ(Attribute(drop_tag, "data-matched"), 3);
  EXPECT_EQ(Attribute(drop_tag, "data-missed"), 2);
  EXPECT_EQ(Attribute(drop_tag, "data-false"), 2);
  const std::string drop_svg = SvgWith(html, "id=\"timeline-drop_off\"");
  EXPECT_EQ(Count(drop_svg, "class=\"visible\""), 5);
  EXPECT_EQ(Count(drop_svg, "class=\"matched\""), 3);
  EXPECT_EQ(Count(drop_svg, "class=\"missed\""), 2);
  EXPECT_EQ(Count(drop_svg, "class=\"false\""), 2);
  const std::string door_tag = TagWith(html, "id=\"timeline-door_open\"");
  EXPECT_EQ(Attribute(door_tag, "data-visible"), 0) << door_tag;
  EXPECT_EQ(Attribute(door_tag, "data-false"), 1);
  EXPECT_EQ(html.find("id=\"timeline-stairs_up\""), std::string::npos);  // none visible, none detected
  EXPECT_NE(html.find("<tr id=\"timeline-counts-drop_off\"><td>Drop-offs</td><td>5</td><td>5</td><td>3</td><td>2</td>"
                      "<td>2</td></tr>"),
            std::string::npos);
  // Distance over time: truth on 5 frames, nearest detection on 4, matched on 3.
  const std::string distance_svg = SvgWith(html, "distance-time-drop_off");
  ASSERT_FALSE(distance_svg.empty());
  EXPECT_EQ(Count(distance_svg, "<circle"), 5 + 4 + 3) << distance_svg.substr(0, 400);

  // The hazard overlays, one per frame, in frame order.
  std::vector<std::string> tags;
  std::vector<size_t> at;
  for (size_t p = html.find("<figure class=\"hazard-overlay\""); p != std::string::npos;
       p = html.find("<figure class=\"hazard-overlay\"", p + 1)) {
    tags.push_back(html.substr(p, html.find('>', p) - p + 1));
    at.push_back(p);
  }
  ASSERT_EQ(tags.size(), 5u);
  const std::vector<int> detected_drop = {1, 1, 2, 0, 1};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(Attribute(tags[i], "data-detected-drop_off"), detected_drop[i]) << i << tags[i];
    EXPECT_EQ(Attribute(tags[i], "data-true-drop_off"), 1) << i;
    EXPECT_EQ(Attribute(tags[i], "data-detected-door_open"), i == 1 ? 1 : 0) << i;
    EXPECT_EQ(Attribute(tags[i], "data-true-door_open"), 0) << i;
  }
  // Frame 4's overlay: the false drop-off's midpoint is drawn solid magenta
  // where the camera projects it through the frame's floor.
  const size_t fig4 = at[4];
  const size_t src = html.find("src=\"data:image/png;base64,", fig4) + 27;
  const std::string bytes = Base64Decode(html.substr(src, html.find('"', src) - src));
  const cv::Mat image = cv::imdecode(std::vector<uchar>(bytes.begin(), bytes.end()), cv::IMREAD_COLOR);
  ASSERT_EQ(image.cols, camera.width);
  const GroundTruthFrame truth = ReadGroundTruthFrame(reader.GroundTruthDir(4), false);
  detect::GroundPlane plane;
  plane.normal_in_cam = truth.floor_normal_in_cam;
  plane.offset_m = truth.floor_offset_m;
  plane.camera_height_m = truth.camera_height_m;
  const Eigen::Vector2d uv = camera.Project(detect::FloorFrame(plane).ToCam(Eigen::Vector3d(0.0, 0.0, 1.3)));
  const cv::Vec3b px = image.at<cv::Vec3b>(static_cast<int>(std::lround(uv.y())), static_cast<int>(std::lround(uv.x())));
  EXPECT_EQ(px, cv::Vec3b(255, 0, 255)) << uv.transpose();
  // Frame 3 (no detection) has no solid magenta there.
  const size_t fig3 = at[3];
  const size_t src3 = html.find("src=\"data:image/png;base64,", fig3) + 27;
  const std::string bytes3 = Base64Decode(html.substr(src3, html.find('"', src3) - src3));
  const cv::Mat image3 = cv::imdecode(std::vector<uchar>(bytes3.begin(), bytes3.end()), cv::IMREAD_COLOR);
  EXPECT_NE(image3.at<cv::Vec3b>(static_cast<int>(std::lround(uv.y())), static_cast<int>(std::lround(uv.x()))),
            cv::Vec3b(255, 0, 255));
}

}  // namespace
}  // namespace wheelsight::jobs
