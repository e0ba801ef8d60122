// Delimited text reader and the shared text helpers (encoding, number parsing).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "io/readers.hpp"
#include "io/text_common.hpp"
#include "tests/test_paths.hpp"

namespace shearrev::io {
namespace {
using ::testing::HasSubstr;

std::filesystem::path fixture(const std::string& name) {
  return shearrev::testing::fixtures_dir() / "io" / "text" / name;
}

Dataset parse_ok(std::string_view text, const ReadOptions& options = {}) {
  auto result = parse_delimited(text, "mem.csv", options);
  EXPECT_TRUE(result.has_value()) << (result ? "" : result.error().message);
  return result ? std::move(result).value() : Dataset{};
}

std::string parse_error(std::string_view text, std::string_view name = "bad.csv") {
  auto result = parse_delimited(text, name);
  EXPECT_FALSE(result.has_value());
  return result ? std::string() : result.error().message;
}

// Values written with few digits are parsed exactly by from_chars (correctly rounded), so
// decoded samples are compared with EXPECT_DOUBLE_EQ (4 ulp) against the same literal.

TEST(ParseDelimited, ReadsMetadataHeaderUnitsAndUniformTimeBase) {
  const Dataset d = parse_ok(
      "# sample_rate_hz: 2000\n# temperature_C: 20.0\n"
      "stress [Pa],rate [1/s]\n1.5,2\n2.5,3\n");
  EXPECT_EQ(d.format, "csv");
  ASSERT_EQ(d.blocks.size(), 1U);
  const Block& b = d.blocks[0];
  EXPECT_EQ(b.name, "mem");
  EXPECT_EQ(b.properties.get("temperature_C"), "20.0");
  ASSERT_EQ(b.channels.size(), 2U);
  EXPECT_EQ(b.channels[0].name, "stress");
  EXPECT_EQ(b.channels[0].unit, "Pa");
  EXPECT_EQ(b.channels[1].unit, "1/s");
  EXPECT_TRUE(b.channels[0].decoded);
  EXPECT_EQ(b.channels[0].count, 2U);
  EXPECT_THAT(b.channels[0].samples, ::testing::ElementsAre(1.5, 2.5));
  ASSERT_TRUE(b.channels[1].time_base.has_value());
  EXPECT_DOUBLE_EQ(b.channels[1].time_base->dt_s, 1.0 / 2000.0);
  EXPECT_EQ(b.channels[1].time_base->t0_s, 0.0);
}

TEST(ParseDelimited, DetectsSemicolonWithDecimalComma) {
  const Dataset d = parse_ok("a;b\n1,5;2,25\n3;4,5\n");
  EXPECT_EQ(d.properties.get("separator"), ";");
  const Block& b = d.blocks[0];
  ASSERT_EQ(b.channels.size(), 2U);
  EXPECT_THAT(b.channels[0].samples, ::testing::ElementsAre(1.5, 3.0));
  EXPECT_THAT(b.channels[1].samples, ::testing::ElementsAre(2.25, 4.5));
}

TEST(ParseDelimited, DetectsTabWithDecimalComma) {
  const Dataset d = parse_ok("x [mm]\ty [N]\n1,5\t-2\n");
  EXPECT_EQ(d.properties.get("separator"), "tab");
  EXPECT_THAT(d.blocks[0].channels[0].samples,
              ::testing::ElementsAre(::testing::DoubleEq(1.5e-3)));  // mm -> m
  EXPECT_EQ(d.blocks[0].channels[1].unit, "N");
}

TEST(ParseDelimited, ReadsAUnitsRowBelowTheHeader) {
  const Dataset d = parse_ok("t,strain,stress\ns,-,[Pa]\n0,0.1,10\n1,0.2,20\n");
  const Block& b = d.blocks[0];
  EXPECT_EQ(b.channels[1].unit, "-");
  EXPECT_EQ(b.channels[2].unit, "Pa");
  EXPECT_EQ(b.channels[2].count, 2U);
}

TEST(ParseDelimited, AcceptsUnitsInParentheses) {
  const Dataset d = parse_ok("torque (mN m),angle\n1,2\n");
  EXPECT_EQ(d.blocks[0].channels[0].name, "torque");
  EXPECT_EQ(d.blocks[0].channels[0].unit, "N m");  // converted to SI on reading
  EXPECT_EQ(d.blocks[0].channels[0].properties.get("original_unit"), "mN m");
  EXPECT_EQ(d.blocks[0].channels[1].unit, "");
}

TEST(ParseDelimited, MakesTheTimeColumnTheExplicitTimeChannel) {
  const Dataset d = parse_ok("# sample_rate_hz: 10\nTime [s],x\n0,1\n0.5,2\n");
  const Block& b = d.blocks[0];
  EXPECT_EQ(b.channels[1].time_channel, "Time");
  EXPECT_FALSE(b.channels[1].time_base.has_value());  // the time column wins
  EXPECT_TRUE(b.channels[0].time_channel.empty());
  auto t = sample_times(b, b.channels[1], "mem.csv");
  ASSERT_TRUE(t.has_value());
  EXPECT_THAT(*t, ::testing::ElementsAre(0.0, 0.5));
}

TEST(ParseDelimited, ConvertsMillisecondTimeToSecondsAndKeepsTheOriginalUnit) {
  const Dataset d = parse_ok("t [ms],x\n0,1\n250,2\n");
  const Channel& t = d.blocks[0].channels[0];
  EXPECT_EQ(t.unit, "s");
  EXPECT_EQ(t.properties.get("original_unit"), "ms");
  EXPECT_THAT(t.samples, ::testing::ElementsAre(0.0, 0.25));
}

TEST(ParseDelimited, ATimeColumnInAnotherUnitIsAnOrdinaryChannel) {
  const Dataset d = parse_ok("time [K],x\n1,2\n");
  EXPECT_TRUE(d.blocks[0].channels[1].time_channel.empty());
}

TEST(ParseDelimited, AcceptsTrailingEmptyLinesTrailingSeparatorsAndComments) {
  const Dataset d = parse_ok("a,b,\n1,2,\n# a comment\n\n3,4\n\n\n");
  const Block& b = d.blocks[0];
  ASSERT_EQ(b.channels.size(), 2U);
  EXPECT_THAT(b.channels[1].samples, ::testing::ElementsAre(2.0, 4.0));
}

TEST(ParseDelimited, NamesTheColumnsOfAFileWithoutHeader) {
  const Dataset d = parse_ok("1,2\n3,4\n");
  const Block& b = d.blocks[0];
  ASSERT_EQ(b.channels.size(), 2U);
  EXPECT_EQ(b.channels[0].name, "column 1");
  EXPECT_THAT(b.channels[0].samples, ::testing::ElementsAre(1.0, 3.0));
}

TEST(ParseDelimited, ReadsQuotedCellsAndMakesDuplicateNamesUnique) {
  const Dataset d = parse_ok("\"a, b [V]\",x,x\n\"1.5\",2,3\n");
  const Block& b = d.blocks[0];
  EXPECT_EQ(b.channels[0].name, "a, b");
  EXPECT_EQ(b.channels[0].unit, "V");
  EXPECT_EQ(b.channels[2].name, "x (2)");
  EXPECT_THAT(b.channels[0].samples, ::testing::ElementsAre(1.5));
}

TEST(ParseDelimited, UsesDtAndT0Metadata) {
  auto d = read_delimited(fixture("plain_lf.csv"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Channel& a = d->blocks[0].channels[0];
  EXPECT_EQ(a.name, "a");
  EXPECT_EQ(a.unit, "V");
  ASSERT_TRUE(a.time_base.has_value());
  EXPECT_EQ(a.time_base->dt_s, 0.25);
  EXPECT_EQ(a.time_base->t0_s, 1.5);
}

// --- encodings and fixtures --------------------------------------------------------------

TEST(ReadDelimited, ReadsUtf8WithBomAndCrlf) {
  auto d = read_delimited(fixture("utf8_bom_crlf.csv"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->properties.get("encoding"), "utf-8-bom");
  const Block& b = d->blocks[0];
  EXPECT_EQ(b.name, "utf8_bom_crlf");
  EXPECT_EQ(b.properties.get("sample_rate_hz"), "2000");
  EXPECT_EQ(b.channels[0].name, "stress");  // no BOM bytes left in the first name
  EXPECT_EQ(b.channels[1].unit, "1/s");     // no CR left in the last unit
  EXPECT_THAT(b.channels[0].samples, ::testing::ElementsAre(1.5, 2.5, -325.0));
}

TEST(ReadDelimited, ReadsUtf16LeWithBom) {
  auto d = read_delimited(fixture("utf16le_bom_tab_crlf.txt"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->properties.get("encoding"), "utf-16le");
  const Block& b = d->blocks[0];
  ASSERT_EQ(b.channels.size(), 3U);
  EXPECT_EQ(b.channels[1].unit, "Pa s");  // units converted to SI on reading
  EXPECT_EQ(b.channels[1].properties.get("original_unit"), "mPa\u00b7s");
  EXPECT_EQ(b.channels[2].unit, "N m");
  EXPECT_EQ(b.channels[2].properties.get("original_unit"), "\u00b5N\u00b7m");
  EXPECT_EQ(b.channels[1].time_channel, "time");
  EXPECT_THAT(b.channels[0].samples, ::testing::ElementsAre(0.0, 0.5, 1.0));
  EXPECT_THAT(b.channels[1].samples,
              ::testing::ElementsAre(::testing::DoubleEq(1.5e-3), ::testing::DoubleEq(2.5e-3),
                                     ::testing::DoubleEq(3.5e-3)));
}

TEST(ReadDelimited, TranscodesWindows1252ToUtf8) {
  auto d = read_delimited(fixture("cp1252_semicolon.txt"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->properties.get("encoding"), "windows-1252");
  const Block& b = d->blocks[0];
  EXPECT_EQ(b.properties.get("operator"), "M\u00fcller");
  EXPECT_EQ(b.properties.get_number("temperature_C"), 20.0);
  EXPECT_EQ(b.channels[0].unit, "degC");  // units converted to SI on reading
  EXPECT_EQ(b.channels[0].properties.get("original_unit"), "\u00b0C");
  EXPECT_EQ(b.channels[1].properties.get("original_unit"), "\u00b5N\u00b7m");
  EXPECT_EQ(b.channels[2].properties.get("original_unit"), "mPa\u00b7s");
  EXPECT_THAT(b.channels[2].samples,
              ::testing::ElementsAre(::testing::DoubleEq(0.1), ::testing::DoubleEq(0.0905)));
}

TEST(ReadDelimited, ReadsDecimalCommaWithUnitsRow) {
  auto d = read_delimited(fixture("decimal_comma_units_row.csv"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& b = d->blocks[0];
  EXPECT_EQ(b.channels[1].unit, "m");  // mm converted to SI on reading
  EXPECT_EQ(b.channels[1].properties.get("original_unit"), "mm");
  EXPECT_EQ(b.channels[1].time_channel, "time");
  EXPECT_THAT(b.channels[1].samples,
              ::testing::ElementsAre(::testing::DoubleEq(1.25e-3), ::testing::DoubleEq(2.5e-3),
                                     ::testing::DoubleEq(3.75e-3)));
}

TEST(ReadDelimited, ReadsTabSeparatedWithMillisecondTime) {
  auto d = read_delimited(fixture("tab_time_ms.tsv"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& b = d->blocks[0];
  EXPECT_THAT(b.channels[0].samples, ::testing::ElementsAre(0.0, 0.5, 1.0));
  EXPECT_EQ(b.channels[2].time_channel, "Time");
  EXPECT_EQ(b.channels[1].unit, "1");
}

// --- read options ------------------------------------------------------------------------

TEST(ParseDelimited, LeavesUnrequestedChannelsUndecodedWithoutConvertingThem) {
  // The unrequested column holds text: it must not even be converted.
  const Dataset d = parse_ok("a,b\n1,junk\n2,junk\n", ReadOptions{.channels = {"A"}});
  const Block& b = d.blocks[0];
  EXPECT_TRUE(b.channels[0].decoded);
  EXPECT_FALSE(b.channels[1].decoded);
  EXPECT_TRUE(b.channels[1].samples.empty());
  EXPECT_EQ(b.channels[1].count, 2U);
  EXPECT_EQ(b.channels[1].name, "b");
}

TEST(ParseDelimited, DecodesTheTimeChannelOfARequestedChannel) {
  const Dataset d = parse_ok("time,a,b\n0,1,2\n1,3,4\n", ReadOptions{.channels = {"b"}});
  const Block& b = d.blocks[0];
  EXPECT_TRUE(b.channels[0].decoded);
  EXPECT_FALSE(b.channels[1].decoded);
  EXPECT_TRUE(b.channels[2].decoded);
}

TEST(ParseDelimited, MetadataOnlyDecodesNothingButCountsSamples) {
  const Dataset d = parse_ok("time,a\n0,1\n1,3\n2,5\n", ReadOptions{.metadata_only = true});
  for (const Channel& c : d.blocks[0].channels) {
    EXPECT_FALSE(c.decoded);
    EXPECT_TRUE(c.samples.empty());
    EXPECT_EQ(c.count, 3U);
  }
}

// --- errors ------------------------------------------------------------------------------

TEST(ReadDelimited, AMissingFileIsAnErrorNamingTheFile) {
  auto d = read_delimited("/nonexistent/dir/missing.csv");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message, HasSubstr("missing.csv"));
}

TEST(ParseDelimited, AnEmptyFileIsAnError) {
  EXPECT_THAT(parse_error(""), HasSubstr("bad.csv:1: empty file"));
  EXPECT_THAT(parse_error("\n\n  \n"), HasSubstr("bad.csv:1: empty file"));
  EXPECT_THAT(parse_error("# a: 1\n"), HasSubstr("bad.csv:1: the file ends after its metadata"));
}

TEST(ParseDelimited, AHeaderWithoutDataRowsIsAnErrorNamingTheLine) {
  EXPECT_THAT(parse_error("# k: v\na,b\n"), HasSubstr("bad.csv:3: header only"));
  EXPECT_THAT(parse_error("a,b\ns,Pa\n\n"), HasSubstr("bad.csv:3: header only"));
}

TEST(ParseDelimited, ANonNumericCellNamesTheLineAndTheColumn) {
  const std::string message = parse_error("a,b\n1,2\n3,x3\n");
  EXPECT_THAT(message, HasSubstr("bad.csv:3: column 2 ('b'): 'x3' is not a number"));
}

TEST(ParseDelimited, AnEmptyCellNamesTheLineAndTheColumn) {
  EXPECT_THAT(parse_error("a;b\n1;\n"), HasSubstr("bad.csv:2: column 2 ('b'): '' is an empty"));
}

TEST(ParseDelimited, RejectsNanInfinityAndOverflow) {
  for (const char* value : {"nan", "NaN", "inf", "-inf", "infinity", "1e999", "-1e400"}) {
    const std::string message = parse_error(std::string("a,b\n1,2\n3,") + value + "\n");
    EXPECT_THAT(message, HasSubstr("bad.csv:3: column 2 ('b')")) << value;
    EXPECT_THAT(message, HasSubstr("finite")) << value;
  }
}

TEST(ParseDelimited, ARaggedRowNamesTheLineAndTheFieldCounts) {
  EXPECT_THAT(parse_error("a,b,c\n1,2,3\n4,5\n"),
              HasSubstr("bad.csv:3: row has 2 fields but the header (line 1) has 3 columns"));
  EXPECT_THAT(parse_error("a,b\n1,2\n4,5,6,7\n"),
              HasSubstr("bad.csv:3: row has 4 fields but the header (line 1) has 2 columns"));
}

TEST(ParseDelimited, AnInvalidSampleRateNamesItsMetadataLine) {
  EXPECT_THAT(parse_error("# x: 1\n# sample_rate_hz: fast\na\n1\n"),
              HasSubstr("bad.csv:2: metadata 'sample_rate_hz' is 'fast'"));
  EXPECT_THAT(parse_error("# dt_s: -1\na\n1\n"), HasSubstr("bad.csv:1: metadata 'dt_s'"));
}

TEST(ParseDelimited, ErrorMessagesAreOneLine) {
  const std::string message = parse_error("a,b\n1,x\ry\n");
  EXPECT_EQ(message.find('\n'), std::string::npos);
  EXPECT_EQ(message.find('\r'), std::string::npos);
}

// --- shared helpers ----------------------------------------------------------------------

TEST(ParseNumber, AcceptsPlusSignSpacesDecimalCommaAndUnderflow) {
  double v = 0.0;
  EXPECT_EQ(detail::parse_number(" +1.5 ", false, v), detail::NumberStatus::kOk);
  EXPECT_EQ(v, 1.5);
  EXPECT_EQ(detail::parse_number("-2,5", true, v), detail::NumberStatus::kOk);
  EXPECT_EQ(v, -2.5);
  EXPECT_EQ(detail::parse_number("1e-400", false, v), detail::NumberStatus::kOk);
  EXPECT_EQ(v, 0.0);
  EXPECT_EQ(detail::parse_number("0.0001e400", false, v), detail::NumberStatus::kOverflow);
  EXPECT_EQ(detail::parse_number("1,5", false, v), detail::NumberStatus::kNotANumber);
  EXPECT_EQ(detail::parse_number("1,2,3", true, v), detail::NumberStatus::kNotANumber);
  EXPECT_EQ(detail::parse_number("1.000,5", true, v), detail::NumberStatus::kNotANumber);
  EXPECT_EQ(detail::parse_number("0x10", false, v), detail::NumberStatus::kNotANumber);
  EXPECT_EQ(detail::parse_number("+-1", false, v), detail::NumberStatus::kNotANumber);
  EXPECT_EQ(detail::parse_number("  ", false, v), detail::NumberStatus::kEmpty);
}

TEST(DecodeToUtf8, TranscodesWindows1252AndUtf16SurrogatePairs) {
  std::string storage;
  std::string_view text;
  EXPECT_EQ(detail::decode_to_utf8("\xB5\xB7\xB0\x80", storage, text),
            detail::TextEncoding::kWindows1252);
  EXPECT_EQ(text, "\u00b5\u00b7\u00b0\u20ac");
  // U+1D11E (musical G clef) as a surrogate pair, then an unpaired low surrogate.
  const std::string utf16("\xFF\xFE\x34\xD8\x1E\xDD\x00\xDC", 8);
  EXPECT_EQ(detail::decode_to_utf8(utf16, storage, text), detail::TextEncoding::kUtf16Le);
  EXPECT_EQ(text, "\U0001D11E\uFFFD");
  EXPECT_EQ(detail::decode_to_utf8("plain \xC2\xB5", storage, text), detail::TextEncoding::kUtf8);
  EXPECT_EQ(text, "plain \u00b5");
}

TEST(IsValidUtf8, RejectsOverlongsSurrogatesAndTruncatedSequences) {
  EXPECT_TRUE(detail::is_valid_utf8("abc \xE2\x82\xAC \xF0\x9D\x84\x9E"));
  EXPECT_FALSE(detail::is_valid_utf8("\xC0\xAF"));          // overlong '/'
  EXPECT_FALSE(detail::is_valid_utf8("\xED\xA0\x80"));      // surrogate
  EXPECT_FALSE(detail::is_valid_utf8("abcdefgh\xE2\x82"));  // truncated after the fast path
  EXPECT_FALSE(detail::is_valid_utf8("\xF4\x90\x80\x80"));  // above U+10FFFF
}

TEST(IsValidUtf8, CountsTheLineFeedsInTheSamePassAsCountByteDoes) {
  // Line feeds in the eight-byte fast path, next to multi-byte characters and in the tail.
  const std::string text = "1,2\n3,4\n\n\xC2\xB5s,\xE2\x82\xAC\n12345678\n\r\nabc\n";
  for (std::size_t from = 0; from < text.size(); ++from) {
    const std::string_view piece = std::string_view(text).substr(from);
    if (!detail::is_valid_utf8(piece)) continue;  // cut inside a character
    std::size_t newlines = 99;
    EXPECT_TRUE(detail::is_valid_utf8_counting_newlines(piece, newlines));
    EXPECT_EQ(newlines, detail::count_byte(piece, '\n')) << from;
  }
  std::size_t newlines = 0;
  EXPECT_FALSE(detail::is_valid_utf8_counting_newlines("a\nb\xC0\xAF\n", newlines));
}

}  // namespace
}  // namespace shearrev::io
