// Exact per-frame truth from the ray-caster: see sim/ground_truth.h for the
// definitions and the gt.json schema.
#include "sim/ground_truth.h"

#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <tuple>

#include "core/check.h"
#include "core/file_io.h"
#include "core/image_io.h"

namespace wheelsight::sim {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;
// Samples lie on geometry (a lip, a riser's foot): the visibility test stops
// this far short of them, towards the camera.
constexpr double kHazardSampleBackoffM = 0.01;

nlohmann::json Vec(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

// Sutherland-Hodgman: the part of a convex polygon with sign * q[axis] <= limit.
std::vector<Eigen::Vector3d> ClipPolygon(const std::vector<Eigen::Vector3d>& polygon, int axis, double sign,
                                         double limit) {
  std::vector<Eigen::Vector3d> out;
  const size_t n = polygon.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = polygon[i];
    const Eigen::Vector3d& q = polygon[(i + 1) % n];
    const double dp = sign * p[axis] - limit, dq = sign * q[axis] - limit;
    if (dp <= 0.0) out.push_back(p);
    if ((dp < 0.0 && dq > 0.0) || (dp > 0.0 && dq < 0.0)) {
      Eigen::Vector3d x = p + dp / (dp - dq) * (q - p);
      x[axis] = sign * limit;  // exactly on the plane
      out.push_back(x);
    }
  }
  return out;
}

double HorizontalDistanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double length2 = ab.squaredNorm();
  const double s = length2 > 0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
  return (a + s * ab - p).norm();
}

// Largest |x/z| and |y/z| any pixel of the image sees (its border,
// undistorted), so points far outside the field of view are refused before
// a distortion polynomial can fold them back into the image.
Eigen::Vector2d NormalizedExtent(const core::PinholeCamera& camera) {
  Eigen::Vector2d extent = Eigen::Vector2d::Zero();
  auto add = [&](double u, double v) { extent = extent.cwiseMax(camera.Unproject(u, v).head<2>().cwiseAbs()); };
  for (int u = 0; u < camera.width; ++u) {
    add(u - 0.5, -0.5);
    add(u - 0.5, camera.height - 0.5);
  }
  for (int v = 0; v < camera.height; ++v) {
    add(-0.5, v - 0.5);
    add(camera.width - 0.5, v - 0.5);
  }
  add(camera.width - 0.5, camera.height - 0.5);
  return extent;
}

double MaxRampSlopeDeg(const scenes::Scene& scene) {
  double slope = 0.0;
  for (const scenes::Hazard& hazard : scene.hazards)
    if (hazard.type == scenes::HazardType::kRamp) slope = std::max(slope, std::abs(hazard.slope_deg));
  return slope;
}

nlohmann::json HazardJson(const VisibleHazard& visible) {
  const scenes::Hazard& hazard = *visible.hazard;
  nlohmann::json j;
  j["type"] = scenes::HazardTypeName(visible.type);
  j["id"] = hazard.id;
  j["segment_world"] = nlohmann::json::array({Vec(visible.a_in_world), Vec(visible.b_in_world)});
  j["segment_floor"] = nlohmann::json::array({Vec(visible.a_in_floor), Vec(visible.b_in_floor)});
  j["a_in_floor"] = Vec(visible.a_in_floor);
  j["b_in_floor"] = Vec(visible.b_in_floor);
  j["distance_m"] = visible.distance_m;
  j["visible_fraction"] = visible.visible_fraction;
  if (visible.derived_from_stairs_down) j["derived_from"] = "stairs_down";
  switch (hazard.type) {
    case scenes::HazardType::kDropOff:
      j["depth_m"] = hazard.depth_m;
      break;
    case scenes::HazardType::kStairsUp:
    case scenes::HazardType::kStairsDown:
      j["steps"] = hazard.steps;
      j["rise_m"] = hazard.rise_m;
      j["run_m"] = hazard.run_m;
      if (visible.derived_from_stairs_down) j["depth_m"] = hazard.steps * hazard.rise_m;
      break;
    case scenes::HazardType::kDoorOpen:
    case scenes::HazardType::kDoorClosed:
      j["height_m"] = hazard.height_m;
      j["width_m"] = (hazard.b - hazard.a).norm();
      break;
    case scenes::HazardType::kRamp:
      j["slope_deg"] = hazard.slope_deg;
      break;
  }
  return j;
}

}  // namespace

