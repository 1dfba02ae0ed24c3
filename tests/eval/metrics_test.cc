// Each metric on a constructed case with a hand-computed answer.
#include "eval/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "core/statistics.h"
#include "eval/thesis_tables.h"

namespace wheelsight::eval {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

detect::Segment3 Seg(double ax, double az, double bx, double bz, double y = 0.0) {
  detect::Segment3 s;
  s.a_in_floor = Eigen::Vector3d(ax, y, az);
  s.b_in_floor = Eigen::Vector3d(bx, y, bz);
  return s;
}

// A segment of half-length `half` centred at (cx, cz), at `deg` from the x axis.
detect::Segment3 SegAt(double cx, double cz, double deg, double half = 0.5) {
  const double c = std::cos(deg * kDegToRad), s = std::sin(deg * kDegToRad);
  return Seg(cx - half * c, cz - half * s, cx + half * c, cz + half * s);
}

GtHazard Hazard(const std::string& type, const detect::Segment3& s, double distance_m, double visible = 1.0) {
  GtHazard h;
  h.type = type;
  h.a_in_floor = s.a_in_floor;
  h.b_in_floor = s.b_in_floor;
  h.distance_m = distance_m;
  h.visible_fraction = visible;
  return h;
}

detect::DropOff DropAt(const detect::Segment3& s, double distance_m) {
  detect::DropOff d;
  d.segment = s;
  d.distance_m = distance_m;
  return d;
}

Metrics Score(const std::vector<GroundTruthFrame>& truths, const std::vector<detect::Detections>& dets,
              const EvaluateOptions& options = {}) {
  MetricsAccumulator acc(options, 0.0, 100.0);
  for (size_t i = 0; i < truths.size(); ++i) {
    FrameInput f;
    f.timestamp_s = 0.1 * i;
    f.truth = &truths[i];
    f.detections = &dets[i];
    acc.Add(f);
  }
  return acc.Finish();
}

TEST(EvaluateOptions, DefaultOptionsAreValid) {
  std::string why;
  EXPECT_TRUE(EvaluateOptions{}.Check(&why)) << why;
  EvaluateOptions bad;
  bad.match_angle_deg = 0;
  EXPECT_FALSE(bad.Check(&why));
}

TEST(Matching, MidpointDistanceEdgesAt029And031) {
  const EvaluateOptions options;
  const detect::Segment3 truth = Seg(-1, 2, 1, 2);
  EXPECT_NEAR(MidpointDistanceM(Seg(-0.5, 2.29, 0.5, 2.29), truth), 0.29, 1e-12);
  EXPECT_TRUE(SegmentsMatch(Seg(-0.5, 2.29, 0.5, 2.29), truth, options));
  EXPECT_TRUE(SegmentsMatch(Seg(-0.5, 1.71, 0.5, 1.71), truth, options));
  EXPECT_FALSE(SegmentsMatch(Seg(-0.5, 2.31, 0.5, 2.31), truth, options));
  EXPECT_FALSE(SegmentsMatch(Seg(-0.5, 1.69, 0.5, 1.69), truth, options));
  // Point-to-segment: beyond the end the distance is to the end point.
  EXPECT_NEAR(MidpointDistanceM(Seg(1.1, 2.0, 1.3, 2.0), truth), 0.2, 1e-12);
  EXPECT_TRUE(SegmentsMatch(Seg(1.1, 2.0, 1.3, 2.0), truth, options));
  EXPECT_FALSE(SegmentsMatch(Seg(1.21, 2.0, 1.41, 2.0), truth, options));  // 0.31 past the end
  // Horizontal: a height difference does not count.
  EXPECT_TRUE(SegmentsMatch(Seg(-0.5, 2.0, 0.5, 2.0, -0.8), truth, options));
}

TEST(Matching, DirectionEdgesAt19And21DegreesUndirected) {
  const EvaluateOptions options;
  const detect::Segment3 truth = Seg(-1, 2, 1, 2);
  EXPECT_NEAR(DirectionDifferenceDeg(SegAt(0, 2, 19), truth), 19.0, 1e-9);
  EXPECT_TRUE(SegmentsMatch(SegAt(0, 2, 19), truth, options));
  EXPECT_TRUE(SegmentsMatch(SegAt(0, 2, -19), truth, options));
  EXPECT_FALSE(SegmentsMatch(SegAt(0, 2, 21), truth, options));
  EXPECT_FALSE(SegmentsMatch(SegAt(0, 2, -21), truth, options));
  // Segments are undirected: 161 degrees is 19 degrees from the line.
  EXPECT_NEAR(DirectionDifferenceDeg(SegAt(0, 2, 161), truth), 19.0, 1e-9);
  EXPECT_TRUE(SegmentsMatch(SegAt(0, 2, 161), truth, options));
  EXPECT_TRUE(SegmentsMatch(Seg(1, 2, -1, 2), truth, options));
  EXPECT_NEAR(DirectionDifferenceDeg(SegAt(0, 2, 90), truth), 90.0, 1e-9);
  // Degenerate (a point) never matches.
  EXPECT_FALSE(SegmentsMatch(Seg(0, 2, 0, 2), truth, options));
}

TEST(Visibility, ThirtyPercentAndFourMetreEdges) {
  const EvaluateOptions options;
  const detect::Segment3 s = Seg(-1, 2, 1, 2);
  EXPECT_TRUE(HazardVisible(Hazard("drop_off", s, 2.0, 0.30), options));
  EXPECT_FALSE(HazardVisible(Hazard("drop_off", s, 2.0, 0.29), options));
  EXPECT_TRUE(HazardVisible(Hazard("drop_off", s, 4.0, 1.0), options));
  EXPECT_FALSE(HazardVisible(Hazard("drop_off", s, 4.01, 1.0), options));
}

TEST(Hazards, PerFrameRatesHandComputed) {
  const detect::Segment3 edge = Seg(-1, 2, 1, 2);
  std::vector<GroundTruthFrame> truths(4);
  std::vector<detect::Detections> dets(4);
  // A: visible + matched (tp). B: visible, nothing detected (fn).
  // C: no hazard, spurious detection (fp). D: visible, matched and a spurious one (tp and fp).
  truths[0].hazards = {Hazard("drop_off", edge, 2.0)};
  dets[0].drop_offs = {DropAt(Seg(-0.5, 2.1, 0.5, 2.1), 2.05)};
  truths[1].hazards = {Hazard("drop_off", edge, 2.0)};
  dets[2].drop_offs = {DropAt(Seg(-0.5, 1.0, 0.5, 1.0), 1.0)};
  truths[3].hazards = {Hazard("stairs_down", edge, 2.0)};  // stairs down count as drop-offs
  dets[3].drop_offs = {DropAt(edge, 2.0), DropAt(SegAt(0, 2, 45), 2.0)};
  const Metrics m = Score(truths, dets);
  EXPECT_EQ(m.drop_off.frames_with_gt, 3);
  EXPECT_EQ(m.drop_off.tp_frames, 2);
  EXPECT_EQ(m.drop_off.fp_frames, 2);
  EXPECT_DOUBLE_EQ(*m.drop_off.tp_rate, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(*m.drop_off.fn_rate, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(*m.drop_off.fp_rate, 0.5);
  // Errors: 0.05 (frame A) and 0 (frame D), both at true distance 2.0.
  ASSERT_TRUE(m.drop_off.distance_abs_error_m[2]);
  EXPECT_NEAR(*m.drop_off.distance_abs_error_m[2], 0.05, 1e-12);
  EXPECT_FALSE(m.drop_off.distance_abs_error_m[0]);
  // No stairs up anywhere: rates null, fp_rate 0 (not null), bins null.
  EXPECT_EQ(m.stairs_up.frames_with_gt, 0);
  EXPECT_FALSE(m.stairs_up.tp_rate);
  EXPECT_FALSE(m.stairs_up.fn_rate);
  ASSERT_TRUE(m.stairs_up.fp_rate);
  EXPECT_EQ(*m.stairs_up.fp_rate, 0.0);
  for (const auto& bin : m.stairs_up.distance_abs_error_m) EXPECT_FALSE(bin);
  // A detection of one type never matches a hazard of another.
  std::vector<GroundTruthFrame> t2(1);
  std::vector<detect::Detections> d2(1);
  t2[0].hazards = {Hazard("stairs_up", edge, 2.0)};
  d2[0].drop_offs = {DropAt(edge, 2.0)};
  const Metrics m2 = Score(t2, d2);
  EXPECT_EQ(*m2.stairs_up.tp_rate, 0.0);
  EXPECT_EQ(*m2.drop_off.fp_rate, 1.0);
}

TEST(Hazards, PartlyVisibleHazardNeitherCountsNorPunishes) {
  const detect::Segment3 edge = Seg(-1, 2, 1, 2);
  std::vector<GroundTruthFrame> truths(2);
  std::vector<detect::Detections> dets(2);
  truths[0].hazards = {Hazard("drop_off", edge, 2.0, 0.29)};   // under the 30% rule
  dets[0].drop_offs = {DropAt(edge, 2.0)};
  truths[1].hazards = {Hazard("drop_off", edge, 4.5, 1.0)};    // beyond 4 m
  dets[1].drop_offs = {DropAt(Seg(-1, 2.31, 1, 2.31), 4.5)};  // ... and 0.31 m off: a false positive
  const Metrics m = Score(truths, dets);
  EXPECT_EQ(m.drop_off.frames_with_gt, 0);
  EXPECT_FALSE(m.drop_off.tp_rate);
  EXPECT_EQ(m.drop_off.fp_frames, 1);
  EXPECT_DOUBLE_EQ(*m.drop_off.fp_rate, 0.5);
  EXPECT_EQ(m.drop_off.matched_detections, 0);
}

TEST(Hazards, DistanceBinsLargestErrorAndEmptyBinsNull) {
  const EvaluateOptions options;
  EXPECT_EQ(DistanceBin(0.0, options), 0);
  EXPECT_EQ(DistanceBin(0.999, options), 0);
  EXPECT_EQ(DistanceBin(1.0, options), 1);
  EXPECT_EQ(DistanceBin(4.5, options), 4);
  EXPECT_EQ(DistanceBin(5.0, options), 4);
  EXPECT_EQ(DistanceBin(5.01, options), -1);
  EXPECT_EQ(DistanceBinLabel(0, options), "0-1");
  EXPECT_EQ(DistanceBinLabel(4, options), "4-5");

  std::vector<GroundTruthFrame> truths(3);
  std::vector<detect::Detections> dets(3);
  const double true_distance[3] = {0.5, 0.9, 2.5};
  const double reported[3] = {0.52, 0.85, 2.4};
  for (int i = 0; i < 3; ++i) {
    const detect::Segment3 s = Seg(-1, true_distance[i], 1, true_distance[i]);
    truths[i].hazards = {Hazard("drop_off", s, true_distance[i])};
    dets[i].drop_offs = {DropAt(s, reported[i])};
  }
  const Metrics m = Score(truths, dets);
  const auto& bins = m.drop_off.distance_abs_error_m;
  ASSERT_EQ(bins.size(), 5u);
  EXPECT_NEAR(*bins[0], 0.05, 1e-12);
  EXPECT_FALSE(bins[1]);
  EXPECT_NEAR(*bins[2], 0.1, 1e-12);
  EXPECT_FALSE(bins[3]);
  EXPECT_FALSE(bins[4]);
  const nlohmann::json j = MetricsToJson(m, options);
  EXPECT_TRUE(j["drop_off"]["distance_abs_error_m"]["1-2"].is_null());
  EXPECT_DOUBLE_EQ(j["drop_off"]["distance_abs_error_m"]["0-1"].get<double>(), 0.05);
}

TEST(Hazards, DoorWidthError) {
  std::vector<GroundTruthFrame> truths(2);
  std::vector<detect::Detections> dets(2);
  const detect::Segment3 posts = Seg(-0.45, 3, 0.45, 3);  // 0.90 m wide
  for (int i = 0; i < 2; ++i) {
    truths[i].hazards = {Hazard("door_open", posts, 3.0), Hazard("door_closed", Seg(2, 1, 2, 2), 2.0)};
    detect::Door door;
    door.segment = Seg(-0.42, 3.02, 0.42, 3.02);
    door.distance_m = 3.02;
    door.width_m = i == 0 ? 0.85 : 0.88;
    dets[i].doors = {door};
  }
  const Metrics m = Score(truths, dets);
  EXPECT_DOUBLE_EQ(*m.door_open.tp_rate, 1.0);
  EXPECT_DOUBLE_EQ(*m.door_open.fp_rate, 0.0);
  EXPECT_NEAR(*m.door_open.width_abs_error_m, 0.05, 1e-12);
  EXPECT_NEAR(*m.door_open.distance_abs_error_m[3], 0.02, 1e-12);
  EXPECT_FALSE(m.drop_off.width_abs_error_m);
  const nlohmann::json j = MetricsToJson(m, EvaluateOptions{});
  EXPECT_TRUE(j["door_open"].contains("width_abs_error_m"));
  EXPECT_FALSE(j["drop_off"].contains("width_abs_error_m"));
}

// A partial door (one post out of the field) reports the width it saw, a
// lower bound: found like any door, left out of the width error.
TEST(Hazards, PartialDoorCountsAsFoundButHasNoWidthError) {
  std::vector<GroundTruthFrame> truths(2);
  std::vector<detect::Detections> dets(2);
  const detect::Segment3 posts = Seg(-0.45, 3, 0.45, 3);
  for (int i = 0; i < 2; ++i) {
    truths[i].hazards = {Hazard("door_open", posts, 3.0)};
    detect::Door door;
    door.segment = i == 0 ? Seg(-0.44, 3.01, 0.44, 3.01) : Seg(-0.44, 3.01, 0.05, 3.01);
    door.distance_m = 3.01;
    door.width_m = i == 0 ? 0.88 : 0.49;
    door.partial = i == 1;
    dets[i].doors = {door};
  }
  const Metrics m = Score(truths, dets);
  EXPECT_DOUBLE_EQ(*m.door_open.tp_rate, 1.0);
  EXPECT_DOUBLE_EQ(*m.door_open.fp_rate, 0.0);
  EXPECT_NEAR(*m.door_open.width_abs_error_m, 0.02, 1e-12);  // the whole door's only
}

// 10x10: columns 0-4 wall (class 2), 5-9 ground floor (class 1), depth 2 m.
GroundTruthFrame TinyTruth() {
  GroundTruthFrame t;
  t.depth_m = cv::Mat(10, 10, CV_32F, cv::Scalar(2.0f));
  t.class_id = cv::Mat(10, 10, CV_8U, cv::Scalar(2));
  t.class_id.colRange(5, 10).setTo(1);
  t.ground_mask = cv::Mat::zeros(10, 10, CV_8U);
  t.ground_mask.colRange(5, 10).setTo(255);
  return t;
}

TEST(Ground, TinyMasksWithBoundaryBand) {
  const GroundTruthFrame truth = TinyTruth();
  const cv::Mat evaluated = EvaluatedPixels(truth, 0.0, 10.0, 2);
  // The band takes columns 3-6 (two each side of the boundary); the border is no boundary.
  EXPECT_EQ(cv::countNonZero(evaluated), 60);
  EXPECT_EQ(cv::countNonZero(evaluated.colRange(3, 7)), 0);
  EXPECT_EQ(cv::countNonZero(EvaluatedPixels(truth, 0.0, 10.0, 0)), 100);
  EXPECT_EQ(cv::countNonZero(EvaluatedPixels(truth, 0.0, 1.5, 2)), 0);  // out of the working range

  cv::Mat predicted = cv::Mat::zeros(10, 10, CV_8U);
  predicted.colRange(4, 10).setTo(255);        // column 4 (wall, in the band): not counted
  predicted.row(9).colRange(7, 10).setTo(0);   // misses 3 evaluated ground pixels
  predicted.row(0).colRange(0, 2).setTo(255);  // 2 evaluated wall pixels called ground
  cv::Mat sensor = cv::Mat(10, 10, CV_32F, cv::Scalar(2.0f));
  sensor.at<float>(5, 8) = 0.0f;               // no reading on a predicted true-ground pixel
  sensor.at<float>(1, 1) = 0.0f;               // no reading on an unpredicted wall pixel
  const GroundCounts c = CountGround(truth, sensor, predicted, 0.0, 10.0, 2);
  EXPECT_EQ(c.all_true_ground, 30);
  EXPECT_EQ(c.all_tp, 27);
  EXPECT_EQ(c.all_true_non_ground, 30);
  EXPECT_EQ(c.all_fp, 2);
  EXPECT_EQ(c.true_ground, 29);
  EXPECT_EQ(c.tp, 26);
  EXPECT_EQ(c.true_non_ground, 29);
  EXPECT_EQ(c.fp, 2);

  MetricsAccumulator acc(EvaluateOptions{}, 0.0, 10.0);
  detect::Detections d;
  d.ground_mask = predicted;
  FrameInput f;
  f.truth = &truth;
  f.sensor_depth_m = sensor;
  f.detections = &d;
  acc.Add(f);
  const Metrics m = acc.Finish();
  EXPECT_DOUBLE_EQ(*m.ground.tp, 26.0 / 29.0);
  EXPECT_DOUBLE_EQ(*m.ground.fn, 1.0 - 26.0 / 29.0);
  EXPECT_DOUBLE_EQ(*m.ground.fp, 2.0 / 29.0);
  EXPECT_DOUBLE_EQ(*m.ground_all.tp, 0.9);
  EXPECT_DOUBLE_EQ(*m.ground_all.fp, 2.0 / 30.0);
}

TEST(Ground, DropOffEdgeOnOneClassIsABoundary) {
  // Both sides are class floor, but only the upper side is ground: still banded.
  GroundTruthFrame t = TinyTruth();
  t.class_id.setTo(1);
  const cv::Mat evaluated = EvaluatedPixels(t, 0.0, 10.0, 2);
  EXPECT_EQ(cv::countNonZero(evaluated), 60);
}

TEST(Camera, MeanAndMaxAbsErrorsWithAngleWrap) {
  std::vector<GroundTruthFrame> truths(3);
  std::vector<detect::Detections> dets(3);
  const double true_h[2] = {0.90, 0.95}, det_h[2] = {0.91, 0.92};
  const double true_pitch[2] = {179.0, -20.0}, det_pitch[2] = {-179.0, -21.0};
  for (int i = 0; i < 2; ++i) {
    truths[i].camera_height_m = true_h[i];
    truths[i].pitch_deg = true_pitch[i];
    truths[i].roll_deg = 1.0;
    detect::GroundPlane p;
    p.camera_height_m = det_h[i];
    p.pitch_deg = det_pitch[i];
    p.roll_deg = 1.5;
    dets[i].ground_plane = p;
  }
  // Frame 2 has truth but no plane: not in the errors.
  const Metrics m = Score(truths, dets);
  EXPECT_NEAR(*m.camera.height_abs_error_m, 0.02, 1e-12);
  EXPECT_NEAR(*m.camera.height_max_abs_error_m, 0.03, 1e-12);
  EXPECT_NEAR(*m.camera.pitch_abs_error_deg, 1.5, 1e-9);
  EXPECT_NEAR(*m.camera.pitch_max_abs_error_deg, 2.0, 1e-9);
  EXPECT_NEAR(*m.camera.roll_abs_error_deg, 0.5, 1e-12);
  EXPECT_EQ(m.camera.frames_with_plane, 2);
  EXPECT_EQ(m.camera.frames_with_gt, 3);
}

TEST(Obstacle, CorridorDistanceBinsAndRates) {
  std::vector<GroundTruthFrame> truths(4);
  std::vector<detect::Detections> dets(4);
  truths[0].nearest_obstacle_m = 1.5;
  dets[0].nearest_obstacle_m = dets[0].nearest_obstacle_in_view_m = 1.58;
  truths[1].nearest_obstacle_m = 1.2;
  dets[1].nearest_obstacle_m = dets[1].nearest_obstacle_in_view_m = 1.17;
  truths[2].nearest_obstacle_m = 3.0;  // missed
  dets[3].nearest_obstacle_m = dets[3].nearest_obstacle_in_view_m = 2.0;  // false alarm
  const Metrics m = Score(truths, dets);
  EXPECT_EQ(m.obstacle.frames_with_gt, 3);
  EXPECT_NEAR(*m.obstacle.distance_abs_error_m[1], 0.08, 1e-12);
  EXPECT_FALSE(m.obstacle.distance_abs_error_m[3]);
  EXPECT_DOUBLE_EQ(*m.obstacle.detected_rate, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(*m.obstacle.false_alarm_rate, 1.0);
  // No whole-corridor truth (older sequences): obstacle_all counts nothing.
  EXPECT_EQ(m.obstacle_all.frames, 0);
  EXPECT_FALSE(m.obstacle_all.detected_rate);
  EXPECT_FALSE(m.obstacle_all.false_alarm_rate);
}

// A remembered obstacle out of view (below the image): the contract's
// metric scores the nearest in view against the visible truth, obstacle_all
// the nearest reported against the whole corridor's truth.
TEST(Obstacle, RememberedOutOfViewScoresInObstacleAllOnly) {
  std::vector<GroundTruthFrame> truths(4);
  std::vector<detect::Detections> dets(4);
  for (GroundTruthFrame& t : truths) t.has_nearest_obstacle_all = true;
  // Frame 0: a box 0.7 m ahead below the image, a wall 1.9 m ahead in view.
  truths[0].nearest_obstacle_m = 1.9;
  truths[0].nearest_obstacle_all_m = 0.7;
  dets[0].nearest_obstacle_m = 0.72;
  dets[0].nearest_obstacle_remembered = true;
  dets[0].nearest_obstacle_in_view_m = 1.93;
  // Frame 1: only the box, out of view, and forgotten: obstacle_all misses it.
  truths[1].nearest_obstacle_all_m = 0.6;
  // Frame 2: only the box, out of view, remembered: no false alarm in obstacle.
  truths[2].nearest_obstacle_all_m = 0.5;
  dets[2].nearest_obstacle_m = 0.55;
  dets[2].nearest_obstacle_remembered = true;
  // Frame 3: in view, the two truths 1 mm apart: not out of view.
  truths[3].nearest_obstacle_m = 2.501;
  truths[3].nearest_obstacle_all_m = 2.5;
  dets[3].nearest_obstacle_m = dets[3].nearest_obstacle_in_view_m = 2.45;
  const Metrics m = Score(truths, dets);
  EXPECT_EQ(m.obstacle.frames_with_gt, 2);
  EXPECT_EQ(m.obstacle.false_alarm_frames, 0);
  EXPECT_NEAR(*m.obstacle.distance_abs_error_m[1], 0.03, 1e-12);
  EXPECT_NEAR(*m.obstacle.distance_abs_error_m[2], 0.051, 1e-12);
  EXPECT_EQ(m.obstacle_all.frames, 4);
  EXPECT_EQ(m.obstacle_all.frames_with_gt, 4);
  EXPECT_EQ(m.obstacle_all.frames_detected, 3);
  EXPECT_DOUBLE_EQ(*m.obstacle_all.detected_rate, 0.75);
  EXPECT_FALSE(m.obstacle_all.false_alarm_rate);
  EXPECT_NEAR(*m.obstacle_all.distance_abs_error_m[0], 0.05, 1e-12);  // 0.02 and 0.05
  EXPECT_NEAR(*m.obstacle_all.distance_abs_error_m[2], 0.05, 1e-12);
  EXPECT_EQ(m.obstacle_all.frames_out_of_view, 3);
  EXPECT_EQ(m.obstacle_all.frames_out_of_view_detected, 2);
  EXPECT_NEAR(*m.obstacle_all.out_of_view_max_abs_error_m, 0.05, 1e-12);
  const nlohmann::json j = MetricsToJson(m, EvaluateOptions{});
  EXPECT_EQ(j["obstacle_all"]["frames_out_of_view"], 3);
  EXPECT_EQ(j["obstacle_all"]["frames_detected"], 3);
  EXPECT_TRUE(j["obstacle_all"]["distance_abs_error_m"]["1-2"].is_null());
}

TEST(Timing, MedianAndP95OnKnownNumbers) {
  std::vector<double> v;
  for (int i = 20; i >= 1; --i) v.push_back(i);
  EXPECT_DOUBLE_EQ(core::Quantile(v, 0.5), 10.5);
  EXPECT_DOUBLE_EQ(core::Quantile(v, 0.95), 19.05);
  EXPECT_DOUBLE_EQ(core::Quantile({7.0}, 0.95), 7.0);
  EXPECT_DOUBLE_EQ(core::Quantile({1.0, 2.0, 3.0}, 0.5), 2.0);

  MetricsAccumulator acc(EvaluateOptions{}, 0.0, 10.0);
  std::vector<detect::Detections> dets(20);
  for (int i = 0; i < 20; ++i) {
    dets[i].timing_ms["ground_plane"] = i + 1.0;
    if (i < 2) dets[i].timing_ms["doors"] = 4.0 * (i + 1);
    FrameInput f;
    f.timestamp_s = i;
    f.detections = &dets[i];
    acc.Add(f);
  }
  const Metrics m = acc.Finish();
  ASSERT_EQ(m.timing_ms.size(), 2u);
  EXPECT_DOUBLE_EQ(m.timing_ms.at("ground_plane").median_ms, 10.5);
  EXPECT_DOUBLE_EQ(m.timing_ms.at("ground_plane").p95_ms, 19.05);
  EXPECT_EQ(m.timing_ms.at("doors").frames, 2);
  EXPECT_DOUBLE_EQ(m.timing_ms.at("doors").median_ms, 6.0);
  EXPECT_DOUBLE_EQ(m.timing_ms.at("doors").p95_ms, 7.8);
}

core::Rigid3d Pose(double x, double y, double z, double yaw_deg) {
  core::Rigid3d p = core::Rigid3d::Identity();
  p.linear() = Eigen::AngleAxisd(yaw_deg * kDegToRad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  p.translation() = Eigen::Vector3d(x, y, z);
  return p;
}

// Feeds an estimated trajectory as chained ego_motion (10 fps, 31 frames).
Metrics ScoreTrajectory(const std::function<core::Rigid3d(double)>& truth,
                        const std::function<core::Rigid3d(double)>& estimate, int break_at = -1) {
  MetricsAccumulator acc(EvaluateOptions{}, 0.0, 10.0);
  std::vector<detect::Detections> dets(31);
  for (int i = 0; i < 31; ++i) {
    const double t = 0.1 * i;
    dets[i].timestamp_s = t;
    if (i > 0 && i != break_at) {
      const core::Rigid3d rel = estimate(0.1 * (i - 1)).inverse() * estimate(t);
      detect::EgoMotion e;
      e.translation_m = rel.translation();
      const Eigen::Quaterniond q(rel.rotation());
      e.rotation_xyzw = Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
      e.dt_s = 0.1;
      dets[i].ego_motion = e;
    }
    FrameInput f;
    f.timestamp_s = t;
    f.world_from_cam = truth(t);
    f.detections = &dets[i];
    acc.Add(f);
  }
  return acc.Finish();
}

TEST(EgoMotion, ConstantScaleDriftGivesKnownTranslationRmse) {
  // Truth drives 1 m/s straight ahead; the estimate sees 1.1 m/s: 0.1 m error per 1 s window.
  const Metrics m = ScoreTrajectory([](double t) { return Pose(0, 0, t, 0); },
                                    [](double t) { return Pose(0, 0, 1.1 * t, 0); });
  // i = 0..19 (t_i + 1 <= 2.9); i = 20 ends at the last pose and is dropped, as TUM's script does.
  EXPECT_EQ(m.ego_motion.pairs, 20);
  EXPECT_NEAR(*m.ego_motion.rpe_trans_m, 0.1, 1e-9);
  EXPECT_NEAR(*m.ego_motion.rpe_rot_deg, 0.0, 1e-9);
  EXPECT_EQ(m.ego_motion.delta_s, 1.0);
}

TEST(EgoMotion, ConstantYawRateDriftGivesKnownRotationRmse) {
  // Turning on the spot at 10 deg/s, estimated 11 deg/s: 1 degree per window.
  const Metrics m = ScoreTrajectory([](double t) { return Pose(0, 0, 0, 10 * t); },
                                    [](double t) { return Pose(0, 0, 0, 11 * t); });
  EXPECT_NEAR(*m.ego_motion.rpe_rot_deg, 1.0, 1e-9);
  EXPECT_NEAR(*m.ego_motion.rpe_trans_m, 0.0, 1e-9);
}

TEST(EgoMotion, ChainBreaksAndPerfectEstimate) {
  auto truth = [](double t) { return Pose(0.2 * t, 0, t, 15 * t); };
  const Metrics exact = ScoreTrajectory(truth, truth);
  EXPECT_NEAR(*exact.ego_motion.rpe_trans_m, 0.0, 1e-12);
  EXPECT_NEAR(*exact.ego_motion.rpe_rot_deg, 0.0, 1e-9);
  // A null ego_motion at frame 15 splits it into chains 0-14 (pairs i = 0..3) and 15-30 (i = 15..19).
  const Metrics broken = ScoreTrajectory(truth, truth, 15);
  EXPECT_EQ(broken.ego_motion.pairs, 4 + 5);
  // No motion at all: null, never 0.
  MetricsAccumulator acc(EvaluateOptions{}, 0.0, 10.0);
  detect::Detections nothing;
  FrameInput f;
  f.detections = &nothing;
  acc.Add(f);
  EXPECT_FALSE(acc.Finish().ego_motion.rpe_trans_m);
}

TEST(Nulls, NoTruthMeansNullFiguresNeverZero) {
  MetricsAccumulator acc(EvaluateOptions{}, 0.0, 10.0);
  detect::Detections d;
  d.drop_offs = {DropAt(Seg(-1, 2, 1, 2), 2.0)};
  FrameInput f;
  f.detections = &d;
  acc.Add(f);
  const Metrics m = acc.Finish();
  const nlohmann::json j = MetricsToJson(m, EvaluateOptions{});
  for (const char* block : {"ground", "ground_all"}) {
    for (const char* key : {"tp", "fp", "fn"}) {
      ASSERT_TRUE(j[block].contains(key));
      EXPECT_TRUE(j[block][key].is_null()) << block << "." << key;
    }
  }
  for (const char* key : {"height_abs_error_m", "pitch_abs_error_deg", "roll_abs_error_deg"}) {
    EXPECT_TRUE(j["camera"][key].is_null()) << key;
  }
  for (const char* block : {"drop_off", "stairs_up", "door_open"}) {
    for (const char* key : {"tp_rate", "fn_rate", "fp_rate"}) EXPECT_TRUE(j[block][key].is_null()) << block << key;
    EXPECT_EQ(j[block]["distance_abs_error_m"].size(), 5u);
  }
  EXPECT_TRUE(j["door_open"]["width_abs_error_m"].is_null());
  EXPECT_TRUE(j["ego_motion"]["rpe_trans_m"].is_null());
  EXPECT_TRUE(j["ego_motion"]["rpe_rot_deg"].is_null());
  EXPECT_EQ(j["frames"], 1);
}

TEST(ThesisTables, SeedFiguresBesideOurs) {
  std::vector<GroundTruthFrame> truths(1);
  std::vector<detect::Detections> dets(1);
  truths[0].hazards = {Hazard("drop_off", Seg(-1, 2, 1, 2), 2.0)};
  dets[0].drop_offs = {DropAt(Seg(-1, 2, 1, 2), 2.0)};
  dets[0].timing_ms["ground_plane"] = 3.0;
  const std::string md = ThesisTablesMarkdown(Score(truths, dets));
  for (const char* needle : {"98.58%", "0.79%", "99%", "0.5%", "98.3%", "0.2%", "90.1%", "14%", "> 30%", "69%",
                             "| 100.00% | 0.00% | 0.00% |", "ground_plane | 3 | 3 | 1 | 7 (RANSAC", "45 (RANSAC",
                             "Watershed segmentation", "Open-door detection"}) {
    EXPECT_NE(md.find(needle), std::string::npos) << needle << "\n" << md;
  }
}

}  // namespace
}  // namespace wheelsight::eval
