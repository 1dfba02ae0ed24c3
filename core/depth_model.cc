#include "core/depth_model.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "core/check.h"
#include "core/file_io.h"

namespace wheelsight::core {
namespace {

// Block-matching disparity noise of a passive stereo camera without a
// better measurement (one sigma, px): the Bumblebee2 model's figure
// (docs/sensors/bumblebee2.md).
constexpr double kPassiveStereoDisparitySigmaPx = 0.25;

template <typename Enum, size_t N>
Enum FromName(const std::string& name, const std::string& where, const char* what,
              const std::pair<const char*, Enum> (&table)[N]) {
  std::string known;
  for (const auto& [text, value] : table) {
    if (name == text) return value;
    known += (known.empty() ? "" : "|") + std::string(text);
  }
  ThrowInputError(where, "unknown " + std::string(what) + " '" + name + "' (" + known + ")");
}

constexpr std::pair<const char*, DepthModality> kModalities[] = {
    {"unknown", DepthModality::kUnknown},           {"structured_light", DepthModality::kStructuredLight},
    {"passive_stereo", DepthModality::kPassiveStereo}, {"active_stereo", DepthModality::kActiveStereo},
    {"tof", DepthModality::kTimeOfFlight},          {"ideal", DepthModality::kIdeal}};
constexpr std::pair<const char*, DepthNoiseLaw> kLaws[] = {
    {"none", DepthNoiseLaw::kNone}, {"quadratic", DepthNoiseLaw::kQuadratic}, {"disparity", DepthNoiseLaw::kDisparity}};
constexpr std::pair<const char*, NoReturnMeaning> kNoReturn[] = {{"unknown", NoReturnMeaning::kUnknown},
                                                                 {"far", NoReturnMeaning::kFar}};

template <typename Enum, size_t N>
const char* NameOf(Enum value, const std::pair<const char*, Enum> (&table)[N]) {
  for (const auto& [text, v] : table) {
    if (v == value) return text;
  }
  return "?";
}

}  // namespace

const char* ToString(DepthModality modality) { return NameOf(modality, kModalities); }
const char* ToString(DepthNoiseLaw law) { return NameOf(law, kLaws); }
const char* ToString(NoReturnMeaning meaning) { return NameOf(meaning, kNoReturn); }

std::vector<std::string> DepthModalityNames() {
  std::vector<std::string> names;
  for (const auto& [text, value] : kModalities) names.push_back(text);
  return names;
}

DepthModality DepthModalityFromString(const std::string& name, const std::string& where) {
  return FromName(name, where, "depth modality", kModalities);
}
DepthNoiseLaw DepthNoiseLawFromString(const std::string& name, const std::string& where) {
  return FromName(name, where, "noise law", kLaws);
}
NoReturnMeaning NoReturnMeaningFromString(const std::string& name, const std::string& where) {
  return FromName(name, where, "no-return meaning", kNoReturn);
}

double DepthModel::DepthNoisePerM() const {
  switch (noise_law) {
    case DepthNoiseLaw::kNone: return 0.0;
    case DepthNoiseLaw::kQuadratic: return noise_per_m;
    case DepthNoiseLaw::kDisparity: return disparity_sigma_px / (focal_px * baseline_m);
  }
  return 0.0;
}

std::string DepthModel::Key() const {
  return std::string(ToString(modality)) + (simulated ? "/simulated" : "/real");
}

void DepthModel::Validate(const std::string& where) const {
  auto bad = [&](const char* field, const std::string& rule) {
    ThrowInputError(where + ": depth_model." + field, rule);
  };
  auto finite_non_negative = [&](const char* field, double v) {
    if (!std::isfinite(v) || v < 0.0) bad(field, "must be finite and >= 0");
  };
  finite_non_negative("baseline_m", baseline_m);
  finite_non_negative("focal_px", focal_px);
  finite_non_negative("disparity_sigma_px", disparity_sigma_px);
  finite_non_negative("subpixel_step_px", subpixel_step_px);
  finite_non_negative("noise_per_m", noise_per_m);
  finite_non_negative("range_min_m", range_min_m);
  finite_non_negative("range_max_m", range_max_m);
  if (range_max_m > 0.0 && range_max_m <= range_min_m) bad("range_max_m", "must be > range_min_m (or 0 = unknown)");
  if (!(frame_rate_hz > 0.0 && frame_rate_hz <= 10000.0)) bad("frame_rate_hz", "must be in (0, 10000]");
  if (noise_law == DepthNoiseLaw::kDisparity && !(focal_px > 0.0 && baseline_m > 0.0)) {
    bad("noise_law", "'disparity' needs focal_px > 0 and baseline_m > 0");
  }
}

bool DepthModel::operator==(const DepthModel& o) const {
  return modality == o.modality && simulated == o.simulated && baseline_m == o.baseline_m &&
         focal_px == o.focal_px && disparity_sigma_px == o.disparity_sigma_px &&
         subpixel_step_px == o.subpixel_step_px && noise_law == o.noise_law && noise_per_m == o.noise_per_m &&
         range_min_m == o.range_min_m && range_max_m == o.range_max_m && frame_rate_hz == o.frame_rate_hz &&
         no_return == o.no_return;
}

void to_json(nlohmann::json& j, const DepthModel& m) {
  j = {{"modality", ToString(m.modality)},
       {"simulated", m.simulated},
       {"baseline_m", m.baseline_m},
       {"focal_px", m.focal_px},
       {"disparity_sigma_px", m.disparity_sigma_px},
       {"subpixel_step_px", m.subpixel_step_px},
       {"noise_law", ToString(m.noise_law)},
       {"noise_per_m", m.noise_per_m},
       {"range_min_m", m.range_min_m},
       {"range_max_m", m.range_max_m},
       {"frame_rate_hz", m.frame_rate_hz},
       {"no_return", ToString(m.no_return)}};
}

void from_json(const nlohmann::json& j, DepthModel& m) {
  const std::string where = "depth_model";
  if (!j.is_object()) ThrowInputError(where, "must be an object");
  static const std::set<std::string> kKeys = {
      "modality",    "simulated",  "baseline_m",  "focal_px",     "disparity_sigma_px", "subpixel_step_px",
      "noise_law",   "noise_per_m", "range_min_m", "range_max_m", "frame_rate_hz",      "no_return"};
  for (const auto& item : j.items()) {
    if (!kKeys.count(item.key())) ThrowInputError(where + "." + item.key(), "unknown field");
  }
  if (!j.contains("modality")) ThrowInputError(where + ".modality", "is required");
  DepthModel out;
  auto text = [&](const char* key) -> std::string {
    const nlohmann::json& v = j.at(key);
    if (!v.is_string()) ThrowInputError(where + "." + key, "must be a string");
    return v.get<std::string>();
  };
  auto number = [&](const char* key, double* value) {
    if (!j.contains(key)) return;
    const nlohmann::json& v = j.at(key);
    if (!v.is_number()) ThrowInputError(where + "." + key, "must be a number");
    *value = v.get<double>();
  };
  out.modality = DepthModalityFromString(text("modality"), where + ".modality");
  if (j.contains("simulated")) {
    if (!j.at("simulated").is_boolean()) ThrowInputError(where + ".simulated", "must be true or false");
    out.simulated = j.at("simulated").get<bool>();
  }
  number("baseline_m", &out.baseline_m);
  number("focal_px", &out.focal_px);
  number("disparity_sigma_px", &out.disparity_sigma_px);
  number("subpixel_step_px", &out.subpixel_step_px);
  if (j.contains("noise_law")) out.noise_law = DepthNoiseLawFromString(text("noise_law"), where + ".noise_law");
  number("noise_per_m", &out.noise_per_m);
  number("range_min_m", &out.range_min_m);
  number("range_max_m", &out.range_max_m);
  number("frame_rate_hz", &out.frame_rate_hz);
  if (j.contains("no_return")) out.no_return = NoReturnMeaningFromString(text("no_return"), where + ".no_return");
  // Validate names the fields as "<where>: depth_model.<field>".
  out.Validate("depth model");
  m = out;
}

DepthModel LoadDepthModel(const std::string& path) {
  const nlohmann::json j = ReadJsonFile(path);
  const nlohmann::json& body = j.is_object() && j.contains("depth_model") ? j.at("depth_model") : j;
  try {
    return body.get<DepthModel>();
  } catch (const InputError& e) {
    ThrowInputError(path, e.what());
  }
}

DepthModel TumDepthModel(double focal_px) {
  DepthModel m;
  m.modality = DepthModality::kStructuredLight;
  m.simulated = false;
  m.baseline_m = 0.075;  // Kinect v1 projector to IR camera (Khoshelham & Oude Elberink 2012)
  m.focal_px = focal_px;
  m.disparity_sigma_px = kKinectV1DepthNoisePerM * focal_px * m.baseline_m;
  m.subpixel_step_px = 0.125;  // the device's 1/8 px disparity unit
  m.noise_law = DepthNoiseLaw::kQuadratic;
  m.noise_per_m = kKinectV1DepthNoisePerM;
  m.range_min_m = 0.5;
  m.range_max_m = 4.5;
  m.frame_rate_hz = 30.0;
  m.no_return = NoReturnMeaning::kFar;
  return m;
}

DepthModel LegacyDepthModel(const std::string& sensor, double focal_px, double baseline_m, double fps) {
  auto starts = [&](const char* prefix) { return sensor.rfind(prefix, 0) == 0; };
  DepthModel m = TumDepthModel(focal_px);
  if (std::isfinite(fps) && fps > 0.0) m.frame_rate_hz = fps;
  if (sensor == "ideal") {
    m = DepthModel();
    m.modality = DepthModality::kIdeal;
    m.simulated = true;
    m.focal_px = focal_px;
    m.frame_rate_hz = std::isfinite(fps) && fps > 0.0 ? fps : 30.0;
    m.no_return = NoReturnMeaning::kFar;
    return m;
  }
  if (sensor == "kinect_v1") {
    m.simulated = true;
    return m;
  }
  const bool sim_stereo = sensor == "bumblebee2";
  if (sim_stereo || sensor == "stereo" || starts("live:stereo")) {
    m.modality = DepthModality::kPassiveStereo;
    m.simulated = sim_stereo;
    m.baseline_m = baseline_m;
    m.disparity_sigma_px = kPassiveStereoDisparitySigmaPx;
    m.subpixel_step_px = 1.0 / 16.0;
    m.noise_law = baseline_m > 0.0 && focal_px > 0.0 ? DepthNoiseLaw::kDisparity : DepthNoiseLaw::kNone;
    m.noise_per_m = 0.0;
    m.range_min_m = 0.5;
    m.range_max_m = 4.5;
    m.no_return = NoReturnMeaning::kUnknown;
    return m;
  }
  if (sensor == "tum" || sensor == "kinect" || starts("live:kinect") || starts("live:openni") || starts("openni2")) {
    return m;  // a real Kinect v1 class device
  }
  m.modality = DepthModality::kUnknown;
  return m;
}

int FramesIn(double seconds, double frame_rate_hz) {
  WS_CHECK(std::isfinite(seconds) && std::isfinite(frame_rate_hz) && frame_rate_hz > 0.0,
           "FramesIn(" << seconds << ", " << frame_rate_hz << ")");
  return std::max(0, static_cast<int>(std::lround(seconds * frame_rate_hz)));
}

}  // namespace wheelsight::core
