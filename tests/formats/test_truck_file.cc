// Tests of the truck parameter files (formats/truck_file.h): the Table 6.1 defaults, the drag
// area rule, the nested powertrain object, the round trip, and the errors with their line and
// column (parse errors converted from nlohmann's byte offset; key errors found in the text).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "formats/atomic_file.h"
#include "formats/truck_file.h"
#include "tests/support/input_error_testing.h"

namespace longhaul {
namespace {

using testing::ScratchFolder;
using testing::ThrowsInputError;

constexpr const char* kFile = "truck.json";

TruckFile Parse(const std::string& text) { return ParseTruck(text, kFile); }

// The values are compared exactly: each default is the same decimal literal as in Table 6.1.
void ExpectTable61(const TruckFile& truck) {
  EXPECT_EQ(truck.params.m, 35737.0);
  EXPECT_EQ(truck.params.J_wheel, 14.0);
  EXPECT_EQ(truck.params.r_wheel, 0.49);
  EXPECT_EQ(truck.A_f, 9.0);
  EXPECT_EQ(truck.C_d, 0.53);
  EXPECT_EQ(truck.params.CdAf, 0.53 * 9.0);
  EXPECT_EQ(truck.params.C_roll, 4.8e-3);
  EXPECT_EQ(truck.params.rho_a, 1.18);
  EXPECT_EQ(truck.params.g, 9.82);
  EXPECT_EQ(truck.params.W, 5.0);
  EXPECT_TRUE(truck.powertrain.is_null());
}

TEST(TruckFile, DefaultsAreTable61) {
  ExpectTable61(DefaultTruck());
  EXPECT_EQ(DefaultTruck().source, "");
  // An empty object gives the same truck.
  const TruckFile empty = Parse("{}");
  ExpectTable61(empty);
  EXPECT_EQ(empty.source, kFile);
}

TEST(TruckFile, DragAreaIsTheProductUnlessGiven) {
  // C_d·A_f = 0.53·9.0 = 4.77 m² by default; here from the given factors.
  const TruckFile factors = Parse(R"({"C_d": 0.6, "A_f": 10})");
  EXPECT_EQ(factors.params.CdAf, 0.6 * 10.0);
  EXPECT_EQ(factors.C_d, 0.6);
  EXPECT_EQ(factors.A_f, 10.0);
  const TruckFile one_factor = Parse(R"({"C_d": 0.6})");
  EXPECT_EQ(one_factor.params.CdAf, 0.6 * 9.0);
  // CdAf overrides the product; the factors are still reported as given.
  const TruckFile overridden = Parse(R"({"CdAf": 5.25, "C_d": 0.6})");
  EXPECT_EQ(overridden.params.CdAf, 5.25);
  EXPECT_EQ(overridden.C_d, 0.6);
  EXPECT_EQ(overridden.A_f, 9.0);
}

TEST(TruckFile, ReadsEveryKeyAndToleratesBomAndCrlf) {
  const TruckFile truck = Parse(
      "\xEF\xBB\xBF{\r\n"
      "  \"description\": \"a lighter truck\",\r\n"
      "  \"m\": 30000, \"J_wheel\": 12, \"r_wheel\": 0.5, \"C_roll\": 0.005,\r\n"
      "  \"rho_a\": 1.2, \"g\": 9.81, \"W\": -3.5\r\n"
      "}");
  EXPECT_EQ(truck.description, "a lighter truck");
  EXPECT_EQ(truck.params.m, 30000.0);
  EXPECT_EQ(truck.params.J_wheel, 12.0);
  EXPECT_EQ(truck.params.r_wheel, 0.5);
  EXPECT_EQ(truck.params.C_roll, 0.005);
  EXPECT_EQ(truck.params.rho_a, 1.2);
  EXPECT_EQ(truck.params.g, 9.81);
  EXPECT_EQ(truck.params.W, -3.5);
}

TEST(TruckFile, PowertrainObjectIsKept) {
  const TruckFile truck = Parse(R"({
  "m": 40000,
  "powertrain": {"gears": [14.9, 11.6, 1.0], "engine": {"max_power": 325000, "m": 1200}}
})");
  ASSERT_TRUE(truck.powertrain.is_object());
  EXPECT_EQ(truck.powertrain["gears"].size(), 3u);
  EXPECT_EQ(truck.powertrain["gears"][1].get<double>(), 11.6);
  EXPECT_EQ(truck.powertrain["engine"]["max_power"].get<double>(), 325000.0);
  // The "m" inside the powertrain is not the truck's mass.
  EXPECT_EQ(truck.params.m, 40000.0);
}

TEST(TruckFile, WriteThenReadGivesTheSameTruck) {
  ScratchFolder folder;
  TruckFile truck;
  truck.params.m = 38123.456789012345;
  truck.params.J_wheel = 13.1;
  truck.params.r_wheel = 0.5012;
  truck.params.CdAf = 4.4444444444444446;  // not C_d·A_f: must survive as the override
  truck.params.C_roll = 5.123e-3;
  truck.params.rho_a = 1.21;
  truck.params.g = 9.81;
  truck.params.W = -1.0 / 3.0;
  truck.A_f = 9.5;
  truck.C_d = 0.5;
  truck.description = "round trip";
  truck.powertrain = nlohmann::json::parse(R"({"gears": [1, 2], "name": "x"})");
  const std::filesystem::path path = folder.path() / "truck.json";
  WriteTruck(path, truck);
  const TruckFile back = ReadTruck(path);
  // nlohmann-json prints the shortest text that reads back to the same double, so exact.
  EXPECT_EQ(back.params.m, truck.params.m);
  EXPECT_EQ(back.params.J_wheel, truck.params.J_wheel);
  EXPECT_EQ(back.params.r_wheel, truck.params.r_wheel);
  EXPECT_EQ(back.params.CdAf, truck.params.CdAf);
  EXPECT_EQ(back.params.C_roll, truck.params.C_roll);
  EXPECT_EQ(back.params.rho_a, truck.params.rho_a);
  EXPECT_EQ(back.params.g, truck.params.g);
  EXPECT_EQ(back.params.W, truck.params.W);
  EXPECT_EQ(back.A_f, truck.A_f);
  EXPECT_EQ(back.C_d, truck.C_d);
  EXPECT_EQ(back.description, truck.description);
  EXPECT_EQ(back.powertrain, truck.powertrain);
  EXPECT_EQ(back.source, path.string());
  EXPECT_EQ(FormatTruck(back), FormatTruck(truck));
  // The default truck round-trips too, with every key written.
  const TruckFile defaults = Parse(FormatTruck(DefaultTruck()));
  ExpectTable61(defaults);
  EXPECT_NE(FormatTruck(DefaultTruck()).find("\"CdAf\": "), std::string::npos);
}

// --- Errors. ----------------------------------------------------------------------------------

TEST(TruckFileErrors, UnknownKeyWithItsLine) {
  EXPECT_TRUE(ThrowsInputError([] { Parse("{\n  \"m\": 35737,\n  \"mass\": 40000\n}"); }, kFile, 3,
                               3, "unknown key 'mass' (allowed: m, J_wheel, r_wheel, A_f, C_d"));
  // A near miss gets a suggestion.
  EXPECT_TRUE(ThrowsInputError([] { Parse(R"({"c_roll": 0.005})"); }, kFile, 1, 2,
                               "did you mean 'C_roll'?"));
  // The key is found at the top level, not inside the powertrain where the same name appears.
  EXPECT_TRUE(ThrowsInputError([] { Parse("{\"powertrain\": {\"mass\": 1},\n\n \"mass\": 2}"); },
                               kFile, 3, 2, "unknown key 'mass'"));
}

TEST(TruckFileErrors, NonNumericValue) {
  EXPECT_TRUE(ThrowsInputError([] { Parse("{\n  \"C_roll\": \"0.005\"\n}"); }, kFile, 2, 3,
                               "the value of 'C_roll' must be a number, not string (\"0.005\")"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(R"({"W": true})"); }, kFile, 1, 2,
                               "the value of 'W' must be a number, not boolean"));
}

