// One registry of named options (in the spirit of COLMAP's OptionManager):
// every member of an Options struct that a user may set is registered once
// with its dotted name, its type, unit, range and a one-line doc. The
// registry binds to one instance of the struct (pointers to its members), so
//   detect::PipelineOptions options;
//   core::OptionRegistry registry("detect option");
//   detect::RegisterOptions(&options, &registry);
//   registry.Set("detect.ground_plane.inlier_threshold_m", "0.02");
// sets that member, refusing an unknown name (naming it) or a value out of
// range (naming the range). ToJson() records every value actually used, and
// Apply() of that record reproduces the configuration exactly (doubles are
// written in their shortest round-trip form).
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace wheelsight::core {

enum class OptionType { kBool, kInt, kUInt64, kDouble, kString, kEnum };
const char* ToString(OptionType type);

// What `wheelsight options` lists about one option.
struct OptionInfo {
  std::string name;
  OptionType type = OptionType::kDouble;
  std::string unit;                  // "m", "deg", "px", "s", "" (dimensionless)
  double min = -std::numeric_limits<double>::infinity();  // numeric: inclusive range
  double max = std::numeric_limits<double>::infinity();
  std::vector<std::string> choices;  // kEnum, and kString with a fixed set
  std::string doc;
  nlohmann::json value;              // the bound member's current value
};

class OptionRegistry {
 public:
  // `what` prefixes errors: "<what> '<name>': <rule>" (e.g. "kinect_v1 option").
  explicit OptionRegistry(std::string what = "option");
  // Entries capture the registry: it stays where it was built.
  OptionRegistry(const OptionRegistry&) = delete;
  OptionRegistry& operator=(const OptionRegistry&) = delete;
  // Appended to "unknown option" errors, e.g. " (see `wheelsight options`)".
  void set_unknown_hint(std::string hint) { unknown_hint_ = std::move(hint); }

  // Binds a member. Names are unique (a second Add of a name is a programmer
  // error); ranges are inclusive. Each returns *this for chaining.
  OptionRegistry& AddDouble(const std::string& name, double* member, double min, double max, std::string unit,
                            std::string doc);
  OptionRegistry& AddInt(const std::string& name, int* member, int min, int max, std::string unit, std::string doc);
  OptionRegistry& AddUInt64(const std::string& name, uint64_t* member, std::string doc);
  OptionRegistry& AddBool(const std::string& name, bool* member, std::string doc);
  OptionRegistry& AddString(const std::string& name, std::string* member, std::vector<std::string> choices,
                            std::string doc);
  // An enum member set by the names in `choices` (its ToJson value is the name).
  template <typename Enum>
  OptionRegistry& AddEnum(const std::string& name, Enum* member, std::vector<std::pair<std::string, Enum>> choices,
                          std::string doc);

  bool Has(const std::string& name) const { return index_.count(name) > 0; }
  size_t size() const { return entries_.size(); }

  // Sets one option. `value` is a JSON number, bool or string; a string is
  // parsed as --set gives it ("0.02", "true", "ransac"). Throws InputError:
  // unknown name, wrong type, non-finite, out of range, not an integer.
  void Set(const std::string& name, const nlohmann::json& value);
  // Sets every key of a flat {name: value} object (e.g. a recorded ToJson()).
  void Apply(const nlohmann::json& values);
  // "name=value" as given to --set; throws InputError naming `where` when
  // there is no '='.
  void SetAssignment(const std::string& assignment, const std::string& where = "--set");

  nlohmann::json Get(const std::string& name) const;
  // Every option, name -> current value (a flat object, sorted by name).
  nlohmann::json ToJson() const;
  // Every option in registration order.
  std::vector<OptionInfo> List() const;
  // Checks every bound value against its range (a preset or a caller may
  // have written the struct directly); false with the first violation in *why.
  bool CheckRanges(std::string* why) const;

 private:
  struct Entry {
    OptionInfo info;  // info.value unused: Get() reads the member
    std::function<nlohmann::json()> get;
    std::function<void(const nlohmann::json&)> set;  // throws InputError
  };
  Entry& AddEntry(const std::string& name, OptionType type, std::string unit, std::string doc);
  [[noreturn]] void Fail(const std::string& name, const std::string& rule) const;
  double ParseNumber(const std::string& name, const nlohmann::json& value) const;
  bool ParseBool(const std::string& name, const nlohmann::json& value) const;
  std::string ParseText(const std::string& name, const nlohmann::json& value) const;
  void CheckRange(const std::string& name, double value, double min, double max) const;

  std::string what_;
  std::string unknown_hint_ = " (`wheelsight options` lists them)";
  std::vector<Entry> entries_;
  std::map<std::string, size_t> index_;
};

// "a|b|c" of a list of names (for error messages and docs).
std::string JoinChoices(const std::vector<std::string>& choices);

template <typename Enum>
OptionRegistry& OptionRegistry::AddEnum(const std::string& name, Enum* member,
                                        std::vector<std::pair<std::string, Enum>> choices, std::string doc) {
  Entry& entry = AddEntry(name, OptionType::kEnum, "", std::move(doc));
  for (const auto& [text, value] : choices) entry.info.choices.push_back(text);
  entry.get = [member, choices]() -> nlohmann::json {
    for (const auto& [text, value] : choices) {
      if (*member == value) return text;
    }
    return nullptr;  // a value outside the table: CheckRanges reports it
  };
  entry.set = [this, name, member, choices](const nlohmann::json& value) {
    const std::string text = ParseText(name, value);
    for (const auto& [choice, enum_value] : choices) {
      if (text == choice) {
        *member = enum_value;
        return;
      }
    }
    std::vector<std::string> names;
    for (const auto& [choice, enum_value] : choices) names.push_back(choice);
    Fail(name, "'" + text + "' is not one of " + JoinChoices(names));
  };
  return *this;
}

}  // namespace wheelsight::core
