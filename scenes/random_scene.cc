#include "scenes/random_scene.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

#include "core/check.h"
#include "scenes/procedural_texture.h"
#include "scenes/scene_assembly.h"

namespace wheelsight::scenes {
namespace {

using namespace assembly;  // NOLINT: the assembly pieces are this file's vocabulary
using json = nlohmann::json;
using V3 = Eigen::Vector3d;

// ------------------------------------------------------------------ random numbers

// SplitMix64 (Steele, Lea & Flood 2014): one 64-bit state, a fixed output
// mix. Platform independent, which std:: distributions are not.
class Rng {
 public:
  // One stream per (seed, name): the name is hashed (FNV-1a) into the state.
  Rng(uint64_t seed, const std::string& stream) {
    uint64_t h = 0xcbf29ce484222325ULL;
    for (char c : stream) h = (h ^ static_cast<uint8_t>(c)) * 0x100000001b3ULL;
    state_ = seed * 0x9E3779B97F4A7C15ULL ^ h;
    Next();
  }
  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  int Int(int lo, int hi) {  // inclusive
    return lo + static_cast<int>(Uniform() * (hi - lo + 1));
  }
  bool Chance(double p) { return Uniform() < p; }
  double Sign() { return Chance(0.5) ? 1.0 : -1.0; }
  template <typename T>
  const T& Pick(const std::vector<T>& items) {
    return items[static_cast<size_t>(Int(0, static_cast<int>(items.size()) - 1))];
  }

 private:
  uint64_t state_ = 0;
};

// Rounded for the description and the geometry: short JSON numbers, and a
// scene whose coordinates are what the description says.
double R3(double v) { return Tidy6(std::round(v * 1000.0) / 1000.0); }
double R2(double v) { return Tidy6(std::round(v * 100.0) / 100.0); }

// ------------------------------------------------------------------ footprint and paths

struct Pose2 {
  double x = 0, z = 0, yaw_deg = 0;
};

// The chair's footprint corners (WheelchairFootprint) at a base pose.
std::array<Eigen::Vector2d, 4> Corners(const Pose2& p) {
  const WheelchairFootprint f;
  const double yaw = p.yaw_deg * kDegToRad;
  const Eigen::Vector2d h(-std::sin(yaw), -std::cos(yaw)), l(-std::cos(yaw), std::sin(yaw));
  const Eigen::Vector2d base(p.x, p.z);
  return {base + f.front_m * h + f.half_width_m * l, base + f.front_m * h - f.half_width_m * l,
          base - f.rear_m * h - f.half_width_m * l, base - f.rear_m * h + f.half_width_m * l};
}

// Poses along a trajectory path every <= 5 cm and <= 2 degrees, from
// keyframe first_key on.
std::vector<Pose2> SamplePath(const json& path, size_t first_key = 0) {
  std::vector<Pose2> out;
  for (size_t i = first_key; i < path.size(); ++i) {
    const Pose2 b{path[i]["x"].get<double>(), path[i]["z"].get<double>(), path[i]["yaw_deg"].get<double>()};
    if (i == first_key) {
      out.push_back(b);
      continue;
    }
    const Pose2 a = out.back();
    const double d = std::hypot(b.x - a.x, b.z - a.z), dy = std::abs(b.yaw_deg - a.yaw_deg);
    const int n = std::max(1, static_cast<int>(std::ceil(std::max(d / 0.05, dy / 2.0))));
    for (int k = 1; k <= n; ++k) {
      const double s = static_cast<double>(k) / n;
      out.push_back({a.x + s * (b.x - a.x), a.z + s * (b.z - a.z), a.yaw_deg + s * (b.yaw_deg - a.yaw_deg)});
    }
  }
  return out;
}

// An axis-aligned rectangle of the floor (x0 <= x1, z0 <= z1).
struct Rect {
  double x0, z0, x1, z1;
  bool Contains(const Eigen::Vector2d& p, double margin) const {
    return p.x() >= x0 + margin && p.x() <= x1 - margin && p.y() >= z0 + margin && p.y() <= z1 - margin;
  }
};

bool FootprintInside(const std::vector<Pose2>& samples, const std::vector<Rect>& free_space, double margin) {
  for (const Pose2& p : samples) {
    for (const Eigen::Vector2d& c : Corners(p)) {
      bool inside = false;
      for (const Rect& r : free_space) inside = inside || r.Contains(c, margin);
      if (!inside) return false;
    }
  }
  return true;
}

// Separating-axis test of the footprint at `p` against an axis-aligned
// rectangle grown by `clearance`.
bool FootprintHits(const Pose2& p, const Rect& box, double clearance) {
  const auto corners = Corners(p);
  const Rect b{box.x0 - clearance, box.z0 - clearance, box.x1 + clearance, box.z1 + clearance};
  double min_x = 1e9, max_x = -1e9, min_z = 1e9, max_z = -1e9;
  for (const auto& c : corners) {
    min_x = std::min(min_x, c.x()), max_x = std::max(max_x, c.x());
    min_z = std::min(min_z, c.y()), max_z = std::max(max_z, c.y());
  }
  if (max_x < b.x0 || min_x > b.x1 || max_z < b.z0 || min_z > b.z1) return false;
  // The footprint's own two axes.
  const Eigen::Vector2d box_corners[4] = {{b.x0, b.z0}, {b.x1, b.z0}, {b.x1, b.z1}, {b.x0, b.z1}};
  for (int axis = 0; axis < 2; ++axis) {
    const Eigen::Vector2d e = (corners[axis + 1] - corners[axis]).normalized();
    double f0 = 1e9, f1 = -1e9, g0 = 1e9, g1 = -1e9;
    for (const auto& c : corners) f0 = std::min(f0, c.dot(e)), f1 = std::max(f1, c.dot(e));
    for (const auto& c : box_corners) g0 = std::min(g0, c.dot(e)), g1 = std::max(g1, c.dot(e));
    if (f1 < g0 || g1 < f0) return false;
  }
  return true;
}

bool PathHits(const std::vector<Pose2>& samples, const Rect& box, double clearance) {
  for (const Pose2& p : samples) {
    if (FootprintHits(p, box, clearance)) return true;
  }
  return false;
}

// ------------------------------------------------------------------ materials

struct Family {
  const char* name;
  std::optional<TextureKind> kind;  // unset = untextured
  double repeat_lo, repeat_hi;      // metres per texture repeat
};

const std::vector<Family>& Families() {
  static const std::vector<Family> families = {
      {"fine_noise", TextureKind::kFineNoise, 0.4, 1.5},  {"coarse_flecks", TextureKind::kCoarseFlecks, 0.8, 3.0},
      {"tiles", TextureKind::kFloorTiles, 0.6, 2.0},      {"wood_planks", TextureKind::kPlanks, 1.0, 3.0},
      {"carpet", TextureKind::kCarpet, 0.3, 1.2},         {"low_contrast", TextureKind::kLowContrast, 1.0, 4.0},
      {"untextured", std::nullopt, 1.0, 1.0},
  };
  return families;
}

const Family& FamilyNamed(const std::string& name) {
  for (const Family& f : Families()) {
    if (name == f.name) return f;
  }
  WS_CHECK(false, "unknown texture family " << name);
  return Families().front();
}

// A drawn surface appearance.
struct Look {
  std::string family;
  double repeat_m = 1.0, contrast = 1.0;
  Eigen::Vector3d colour = Eigen::Vector3d::Ones();  // linear RGB factor
  double ir_factor = 1.0;                            // 830 nm reflectance / visible luminance
  uint32_t texture_seed = 1;

  json Json() const {
    return {{"family", family},
            {"repeat_m", repeat_m},
            {"contrast", contrast},
            {"colour", {colour.x(), colour.y(), colour.z()}},
            {"ir_factor", ir_factor},
            {"texture_seed", texture_seed}};
  }
};

// A colour of moderate saturation: value v, saturation s, hue h in [0, 1).
Eigen::Vector3d HsvColour(double h, double s, double v) {
  const double c = v * s, hp = std::fmod(h * 6.0, 6.0), x = c * (1.0 - std::abs(std::fmod(hp, 2.0) - 1.0));
  Eigen::Vector3d rgb;
  if (hp < 1) rgb = {c, x, 0};
  else if (hp < 2) rgb = {x, c, 0};
  else if (hp < 3) rgb = {0, c, x};
  else if (hp < 4) rgb = {0, x, c};
  else if (hp < 5) rgb = {x, 0, c};
  else rgb = {c, 0, x};
  return (rgb.array() + (v - c)).matrix();
}

Look DrawLook(Rng* rng, const std::string& family, double value_lo, double value_hi) {
  const Family& f = FamilyNamed(family);
  Look look;
  look.family = family;
  look.repeat_m = R2(rng->Uniform(f.repeat_lo, f.repeat_hi));
  look.contrast = f.kind ? R2(rng->Uniform(family == "low_contrast" ? 0.5 : 0.6, 1.5)) : 0.0;
  const Eigen::Vector3d c = HsvColour(rng->Uniform(), rng->Uniform(0.0, 0.35), rng->Uniform(value_lo, value_hi));
  look.colour = {R3(c.x()), R3(c.y()), R3(c.z())};
  look.ir_factor = R2(rng->Uniform(0.6, 1.4));
  look.texture_seed = static_cast<uint32_t>(rng->Next() & 0xffffffffu);
  return look;
}

// ------------------------------------------------------------------ the world being built

// What every builder shares: the assembler, the options, the description.
struct World {
  World(const RandomSceneOptions& o, json* d) : options(o), description(d), assembler(P{{"untextured", 0}, {"tex_px", o.texture_px}, {"seed", 1}}) {}
  using P = std::map<std::string, double>;

  const RandomSceneOptions& options;
  json* description;
  Assembler assembler;
  bool make_textures = true;
  std::vector<Rect> free_space;       // where the chair may be
  std::vector<Rect> occupied;         // object footprints (xz), for placement

