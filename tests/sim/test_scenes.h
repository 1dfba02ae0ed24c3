// Small scenes built in code with exact answers (planes, boxes, a step), and
// camera poses from yaw/pitch/roll, for the sim tests.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "core/pose.h"
#include "scenes/scene.h"

namespace wheelsight::sim::testing {

inline double Deg(double degrees) { return degrees * M_PI / 180.0; }

// Adds a quad p0 p1 p2 p3 (in order around its edge) as two triangles, with
// uvs (0,0) (S,0) (S,S) (0,S) so textures can be sampled. Returns the mesh index.
inline int AddQuad(scenes::Scene* scene, const Eigen::Vector3f& p0, const Eigen::Vector3f& p1,
                   const Eigen::Vector3f& p2, const Eigen::Vector3f& p3, scenes::SemanticClass semantic,
                   int instance, int material = -1, float uv_scale = 1.0f, const std::string& name = "quad") {
  scenes::Mesh mesh;
  mesh.name = name;
  mesh.positions = {p0, p1, p2, p3};
  mesh.uvs = {Eigen::Vector2f(0, 0), Eigen::Vector2f(uv_scale, 0), Eigen::Vector2f(uv_scale, uv_scale),
              Eigen::Vector2f(0, uv_scale)};
  mesh.triangles = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(0, 2, 3)};
  mesh.semantic = semantic;
  mesh.instance = instance;
  mesh.material = material;
  scene->meshes.push_back(mesh);
  return static_cast<int>(scene->meshes.size()) - 1;
}

// A square plane of side 2 * half_size centred at `centre` with unit normal `normal`.
inline int AddPlane(scenes::Scene* scene, const Eigen::Vector3f& centre, const Eigen::Vector3f& normal,
                    float half_size, scenes::SemanticClass semantic, int instance, int material = -1) {
  const Eigen::Vector3f n = normal.normalized();
  const Eigen::Vector3f helper = std::abs(n.y()) < 0.9f ? Eigen::Vector3f::UnitY() : Eigen::Vector3f::UnitX();
  const Eigen::Vector3f a = n.cross(helper).normalized() * half_size;
  const Eigen::Vector3f b = n.cross(a).normalized() * half_size;
  return AddQuad(scene, centre - a - b, centre + a - b, centre + a + b, centre - a + b, semantic, instance, material);
}

// Horizontal rectangle at height y over [x0, x1] x [z0, z1].
inline int AddFloor(scenes::Scene* scene, float y, float x0, float x1, float z0, float z1,
                    scenes::SemanticClass semantic = scenes::SemanticClass::kFloor, int instance = 1) {
  return AddQuad(scene, Eigen::Vector3f(x0, y, z0), Eigen::Vector3f(x1, y, z0), Eigen::Vector3f(x1, y, z1),
                 Eigen::Vector3f(x0, y, z1), semantic, instance);
}

// Axis-aligned box (12 triangles, flat shaded).
inline int AddBox(scenes::Scene* scene, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi,
                  scenes::SemanticClass semantic, int instance, int material = -1) {
  scenes::Mesh mesh;
  mesh.name = "box";
  for (int i = 0; i < 8; ++i) {
    mesh.positions.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  }
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    mesh.triangles.emplace_back(f[0], f[1], f[2]);
    mesh.triangles.emplace_back(f[0], f[2], f[3]);
  }
  mesh.semantic = semantic;
  mesh.instance = instance;
  mesh.material = material;
  scene->meshes.push_back(mesh);
  return static_cast<int>(scene->meshes.size()) - 1;
}

// A drop-off: upper floor at y = 0 for z in [drop_z, 10], a vertical riser
// (wall class) down to y = -depth, and the lower floor beyond (z < drop_z).
// The hazard edge is the lip x in [-half_width, half_width] at z = drop_z.
inline scenes::Scene StepScene(float drop_z = -3.0f, float depth = 0.2f, float half_width = 1.0f) {
  scenes::Scene scene;
  AddFloor(&scene, 0.0f, -half_width, half_width, drop_z, 10.0f, scenes::SemanticClass::kFloor, 1);
  AddQuad(&scene, Eigen::Vector3f(-half_width, 0, drop_z), Eigen::Vector3f(half_width, 0, drop_z),
          Eigen::Vector3f(half_width, -depth, drop_z), Eigen::Vector3f(-half_width, -depth, drop_z),
          scenes::SemanticClass::kWall, 2);
  AddFloor(&scene, -depth, -half_width, half_width, drop_z - 20.0f, drop_z, scenes::SemanticClass::kFloor, 3);
  scenes::Hazard hazard;
  hazard.type = scenes::HazardType::kDropOff;
  hazard.id = 0;
  hazard.a = Eigen::Vector3d(-half_width, 0, drop_z);
  hazard.b = Eigen::Vector3d(half_width, 0, drop_z);
  hazard.depth_m = depth;
  scene.hazards.push_back(hazard);
  return scene;
}

// Camera pose in OpenCV axes: at `position`, yaw about +Y (0 looks toward
// -Z, positive turns left), then pitch (positive up) about the camera x axis,
// then roll (positive clockwise seen from behind) about the optical axis.
inline core::Rigid3d CameraPose(const Eigen::Vector3d& position, double yaw_deg = 0.0, double pitch_deg = 0.0,
                                double roll_deg = 0.0) {
  core::Rigid3d pose = core::Rigid3d::Identity();
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(Deg(yaw_deg), Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d pitch = Eigen::AngleAxisd(Deg(pitch_deg), Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d roll = Eigen::AngleAxisd(Deg(roll_deg), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.linear() = yaw * core::GltfFromOpenCvRotation() * pitch * roll;
  pose.translation() = position;
  return pose;
}

}  // namespace wheelsight::sim::testing
