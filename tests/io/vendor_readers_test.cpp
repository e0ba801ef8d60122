// Instrument-export readers (TRIOS, RheoCompass, RepTate) against the real files in
// shared/data/formats (expected values from its README) and small in-memory files for the
// error paths; plus unit conversion on reading in the delimited reader.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "io/readers.hpp"
#include "tests/test_paths.hpp"

namespace shearrev::io {
namespace {
using ::testing::HasSubstr;

std::filesystem::path trios_file() {
  return shearrev::testing::shared_formats_dir() / "trios" /
         "hermes_ARESG2_freqsweep_TTS_150to-40C_LIMS.txt";
}
std::filesystem::path rheocompass_file() {
  return shearrev::testing::shared_formats_dir() / "antonpaar" /
         "rheocompass_12T_viscosity_curves_cp1252.txt";
}
std::filesystem::path rheocompass_utf16_file() {
  return shearrev::testing::shared_formats_dir() / "antonpaar" / "rheocompass_LO80C_utf16le.txt";
}
std::filesystem::path fixture(const std::string& name) {
  return shearrev::testing::fixtures_dir() / name;
}

const Channel& channel(const Block& b, std::string_view name) {
  const Channel* c = b.find_channel(name);
  EXPECT_NE(c, nullptr) << "no channel " << name << " in " << b.channel_list();
  static const Channel kEmpty;
  return c ? *c : kEmpty;
}

// --- TRIOS ---------------------------------------------------------------------------------

TEST(ReadTrios, ReadsTwentyStepsOfSeventeenPointsNamedByStep) {
  SHEARREV_REQUIRE_SHARED_FILE(trios_file());
  auto d = read_trios(trios_file());
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->format, "trios");
  ASSERT_EQ(d->blocks.size(), 20U);
  EXPECT_EQ(d->blocks.front().name, "Frequency sweep (150.0 \u00b0C)");
  EXPECT_EQ(d->blocks.back().name, "Frequency sweep (-40.0 \u00b0C)");
  for (const Block& b : d->blocks) {
    for (const char* name :
         {"Angular frequency", "Storage modulus", "Loss modulus", "Temperature",
          "Oscillation torque", "Oscillation displacement", "Strain constant", "Gap"}) {
      const Channel& c = channel(b, name);
      EXPECT_EQ(c.count, 17U) << b.name << " / " << name;
      EXPECT_EQ(c.samples.size(), 17U) << b.name << " / " << name;
    }
  }
  // File-level sections are dataset properties, step lines block properties.
  EXPECT_EQ(d->properties.get("Parameters: File Parameters/Instrument type"), "AresG2");
  EXPECT_EQ(d->blocks[0].properties.get("Number of points"), "17");
  // Status bits (hex), transducer names and dates are text columns, not errors.
  EXPECT_THAT(d->blocks[0].properties.get("text_columns").value_or(""), HasSubstr("Status bits"));
  EXPECT_EQ(d->blocks[0].find_channel("Date and time"), nullptr);
}

TEST(ReadTrios, ConvertsTorqueFromGramForceCentimetreAndKeepsTheStressConstant) {
  SHEARREV_REQUIRE_SHARED_FILE(trios_file());
  auto d = read_trios(trios_file());
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& step1 = d->blocks[0];
  const Channel& torque = channel(step1, "Oscillation torque");
  const Channel& stress = channel(step1, "Oscillation stress");
  EXPECT_EQ(torque.unit, "N m");
  EXPECT_EQ(torque.properties.get("original_unit"), "g.cm");
  // 0.108450026649023 g cm in the file; 1 g cm = 9.80665e-5 N m exactly.
  EXPECT_NEAR(torque.samples[0], 0.108450026649023 * 9.80665e-5, 1e-15);
  // README: 105.79 Pa / 0.10845 g cm = 975.5 Pa per g cm (8 mm plates); the README rounds
  // to 4 significant digits, hence +-0.05.
  const double pa_per_g_cm = stress.samples[0] / (torque.samples[0] / 9.80665e-5);
  EXPECT_NEAR(pa_per_g_cm, 975.5, 0.05);
  EXPECT_NEAR(stress.samples[0], 105.79, 0.005);
}

TEST(ReadTrios, StrainIsDisplacementTimesStrainConstantAsAFraction) {
  SHEARREV_REQUIRE_SHARED_FILE(trios_file());
  auto d = read_trios(trios_file());
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& step1 = d->blocks[0];
  const Channel& strain = channel(step1, "Oscillation strain");
  EXPECT_EQ(strain.unit, "1");
  EXPECT_EQ(strain.properties.get("original_unit"), "%");
  const double product = channel(step1, "Oscillation displacement").samples[0] *
                         channel(step1, "Strain constant").samples[0];
  // README: 0.0025733 rad x 3.890 1/rad = 1.001 % (the strain constant is 3.890 to 4 digits).
  EXPECT_NEAR(product, 0.01001, 1e-5);
  EXPECT_NEAR(strain.samples[0], product, 1e-3 * product);
  EXPECT_EQ(channel(step1, "Gap").unit, "m");
  EXPECT_EQ(channel(step1, "Temperature").unit, "degC");
  EXPECT_NEAR(channel(step1, "Temperature").samples[0], 149.977996826172, 1e-9);
}

TEST(ReadTrios, MetadataOnlyKeepsCountsWithoutSamples) {
  SHEARREV_REQUIRE_SHARED_FILE(trios_file());
  auto d = read_trios(trios_file(), {.metadata_only = true});
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Channel& c = channel(d->blocks[3], "Storage modulus");
  EXPECT_EQ(c.count, 17U);
  EXPECT_FALSE(c.decoded);
  EXPECT_TRUE(c.samples.empty());
  EXPECT_EQ(c.unit, "Pa");
}

TEST(ReadAny, DetectsTheTriosExportFromItsContent) {
  SHEARREV_REQUIRE_SHARED_FILE(trios_file());
  auto f = detect_format(trios_file());
  ASSERT_TRUE(f.has_value()) << f.error().message;
  EXPECT_EQ(*f, Format::kTrios);
}

constexpr std::string_view kTriosSmall =
    "[Version]\nTA Instruments LIMS export format version\t0\n"
    "[Step]\nStep name\tFlow (25 \u00b0C)\nNumber of points\t2\n"
    "Variables\tShear rate\tStress\tViscosity\n"
    "Units\t1/s\tPa\tmPa.s\n"
    "Data point\t1\t2\t2000\n"
    "Data point\t10\t20\t2000\n";

TEST(ParseTrios, ReadsASmallExportAndConvertsViscosity) {
  auto d = parse_trios(kTriosSmall, "small.txt");
  ASSERT_TRUE(d.has_value()) << d.error().message;
  ASSERT_EQ(d->blocks.size(), 1U);
  const Channel& v = channel(d->blocks[0], "Viscosity");
  EXPECT_EQ(v.unit, "Pa s");
  EXPECT_THAT(v.samples, ::testing::ElementsAre(2.0, 2.0));
}

TEST(ParseTrios, ReportsATruncatedStep) {
  std::string text(kTriosSmall);
  text.resize(text.rfind("Data point"));
  auto d = parse_trios(text, "cut.txt");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message, HasSubstr("cut.txt:"));
  EXPECT_THAT(d.error().message, HasSubstr("has 1 data points but line 5 announces 2"));
}

