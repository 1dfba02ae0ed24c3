#include "sensors/sensor_options.h"

#include <cmath>
#include <sstream>

#include "core/check.h"

namespace wheelsight::sensors {

SensorOptionReader::SensorOptionReader(const nlohmann::json& options, std::string sensor)
    : options_(options.is_null() ? nlohmann::json::object() : options), sensor_(std::move(sensor)) {
  if (!options_.is_object()) core::ThrowInputError(sensor_ + " options", "expected an object of name: value");
}

void SensorOptionReader::Fail(const std::string& key, const std::string& what) const {
  core::InputErrorAt::Option(sensor_)(key, what);
}

const nlohmann::json* SensorOptionReader::Find(const std::string& key) {
  known_.insert(key);
  return options_.contains(key) ? &options_.at(key) : nullptr;
}

double SensorOptionReader::Number(const std::string& key, double fallback, double lo, double hi) {
  const nlohmann::json* v = Find(key);
  if (!v) return fallback;
  double x = 0;
  if (v->is_number()) {
    x = v->get<double>();
  } else if (v->is_string()) {  // "--set key=value" arrives as text
    const std::string text = v->get<std::string>();
    char* end = nullptr;
    x = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0') Fail(key, "'" + text + "' is not a number");
  } else {
    Fail(key, "must be a number");
  }
  if (!std::isfinite(x)) Fail(key, "must be finite");
  if (x < lo || x > hi) {
    std::ostringstream range;
    range << "must be in [" << lo << ", " << hi << "], got " << x;
    Fail(key, range.str());
  }
  return x;
}

int SensorOptionReader::Integer(const std::string& key, int fallback, int lo, int hi) {
  const double x = Number(key, fallback, lo, hi);
  if (x != std::floor(x)) Fail(key, "must be an integer");
  return static_cast<int>(x);
}

bool SensorOptionReader::Bool(const std::string& key, bool fallback) {
  const nlohmann::json* v = Find(key);
  if (!v) return fallback;
  if (v->is_boolean()) return v->get<bool>();
  if (v->is_number_integer() && (v->get<int>() == 0 || v->get<int>() == 1)) return v->get<int>() == 1;
  if (v->is_string()) {
    const std::string text = v->get<std::string>();
    if (text == "true" || text == "1") return true;
    if (text == "false" || text == "0") return false;
  }
  Fail(key, "must be true or false");
}

std::string SensorOptionReader::String(const std::string& key, const std::string& fallback,
                                       const std::set<std::string>& allowed) {
  const nlohmann::json* v = Find(key);
  if (!v) return fallback;
  if (!v->is_string()) Fail(key, "must be a string");
  const std::string text = v->get<std::string>();
  if (!allowed.empty() && !allowed.count(text)) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : "|") + a;
    Fail(key, "'" + text + "' is not one of " + list);
  }
  return text;
}

void SensorOptionReader::Finish() const {
  for (const auto& [key, value] : options_.items()) {
    if (!known_.count(key)) core::ThrowInputError(sensor_ + " option '" + key + "'", "unknown option");
  }
}

}  // namespace wheelsight::sensors