core::Rigid3d FloorFromWorld(const core::Rigid3d& world_from_cam, double floor_height_m) {
  const Eigen::Matrix3d r = world_from_cam.linear();
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d ahead(r(0, 2), 0.0, r(2, 2));            // optical axis, horizontal part
  if (ahead.norm() < 1e-9) ahead = Eigen::Vector3d(-r(0, 1), 0.0, -r(2, 1));  // looking straight down: image up
  ahead.normalize();
  const Eigen::Vector3d right = ahead.cross(up);
  const Eigen::Vector3d centre = world_from_cam.translation();
  const Eigen::Vector3d origin(centre.x(), floor_height_m, centre.z());
  core::Rigid3d floor_from_world = core::Rigid3d::Identity();
  floor_from_world.linear().row(0) = right.transpose();
  floor_from_world.linear().row(1) = up.transpose();
  floor_from_world.linear().row(2) = ahead.transpose();
  floor_from_world.translation() = -(floor_from_world.linear() * origin);
  return floor_from_world;
}

double FloorHeightAt(const RayCaster& caster, double x_m, double z_m, double y_probe_m) {
  const scenes::Scene& scene = caster.scene();
  Ray ray{Eigen::Vector3f(static_cast<float>(x_m), static_cast<float>(y_probe_m), static_cast<float>(z_m)),
          Eigen::Vector3f(0, -1, 0)};
  std::vector<RayHit> hits;
  for (int attempt = 0; attempt < 256; ++attempt) {  // step past obstacles on the floor
    caster.Intersect({ray}, &hits, /*skip_transparent=*/false);
    const RayHit& hit = hits[0];
    if (!hit.hit()) return 0.0;
    const scenes::SemanticClass semantic = scene.meshes[hit.mesh].semantic;
    if (semantic == scenes::SemanticClass::kFloor || semantic == scenes::SemanticClass::kRamp) {
      return y_probe_m - hit.t;
    }
    ray.t_near = hit.t + 1e-4f;
  }
  return 0.0;
}

RenderOptions GroundTruthRenderOptions() {
  RenderOptions render_options;
  render_options.skip_transparent = false;  // glass is seen (class 9)
  render_options.compute_color = false;
  render_options.lights.clear();
  render_options.buffers = kGroundTruthBuffers;
  return render_options;
}

bool RenderServesGroundTruth(const RenderOptions& options) {
  const RenderOptions truth = GroundTruthRenderOptions();
  return options.skip_transparent == truth.skip_transparent && options.max_distance_m == truth.max_distance_m &&
         (options.buffers & kGroundTruthBuffers) == kGroundTruthBuffers;
}

FrameTruth ComputeGroundTruth(const RayCaster& caster, const core::PinholeCamera& camera,
                              const core::Rigid3d& world_from_cam, double floor_height_m, double timestamp_s,
                              const GroundTruthOptions& options) {
  WS_CHECK(options.hazard_samples > 0, "hazard_samples must be positive");
  const RenderBuffers buffers = caster.Render(camera, world_from_cam, GroundTruthRenderOptions());
  return ComputeGroundTruth(caster, camera, world_from_cam, floor_height_m, timestamp_s, options, buffers);
}

