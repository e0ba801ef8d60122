// Unit parsing and conversion to SI (core/units.hpp): every spelling labs write, brackets,
// micro and middle-dot variants, case rules, unknown units, and channel conversion.
#include "core/units.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

namespace shearrev {
namespace {

struct Case {
  const char* written;
  const char* si_unit;
  double factor;
  Quantity quantity;
};

// Factors are exact decimal definitions; compared with a relative 1e-15 (one or two ulps of
// the double nearest the definition).
const Case kCases[] = {
    {"mPa\u00b7s", "Pa s", 1e-3, Quantity::kViscosity},
    {"mPa.s", "Pa s", 1e-3, Quantity::kViscosity},
    {"mPa s", "Pa s", 1e-3, Quantity::kViscosity},
    {"Pa\u00b7s", "Pa s", 1.0, Quantity::kViscosity},
    {"Pa.s", "Pa s", 1.0, Quantity::kViscosity},
    {"Pa s", "Pa s", 1.0, Quantity::kViscosity},
    {"cP", "Pa s", 1e-3, Quantity::kViscosity},
    {"Pa", "Pa", 1.0, Quantity::kStress},
    {"kPa", "Pa", 1e3, Quantity::kStress},
    {"MPa", "Pa", 1e6, Quantity::kStress},
    {"mPa", "Pa", 1e-3, Quantity::kStress},
    {"g\u00b7cm", "N m", 9.80665e-5, Quantity::kTorque},
    {"g.cm", "N m", 9.80665e-5, Quantity::kTorque},
    {"gf\u00b7cm", "N m", 9.80665e-5, Quantity::kTorque},
    {"\u00b5N\u00b7m", "N m", 1e-6, Quantity::kTorque},  // micro sign U+00B5
    {"\u03bcN\u00b7m", "N m", 1e-6, Quantity::kTorque},  // Greek mu U+03BC
    {"uN.m", "N m", 1e-6, Quantity::kTorque},
    {"mN\u00b7m", "N m", 1e-3, Quantity::kTorque},
    {"N\u00b7m", "N m", 1.0, Quantity::kTorque},
    {"N.m", "N m", 1.0, Quantity::kTorque},
    {"Nm", "N m", 1.0, Quantity::kTorque},
    {"N m", "N m", 1.0, Quantity::kTorque},
    {"%", "1", 0.01, Quantity::kDimensionless},
    {"1", "1", 1.0, Quantity::kDimensionless},
    {"1/s", "1/s", 1.0, Quantity::kShearRate},
    {"s^-1", "1/s", 1.0, Quantity::kShearRate},
    {"s-1", "1/s", 1.0, Quantity::kShearRate},
    {"s\u207b\u00b9", "1/s", 1.0, Quantity::kShearRate},
    {"rad/s", "rad/s", 1.0, Quantity::kAngularFrequency},
    {"Hz", "Hz", 1.0, Quantity::kFrequency},
    {"rad", "rad", 1.0, Quantity::kAngle},
    {"mrad", "rad", 1e-3, Quantity::kAngle},
    {"\u00b0", "rad", std::numbers::pi / 180.0, Quantity::kAngle},
    {"\u00b0C", "degC", 1.0, Quantity::kTemperatureCelsius},
    {"degC", "degC", 1.0, Quantity::kTemperatureCelsius},
    {"C", "degC", 1.0, Quantity::kTemperatureCelsius},
    {"K", "K", 1.0, Quantity::kTemperatureKelvin},
    {"s", "s", 1.0, Quantity::kTime},
    {"ms", "s", 1e-3, Quantity::kTime},
    {"min", "s", 60.0, Quantity::kTime},
    {"mm", "m", 1e-3, Quantity::kLength},
    {"\u00b5m", "m", 1e-6, Quantity::kLength},
    {"[Pa]", "Pa", 1.0, Quantity::kStress},
    {"(mPa\u00b7s)", "Pa s", 1e-3, Quantity::kViscosity},
    {" [ \u00b5N\u00b7m ] ", "N m", 1e-6, Quantity::kTorque},
    {"1/MPa", "1/Pa", 1e-6, Quantity::kCompliance},
    {"pa.s", "Pa s", 1.0, Quantity::kViscosity},  // unambiguous in lower case
};

TEST(ParseUnit, ConvertsEverySpellingLabsWriteToSi) {
  for (const Case& c : kCases) {
    const auto u = parse_unit(c.written);
    ASSERT_TRUE(u.has_value()) << c.written << ": " << u.error().message;
    EXPECT_EQ(u->si_unit, c.si_unit) << c.written;
    EXPECT_NEAR(u->factor, c.factor, 1e-15 * c.factor) << c.written;
    EXPECT_EQ(u->offset, 0.0) << c.written;
    EXPECT_EQ(u->quantity, c.quantity) << c.written;
  }
}

TEST(ParseUnit, TreatsAnEmptyUnitAsNoUnit) {
  for (const char* written : {"", "  ", "[]"}) {
    const auto u = parse_unit(written);
    ASSERT_TRUE(u.has_value()) << written;
    EXPECT_EQ(u->quantity, Quantity::kNone);
    EXPECT_EQ(u->si_unit, "");
    EXPECT_EQ(u->factor, 1.0);
  }
}

TEST(ParseUnit, KeepsMilliAndMegaApartAndRejectsAmbiguousLowerCase) {
  EXPECT_EQ(parse_unit("mPa")->factor, 1e-3);
  EXPECT_EQ(parse_unit("MPa")->factor, 1e6);
  const auto ambiguous = parse_unit("mpa");
  ASSERT_FALSE(ambiguous.has_value());
  EXPECT_EQ(ambiguous.error().code, ErrorCode::kUnsupported);
}

TEST(ParseUnit, NamesAnUnknownUnitInItsError) {
  for (const char* written : {"furlong", "V", "mV", "0xB4453", "N.m/rad"}) {
    const auto u = parse_unit(written);
    ASSERT_FALSE(u.has_value()) << written;
    EXPECT_EQ(u.error().code, ErrorCode::kUnsupported);
    EXPECT_NE(u.error().message.find(std::string("unknown unit '") + written + "'"),
              std::string::npos)
        << u.error().message;
  }
}

TEST(ConvertChannelToSi, ScalesSamplesAndKeepsTheOriginalUnit) {
  Channel c = make_channel("Viscosity", {1250.0, 10.3}, "mPa\u00b7s");
  EXPECT_TRUE(convert_channel_to_si(c));
  EXPECT_EQ(c.unit, "Pa s");
  EXPECT_EQ(c.properties.get("original_unit"), "mPa\u00b7s");
  EXPECT_DOUBLE_EQ(c.samples[0], 1.25);
  EXPECT_DOUBLE_EQ(c.samples[1], 10.3e-3);
}

TEST(ConvertChannelToSi, LeavesSiUnknownAndEmptyUnitsUntouched) {
  Channel si = make_channel("stress", {2.0}, "Pa");
  Channel volts = make_channel("torque", {2.0}, "V");
  Channel none = make_channel("x", {2.0}, "");
  for (Channel* c : {&si, &volts, &none}) {
    const std::string before = c->unit;
    EXPECT_FALSE(convert_channel_to_si(*c)) << before;
    EXPECT_EQ(c->unit, before);
    EXPECT_EQ(c->samples[0], 2.0);
    EXPECT_FALSE(c->properties.contains("original_unit"));
  }
}

TEST(ConvertChannelToSi, ConvertsTheUnitOfAnUndecodedChannel) {
  Channel c;
  c.name = "Torque";
  c.unit = "g.cm";
  c.count = 17;
  EXPECT_TRUE(convert_channel_to_si(c));
  EXPECT_EQ(c.unit, "N m");
  EXPECT_TRUE(c.samples.empty());
}

}  // namespace
}  // namespace shearrev