TEST(ParseTrios, ReportsARowWithTooFewFieldsWithItsLine) {
  std::string text(kTriosSmall);
  text.replace(text.find("Data point\t10\t20\t2000"), 21, "Data point\t10\t20");
  auto d = parse_trios(text, "short.txt");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message, HasSubstr("short.txt:9: row has 2 fields"));
}

TEST(ParseTrios, ReportsANonNumberInANumericColumnWithLineAndColumn) {
  std::string text(kTriosSmall);
  text.replace(text.find("\t20\t"), 4, "\tx20\t");
  auto d = parse_trios(text, "nan.txt");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message,
              HasSubstr("nan.txt:9: column 2 ('Stress'): 'x20' is not a number"));
}

TEST(ParseTrios, RejectsTextThatIsNotATriosExport) {
  auto d = parse_trios("hello\tworld\n", "x.txt");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message, HasSubstr("x.txt:1:"));
}

// --- RheoCompass ---------------------------------------------------------------------------

TEST(ReadRheoCompass, ReadsTwelveTestsOfTwentyFivePointsIncludingTheUnlabelledOne) {
  SHEARREV_REQUIRE_SHARED_FILE(rheocompass_file());
  auto d = read_rheocompass(rheocompass_file());
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->format, "rheocompass");
  EXPECT_EQ(d->properties.get("encoding"), "windows-1252");
  ASSERT_EQ(d->blocks.size(), 12U);
  EXPECT_EQ(d->blocks[0].name, "Steady State Viscosity Curve-LO80C");
  EXPECT_EQ(d->blocks[1].name, "Steady State Viscosity Curve-75C");
  // The last test carries no sample label (no temperature in its name).
  EXPECT_EQ(d->blocks[11].name, "Steady State Viscosity Curve");
  for (const Block& b : d->blocks) {
    for (const char* name :
         {"Point No.", "Time", "Shear Rate", "Shear Stress", "Viscosity", "Torque"}) {
      EXPECT_EQ(channel(b, name).samples.size(), 25U) << b.name << " / " << name;
    }
    EXPECT_EQ(b.properties.get("text_columns"), "Status");
    EXPECT_EQ(b.properties.get("text:Status"), "Dy_auto");
    EXPECT_EQ(b.properties.get("Result"), "Viscosity curve 1");
  }
  EXPECT_EQ(channel(d->blocks[0], "Time").properties.get("subheader"), "Constant component");
}