FrameTruth ComputeGroundTruth(const RayCaster& caster, const core::PinholeCamera& camera,
                              const core::Rigid3d& world_from_cam, double floor_height_m, double timestamp_s,
                              const GroundTruthOptions& options, const RenderBuffers& buffers) {
  WS_CHECK(options.hazard_samples > 0, "hazard_samples must be positive");
  auto check_buffer = [&](const cv::Mat& mat, int type, const char* name) {
    if (mat.rows != camera.height || mat.cols != camera.width || mat.type() != type) {
      throw std::logic_error(std::string("ComputeGroundTruth: the given render's ") + name +
                             " is missing or not on the camera's grid (" + std::to_string(camera.width) + "x" +
                             std::to_string(camera.height) + ")");
    }
  };
  check_buffer(buffers.depth_m, CV_32F, "depth_m");
  check_buffer(buffers.point_in_world, CV_32FC3, "point_in_world");
  check_buffer(buffers.normal_in_world, CV_32FC3, "normal_in_world");
  check_buffer(buffers.class_id, CV_8U, "class_id");
  check_buffer(buffers.instance_id, CV_16U, "instance_id");
  check_buffer(buffers.mesh_id, CV_32S, "mesh_id");
  const scenes::Scene& scene = caster.scene();
  FrameTruth truth;
  truth.timestamp_s = timestamp_s;
  truth.world_from_cam = world_from_cam;
  truth.floor_height_m = floor_height_m;
  truth.depth_m = buffers.depth_m;
  truth.class_id = buffers.class_id;
  truth.instance_id = buffers.instance_id;

  // Camera height, pitch, roll and the floor plane in the camera frame.
  const Eigen::Matrix3d r = world_from_cam.linear();
  const Eigen::Vector3d centre = world_from_cam.translation();
  truth.camera_height_m = centre.y() - floor_height_m;
  truth.pitch_deg = std::asin(std::clamp(r(1, 2), -1.0, 1.0)) * kDegPerRad;
  truth.roll_deg = std::atan2(-r(1, 0), -r(1, 1)) * kDegPerRad;
  truth.floor_normal_in_cam = r.row(1).transpose();  // R^T * (0, 1, 0)
  truth.floor_offset_m = truth.camera_height_m;

  // Ground mask.
  const double cos_floor = std::cos(options.ground_normal_tolerance_deg / kDegPerRad);
  const double cos_ramp =
      std::cos(std::min(90.0, MaxRampSlopeDeg(scene) + options.ground_normal_tolerance_deg) / kDegPerRad);
  auto walkable_normal = [&](uint8_t class_id, float normal_y) {
    if (class_id == static_cast<uint8_t>(scenes::SemanticClass::kFloor)) return normal_y >= cos_floor;
    if (class_id == static_cast<uint8_t>(scenes::SemanticClass::kRamp)) return normal_y >= cos_ramp;
    return false;
  };
  truth.ground_mask = cv::Mat::zeros(camera.height, camera.width, CV_8U);
  for (int v = 0; v < camera.height; ++v) {
    const uint8_t* cls = buffers.class_id.ptr<uint8_t>(v);
    const cv::Vec3f* point = buffers.point_in_world.ptr<cv::Vec3f>(v);
    const cv::Vec3f* normal = buffers.normal_in_world.ptr<cv::Vec3f>(v);
    uint8_t* ground = truth.ground_mask.ptr<uint8_t>(v);
    for (int u = 0; u < camera.width; ++u) {
      if (!walkable_normal(cls[u], normal[u][1])) continue;
      if (std::abs(point[u][1] - floor_height_m) <= options.ground_height_tolerance_m) ground[u] = 255;
    }
  }

  // Hazards.
  const core::Rigid3d floor_from_world = FloorFromWorld(world_from_cam, floor_height_m);
  const core::Rigid3d cam_from_world = world_from_cam.inverse();
  const Eigen::Vector2d extent = NormalizedExtent(camera) * 1.001;
  const int samples = options.hazard_samples;
  std::vector<Eigen::Vector3f> from, to;
  std::vector<int> owner;  // hazard index of each visibility query
  std::vector<int> candidates(scene.hazards.size(), 0);
  for (size_t h = 0; h < scene.hazards.size(); ++h) {
    const scenes::Hazard& hazard = scene.hazards[h];
    for (int i = 0; i < samples; ++i) {
      const Eigen::Vector3d p = hazard.a + (i + 0.5) / samples * (hazard.b - hazard.a);
      const Eigen::Vector3d p_cam = cam_from_world * p;
      if (!(p_cam.z() > 1e-6) || p_cam.z() < options.range_min_m || p_cam.z() > options.range_max_m) continue;
      if (std::abs(p_cam.x() / p_cam.z()) > extent.x() || std::abs(p_cam.y() / p_cam.z()) > extent.y()) continue;
      if (!camera.InImage(camera.Project(p_cam))) continue;
      const Eigen::Vector3d towards_camera = centre - p;
      const double length = towards_camera.norm();
      const Eigen::Vector3d end = length > kHazardSampleBackoffM ? p + kHazardSampleBackoffM / length * towards_camera : p;
      from.push_back(centre.cast<float>());
      to.push_back(end.cast<float>());
      owner.push_back(static_cast<int>(h));
    }
  }
  const std::vector<uint8_t> visible = caster.Visible(from, to, /*skip_transparent=*/true);
  std::vector<int> visible_samples(scene.hazards.size(), 0);
  for (size_t q = 0; q < visible.size(); ++q) visible_samples[owner[q]] += visible[q];

  const Eigen::Vector2d camera_floor_point(centre.x(), centre.z());
  for (size_t h = 0; h < scene.hazards.size(); ++h) {
    const scenes::Hazard& hazard = scene.hazards[h];
    VisibleHazard entry;
    entry.hazard = &hazard;
    entry.type = hazard.type;
    entry.a_in_world = hazard.a;
    entry.b_in_world = hazard.b;
    entry.a_in_floor = floor_from_world * hazard.a;
    entry.b_in_floor = floor_from_world * hazard.b;
    entry.distance_m = HorizontalDistanceToSegment(camera_floor_point, Eigen::Vector2d(hazard.a.x(), hazard.a.z()),
                                                   Eigen::Vector2d(hazard.b.x(), hazard.b.z()));
    entry.visible_fraction = static_cast<double>(visible_samples[h]) / samples;
    const bool is_visible = entry.visible_fraction >= options.hazard_visible_fraction &&
                            entry.distance_m <= options.hazard_max_distance_m;
    std::vector<VisibleHazard> entries = {entry};
    if (hazard.type == scenes::HazardType::kStairsDown) {
      VisibleHazard drop = entry;
      drop.type = scenes::HazardType::kDropOff;
      drop.derived_from_stairs_down = true;
      entries.push_back(drop);
    }
    for (const VisibleHazard& e : entries) {
      truth.all_hazards.push_back(e);
      if (is_visible) truth.hazards.push_back(e);
    }
  }

  // Nearest obstacle in the drive corridor (pixel order; ties keep the first).
  for (int v = 0; v < camera.height; ++v) {
    const int32_t* mesh = buffers.mesh_id.ptr<int32_t>(v);
    const uint8_t* cls = buffers.class_id.ptr<uint8_t>(v);
    const cv::Vec3f* point = buffers.point_in_world.ptr<cv::Vec3f>(v);
    const cv::Vec3f* normal = buffers.normal_in_world.ptr<cv::Vec3f>(v);
    for (int u = 0; u < camera.width; ++u) {
      if (mesh[u] < 0) continue;
      const double height = point[u][1] - floor_height_m;
      if (height <= options.obstacle_min_height_m || height >= options.obstacle_max_height_m) continue;
      if (walkable_normal(cls[u], normal[u][1])) continue;
      const Eigen::Vector3d q = floor_from_world * Eigen::Vector3d(point[u][0], point[u][1], point[u][2]);
      if (std::abs(q.x()) > options.corridor_half_width_m || q.z() <= 0.0 || q.z() > options.corridor_length_m) continue;
      if (!truth.nearest_obstacle_m || q.z() < *truth.nearest_obstacle_m) {
        truth.nearest_obstacle_m = q.z();
        truth.nearest_obstacle_in_floor = q;
      }
    }
  }

  // The same over the whole scene, in view or not: every triangle that is
  // not walkable (its normal turned towards the camera, as the render's)
  // clipped to the corridor box; the least z of the clipped polygons' points
  // (vertices and centroid) that are exposed: the horizontal segment from the
  // point (5 mm inside its polygon, moved 2 mm towards the segment's end) to
  // the vertical through the camera's floor point at the same height is
  // unobstructed. That drops faces hidden inside
  // or against other solids (a ramp's back face against its landing, the
  // landing's front face behind the ramp), which the chair can never reach;
  // an obstructed point lies behind something nearer in the corridor anyway.
  const double half = options.corridor_half_width_m, length = options.corridor_length_m;
  const double h0 = options.obstacle_min_height_m, h1 = options.obstacle_max_height_m;
  const core::Rigid3d world_from_floor = floor_from_world.inverse();
  std::vector<Eigen::Vector3d> candidates_in_floor;
  std::vector<Eigen::Vector3f> exposed_from, exposed_to;
  for (const scenes::Mesh& mesh : scene.meshes) {
    const uint8_t cls = static_cast<uint8_t>(mesh.semantic);
    for (const Eigen::Vector3i& tri : mesh.triangles) {
      const Eigen::Vector3d a = mesh.positions[tri[0]].cast<double>(), b = mesh.positions[tri[1]].cast<double>(),
                            c = mesh.positions[tri[2]].cast<double>();
      Eigen::Vector3d n = (b - a).cross(c - a);
      if (!(n.norm() > 0.0)) continue;
      n.normalize();
      if (n.dot(centre - a) < 0.0) n = -n;
      if (walkable_normal(cls, static_cast<float>(n.y()))) continue;
      std::vector<Eigen::Vector3d> polygon = {floor_from_world * a, floor_from_world * b, floor_from_world * c};
      // (axis, sign, limit): keep sign * q[axis] <= limit; y is the height above the floor.
      const std::array<std::tuple<int, double, double>, 6> planes = {{{0, 1.0, half},
                                                                      {0, -1.0, half},
                                                                      {2, -1.0, 0.0},
                                                                      {2, 1.0, length},
                                                                      {1, -1.0, -h0},
                                                                      {1, 1.0, h1}}};
      for (const auto& [axis, sign, limit] : planes) {
        polygon = ClipPolygon(polygon, axis, sign, limit);
        if (polygon.empty()) break;
      }
      if (polygon.empty()) continue;
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& q : polygon) centroid += q / static_cast<double>(polygon.size());
      polygon.push_back(centroid);
      for (const Eigen::Vector3d& q : polygon) {
        // Tested 5 mm inside the polygon: a hidden face's edge on another solid's
        // surface (the landing's front edge on the ramp's top) is not exposed.
        const Eigen::Vector3d inward = centroid - q;
        const double inset = std::min(0.005, inward.norm());
        const Eigen::Vector3d probe = inset > 0.0 ? q + inset / inward.norm() * inward : q;
        const Eigen::Vector3d target(0.0, probe.y(), 0.0);
        const Eigen::Vector3d towards = target - probe;
        const double gap = towards.norm();
        const Eigen::Vector3d from = gap > 0.002 ? probe + 0.002 / gap * towards : probe;
        candidates_in_floor.push_back(q);
        exposed_from.push_back((world_from_floor * from).cast<float>());
        exposed_to.push_back((world_from_floor * target).cast<float>());
      }
    }
  }
  const std::vector<uint8_t> exposed = caster.Visible(exposed_from, exposed_to, /*skip_transparent=*/false);
  for (size_t i = 0; i < candidates_in_floor.size(); ++i) {
    const Eigen::Vector3d& q = candidates_in_floor[i];
    if (!exposed[i]) continue;
    if (!truth.nearest_obstacle_all_m || q.z() < *truth.nearest_obstacle_all_m) {
      truth.nearest_obstacle_all_m = q.z();
      truth.nearest_obstacle_all_in_floor = q;
    }
  }
  return truth;
}

