#include "scenes/scene.h"

#include <limits>

#include "core/sequence.h"

namespace wheelsight::scenes {
namespace {
constexpr const auto& kClassNames = core::kClassIdNames;
static_assert(core::kNumClassIds == kNumClasses, "class ids are the contract's");
}  // namespace

const char* ClassName(SemanticClass c) {
  const int id = static_cast<int>(c);
  return id >= 0 && id < kNumClasses ? kClassNames[id] : "invalid";
}

bool ParseClassName(const std::string& name, SemanticClass* out) {
  for (int id = 1; id < kNumClasses; ++id) {  // "nothing" is not a class a scene may use
    if (name == kClassNames[id]) {
      *out = static_cast<SemanticClass>(id);
      return true;
    }
  }
  return false;
}

const char* HazardTypeName(HazardType type) {
  switch (type) {
    case HazardType::kDropOff: return "drop_off";
    case HazardType::kStairsUp: return "stairs_up";
    case HazardType::kStairsDown: return "stairs_down";
    case HazardType::kDoorOpen: return "door_open";
    case HazardType::kDoorClosed: return "door_closed";
    case HazardType::kRamp: return "ramp";
  }
  return "invalid";
}

float Material::IrAlbedo() const {
  if (ir_albedo >= 0.0f) return ir_albedo;
  // Rec. 709 luminance of the linear base colour.
  return 0.2126f * base_color.x() + 0.7152f * base_color.y() + 0.0722f * base_color.z();
}

Eigen::Vector3f Scene::BoundsMin() const {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  for (const Mesh& mesh : meshes)
    for (const Eigen::Vector3f& p : mesh.positions) lo = lo.cwiseMin(p);
  return lo;
}

Eigen::Vector3f Scene::BoundsMax() const {
  Eigen::Vector3f hi = Eigen::Vector3f::Constant(std::numeric_limits<float>::lowest());
  for (const Mesh& mesh : meshes)
    for (const Eigen::Vector3f& p : mesh.positions) hi = hi.cwiseMax(p);
  return hi;
}

size_t Scene::TriangleCount() const {
  size_t count = 0;
  for (const Mesh& mesh : meshes) count += mesh.triangles.size();
  return count;
}

}  // namespace wheelsight::scenes
