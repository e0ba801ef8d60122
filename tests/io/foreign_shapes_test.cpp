// Files from other labs and programs (issue 12), rebuilt here with the exact shapes their
// writers produce: each test writes its own small input (no copies of real files) and checks
// the counts and first values that come out.
//
//  - Anton Paar RheoCompass: a row of tabs only between the `Interval data:` names row and the
//    bracketed units row (UTF-8, Windows-1252 and UTF-16LE).
//  - RepTate .osc: 14 tab-separated names over right-aligned fixed-width rows of 11 values, a
//    Latin-1 units row with `°C` and one blank unit (the shape of RepTate's own PI_LINEAR
//    files).
//  - WebPlotDigitizer-style wide X,Y tables: a row of dataset names each followed by an empty
//    cell, an `X,Y,X,Y` row, ragged pairs, trailing commas.
//  - whitespace-separated text: LF_DEM data_*.dat (`#1: time ` header lines with trailing
//    spaces, rows ending in a space), numpy savetxt, gnuplot, tab-aligned columns.
//  - time columns named time_s, t_ms, `time (s)`, and the error that lists the layouts tried.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "io/readers.hpp"
#include "tests/test_paths.hpp"

namespace shearrev::io {
namespace {
using ::testing::DoubleEq;
using ::testing::DoubleNear;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

/// UTF-8 text as Windows-1252 / Latin-1 bytes (every code point used here is below U+0100).
std::string to_latin1(std::string_view utf8) {
  std::string out;
  for (std::size_t i = 0; i < utf8.size(); ++i) {
    const auto c = static_cast<unsigned char>(utf8[i]);
    if (c < 0x80) {
      out.push_back(static_cast<char>(c));
    } else {
      const auto next = static_cast<unsigned char>(utf8[++i]);
      out.push_back(static_cast<char>(((c & 0x1F) << 6) | (next & 0x3F)));
    }
  }
  return out;
}

/// UTF-8 text (code points below U+0800) as UTF-16LE with a BOM and CRLF line ends.
std::string to_utf16le_crlf(std::string_view utf8) {
  std::string out = "\xFF\xFE";
  auto unit = [&](std::uint32_t u) {
    out.push_back(static_cast<char>(u & 0xFF));
    out.push_back(static_cast<char>(u >> 8));
  };
  for (std::size_t i = 0; i < utf8.size(); ++i) {
    const auto c = static_cast<unsigned char>(utf8[i]);
    if (c == '\n') unit('\r');
    if (c < 0x80) {
      unit(c);
    } else {
      const auto next = static_cast<unsigned char>(utf8[++i]);
      unit(((c & 0x1F) << 6) | (next & 0x3F));
    }
  }
  return out;
}

Dataset delimited_ok(std::string_view text, std::string_view name = "mem.csv",
                     const ReadOptions& options = {}) {
  auto d = parse_delimited(text, name, options);
  EXPECT_TRUE(d.has_value()) << (d ? "" : d.error().message);
  return d ? std::move(d).value() : Dataset{};
}

// --- Anton Paar RheoCompass: a tabs-only row between the names and the units ---------------

/// A RheoCompass "Shear Test" export of one interval of 20 points with `extra_blank_rows` rows
/// of tabs between the names row and the units row (as the real export has one).
std::string rheocompass_shear_test(int extra_blank_rows) {
  std::string s =
      "Project:\t\"oil | LAB-PC, 3/2/2021 | 1\"\t\t\t\t\t\n"
      "\t\t\t\t\t\t\n"
      "Test:\tShear Test-75C\t\t\t\t\t\n"
      "\t\t\t\t\t\t\n"
      "Result:\tShear Test 1\t\t\t\t\t\n"
      "\t\t\t\t\t\t\n"
      "Interval and data points:\t1\t20\t\t\t\t\n"
      "Interval data:\tPoint No.\tTime\tShear Rate\tShear Stress\tViscosity\tTorque\n";
  for (int k = 0; k < extra_blank_rows; ++k) s += "\t\t\t\t\t\t\n";
  s += "\t\t[s]\t[1/s]\t[Pa]\t[mPa\u00b7s]\t[\u00b5N\u00b7m]\n";
  for (int k = 1; k <= 20; ++k) {
    const double rate = 5.0 * k;
    s += "\t" + std::to_string(k) + "\t" + std::to_string(10 * k) + "\t" + std::to_string(rate) +
         "\t" + std::to_string(0.0113 * rate) + "\t11.3\t" + std::to_string(0.37 * rate) + "\n";
  }
  return s;
}

TEST(ForeignRheoCompass, SkipsATabsOnlyRowBeforeTheUnitsRowInUtf8Cp1252AndUtf16) {
  const std::string utf8 = rheocompass_shear_test(1);
  for (const auto& [label, bytes] : {std::pair<std::string, std::string>{"utf-8", utf8},
                                     {"windows-1252", to_latin1(utf8)},
                                     {"utf-16le", to_utf16le_crlf(utf8)}}) {
    auto d = parse_rheocompass(bytes, "shear_test.txt");
    ASSERT_TRUE(d.has_value()) << label << ": " << d.error().message;
    EXPECT_EQ(d->properties.get("encoding"), label);
    ASSERT_EQ(d->blocks.size(), 1U) << label;
    const Block& b = d->blocks[0];
    EXPECT_EQ(b.name, "Shear Test-75C");
    const Channel* eta = b.find_channel("Viscosity");
    const Channel* torque = b.find_channel("Torque");
    const Channel* rate = b.find_channel("Shear Rate");
    ASSERT_TRUE(eta && torque && rate) << label << ": " << b.channel_list();
    EXPECT_EQ(eta->count, 20U);
    EXPECT_EQ(eta->unit, "Pa s") << label;  // mPa·s read from the units row below the tabs
    EXPECT_THAT(eta->samples.front(), DoubleEq(0.0113));
    EXPECT_EQ(torque->unit, "N m") << label;
    EXPECT_THAT(torque->samples.front(), DoubleNear(1.85e-6, 1e-18));
    EXPECT_THAT(rate->samples.front(), DoubleEq(5.0));
    EXPECT_THAT(rate->samples.back(), DoubleEq(100.0));
  }
}

TEST(ForeignRheoCompass, SkipsAnyNumberOfSeparatorOnlyRows) {
  for (const int rows : {0, 2, 5}) {
    auto d = parse_rheocompass(rheocompass_shear_test(rows), "shear_test.txt");
    ASSERT_TRUE(d.has_value()) << rows << ": " << d.error().message;
    EXPECT_EQ(d->blocks.at(0).find_channel("Shear Stress")->count, 20U);
  }
}

TEST(ForeignRheoCompass, ReadAnyDetectsTheUtf16ExportWithTheTabsOnlyRow) {
  const auto dir = shearrev::testing::scratch_dir("rheocompass_tabs_row");
  const auto path = dir / "Shear Test.txt";
  std::ofstream(path, std::ios::binary) << to_utf16le_crlf(rheocompass_shear_test(1));
  auto d = read_any(path);
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->format, "rheocompass");
  EXPECT_EQ(d->blocks.at(0).channels.size(), 6U);
  std::filesystem::remove_all(dir);
}

// --- RepTate .osc: 11 values under 14 names, Latin-1 units, a blank unit, fixed width -------

/// A RepTate .osc frequency sweep as RepTate's PI_LINEAR files are written: parameter line,
/// 14 tab-separated names, a tab-separated Latin-1 units row with one blank unit (a space),
/// then 11 right-aligned values per row in 15-character fields.
std::string reptate_osc(const std::vector<std::vector<std::string>>& rows) {
  std::string s =
      "T=-45;Mw=225.9;chem=PI;origin=LeedsDA;label=PI223k_14c_FS_PP-10;PDI=1.03;\n"
      "Freq\tG'\tG\"\tTemp\tStrain\tPhaseAngle\tEta*\tTorque\tPhaseAngle\tEta\"\tEta'\tTemp\t"
      "tan_delta\tNormalStress\n"
      "rad/s\tPa\tPa\t\u00b0C\t%\t\u00b0\tPa-s\tN-m\t\u00b0\tPa-s\tPa-s\t\u00b0C\t \tPa\n";
  for (const auto& row : rows) {
    for (const auto& cell : row) s += std::string(15 - cell.size(), ' ') + cell;
    s += "\n";
  }
  return to_latin1(s);
}

const std::vector<std::vector<std::string>> kOscRows = {
    {"31.623", "1.8416E6", "3.1323E6", "-45.015", "0.47363", "59.547", "1.149E5", "0.00338",
     "59.547", "58236", "99051"},
    {"21.544", "1.5518E6", "2.3606E6", "-45.009", "0.47869", "56.68", "1.3112E5", "0.00266",
     "56.68", "72029", "1.0957E5"},
    {"14.678", "1.3185E6", "1.7923E6", "-45.002", "0.4823", "53.66", "1.5159E5", "0.00211", "53.66",
     "89828", "1.2211E5"},
    {"10", "1.1292E6", "1.371E6", "-45.001", "0.48509", "50.525", "1.7761E5", "0.00169", "50.525",
     "1.1292E5", "1.371E5"}};

TEST(ForeignRepTate, ReadsElevenValuesUnderFourteenNamesWithNanInTheMissingColumns) {
  auto d = parse_reptate(reptate_osc(kOscRows), "PI223k-14c_-45C_FS2_PP10.osc");
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->properties.get("encoding"), "windows-1252");
  const Block& b = d->blocks.at(0);
  EXPECT_EQ(b.properties.get("temperature_C"), "-45");
  EXPECT_EQ(b.properties.get("short_rows"), "4");
  EXPECT_EQ(b.properties.get("missing_trailing_columns"), "3");
  ASSERT_EQ(b.channels.size(), 14U) << b.channel_list();
  EXPECT_EQ(b.channels[0].name, "Freq");
  EXPECT_EQ(b.channels[0].unit, "rad/s");
  EXPECT_THAT(b.channels[0].samples, ElementsAre(31.623, 21.544, 14.678, 10.0));
  EXPECT_EQ(b.channels[1].name, "G'");
  EXPECT_EQ(b.channels[2].name, "G\"");
  EXPECT_THAT(b.channels[1].samples.front(), DoubleEq(1.8416e6));
  EXPECT_EQ(b.channels[3].name, "Temp");
  EXPECT_EQ(b.channels[3].unit, "degC");  // the Latin-1 °C
  EXPECT_THAT(b.channels[3].samples.front(), DoubleEq(-45.015));
  EXPECT_EQ(b.channels[4].unit, "1");  // % to a fraction
  EXPECT_THAT(b.channels[4].samples.front(), DoubleEq(0.0047363));
  EXPECT_EQ(b.channels[6].unit, "Pa s");  // "Pa-s"
  EXPECT_EQ(b.channels[7].unit, "N m");   // "N-m"
  EXPECT_EQ(b.channels[8].name, "PhaseAngle (2)");
  EXPECT_THAT(b.channels[10].samples.front(), DoubleEq(99051.0));
  // The three columns the rows never reach: NaN, with the blank unit kept blank.
  for (std::size_t k = 11; k < 14; ++k) {
    EXPECT_EQ(b.channels[k].count, 4U);
    for (double v : b.channels[k].samples) EXPECT_TRUE(std::isnan(v)) << b.channels[k].name;
  }
  EXPECT_EQ(b.channels[11].name, "Temp (2)");
  EXPECT_EQ(b.channels[12].name, "tan_delta");
  EXPECT_EQ(b.channels[12].unit, "");
  EXPECT_EQ(b.channels[13].unit, "Pa");
}