  Surface Define(const std::string& name, const Look& look, float roughness, double ir_albedo = -1.0,
                 bool specular = false, bool transparent = false) {
    CustomSurface s;
    s.name = name;
    s.repeat_m = look.repeat_m;
    s.roughness = roughness;
    s.factor = Eigen::Vector4f(static_cast<float>(look.colour.x()), static_cast<float>(look.colour.y()),
                               static_cast<float>(look.colour.z()), 1.0f);
    s.specular = specular;
    s.transparent = transparent;
    const Family& f = FamilyNamed(look.family);
    double luminance = 1.0;
    if (f.kind && make_textures) {
      TextureOptions t;
      t.size_px = options.texture_px;
      t.seed = look.texture_seed;
      cv::Mat rgb = MakeTexture(*f.kind, t);
      AdjustContrast(&rgb, look.contrast);
      s.texture_rgb = rgb;
      s.texture_name = name + "_" + look.family;
      luminance = MeanLinearLuminance(rgb);
    }
    const double factor_luminance = 0.2126 * look.colour.x() + 0.7152 * look.colour.y() + 0.0722 * look.colour.z();
    s.ir_albedo = ir_albedo >= 0.0 ? ir_albedo : std::clamp(factor_luminance * luminance * look.ir_factor, 0.03, 0.95);
    return assembler.DefineSurface(s);
  }

