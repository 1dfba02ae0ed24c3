#include "scenes/scene_builder.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "core/check.h"
#include "scenes/procedural_texture.h"
#include "scenes/scene_assembly.h"

namespace wheelsight::scenes {
namespace {

using namespace assembly;  // NOLINT: the assembly pieces are this file's vocabulary


// ------------------------------------------------------------------ params

struct ParamTable {
  std::vector<SceneParam> params;
  void Add(const std::string& name, double def, double lo, double hi, const std::string& doc, bool integer = false) {
    params.push_back({name, def, lo, hi, integer, doc});
  }
};

// Types whose drive ends by stopping in front of something (a hazard line,
// or the table in the cluttered room).
bool EndsWithApproach(SceneType type) {
  return type == SceneType::kDropOff || type == SceneType::kStairs || type == SceneType::kDoor ||
         type == SceneType::kRamp || type == SceneType::kClutter;
}


using P = std::map<std::string, double>;
using V3 = Eigen::Vector3d;

nlohmann::json TrajectoryJson(const P& p, const PathBuilder& path) {
  return {{"scene", ""},
          {"fps", static_cast<int>(p.at("fps"))},
          {"mount", {{"height_m", p.at("cam_height_m")},
                     {"forward_m", p.at("forward_m")},
                     {"pitch_deg", p.at("pitch_deg")},
                     {"roll_deg", p.at("roll_deg")}}},
          {"path", path.Path()}};
}

void RequireParam(bool ok, const std::string& name, const std::string& rule) {
  if (!ok) core::ThrowInputError("scene param " + name, rule);
}

// Drives straight ahead until the camera's floor point is stop_before_m
// short of a hazard line at z = hazard_z, then holds.
PathBuilder ApproachPath(const P& p, double hazard_z, const std::string& length_name) {
  const double travel = -hazard_z - p.at("stop_before_m") - p.at("forward_m");
  RequireParam(travel >= 1.0, length_name,
               "too short: the chair must drive at least 1 m before stopping " +
                   FormatNumber(p.at("stop_before_m")) + " m before the hazard (travel would be " +
                   FormatNumber(travel) + " m)");
  PathBuilder path(p.at("speed_mps"));
  path.Straight(travel);
  path.Hold(p.at("hold_s"));
  return path;
}

// A straight corridor shell along -Z: floor, ceiling, side walls and the back
// wall behind the start, from z = kBackWallZ to z = z_end (< 0). The side
// walls are from y_bottom to height; the end wall is NOT added.
struct ShellOptions {
  double width_m = 2.0;
  double height_m = 2.6;
  double z_end = -10.0;
  double wall_bottom_y = 0.0;
  bool floor = true;
  bool ceiling = true;
  bool left_wall = true;
};

void CorridorShell(Assembler* a, const ShellOptions& o) {
  const double hw = o.width_m / 2.0;
  if (o.floor) {
    a->Object("floor", SemanticClass::kFloor,
              {{a->Box(V3(-hw - kWallT, -kSlabT, o.z_end), V3(hw + kWallT, 0.0, kBackWallZ + kWallT), Surface::kFloor),
                Surface::kFloor}});
  }
  if (o.ceiling) {
    a->Object("ceiling", SemanticClass::kCeiling,
              {{a->Box(V3(-hw - kWallT, o.height_m, o.z_end - kWallT), V3(hw + kWallT, o.height_m + kSlabT, kBackWallZ + kWallT),
                       Surface::kCeiling),
                Surface::kCeiling}});
  }
  a->Object("wall_right", SemanticClass::kWall,
            {{a->Box(V3(hw, o.wall_bottom_y, o.z_end - kWallT), V3(hw + kWallT, o.height_m, kBackWallZ + kWallT), Surface::kWall),
              Surface::kWall}});
  if (o.left_wall) {
    a->Object("wall_left", SemanticClass::kWall,
              {{a->Box(V3(-hw - kWallT, o.wall_bottom_y, o.z_end - kWallT), V3(-hw, o.height_m, kBackWallZ + kWallT), Surface::kWall),
                Surface::kWall}});
  }
  a->Object("wall_back", SemanticClass::kWall,
            {{a->Box(V3(-hw, 0.0, kBackWallZ), V3(hw, o.height_m, kBackWallZ + kWallT), Surface::kWall), Surface::kWall}});
}

void EndWall(Assembler* a, double width_m, double z_end, double y0, double y1) {
  const double hw = width_m / 2.0;
  a->Object("wall_end", SemanticClass::kWall,
            {{a->Box(V3(-hw, y0, z_end - kWallT), V3(hw, y1, z_end), Surface::kWall), Surface::kWall}});
}

// ------------------------------------------------------------------ scene types

BuiltScene BuildCorridor(const P& p) {
  Assembler a(p);
  const double w = p.at("width_m"), hw = w / 2.0, h = p.at("height_m");
  const double z_end = -(p.at("length_m") - kBackWallZ);
  const double opening = p.at("side_opening_m"), zo = p.at("side_opening_z_m"), depth = p.at("side_opening_depth_m");
  const double travel = p.at("travel_m");
  RequireParam(travel <= p.at("length_m") - kBackWallZ - 2.0, "travel_m",
               "must leave 2 m before the end wall (at most length_m - 3 = " +
                   FormatNumber(p.at("length_m") - 3.0) + ")");
  ShellOptions shell;
  shell.width_m = w;
  shell.height_m = h;
  shell.z_end = z_end;
  shell.left_wall = opening <= 0.0;
  CorridorShell(&a, shell);
  EndWall(&a, w, z_end, 0.0, h);
  a.FreeSpace(-hw, z_end, hw, kBackWallZ);
  if (opening > 0.0) {
    const double z_near = zo + opening / 2.0, z_far = zo - opening / 2.0;
    RequireParam(z_near < -0.5 && z_far > z_end + 0.5, "side_opening_z_m",
                 "the opening must lie inside the corridor, 0.5 m from its ends");
    const double x_in = -hw - kWallT, x_out = -hw - depth;
    a.Object("wall_left_near", SemanticClass::kWall,
             {{a.Box(V3(-hw - kWallT, 0.0, z_near), V3(-hw, h, kBackWallZ + kWallT), Surface::kWall), Surface::kWall}});
    a.Object("wall_left_far", SemanticClass::kWall,
             {{a.Box(V3(-hw - kWallT, 0.0, z_end - kWallT), V3(-hw, h, z_far), Surface::kWall), Surface::kWall}});
    a.Object("alcove_floor", SemanticClass::kFloor,
             {{a.Box(V3(x_out - kWallT, -kSlabT, z_far - kWallT), V3(x_in, 0.0, z_near + kWallT), Surface::kFloor),
               Surface::kFloor}});
    a.Object("alcove_ceiling", SemanticClass::kCeiling,
             {{a.Box(V3(x_out - kWallT, h, z_far - kWallT), V3(x_in, h + kSlabT, z_near + kWallT), Surface::kCeiling),
               Surface::kCeiling}});
    a.Object("alcove_wall_back", SemanticClass::kWall,
             {{a.Box(V3(x_out - kWallT, 0.0, z_far - kWallT), V3(x_out, h, z_near + kWallT), Surface::kWall),
               Surface::kWall}});
    a.Object("alcove_wall_near", SemanticClass::kWall,
             {{a.Box(V3(x_out, 0.0, z_near), V3(x_in, h, z_near + kWallT), Surface::kWall), Surface::kWall}});
    a.Object("alcove_wall_far", SemanticClass::kWall,
             {{a.Box(V3(x_out, 0.0, z_far - kWallT), V3(x_in, h, z_far), Surface::kWall), Surface::kWall}});
    a.FreeSpace(x_out, z_far, -hw, z_near);
  }
  PathBuilder path(p.at("speed_mps"));
  path.Straight(travel);
  path.Hold(p.at("hold_s"));
  return a.Finish(SceneType::kCorridor, p, TrajectoryJson(p, path));
}

BuiltScene BuildDropOff(const P& p) {
  Assembler a(p);
  const double w = p.at("width_m"), hw = w / 2.0, h = p.at("height_m");
  const double edge_z = -p.at("length_m"), drop = p.at("drop_m");
  const double z_end = edge_z - p.at("lower_length_m");
  ShellOptions shell;
  shell.width_m = w;
  shell.height_m = h;
  shell.z_end = z_end;
  shell.wall_bottom_y = -drop;
  shell.floor = false;
  CorridorShell(&a, shell);
  // Upper floor: a solid block from the lower floor up to y = 0, ending at the
  // lip z = edge_z. Its front face is the drop's vertical face, class wall.
  a.Object("floor_upper", SemanticClass::kFloor,
           {{a.Box(V3(-hw - kWallT, -drop, edge_z), V3(hw + kWallT, 0.0, kBackWallZ + kWallT), Surface::kFloor,
                   kFaceAll & ~kFaceNegZ),
             Surface::kFloor}});
  a.Object("drop_face", SemanticClass::kWall,
           {{a.Box(V3(-hw - kWallT, -drop, edge_z), V3(hw + kWallT, 0.0, edge_z), Surface::kWall, kFaceNegZ),
             Surface::kWall}});
  a.Object("floor_lower", SemanticClass::kFloor,
           {{a.Box(V3(-hw - kWallT, -drop - kSlabT, z_end - kWallT), V3(hw + kWallT, -drop, edge_z), Surface::kLowerFloor),
             Surface::kLowerFloor}});
  EndWall(&a, w, z_end, -drop, h);
  Hazard hazard;
  hazard.type = HazardType::kDropOff;
  hazard.a = V3(-hw, 0.0, edge_z);
  hazard.b = V3(hw, 0.0, edge_z);
  hazard.depth_m = drop;
  a.AddHazard(hazard);
  a.FreeSpace(-hw, edge_z, hw, kBackWallZ);
  return a.Finish(SceneType::kDropOff, p, TrajectoryJson(p, ApproachPath(p, edge_z, "length_m")));
}

BuiltScene BuildStairs(const P& p) {
  Assembler a(p);
  const double w = p.at("width_m"), hw = w / 2.0;
  const double edge_z = -p.at("length_m");
  const int steps = static_cast<int>(p.at("steps"));
  const double rise = p.at("rise_m"), run = p.at("run_m");
  const double top_y = steps * rise, top_z = edge_z - steps * run;
  const double z_end = top_z - p.at("landing_m");
  const double h = p.at("height_m") + top_y;  // ceiling stays height_m above the landing
  ShellOptions shell;
  shell.width_m = w;
  shell.height_m = h;
  shell.z_end = z_end;
  shell.floor = false;
  CorridorShell(&a, shell);
  a.Object("floor", SemanticClass::kFloor,
           {{a.Box(V3(-hw - kWallT, -kSlabT, edge_z), V3(hw + kWallT, 0.0, kBackWallZ + kWallT), Surface::kFloor),
             Surface::kFloor}});
  // Step i: a solid block from the floor to its tread at (i + 1) * rise; its
  // riser is the face at z = edge_z - i * run. The last tread is flush with the landing.
  Assembler::Parts treads;
  for (int i = 0; i < steps; ++i) {
    treads.push_back({a.Box(V3(-hw, 0.0, edge_z - (i + 1) * run), V3(hw, (i + 1) * rise, edge_z - i * run),
                            Surface::kStairs),
                      Surface::kStairs});
  }
  a.Object("stairs", SemanticClass::kStairs, treads);
  a.Object("landing", SemanticClass::kFloor,
           {{a.Box(V3(-hw, 0.0, z_end - kWallT), V3(hw, top_y, top_z), Surface::kFloor), Surface::kFloor}});
  EndWall(&a, w, z_end, top_y, h);
  Hazard hazard;
  hazard.type = HazardType::kStairsUp;
  hazard.a = V3(-hw, 0.0, edge_z);
  hazard.b = V3(hw, 0.0, edge_z);
  hazard.steps = steps;
  hazard.rise_m = rise;
  hazard.run_m = run;
  a.AddHazard(hazard);
  a.FreeSpace(-hw, edge_z, hw, kBackWallZ);
  return a.Finish(SceneType::kStairs, p, TrajectoryJson(p, ApproachPath(p, edge_z, "length_m")));
}

BuiltScene BuildDoor(const P& p) {
  Assembler a(p);
  const double w = p.at("width_m"), hw = w / 2.0, h = p.at("height_m");
  const double z_near = -p.at("length_m");
  const double wall_t = p.at("wall_thickness_m");
  const double z_room = z_near - wall_t;  // room-side face of the partition
  const double clear = p.at("door_width_m"), door_h = p.at("door_height_m");
  const double offset = p.at("door_offset_m");
  const double room_w = p.at("room_width_m"), room_d = p.at("room_depth_m");
  const bool open = p.at("open") != 0.0;
  const double jamb = 0.05, proud = 0.01, leaf_t = 0.04;
  const double x0 = offset - clear / 2.0, x1 = offset + clear / 2.0;
  RequireParam(x0 - jamb >= -hw + 0.05 && x1 + jamb <= hw - 0.05, "door_width_m",
               "doorway (with its 5 cm jambs and door_offset_m) must fit inside the corridor width " +
                   FormatNumber(w) + " m");
  RequireParam(room_w >= w, "room_width_m", "must be at least width_m");
  RequireParam(door_h + jamb <= h - 0.05, "door_height_m", "doorway and lintel must be below the ceiling");
  const double room_hw = room_w / 2.0, z_back = z_room - room_d;

  ShellOptions shell;
  shell.width_m = w;
  shell.height_m = h;
  shell.z_end = z_near;
  shell.floor = false;
  CorridorShell(&a, shell);
  a.Object("floor", SemanticClass::kFloor,
           {{a.Box(V3(-hw - kWallT, -kSlabT, z_room), V3(hw + kWallT, 0.0, kBackWallZ + kWallT), Surface::kFloor),
             Surface::kFloor}});
  a.Object("room_floor", SemanticClass::kFloor,
           {{a.Box(V3(-room_hw - kWallT, -kSlabT, z_back - kWallT), V3(room_hw + kWallT, 0.0, z_room), Surface::kFloor),
             Surface::kFloor}});
  a.Object("room_ceiling", SemanticClass::kCeiling,
           {{a.Box(V3(-room_hw - kWallT, h, z_back - kWallT), V3(room_hw + kWallT, h + kSlabT, z_room), Surface::kCeiling),
             Surface::kCeiling}});
  // The partition with the doorway: left and right of the frame, above the lintel.
  a.Object("partition_left", SemanticClass::kWall,
           {{a.Box(V3(-room_hw - kWallT, 0.0, z_room), V3(x0 - jamb, h, z_near), Surface::kWall), Surface::kWall}});
  a.Object("partition_right", SemanticClass::kWall,
           {{a.Box(V3(x1 + jamb, 0.0, z_room), V3(room_hw + kWallT, h, z_near), Surface::kWall), Surface::kWall}});
  a.Object("partition_above", SemanticClass::kWall,
           {{a.Box(V3(x0 - jamb, door_h + jamb, z_room), V3(x1 + jamb, h, z_near), Surface::kWall), Surface::kWall}});
  a.Object("room_wall_left", SemanticClass::kWall,
           {{a.Box(V3(-room_hw - kWallT, 0.0, z_back - kWallT), V3(-room_hw, h, z_room), Surface::kWall), Surface::kWall}});
  a.Object("room_wall_right", SemanticClass::kWall,
           {{a.Box(V3(room_hw, 0.0, z_back - kWallT), V3(room_hw + kWallT, h, z_room), Surface::kWall), Surface::kWall}});
  a.Object("room_wall_back", SemanticClass::kWall,
           {{a.Box(V3(-room_hw, 0.0, z_back - kWallT), V3(room_hw, h, z_back), Surface::kWall), Surface::kWall}});
  // Frame: two jambs and a lintel, 1 cm proud of both wall faces.
  const double fz0 = z_room - proud, fz1 = z_near + proud;
  a.Object("door_frame", SemanticClass::kDoorFrame,
           {{a.Box(V3(x0 - jamb, 0.0, fz0), V3(x0, door_h, fz1), Surface::kDoorFrame), Surface::kDoorFrame},
            {a.Box(V3(x1, 0.0, fz0), V3(x1 + jamb, door_h, fz1), Surface::kDoorFrame), Surface::kDoorFrame},
            {a.Box(V3(x0 - jamb, door_h, fz0), V3(x1 + jamb, door_h + jamb, fz1), Surface::kDoorFrame),
             Surface::kDoorFrame}});
  // Leaf hinged on the left jamb, against the frame's room side; it swings
  // into the room (positive rotation about +Y takes its free edge toward -Z).
  const double angle = open ? p.at("open_deg") * kDegToRad : 0.0;
  Eigen::Isometry3d world_from_leaf = Eigen::Isometry3d::Identity();
  world_from_leaf.translate(V3(x0, 0.0, fz0));
  world_from_leaf.rotate(Eigen::AngleAxisd(angle, V3::UnitY()));
  a.Object("door_leaf", SemanticClass::kDoor,
           {{a.Box(V3(0.0, 0.01, -leaf_t), V3(clear, door_h - 0.005, 0.0), Surface::kDoorLeaf, kFaceAll, world_from_leaf),
             Surface::kDoorLeaf}});
  Hazard hazard;
  hazard.type = open ? HazardType::kDoorOpen : HazardType::kDoorClosed;
  hazard.a = V3(x0, 0.0, z_near);
  hazard.b = V3(x1, 0.0, z_near);
  hazard.height_m = door_h;
  a.AddHazard(hazard);
  a.FreeSpace(-hw, z_near, hw, kBackWallZ);
  return a.Finish(SceneType::kDoor, p, TrajectoryJson(p, ApproachPath(p, z_near, "length_m")));
}

BuiltScene BuildClutter(const P& p) {
  Assembler a(p);
  const double h = p.at("height_m");
  // Room 6 m x 6 m: x in [-3, 3], z in [-5.5, 0.5]; the chair starts 0.5 m
  // from the wall behind it.
  const double x_min = -3.0, x_max = 3.0, z_min = -5.5, z_max = 0.5;
  a.Object("floor", SemanticClass::kFloor,
           {{a.Box(V3(x_min - kWallT, -kSlabT, z_min - kWallT), V3(x_max + kWallT, 0.0, z_max + kWallT), Surface::kFloor),
             Surface::kFloor}});
  a.Object("ceiling", SemanticClass::kCeiling,
           {{a.Box(V3(x_min - kWallT, h, z_min - kWallT), V3(x_max + kWallT, h + kSlabT, z_max + kWallT), Surface::kCeiling),
             Surface::kCeiling}});
  a.Object("wall_left", SemanticClass::kWall,
           {{a.Box(V3(x_min - kWallT, 0.0, z_min - kWallT), V3(x_min, h, z_max + kWallT), Surface::kWall), Surface::kWall}});
  a.Object("wall_right", SemanticClass::kWall,
           {{a.Box(V3(x_max, 0.0, z_min - kWallT), V3(x_max + kWallT, h, z_max + kWallT), Surface::kWall), Surface::kWall}});
  a.Object("wall_far", SemanticClass::kWall,
           {{a.Box(V3(x_min, 0.0, z_min - kWallT), V3(x_max, h, z_min), Surface::kWall), Surface::kWall}});
  a.Object("wall_back", SemanticClass::kWall,
           {{a.Box(V3(x_min, 0.0, z_max), V3(x_max, h, z_max + kWallT), Surface::kWall), Surface::kWall}});
  // Table 1.2 m x 0.8 m against the far wall, top at 0.75 m, legs inset 8 cm:
  // the overhang is the nearest obstacle point when the drive stops in front of it.
  const double tx = 0.0, tz = -4.9, hx = 0.6, hz = 0.4;
  {
    const double inset = 0.08, leg = 0.04;
    Assembler::Parts legs;
    for (double sx : {-1.0, 1.0})
      for (double sz : {-1.0, 1.0}) {
        const double cx = tx + sx * (hx - inset - leg / 2.0), cz = tz + sz * (hz - inset - leg / 2.0);
        legs.push_back({a.Box(V3(cx - leg / 2, 0.0, cz - leg / 2), V3(cx + leg / 2, 0.72, cz + leg / 2), Surface::kMetal),
                        Surface::kMetal});
      }
    a.Group("table", SemanticClass::kObstacle,
            {{"top", {{a.Box(V3(tx - hx, 0.72, tz - hz), V3(tx + hx, 0.75, tz + hz), Surface::kTableTop),
                       Surface::kTableTop}}},
             {"legs", legs}});
  }
  AddChair(&a, "chair_left", tx - hx - 0.25, tz, -90.0);  // faces +X, toward the table
  AddChair(&a, "chair_right", tx + hx + 0.25, tz, 90.0);  // faces -X, toward the table
  a.Object("bin", SemanticClass::kObstacle,
           {{PrismMesh(0.45, -1.5, 0.16, 0.0, 0.40, 16, a.Repeat(Surface::kBin)), Surface::kBin}});
  a.Object("low_box", SemanticClass::kObstacle,
           {{a.Box(V3(-1.05, 0.0, -3.05), V3(-0.65, 0.15, -2.75), Surface::kCardboard), Surface::kCardboard}});
  {
    // A1 poster on the far wall, 5 mm proud; UVs map the image once.
    const double pw = 0.594, ph = 0.841, px = 1.0, py_top = 1.55;
    Eigen::Isometry3d world_from_poster = Eigen::Isometry3d::Identity();
    world_from_poster.translate(V3(px, py_top, z_min));
    a.Object("poster", SemanticClass::kWall,
             {{BoxMesh(V3(0.0, -ph, 0.0), V3(pw, 0.0, 0.005), Eigen::Vector2d(pw, ph), kFaceAll, world_from_poster),
               Surface::kPoster}});
  }
  a.FreeSpace(x_min, z_min, x_max, z_max);
  // Slalom: an S-bend to the left past the bin (right), an S-bend back to the
  // right past the low box (left), then straight at the table, stopping with
  // the camera stop_before_m short of its edge. Each bend is two 30 degree
  // arcs of radius 1.2 m (lateral shift 0.32 m).
  const double r = 1.2, bend = 30.0, bend_dz = 2.0 * r * std::sin(bend * kDegToRad);
  const double first = 0.5, middle = 0.3;
  const double last = -(tz + hz) - p.at("stop_before_m") - p.at("forward_m") - first - middle - 2.0 * bend_dz;
  RequireParam(last >= 0.0, "stop_before_m", "leaves no room for the slalom (at most 1.0)");
  PathBuilder path(p.at("speed_mps"));
  path.Straight(first);
  path.Arc(r, bend);
  path.Arc(r, -bend);
  path.Straight(middle);
  path.Arc(r, -bend);
  path.Arc(r, bend);
  if (last > 1e-9) path.Straight(last);
  path.Hold(p.at("hold_s"));
  return a.Finish(SceneType::kClutter, p, TrajectoryJson(p, path));
}

BuiltScene BuildRamp(const P& p) {
  Assembler a(p);
  const double w = p.at("width_m"), hw = w / 2.0;
  const double edge_z = -p.at("length_m"), slope = p.at("slope_deg");
  const double ramp_len = p.at("ramp_length_m");
  const double top_y = ramp_len * std::tan(slope * kDegToRad), top_z = edge_z - ramp_len;
  const double z_end = top_z - p.at("landing_m");
  const double h = p.at("height_m") + top_y;
  ShellOptions shell;
  shell.width_m = w;
  shell.height_m = h;
  shell.z_end = z_end;
  shell.floor = false;
  CorridorShell(&a, shell);
  a.Object("floor", SemanticClass::kFloor,
           {{a.Box(V3(-hw - kWallT, -kSlabT, edge_z), V3(hw + kWallT, 0.0, kBackWallZ + kWallT), Surface::kFloor),
             Surface::kFloor}});
  // The ramp: a wedge from the bottom edge (y = 0, z = edge_z) up to the
  // landing (y = top_y, z = top_z).
  const V3 b0(-hw, 0.0, edge_z), b1(hw, 0.0, edge_z), t0(-hw, top_y, top_z), t1(hw, top_y, top_z);
  const V3 f0(-hw, 0.0, top_z), f1(hw, 0.0, top_z);
  const Eigen::Vector2d rep = a.Repeat(Surface::kRamp);
  MeshData wedge = PolygonMesh({b0, b1, t1, t0}, rep);  // incline, normal (0, cos, sin)
  wedge.Append(PolygonMesh({b0, f0, f1, b1}, rep));      // bottom, -Y
  wedge.Append(PolygonMesh({f0, t0, t1, f1}, rep));      // back, -Z
  wedge.Append(PolygonMesh({b0, t0, f0}, rep));          // left, -X
  wedge.Append(PolygonMesh({b1, f1, t1}, rep));          // right, +X
  a.Object("ramp", SemanticClass::kRamp, {{wedge, Surface::kRamp}});
  a.Object("landing", SemanticClass::kFloor,
           {{a.Box(V3(-hw, 0.0, z_end - kWallT), V3(hw, top_y, top_z), Surface::kFloor), Surface::kFloor}});
  EndWall(&a, w, z_end, top_y, h);
  Hazard hazard;
  hazard.type = HazardType::kRamp;
  hazard.a = b0;
  hazard.b = b1;
  hazard.slope_deg = slope;
  a.AddHazard(hazard);
  a.FreeSpace(-hw, edge_z, hw, kBackWallZ);
  return a.Finish(SceneType::kRamp, p, TrajectoryJson(p, ApproachPath(p, edge_z, "length_m")));
}

BuiltScene BuildDrive(const P& p) {
  Assembler a(p);
  const double w = p.at("width_m"), hw = w / 2.0, h = p.at("height_m");
  const double far_z = -p.at("leg1_m");          // far wall of the first leg
  const double inner_z = far_z + w;              // inner wall of the second leg
  const double end_x = -p.at("leg2_m");          // end wall of the second leg
  const double radius = p.at("turn_radius_m");
  RequireParam(radius <= hw + 1e-9, "turn_radius_m", "must be at most width_m / 2 = " + FormatNumber(hw));
  RequireParam(inner_z <= -2.0, "leg1_m", "must be at least width_m + 2");
  RequireParam(end_x <= -hw - 3.0, "leg2_m", "must be at least width_m / 2 + 3");
  const auto floorish = [&](const std::string& name, SemanticClass cls, double y0, double y1, Surface s) {
    a.Object(name + "_1", cls,
             {{a.Box(V3(-hw - kWallT, y0, far_z - kWallT), V3(hw + kWallT, y1, kBackWallZ + kWallT), s), s}});
    a.Object(name + "_2", cls,
             {{a.Box(V3(end_x - kWallT, y0, far_z - kWallT), V3(-hw - kWallT, y1, inner_z + kWallT), s), s}});
  };
  floorish("floor", SemanticClass::kFloor, -kSlabT, 0.0, Surface::kFloor);
  floorish("ceiling", SemanticClass::kCeiling, h, h + kSlabT, Surface::kCeiling);
  const auto wall = [&](const std::string& name, const V3& lo, const V3& hi) {
    a.Object(name, SemanticClass::kWall, {{a.Box(lo, hi, Surface::kWall), Surface::kWall}});
  };
  wall("wall_outer_right", V3(hw, 0.0, far_z - kWallT), V3(hw + kWallT, h, kBackWallZ + kWallT));
  wall("wall_outer_far", V3(end_x, 0.0, far_z - kWallT), V3(hw, h, far_z));
  wall("wall_inner_left", V3(-hw - kWallT, 0.0, inner_z), V3(-hw, h, kBackWallZ + kWallT));
  wall("wall_inner_second", V3(end_x, 0.0, inner_z), V3(-hw - kWallT, h, inner_z + kWallT));
  wall("wall_back", V3(-hw, 0.0, kBackWallZ), V3(hw, h, kBackWallZ + kWallT));
  wall("wall_end", V3(end_x - kWallT, 0.0, far_z - kWallT), V3(end_x, h, inner_z + kWallT));
  a.FreeSpace(-hw, far_z, hw, kBackWallZ);
  a.FreeSpace(end_x, far_z, -hw, inner_z);
  // Straight up the first leg's centre line, a 90 degree left turn around the
  // inner corner, then straight down the second leg's centre line.
  const double leg2_center_z = far_z + hw;
  PathBuilder path(p.at("speed_mps"));
  path.Straight(-(leg2_center_z + radius));
  path.Arc(radius, 90.0);
  path.Straight(-radius - (end_x + 2.0));
  path.Hold(p.at("hold_s"));
  return a.Finish(SceneType::kDrive, p, TrajectoryJson(p, path));
}

}  // namespace

// ------------------------------------------------------------------ public API

const char* SceneTypeName(SceneType type) {
  switch (type) {
    case SceneType::kCorridor: return "corridor";
    case SceneType::kDropOff: return "dropoff";
    case SceneType::kStairs: return "stairs";
    case SceneType::kDoor: return "door";
    case SceneType::kClutter: return "clutter";
    case SceneType::kRamp: return "ramp";
    case SceneType::kDrive: return "drive";
  }
  return "invalid";
}

std::vector<SceneType> AllSceneTypes() {
  return {SceneType::kCorridor, SceneType::kDropOff, SceneType::kStairs, SceneType::kDoor,
          SceneType::kClutter,  SceneType::kRamp,    SceneType::kDrive};
}

bool ParseSceneType(const std::string& name, SceneType* out) {
  for (SceneType type : AllSceneTypes()) {
    if (name == SceneTypeName(type)) {
      *out = type;
      return true;
    }
  }
  return false;
}

std::vector<SceneParam> SceneParams(SceneType type) {
  ParamTable t;
  switch (type) {
    case SceneType::kCorridor:
      t.Add("width_m", 2.0, 0.8, 6.0, "corridor clear width (m)");
      t.Add("length_m", 12.0, 5.0, 60.0, "corridor length from the wall behind the start to the end wall (m)");
      t.Add("height_m", 2.6, 2.0, 5.0, "ceiling height (m)");
      t.Add("side_opening_m", 1.2, 0.0, 4.0, "width of an opening in the left wall into an alcove (m), 0 = none");
      t.Add("side_opening_z_m", -5.0, -55.0, -1.0, "z of the opening's centre (m)");
      t.Add("side_opening_depth_m", 1.5, 0.5, 5.0, "depth of the alcove behind the opening (m)");
      t.Add("travel_m", 8.0, 1.0, 55.0, "distance driven straight down the corridor (m)");
      break;
    case SceneType::kDropOff:
      t.Add("width_m", 2.0, 0.8, 6.0, "corridor clear width (m)");
      t.Add("length_m", 8.0, 3.0, 60.0, "distance from the start to the drop's lip, the upper floor ends at z = -length_m (m)");
      t.Add("drop_m", 0.4, 0.02, 3.0, "height of the drop (m); 0.2-0.6 a landing edge, 0.10-0.15 a curb");
      t.Add("lower_length_m", 3.0, 1.0, 20.0, "length of the lower floor beyond the lip (m)");
      t.Add("height_m", 2.6, 2.0, 5.0, "ceiling height above the upper floor (m)");
      break;
    case SceneType::kStairs:
      t.Add("width_m", 1.6, 0.8, 6.0, "stair and corridor width (m)");
      t.Add("length_m", 6.0, 3.0, 60.0, "distance from the start to the first riser, at z = -length_m (m)");
      t.Add("steps", 5, 1, 30, "number of risers (each followed by a tread; the last tread is flush with the landing)", true);
      t.Add("rise_m", 0.17, 0.05, 0.25, "riser height (m); building codes 0.10-0.22");
      t.Add("run_m", 0.28, 0.20, 0.45, "tread depth (m); building codes 0.25-0.35");
      t.Add("landing_m", 1.5, 0.5, 10.0, "depth of the landing at the top (m)");
      t.Add("height_m", 2.6, 2.0, 5.0, "ceiling height above the landing (m)");
      break;
    case SceneType::kDoor:
      t.Add("width_m", 2.0, 1.0, 6.0, "corridor clear width (m)");
      t.Add("length_m", 6.0, 3.0, 60.0, "distance from the start to the partition's near face at z = -length_m (m)");
      t.Add("door_width_m", 0.9, 0.6, 2.0, "clear width between the jambs (m)");
      t.Add("door_height_m", 2.0, 1.8, 2.5, "clear height under the lintel (m)");
      t.Add("door_offset_m", 0.0, -2.5, 2.5, "lateral offset of the doorway's centre (m, +x = right)");
      t.Add("open", 1, 0, 1, "1: leaf swung open into the room (door_open), 0: shut (door_closed)", true);
      t.Add("open_deg", 90.0, 10.0, 110.0, "opening angle of the leaf when open (deg)");
      t.Add("wall_thickness_m", 0.12, 0.10, 0.4, "partition thickness (m)");
      t.Add("room_width_m", 4.0, 1.0, 20.0, "width of the room beyond the door (m)");
      t.Add("room_depth_m", 1.8, 0.5, 20.0, "depth of the room beyond the door (m): the depth step seen through it");
      t.Add("height_m", 2.6, 2.0, 5.0, "ceiling height (m)");
      break;
    case SceneType::kClutter:
      t.Add("height_m", 2.6, 2.0, 5.0, "ceiling height (m)");
      break;
    case SceneType::kRamp:
      t.Add("width_m", 2.0, 0.8, 6.0, "corridor and ramp width (m)");
      t.Add("length_m", 6.0, 3.0, 60.0, "distance from the start to the ramp's bottom edge at z = -length_m (m)");
      t.Add("slope_deg", 5.0, 1.0, 20.0, "incline (deg); accessible ramps are <= 4.8 (1:12)");
      t.Add("ramp_length_m", 3.0, 0.5, 20.0, "horizontal length of the incline (m)");
      t.Add("landing_m", 2.0, 0.5, 10.0, "depth of the landing at the top (m)");
      t.Add("height_m", 2.6, 2.0, 5.0, "ceiling height above the landing (m)");
      break;
    case SceneType::kDrive:
      t.Add("width_m", 2.0, 1.0, 6.0, "corridor clear width (m)");
      t.Add("leg1_m", 6.0, 3.0, 60.0, "first leg: start to its far wall at z = -leg1_m (m)");
      t.Add("leg2_m", 6.0, 4.0, 60.0, "second leg: its end wall at x = -leg2_m (m)");
      t.Add("turn_radius_m", 1.0, 0.3, 3.0, "radius of the 90 degree left turn (m), at most width_m / 2");
      t.Add("height_m", 2.6, 2.0, 5.0, "ceiling height (m)");
      break;
  }
  // Common to every type.
  t.Add("seed", 1, 0, 4294967295.0, "seed of the procedural textures", true);
  t.Add("untextured", 0, 0, 1, "1: walls and ceiling plain white (stereo has nothing to match)", true);
  t.Add("tex_px", 256, 64, 1024, "texture edge length in pixels, a power of two", true);
  t.Add("speed_mps", type == SceneType::kClutter ? 0.6 : 1.0, 0.2, 1.5, "driving speed (m/s); wheelchairs 0.5-1.2");
  t.Add("hold_s", EndsWithApproach(type) ? 1.0 : 0.0, 0.0, 10.0, "standing time at the end of the drive (s)");
  if (EndsWithApproach(type)) {
    t.Add("stop_before_m", 1.0, 0.3, 1.5,
          type == SceneType::kClutter ? "the drive stops with the camera this far before the table's edge (m)"
                                      : "the drive stops with the camera this far before the hazard line (m)");
  }
  t.Add("fps", 30, 1, 120, "trajectory frame rate");
  t.Add("cam_height_m", 0.9, 0.3, 2.0, "camera mount height above the floor (m)");
  t.Add("forward_m", 0.3, 0.0, 1.0, "camera mount ahead of the base origin (m)");
  t.Add("pitch_deg", -20.0, -60.0, 10.0, "camera pitch (deg, negative = looking down)");
  t.Add("roll_deg", 0.0, -20.0, 20.0, "camera roll (deg, positive = clockwise seen from behind)");
  return t.params;
}

std::map<std::string, double> ResolveParams(const SceneSpec& spec) {
  const std::vector<SceneParam> table = SceneParams(spec.type);
  std::map<std::string, double> out;
  for (const SceneParam& param : table) out[param.name] = param.default_value;
  for (const auto& [key, value] : spec.params) {
    const std::string& name = key;  // clang 14 cannot capture a structured binding
    const auto it = std::find_if(table.begin(), table.end(), [&](const SceneParam& q) { return q.name == name; });
    if (it == table.end()) {
      std::string valid;
      for (const SceneParam& q : table) valid += (valid.empty() ? "" : ", ") + q.name;
      core::ThrowInputError("scene param " + key,
                            std::string("unknown for type ") + SceneTypeName(spec.type) + " (valid: " + valid + ")");
    }
    if (!std::isfinite(value) || value < it->min_value || value > it->max_value) {
      core::ThrowInputError("scene param " + key, FormatNumber(value) + " is outside [" + FormatNumber(it->min_value) +
                                                      ", " + FormatNumber(it->max_value) + "]");
    }
    if (it->integer && value != std::floor(value)) {
      core::ThrowInputError("scene param " + key, FormatNumber(value) + " is not an integer");
    }
    out[key] = value;
  }
  const int tex = static_cast<int>(out["tex_px"]);
  if ((tex & (tex - 1)) != 0) core::ThrowInputError("scene param tex_px", FormatNumber(tex) + " is not a power of two");
  return out;
}

SceneSpec ParseSceneSpec(const std::string& type_name, const std::vector<std::string>& key_values) {
  SceneSpec spec;
  if (!ParseSceneType(type_name, &spec.type)) {
    std::string valid;
    for (SceneType type : AllSceneTypes()) valid += (valid.empty() ? "" : "|") + std::string(SceneTypeName(type));
    core::ThrowInputError("--type " + type_name, "unknown scene type (valid: " + valid + ")");
  }
  for (const std::string& kv : key_values) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) core::ThrowInputError("--param " + kv, "expected key=value");
    const std::string key = kv.substr(0, eq), text = kv.substr(eq + 1);
    size_t used = 0;
    double value = 0.0;
    try {
      value = std::stod(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (text.empty() || used != text.size()) core::ThrowInputError("--param " + kv, "value '" + text + "' is not a number");
    if (!spec.params.emplace(key, value).second) core::ThrowInputError("--param " + kv, "key given twice");
  }
  ResolveParams(spec);  // validates keys and ranges now, naming the parameter
  return spec;
}

BuiltScene BuildScene(const SceneSpec& spec) {
  const std::map<std::string, double> p = ResolveParams(spec);
  switch (spec.type) {
    case SceneType::kCorridor: return BuildCorridor(p);
    case SceneType::kDropOff: return BuildDropOff(p);
    case SceneType::kStairs: return BuildStairs(p);
    case SceneType::kDoor: return BuildDoor(p);
    case SceneType::kClutter: return BuildClutter(p);
    case SceneType::kRamp: return BuildRamp(p);
    case SceneType::kDrive: return BuildDrive(p);
  }
  WS_CHECK(false, "unhandled scene type");
  return {};
}

WrittenScene WriteBuiltScene(const BuiltScene& scene, const std::string& scene_path,
                             const std::string& trajectory_path) {
  namespace fs = std::filesystem;
  WrittenScene out;
  out.scene_path = scene_path;
  if (!trajectory_path.empty()) {
    const fs::path traj_dir = fs::absolute(fs::path(trajectory_path)).parent_path();
    const fs::path relative = fs::absolute(fs::path(scene_path)).lexically_normal().lexically_relative(traj_dir.lexically_normal());
    nlohmann::json trajectory = scene.trajectory;
    trajectory["scene"] = relative.empty() ? fs::path(scene_path).filename().string() : relative.generic_string();
    // The scene first: a trajectory never points at a scene that is not there.
    WriteGltf(scene.gltf, scene_path);
    WriteTextFileAtomic(trajectory_path, trajectory.dump(2) + "\n");
    out.trajectory_path = trajectory_path;
  } else {
    WriteGltf(scene.gltf, scene_path);
  }
  return out;
}

SceneSpec DefaultSceneSpec() {
  SceneSpec spec;
  spec.type = SceneType::kDropOff;
  return spec;
}

WrittenScene BuildDefaultScene(const std::string& out_dir) {
  const std::filesystem::path dir(out_dir);
  return WriteBuiltScene(BuildScene(DefaultSceneSpec()), (dir / "default_dropoff.gltf").string(),
                         (dir / "default_dropoff.traj.json").string());
}

std::vector<SuiteEntry> SuiteEntries() {
  auto spec = [](SceneType type, std::map<std::string, double> params) {
    SceneSpec s;
    s.type = type;
    s.params = std::move(params);
    return s;
  };
  return {
      {"corridor", spec(SceneType::kCorridor, {}), "straight textured corridor with an alcove on the left; no hazards"},
      {"corridor_white", spec(SceneType::kCorridor, {{"untextured", 1}}),
       "the same corridor with plain white walls and ceiling: stereo's failure case"},
      {"dropoff_40cm", spec(SceneType::kDropOff, {{"drop_m", 0.4}}), "corridor ending in a 40 cm landing edge"},
      {"dropoff_curb_12cm", spec(SceneType::kDropOff, {{"drop_m", 0.12}}), "corridor ending in a 12 cm curb"},
      {"stairs_up", spec(SceneType::kStairs, {}), "five steps up (0.17 m rise, 0.28 m run) to a landing"},
      {"door_open", spec(SceneType::kDoor, {{"open", 1}}), "0.9 m doorway, leaf open 90 degrees into a room"},
      {"door_closed", spec(SceneType::kDoor, {{"open", 0}}), "0.9 m doorway with the leaf shut"},
      {"clutter", spec(SceneType::kClutter, {}), "6 m x 6 m room with table, two chairs, bin, low box, poster"},
      {"ramp", spec(SceneType::kRamp, {}), "5 degree ramp up to a landing"},
      {"drive_turn", spec(SceneType::kDrive, {}), "L-shaped corridor: straight, 90 degree left turn, straight"},
  };
}

std::vector<WrittenScene> BuildSuite(const std::string& out_dir) {
  const std::filesystem::path dir(out_dir);
  std::vector<WrittenScene> written;
  for (const SuiteEntry& entry : SuiteEntries()) {
    written.push_back(WriteBuiltScene(BuildScene(entry.spec), (dir / (entry.name + ".gltf")).string(),
                                      (dir / (entry.name + ".traj.json")).string()));
  }
  return written;
}

// ------------------------------------------------------------------ geometry helpers

MeshData BoxMesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector2d& uv_repeat_m,
                 unsigned faces, const Eigen::Isometry3d& world_from_local) {
  WS_CHECK((hi.array() >= lo.array()).all(), "box hi below lo");
  WS_CHECK(uv_repeat_m.x() > 0.0 && uv_repeat_m.y() > 0.0, "uv repeat must be positive");
  MeshData mesh;
  // For each face: the fixed axis, the side, and tangent axes a, b with a x b = outward normal.
  struct FaceDef {
    unsigned bit;
    int axis;
    bool positive;
    int a, b;
  };
  static constexpr FaceDef kFaces[6] = {
      {kFaceNegX, 0, false, 2, 1}, {kFacePosX, 0, true, 1, 2}, {kFaceNegY, 1, false, 0, 2},
      {kFacePosY, 1, true, 2, 0},  {kFaceNegZ, 2, false, 1, 0}, {kFacePosZ, 2, true, 0, 1},
  };
  for (const FaceDef& f : kFaces) {
    if (!(faces & f.bit)) continue;
    // Skip degenerate faces (a flat box has zero-area side faces).
    if (hi[f.a] == lo[f.a] || hi[f.b] == lo[f.b]) continue;
    std::vector<Eigen::Vector3d> corners(4);
    const double fixed = f.positive ? hi[f.axis] : lo[f.axis];
    const double as[4] = {lo[f.a], hi[f.a], hi[f.a], lo[f.a]};
    const double bs[4] = {lo[f.b], lo[f.b], hi[f.b], hi[f.b]};
    for (int k = 0; k < 4; ++k) {
      corners[k][f.axis] = fixed;
      corners[k][f.a] = as[k];
      corners[k][f.b] = bs[k];
    }
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
    normal[f.axis] = f.positive ? 1.0 : -1.0;
    AppendPolygon(corners, normal, uv_repeat_m, world_from_local, &mesh);
  }
  return mesh;
}

