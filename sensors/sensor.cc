#include "sensors/sensor.h"

#include <map>

#include "core/check.h"

namespace wheelsight::sensors {
// Factories and option listings of the built-in sensors, defined in their
// own files. Listed here explicitly: static self-registration is dropped by
// the linker from a static library. Add one line per new sensor.
std::unique_ptr<Sensor> MakeIdealSensor(const nlohmann::json& options);
std::unique_ptr<Sensor> MakeBumblebee2Sensor(const nlohmann::json& options);
std::unique_ptr<Sensor> MakeKinectV1Sensor(const nlohmann::json& options);
std::vector<core::OptionInfo> IdealSensorOptionInfo(const nlohmann::json& options);
std::vector<core::OptionInfo> Bumblebee2OptionInfo(const nlohmann::json& options);
std::vector<core::OptionInfo> KinectV1OptionInfo(const nlohmann::json& options);

namespace {
struct SensorEntry {
  SensorFactory make = nullptr;
  SensorOptionLister list_options = nullptr;
};

std::map<std::string, SensorEntry>& Registry() {
  static std::map<std::string, SensorEntry> registry = {
      {"ideal", {&MakeIdealSensor, &IdealSensorOptionInfo}},
      {"bumblebee2", {&MakeBumblebee2Sensor, &Bumblebee2OptionInfo}},
      {"kinect_v1", {&MakeKinectV1Sensor, &KinectV1OptionInfo}},
  };
  return registry;
}

const SensorEntry& Find(const std::string& name) {
  auto it = Registry().find(name);
  if (it == Registry().end()) {
    std::string known;
    for (const auto& n : SensorNames()) known += (known.empty() ? "" : ", ") + n;
    core::ThrowInputError("--sensor", "unknown sensor '" + name + "' (known: " + known + ")");
  }
  return it->second;
}
}  // namespace

std::vector<std::string> SensorNames() {
  std::vector<std::string> names;
  for (const auto& [name, entry] : Registry()) names.push_back(name);
  return names;
}

std::unique_ptr<Sensor> MakeSensor(const std::string& name, const nlohmann::json& options) {
  return Find(name).make(options);
}

std::vector<core::OptionInfo> SensorOptionInfo(const std::string& name, const nlohmann::json& options) {
  return Find(name).list_options(options);
}

}  // namespace wheelsight::sensors