TEST(ReadRheoCompass, ConvertsMilliPascalSecondsAndMicroNewtonMetres) {
  SHEARREV_REQUIRE_SHARED_FILE(rheocompass_file());
  auto d = read_rheocompass(rheocompass_file());
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& b = d->blocks[0];
  const Channel& eta = channel(b, "Viscosity");
  const Channel& torque = channel(b, "Torque");
  EXPECT_EQ(eta.unit, "Pa s");
  EXPECT_EQ(eta.properties.get("original_unit"), "mPa\u00b7s");
  EXPECT_EQ(torque.unit, "N m");
  EXPECT_EQ(torque.properties.get("original_unit"), "\u00b5N\u00b7m");
  // First point: -22.4 mPa s and -0.0073426 uN m (a negative, sub-resolution point kept as is).
  EXPECT_DOUBLE_EQ(eta.samples[0], -22.4e-3);
  EXPECT_DOUBLE_EQ(torque.samples[0], -0.0073426e-6);
  EXPECT_DOUBLE_EQ(eta.samples[24], 10.3e-3);
  EXPECT_EQ(channel(b, "Shear Rate").unit, "1/s");
  EXPECT_DOUBLE_EQ(channel(b, "Shear Rate").samples[24], 100.0);
}

TEST(ReadRheoCompass, Utf16ExportEqualsTheEightyDegreeBlockPointByPoint) {
  SHEARREV_REQUIRE_SHARED_FILE(rheocompass_file());
  SHEARREV_REQUIRE_SHARED_FILE(rheocompass_utf16_file());
  auto all = read_rheocompass(rheocompass_file());
  auto one = read_rheocompass(rheocompass_utf16_file());
  ASSERT_TRUE(all.has_value()) << all.error().message;
  ASSERT_TRUE(one.has_value()) << one.error().message;
  EXPECT_EQ(one->properties.get("encoding"), "utf-16le");
  ASSERT_EQ(one->blocks.size(), 1U);
  const Block& a = all->blocks[0];
  const Block& b = one->blocks[0];
  EXPECT_EQ(a.name, b.name);
  ASSERT_EQ(a.channels.size(), b.channels.size());
  for (std::size_t c = 0; c < a.channels.size(); ++c) {
    EXPECT_EQ(a.channels[c].name, b.channels[c].name);
    EXPECT_EQ(a.channels[c].unit, b.channels[c].unit);
    ASSERT_EQ(a.channels[c].samples.size(), 25U);
    ASSERT_EQ(b.channels[c].samples.size(), 25U);
    for (std::size_t k = 0; k < 25; ++k) {
      // The cp1252 export prints numbers in E notation with 3 significant digits (-8.34E-05
      // against -8.3392E-05 in the UTF-16 one): equal to half a unit in the 3rd digit, 5e-3.
      const double x = a.channels[c].samples[k];
      const double y = b.channels[c].samples[k];
      EXPECT_NEAR(x, y, 5e-3 * std::abs(y)) << a.channels[c].name << " point " << k + 1;
    }
  }
}