TEST(TruckFileErrors, OutOfRangeValues) {
  EXPECT_TRUE(ThrowsInputError([] { Parse("{\"g\": 9.82,\n \"m\": -35737}"); }, kFile, 2, 2,
                               "'m' = -35737 must be positive (the mass in kg)"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(R"({"C_roll": -0.001})"); }, kFile, 1, 2,
                               "'C_roll' = -0.001 must not be negative"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(R"({"W": 60})"); }, kFile, 1, 2,
                               "'W' = 60 is out of range (|W| <= 50 m/s"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(R"({"CdAf": 0})"); }, kFile, 1, 2,
                               "'CdAf' = 0 must be positive"));
  // 1e999 overflows a double: reported at the number itself.
  EXPECT_TRUE(ThrowsInputError([] { Parse("{\n  \"m\":  1e999}"); }, kFile, 2, 9,
                               "value is not finite (1e999 overflows a double)"));
}

TEST(TruckFileErrors, TopLevelNotAnObject) {
  EXPECT_TRUE(ThrowsInputError([] { Parse("\n  [35737, 14]"); }, kFile, 2, 3,
                               "the truck file must be a JSON object ({...}), not array"));
}

TEST(TruckFileErrors, MalformedJsonWithLineAndColumn) {
  // The second comma on line 3 is the error: character 15 of "  \"C_d\": 0.53,,".
  EXPECT_TRUE(ThrowsInputError([] { Parse("{\n  \"m\": 35737,\n  \"C_d\": 0.53,,\n}"); }, kFile, 3,
                               15, "malformed JSON: syntax error while parsing object key"));
  // A missing closing brace is found at the end of the text.
  EXPECT_TRUE(
      ThrowsInputError([] { Parse("{\n  \"m\": 35737\n"); }, kFile, 3, 1, "malformed JSON"));
}

TEST(TruckFileErrors, DuplicateKey) {
  EXPECT_TRUE(ThrowsInputError([] { Parse("{\"m\": 1,\n \"m\": 2}"); }, kFile, 2, 2,
                               "key 'm' appears twice (line 1 too)"));
}

TEST(TruckFileErrors, WrongTypesForDescriptionAndPowertrain) {
  EXPECT_TRUE(ThrowsInputError([] { Parse(R"({"description": 3})"); }, kFile, 1, 2,
                               "'description' must be a string"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(R"({"powertrain": [1]})"); }, kFile, 1, 2,
                               "'powertrain' must be a JSON object"));
}

TEST(TruckFileErrors, EmptyFile) {
  EXPECT_TRUE(ThrowsInputError([] { Parse(""); }, kFile, 0, 0, "the file is empty"));
  EXPECT_TRUE(ThrowsInputError([] { Parse(" \r\n\n"); }, kFile, 0, 0, "the file is empty"));
}

TEST(TruckFileErrors, MissingFile) {
  ScratchFolder folder;
  const std::filesystem::path path = folder.path() / "absent.json";
  EXPECT_TRUE(ThrowsInputError([&] { ReadTruck(path); }, path.string(), 0, 0, "cannot open"));
}

}  // namespace
}  // namespace longhaul
