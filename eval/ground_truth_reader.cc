#include "eval/ground_truth_reader.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/check.h"
#include "core/image_io.h"
#include "core/sequence.h"

namespace wheelsight::eval {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

double Number(const json& object, const std::string& key, const std::string& where, const std::string& path) {
  auto it = object.find(key);
  if (it == object.end()) core::ThrowInputError(where, path + key + ": missing");
  if (!it->is_number() || !std::isfinite(it->get<double>())) {
    core::ThrowInputError(where, path + key + ": expected a finite number");
  }
  return it->get<double>();
}

Eigen::Vector3d Vector3(const json& value, const std::string& where, const std::string& field) {
  if (!value.is_array() || value.size() != 3) core::ThrowInputError(where, field + ": expected [x, y, z]");
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    if (!value[k].is_number() || !std::isfinite(value[k].get<double>())) {
      core::ThrowInputError(where, field + ": expected finite numbers");
    }
    v[k] = value[k].get<double>();
  }
  return v;
}

const json& Required(const json& object, const std::string& key, const std::string& where, const std::string& path) {
  auto it = object.find(key);
  if (it == object.end()) core::ThrowInputError(where, path + key + ": missing");
  return *it;
}

std::vector<GtHazard> ReadHazards(const json& list, const std::string& where, const std::string& name) {
  if (!list.is_array()) core::ThrowInputError(where, name + ": expected a list");
  std::vector<GtHazard> hazards;
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string path = name + "[" + std::to_string(i) + "].";
    const json& item = list[i];
    if (!item.is_object()) core::ThrowInputError(where, path + ": expected an object");
    GtHazard h;
    const json& type = Required(item, "type", where, path);
    if (!type.is_string()) core::ThrowInputError(where, path + "type: expected a string");
    h.type = type.get<std::string>();
    if (item.contains("id") && item["id"].is_number_integer()) h.id = item["id"].get<int>();
    h.a_in_floor = Vector3(Required(item, "a_in_floor", where, path), where, path + "a_in_floor");
    h.b_in_floor = Vector3(Required(item, "b_in_floor", where, path), where, path + "b_in_floor");
    h.distance_m = Number(item, "distance_m", where, path);
    h.visible_fraction = Number(item, "visible_fraction", where, path);
    if (h.visible_fraction < 0.0 || h.visible_fraction > 1.0) {
      core::ThrowInputError(where, path + "visible_fraction: must lie in [0, 1]");
    }
    hazards.push_back(h);
  }
  return hazards;
}

}  // namespace

GroundTruthFrame GroundTruthFromJson(const json& j, const std::string& where) {
  if (!j.is_object()) core::ThrowInputError(where, "expected a JSON object");
  GroundTruthFrame truth;
  truth.camera_height_m = Number(j, "camera_height_m", where, "");
  truth.pitch_deg = Number(j, "pitch_deg", where, "");
  truth.roll_deg = Number(j, "roll_deg", where, "");
  truth.floor_normal_in_cam = Vector3(Required(j, "floor_normal_in_cam", where, ""), where, "floor_normal_in_cam");
  truth.floor_offset_m = Number(j, "floor_offset_m", where, "");
  if (j.contains("all_hazards") && !j["all_hazards"].is_null()) {
    truth.hazards = ReadHazards(j["all_hazards"], where, "all_hazards");
  } else {
    truth.hazards = ReadHazards(Required(j, "hazards", where, ""), where, "hazards");
  }
  const json& nearest = Required(j, "nearest_obstacle_m", where, "");
  if (!nearest.is_null()) truth.nearest_obstacle_m = Number(j, "nearest_obstacle_m", where, "");
  if (j.contains("nearest_obstacle_in_floor") && !j["nearest_obstacle_in_floor"].is_null()) {
    truth.nearest_obstacle_in_floor = Vector3(j["nearest_obstacle_in_floor"], where, "nearest_obstacle_in_floor");
  }
  // Optional (sequences written before it lack it: then unknown).
  if (j.contains("nearest_obstacle_all_m")) {
    truth.has_nearest_obstacle_all = true;
    if (!j["nearest_obstacle_all_m"].is_null()) {
      truth.nearest_obstacle_all_m = Number(j, "nearest_obstacle_all_m", where, "");
    }
    if (j.contains("nearest_obstacle_all_in_floor") && !j["nearest_obstacle_all_in_floor"].is_null()) {
      truth.nearest_obstacle_all_in_floor =
          Vector3(j["nearest_obstacle_all_in_floor"], where, "nearest_obstacle_all_in_floor");
    }
  }
  return truth;
}

GroundTruthFrame ReadGroundTruthFrame(const std::string& dir, bool load_images) {
  const std::string where = (fs::path(dir) / "gt.json").string();
  std::ifstream in(where, std::ios::binary);
  if (!in) core::ThrowInputError(where, "missing or unreadable");
  std::stringstream buffer;
  buffer << in.rdbuf();
  json j;
  try {
    j = json::parse(buffer.str());
  } catch (const json::exception& e) {  // parse errors and number overflow (out_of_range.406, e.g. 1e309)
    core::ThrowInputError(where, std::string("invalid JSON: ") + e.what());
  }
  GroundTruthFrame truth = GroundTruthFromJson(j, where);
  if (!load_images) return truth;

  const fs::path pfm = fs::path(dir) / "depth.pfm";
  const fs::path png = fs::path(dir) / "depth.png";
  if (fs::exists(pfm)) {
    truth.depth_m = core::ReadPfm(pfm.string());
    if (truth.depth_m.channels() != 1) core::ThrowInputError(pfm.string(), "expected a 1-channel PFM");
  } else if (fs::exists(png)) {
    cv::Mat raw = core::ReadGrayImage(png.string());
    if (raw.depth() != CV_16U) core::ThrowInputError(png.string(), "expected a 16-bit depth PNG");
    raw.convertTo(truth.depth_m, CV_32F, 1.0 / core::kTumDepthScale);
  } else {
    core::ThrowInputError(dir, "no depth.pfm or depth.png");
  }
  const std::string class_path = (fs::path(dir) / "class.png").string();
  const std::string ground_path = (fs::path(dir) / "ground.png").string();
  truth.class_id = core::ReadGrayImage(class_path);
  if (truth.class_id.depth() != CV_8U) core::ThrowInputError(class_path, "expected an 8-bit class image");
  truth.ground_mask = core::ReadGrayImage(ground_path);
  if (truth.ground_mask.depth() != CV_8U) core::ThrowInputError(ground_path, "expected an 8-bit mask");
  if (truth.class_id.size() != truth.depth_m.size()) {
    core::ThrowInputError(class_path, "size differs from the depth image's");
  }
  if (truth.ground_mask.size() != truth.depth_m.size()) {
    core::ThrowInputError(ground_path, "size differs from the depth image's");
  }
  return truth;
}

}  // namespace wheelsight::eval