TEST(ReadTrios, SetsTheStepTimeAsEveryChannelsTimeChannel) {
  SHEARREV_REQUIRE_SHARED_FILE(trios_file());
  auto d = read_trios(trios_file());
  ASSERT_TRUE(d.has_value()) << d.error().message;
  for (const Block& b : d->blocks) {
    EXPECT_EQ(b.properties.get("time_channel"), "Step time") << b.name;
    const Channel& g = channel(b, "Storage modulus");
    EXPECT_EQ(g.time_channel, "Step time");
    EXPECT_TRUE(channel(b, "Step time").time_channel.empty());
    EXPECT_EQ(channel(b, "Step time").unit, "s");
  }
  // Step 1, points 1 and 2 of the file: step time 20.0053482055664 s and 34.4511489868164 s.
  auto t = sample_times(d->blocks[0], channel(d->blocks[0], "Storage modulus"), "trios");
  ASSERT_TRUE(t.has_value()) << t.error().message;
  ASSERT_EQ(t->size(), 17U);
  EXPECT_DOUBLE_EQ((*t)[0], 20.0053482055664);
  EXPECT_DOUBLE_EQ((*t)[1], 34.4511489868164);
}

TEST(ReadRheoCompass, SetsTheTimeColumnAsTimeChannelAndDecodesItWithARequestedChannel) {
  SHEARREV_REQUIRE_SHARED_FILE(rheocompass_file());
  SHEARREV_REQUIRE_SHARED_FILE(rheocompass_utf16_file());
  for (const auto& path : {rheocompass_file(), rheocompass_utf16_file()}) {
    auto d = read_any(path, {.channels = {"Viscosity"}});
    ASSERT_TRUE(d.has_value()) << d.error().message;
    const Block& b = d->blocks[0];
    EXPECT_EQ(b.properties.get("time_channel"), "Time");
    EXPECT_EQ(channel(b, "Viscosity").time_channel, "Time");
    // The time channel a requested channel refers to is decoded too (ReadOptions contract).
    EXPECT_TRUE(channel(b, "Time").decoded);
    auto t = sample_times(b, channel(b, "Viscosity"), path.string());
    ASSERT_TRUE(t.has_value()) << t.error().message;
    ASSERT_EQ(t->size(), 25U);
    EXPECT_DOUBLE_EQ(t->front(), 10.0);  // points every 10 s in the 80 C test
    EXPECT_DOUBLE_EQ(t->back(), 250.0);
  }
}