TEST(ForeignRepTate, AssignsFixedWidthFieldsByPositionSoABlankFieldIsNan) {
  auto rows = kOscRows;
  rows[1][4] = "";  // no strain value in the second row: 15 blanks
  auto d = parse_reptate(reptate_osc(rows), "gap.osc");
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& b = d->blocks.at(0);
  EXPECT_EQ(b.properties.get("fixed_width"), "15 characters, right-aligned");
  EXPECT_TRUE(std::isnan(b.channels[4].samples[1]));
  EXPECT_THAT(b.channels[5].samples[1], DoubleEq(56.68 * 3.141592653589793 / 180.0));  // ° to rad
  EXPECT_THAT(b.channels[10].samples[1], DoubleEq(1.0957e5));  // not shifted
}

TEST(ForeignRepTate, ReadAnyDetectsOscTtsAndShearFilesFromTheParameterLine) {
  const auto dir = shearrev::testing::scratch_dir("reptate_shapes");
  for (const char* name : {"a.osc", "b.tts", "c.shear"}) {
    std::ofstream(dir / name, std::ios::binary) << reptate_osc(kOscRows);
    auto d = read_any(dir / name);
    ASSERT_TRUE(d.has_value()) << name << ": " << d.error().message;
    EXPECT_EQ(d->format, "reptate") << name;
    EXPECT_EQ(d->blocks.at(0).channels.size(), 14U) << name;
  }
  std::filesystem::remove_all(dir);
}

