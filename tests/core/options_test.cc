#include "core/options.h"

#include <gtest/gtest.h>

#include "core/check.h"

namespace wheelsight::core {
namespace {

enum class Colour { kRed, kGreen };

struct Sample {
  double length_m = 1.5;
  int count = 3;
  bool on = true;
  uint64_t seed = 7;
  std::string label = "a";
  Colour colour = Colour::kRed;
};

void Register(Sample* s, OptionRegistry* r) {
  r->AddDouble("x.length_m", &s->length_m, 0.0, 10.0, "m", "a length");
  r->AddInt("x.count", &s->count, 1, 100, "", "a count");
  r->AddBool("x.on", &s->on, "a switch");
  r->AddUInt64("x.seed", &s->seed, "a seed");
  r->AddString("x.label", &s->label, {"a", "b"}, "a label");
  r->AddEnum<Colour>("x.colour", &s->colour, {{"red", Colour::kRed}, {"green", Colour::kGreen}}, "a colour");
}

std::string ErrorOf(OptionRegistry* r, const std::string& name, const nlohmann::json& value) {
  try {
    r->Set(name, value);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(OptionRegistry, SetsMembersFromTextAndJson) {
  Sample s;
  OptionRegistry r("test option");
  Register(&s, &r);
  r.Set("x.length_m", "2.25");
  r.Set("x.count", 7);
  r.Set("x.on", "false");
  r.Set("x.seed", "18446744073709551615");
  r.Set("x.label", "b");
  r.Set("x.colour", "green");
  EXPECT_EQ(s.length_m, 2.25);
  EXPECT_EQ(s.count, 7);
  EXPECT_FALSE(s.on);
  EXPECT_EQ(s.seed, 18446744073709551615ull);
  EXPECT_EQ(s.label, "b");
  EXPECT_EQ(s.colour, Colour::kGreen);
  r.Set("x.count", 8.0);  // a whole double (study sweeps give doubles)
  EXPECT_EQ(s.count, 8);
  r.Set("x.on", 1);
  EXPECT_TRUE(s.on);
}

TEST(OptionRegistry, RefusesUnknownNamesAndBadValuesNamingThem) {
  Sample s;
  OptionRegistry r("test option");
  Register(&s, &r);
  EXPECT_EQ(ErrorOf(&r, "x.lenght_m", "1"), "test option 'x.lenght_m': unknown option (`wheelsight options` lists them)");
  EXPECT_EQ(ErrorOf(&r, "x.length_m", "11"), "test option 'x.length_m': must be in [0, 10], got 11");
  EXPECT_EQ(ErrorOf(&r, "x.length_m", "1m"), "test option 'x.length_m': '1m' is not a number");
  EXPECT_EQ(ErrorOf(&r, "x.length_m", "nan"), "test option 'x.length_m': must be finite");
  EXPECT_EQ(ErrorOf(&r, "x.count", "2.5"), "test option 'x.count': must be an integer");
  EXPECT_EQ(ErrorOf(&r, "x.count", "0"), "test option 'x.count': must be in [1, 100], got 0");
  EXPECT_EQ(ErrorOf(&r, "x.on", "yes"), "test option 'x.on': must be true or false");
  EXPECT_EQ(ErrorOf(&r, "x.seed", "-1"), "test option 'x.seed': must be a non-negative integer");
  EXPECT_EQ(ErrorOf(&r, "x.seed", "18446744073709551616"), "test option 'x.seed': must be a non-negative integer");
  EXPECT_EQ(ErrorOf(&r, "x.label", "c"), "test option 'x.label': 'c' is not one of a|b");
  EXPECT_EQ(ErrorOf(&r, "x.colour", "blue"), "test option 'x.colour': 'blue' is not one of red|green");
  // Nothing was changed by the refused values.
  EXPECT_EQ(s.length_m, 1.5);
  EXPECT_EQ(s.count, 3);
  EXPECT_EQ(s.colour, Colour::kRed);
}

TEST(OptionRegistry, RecordReproducesEveryValueExactly) {
  Sample a;
  OptionRegistry ra;
  Register(&a, &ra);
  ra.Set("x.length_m", 0.1 + 0.2);  // not a short decimal
  ra.Set("x.colour", "green");
  const nlohmann::json record = nlohmann::json::parse(ra.ToJson().dump());  // through text, as a file
  Sample b;
  OptionRegistry rb;
  Register(&b, &rb);
  rb.Apply(record);
  EXPECT_EQ(b.length_m, 0.1 + 0.2);
  EXPECT_EQ(rb.ToJson(), ra.ToJson());
  EXPECT_EQ(record.at("x.colour"), "green");
}

TEST(OptionRegistry, ListsInRegistrationOrderAndChecksRanges) {
  Sample s;
  OptionRegistry r("test option");
  Register(&s, &r);
  const std::vector<OptionInfo> list = r.List();
  ASSERT_EQ(list.size(), 6u);
  EXPECT_EQ(list[0].name, "x.length_m");
  EXPECT_EQ(list[0].unit, "m");
  EXPECT_EQ(list[0].min, 0.0);
  EXPECT_EQ(list[0].max, 10.0);
  EXPECT_EQ(list[0].value, 1.5);
  EXPECT_EQ(list[5].choices, (std::vector<std::string>{"red", "green"}));
  std::string why;
  EXPECT_TRUE(r.CheckRanges(&why)) << why;
  s.length_m = 12.0;  // written directly, past the registry
  EXPECT_FALSE(r.CheckRanges(&why));
  EXPECT_NE(why.find("x.length_m"), std::string::npos) << why;
}

TEST(OptionRegistry, AssignmentNeedsAnEqualsSign) {
  Sample s;
  OptionRegistry r;
  Register(&s, &r);
  r.SetAssignment("x.count=9");
  EXPECT_EQ(s.count, 9);
  EXPECT_THROW(r.SetAssignment("x.count"), InputError);
  EXPECT_THROW(r.SetAssignment("=3"), InputError);
}

}  // namespace
}  // namespace wheelsight::core