MeshData PolygonMesh(const std::vector<Eigen::Vector3d>& vertices, const Eigen::Vector2d& uv_repeat_m,
                     const Eigen::Isometry3d& world_from_local) {
  WS_CHECK(vertices.size() >= 3, "polygon needs 3 vertices");
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  // Newell's method: robust for any planar polygon.
  for (size_t i = 0; i < vertices.size(); ++i) {
    const Eigen::Vector3d& p = vertices[i];
    const Eigen::Vector3d& q = vertices[(i + 1) % vertices.size()];
    normal += Eigen::Vector3d((p.y() - q.y()) * (p.z() + q.z()), (p.z() - q.z()) * (p.x() + q.x()),
                              (p.x() - q.x()) * (p.y() + q.y()));
  }
  WS_CHECK(normal.norm() > 1e-12, "degenerate polygon");
  MeshData mesh;
  AppendPolygon(vertices, normal.normalized(), uv_repeat_m, world_from_local, &mesh);
  return mesh;
}

MeshData PrismMesh(double x, double z, double radius_m, double y0, double y1, int sides,
                   const Eigen::Vector2d& uv_repeat_m) {
  WS_CHECK(sides >= 3 && radius_m > 0.0 && y1 > y0, "bad prism");
  std::vector<Eigen::Vector3d> ring0, ring1;
  for (int k = 0; k < sides; ++k) {
    // Counter-clockwise seen from above (+Y): angle increasing from +X toward -Z.
    const double phi = 2.0 * kPi * k / sides;
    ring0.emplace_back(x + radius_m * std::cos(phi), y0, z - radius_m * std::sin(phi));
    ring1.emplace_back(x + radius_m * std::cos(phi), y1, z - radius_m * std::sin(phi));
  }
  MeshData mesh = PolygonMesh(ring1, uv_repeat_m);                           // top, +Y
  mesh.Append(PolygonMesh({ring0.rbegin(), ring0.rend()}, uv_repeat_m));     // bottom, -Y
  for (int k = 0; k < sides; ++k) {
    const int n = (k + 1) % sides;
    mesh.Append(PolygonMesh({ring0[k], ring0[n], ring1[n], ring1[k]}, uv_repeat_m));
  }
  return mesh;
}

}  // namespace wheelsight::scenes