// --- wide X,Y tables (WebPlotDigitizer) -------------------------------------------------------

TEST(ForeignWideXY, ReadsOneBlockPerPairWithRaggedEndsAndTrailingCommas) {
  const Dataset d = delimited_ok(
      "97C,,100.6 \u00b0C,,T=103,,Default Dataset,\n"
      "X,Y,X,Y,X,Y,X,Y,\n"
      "0.1,10.5,0.1,9.5,0.1,8.5,0.1,7.5,\n"
      "0.2,11,0.2,10,,,0.2,8,\n"
      "0.3,11.5,,,,,0.3,8.5,\n"
      "0.4,12\n",
      "digitised.csv");
  EXPECT_EQ(d.properties.get("layout"), "wide X,Y pairs");
  ASSERT_EQ(d.blocks.size(), 4U);
  const char* names[] = {"97C", "100.6 \u00b0C", "T=103", "Default Dataset"};
  const std::size_t counts[] = {4, 2, 1, 3};
  for (std::size_t k = 0; k < 4; ++k) {
    const Block& b = d.blocks[k];
    EXPECT_EQ(b.name, names[k]);
    ASSERT_EQ(b.channels.size(), 2U);
    EXPECT_EQ(b.channels[0].name, "X");
    EXPECT_EQ(b.channels[1].name, "Y");
    EXPECT_EQ(b.channels[0].count, counts[k]) << b.name;
    EXPECT_EQ(b.channels[1].count, counts[k]) << b.name;
    EXPECT_THAT(b.channels[0].samples.front(), DoubleEq(0.1));
  }
  EXPECT_THAT(d.blocks[0].channels[1].samples, ElementsAre(10.5, 11.0, 11.5, 12.0));
  EXPECT_THAT(d.blocks[3].channels[1].samples, ElementsAre(7.5, 8.0, 8.5));
  // Temperatures from the names: 97C, 100.6 °C, T=103; none from "Default Dataset".
  EXPECT_EQ(d.blocks[0].properties.get_number("temperature_C"), 97.0);
  EXPECT_EQ(d.blocks[1].properties.get_number("temperature_C"), 100.6);
  EXPECT_EQ(d.blocks[2].properties.get_number("temperature_C"), 103.0);
  EXPECT_FALSE(d.blocks[3].properties.contains("temperature_C"));
}

