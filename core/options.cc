#include "core/options.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "core/check.h"

namespace wheelsight::core {

const char* ToString(OptionType type) {
  switch (type) {
    case OptionType::kBool: return "bool";
    case OptionType::kInt: return "int";
    case OptionType::kUInt64: return "uint64";
    case OptionType::kDouble: return "double";
    case OptionType::kString: return "string";
    case OptionType::kEnum: return "enum";
  }
  return "?";
}

std::string JoinChoices(const std::vector<std::string>& choices) {
  std::string list;
  for (const std::string& c : choices) list += (list.empty() ? "" : "|") + c;
  return list;
}

OptionRegistry::OptionRegistry(std::string what) : what_(std::move(what)) {}

void OptionRegistry::Fail(const std::string& name, const std::string& rule) const {
  ThrowInputError(what_ + " '" + name + "'", rule);
}

OptionRegistry::Entry& OptionRegistry::AddEntry(const std::string& name, OptionType type, std::string unit,
                                                std::string doc) {
  WS_CHECK(!name.empty() && !index_.count(name), "option '" << name << "' registered twice (or unnamed)");
  index_[name] = entries_.size();
  Entry& entry = entries_.emplace_back();
  entry.info.name = name;
  entry.info.type = type;
  entry.info.unit = std::move(unit);
  entry.info.doc = std::move(doc);
  return entry;
}

double OptionRegistry::ParseNumber(const std::string& name, const nlohmann::json& value) const {
  double x = 0.0;
  if (value.is_number()) {
    x = value.get<double>();
  } else if (value.is_string()) {  // "--set key=value" arrives as text
    const std::string text = value.get<std::string>();
    char* end = nullptr;
    x = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0') Fail(name, "'" + text + "' is not a number");
  } else {
    Fail(name, "must be a number");
  }
  if (!std::isfinite(x)) Fail(name, "must be finite");
  return x;
}

bool OptionRegistry::ParseBool(const std::string& name, const nlohmann::json& value) const {
  if (value.is_boolean()) return value.get<bool>();
  if (value.is_number_integer() && (value.get<int64_t>() == 0 || value.get<int64_t>() == 1)) {
    return value.get<int64_t>() == 1;
  }
  if (value.is_string()) {
    const std::string text = value.get<std::string>();
    if (text == "true" || text == "1") return true;
    if (text == "false" || text == "0") return false;
  }
  Fail(name, "must be true or false");
}

std::string OptionRegistry::ParseText(const std::string& name, const nlohmann::json& value) const {
  if (!value.is_string()) Fail(name, "must be a string");
  return value.get<std::string>();
}

void OptionRegistry::CheckRange(const std::string& name, double value, double min, double max) const {
  if (value < min || value > max) {
    std::ostringstream range;
    range << "must be in [" << min << ", " << max << "], got " << value;
    Fail(name, range.str());
  }
}

OptionRegistry& OptionRegistry::AddDouble(const std::string& name, double* member, double min, double max,
                                          std::string unit, std::string doc) {
  WS_CHECK(member && min <= max, "option '" << name << "': bad registration");
  Entry& entry = AddEntry(name, OptionType::kDouble, std::move(unit), std::move(doc));
  entry.info.min = min;
  entry.info.max = max;
  entry.get = [member] { return nlohmann::json(*member); };
  entry.set = [this, name, member, min, max](const nlohmann::json& value) {
    const double x = ParseNumber(name, value);
    CheckRange(name, x, min, max);
    *member = x;
  };
  return *this;
}

OptionRegistry& OptionRegistry::AddInt(const std::string& name, int* member, int min, int max, std::string unit,
                                       std::string doc) {
  WS_CHECK(member && min <= max, "option '" << name << "': bad registration");
  Entry& entry = AddEntry(name, OptionType::kInt, std::move(unit), std::move(doc));
  entry.info.min = min;
  entry.info.max = max;
  entry.get = [member] { return nlohmann::json(*member); };
  entry.set = [this, name, member, min, max](const nlohmann::json& value) {
    const double x = ParseNumber(name, value);
    if (x != std::floor(x)) Fail(name, "must be an integer");
    CheckRange(name, x, min, max);
    *member = static_cast<int>(x);
  };
  return *this;
}

OptionRegistry& OptionRegistry::AddUInt64(const std::string& name, uint64_t* member, std::string doc) {
  WS_CHECK(member, "option '" << name << "': bad registration");
  Entry& entry = AddEntry(name, OptionType::kUInt64, "", std::move(doc));
  entry.info.min = 0.0;
  entry.info.max = static_cast<double>(std::numeric_limits<uint64_t>::max());
  entry.get = [member] { return nlohmann::json(*member); };
  entry.set = [this, name, member](const nlohmann::json& value) {
    if (value.is_number_unsigned()) {
      *member = value.get<uint64_t>();
      return;
    }
    if (value.is_string()) {  // all digits, no sign: strtoull would wrap "-1"
      const std::string text = value.get<std::string>();
      const bool digits = !text.empty() && text.size() <= 20 &&
                          text.find_first_not_of("0123456789") == std::string::npos;
      errno = 0;
      const unsigned long long x = digits ? std::strtoull(text.c_str(), nullptr, 10) : 0;
      if (!digits || errno == ERANGE) Fail(name, "must be a non-negative integer");
      *member = static_cast<uint64_t>(x);
      return;
    }
    if (value.is_number_integer() && value.get<int64_t>() >= 0) {
      *member = static_cast<uint64_t>(value.get<int64_t>());
      return;
    }
    if (value.is_number_float()) {
      const double x = value.get<double>();
      if (x >= 0 && x == std::floor(x) && x < 1.8e19) {
        *member = static_cast<uint64_t>(x);
        return;
      }
    }
    Fail(name, "must be a non-negative integer");
  };
  return *this;
}

OptionRegistry& OptionRegistry::AddBool(const std::string& name, bool* member, std::string doc) {
  WS_CHECK(member, "option '" << name << "': bad registration");
  Entry& entry = AddEntry(name, OptionType::kBool, "", std::move(doc));
  entry.get = [member] { return nlohmann::json(*member); };
  entry.set = [this, name, member](const nlohmann::json& value) { *member = ParseBool(name, value); };
  return *this;
}

OptionRegistry& OptionRegistry::AddString(const std::string& name, std::string* member,
                                          std::vector<std::string> choices, std::string doc) {
  WS_CHECK(member, "option '" << name << "': bad registration");
  Entry& entry = AddEntry(name, OptionType::kString, "", std::move(doc));
  entry.info.choices = choices;
  entry.get = [member] { return nlohmann::json(*member); };
  entry.set = [this, name, member, choices](const nlohmann::json& value) {
    const std::string text = ParseText(name, value);
    bool allowed = choices.empty();
    for (const std::string& c : choices) allowed = allowed || c == text;
    if (!allowed) Fail(name, "'" + text + "' is not one of " + JoinChoices(choices));
    *member = text;
  };
  return *this;
}

void OptionRegistry::Set(const std::string& name, const nlohmann::json& value) {
  auto it = index_.find(name);
  if (it == index_.end()) Fail(name, "unknown option" + unknown_hint_);
  entries_[it->second].set(value);
}

void OptionRegistry::Apply(const nlohmann::json& values) {
  if (values.is_null()) return;
  if (!values.is_object()) ThrowInputError(what_ + "s", "expected an object of name: value");
  for (const auto& item : values.items()) Set(item.key(), item.value());
}

void OptionRegistry::SetAssignment(const std::string& assignment, const std::string& where) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    ThrowInputError(where, "expected KEY=VALUE, got '" + assignment + "'");
  }
  Set(assignment.substr(0, eq), assignment.substr(eq + 1));
}

