// Scenes built in code for the Bumblebee2 tests: textured or white planes
// and boxes with exact geometry.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "core/pose.h"
#include "scenes/scene.h"

namespace wheelsight::sensors::testing {

// Random texture with features a few texels wide (deterministic).
inline scenes::Texture NoiseTexture(int size, uint64_t seed, double blur_sigma) {
  cv::Mat gray(size, size, CV_8U);
  cv::RNG rng(seed);
  rng.fill(gray, cv::RNG::UNIFORM, 30, 230);
  cv::GaussianBlur(gray, gray, cv::Size(0, 0), blur_sigma, blur_sigma, cv::BORDER_REFLECT);
  cv::normalize(gray, gray, 20, 235, cv::NORM_MINMAX);
  scenes::Texture t;
  cv::cvtColor(gray, t.rgb, cv::COLOR_GRAY2RGB);
  return t;
}

// Axis-aligned quad with corners a (uv 0,0), b (uv repeats,0), c (repeats,repeats), d.
inline scenes::Mesh Quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                         const Eigen::Vector3f& d, float repeats, scenes::SemanticClass cls, int instance,
                         int material) {
  scenes::Mesh m;
  m.name = "quad" + std::to_string(instance);
  m.positions = {a, b, c, d};
  m.uvs = {{0, 0}, {repeats, 0}, {repeats, repeats}, {0, repeats}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.semantic = cls;
  m.instance = instance;
  m.material = material;
  return m;
}

// Camera at (0, 1, 0) looking along world +z (OpenCV axes: x_cam = -x_world, y_cam = -y_world).
inline core::Rigid3d LookAlongZ(double height_m = 1.0) {
  core::Rigid3d pose = core::Rigid3d::Identity();
  Eigen::Matrix3d r;
  r << -1, 0, 0, 0, -1, 0, 0, 0, 1;
  pose.linear() = r;
  pose.translation() = Eigen::Vector3d(0, height_m, 0);
  return pose;
}

// A wall (plane z = distance) facing the camera, textured or plain white.
inline scenes::Scene WallScene(double distance_m, bool textured, double half_size_m = 4.0) {
  scenes::Scene scene;
  scenes::Material mat;
  mat.name = textured ? "noise" : "white";
  if (textured) {
    scene.textures.push_back(NoiseTexture(512, 7, 1.5));
    mat.texture = 0;
  }
  scene.materials.push_back(mat);
  const float z = static_cast<float>(distance_m), h = static_cast<float>(half_size_m);
  // One texture repeat per 2 m: texels of ~4 mm, features ~1-2 cm.
  scene.meshes.push_back(Quad({-h, 1 - h, z}, {h, 1 - h, z}, {h, 1 + h, z}, {-h, 1 + h, z}, h, scenes::SemanticClass::kWall, 1, 0));
  return scene;
}

// Adds an axis-aligned textured box [min, max].
inline void AddBox(scenes::Scene* scene, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, int instance, int material) {
  const Eigen::Vector3f p[8] = {{lo.x(), lo.y(), lo.z()}, {hi.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), lo.z()},
                                {lo.x(), hi.y(), lo.z()}, {lo.x(), lo.y(), hi.z()}, {hi.x(), lo.y(), hi.z()},
                                {hi.x(), hi.y(), hi.z()}, {lo.x(), hi.y(), hi.z()}};
  const int faces[6][4] = {{0, 1, 2, 3}, {5, 4, 7, 6}, {4, 0, 3, 7}, {1, 5, 6, 2}, {3, 2, 6, 7}, {4, 5, 1, 0}};
  for (const auto& f : faces) {
    scene->meshes.push_back(Quad(p[f[0]], p[f[1]], p[f[2]], p[f[3]], 1.0f, scenes::SemanticClass::kObstacle, instance, material));
  }
}

// A corridor of white (untextured) walls, floor and ceiling, 2 m wide, 2.5 m high.
inline scenes::Scene WhiteCorridor() {
  scenes::Scene scene;
  scenes::Material white;
  white.name = "white";
  scene.materials.push_back(white);
  const float w = 1.0f, len = 12.0f, top = 2.5f;
  using V = Eigen::Vector3f;
  scene.meshes.push_back(Quad(V(-w, 0, 0), V(-w, 0, len), V(-w, top, len), V(-w, top, 0), 1, scenes::SemanticClass::kWall, 1, 0));
  scene.meshes.push_back(Quad(V(w, 0, len), V(w, 0, 0), V(w, top, 0), V(w, top, len), 1, scenes::SemanticClass::kWall, 2, 0));
  scene.meshes.push_back(Quad(V(-w, 0, len), V(w, 0, len), V(w, top, len), V(-w, top, len), 1, scenes::SemanticClass::kWall, 3, 0));
  scene.meshes.push_back(Quad(V(-w, 0, 0), V(w, 0, 0), V(w, 0, len), V(-w, 0, len), 1, scenes::SemanticClass::kFloor, 4, 0));
  scene.meshes.push_back(Quad(V(-w, top, len), V(w, top, len), V(w, top, 0), V(-w, top, 0), 1, scenes::SemanticClass::kCeiling, 5, 0));
  return scene;
}

}  // namespace wheelsight::sensors::testing