TEST(ReadAny, DetectsBothRheoCompassExportsFromTheirContent) {
  SHEARREV_REQUIRE_SHARED_FILE(rheocompass_file());
  SHEARREV_REQUIRE_SHARED_FILE(rheocompass_utf16_file());
  for (const auto& path : {rheocompass_file(), rheocompass_utf16_file()}) {
    auto f = detect_format(path);
    ASSERT_TRUE(f.has_value()) << f.error().message;
    EXPECT_EQ(*f, Format::kRheoCompass) << path;
    auto d = read_any(path, {.channels = {"Viscosity"}});
    ASSERT_TRUE(d.has_value()) << d.error().message;
    EXPECT_TRUE(channel(d->blocks[0], "Viscosity").decoded);
    EXPECT_FALSE(channel(d->blocks[0], "Torque").decoded);
    EXPECT_EQ(channel(d->blocks[0], "Torque").count, 25U);
  }
}

constexpr std::string_view kRheoCompassSmall =
    "Project:\t\"p\"\n\n"
    "Test:\t\t\n\n"
    "Interval and data points:\t1\t2\n"
    "Interval data:\tPoint No.\tShear Rate\tViscosity\tStatus\n"
    "\t\t[1/s]\t[Pa\u00b7s]\t\n"
    "\t1\t1\t0.5\tok\n"
    "\t2\t10\t0.5\tok\n";

TEST(ParseRheoCompass, NamesATestWithoutANameByItsPositionAndSaysSo) {
  auto d = parse_rheocompass(kRheoCompassSmall, "mem.txt");
  ASSERT_TRUE(d.has_value()) << d.error().message;
  ASSERT_EQ(d->blocks.size(), 1U);
  EXPECT_EQ(d->blocks[0].name, "test 1");
  EXPECT_TRUE(d->blocks[0].properties.contains("name_generated"));
  EXPECT_EQ(d->properties.get("Project"), "p");
  EXPECT_THAT(channel(d->blocks[0], "Viscosity").samples, ::testing::ElementsAre(0.5, 0.5));
}

TEST(ParseRheoCompass, ReportsANonNumberWithLineAndColumn) {
  std::string text(kRheoCompassSmall);
  text.replace(text.rfind("0.5"), 3, "0,5");
  auto d = parse_rheocompass(text, "mem.txt");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message,
              HasSubstr("mem.txt:9: column 3 ('Viscosity'): '0,5' is not a number"));
}

TEST(ParseRheoCompass, ReportsATruncatedTable) {
  std::string text(kRheoCompassSmall);
  text.resize(text.rfind("\t2\t10"));
  auto d = parse_rheocompass(text, "cut.txt");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message, HasSubstr("has 1 data rows but 'Interval and data points:' "
                                           "announces 2"));
}

TEST(ParseRheoCompass, ReportsARowWithTooManyFields) {
  std::string text(kRheoCompassSmall);
  text.replace(text.find("0.5\tok"), 6, "0.5\tok\t7");
  auto d = parse_rheocompass(text, "wide.txt");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message, HasSubstr("wide.txt:8: row has 5 fields but the header (line 6)"));
}

// --- RepTate -------------------------------------------------------------------------------

