#include "sensors/sensor.h"

#include <map>

#include "core/check.h"

namespace wheelsight::sensors {
// Factories of the built-in sensors, defined in their own files. Listed here
// explicitly: static self-registration is dropped by the linker from a
// static library. Add one line per new sensor.
std::unique_ptr<Sensor> MakeIdealSensor(const nlohmann::json& options);
std::unique_ptr<Sensor> MakeBumblebee2Sensor(const nlohmann::json& options);
std::unique_ptr<Sensor> MakeKinectV1Sensor(const nlohmann::json& options);

namespace {
std::map<std::string, SensorFactory>& Registry() {
  static std::map<std::string, SensorFactory> registry = {
      {"ideal", &MakeIdealSensor},
      {"bumblebee2", &MakeBumblebee2Sensor},
      {"kinect_v1", &MakeKinectV1Sensor},
  };
  return registry;
}
}  // namespace

std::vector<std::string> SensorNames() {
  std::vector<std::string> names;
  for (const auto& [name, factory] : Registry()) names.push_back(name);
  return names;
}

std::unique_ptr<Sensor> MakeSensor(const std::string& name, const nlohmann::json& options) {
  auto it = Registry().find(name);
  if (it == Registry().end()) {
    std::string known;
    for (const auto& n : SensorNames()) known += (known.empty() ? "" : ", ") + n;
    core::ThrowInputError("--sensor", "unknown sensor '" + name + "' (known: " + known + ")");
  }
  return it->second(options);
}

std::vector<core::OptionInfo> SensorOptionInfo(const std::string& name, const nlohmann::json& options) {
  const std::unique_ptr<Sensor> sensor = MakeSensor(name, options);
  std::vector<core::OptionInfo> list;
  const nlohmann::json parameters = sensor->Parameters();
  for (const auto& [key, value] : parameters.items()) {
    core::OptionInfo info;
    info.name = key;
    info.value = value;
    info.type = value.is_boolean()            ? core::OptionType::kBool
                : value.is_number_unsigned() ? core::OptionType::kUInt64
                : value.is_number_integer()  ? core::OptionType::kInt
                : value.is_number()          ? core::OptionType::kDouble
                                             : core::OptionType::kString;
    info.doc = "see docs/sensors/" + name + ".md";
    list.push_back(info);
  }
  return list;
}

}  // namespace wheelsight::sensors