TEST(ForeignWideXY, NumericNamesGiveNoTemperature) {
  const Dataset d = delimited_ok("0.68,,0.70,,\nX,Y,X,Y\n1,2,3,4\n5,6,7,8\n");
  ASSERT_EQ(d.blocks.size(), 2U);
  EXPECT_EQ(d.blocks[0].name, "0.68");
  EXPECT_EQ(d.blocks[1].name, "0.70");
  EXPECT_FALSE(d.blocks[0].properties.contains("temperature_C"));
  EXPECT_THAT(d.blocks[1].channels[0].samples, ElementsAre(3.0, 7.0));
}

TEST(ForeignWideXY, DetectsAFirstRowOfNamesEachFollowedByAnEmptyCellWithoutAnXYRow) {
  const Dataset d = delimited_ok("Default Dataset,,Dataset 1,\n1,2,3,4\n5,6\n");
  ASSERT_EQ(d.blocks.size(), 2U);
  EXPECT_EQ(d.blocks[0].name, "Default Dataset");
  EXPECT_EQ(d.blocks[1].name, "Dataset 1");
  EXPECT_EQ(d.blocks[0].channels[0].name, "X");
  EXPECT_THAT(d.blocks[0].channels[1].samples, ElementsAre(2.0, 6.0));
  EXPECT_THAT(d.blocks[1].channels[1].samples, ElementsAre(4.0));
}

