// The configuration registry's typed fields: an enumeration key parses only the spellings of its
// table, names them in the error, and prints back what it parsed; custom fields (add_field) and
// the YAML dump go through the same text forms.
#include <gtest/gtest.h>

#include <string>

#include "jp/core/config_registry.h"
#include "jp/core/enum_names.h"

namespace jp {
namespace {

enum class Colour { kRed, kDeepBlue };
constexpr EnumName<Colour> kColourNames[] = {{Colour::kRed, "red"}, {Colour::kDeepBlue, "deep_blue"}};

TEST(EnumNames, ParseAndPrintRoundTripAndUnknownIsNullopt) {
  for (const auto& n : kColourNames) {
    EXPECT_EQ(parse_enum<Colour>(kColourNames, n.name), n.value);
    EXPECT_STREQ(enum_name<Colour>(kColourNames, n.value), n.name);
  }
  EXPECT_FALSE(parse_enum<Colour>(kColourNames, "Red"));  // no case folding
  EXPECT_FALSE(parse_enum<Colour>(kColourNames, ""));
  EXPECT_STREQ(enum_name<Colour>(kColourNames, static_cast<Colour>(7)), "?");
  EXPECT_EQ(enum_choices<Colour>(kColourNames), "red, deep_blue");
  EXPECT_EQ(enum_choices<Colour>(kColourNames, " | "), "red | deep_blue");
}

TEST(ConfigRegistry, EnumKeysParseTheirSpellingsOnlyAndDumpThem) {
  Colour colour = Colour::kRed;
  int64_t count = 3;
  ConfigRegistry r;
  r.add_enum<Colour>("paint.colour", "the colour", &colour, kColourNames);
  r.add("paint.count", "coats", &count);

  ASSERT_TRUE(r.set("paint.colour", " deep_blue "));
  EXPECT_EQ(colour, Colour::kDeepBlue);
  EXPECT_EQ(r.get("paint.colour").value(), "deep_blue");

  const Status bad = r.set("paint.colour", "green");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.message().find("paint.colour"), std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("'green' is not one of: red, deep_blue"), std::string::npos)
      << bad.message();
  EXPECT_EQ(colour, Colour::kDeepBlue);  // unchanged by a refused value

  ASSERT_TRUE(r.load_yaml_text("paint:\n  colour: red\n", "test.yaml"));
  EXPECT_EQ(colour, Colour::kRed);
  const Status yaml_bad = r.load_yaml_text("paint: {colour: 3}\n", "test.yaml");
  ASSERT_FALSE(yaml_bad);
  EXPECT_NE(yaml_bad.message().find("test.yaml"), std::string::npos) << yaml_bad.message();

  const std::string dump = r.dump_yaml();
  EXPECT_NE(dump.find("colour: red"), std::string::npos) << dump;
  EXPECT_NE(dump.find("the colour: red | deep_blue"), std::string::npos) << dump;  // the choices
  // The dump reads back to the same values.
  colour = Colour::kDeepBlue;
  ASSERT_TRUE(r.load_yaml_text(dump, "dump"));
  EXPECT_EQ(colour, Colour::kRed);
}

TEST(ConfigRegistry, CustomFieldsUseTheirOwnParser) {
  std::string even = "2";
  ConfigRegistry r;
  r.add_field(
      "n.even", "an even number",
      [&](std::string_view text) -> Status {
        const std::string t = trim_blanks(text);
        if (t.empty() || (t.back() - '0') % 2 != 0) return Error{"'" + t + "' is not even"};
        even = t;
        return {};
      },
      [&] { return even; }, &even);
  ASSERT_TRUE(r.set_assignment("n.even=14"));
  EXPECT_EQ(r.get("n.even").value(), "14");
  const Status bad = r.set_assignment("n.even=3");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.message().find("n.even"), std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("'3' is not even"), std::string::npos) << bad.message();
  EXPECT_EQ(trim_blanks(" \tx y\t "), "x y");
}

// Checks are declared with the key and run by validate(), after every value is in, in
// registration order; the first failure names its key.
TEST(ConfigRegistry, ChecksDeclaredWithTheKeyNameItInValidate) {
  int64_t layers = 4;
  double rate = 0.5;
  double weight = 1.0;
  std::string name = "x";
  ConfigRegistry r;
  r.add("m.layers", "layers", &layers).in(1, 64);
  r.add("m.rate", "a rate", &rate).in(0.0, 1.0);
  r.add("m.weight", "a weight", &weight).at_least(0.0);
  r.add("m.name", "a name", &name).check([](const std::string& n) -> Status {
    return n.empty() ? Error(": empty") : Status{};
  });
  EXPECT_TRUE(r.validate());

  ASSERT_TRUE(r.set("m.layers", "65"));  // set() parses; the range is validate()'s
  Status bad = r.validate();
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.message(), "m.layers must be in [1, 64], got 65");
  ASSERT_TRUE(r.set("m.layers", "1"));
  EXPECT_TRUE(r.validate());

  EXPECT_FALSE(r.set("m.rate", "nan"));  // not a number at all: set() refuses it
  ASSERT_TRUE(r.set("m.rate", "1.5"));
  bad = r.validate();
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.message(), "m.rate must be in [0, 1], got 1.5");
  ASSERT_TRUE(r.set("m.rate", "1"));
  ASSERT_TRUE(r.set("m.weight", "-0.25"));
  bad = r.validate();
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.message(), "m.weight must be a finite number >= 0, got -0.25");
  ASSERT_TRUE(r.set("m.weight", "0"));
  ASSERT_TRUE(r.set("m.name", ""));
  bad = r.validate();
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.message(), "m.name: empty");
  // The first failing key in registration order.
  ASSERT_TRUE(r.set("m.layers", "0"));
  EXPECT_EQ(r.validate().message(), "m.layers must be in [1, 64], got 0");
}

}  // namespace
}  // namespace jp
