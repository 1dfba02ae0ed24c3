// Ego-motion (detect/ego_motion.h): the pieces on constructed data with exact
// answers (quartiles, the seed's pruning, Kabsch, RANSAC, the seed's turn and
// forward estimate), then the estimator on frames rendered through the
// sensors along the shipped drive (straight run and 90 degree turn) against
// the trajectory's exact relative poses.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "core/check.h"
#include "detect/ego_motion.h"
#include "detect/pipeline.h"
#include "scenes/scene_loader.h"
#include "sensors/sensor.h"
#include "sim/raycaster.h"
#include "sim/trajectory.h"
#include "tests/detect/preset_for.h"

namespace wheelsight::detect {
namespace {

constexpr double kDeg = M_PI / 180.0;

double AngleDeg(const core::Rigid3d& a, const core::Rigid3d& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle() / kDeg;
}

core::Rigid3d Motion(const Eigen::Vector3d& axis, double angle_deg, const Eigen::Vector3d& t) {
  core::Rigid3d m = core::Rigid3d::Identity();
  m.linear() = Eigen::AngleAxisd(angle_deg * kDeg, axis.normalized()).toRotationMatrix();
  m.translation() = t;
  return m;
}

// The camera of the drive: 20 degrees pitched down, so up in the camera frame is
// (0, -cos 20, -sin 20)... computed from the pitch.
Eigen::Vector3d UpInCam(double pitch_deg) {
  const double p = pitch_deg * kDeg;
  // Camera y (down) and z (ahead) tilted by the pitch (negative = down): up = -(world y) in cam axes.
  return Eigen::Vector3d(0, -std::cos(p), std::sin(p));
}

TEST(EgoMotionOptions, DefaultsAreValid) {
  std::string why;
  EXPECT_TRUE(EgoMotionOptions().Check(&why)) << why;
  EXPECT_TRUE(PipelineOptions().Check(&why)) << why;
  EXPECT_TRUE(PresetFor("bumblebee2").Check(&why)) << why;
}

TEST(EgoMotionOptions, BadValuesAreRefusedNamingTheField) {
  auto refused = [](auto mutate, const std::string& field) {
    EgoMotionOptions o;
    mutate(o);
    std::string why;
    EXPECT_FALSE(o.Check(&why)) << field;
    EXPECT_NE(why.find(field), std::string::npos) << why;
    EXPECT_THROW(EgoMotionEstimator{o}, core::InputError);
  };
  refused([](EgoMotionOptions& o) { o.track_every_n_frames = 0; }, "track_every_n_frames");
  refused([](EgoMotionOptions& o) { o.tracker.min_features = 500; }, "min_features");
  refused([](EgoMotionOptions& o) { o.tracker.lk_window_px = 14; }, "lk_window_px");
  refused([](EgoMotionOptions& o) { o.pruning.iqr_factor = -1; }, "iqr_factor");
  refused([](EgoMotionOptions& o) { o.ransac.min_iterations = 1000; }, "min_iterations");
  refused([](EgoMotionOptions& o) { o.max_depth_m = 0.1; }, "depth range");
}

TEST(EgoMotionMethod, NamesRoundTrip) {
  for (EgoMotionMethod m : {EgoMotionMethod::kSeedFlow, EgoMotionMethod::kRigid, EgoMotionMethod::kPlanar}) {
    EgoMotionMethod back = EgoMotionMethod::kSeedFlow;
    ASSERT_TRUE(ParseEgoMotionMethod(EgoMotionMethodName(m), &back));
    EXPECT_EQ(back, m);
  }
  EgoMotionMethod out;
  EXPECT_FALSE(ParseEgoMotionMethod("icp", &out));
}

TEST(FlowRegion, ColumnMajorThreeByThree) {
  EXPECT_EQ(FlowRegion({10, 10}, 640, 480), 0);
  EXPECT_EQ(FlowRegion({10, 470}, 640, 480), 2);
  EXPECT_EQ(FlowRegion({320, 240}, 640, 480), 4);
  EXPECT_EQ(FlowRegion({630, 10}, 640, 480), 6);
  EXPECT_EQ(FlowRegion({630, 470}, 640, 480), 8);
}

TEST(PruneFlowSeed, RemovesLengthAndDirectionOutliersKeepsTheRest) {
  // Uniform flow (8 px right, lengths 7.5-8.5) over the image, plus outliers:
  // far too long globally, too long within its region, and wrong direction.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 640), v(0, 480), len(7.5, 8.5);
  std::vector<FlowVector> flow;
  for (int i = 0; i < 400; ++i) {
    FlowVector f;
    f.prev_px = Eigen::Vector2d(u(rng), v(rng));
    f.curr_px = f.prev_px + Eigen::Vector2d(len(rng), 0);
    flow.push_back(f);
  }
  auto add = [&](Eigen::Vector2d p, Eigen::Vector2d d) {
    FlowVector f;
    f.prev_px = p;
    f.curr_px = p + d;
    flow.push_back(f);
    return flow.size() - 1;
  };
  const size_t global = add({100, 100}, {60, 0});
  const size_t global_short = add({300, 300}, {0.5, 0});
  const size_t wrong_dir = add({500, 400}, {0, 8});      // same length, 90 degrees off
  const size_t reversed = add({200, 250}, {-8, 0});
  const int kept = PruneFlowSeed(&flow, 640, 480, FlowPruningOptions());
  EXPECT_FALSE(flow[global].kept);
  EXPECT_FALSE(flow[global_short].kept);
  EXPECT_FALSE(flow[wrong_dir].kept);
  EXPECT_FALSE(flow[reversed].kept);
  int inliers_kept = 0;
  for (int i = 0; i < 400; ++i) inliers_kept += flow[i].kept;
  EXPECT_EQ(inliers_kept, 400);
  EXPECT_EQ(kept, 400);
  for (const FlowVector& f : flow) {
    EXPECT_GE(f.region, 0);
    EXPECT_LE(f.region, 8);
  }
}

TEST(PruneFlowSeed, RegionStatisticsCatchWhatTheGlobalFencesMiss) {
  // Left column flows 2 px, right column 20 px (a turn plus forward motion):
  // a 10 px vector in the left column is inside the global fences but an
  // outlier in its region.
  std::vector<FlowVector> flow;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> jitter(-0.1, 0.1);
  for (int i = 0; i < 60; ++i) {
    for (double x : {50.0, 600.0}) {
      FlowVector f;
      f.prev_px = Eigen::Vector2d(x, 5 + i * 7.8);
      f.curr_px = f.prev_px + Eigen::Vector2d(x < 320 ? 2.0 + jitter(rng) : 20.0 + jitter(rng), 0);
      flow.push_back(f);
    }
  }
  FlowVector odd;
  odd.prev_px = Eigen::Vector2d(60, 200);
  odd.curr_px = odd.prev_px + Eigen::Vector2d(10, 0);
  flow.push_back(odd);
  PruneFlowSeed(&flow, 640, 480, FlowPruningOptions());
  EXPECT_FALSE(flow.back().kept);
  int kept = 0;
  for (size_t i = 0; i + 1 < flow.size(); ++i) kept += flow[i].kept;
  EXPECT_EQ(kept, 120);
}

std::vector<Eigen::Vector3d> RandomPoints(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(-2, 2), y(-1, 1), z(1, 5);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) p.emplace_back(x(rng), y(rng), z(rng));
  return p;
}

TEST(FitRigid, RecoversAnExactMotionSixDofAndPlanar) {
  const std::vector<Eigen::Vector3d> src = RandomPoints(50, 1);
  const core::Rigid3d truth = Motion({0.1, 1.0, -0.2}, 7.0, {0.05, -0.02, 0.3});
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back(truth * p);
  const std::optional<core::Rigid3d> fit = FitRigid(src, dst, std::vector<double>(src.size(), 1.0), nullptr);
  ASSERT_TRUE(fit);
  EXPECT_LT((fit->matrix() - truth.matrix()).norm(), 1e-9);

  // Planar: rotation about the ground normal of a pitched camera, translation on the ground.
  const Eigen::Vector3d up = UpInCam(-20.0);
  const Eigen::Matrix3d s = PlaneFromCamRotation(up);
  EXPECT_NEAR(s.determinant(), 1.0, 1e-12);
  EXPECT_LT((s * up - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  const Eigen::Vector3d on_ground = s.transpose() * Eigen::Vector3d(0.04, 0.0, 0.12);
  const core::Rigid3d planar = Motion(up, 12.0, on_ground);
  dst.clear();
  for (const auto& p : src) dst.push_back(planar * p);
  const std::optional<core::Rigid3d> pfit = FitRigid(src, dst, std::vector<double>(src.size(), 1.0), &s);
  ASSERT_TRUE(pfit);
  EXPECT_LT((pfit->matrix() - planar.matrix()).norm(), 1e-9);
  // Too few points.
  EXPECT_FALSE(FitRigid({src[0], src[1]}, {dst[0], dst[1]}, {1, 1}, nullptr));
}

TEST(EstimateRigidRansac, RejectsOutliersAndRefinesOnReprojection) {
  // 200 points, depth noise growing as z^2 (Kinect-like), 30% gross outliers,
  // pixels exact: the refined motion must be far better than the noise.
  core::PinholeCamera cam;
  TrackProjection proj;
  proj.track_camera = cam;
  const Eigen::Vector3d up = UpInCam(-20.0);
  const Eigen::Matrix3d s = PlaneFromCamRotation(up);
  int failures = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> gauss(0, 1);
    std::uniform_real_distribution<double> uu(20, 620), vv(20, 460), zz(1.0, 4.5), bad(-0.5, 0.5);
    const core::Rigid3d truth = Motion(up, 3.0, s.transpose() * Eigen::Vector3d(0.01, 0, 0.04));
    std::vector<PointMatch> matches;
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector2d cur_px(uu(rng), vv(rng));
      const double z = zz(rng);
      const Eigen::Vector3d cur = cam.Unproject(cur_px) * z;
      const Eigen::Vector3d ref = truth * cur;
      PointMatch m;
      m.cur_px = cur_px;
      m.ref_px = cam.Project(ref);
      auto noisy = [&](const Eigen::Vector3d& p) { return Eigen::Vector3d(p * (1.0 + 2.9e-3 * p.z() * gauss(rng))); };
      m.cur_in_cam = noisy(cur);
      m.ref_in_cam = noisy(ref);
      if (i % 10 < 3) m.ref_in_cam += Eigen::Vector3d(bad(rng), bad(rng), bad(rng));  // gross outlier
      matches.push_back(m);
    }
    const RigidRansacOptions o;
    for (const Eigen::Matrix3d* plane : {static_cast<const Eigen::Matrix3d*>(nullptr), &s}) {
      const std::optional<RigidFit> fit = EstimateRigidRansac(matches, o, plane, &proj);
      ASSERT_TRUE(fit);
      const double dt = (fit->ref_from_cur.translation() - truth.translation()).norm();
      const double dr = AngleDeg(fit->ref_from_cur, truth);
      if (dt > 1e-3 || dr > 0.02) ++failures;
      EXPECT_GE(fit->inliers, 120);
      EXPECT_LE(fit->inliers, 145);
    }
    // Without the reprojection refinement: 3D-3D only, the depth noise shows.
    RigidRansacOptions plain = o;
    plain.reprojection_refinement = false;
    const std::optional<RigidFit> fit3d = EstimateRigidRansac(matches, plain, nullptr, &proj);
    ASSERT_TRUE(fit3d);
    EXPECT_LT((fit3d->ref_from_cur.translation() - truth.translation()).norm(), 0.01);
  }
  EXPECT_EQ(failures, 0);
}

TEST(EstimateRigidRansac, TooFewMatchesGiveNothing) {
  std::vector<PointMatch> few(5);
  EXPECT_FALSE(EstimateRigidRansac(few, RigidRansacOptions(), nullptr, nullptr));
}

// Flow vectors of points on the floor and walls seen by a camera moving with
// prev_from_cur: the seed's turn and forward estimate.
std::vector<FlowVector> FlowOfMotion(const core::Rigid3d& prev_from_cur, const core::PinholeCamera& cam) {
  std::vector<FlowVector> flow;
  const core::Rigid3d cur_from_prev = prev_from_cur.inverse();
  for (const Eigen::Vector3d& p : RandomPoints(400, 9)) {
    const Eigen::Vector3d q = cur_from_prev * p;
    if (q.z() < 0.5) continue;
    FlowVector f;
    f.prev_px = cam.Project(p);
    f.curr_px = cam.Project(q);
    if (!cam.InImage(f.prev_px) || !cam.InImage(f.curr_px)) continue;
    f.has_3d = true;
    f.prev_in_cam = p;
    f.curr_in_cam = q;
    flow.push_back(f);
  }
  return flow;
}

TEST(EstimateSeedMotion, RecoversForwardMotionAndTurnSigns) {
  const core::PinholeCamera cam;
  const Eigen::Vector3d up = UpInCam(-20.0);
  const Eigen::Matrix3d s = PlaneFromCamRotation(up);
  const Eigen::Vector3d ahead = s.row(2).transpose();
  {
    std::vector<FlowVector> flow = FlowOfMotion(Motion(up, 0.0, 0.05 * ahead), cam);
    PruneFlowSeed(&flow, cam.width, cam.height, FlowPruningOptions());
    for (FlowVector& f : flow) f.kept = true;  // the estimate itself, on exact flow
    const std::optional<SeedMotion> m = EstimateSeedMotion(flow, up);
    ASSERT_TRUE(m);
    EXPECT_NEAR(m->forward_m, 0.05, 1e-5);  // the turn estimate's residual parallax
    EXPECT_NEAR(m->turn_left_deg, 0.0, 0.05);
  }
  for (double turn : {-3.0, 2.0}) {
    // Pure rotation about the up axis (positive about up = turning left for x right, y down).
    std::vector<FlowVector> flow = FlowOfMotion(Motion(up, turn, Eigen::Vector3d::Zero()), cam);
    PruneFlowSeed(&flow, cam.width, cam.height, FlowPruningOptions());
    for (FlowVector& f : flow) f.kept = true;
    const std::optional<SeedMotion> m = EstimateSeedMotion(flow, up);
    ASSERT_TRUE(m);
    const core::Rigid3d truth = Motion(up, turn, Eigen::Vector3d::Zero());
    EXPECT_NEAR(m->turn_left_deg, turn, 1e-6) << "positive about the up axis is a left turn";
    EXPECT_LT(AngleDeg(m->prev_from_cur, truth), 1e-6);
    EXPECT_NEAR(m->forward_m, 0.0, 1e-6);
  }
  // Only the middle column: no left/right comparison possible.
  std::vector<FlowVector> middle(3);
  for (FlowVector& f : middle) f.region = 4, f.has_3d = true;
  EXPECT_FALSE(EstimateSeedMotion(middle, up));
}

TEST(EgoMotionJson, AlternativesRoundTripAndAreOptional) {
  Detections d;
  d.timestamp_s = 1.5;
  d.ego_motion = ToEgoMotion(Motion({0, 1, 0}, 2.0, {0.01, 0, 0.03}), 1.0 / 30, "planar_ransac");
  d.ego_motion->time_to_contact_s = 2.5;
  d.ego_motion_alternatives = {ToEgoMotion(Motion({0, 1, 0}, 2.1, {0.0, 0, 0.03}), 1.0 / 30, "seed_flow"),
                               ToEgoMotion(Motion({0.1, 1, 0}, 1.9, {0.011, 0, 0.03}), 1.0 / 30, "rigid_ransac")};
  nlohmann::json j = DetectionsToJson(d);
  ASSERT_TRUE(j.contains("ego_motion_alternatives"));
  const Detections back = DetectionsFromJson(j, "line 1");
  ASSERT_EQ(back.ego_motion_alternatives.size(), 2u);
  EXPECT_EQ(back.ego_motion_alternatives[1].method, "rigid_ransac");
  EXPECT_LT((FromEgoMotion(back.ego_motion_alternatives[1]).matrix() -
             FromEgoMotion(d.ego_motion_alternatives[1]).matrix()).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(*back.ego_motion->time_to_contact_s, 2.5);
  // Omitted when empty; a malformed entry names itself.
  d.ego_motion_alternatives.clear();
  EXPECT_FALSE(DetectionsToJson(d).contains("ego_motion_alternatives"));
  j["ego_motion_alternatives"][0]["rotation_xyzw"] = {0, 0, 0, 2};
  try {
    DetectionsFromJson(j, "line 7");
    FAIL() << "accepted a non-unit quaternion";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ego_motion_alternatives[0].rotation_xyzw"), std::string::npos) << e.what();
  }
}

TEST(EgoMotionConversion, RoundTrip) {
  const core::Rigid3d m = Motion({0.3, 1, 0.1}, 4.0, {0.1, 0.2, -0.3});
  const EgoMotion e = ToEgoMotion(m, 0.033, "planar_ransac");
  EXPECT_NEAR(e.rotation_xyzw.norm(), 1.0, 1e-12);
  EXPECT_LT((FromEgoMotion(e).matrix() - m.matrix()).norm(), 1e-12);
  EXPECT_EQ(e.method, "planar_ransac");
}

// ---- rendered frames along the shipped drive ------------------------------------

struct DriveFixture {
  scenes::Scene scene;
  sim::Trajectory trajectory;
  std::unique_ptr<sim::RayCaster> caster;
};

const DriveFixture& Drive() {
  static const DriveFixture* fixture = [] {
    auto* f = new DriveFixture;
    f->scene = scenes::LoadScene(std::string(WS_SOURCE_DIR) + "/scenes/suite/drive_turn.gltf");
    f->trajectory = sim::LoadTrajectory(std::string(WS_SOURCE_DIR) + "/scenes/suite/drive_turn.traj.json");
    f->caster = std::make_unique<sim::RayCaster>(f->scene);
    return f;
  }();
  return *fixture;
}

struct SensorCase {
  const char* name;
  const char* mode;        // "" = none
  double max_step_m;       // per-frame translation error bound
  double max_step_deg;     // per-frame rotation error bound
  double max_chain_m;      // error of the chained motion over the run
  double max_chain_deg;
};

class EgoMotionOnDrive : public ::testing::TestWithParam<SensorCase> {};

// Renders frames [first, first + count) and runs the estimator (truth plane);
// checks each frame's planar and rigid motion and the chained motion.
void CheckRun(const SensorCase& c, int first, int count, const EgoMotionOptions& options, bool straight) {
  const DriveFixture& drive = Drive();
  nlohmann::json sensor_options = nlohmann::json::object();
  if (*c.mode) sensor_options["mode"] = c.mode;
  const std::unique_ptr<sensors::Sensor> sensor = sensors::MakeSensor(c.name, sensor_options);
  EgoMotionEstimator estimator(options);
  core::Rigid3d chained[2] = {core::Rigid3d::Identity(), core::Rigid3d::Identity()};
  core::Rigid3d first_pose, prev_pose;
  int motions = 0;
  for (int k = first; k < first + count; ++k) {
    const double t = drive.trajectory.FrameTime(k);
    sensors::CaptureContext context;
    context.caster = drive.caster.get();
    context.world_from_rig = drive.trajectory.WorldFromCamera(t);
    context.timestamp_s = t;
    context.frame_index = k;
    context.seed = 11;
    const core::Frame frame = sensor->Capture(context);
    GroundPlane plane;  // the truth's floor: world up in the camera, offset = camera height
    plane.normal_in_cam = context.world_from_rig.rotation().transpose() * Eigen::Vector3d::UnitY();
    plane.offset_m = context.world_from_rig.translation().y();
    const EgoMotionResult r = estimator.Process(MakeEgoMotionInput(frame, plane, options));
    if (k == first) {
      first_pose = prev_pose = context.world_from_rig;
      for (const auto& m : r.by_method) EXPECT_FALSE(m) << "no motion on the first frame";
      continue;
    }
    const core::Rigid3d truth = prev_pose.inverse() * context.world_from_rig;
    prev_pose = context.world_from_rig;
    for (int m : {1, 2}) {
      ASSERT_TRUE(r.by_method[m]) << c.name << " frame " << k << " method " << m;
      const core::Rigid3d est = FromEgoMotion(*r.by_method[m]);
      EXPECT_LT((est.translation() - truth.translation()).norm(), c.max_step_m) << c.name << " frame " << k << " m " << m;
      EXPECT_LT(AngleDeg(est, truth), c.max_step_deg) << c.name << " frame " << k << " m " << m;
      EXPECT_NEAR(r.by_method[m]->dt_s, 1.0 / drive.trajectory.fps, 1e-6);
      chained[m - 1] = chained[m - 1] * est;
    }
    if (straight) {
      // The seed's estimate on the straight run: forward motion along the
      // ground within 25%, little turn (it ignores lateral motion).
      ASSERT_TRUE(r.by_method[0]) << "seed method on frame " << k;
      const core::Rigid3d seed = FromEgoMotion(*r.by_method[0]);
      EXPECT_NEAR(seed.translation().norm(), truth.translation().norm(), 0.25 * truth.translation().norm()) << k;
      EXPECT_LT(AngleDeg(seed, truth), 0.5) << k;
    }
    ++motions;
  }
  const core::Rigid3d truth_all = first_pose.inverse() * prev_pose;
  for (int m = 0; m < 2; ++m) {
    EXPECT_LT((chained[m].translation() - truth_all.translation()).norm(), c.max_chain_m) << c.name;
    EXPECT_LT(AngleDeg(chained[m], truth_all), c.max_chain_deg) << c.name;
  }
  EXPECT_EQ(motions, count - 1);
}

TEST_P(EgoMotionOnDrive, StraightRunAndTurnMatchTheTrajectory) {
  const EgoMotionOptions options;
  CheckRun(GetParam(), 30, 6, options, true);    // t = 1.0 s: straight at 1 m/s (3.3 cm per frame)
  CheckRun(GetParam(), 135, 6, options, false);  // t = 4.5 s: in the 90 degree turn (~2.9 degrees per frame)
}

INSTANTIATE_TEST_SUITE_P(Sensors, EgoMotionOnDrive,
                         ::testing::Values(SensorCase{"ideal", "", 0.002, 0.05, 0.004, 0.1},
                                           SensorCase{"kinect_v1", "analytic", 0.003, 0.08, 0.006, 0.15},
                                           SensorCase{"bumblebee2", "analytic", 0.004, 0.1, 0.008, 0.2}),
                         [](const ::testing::TestParamInfo<SensorCase>& info) { return std::string(info.param.name); });

TEST(EgoMotionOnDrive, EveryFifthFrameChainsThroughTheMeasurements) {
  // The seed's schedule: LK every 5th frame, predictions in between; the
  // chained motion at each tracked frame is the measurement, so over 10
  // frames on the straight run it still matches the trajectory.
  const DriveFixture& drive = Drive();
  const std::unique_ptr<sensors::Sensor> sensor = sensors::MakeSensor("ideal", nlohmann::json::object());
  EgoMotionOptions options;
  options.track_every_n_frames = 5;
  EgoMotionEstimator estimator(options);
  core::Rigid3d chained = core::Rigid3d::Identity(), first_pose;
  for (int k = 20; k <= 30; ++k) {
    const double t = drive.trajectory.FrameTime(k);
    sensors::CaptureContext context;
    context.caster = drive.caster.get();
    context.world_from_rig = drive.trajectory.WorldFromCamera(t);
    context.timestamp_s = t;
    context.frame_index = k;
    const core::Frame frame = sensor->Capture(context);
    GroundPlane plane;
    plane.normal_in_cam = context.world_from_rig.rotation().transpose() * Eigen::Vector3d::UnitY();
    plane.offset_m = context.world_from_rig.translation().y();
    const EgoMotionResult r = estimator.Process(MakeEgoMotionInput(frame, plane, options));
    EXPECT_EQ(r.tracked, (k - 20) % 5 == 0) << k;
    if (k == 20) {
      first_pose = context.world_from_rig;
      continue;
    }
    ASSERT_TRUE(r.by_method[2]) << k;
    chained = chained * FromEgoMotion(*r.by_method[2]);
    if (r.tracked) {
      const core::Rigid3d truth = first_pose.inverse() * context.world_from_rig;
      EXPECT_LT((chained.translation() - truth.translation()).norm(), 0.003) << k;
      EXPECT_LT(AngleDeg(chained, truth), 0.1) << k;
    }
  }
}

TEST(EgoMotionEstimator, TimeGapRestartsWithoutMotion) {
  const DriveFixture& drive = Drive();
  const std::unique_ptr<sensors::Sensor> sensor = sensors::MakeSensor("ideal", nlohmann::json::object());
  EgoMotionOptions options;
  EgoMotionEstimator estimator(options);
  int n = 0;
  for (int k : {40, 41, 60}) {  // 60: a jump of 19 frames
    const double t = drive.trajectory.FrameTime(k);
    sensors::CaptureContext context;
    context.caster = drive.caster.get();
    context.world_from_rig = drive.trajectory.WorldFromCamera(t);
    context.timestamp_s = t;
    context.frame_index = k;
    const EgoMotionResult r = estimator.Process(MakeEgoMotionInput(sensor->Capture(context), std::nullopt, options));
    // No plane: the rigid estimate still works, the planar one and the seed's need the ground.
    EXPECT_EQ(r.by_method[1].has_value(), n == 1) << k;
    EXPECT_FALSE(r.by_method[2]);
    EXPECT_FALSE(r.by_method[0]);
    ++n;
  }
}

TEST(MakeEgoMotionInput, RefusesFramesWithoutDepthOrImage) {
  core::Frame frame;
  frame.depth_camera = core::PinholeCamera();
  frame.color_bgr = cv::Mat::zeros(480, 640, CV_8UC3);
  frame.color_camera = frame.depth_camera;
  EXPECT_THROW(MakeEgoMotionInput(frame, std::nullopt, EgoMotionOptions()), core::InputError);
  frame.depth_m = cv::Mat::zeros(240, 320, CV_32F);  // wrong grid
  EXPECT_THROW(MakeEgoMotionInput(frame, std::nullopt, EgoMotionOptions()), core::InputError);
  frame.depth_m = cv::Mat::zeros(480, 640, CV_32F);
  EXPECT_NO_THROW(MakeEgoMotionInput(frame, std::nullopt, EgoMotionOptions()));
  frame.color_bgr = cv::Mat();
  EXPECT_THROW(MakeEgoMotionInput(frame, std::nullopt, EgoMotionOptions()), core::InputError);
}

}  // namespace
}  // namespace wheelsight::detect