  void Box(const std::string& name, SemanticClass cls, const V3& lo, const V3& hi, Surface s,
           unsigned faces = kFaceAll) {
    assembler.Object(name, cls, {{assembler.Box(lo, hi, s, faces), s}});
  }
};

// The standard surfaces of a world: floor, walls, ceiling and the objects'.
struct Palette {
  Surface floor, lower_floor, wall, ceiling, stairs, door_leaf, door_frame, ramp;
  Surface cardboard, metal, fabric, table, dark_bin, glass, mirror, clothing;
};

Palette DrawPalette(World* w, uint64_t seed) {
  Rng rng(seed, "materials");
  json& d = *w->description;
  std::vector<std::string> names;
  for (const Family& f : Families()) names.push_back(f.name);
  const Look floor = DrawLook(&rng, rng.Pick(names), 0.45, 1.0);
  // The lower floor beyond an edge: the same family (a recolour) or another.
  const Look lower = DrawLook(&rng, rng.Chance(0.5) ? floor.family : rng.Pick(names), 0.4, 1.0);
  const Look wall = DrawLook(&rng, rng.Pick(names), 0.55, 1.0);
  Look ceiling = DrawLook(&rng, rng.Chance(0.5) ? "untextured" : "low_contrast", 0.8, 1.0);
  const Look stairs = rng.Chance(0.5) ? DrawLook(&rng, floor.family, 0.4, 1.0) : DrawLook(&rng, rng.Pick(names), 0.4, 1.0);
  // Door leaf: a colour that stands out from the wall or nearly matches it.
  const double leaf_contrast = R2(rng.Uniform(0.0, 1.0));
  Look leaf = DrawLook(&rng, rng.Chance(0.5) ? "wood_planks" : "fine_noise", 0.2, 1.0);
  leaf.colour = (wall.colour * (1.0 - leaf_contrast) + leaf.colour * leaf_contrast).unaryExpr([](double v) { return R3(v); });
  const Look frame = DrawLook(&rng, "fine_noise", 0.6, 1.0);
  const Look ramp = DrawLook(&rng, rng.Pick(names), 0.3, 0.9);
  d["floor"] = floor.Json();
  d["lower_floor"] = lower.Json();
  d["walls"] = wall.Json();
  d["ceiling"] = ceiling.Json();
  d["stairs_surface"] = stairs.Json();
  d["door_leaf"] = leaf.Json();
  d["door_leaf"]["contrast_to_wall"] = leaf_contrast;
  d["ramp_surface"] = ramp.Json();

  Palette p;
  p.floor = w->Define("floor", floor, 0.7f);
  p.lower_floor = w->Define("lower_floor", lower, 0.8f);
  p.wall = w->Define("wall", wall, 0.9f);
  p.ceiling = w->Define("ceiling", ceiling, 0.9f);
  p.stairs = w->Define("stairs", stairs, 0.9f);
  p.door_leaf = w->Define("door_leaf", leaf, 0.6f);
  p.door_frame = w->Define("door_frame", frame, 0.5f);
  p.ramp = w->Define("ramp", ramp, 0.9f);
  p.cardboard = w->Define("cardboard", DrawLook(&rng, "coarse_flecks", 0.35, 0.7), 1.0f);
  p.metal = w->Define("metal", DrawLook(&rng, "untextured", 0.3, 0.7), 0.4f);
  p.fabric = w->Define("fabric", DrawLook(&rng, "carpet", 0.2, 0.8), 1.0f);
  p.table = w->Define("table", DrawLook(&rng, "wood_planks", 0.4, 0.9), 0.5f);
  const double bin_albedo = R3(rng.Uniform(0.02, 0.10));
  d["dark_bin_ir_albedo"] = bin_albedo;
  p.dark_bin = w->Define("dark_bin", DrawLook(&rng, "fine_noise", 0.03, 0.12), 0.6f, bin_albedo);
  p.glass = w->Define("glass", DrawLook(&rng, "untextured", 0.9, 1.0), 0.05f, 0.05, false, true);
  p.mirror = w->Define("mirror", DrawLook(&rng, "untextured", 0.8, 1.0), 0.02f, 0.9, true, false);
  p.clothing = w->Define("clothing", DrawLook(&rng, "carpet", 0.1, 0.8), 1.0f);
  return p;
}

// ------------------------------------------------------------------ objects

// One piece of clutter: its name, kind and where it stands (xz box).
struct Placement {
  std::string kind;
  Rect box;
  double height_m = 0.0;
  double yaw_deg = 0.0;
};

// The object kinds of the clutter and their footprint sizes.
Placement DrawObject(Rng* rng, const std::string& kind, double cx, double cz) {
  Placement p;
  p.kind = kind;
  double hx = 0.2, hz = 0.2;
  if (kind == "table") {
    hx = rng->Uniform(0.3, 0.8), hz = rng->Uniform(0.25, 0.45), p.height_m = rng->Uniform(0.70, 0.78);
  } else if (kind == "chair") {
    hx = hz = 0.23, p.height_m = 0.88, p.yaw_deg = R2(rng->Uniform(0.0, 360.0));
  } else if (kind == "low_box") {
    hx = rng->Uniform(0.12, 0.35), hz = rng->Uniform(0.12, 0.35), p.height_m = rng->Uniform(0.10, 0.30);
  } else if (kind == "dark_bin") {
    hx = hz = rng->Uniform(0.14, 0.25), p.height_m = rng->Uniform(0.35, 0.80);
  } else if (kind == "person") {
    hx = hz = rng->Uniform(0.18, 0.24), p.height_m = rng->Uniform(1.5, 1.9);
  } else if (kind == "pole") {
    hx = hz = rng->Uniform(0.03, 0.08), p.height_m = 0.0;  // floor to ceiling
  } else if (kind == "box") {
    hx = rng->Uniform(0.2, 0.5), hz = rng->Uniform(0.2, 0.5), p.height_m = rng->Uniform(0.4, 1.2);
  }
  p.box = {R3(cx - hx), R3(cz - hz), R3(cx + hx), R3(cz + hz)};
  p.height_m = R3(p.height_m);
  return p;
}

void AddObject(World* w, const Palette& pal, const Placement& p, int index, double floor_y, double ceiling_y) {
  Assembler& a = w->assembler;
  const std::string name = p.kind + "_" + std::to_string(index);
  const double cx = 0.5 * (p.box.x0 + p.box.x1), cz = 0.5 * (p.box.z0 + p.box.z1);
  const double hx = 0.5 * (p.box.x1 - p.box.x0), hz = 0.5 * (p.box.z1 - p.box.z0);
  const V3 lo(p.box.x0, floor_y, p.box.z0);
  if (p.kind == "table") {
    // Top with legs inset: the overhang is what a chair meets first.
    const double inset = std::min(0.15, 0.4 * std::min(hx, hz)), leg = 0.04, top = floor_y + p.height_m;
    Assembler::Parts legs;
    for (double sx : {-1.0, 1.0})
      for (double sz : {-1.0, 1.0}) {
        const double lx = cx + sx * (hx - inset - leg / 2), lz = cz + sz * (hz - inset - leg / 2);
        legs.push_back({a.Box(V3(lx - leg / 2, floor_y, lz - leg / 2), V3(lx + leg / 2, top - 0.03, lz + leg / 2), pal.metal),
                        pal.metal});
      }
    a.Group(name, SemanticClass::kObstacle,
            {{"top", {{a.Box(V3(p.box.x0, top - 0.03, p.box.z0), V3(p.box.x1, top, p.box.z1), pal.table), pal.table}}},
             {"legs", legs}});
  } else if (p.kind == "chair") {
    AddChair(&a, name, cx, cz, p.yaw_deg);
  } else if (p.kind == "low_box" || p.kind == "box") {
    w->Box(name, SemanticClass::kObstacle, lo, V3(p.box.x1, floor_y + p.height_m, p.box.z1), pal.cardboard);
  } else if (p.kind == "dark_bin") {
    a.Object(name, SemanticClass::kObstacle,
             {{PrismMesh(cx, cz, hx, floor_y, floor_y + p.height_m, 16, a.Repeat(pal.dark_bin)), pal.dark_bin}});
  } else if (p.kind == "person") {
    // A standing person: legs, torso and head as prisms.
    const double r = hx, h = p.height_m;
    Assembler::Parts body;
    body.push_back({PrismMesh(cx - 0.45 * r, cz, 0.4 * r, floor_y, floor_y + 0.47 * h, 8, a.Repeat(pal.clothing)), pal.clothing});
    body.push_back({PrismMesh(cx + 0.45 * r, cz, 0.4 * r, floor_y, floor_y + 0.47 * h, 8, a.Repeat(pal.clothing)), pal.clothing});
    body.push_back({PrismMesh(cx, cz, r, floor_y + 0.47 * h, floor_y + 0.86 * h, 12, a.Repeat(pal.clothing)), pal.clothing});
    body.push_back({PrismMesh(cx, cz, 0.5 * r, floor_y + 0.87 * h, floor_y + h, 10, a.Repeat(pal.fabric)), pal.fabric});
    a.Object(name, SemanticClass::kObstacle, body);
  } else if (p.kind == "pole") {
    a.Object(name, SemanticClass::kObstacle,
             {{PrismMesh(cx, cz, hx, floor_y, ceiling_y, 12, a.Repeat(pal.metal)), pal.metal}});
  }
}

// Draws `count` objects inside `area` (at floor height floor_y) clear of the
// drive by `clearance` and of each other; objects that find no place after
// 40 tries are left out. Appends their description.
void Scatter(World* w, Rng* rng, const Palette& pal, const std::vector<Pose2>& drive, const Rect& area, int count,
             const std::vector<std::string>& kinds, double floor_y, double ceiling_y, json* described) {
  for (int k = 0; k < count; ++k) {
    const std::string kind = rng->Pick(kinds);
    for (int attempt = 0; attempt < 40; ++attempt) {
      const Placement p = DrawObject(rng, kind, rng->Uniform(area.x0 + 0.3, area.x1 - 0.3), rng->Uniform(area.z0 + 0.3, area.z1 - 0.3));
      if (p.box.x0 < area.x0 || p.box.x1 > area.x1 || p.box.z0 < area.z0 || p.box.z1 > area.z1) continue;
      // Tables and chairs keep a wider berth (the overhang and the legs).
      const double clearance = (kind == "table" || kind == "chair") ? 0.2 : 0.1;
      if (PathHits(drive, p.box, clearance)) continue;
      bool overlaps = false;
      for (const Rect& o : w->occupied) {
        overlaps = overlaps || !(p.box.x1 + 0.05 < o.x0 || p.box.x0 - 0.05 > o.x1 || p.box.z1 + 0.05 < o.z0 || p.box.z0 - 0.05 > o.z1);
      }
      if (overlaps) continue;
      w->occupied.push_back(p.box);
      AddObject(w, pal, p, static_cast<int>(described->size()), floor_y, ceiling_y);
      described->push_back({{"kind", p.kind},
                            {"box_xz", {p.box.x0, p.box.z0, p.box.x1, p.box.z1}},
                            {"floor_y", R3(floor_y)},
                            {"height_m", p.height_m}});
      break;
    }
  }
}

// A low box beside the chair where it turns on the spot (the blind zone:
// it leaves the image while the chair turns), 0.9-1.3 m from the base.
void BoxBesideSpin(World* w, Rng* rng, const Palette& pal, const std::vector<Pose2>& drive, const Pose2& spin,
                   json* described) {
  for (int attempt = 0; attempt < 30; ++attempt) {
    const double bearing = (spin.yaw_deg + rng->Uniform(-100.0, 100.0)) * kDegToRad;
    const double r = rng->Uniform(0.95, 1.3);
    const double cx = spin.x - std::sin(bearing) * r, cz = spin.z - std::cos(bearing) * r;
    const Placement p = DrawObject(rng, "low_box", cx, cz);
    bool inside = false;
    for (const Rect& f : w->free_space) {
      inside = inside || (f.Contains({p.box.x0, p.box.z0}, 0.05) && f.Contains({p.box.x1, p.box.z1}, 0.05));
    }
    if (!inside || PathHits(drive, p.box, 0.05)) continue;
    bool overlaps = false;
    for (const Rect& o : w->occupied) {
      overlaps = overlaps || !(p.box.x1 < o.x0 || p.box.x0 > o.x1 || p.box.z1 < o.z0 || p.box.z0 > o.z1);
    }
    if (overlaps) continue;
    w->occupied.push_back(p.box);
    AddObject(w, pal, p, static_cast<int>(described->size()), 0.0, 0.0);
    described->push_back({{"kind", p.kind},
                          {"box_xz", {p.box.x0, p.box.z0, p.box.x1, p.box.z1}},
                          {"floor_y", 0.0},
                          {"height_m", p.height_m},
                          {"beside_spin", true}});
    return;
  }
}

// ------------------------------------------------------------------ mount, light, drive

json DrawMount(uint64_t seed) {
  Rng rng(seed, "mount");
  return {{"height_m", R3(rng.Uniform(0.7, 1.3))},
          {"forward_m", R3(rng.Uniform(0.2, 0.4))},
          {"pitch_deg", R2(rng.Uniform(-35.0, -10.0))},
          {"roll_deg", R2(rng.Uniform(-3.0, 3.0))}};
}

json DrawLighting(uint64_t seed) {
  Rng rng(seed, "lighting");
  const double azimuth = rng.Uniform(0.0, 2.0 * kPi), elevation = rng.Uniform(35.0, 90.0) * kDegToRad;
  // The direction the light travels (downward).
  const V3 d(std::cos(elevation) * std::cos(azimuth), -std::sin(elevation), std::cos(elevation) * std::sin(azimuth));
  return {{"direction", {R3(d.x()), R3(d.y()), R3(d.z())}},
          {"intensity", R2(rng.Uniform(0.4, 1.4))},
          {"ambient", R2(rng.Uniform(0.5, 1.5))}};
}

json TrajectoryOf(const RandomSceneOptions& o, RandomType type, const json& mount, const PathBuilder& path) {
  return {{"scene", ""},
          {"fps", o.fps},
          {"name", "random world " + std::to_string(o.seed) + " (" + RandomTypeName(type) + ")"},
          {"mount", mount},
          {"path", path.Path()}};
}

// ------------------------------------------------------------------ the hall with a hazard at its end

// The end of a hall: what the drive approaches.
enum class HallEnd { kDrop, kStairsDown, kStairsUp, kRamp, kDoorway };

struct HallDraw {
  HallEnd end = HallEnd::kDrop;
  double width_m = 3.0, ceiling_m = 2.6;
  // The hazard line is z = 0 (the lip, the first riser, the ramp's foot or
  // the partition's near face), the hall is z > 0.
  double drop_m = 0.4;             // kDrop
  std::string beyond = "hall";     // kDrop: landing | wall | hall | open
  double beyond_m = 8.0;
  double second_drop_m = 0.0, second_beyond_m = 0.0;  // "landing": a second edge
  int steps = 0;                   // stairs
  double rise_m = 0.17, run_m = 0.28, stair_width_m = 1.2, stair_x = 0.0, nosing_m = 0.0, landing_m = 1.5;
  double slope_deg = 5.0, ramp_length_m = 3.0;  // ramp
  // Doorway in the end partition.
  double door_width_m = 0.9, wall_thickness_m = 0.12, door_x = 0.0, leaf_deg = 90.0, room_depth_m = 3.0;
  bool hinge_left = true;
  int decoys = 0;
  // The drive.
  double edge_angle_deg = 0.0, lateral_m = 0.0, stop_m = 1.0, approach_m = 3.0;
};

// The approach: optionally an S-free curve into the final heading, straight
// to a stop `stop_m` (footprint to the hazard line) short, hold, then a spin
// or a short reverse. Returns the path and fills the drive description.
struct Approach {
  PathBuilder path{1.0};
  std::vector<Pose2> samples;
  std::optional<Pose2> spin_at;
  double back_z = 0.0;  // the largest footprint z (the back wall goes behind it)
};

Approach PlanApproach(Rng* rng, const HallDraw& hall, double speed, double spin_rate, double x_limit, json* drive) {
  const double yaw_f = hall.edge_angle_deg;
  const double th = std::abs(yaw_f) * kDegToRad;
  const WheelchairFootprint f;
  const bool spin = rng->Chance(0.5);
  const bool reverse = !spin && rng->Chance(0.3);
  const double spin_deg = rng->Sign() * rng->Uniform(30.0, 120.0);
  const double reverse_m = rng->Uniform(0.3, 1.0);
  const bool mid_stop = rng->Chance(0.3);
  const double mid_hold = rng->Uniform(0.5, 2.0), end_hold = rng->Uniform(0.3, 1.2);
  const bool curve = rng->Chance(0.5);
  const double curve_deg = rng->Sign() * rng->Uniform(10.0, 35.0), curve_r = rng->Uniform(1.5, 4.0);
  // The base's distance to the line: footprint front stop_m short of it; a
  // spin sweeps the footprint's farthest corner round the base.
  double base_z = hall.stop_m + f.front_m * std::cos(th) + f.half_width_m * std::sin(th);
  if (spin) base_z = std::max(base_z, hall.stop_m + std::hypot(f.front_m, f.half_width_m));
  double approach = hall.approach_m;
  double lateral = hall.lateral_m;
  for (int attempt = 0; attempt < 12; ++attempt) {
    const bool use_curve = curve && approach > 2.5 && attempt < 8;
    const double arc_len = use_curve ? curve_r * std::abs(curve_deg) * kDegToRad : 0.0;
    const double d2 = use_curve ? std::max(1.0, 0.5 * (approach - arc_len)) : approach;
    const double d1 = use_curve ? std::max(0.2, approach - arc_len - d2) : 0.0;
    const double yaw0 = yaw_f - (use_curve ? curve_deg : 0.0);
    // Forward from the origin, then moved so the end is the stop point.
    auto build = [&](double x0, double z0) {
      PathBuilder p(speed, x0, z0, yaw0);
      auto straight = [&](double d) {
        if (mid_stop && d > 1.0) {
          p.Straight(d / 2);
          p.Hold(mid_hold);
          p.Straight(d / 2);
        } else {
          p.Straight(d);
        }
      };
      if (use_curve) {
        p.Straight(d1);
        p.Arc(curve_r, curve_deg);
      }
      straight(d2);
      p.Hold(end_hold);
      return p;
    };
    PathBuilder trial = build(0.0, 0.0);
    const double sx = lateral - trial.x(), sz = base_z - trial.z();
    Approach out;
    out.path = build(sx, sz);
    if (spin) {
      out.spin_at = Pose2{out.path.x(), out.path.z(), out.path.yaw_deg()};
      out.path.Spin(spin_deg, spin_rate);
      out.path.Hold(rng->Uniform(0.3, 1.0));
    } else if (reverse) {
      out.path.Reverse(reverse_m);
      out.path.Hold(0.3);
    }
    out.samples = SamplePath(out.path.Path());
    double max_x = 0.0;
    out.back_z = 0.0;
    for (const Pose2& s : out.samples) {
      for (const auto& c : Corners(s)) max_x = std::max(max_x, std::abs(c.x())), out.back_z = std::max(out.back_z, c.y());
    }
    if (max_x <= x_limit || attempt == 11) {
      if (max_x > x_limit) {
        // Last resort: straight and square (always fits a hall >= 1.5 m wide).
        out.path = PathBuilder(speed, 0.0, base_z + 1.5, 0.0);
        out.path.Straight(1.5);
        out.path.Hold(end_hold);
        out.samples = SamplePath(out.path.Path());
        out.spin_at.reset();
        out.back_z = base_z + 1.5 + f.rear_m;
        lateral = 0.0;
      }
      *drive = {{"speed_mps", R2(speed)},
                {"edge_angle_deg", R2(std::abs(yaw_f))},
                {"approach_m", R2(approach)},
                {"lateral_m", R2(lateral)},
                {"stop_m", R2(hall.stop_m)},
                {"curve_deg", use_curve ? R2(curve_deg) : 0.0},
                {"mid_stop", mid_stop},
                {"spin_deg", out.spin_at ? R2(spin_deg) : 0.0},
                {"spin_rate_deg_s", R2(spin_rate)},
                {"reverse_m", reverse ? R2(reverse_m) : 0.0}};
      if (max_x > x_limit) (*drive)["edge_angle_deg"] = 0.0;
      return out;
    }
    // Too wide: towards the centre first, then a shorter approach.
    lateral *= 0.5;
    approach = std::max(1.2, approach * 0.8);
  }
  WS_CHECK(false, "unreachable");
  return {};
}

// The end partition at z in [-t, 0] with doorways; one open (the hazard) and
// `decoys` shut. Room beyond: [-hw, hw] x [z_back_room, -t].
void EndPartition(World* w, Rng* rng, const Palette& pal, const HallDraw& h, double hw, double ceiling, json* doors) {
  Assembler& a = w->assembler;
  const double t = h.wall_thickness_m, jamb = 0.05, proud = 0.01, leaf_t = 0.04, door_h = 2.0;
  struct Doorway {
    double x0, x1;
    bool open;
    bool hinge_left;
    double angle_deg;
  };
  std::vector<Doorway> ways = {{h.door_x - h.door_width_m / 2, h.door_x + h.door_width_m / 2, true, h.hinge_left, h.leaf_deg}};
  for (int k = 0; k < h.decoys; ++k) {
    const double width = R3(rng->Uniform(0.7, 1.2));
    for (int attempt = 0; attempt < 20; ++attempt) {
      const double x = R3(rng->Uniform(-hw + width / 2 + 0.15, hw - width / 2 - 0.15));
      bool clear = true;
      for (const Doorway& d : ways) clear = clear && (x + width / 2 + jamb + 0.2 < d.x0 - jamb || x - width / 2 - jamb - 0.2 > d.x1 + jamb);
      if (!clear) continue;
      ways.push_back({x - width / 2, x + width / 2, false, rng->Chance(0.5), 0.0});
      break;
    }
  }
  std::sort(ways.begin(), ways.end(), [](const Doorway& a, const Doorway& b) { return a.x0 < b.x0; });
  double x = -hw - kWallT;
  for (size_t i = 0; i <= ways.size(); ++i) {
    const double next = i < ways.size() ? ways[i].x0 - jamb : hw + kWallT;
    if (next > x + 1e-6) {
      w->Box("partition_" + std::to_string(i), SemanticClass::kWall, V3(x, 0.0, -t), V3(next, ceiling, 0.0), pal.wall);
    }
    if (i == ways.size()) break;
    const Doorway& d = ways[i];
    w->Box("partition_above_" + std::to_string(i), SemanticClass::kWall, V3(d.x0 - jamb, door_h + jamb, -t),
           V3(d.x1 + jamb, ceiling, 0.0), pal.wall);
    x = d.x1 + jamb;
    const std::string n = std::to_string(i);
    a.Object("door_frame_" + n, SemanticClass::kDoorFrame,
             {{a.Box(V3(d.x0 - jamb, 0.0, -t - proud), V3(d.x0, door_h, proud), pal.door_frame), pal.door_frame},
              {a.Box(V3(d.x1, 0.0, -t - proud), V3(d.x1 + jamb, door_h, proud), pal.door_frame), pal.door_frame},
              {a.Box(V3(d.x0 - jamb, door_h, -t - proud), V3(d.x1 + jamb, door_h + jamb, proud), pal.door_frame),
               pal.door_frame}});
    // The leaf, hinged on one jamb against the room side, swinging into the room.
    const double clear = d.x1 - d.x0;
    Eigen::Isometry3d world_from_leaf = Eigen::Isometry3d::Identity();
    if (d.hinge_left) {
      world_from_leaf.translate(V3(d.x0, 0.0, -t - proud));
      world_from_leaf.rotate(Eigen::AngleAxisd(d.angle_deg * kDegToRad, V3::UnitY()));
    } else {
      world_from_leaf.translate(V3(d.x1, 0.0, -t - proud));
      world_from_leaf.rotate(Eigen::AngleAxisd(kPi - d.angle_deg * kDegToRad, V3::UnitY()));
      world_from_leaf.translate(V3(0.0, 0.0, leaf_t));
    }
    a.Object("door_leaf_" + n, SemanticClass::kDoor,
             {{a.Box(V3(0.0, 0.01, -leaf_t), V3(clear, door_h - 0.005, 0.0), pal.door_leaf, kFaceAll, world_from_leaf),
               pal.door_leaf}});
    Hazard hz;
    hz.type = d.open ? HazardType::kDoorOpen : HazardType::kDoorClosed;
    hz.a = V3(d.x0, 0.0, 0.0);
    hz.b = V3(d.x1, 0.0, 0.0);
    hz.height_m = door_h;
    a.AddHazard(hz);
    doors->push_back({{"x0", R3(d.x0)}, {"x1", R3(d.x1)}, {"open", d.open}, {"hinge", d.hinge_left ? "left" : "right"},
                      {"leaf_deg", R2(d.angle_deg)}});
  }
}

// Side doorways in the hall's side walls at z in (z_lo, z_hi): each a
// doorway into a small side room, its leaf open (door_open) or shut.
struct SideDoor {
  bool right = false;
  double z0 = 0, z1 = 0;
  bool open = false;
  double leaf_deg = 0;
};

void SideWallWithDoors(World* w, const Palette& pal, bool right, double hw, double z_far, double z_back, double y0,
                       double y1, const std::vector<SideDoor>& doors) {
  Assembler& a = w->assembler;
  const double x0 = right ? hw : -hw - kWallT, x1 = right ? hw + kWallT : -hw;
  const double door_h = 2.0, jamb = 0.05, leaf_t = 0.04, room_d = 1.8;
  double z = z_far - kWallT;
  int piece = 0;
  std::vector<SideDoor> mine;
  for (const SideDoor& d : doors) {
    if (d.right == right) mine.push_back(d);
  }
  std::sort(mine.begin(), mine.end(), [](const SideDoor& a, const SideDoor& b) { return a.z0 < b.z0; });
  const std::string side = right ? "right" : "left";
  for (size_t i = 0; i <= mine.size(); ++i) {
    const double next = i < mine.size() ? mine[i].z0 - jamb : z_back + kWallT;
    w->Box("wall_" + side + "_" + std::to_string(piece++), SemanticClass::kWall, V3(x0, y0, z), V3(x1, y1, next), pal.wall);
    if (i == mine.size()) break;
    const SideDoor& d = mine[i];
    const std::string n = side + std::to_string(i);
    w->Box("wall_" + side + "_above_" + std::to_string(i), SemanticClass::kWall, V3(x0, door_h + jamb, d.z0 - jamb),
           V3(x1, y1, d.z1 + jamb), pal.wall);
    if (y0 < 0.0) {
      w->Box("wall_" + side + "_below_" + std::to_string(i), SemanticClass::kWall, V3(x0, y0, d.z0 - jamb), V3(x1, 0.0, d.z1 + jamb),
             pal.wall);
    }
    a.Object("side_frame_" + n, SemanticClass::kDoorFrame,
             {{a.Box(V3(x0 - 0.01, 0.0, d.z0 - jamb), V3(x1 + 0.01, door_h, d.z0), pal.door_frame), pal.door_frame},
              {a.Box(V3(x0 - 0.01, 0.0, d.z1), V3(x1 + 0.01, door_h, d.z1 + jamb), pal.door_frame), pal.door_frame},
              {a.Box(V3(x0 - 0.01, door_h, d.z0 - jamb), V3(x1 + 0.01, door_h + jamb, d.z1 + jamb), pal.door_frame),
               pal.door_frame}});
    // The side room beyond the doorway.
    const double ox = right ? x1 : x0, far = right ? x1 + room_d : x0 - room_d;
    const double rx0 = std::min(ox, far), rx1 = std::max(ox, far);
    const double rz0 = d.z0 - 1.0, rz1 = d.z1 + 1.0;
    w->Box("side_room_floor_" + n, SemanticClass::kFloor, V3(rx0, -kSlabT, rz0), V3(rx1, 0.0, rz1), pal.floor);
    w->Box("side_room_ceiling_" + n, SemanticClass::kCeiling, V3(rx0, y1, rz0), V3(rx1, y1 + kSlabT, rz1), pal.ceiling);
    w->Box("side_room_wall_far_" + n, SemanticClass::kWall, V3(right ? rx1 - kWallT : rx0, 0.0, rz0),
           V3(right ? rx1 : rx0 + kWallT, y1, rz1), pal.wall);
    w->Box("side_room_wall_a_" + n, SemanticClass::kWall, V3(rx0, 0.0, rz0 - kWallT), V3(rx1, y1, rz0), pal.wall);
    w->Box("side_room_wall_b_" + n, SemanticClass::kWall, V3(rx0, 0.0, rz1), V3(rx1, y1, rz1 + kWallT), pal.wall);
    // Leaf hinged at z0 on the room side, swinging into the room.
    const double angle = d.open ? d.leaf_deg : 0.0;
    Eigen::Isometry3d world_from_leaf = Eigen::Isometry3d::Identity();
    world_from_leaf.translate(V3(right ? x1 : x0, 0.0, d.z0));
    // Local x along the doorway (+z world when shut), local z out of the hall.
    const double base_yaw = -kPi / 2;  // local +x -> world +z
    world_from_leaf.rotate(Eigen::AngleAxisd(base_yaw + (right ? 1.0 : -1.0) * angle * kDegToRad, V3::UnitY()));
    a.Object("side_leaf_" + n, SemanticClass::kDoor,
             {{a.Box(V3(0.0, 0.01, right ? -leaf_t : 0.0), V3(d.z1 - d.z0, door_h - 0.005, right ? 0.0 : leaf_t),
                     pal.door_leaf, kFaceAll, world_from_leaf),
               pal.door_leaf}});
    Hazard hz;
    hz.type = d.open ? HazardType::kDoorOpen : HazardType::kDoorClosed;
    hz.a = V3(right ? hw : -hw, 0.0, d.z0);
    hz.b = V3(right ? hw : -hw, 0.0, d.z1);
    hz.height_m = door_h;
    a.AddHazard(hz);
  }
}

HallDraw DrawHall(Rng* rng, RandomType type) {
  HallDraw h;
  h.width_m = R2(rng->Uniform(2.4, 6.0));
  h.ceiling_m = R2(rng->Uniform(2.4, 3.2));
  switch (type) {
    case RandomType::kDropOff:
    case RandomType::kCurb:
      h.end = HallEnd::kDrop;
      h.drop_m = R3(type == RandomType::kCurb ? rng->Uniform(0.05, 0.20) : rng->Uniform(0.20, 1.0));
      break;
    case RandomType::kStairsUp: h.end = HallEnd::kStairsUp; break;
    case RandomType::kStairsDown: h.end = HallEnd::kStairsDown; break;
    case RandomType::kRamp: h.end = HallEnd::kRamp; break;
    case RandomType::kDoor: h.end = HallEnd::kDoorway; break;
    case RandomType::kMixed: {
      const std::vector<HallEnd> ends = {HallEnd::kDrop, HallEnd::kStairsDown, HallEnd::kStairsUp, HallEnd::kRamp};
      h.end = rng->Pick(ends);
      h.drop_m = R3(rng->Uniform(0.10, 1.0));
      break;
    }
    default: WS_CHECK(false, "not a hall type");
  }
  const std::vector<std::string> beyond = {"landing", "wall", "hall", "open"};
  h.beyond = rng->Pick(beyond);
  if (h.beyond == "landing") {
    h.beyond_m = R2(rng->Uniform(0.9, 1.6));
    h.second_drop_m = R3(rng->Uniform(0.2, 0.6));
    h.second_beyond_m = R2(rng->Uniform(2.0, 5.0));
  } else if (h.beyond == "wall") {
    h.beyond_m = R2(rng->Uniform(1.2, 3.5));
  } else if (h.beyond == "hall") {
    h.beyond_m = R2(rng->Uniform(5.0, 12.0));
  } else {
    h.beyond_m = R2(rng->Uniform(16.0, 25.0));
  }
  h.steps = rng->Int(2, 14);
  h.rise_m = R3(rng->Uniform(0.13, 0.20));
  h.run_m = R3(rng->Uniform(0.25, 0.35));
  h.stair_width_m = R2(std::min(h.width_m, rng->Uniform(0.9, 3.0)));
  h.stair_x = R2(rng->Uniform(-1.0, 1.0) * (h.width_m - h.stair_width_m) / 2);
  h.nosing_m = rng->Chance(0.5) ? R3(rng->Uniform(0.01, 0.035)) : 0.0;
  h.landing_m = R2(rng->Uniform(1.0, 3.0));
  h.slope_deg = R2(rng->Uniform(2.0, 10.0));
  h.ramp_length_m = R2(rng->Uniform(1.5, 5.0));
  h.door_width_m = R3(rng->Uniform(0.70, 1.20));
  h.wall_thickness_m = R3(rng->Uniform(0.10, 0.30));
  h.door_x = R2(rng->Uniform(-1.0, 1.0) * std::max(0.0, h.width_m / 2 - h.door_width_m / 2 - 0.2));
  h.leaf_deg = R2(rng->Uniform(60.0, 110.0));
  h.hinge_left = rng->Chance(0.5);
  h.room_depth_m = R2(rng->Uniform(1.5, 6.0));
  h.decoys = rng->Int(0, 2);
  h.edge_angle_deg = R2(rng->Sign() * rng->Uniform(0.0, 40.0));
  h.stop_m = R2(rng->Uniform(0.5, 1.5));
  h.approach_m = R2(rng->Uniform(2.0, 6.0));
  h.lateral_m = R2(rng->Uniform(-0.5, 0.5) * (h.width_m - 1.6));
  // Stairs and doorways are approached at their opening.
  if (h.end == HallEnd::kStairsUp || h.end == HallEnd::kStairsDown) {
    h.lateral_m = R2(h.stair_x + rng->Uniform(-0.3, 0.3) * std::max(0.0, h.stair_width_m - 0.8));
  }
  if (h.end == HallEnd::kDoorway) h.lateral_m = R2(h.door_x + rng->Uniform(-0.15, 0.15));
  return h;
}

void BuildHall(World* w, RandomType type, uint64_t seed, const Palette& pal, PathBuilder* path_out) {
  Rng rng(seed, "hall");
  HallDraw h = DrawHall(&rng, type);
  json& d = *w->description;
  const double hw = h.width_m / 2.0;
  Rng drive_rng(seed, "drive");
  const double speed = drive_rng.Uniform(0.2, 1.2);
  const double spin_rate = drive_rng.Uniform(20.0, 60.0);
  // An approach of at most ~7 s of driving (the suite's cost).
  h.approach_m = R2(std::min(h.approach_m, std::max(1.5, speed * 7.0)));
  json drive;
  Approach approach = PlanApproach(&drive_rng, h, speed, spin_rate, hw - 0.08, &drive);
  const double z_back = R3(approach.back_z + rng.Uniform(0.15, 1.0));
  Assembler& a = w->assembler;

  json hazard = {{"kind", ""}};
  double lowest = 0.0, far_z = 0.0, ceiling = h.ceiling_m;
  const bool stairwell = h.end == HallEnd::kStairsUp || h.end == HallEnd::kStairsDown;
  const double sx0 = h.stair_x - h.stair_width_m / 2, sx1 = h.stair_x + h.stair_width_m / 2;
  switch (h.end) {
    case HallEnd::kDrop: {
      hazard = {{"kind", "drop_off"}, {"drop_m", h.drop_m}, {"beyond", h.beyond}, {"beyond_m", h.beyond_m}};
      w->Box("floor_upper", SemanticClass::kFloor, V3(-hw - kWallT, -h.drop_m, 0.0), V3(hw + kWallT, 0.0, z_back + kWallT),
             pal.floor, kFaceAll & ~kFaceNegZ);
      w->Box("drop_face", SemanticClass::kWall, V3(-hw - kWallT, -h.drop_m, 0.0), V3(hw + kWallT, 0.0, 0.0), pal.wall,
             kFaceNegZ);
      Hazard hz;
      hz.type = HazardType::kDropOff;
      hz.a = V3(-hw, 0.0, 0.0);
      hz.b = V3(hw, 0.0, 0.0);
      hz.depth_m = h.drop_m;
      a.AddHazard(hz);
      lowest = -h.drop_m;
      far_z = -h.beyond_m;
      if (h.beyond == "landing") {
        const double y2 = -h.drop_m - h.second_drop_m;
        w->Box("floor_landing", SemanticClass::kFloor, V3(-hw - kWallT, y2, -h.beyond_m), V3(hw + kWallT, -h.drop_m, 0.0),
               pal.lower_floor, kFaceAll & ~kFaceNegZ);
        w->Box("landing_face", SemanticClass::kWall, V3(-hw - kWallT, y2, -h.beyond_m), V3(hw + kWallT, -h.drop_m, -h.beyond_m),
               pal.wall, kFaceNegZ);
        Hazard second;
        second.type = HazardType::kDropOff;
        second.a = V3(-hw, -h.drop_m, -h.beyond_m);
        second.b = V3(hw, -h.drop_m, -h.beyond_m);
        second.depth_m = h.second_drop_m;
        a.AddHazard(second);
        far_z = -h.beyond_m - h.second_beyond_m;
        lowest = y2;
        w->Box("floor_lower", SemanticClass::kFloor, V3(-hw - kWallT, y2 - kSlabT, far_z - kWallT), V3(hw + kWallT, y2, -h.beyond_m),
               pal.lower_floor);
        hazard["second_drop_m"] = h.second_drop_m;
        hazard["second_beyond_m"] = h.second_beyond_m;
      } else {
        w->Box("floor_lower", SemanticClass::kFloor, V3(-hw - kWallT, lowest - kSlabT, far_z - kWallT), V3(hw + kWallT, lowest, 0.0),
               pal.lower_floor);
      }
      break;
    }
    case HallEnd::kStairsUp:
    case HallEnd::kStairsDown: {
      const bool up = h.end == HallEnd::kStairsUp;
      hazard = {{"kind", up ? "stairs_up" : "stairs_down"}, {"steps", h.steps}, {"rise_m", h.rise_m}, {"run_m", h.run_m},
                {"width_m", h.stair_width_m}, {"x_m", h.stair_x}, {"nosing_m", h.nosing_m}, {"landing_m", h.landing_m}};
      const double total = h.steps * h.rise_m;
      const double flight = (up ? h.steps : h.steps - 1) * h.run_m;
      far_z = -flight - h.landing_m;
      w->Box("floor", SemanticClass::kFloor, V3(-hw - kWallT, up ? -kSlabT : -total, 0.0), V3(hw + kWallT, 0.0, z_back + kWallT),
             pal.floor, up ? kFaceAll : (kFaceAll & ~kFaceNegZ));
      // The hall's end wall around the stairwell opening.
      if (sx0 > -hw + 1e-6) w->Box("end_wall_left", SemanticClass::kWall, V3(-hw, 0.0, -kWallT), V3(sx0, ceiling, 0.0), pal.wall);
      if (sx1 < hw - 1e-6) w->Box("end_wall_right", SemanticClass::kWall, V3(sx1, 0.0, -kWallT), V3(hw, ceiling, 0.0), pal.wall);
      const double top_y = up ? total : 0.0, bottom_y = up ? 0.0 : -total;
      const double well_ceiling = up ? total + h.ceiling_m : ceiling;
      w->Box("stairwell_left", SemanticClass::kWall, V3(sx0 - kWallT, bottom_y, far_z - kWallT), V3(sx0, well_ceiling, 0.0), pal.wall);
      w->Box("stairwell_right", SemanticClass::kWall, V3(sx1, bottom_y, far_z - kWallT), V3(sx1 + kWallT, well_ceiling, 0.0), pal.wall);
      w->Box("stairwell_end", SemanticClass::kWall, V3(sx0, bottom_y, far_z - kWallT), V3(sx1, well_ceiling, far_z), pal.wall);
      w->Box("stairwell_ceiling", SemanticClass::kCeiling, V3(sx0 - kWallT, well_ceiling, far_z - kWallT),
             V3(sx1 + kWallT, well_ceiling + kSlabT, 0.0), pal.ceiling);
      Assembler::Parts treads;
      if (up) {
        for (int i = 0; i < h.steps; ++i) {
          treads.push_back({a.Box(V3(sx0, 0.0, -(i + 1) * h.run_m), V3(sx1, (i + 1) * h.rise_m, -i * h.run_m), pal.stairs),
                            pal.stairs});
          if (h.nosing_m > 0.0) {
            treads.push_back({a.Box(V3(sx0, (i + 1) * h.rise_m - 0.03, -i * h.run_m), V3(sx1, (i + 1) * h.rise_m, -i * h.run_m + h.nosing_m),
                                    pal.stairs),
                              pal.stairs});
          }
        }
        w->assembler.Object("stairs", SemanticClass::kStairs, treads);
        w->Box("landing", SemanticClass::kFloor, V3(sx0, 0.0, far_z), V3(sx1, top_y, -flight), pal.floor);
        Hazard hz;
        hz.type = HazardType::kStairsUp;
        hz.a = V3(sx0, 0.0, 0.0);
        hz.b = V3(sx1, 0.0, 0.0);
        hz.steps = h.steps;
        hz.rise_m = h.rise_m;
        hz.run_m = h.run_m;
        a.AddHazard(hz);
        lowest = 0.0;
      } else {
        // The first riser is the floor block's face in the opening.
        treads.push_back({a.Box(V3(sx0, -h.rise_m, 0.0), V3(sx1, 0.0, 0.0), pal.stairs, kFaceNegZ), pal.stairs});
        for (int k = 1; k < h.steps; ++k) {
          treads.push_back({a.Box(V3(sx0, -total, -k * h.run_m), V3(sx1, -k * h.rise_m, -(k - 1) * h.run_m), pal.stairs),
                            pal.stairs});
        }
        for (int k = 0; k < h.steps && h.nosing_m > 0.0; ++k) {
          treads.push_back({a.Box(V3(sx0, -k * h.rise_m - 0.03, -k * h.run_m - h.nosing_m), V3(sx1, -k * h.rise_m, -k * h.run_m),
                                  k == 0 ? pal.floor : pal.stairs),
                            k == 0 ? pal.floor : pal.stairs});
        }
        w->assembler.Object("stairs", SemanticClass::kStairs, treads);
        w->Box("landing", SemanticClass::kFloor, V3(sx0, -total - kSlabT, far_z), V3(sx1, -total, -flight), pal.lower_floor);
        Hazard hz;
        hz.type = HazardType::kStairsDown;
        hz.a = V3(sx0, 0.0, -h.nosing_m);
        hz.b = V3(sx1, 0.0, -h.nosing_m);
        hz.steps = h.steps;
        hz.rise_m = h.rise_m;
        hz.run_m = h.run_m;
        a.AddHazard(hz);
        lowest = -total;
      }
      break;
    }
    case HallEnd::kRamp: {
      hazard = {{"kind", "ramp"}, {"slope_deg", h.slope_deg}, {"ramp_length_m", h.ramp_length_m}};
      const double top_y = h.ramp_length_m * std::tan(h.slope_deg * kDegToRad), top_z = -h.ramp_length_m;
      far_z = top_z - h.landing_m;
      w->Box("floor", SemanticClass::kFloor, V3(-hw - kWallT, -kSlabT, 0.0), V3(hw + kWallT, 0.0, z_back + kWallT), pal.floor);
      const V3 b0(-hw, 0.0, 0.0), b1(hw, 0.0, 0.0), t0(-hw, top_y, top_z), t1(hw, top_y, top_z);
      const V3 f0(-hw, 0.0, top_z), f1(hw, 0.0, top_z);
      const Eigen::Vector2d rep = a.Repeat(pal.ramp);
      MeshData wedge = PolygonMesh({b0, b1, t1, t0}, rep);
      wedge.Append(PolygonMesh({b0, f0, f1, b1}, rep));
      wedge.Append(PolygonMesh({f0, t0, t1, f1}, rep));
      wedge.Append(PolygonMesh({b0, t0, f0}, rep));
      wedge.Append(PolygonMesh({b1, f1, t1}, rep));
      a.Object("ramp", SemanticClass::kRamp, {{wedge, pal.ramp}});
      w->Box("landing", SemanticClass::kFloor, V3(-hw, 0.0, far_z - kWallT), V3(hw, top_y, top_z), pal.floor);
      ceiling = h.ceiling_m + top_y;
      Hazard hz;
      hz.type = HazardType::kRamp;
      hz.a = b0;
      hz.b = b1;
      hz.slope_deg = h.slope_deg;
      a.AddHazard(hz);
      break;
    }
    case HallEnd::kDoorway: {
      json doors = json::array();
      hazard = {{"kind", "door"}, {"door_width_m", h.door_width_m}, {"wall_thickness_m", h.wall_thickness_m},
                {"room_depth_m", h.room_depth_m}};
      w->Box("floor", SemanticClass::kFloor, V3(-hw - kWallT, -kSlabT, -h.wall_thickness_m), V3(hw + kWallT, 0.0, z_back + kWallT),
             pal.floor);
      far_z = -h.wall_thickness_m - h.room_depth_m;
      w->Box("room_floor", SemanticClass::kFloor, V3(-hw - kWallT, -kSlabT, far_z - kWallT), V3(hw + kWallT, 0.0, -h.wall_thickness_m),
             pal.lower_floor);
      EndPartition(w, &rng, pal, h, hw, ceiling, &doors);
      hazard["doors"] = doors;
      break;
    }
  }
  // The hall's shell (side walls split around side doors in mixed worlds).
  std::vector<SideDoor> side_doors;
  if (type == RandomType::kMixed) {
    const int n = rng.Int(1, 2);
    for (int k = 0; k < n; ++k) {
      SideDoor sd;
      sd.right = rng.Chance(0.5);
      const double width = R3(rng.Uniform(0.7, 1.2));
      const double zc = R2(rng.Uniform(1.2, std::max(1.3, z_back - 1.2)));
      sd.z0 = R3(zc - width / 2), sd.z1 = R3(zc + width / 2);
      sd.open = rng.Chance(0.6);
      sd.leaf_deg = R2(rng.Uniform(60.0, 110.0));
      bool clear = sd.z0 > 0.3 && sd.z1 < z_back - 0.3;
      for (const SideDoor& o : side_doors) clear = clear && (o.right != sd.right || sd.z1 + 0.4 < o.z0 || sd.z0 - 0.4 > o.z1);
      if (clear) side_doors.push_back(sd);
    }
    json described = json::array();
    for (const SideDoor& sd : side_doors) {
      described.push_back({{"side", sd.right ? "right" : "left"}, {"z0", sd.z0}, {"z1", sd.z1}, {"open", sd.open},
                           {"leaf_deg", sd.leaf_deg}});
    }
    hazard["side_doors"] = described;
  }
  // A stairwell has its own walls and ceiling beyond z = 0; the hall ends there.
  const double hall_far = stairwell ? 0.0 : far_z, hall_low = stairwell ? 0.0 : lowest;
  SideWallWithDoors(w, pal, true, hw, hall_far, z_back, hall_low, ceiling, side_doors);
  SideWallWithDoors(w, pal, false, hw, hall_far, z_back, hall_low, ceiling, side_doors);
  w->Box("wall_back", SemanticClass::kWall, V3(-hw, 0.0, z_back), V3(hw, ceiling, z_back + kWallT), pal.wall);
  if (!stairwell) {
    w->Box("wall_end", SemanticClass::kWall, V3(-hw, lowest, far_z - kWallT), V3(hw, ceiling, far_z), pal.wall);
  }
  w->Box("ceiling", SemanticClass::kCeiling, V3(-hw - kWallT, ceiling, hall_far - kWallT),
         V3(hw + kWallT, ceiling + kSlabT, z_back + kWallT), pal.ceiling);
  w->free_space.push_back({-hw, 0.0, hw, z_back});

  // Clutter on the hall floor, clear of the drive; a low box beside a spin.
  json objects = json::array();
  Rng clutter(seed, "clutter");
  const int count = clutter.Int(0, type == RandomType::kMixed ? 5 : 3);
  // Clutter keeps the lane from the stop to the hazard line clear too (an
  // object there would hide the hazard: a different test).
  std::vector<Pose2> lane = approach.samples;
  {
    const Pose2 stop = approach.spin_at ? *approach.spin_at : approach.samples.back();
    const double yaw = stop.yaw_deg * kDegToRad;
    for (double s = 0.05; stop.z - std::cos(yaw) * s > -0.5; s += 0.05) {
      lane.push_back({stop.x - std::sin(yaw) * s, stop.z - std::cos(yaw) * s, stop.yaw_deg});
    }
  }
  Scatter(w, &clutter, pal, lane, {-hw, 0.3, hw, z_back}, count,
          {"low_box", "box", "dark_bin", "person", "pole", "chair", "table"}, 0.0, ceiling, &objects);
  if (approach.spin_at && clutter.Chance(0.6)) BoxBesideSpin(w, &clutter, pal, approach.samples, *approach.spin_at, &objects);
  // Something beyond a drop: boxes on the lower floor.
  if (h.end == HallEnd::kDrop && h.beyond != "landing" && clutter.Chance(0.4)) {
    Scatter(w, &clutter, pal, {}, {-hw, far_z + 0.2, hw, -0.6}, clutter.Int(1, 2), {"box", "dark_bin", "person"}, lowest,
            ceiling, &objects);
  }
  d["hall"] = {{"width_m", h.width_m}, {"ceiling_m", h.ceiling_m}, {"length_m", R3(z_back)}};
  d["hazard"] = hazard;
  d["drive"] = drive;
  d["objects"] = objects;
  *path_out = approach.path;
}

// ------------------------------------------------------------------ the cluttered room

void BuildRoom(World* w, uint64_t seed, const Palette& pal, PathBuilder* path_out) {
  Rng rng(seed, "room");
  json& d = *w->description;
  const double sx = R2(rng.Uniform(4.5, 9.0)), sz = R2(rng.Uniform(5.0, 10.0)), h = R2(rng.Uniform(2.4, 3.2));
  const Rect room{-sx / 2, -sz, sx / 2, 0.0};
  w->free_space.push_back(room);
  Rng drive_rng(seed, "drive");
  const double speed = drive_rng.Uniform(0.2, 1.2), spin_rate = drive_rng.Uniform(20.0, 60.0);
  // A random walk of straights, arcs, stops and spins that stays in the room.
  PathBuilder path(speed, R2(drive_rng.Uniform(-0.3, 0.3) * sx), -0.75, R2(drive_rng.Uniform(-20.0, 20.0)));
  json segments = json::array();
  std::vector<Pose2> spins;
  const int moves = drive_rng.Int(4, 7);
  double driven = 0.0;
  for (int k = 0; k < moves && driven < speed * 8.0; ++k) {
    for (int attempt = 0; attempt < 8; ++attempt) {
      const double pick = drive_rng.Uniform();
      PathBuilder trial = path;
      // The path so far is inside the room: only the new move is checked.
      const size_t last_key = path.Path().size() - 1;
      json seg;
      double length = 0.0;
      if (pick < 0.4) {
        length = drive_rng.Uniform(0.6, 2.5);
        trial.Straight(length);
        seg = {{"straight_m", R2(length)}};
      } else if (pick < 0.75) {
        const double r = drive_rng.Uniform(0.8, 2.5), ang = drive_rng.Sign() * drive_rng.Uniform(20.0, 70.0);
        length = r * std::abs(ang) * kDegToRad;
        trial.Arc(r, ang);
        seg = {{"arc_r_m", R2(r)}, {"arc_deg", R2(ang)}};
      } else if (pick < 0.9) {
        const double ang = drive_rng.Sign() * drive_rng.Uniform(45.0, 180.0);
        trial.Spin(ang, spin_rate);
        seg = {{"spin_deg", R2(ang)}};
      } else {
        const double hold = drive_rng.Uniform(0.5, 2.0);
        trial.Hold(hold);
        seg = {{"hold_s", R2(hold)}};
      }
      if (!FootprintInside(SamplePath(trial.Path(), last_key), {room}, 0.15)) continue;
      if (seg.contains("spin_deg")) spins.push_back({path.x(), path.z(), path.yaw_deg()});
      path = trial;
      driven += length;
      segments.push_back(seg);
      break;
    }
  }
  path.Hold(drive_rng.Uniform(0.3, 1.0));
  const std::vector<Pose2> samples = SamplePath(path.Path());

  w->Box("floor", SemanticClass::kFloor, V3(room.x0 - kWallT, -kSlabT, room.z0 - kWallT), V3(room.x1 + kWallT, 0.0, room.z1 + kWallT),
         pal.floor);
  w->Box("ceiling", SemanticClass::kCeiling, V3(room.x0 - kWallT, h, room.z0 - kWallT), V3(room.x1 + kWallT, h + kSlabT, room.z1 + kWallT),
         pal.ceiling);
  w->Box("wall_left", SemanticClass::kWall, V3(room.x0 - kWallT, 0.0, room.z0 - kWallT), V3(room.x0, h, room.z1 + kWallT), pal.wall);
  w->Box("wall_right", SemanticClass::kWall, V3(room.x1, 0.0, room.z0 - kWallT), V3(room.x1 + kWallT, h, room.z1 + kWallT), pal.wall);
  w->Box("wall_far", SemanticClass::kWall, V3(room.x0, 0.0, room.z0 - kWallT), V3(room.x1, h, room.z0), pal.wall);
  w->Box("wall_back", SemanticClass::kWall, V3(room.x0, 0.0, room.z1), V3(room.x1, h, room.z1 + kWallT), pal.wall);
  // Glass and mirror panels on the walls (glass: a free-standing partition).
  Rng clutter(seed, "clutter");
  json objects = json::array();
  if (clutter.Chance(0.4)) {
    const double x = R2(clutter.Uniform(room.x0 + 0.5, room.x1 - 1.5));
    w->Box("mirror", SemanticClass::kWall, V3(x, 0.4, room.z0), V3(x + 1.0, 1.9, room.z0 + 0.01), pal.mirror);
    objects.push_back({{"kind", "mirror"}, {"x_m", x}});
  }
  if (clutter.Chance(0.4)) {
    for (int attempt = 0; attempt < 20; ++attempt) {
      const double x = R2(clutter.Uniform(room.x0 + 0.3, room.x1 - 1.5)), z = R2(clutter.Uniform(room.z0 + 0.5, room.z1 - 0.5));
      const Rect box{x, z, x + 1.2, z + 0.02};
      if (PathHits(samples, box, 0.2)) continue;
      w->Box("glass_panel", SemanticClass::kGlass, V3(x, 0.0, z), V3(x + 1.2, 2.0, z + 0.02), pal.glass);
      w->occupied.push_back(box);
      objects.push_back({{"kind", "glass_panel"}, {"box_xz", {x, z, x + 1.2, z + 0.02}}});
      break;
    }
  }
  Scatter(w, &clutter, pal, samples, room, clutter.Int(5, 12), {"table", "chair", "low_box", "box", "dark_bin", "person", "pole"},
          0.0, h, &objects);
  for (const Pose2& s : spins) BoxBesideSpin(w, &clutter, pal, samples, s, &objects);
  d["room"] = {{"size_x_m", sx}, {"size_z_m", sz}, {"ceiling_m", h}};
  d["hazard"] = {{"kind", "none"}};
  d["drive"] = {{"speed_mps", R2(speed)}, {"spin_rate_deg_s", R2(spin_rate)}, {"segments", segments}, {"edge_angle_deg", 0.0}};
  d["objects"] = objects;
  *path_out = path;
}

// ------------------------------------------------------------------ the L-shaped corridor

void BuildCorridorL(World* w, uint64_t seed, const Palette& pal, PathBuilder* path_out) {
  Rng rng(seed, "corridor");
  json& d = *w->description;
  const double width = R2(rng.Uniform(1.5, 3.0)), hw = width / 2, h = R2(rng.Uniform(2.4, 3.2));
  const double leg1 = R2(rng.Uniform(5.0, 10.0)), leg2 = R2(rng.Uniform(4.0, 9.0));
  const bool left = rng.Chance(0.5);
  const double m = left ? 1.0 : -1.0;  // x mirror for a right turn
  const double far_z = -leg1, inner_z = far_z + width, end = hw + leg2;
  auto box = [&](const std::string& name, SemanticClass cls, double x0, double y0, double z0, double x1, double y1, double z1,
                 Surface s) {
    const double a = std::min(m * x0, m * x1), b = std::max(m * x0, m * x1);
    w->Box(name, cls, V3(a, y0, z0), V3(b, y1, z1), s);
  };
  // In the left-turn frame (x mirrored for a right turn): leg 1 along -Z in
  // [-hw, hw]; leg 2 along -X in [-end, -hw] x [far_z, inner_z].
  box("floor_1", SemanticClass::kFloor, -hw - kWallT, -kSlabT, far_z - kWallT, hw + kWallT, 0.0, 1.0 + kWallT, pal.floor);
  box("floor_2", SemanticClass::kFloor, -end - kWallT, -kSlabT, far_z - kWallT, -hw - kWallT, 0.0, inner_z + kWallT, pal.floor);
  box("ceiling_1", SemanticClass::kCeiling, -hw - kWallT, h, far_z - kWallT, hw + kWallT, h + kSlabT, 1.0 + kWallT, pal.ceiling);
  box("ceiling_2", SemanticClass::kCeiling, -end - kWallT, h, far_z - kWallT, -hw - kWallT, h + kSlabT, inner_z + kWallT, pal.ceiling);
  box("wall_outer", SemanticClass::kWall, hw, 0.0, far_z - kWallT, hw + kWallT, h, 1.0 + kWallT, pal.wall);
  box("wall_outer_far", SemanticClass::kWall, -end, 0.0, far_z - kWallT, hw, h, far_z, pal.wall);
  box("wall_inner", SemanticClass::kWall, -hw - kWallT, 0.0, inner_z, -hw, h, 1.0 + kWallT, pal.wall);
  box("wall_inner_2", SemanticClass::kWall, -end, 0.0, inner_z, -hw - kWallT, h, inner_z + kWallT, pal.wall);
  box("wall_back", SemanticClass::kWall, -hw, 0.0, 1.0, hw, h, 1.0 + kWallT, pal.wall);
  box("wall_end", SemanticClass::kWall, -end - kWallT, 0.0, far_z - kWallT, -end, h, inner_z + kWallT, pal.wall);
  auto rect = [&](double x0, double z0, double x1, double z1) {
    return Rect{std::min(m * x0, m * x1), z0, std::max(m * x0, m * x1), z1};
  };
  w->free_space.push_back(rect(-hw, far_z, hw, 1.0));
  w->free_space.push_back(rect(-end, far_z, -hw, inner_z));

  Rng drive_rng(seed, "drive");
  const double speed = drive_rng.Uniform(0.2, 1.2), spin_rate = drive_rng.Uniform(20.0, 60.0);
  const double offset = drive_rng.Uniform(-0.25, 0.25) * std::max(0.0, width - 1.2);
  const double radius_draw = drive_rng.Uniform(0.5, 1.5);
  const bool spin = drive_rng.Chance(0.5);
  const double spin_deg = drive_rng.Sign() * drive_rng.Uniform(45.0, 120.0);
  const double end_hold = drive_rng.Uniform(0.3, 1.0);
  // Straight up leg 1 on a lateral offset (from ~4 s before the turn), the
  // 90 degree turn onto leg 2's centre line, down leg 2 as far as ~4 s of
  // driving allows, maybe a spin.
  // Variants that would touch a wall fall back to the centre line, then to
  // no spin.
  auto plan = [&](double x_s, double radius, bool with_spin) {
    const double z_turn = far_z + hw + radius;
    // Start at most ~6 s of driving before the turn (and inside leg 1).
    const double first = std::max(0.2, std::min(0.3 - z_turn, speed * 4.0));
    PathBuilder p(speed, m * x_s, z_turn + first, 0.0);
    p.Straight(first);
    p.Arc(radius, m * 90.0);
    const double avail = (x_s - radius) + end - WheelchairFootprint().front_m - 0.4;
    p.Straight(std::max(0.2, std::min(avail, speed * 4.0)));
    if (with_spin) p.Spin(spin_deg, spin_rate);
    p.Hold(end_hold);
    return p;
  };
  PathBuilder path(speed);
  double radius = std::max(0.4, std::min(hw, radius_draw));
  bool spun = false;
  bool found = false;
  for (int variant = 0; variant < 4 && !found; ++variant) {
    const double x_s = variant == 0 || variant == 2 ? offset : 0.0;
    const bool with_spin = spin && variant < 2;
    const double r = variant < 2 ? radius : hw;
    PathBuilder trial = plan(x_s, r, with_spin);
    if (FootprintInside(SamplePath(trial.Path()), w->free_space, 0.03) || variant == 3) {
      path = trial;
      spun = with_spin;
      radius = r;
      found = true;
    }
  }
  std::vector<Pose2> spins;
  if (spun) {
    // The spin's pose: the keyframe before the spin's first step.
    const json& keys = path.Path();
    const size_t spin_steps = static_cast<size_t>(std::max(1.0, std::ceil(std::abs(spin_deg) / 5.0)));
    const json& k = keys[keys.size() - 2 - spin_steps];
    spins.push_back({k["x"].get<double>(), k["z"].get<double>(), k["yaw_deg"].get<double>()});
  }
  const std::vector<Pose2> samples = SamplePath(path.Path());
  Rng clutter(seed, "clutter");
  json objects = json::array();
  Scatter(w, &clutter, pal, samples, rect(-hw, far_z, hw, 1.0), clutter.Int(0, 3), {"low_box", "box", "dark_bin", "person", "pole"},
          0.0, h, &objects);
  for (const Pose2& s : spins) BoxBesideSpin(w, &clutter, pal, samples, s, &objects);
  d["corridor"] = {{"width_m", width}, {"leg1_m", leg1}, {"leg2_m", leg2}, {"turn", left ? "left" : "right"}, {"ceiling_m", h}};
  d["hazard"] = {{"kind", "none"}};
  d["drive"] = {{"speed_mps", R2(speed)}, {"turn_radius_m", R2(radius)}, {"spin_deg", spun ? R2(spin_deg) : 0.0},
                {"spin_rate_deg_s", R2(spin_rate)}, {"edge_angle_deg", 0.0}};
  d["objects"] = objects;
  *path_out = path;
}

SceneType BuiltTypeOf(RandomType type) {
  switch (type) {
    case RandomType::kDropOff:
    case RandomType::kCurb: return SceneType::kDropOff;
    case RandomType::kStairsUp:
    case RandomType::kStairsDown: return SceneType::kStairs;
    case RandomType::kDoor: return SceneType::kDoor;
    case RandomType::kRamp: return SceneType::kRamp;
    case RandomType::kClutter: return SceneType::kClutter;
    case RandomType::kCorridor:
    case RandomType::kMixed: return SceneType::kDrive;
  }
  return SceneType::kDrive;
}

RandomScene Build(const RandomSceneOptions& options, bool make_textures) {
  std::string why;
  if (!options.Check(&why)) core::ThrowInputError("scene random", why);
  RandomScene out;
  out.seed = options.seed;
  out.type = options.type ? *options.type : RandomTypeOfSeed(options.seed);
  json description = {{"seed", options.seed}, {"type", RandomTypeName(out.type)}, {"fps", options.fps}};
  World w(options, &description);
  w.make_textures = make_textures;
  const Palette pal = DrawPalette(&w, options.seed);
  const json mount = DrawMount(options.seed);
  const json lighting = DrawLighting(options.seed);
  description["mount"] = mount;
  description["lighting"] = lighting;
  PathBuilder path(1.0);
  switch (out.type) {
    case RandomType::kClutter: BuildRoom(&w, options.seed, pal, &path); break;
    case RandomType::kCorridor: BuildCorridorL(&w, options.seed, pal, &path); break;
    default: BuildHall(&w, out.type, options.seed, pal, &path); break;
  }
  out.description = description;
  out.built = w.assembler.Finish({{"type", "random"}, {"random", description}}, {{"lighting", lighting}},
                                 TrajectoryOf(options, out.type, mount, path));
  out.built.type = BuiltTypeOf(out.type);
  for (const Rect& r : w.free_space) out.built.free_space.emplace_back(r.x0, r.z0, r.x1, r.z1);
  return out;
}

}  // namespace

const char* RandomTypeName(RandomType type) {
  switch (type) {
    case RandomType::kDropOff: return "dropoff";
    case RandomType::kCurb: return "curb";
    case RandomType::kStairsUp: return "stairs_up";
    case RandomType::kStairsDown: return "stairs_down";
    case RandomType::kDoor: return "door";
    case RandomType::kRamp: return "ramp";
    case RandomType::kClutter: return "clutter";
    case RandomType::kCorridor: return "corridor";
    case RandomType::kMixed: return "mixed";
  }
  return "invalid";
}

std::vector<RandomType> AllRandomTypes() {
  return {RandomType::kDropOff, RandomType::kCurb,    RandomType::kStairsUp, RandomType::kStairsDown, RandomType::kDoor,
          RandomType::kRamp,    RandomType::kClutter, RandomType::kCorridor, RandomType::kMixed};
}

bool ParseRandomType(const std::string& name, RandomType* out) {
  for (RandomType type : AllRandomTypes()) {
    if (name == RandomTypeName(type)) {
      *out = type;
      return true;
    }
  }
  return false;
}

RandomType RandomTypeOfSeed(uint64_t seed) {
  Rng rng(seed, "type");
  const std::vector<RandomType> types = AllRandomTypes();
  return rng.Pick(types);
}

const std::vector<std::string>& TextureFamilies() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const Family& f : Families()) n.push_back(f.name);
    return n;
  }();
  return names;
}

bool RandomSceneOptions::Check(std::string* why) const {
  if (!std::isfinite(fps) || fps < 1.0 || fps > 120.0) {
    *why = "--fps must be in [1, 120], got " + FormatNumber(fps);
    return false;
  }
  if (texture_px < 32 || texture_px > 1024 || (texture_px & (texture_px - 1)) != 0) {
    *why = "--texture-px must be a power of two in [32, 1024], got " + std::to_string(texture_px);
    return false;
  }
  return true;
}

RandomScene BuildRandomScene(const RandomSceneOptions& options) { return Build(options, true); }

json DescribeRandomScene(const RandomSceneOptions& options) { return Build(options, false).description; }

}  // namespace wheelsight::scenes
