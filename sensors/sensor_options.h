// Strict reading of a sensor's options JSON (flat name -> value), shared by
// every sensor: unknown keys are refused naming the key; numbers are checked
// for range. Options arrive as JSON from the CLI (--mode, --set k=v) and from
// studies that sweep any numeric parameter by name.
#pragma once

#include <nlohmann/json.hpp>
#include <set>
#include <string>

namespace wheelsight::sensors {

class SensorOptionReader {
 public:
  // `sensor` names the sensor in errors ("kinect_v1 option 'ambient_ir': ...").
  SensorOptionReader(const nlohmann::json& options, std::string sensor);
  // Each call marks the key as known; Finish() refuses any key never asked for.
  double Number(const std::string& key, double fallback, double lo, double hi);
  int Integer(const std::string& key, int fallback, int lo, int hi);
  bool Bool(const std::string& key, bool fallback);
  std::string String(const std::string& key, const std::string& fallback, const std::set<std::string>& allowed);
  void Finish() const;

 private:
  const nlohmann::json* Find(const std::string& key);
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const;
  nlohmann::json options_;
  std::string sensor_;
  std::set<std::string> known_;
};

}  // namespace wheelsight::sensors