TEST(ForeignWideXY, ReadsSemicolonsWithDecimalCommasAndHonoursAChannelSelection) {
  const Dataset d = delimited_ok("25C;;50C;;\nX;Y;X;Y;\n0,1;2,5;0,1;1,5;\n", "semi.csv",
                                 ReadOptions{.channels = {"Y"}});
  ASSERT_EQ(d.blocks.size(), 2U);
  EXPECT_FALSE(d.blocks[0].channels[0].decoded);
  EXPECT_EQ(d.blocks[0].channels[0].count, 1U);
  EXPECT_THAT(d.blocks[1].channels[1].samples, ElementsAre(1.5));
}

TEST(ForeignWideXY, APairWithOnlyOneValueNamesTheLineAndThePair) {
  auto d = parse_delimited("a,,b,,\nX,Y,X,Y\n1,2,3,\n", "half.csv");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message, HasSubstr("half.csv:3: pair 2 ('b'): X is '3' but Y is ''"));
  EXPECT_THAT(d.error().message, HasSubstr("layouts tried: wide X,Y pairs"));
}

// --- whitespace-separated text ------------------------------------------------------------------

TEST(ForeignWhitespace, ReadsLfDemDataWithNumberedHeaderLinesAndTrailingSpaces) {
  const Dataset d = delimited_ok(
      "# LF_DEM version v2.0-49-gd4a5cba\n"
      "# np 500\n"
      "# VF 0.51\n"
      "# data in hydro units.\n"
      "#1: time \n"
      "#2: cumulated shear strain \n"
      "#3: shear rate \n"
      "#4: viscosity \n"
      "#5: Viscosity(contact) \n"
      "0 0 1 57.9 52 \n"
      "0.01 0.01 1 58.1 52.3 \n"
      "0.02 0.02 1 58.4 52.6 \n",
      "data_D3N500VF0.51.dat");
  EXPECT_EQ(d.properties.get("layout"), "whitespace columns");
  const Block& b = d.blocks.at(0);
  ASSERT_EQ(b.channels.size(), 5U) << b.channel_list();
  EXPECT_EQ(b.channels[0].name, "time");
  EXPECT_EQ(b.channels[1].name, "cumulated shear strain");
  EXPECT_EQ(b.channels[4].name, "Viscosity(contact)");
  EXPECT_EQ(b.channels[3].count, 3U);
  EXPECT_THAT(b.channels[3].samples, ElementsAre(57.9, 58.1, 58.4));
  EXPECT_EQ(b.channels[3].time_channel, "time");
  // The numbered lines are names, not metadata.
  EXPECT_FALSE(b.properties.contains("1"));
}

TEST(ForeignWhitespace, TakesNumpySavetxtNamesFromTheCommentLine) {
  const Dataset d = delimited_ok(
      "# sample_rate_hz: 100\n"
      "# stress rate\n"
      "1.000000000000000000e+00 2.500000000000000000e-01\n"
      "2.000000000000000000e+00 5.000000000000000000e-01\n");
  const Block& b = d.blocks.at(0);
  ASSERT_EQ(b.channels.size(), 2U);
  EXPECT_EQ(b.channels[0].name, "stress");
  EXPECT_EQ(b.channels[1].name, "rate");
  EXPECT_THAT(b.channels[1].samples, ElementsAre(0.25, 0.5));
  EXPECT_EQ(b.properties.get("sample_rate_hz"), "100");
  ASSERT_TRUE(b.channels[0].time_base.has_value());  // `# key: value` metadata as before
  EXPECT_DOUBLE_EQ(b.channels[0].time_base->dt_s, 0.01);
}