nlohmann::json OptionRegistry::Get(const std::string& name) const {
  auto it = index_.find(name);
  if (it == index_.end()) Fail(name, "unknown option" + unknown_hint_);
  return entries_[it->second].get();
}

nlohmann::json OptionRegistry::ToJson() const {
  nlohmann::json j = nlohmann::json::object();
  for (const Entry& e : entries_) j[e.info.name] = e.get();
  return j;
}

std::vector<OptionInfo> OptionRegistry::List() const {
  std::vector<OptionInfo> list;
  list.reserve(entries_.size());
  for (const Entry& e : entries_) {
    list.push_back(e.info);
    list.back().value = e.get();
  }
  return list;
}

bool OptionRegistry::CheckRanges(std::string* why) const {
  for (const Entry& e : entries_) {
    const nlohmann::json v = e.get();
    std::ostringstream rule;
    if (v.is_null()) {
      rule << what_ << " '" << e.info.name << "': value outside " << JoinChoices(e.info.choices);
    } else if ((e.info.type == OptionType::kDouble || e.info.type == OptionType::kInt)) {
      const double x = v.get<double>();
      if (std::isfinite(x) && x >= e.info.min && x <= e.info.max) continue;
      rule << what_ << " '" << e.info.name << "': must be in [" << e.info.min << ", " << e.info.max << "], is " << x;
    } else {
      continue;
    }
    if (why) *why = rule.str();
    return false;
  }
  return true;
}

}  // namespace wheelsight::core