nlohmann::json FrameTruth::ToJson() const {
  nlohmann::json j;
  j["timestamp"] = timestamp_s;
  Eigen::Quaterniond q(world_from_cam.rotation());
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  j["world_from_cam"] = {{"translation", Vec(world_from_cam.translation())},
                         {"quaternion_xyzw", nlohmann::json::array({q.x(), q.y(), q.z(), q.w()})}};
  j["floor_height_m"] = floor_height_m;
  j["camera"] = {{"height_m", camera_height_m}, {"pitch_deg", pitch_deg}, {"roll_deg", roll_deg}};
  j["floor_plane_in_cam"] = {{"normal", Vec(floor_normal_in_cam)}, {"offset_m", floor_offset_m}};
  j["hazards"] = nlohmann::json::array();
  for (const VisibleHazard& h : hazards) j["hazards"].push_back(HazardJson(h));
  j["all_hazards"] = nlohmann::json::array();
  for (const VisibleHazard& h : all_hazards) j["all_hazards"].push_back(HazardJson(h));
  if (nearest_obstacle_m) {
    j["nearest_obstacle"] = {{"distance_m", *nearest_obstacle_m}, {"point_in_floor", Vec(*nearest_obstacle_in_floor)}};
  } else {
    j["nearest_obstacle"] = nullptr;
  }
  // Flat copies of the same figures, as eval/ground_truth_reader.h reads them.
  j["camera_height_m"] = camera_height_m;
  j["pitch_deg"] = pitch_deg;
  j["roll_deg"] = roll_deg;
  j["floor_normal_in_cam"] = Vec(floor_normal_in_cam);
  j["floor_offset_m"] = floor_offset_m;
  j["nearest_obstacle_m"] = nearest_obstacle_m ? nlohmann::json(*nearest_obstacle_m) : nlohmann::json(nullptr);
  j["nearest_obstacle_in_floor"] =
      nearest_obstacle_in_floor ? Vec(*nearest_obstacle_in_floor) : nlohmann::json(nullptr);
  j["nearest_obstacle_all_m"] =
      nearest_obstacle_all_m ? nlohmann::json(*nearest_obstacle_all_m) : nlohmann::json(nullptr);
  j["nearest_obstacle_all_in_floor"] =
      nearest_obstacle_all_in_floor ? Vec(*nearest_obstacle_all_in_floor) : nlohmann::json(nullptr);
  return j;
}