TEST(ForeignWhitespace, NamesColumnsWithoutAnyHeaderColumn1ToN) {
  const Dataset d = delimited_ok("1 2 3\n4 5 6\n");
  const Block& b = d.blocks.at(0);
  ASSERT_EQ(b.channels.size(), 3U);
  EXPECT_EQ(b.channels[0].name, "column_1");
  EXPECT_EQ(b.channels[2].name, "column_3");
  EXPECT_THAT(b.channels[2].samples, ElementsAre(3.0, 6.0));
}

TEST(ForeignWhitespace, ReadsAHeaderRowGnuplotBlankLinesAndTabAlignedColumns) {
  const Dataset header = delimited_ok("time  stress[Pa]\n0   1.5\n\n0.5  2.5\n# end\n");
  ASSERT_EQ(header.blocks.at(0).channels.size(), 2U);
  EXPECT_EQ(header.blocks[0].channels[1].name, "stress");
  EXPECT_EQ(header.blocks[0].channels[1].unit, "Pa");
  EXPECT_THAT(header.blocks[0].channels[1].samples, ElementsAre(1.5, 2.5));
  const Dataset tabs = delimited_ok("a\t\tb\n1\t\t2\n3\t \t4\n");
  ASSERT_EQ(tabs.blocks.at(0).channels.size(), 2U);
  EXPECT_THAT(tabs.blocks[0].channels[1].samples, ElementsAre(2.0, 4.0));
}

TEST(ForeignWhitespace, ARaggedRowNamesItsLineAndTheLayoutsTried) {
  auto d = parse_delimited("# a b c\n1 2 3\n4 5 6\n7 8\n", "ragged.dat");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message, HasSubstr("ragged.dat:4: row has 2 fields"));
  EXPECT_THAT(d.error().message, HasSubstr("layouts tried:"));
  EXPECT_THAT(d.error().message, HasSubstr("whitespace columns (chosen"));
}

// --- time columns and their units -----------------------------------------------------------

TEST(ForeignTimeColumns, NameSuffixesAndBracketsGiveTheTimeUnit) {
  struct Case {
    const char* header;
    double second_time_s;
    const char* original;
  };
  for (const Case c : {Case{"time_s,strain_V", 0.5, "s"}, Case{"t_ms,strain_V", 5e-4, "ms"},
                       Case{"Time [s],strain_V", 0.5, "s"}, Case{"time (s),strain_V", 0.5, "s"},
                       Case{"elapsed_min,strain_V", 30.0, "min"}}) {
    const Dataset d = delimited_ok(std::string(c.header) + "\n0,1\n0.5,2\n");
    const Block& b = d.blocks.at(0);
    EXPECT_EQ(b.channels[1].time_channel, b.channels[0].name) << c.header;
    EXPECT_EQ(b.channels[0].unit, "s") << c.header;
    EXPECT_EQ(b.channels[0].properties.get("original_unit"), c.original) << c.header;
    EXPECT_THAT(b.channels[0].samples[1], DoubleEq(c.second_time_s)) << c.header;
  }
  // A unit suffix on any other name is not a time column.
  const Dataset other = delimited_ok("strain_V,stress_s\n0,1\n");
  EXPECT_TRUE(other.blocks[0].channels[0].time_channel.empty());
}

// --- a file no layout fits ----------------------------------------------------------------------

TEST(ForeignLayouts, AnUnreadableTableNamesTheLineAndEveryLayoutTried) {
  auto d = parse_delimited("a,b\n1,2\n3,4,5,6\n", "bad.csv");
  ASSERT_FALSE(d.has_value());
  const std::string& m = d.error().message;
  EXPECT_THAT(m, HasSubstr("bad.csv:3: row has 4 fields but the header (line 1) has 2 columns"));
  EXPECT_THAT(m, HasSubstr("layouts tried: wide X,Y pairs"));
  EXPECT_THAT(m, HasSubstr("whitespace columns (the header holds ',')"));
  EXPECT_THAT(m, HasSubstr("table with ',' separator"));
  EXPECT_EQ(m.find('\n'), std::string::npos);
}

}  // namespace
}  // namespace shearrev::io