TEST(ReadRepTate, TakesTheTemperatureFromTheParameterLine) {
  auto d = read_reptate(fixture("reptate/PS_T160.tts"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->format, "reptate");
  ASSERT_EQ(d->blocks.size(), 1U);
  const Block& b = d->blocks[0];
  EXPECT_EQ(b.properties.get("Mw"), "13.5");
  EXPECT_EQ(b.properties.get_number("temperature_C"), 160.0);
  const Channel& w = channel(b, "w");
  EXPECT_EQ(w.unit, "rad/s");
  EXPECT_EQ(w.samples.size(), 8U);
  const Channel& g = channel(b, "G'");
  EXPECT_EQ(g.unit, "Pa");
  EXPECT_EQ(g.properties.get("original_unit"), "kPa");
  EXPECT_DOUBLE_EQ(g.samples[0], 1.2e-3 * 1e3);
}

TEST(ReadRepTate, ReadsAFileWithoutAUnitsRow) {
  auto d = read_reptate(fixture("reptate/shear_T25_no_units.shear"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& b = d->blocks[0];
  EXPECT_EQ(b.properties.get_number("temperature_C"), 25.0);
  EXPECT_EQ(channel(b, "gdot").unit, "");
  EXPECT_EQ(channel(b, "eta").samples.size(), 5U);
}

TEST(ReadAny, DetectsRepTateFromItsParameterLine) {
  auto f = detect_format(fixture("reptate/PS_T160.tts"));
  ASSERT_TRUE(f.has_value()) << f.error().message;
  EXPECT_EQ(*f, Format::kRepTate);
}

TEST(ParseRepTate, ReportsBadInputWithLineAndColumn) {
  auto bad_param = parse_reptate("Mw=1;oops\nw G\n1 2\n", "p.tts");
  ASSERT_FALSE(bad_param.has_value());
  EXPECT_THAT(bad_param.error().message, HasSubstr("p.tts:1: parameter 'oops' is not key=value"));
  auto bad_t = parse_reptate("T=hot\nw G\n1 2\n", "t.tts");
  ASSERT_FALSE(bad_t.has_value());
  EXPECT_THAT(bad_t.error().message, HasSubstr("t.tts:1: parameter 'T' is 'hot'"));
  auto short_row = parse_reptate("T=1\nw G\n1 2\n3\n", "s.tts");
  ASSERT_FALSE(short_row.has_value());
  EXPECT_THAT(short_row.error().message, HasSubstr("s.tts:4: row has 1 fields"));
  auto word = parse_reptate("T=1\nw G\n1 2\n3 x\n", "w.tts");
  ASSERT_FALSE(word.has_value());
  EXPECT_THAT(word.error().message, HasSubstr("w.tts:4: column 2 ('G'): 'x' is not a number"));
  auto header_only = parse_reptate("T=1\nw G\n", "h.tts");
  ASSERT_FALSE(header_only.has_value());
  EXPECT_THAT(header_only.error().message, HasSubstr("h.tts:"));
}

// --- delimited text: units converted on reading ----------------------------------------------

TEST(ReadDelimited, ConvertsUnitsOfASemicolonDecimalCommaFileWithAUnitsRow) {
  auto d = read_any(fixture("io/flow_curve_semicolon_decimal_comma.csv"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->format, "csv");
  EXPECT_EQ(d->properties.get("separator"), ";");
  const Block& b = d->blocks[0];
  EXPECT_EQ(channel(b, "Viscosity").unit, "Pa s");
  EXPECT_EQ(channel(b, "Viscosity").properties.get("original_unit"), "mPa\u00b7s");
  EXPECT_DOUBLE_EQ(channel(b, "Viscosity").samples[0], 1.25);  // 1250,0 mPa s
  EXPECT_EQ(channel(b, "Torque").unit, "N m");
  EXPECT_DOUBLE_EQ(channel(b, "Torque").samples[1], 12.5e-6);  // 12,5 uN m
  EXPECT_EQ(channel(b, "Temperature").unit, "degC");
  EXPECT_DOUBLE_EQ(channel(b, "Temperature").samples[0], 25.1);
  EXPECT_EQ(channel(b, "Shear rate").unit, "1/s");
  EXPECT_FALSE(channel(b, "Shear rate").properties.contains("original_unit"));  // already SI
}

TEST(ParseDelimited, LeavesVoltsAndUnknownUnitsAsWritten) {
  auto d = parse_delimited("time [s],torque [V],angle [mV],odd [furlong]\n0,1,2,3\n", "v.csv");
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& b = d->blocks[0];
  EXPECT_EQ(channel(b, "torque").unit, "V");
  EXPECT_EQ(channel(b, "angle").unit, "mV");
  EXPECT_DOUBLE_EQ(channel(b, "angle").samples[0], 2.0);
  EXPECT_EQ(channel(b, "odd").unit, "furlong");
  EXPECT_FALSE(channel(b, "odd").properties.contains("original_unit"));
}

}  // namespace
}  // namespace shearrev::io