EncodedTruth EncodeGroundTruth(const FrameTruth& truth, int png_compression) {
  // TUM depth: 5000 units per metre; depths beyond 65535 / 5000 = 13.1 m do
  // not fit and are written as 0 (no reading); depth.pfm keeps them exactly.
  cv::Mat depth16(truth.depth_m.size(), CV_16U);
  for (int v = 0; v < truth.depth_m.rows; ++v) {
    const float* d = truth.depth_m.ptr<float>(v);
    uint16_t* out = depth16.ptr<uint16_t>(v);
    for (int u = 0; u < truth.depth_m.cols; ++u) {
      const double units = std::round(static_cast<double>(d[u]) * 5000.0);
      out[u] = units > 0 && units <= 65535 ? static_cast<uint16_t>(units) : 0;
    }
  }
  const std::pair<const char*, const cv::Mat*> images[] = {{"depth.png", &depth16},
                                                           {"depth.pfm", &truth.depth_m},
                                                           {"class.png", &truth.class_id},
                                                           {"instance.png", &truth.instance_id},
                                                           {"ground.png", &truth.ground_mask}};
  EncodedTruth out;
  out.files.resize(std::size(images));
  // Five independent files, encoded concurrently (PNG encoding is single-threaded).
  tbb::parallel_for(size_t{0}, std::size(images), [&](size_t k) {
    out.files[k] = {images[k].first, core::EncodeImage(images[k].first, *images[k].second, png_compression)};
  });
  out.json_text = truth.ToJson().dump(1) + "\n";
  return out;
}

void WriteEncodedGroundTruth(const std::string& dir, const EncodedTruth& truth) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) core::ThrowInputError(dir, "cannot create folder: " + error.message());
  const std::filesystem::path folder(dir);
  for (const auto& [name, bytes] : truth.files) core::WriteBytesAtomic((folder / name).string(), bytes);
  core::WriteTextFileAtomic((folder / "gt.json").string(), truth.json_text);
}

void WriteGroundTruth(const std::string& dir, const FrameTruth& truth, int png_compression) {
  WriteEncodedGroundTruth(dir, EncodeGroundTruth(truth, png_compression));
}

}  // namespace wheelsight::sim
