// A loaded scene: triangle meshes in world coordinates (glTF axes: +Y up,
// metres, floor under the start at y = 0) with semantic classes, instances,
// materials and the scene-level hazard annotations. See docs/scene-format.md.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace wheelsight::scenes {

// Fixed ids of the class images (contract).
enum class SemanticClass : uint8_t {
  kNothing = 0,
  kFloor = 1,
  kWall = 2,
  kCeiling = 3,
  kStairs = 4,
  kDoor = 5,
  kDoorFrame = 6,
  kRamp = 7,
  kObstacle = 8,
  kGlass = 9,
};
inline constexpr int kNumClasses = 10;
const char* ClassName(SemanticClass c);
// Parses a contract class name ("floor", "door_frame", ...); false if unknown.
bool ParseClassName(const std::string& name, SemanticClass* out);

enum class WrapMode { kRepeat, kClampToEdge, kMirroredRepeat };

struct Texture {
  cv::Mat rgb;                 // CV_8UC3 in RGB order (not BGR), linear sampling
  WrapMode wrap_s = WrapMode::kRepeat;
  WrapMode wrap_t = WrapMode::kRepeat;
  bool nearest = false;        // magnification filter NEAREST
};

struct Material {
  std::string name;
  Eigen::Vector3f base_color = Eigen::Vector3f::Ones();  // linear RGB factor
  int texture = -1;            // index into Scene::textures, -1 = none
  float ir_albedo = -1.0f;     // < 0: not given, use luminance of base colour
  bool specular = false;
  bool transparent = false;
  // Reflectance at 830 nm: ir_albedo if given, else luminance of base_color.
  float IrAlbedo() const;
};

struct Mesh {
  std::string name;            // node name (for errors and debugging)
  std::vector<Eigen::Vector3f> positions;   // world frame
  std::vector<Eigen::Vector3f> normals;     // world frame, per vertex; may be empty (flat shading)
  std::vector<Eigen::Vector2f> uvs;         // TEXCOORD_0; empty when absent
  std::vector<Eigen::Vector3i> triangles;   // vertex indices
  SemanticClass semantic = SemanticClass::kObstacle;
  int instance = 0;            // >= 1; 0 is reserved for "nothing"
  int material = -1;           // index into Scene::materials, -1 = default white
};

enum class HazardType { kDropOff, kStairsUp, kStairsDown, kDoorOpen, kDoorClosed, kRamp };
const char* HazardTypeName(HazardType type);   // "drop_off", "stairs_up", ...

struct Hazard {
  HazardType type = HazardType::kDropOff;
  int id = 0;                          // index in the scene's list
  Eigen::Vector3d a = Eigen::Vector3d::Zero();  // edge[0] or posts[0], world
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  // edge[1] or posts[1], world
  double depth_m = 0.0;                // drop_off: height of the drop
  int steps = 0;                       // stairs
  double rise_m = 0.0, run_m = 0.0;    // stairs
  double height_m = 0.0;               // doors
  double slope_deg = 0.0;              // ramp
};

// The scene's light (scenes[0].extras.lighting, docs/scene-format.md):
// the key light's direction of travel and its intensity relative to the
// renderer's default light, and a factor on the sensor's ambient light.
// Colour renders (stereo, RGB) use it; the IR projector does not care.
struct SceneLighting {
  Eigen::Vector3f direction = Eigen::Vector3f(0.3f, -1.0f, 0.2f).normalized();
  float intensity = 1.0f;
  float ambient = 1.0f;
};

struct Scene {
  std::string path;                    // file it was loaded from
  std::string sha256;                  // of the file's bytes
  std::vector<Mesh> meshes;
  std::vector<Material> materials;
  std::vector<Texture> textures;
  std::vector<Hazard> hazards;
  std::optional<SceneLighting> lighting;  // unset: the sensor's own lighting

  // Axis-aligned bounds of all vertices.
  Eigen::Vector3f BoundsMin() const;
  Eigen::Vector3f BoundsMax() const;
  size_t TriangleCount() const;
};

}  // namespace wheelsight::scenes
