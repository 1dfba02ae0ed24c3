// Internal to scenes/: the pieces procedural scenes are assembled from
// (scene_builder.cc, random_scene.cc): number tidying, planar UVs, the
// wheelchair path builder, surface styles and the Assembler that turns
// objects into glTF nodes with classes, instances and hazards. Not part of
// the public API (scene_builder.h is).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/check.h"
#include "scenes/procedural_texture.h"
#include "scenes/scene_builder.h"

namespace wheelsight::scenes::assembly {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = kPi / 180.0;

// Thickness of walls, floor and ceiling slabs (m). Thin boxes, closed.
inline constexpr double kWallT = 0.10;
inline constexpr double kSlabT = 0.10;
// The chair's base starts at the origin with a wall this far behind it (m).
inline constexpr double kBackWallZ = 1.0;

// Rounds to 1e-9 so JSON numbers print short (0.45, not 0.45000000000000001).
inline double Tidy9(double v) {
  const double r = std::round(v * 1e9) / 1e9;
  return r == 0.0 ? 0.0 : r;  // no "-0.0"
}
inline double Tidy6(double v) {
  const double r = std::round(v * 1e6) / 1e6;
  return r == 0.0 ? 0.0 : r;
}

inline std::string FormatNumber(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

// ------------------------------------------------------------------ geometry

inline Eigen::Vector2d PlanarUv(const Eigen::Vector3d& p_local, const Eigen::Vector3d& n_local,
                         const Eigen::Vector2d& repeat) {
  const Eigen::Vector3d a = n_local.cwiseAbs();
  Eigen::Vector2d uv;
  if (a.y() >= a.x() && a.y() >= a.z()) {
    uv = {p_local.x(), p_local.z()};
  } else if (a.x() >= a.z()) {
    uv = {p_local.z(), -p_local.y()};
  } else {
    uv = {p_local.x(), -p_local.y()};
  }
  return {uv.x() / repeat.x(), uv.y() / repeat.y()};
}

inline void AppendPolygon(const std::vector<Eigen::Vector3d>& local, const Eigen::Vector3d& n_local,
                   const Eigen::Vector2d& repeat, const Eigen::Isometry3d& world_from_local, MeshData* mesh) {
  const uint32_t base = static_cast<uint32_t>(mesh->positions.size());
  const Eigen::Vector3d n_world = (world_from_local.linear() * n_local).normalized();
  for (const Eigen::Vector3d& p : local) {
    mesh->positions.push_back((world_from_local * p).cast<float>());
    mesh->normals.push_back(n_world.cast<float>());
    mesh->uvs.push_back(PlanarUv(p, n_local, repeat).cast<float>());
  }
  for (size_t k = 1; k + 1 < local.size(); ++k) {
    mesh->indices.push_back(base);
    mesh->indices.push_back(base + static_cast<uint32_t>(k));
    mesh->indices.push_back(base + static_cast<uint32_t>(k + 1));
  }
}

// ------------------------------------------------------------------ trajectories

// Builds keyframes of a wheelchair driving straights and circular arcs at a
// constant speed (arcs sampled every <= 5 degrees; the chord error for a 1 m
// radius is < 1 mm).
class PathBuilder {
 public:
  explicit PathBuilder(double speed_mps) : speed_mps_(speed_mps) { Emit(); }
  // Starts at (x, z) with heading yaw_deg (0 = toward -Z, positive = left).
  PathBuilder(double speed_mps, double x, double z, double yaw_deg)
      : speed_mps_(speed_mps), x_(x), z_(z), yaw_(yaw_deg * kDegToRad) {
    Emit();
  }

  void Straight(double distance_m) {
    WS_CHECK(distance_m > 0.0, "straight of " << distance_m << " m");
    x_ += -std::sin(yaw_) * distance_m;
    z_ += -std::cos(yaw_) * distance_m;
    t_ += distance_m / speed_mps_;
    Emit();
  }
  // Turns by angle_deg (positive = left, counter-clockwise from above) on a
  // circle of radius_m.
  void Arc(double radius_m, double angle_deg) {
    WS_CHECK(radius_m > 0.0 && angle_deg != 0.0, "arc r=" << radius_m << " angle=" << angle_deg);
    const double s = angle_deg > 0.0 ? 1.0 : -1.0;
    const double cx = x_ + s * radius_m * LeftX(yaw_), cz = z_ + s * radius_m * LeftZ(yaw_);
    const double total = angle_deg * kDegToRad;
    const int steps = std::max(1, static_cast<int>(std::ceil(std::abs(angle_deg) / 5.0)));
    const double yaw0 = yaw_;
    for (int k = 1; k <= steps; ++k) {
      yaw_ = yaw0 + total * k / steps;
      x_ = cx - s * radius_m * LeftX(yaw_);
      z_ = cz - s * radius_m * LeftZ(yaw_);
      t_ += radius_m * std::abs(total) / steps / speed_mps_;
      Emit();
    }
  }
  void Hold(double seconds) {
    if (seconds <= 0.0) return;
    t_ += seconds;
    Emit();
  }
  // Turns on the spot by angle_deg (positive = left) at rate_deg_s, keyed
  // every <= 5 degrees.
  void Spin(double angle_deg, double rate_deg_s) {
    WS_CHECK(angle_deg != 0.0 && rate_deg_s > 0.0, "spin " << angle_deg << " deg at " << rate_deg_s << " deg/s");
    const int steps = std::max(1, static_cast<int>(std::ceil(std::abs(angle_deg) / 5.0)));
    const double yaw0 = yaw_;
    for (int k = 1; k <= steps; ++k) {
      yaw_ = yaw0 + angle_deg * kDegToRad * k / steps;
      t_ += std::abs(angle_deg) / steps / rate_deg_s;
      Emit();
    }
  }
  // Drives backwards (opposite to the heading) by distance_m.
  void Reverse(double distance_m) {
    WS_CHECK(distance_m > 0.0, "reverse of " << distance_m << " m");
    x_ += std::sin(yaw_) * distance_m;
    z_ += std::cos(yaw_) * distance_m;
    t_ += distance_m / speed_mps_;
    Emit();
  }
  double x() const { return x_; }
  double z() const { return z_; }
  double yaw_deg() const { return yaw_ / kDegToRad; }
  double t() const { return t_; }
  nlohmann::json Path() const { return path_; }

 private:
  // The chair's left (yaw + 90 deg) in world x, z: heading is (-sin yaw, -cos yaw).
  static double LeftX(double yaw) { return -std::cos(yaw); }
  static double LeftZ(double yaw) { return std::sin(yaw); }
  void Emit() {
    path_.push_back({{"t", Tidy6(t_)}, {"x", Tidy6(x_)}, {"z", Tidy6(z_)}, {"yaw_deg", Tidy6(yaw_ / kDegToRad)}});
  }

  double speed_mps_;
  double x_ = 0.0, z_ = 0.0, yaw_ = 0.0, t_ = 0.0;
  nlohmann::json path_ = nlohmann::json::array();
};

// ------------------------------------------------------------------ assembly

enum class Surface {
  kFloor, kLowerFloor, kWall, kCeiling, kStairs, kDoorLeaf, kDoorFrame, kRamp,
  kTableTop, kMetal, kFabric, kBin, kCardboard, kPoster,
};

struct SurfaceStyle {
  const char* name;
  bool textured;
  TextureKind kind;
  Eigen::Vector4f factor;  // linear RGBA
  double repeat_m;         // metres per texture repeat
  float roughness;
};

inline SurfaceStyle StyleOf(Surface s, bool untextured_walls) {
  using V = Eigen::Vector4f;
  switch (s) {
    case Surface::kFloor: return {"floor_tiles", true, TextureKind::kFloorTiles, V(1, 1, 1, 1), 1.2, 0.7f};
    case Surface::kLowerFloor: return {"lower_floor_concrete", true, TextureKind::kConcrete, V(0.8f, 0.82f, 0.9f, 1), 2.0, 0.9f};
    case Surface::kWall:
      if (untextured_walls) return {"wall_white", false, TextureKind::kPlaster, V(0.85f, 0.85f, 0.85f, 1), 1.0, 0.9f};
      return {"wall_plaster", true, TextureKind::kPlaster, V(1, 1, 1, 1), 1.0, 0.9f};
    case Surface::kCeiling:
      if (untextured_walls) return {"ceiling_white", false, TextureKind::kCeiling, V(0.9f, 0.9f, 0.9f, 1), 1.2, 0.9f};
      return {"ceiling_tiles", true, TextureKind::kCeiling, V(1, 1, 1, 1), 1.2, 0.9f};
    case Surface::kStairs: return {"stairs_concrete", true, TextureKind::kConcrete, V(1, 1, 1, 1), 1.0, 0.9f};
    case Surface::kDoorLeaf: return {"door_wood", true, TextureKind::kWood, V(1, 1, 1, 1), 1.0, 0.6f};
    case Surface::kDoorFrame: return {"door_frame_paint", true, TextureKind::kPaint, V(1, 1, 1, 1), 0.5, 0.5f};
    case Surface::kRamp: return {"ramp_rubber", true, TextureKind::kRubber, V(1, 1, 1, 1), 0.5, 0.9f};
    case Surface::kTableTop: return {"table_wood", true, TextureKind::kWood, V(0.9f, 0.85f, 0.8f, 1), 1.0, 0.5f};
    case Surface::kMetal: return {"metal_grey", false, TextureKind::kPaint, V(0.45f, 0.46f, 0.48f, 1), 1.0, 0.4f};
    case Surface::kFabric: return {"chair_fabric", true, TextureKind::kFabric, V(1, 1, 1, 1), 0.3, 1.0f};
    case Surface::kBin: return {"bin_plastic", true, TextureKind::kConcrete, V(0.25f, 0.45f, 0.3f, 1), 0.5, 0.6f};
    case Surface::kCardboard: return {"cardboard", true, TextureKind::kCardboard, V(1, 1, 1, 1), 0.5, 1.0f};
    case Surface::kPoster: return {"poster_paper", true, TextureKind::kPoster, V(1, 1, 1, 1), 1.0, 0.8f};
  }
  return {"invalid", false, TextureKind::kPaint, V(1, 1, 1, 1), 1.0, 1.0f};
}

// A material defined by the caller (the random worlds): its own texture
// image, colour, repeat, 830 nm reflectance and flags.
struct CustomSurface {
  std::string name;                  // material name, unique in the scene
  cv::Mat texture_rgb;               // CV_8UC3 sRGB; empty = untextured
  std::string texture_name;          // unique per distinct image
  Eigen::Vector4f factor = Eigen::Vector4f::Ones();  // linear RGBA
  double repeat_m = 1.0;             // metres per texture repeat
  float roughness = 0.9f;
  double ir_albedo = -1.0;           // < 0: the mean linear luminance of factor x texture
  bool specular = false, transparent = false;
};

// Custom surfaces are Surface values from kFirstCustomSurface on, in the
// order DefineSurface returns them (after every built-in one, so a scene's
// material order stays the order of Surface).
inline constexpr int kFirstCustomSurface = 1000;

class Assembler {
 public:
  // Registers a material; parts use the returned value like a built-in Surface.
  Surface DefineSurface(CustomSurface surface) {
    custom_.push_back(std::move(surface));
    return static_cast<Surface>(kFirstCustomSurface + static_cast<int>(custom_.size()) - 1);
  }
  explicit Assembler(const std::map<std::string, double>& p)
      : untextured_(p.at("untextured") != 0.0) {
    texture_options_.size_px = static_cast<int>(p.at("tex_px"));
    texture_options_.seed = static_cast<uint32_t>(p.at("seed"));
  }

  Eigen::Vector2d Repeat(Surface s) const {
    const double r = IsCustom(s) ? Custom(s).repeat_m : StyleOf(s, untextured_).repeat_m;
    return {r, r};
  }
  MeshData Box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Surface s, unsigned faces = kFaceAll,
               const Eigen::Isometry3d& world_from_local = Eigen::Isometry3d::Identity()) const {
    return BoxMesh(lo, hi, Repeat(s), faces, world_from_local);
  }

  using Parts = std::vector<std::pair<MeshData, Surface>>;

  // One object = one node with one mesh (one primitive per surface).
  void Object(const std::string& name, SemanticClass cls, const Parts& parts) {
    const int instance = next_instance_++;
    BuiltObject object{name, cls, instance, Eigen::AlignedBox3d(), 0};
    const int mesh = AddMesh(name, parts, &object);
    doc_.AddNode(name, mesh, Extras(cls, instance));
    objects_.push_back(object);
  }

  // One object of several parts: a parent node and one child per part, all
  // carrying the object's class and instance.
  void Group(const std::string& name, SemanticClass cls,
             const std::vector<std::pair<std::string, Parts>>& named_parts) {
    const int instance = next_instance_++;
    BuiltObject object{name, cls, instance, Eigen::AlignedBox3d(), 0};
    std::vector<int> children;
    for (const auto& [part_name, parts] : named_parts) {
      const int mesh = AddMesh(name + "_" + part_name, parts, &object);
      children.push_back(doc_.AddNode(name + "_" + part_name, mesh, Extras(cls, instance)));
    }
    doc_.AddNode(name, -1, Extras(cls, instance), children);
    objects_.push_back(object);
  }

  void AddHazard(const Hazard& hazard) {
    Hazard h = hazard;
    h.id = static_cast<int>(hazards_.size());
    h.a = h.a.unaryExpr([](double v) { return Tidy9(v); });
    h.b = h.b.unaryExpr([](double v) { return Tidy9(v); });
    h.depth_m = Tidy9(h.depth_m);
    h.rise_m = Tidy9(h.rise_m);
    h.run_m = Tidy9(h.run_m);
    h.height_m = Tidy9(h.height_m);
    h.slope_deg = Tidy9(h.slope_deg);
    hazards_.push_back(h);
  }

  void FreeSpace(double x0, double z0, double x1, double z1) {
    free_space_.emplace_back(std::min(x0, x1), std::min(z0, z1), std::max(x0, x1), std::max(z0, z1));
  }

  BuiltScene Finish(SceneType type, const std::map<std::string, double>& params, nlohmann::json trajectory) {
    nlohmann::json param_json = nlohmann::json::object();
    for (const auto& [k, v] : params) param_json[k] = v;
    BuiltScene out = Finish({{"type", SceneTypeName(type)}, {"params", param_json}}, nlohmann::json::object(),
                            std::move(trajectory));
    out.type = type;
    out.params = params;
    return out;
  }
  // The general form: asset.extras.wheelsight_scene = `wheelsight_scene`;
  // scenes[0].extras = the hazards plus the members of `scene_extras`.
  BuiltScene Finish(const nlohmann::json& wheelsight_scene, const nlohmann::json& scene_extras,
                    nlohmann::json trajectory) {
    nlohmann::json hazards = nlohmann::json::array();
    for (const Hazard& h : hazards_) hazards.push_back(HazardJson(h));
    nlohmann::json extras = scene_extras;
    extras["hazards"] = hazards;
    doc_.SetSceneExtras(extras);
    doc_.SetAssetExtras({{"wheelsight_scene", wheelsight_scene}});
    BuiltScene out;
    out.gltf = doc_.ToJson();
    out.trajectory = std::move(trajectory);
    out.hazards = hazards_;
    out.objects = objects_;
    out.free_space = free_space_;
    return out;
  }

 private:
  static nlohmann::json Extras(SemanticClass cls, int instance) {
    return {{"class", ClassName(cls)}, {"instance", instance}};
  }
  static nlohmann::json Point(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }
  static nlohmann::json HazardJson(const Hazard& h) {
    nlohmann::json j = {{"type", HazardTypeName(h.type)}};
    const nlohmann::json segment = nlohmann::json::array({Point(h.a), Point(h.b)});
    switch (h.type) {
      case HazardType::kDropOff:
        j["edge"] = segment;
        j["depth"] = h.depth_m;
        break;
      case HazardType::kStairsUp:
      case HazardType::kStairsDown:
        j["edge"] = segment;
        j["steps"] = h.steps;
        j["rise"] = h.rise_m;
        j["run"] = h.run_m;
        break;
      case HazardType::kDoorOpen:
      case HazardType::kDoorClosed:
        j["posts"] = segment;
        j["height"] = h.height_m;
        break;
      case HazardType::kRamp:
        j["edge"] = segment;
        j["slope_deg"] = h.slope_deg;
        break;
    }
    return j;
  }

  static bool IsCustom(Surface s) { return static_cast<int>(s) >= kFirstCustomSurface; }
  const CustomSurface& Custom(Surface s) const {
    return custom_.at(static_cast<size_t>(static_cast<int>(s) - kFirstCustomSurface));
  }

  int CustomMaterial(const CustomSurface& c) {
    GltfMaterial m;
    m.name = c.name;
    m.base_color_factor = c.factor;
    m.roughness = c.roughness;
    double luminance = 1.0;
    if (!c.texture_rgb.empty()) {
      auto tex = custom_textures_.find(c.texture_name);
      if (tex == custom_textures_.end()) {
        const int index = doc_.AddTexture(c.texture_name, "image/png", EncodePngRgb(c.texture_rgb));
        tex = custom_textures_.emplace(c.texture_name, std::make_pair(index, MeanLinearLuminance(c.texture_rgb))).first;
      }
      m.base_color_texture = tex->second.first;
      luminance = tex->second.second;
    }
    const double factor_luminance = 0.2126 * c.factor[0] + 0.7152 * c.factor[1] + 0.0722 * c.factor[2];
    const double albedo = c.ir_albedo >= 0.0 ? c.ir_albedo : factor_luminance * luminance;
    m.extras = {{"ir_albedo", std::round(std::clamp(albedo, 0.0, 1.0) * 1000.0) / 1000.0}};
    if (c.specular) m.extras["specular"] = true;
    if (c.transparent) m.extras["transparent"] = true;
    return doc_.AddMaterial(m);
  }

  int Material(Surface s) {
    const auto found = materials_.find(s);
    if (found != materials_.end()) return found->second;
    if (IsCustom(s)) {
      const int custom_index = CustomMaterial(Custom(s));
      materials_.emplace(s, custom_index);
      return custom_index;
    }
    const SurfaceStyle style = StyleOf(s, untextured_);
    GltfMaterial m;
    m.name = style.name;
    m.base_color_factor = style.factor;
    m.roughness = style.roughness;
    if (style.textured) {
      auto tex = textures_.find(style.kind);
      if (tex == textures_.end()) {
        const cv::Mat rgb = MakeTexture(style.kind, texture_options_);
        const int index = doc_.AddTexture(TextureKindName(style.kind), "image/png", EncodePngRgb(rgb));
        tex = textures_.emplace(style.kind, std::make_pair(index, MeanLinearLuminance(rgb))).first;
      }
      m.base_color_texture = tex->second.first;
      // The texture darkens the factor: give the 830 nm reflectance explicitly
      // as the mean linear luminance of factor x texture.
      const double factor_luminance = 0.2126 * style.factor[0] + 0.7152 * style.factor[1] + 0.0722 * style.factor[2];
      m.extras = {{"ir_albedo", std::round(factor_luminance * tex->second.second * 1000.0) / 1000.0}};
    }
    const int index = doc_.AddMaterial(m);
    materials_.emplace(s, index);
    return index;
  }

  int AddMesh(const std::string& name, const Parts& parts, BuiltObject* object) {
    std::map<Surface, MeshData> by_surface;
    for (const auto& [data, surface] : parts) {
      by_surface[surface].Append(data);
      for (const Eigen::Vector3f& p : data.positions) object->bounds.extend(p.cast<double>());
      object->triangles += data.indices.size() / 3;
    }
    std::vector<std::pair<MeshData, int>> primitives;
    for (auto& [surface, data] : by_surface) primitives.emplace_back(std::move(data), Material(surface));
    return doc_.AddMesh(name, primitives);
  }

  bool untextured_;
  TextureOptions texture_options_;
  GltfDocument doc_;
  std::map<Surface, int> materials_;
  std::map<TextureKind, std::pair<int, double>> textures_;  // texture index, mean luminance
  std::vector<CustomSurface> custom_;
  std::map<std::string, std::pair<int, double>> custom_textures_;  // by name: texture index, mean luminance
  std::vector<BuiltObject> objects_;
  std::vector<Hazard> hazards_;
  std::vector<Eigen::Vector4d> free_space_;
  int next_instance_ = 1;
};

// A four-legged chair (seat, legs, backrest) centred at (x, z), facing yaw_deg.
inline void AddChair(Assembler* a, const std::string& name, double x, double z, double yaw_deg) {
  Eigen::Isometry3d world_from_chair = Eigen::Isometry3d::Identity();
  world_from_chair.translate(Eigen::Vector3d(x, 0.0, z));
  world_from_chair.rotate(Eigen::AngleAxisd(yaw_deg * kDegToRad, Eigen::Vector3d::UnitY()));
  const double s = 0.21, leg = 0.03, seat_y0 = 0.43, seat_y1 = 0.46;
  Assembler::Parts legs;
  for (double lx : {-s + 0.02, s - 0.02 - leg})
    for (double lz : {-s + 0.02, s - 0.02 - leg})
      legs.push_back({a->Box(Eigen::Vector3d(lx, 0.0, lz), Eigen::Vector3d(lx + leg, seat_y0, lz + leg), Surface::kMetal, kFaceAll, world_from_chair),
                      Surface::kMetal});
  // Backrest posts continue the rear legs up; the panel sits on them.
  for (double lx : {-s + 0.02, s - 0.02 - leg})
    legs.push_back({a->Box(Eigen::Vector3d(lx, seat_y1, s - 0.02 - leg), Eigen::Vector3d(lx + leg, 0.88, s - 0.02), Surface::kMetal, kFaceAll,
                           world_from_chair),
                    Surface::kMetal});
  a->Group(name, SemanticClass::kObstacle,
           {{"seat", {{a->Box(Eigen::Vector3d(-s, seat_y0, -s), Eigen::Vector3d(s, seat_y1, s), Surface::kFabric, kFaceAll, world_from_chair),
                       Surface::kFabric}}},
            {"back", {{a->Box(Eigen::Vector3d(-s, 0.60, s - 0.02), Eigen::Vector3d(s, 0.88, s + 0.01), Surface::kFabric, kFaceAll, world_from_chair),
                       Surface::kFabric}}},
            {"frame", legs}});
}

}  // namespace wheelsight::scenes::assembly
