// LabVIEW Measurement File reader: the real files of shared/data/formats/lvm (expected values
// from lvm_read's test suite and the files' own headers) and small hand-written variants.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "io/readers.hpp"
#include "tests/test_paths.hpp"

namespace shearrev::io {
namespace {
using ::testing::HasSubstr;

std::filesystem::path shared_lvm(const std::string& name) {
  return shearrev::testing::shared_formats_dir() / "lvm" / name;
}
std::filesystem::path fixture(const std::string& name) {
  return shearrev::testing::fixtures_dir() / "io" / "text" / name;
}

// The values below are printed with 6-7 significant digits in the files; from_chars rounds
// correctly, so the decoded double equals the same literal exactly (EXPECT_DOUBLE_EQ, 4 ulp).

TEST(ReadLvm, ShortFileHasDecimalCommaAndAUniformTimeBase) {
  const auto path = shared_lvm("short.lvm");
  SHEARREV_REQUIRE_SHARED_FILE(path);
  auto d = read_lvm(path);
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->format, "lvm");
  EXPECT_EQ(d->properties.get("Decimal_Separator"), ",");
  EXPECT_EQ(d->properties.get("X_Columns"), "No");
  ASSERT_EQ(d->blocks.size(), 1U);
  const Block& b = d->blocks[0];
  ASSERT_EQ(b.channels.size(), 2U);
  const Channel& first = b.channels[0];
  EXPECT_EQ(first.name, "Excitation (Trigger)");
  EXPECT_EQ(first.unit, "Newtons");
  EXPECT_EQ(b.channels[1].unit, "m/s^2");
  EXPECT_EQ(first.count, 10U);
  ASSERT_EQ(first.samples.size(), 10U);
  EXPECT_DOUBLE_EQ(first.samples[0], 0.914018);
  EXPECT_DOUBLE_EQ(b.channels[1].samples[9], 1.212775);
  ASSERT_TRUE(first.time_base.has_value());
  EXPECT_DOUBLE_EQ(first.time_base->dt_s, 3.90625e-5);
  EXPECT_EQ(first.time_base->t0_s, 0.0);
  EXPECT_EQ(first.properties.get("Samples"), "10");
}

TEST(ReadLvm, MultiTimeColumnFileGivesEachChannelItsOwnTimeChannel) {
  const auto path = shared_lvm("multi_time_column.lvm");
  SHEARREV_REQUIRE_SHARED_FILE(path);
  auto d = read_lvm(path);
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& b = d->blocks[0];
  ASSERT_EQ(b.channels.size(), 4U);
  const Channel* x1 = b.find_channel("X_Value 1");
  const Channel* y1 = b.find_channel("Voltage");
  const Channel* x2 = b.find_channel("X_Value 2");
  const Channel* y2 = b.find_channel("Acceleration");
  ASSERT_TRUE(x1 && y1 && x2 && y2);
  // First row of the data columns, in file order X, Y, X, Y.
  EXPECT_EQ(x1->samples[0], 0.0);
  EXPECT_DOUBLE_EQ(y1->samples[0], -0.035229);
  EXPECT_EQ(x2->samples[0], 0.0);
  EXPECT_DOUBLE_EQ(y2->samples[0], 0.532608);
  EXPECT_EQ(y1->time_channel, "X_Value 1");
  EXPECT_EQ(y2->time_channel, "X_Value 2");
  EXPECT_EQ(y1->unit, "Volts");
  EXPECT_EQ(y2->unit, "g");
  EXPECT_EQ(x1->unit, "s");
  EXPECT_EQ(y1->count, 3U);  // the file holds 3 rows although its header declares 51200
  auto t = sample_times(b, *y2, "multi_time_column.lvm");
  ASSERT_TRUE(t.has_value()) << t.error().message;
  EXPECT_DOUBLE_EQ((*t)[1], 1.953125e-5);
}

TEST(ReadLvm, WithCommentsKeepsTheCommentColumnAsTextAndLatin1AsUtf8) {
  const auto path = shared_lvm("with_comments.lvm");
  SHEARREV_REQUIRE_SHARED_FILE(path);
  auto d = read_lvm(path);
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->properties.get("encoding"), "windows-1252");
  const Block& b = d->blocks[0];
  ASSERT_EQ(b.channels.size(), 4U);  // X_Value + 3 channels; the Comment column is no channel
  EXPECT_EQ(b.channels[0].name, "X_Value");
  EXPECT_DOUBLE_EQ(b.channels[1].samples[0], 1.833787);  // first data row, second column
  EXPECT_EQ(b.channels[1].name, "Press\u00e3o ABS. (MPa)");
  EXPECT_EQ(b.channels[1].unit, "MPa");
  EXPECT_EQ(b.channels[2].name, "Temperatura (\u00b0C)");
  EXPECT_EQ(b.channels[2].unit, "\u00b0C");
  EXPECT_EQ(b.channels[3].count, 9U);
  EXPECT_EQ(b.channels[1].time_channel, "X_Value");
  EXPECT_EQ(b.properties.get("comment row 0"), "LOST COMMUNICATION");
  EXPECT_EQ(b.properties.get("comment row 1"), "OK");
  EXPECT_EQ(b.properties.get("comment_rows"), "9");
}

TEST(ReadLvm, ReadsEverySegmentAsABlock) {
  auto d = read_lvm(fixture("two_segments.lvm"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  EXPECT_EQ(d->properties.get("Description"), "\"two lines\"");
  ASSERT_EQ(d->blocks.size(), 2U);
  const Block& s1 = d->blocks[0];
  const Block& s2 = d->blocks[1];
  EXPECT_EQ(s1.name, "segment 1");
  EXPECT_EQ(s2.name, "segment 2");
  EXPECT_EQ(s1.properties.get("Notes"), "first run");
  ASSERT_EQ(s1.channels.size(), 2U);
  EXPECT_EQ(s1.channels[1].name, "temperature");
  EXPECT_EQ(s1.channels[1].unit, "\u00b0C");
  EXPECT_THAT(s1.channels[1].samples, ::testing::ElementsAre(20.0, 21.0, 22.0));
  ASSERT_EQ(s2.channels.size(), 1U);
  EXPECT_THAT(s2.channels[0].samples, ::testing::ElementsAre(5.0, 6.0));
  ASSERT_TRUE(s2.channels[0].time_base.has_value());
  EXPECT_EQ(s2.channels[0].time_base->t0_s, 10.0);
  EXPECT_EQ(s2.channels[0].time_base->dt_s, 0.25);
}

TEST(ReadLvm, ColumnsMayEndEarlyWithEmptyTrailingFields) {
  auto d = read_lvm(fixture("empty_fields.lvm"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& b = d->blocks[0];
  ASSERT_EQ(b.channels.size(), 4U);
  EXPECT_EQ(b.channels[0].count, 3U);
  EXPECT_EQ(b.channels[1].count, 3U);
  EXPECT_EQ(b.channels[2].name, "Untitled");
  EXPECT_EQ(b.channels[2].count, 0U);
  EXPECT_THAT(b.channels[3].samples, ::testing::ElementsAre(4.0, 5.0));
}

TEST(ReadLvm, ReadsCommaSeparatedFilesWithoutDecimalSeparatorLine) {
  auto d = read_lvm(fixture("comma_no_decimal_separator.lvm"));
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& b = d->blocks[0];
  ASSERT_EQ(b.channels.size(), 2U);
  EXPECT_EQ(b.channels[1].name, "Voltage");
  EXPECT_EQ(b.channels[1].unit, "Volts");
  EXPECT_DOUBLE_EQ(b.channels[1].samples[0], -0.008807);
  EXPECT_THAT(b.channels[0].samples, ::testing::ElementsAre(0.0, 0.1));
}

constexpr std::string_view kHeader =
    "LabVIEW Measurement\t\nSeparator\tTab\nDecimal_Separator\t.\nX_Columns\tOne\n"
    "***End_of_Header***\t\n\t\n";
constexpr std::string_view kSegment =
    "Channels\t2\t\nSamples\t2\t2\t\nY_Unit_Label\tV\tA\t\n***End_of_Header***\t\t\t\n"
    "X_Value\tu\ti\tComment\n";

std::string lvm_error(const std::string& text) {
  auto d = parse_lvm(text, "bad.lvm");
  EXPECT_FALSE(d.has_value());
  return d ? std::string() : d.error().message;
}

TEST(ParseLvm, AHeaderlessSecondSegmentReusesTheChannelNames) {
  const std::string text =
      std::string(kHeader) + std::string(kSegment) + "0\t1\t2\n1\t3\t4\n\n2\t5\t6\n";
  auto d = parse_lvm(text, "mem.lvm");
  ASSERT_TRUE(d.has_value()) << d.error().message;
  ASSERT_EQ(d->blocks.size(), 2U);
  EXPECT_EQ(d->blocks[1].channels[2].name, "i");
  EXPECT_THAT(d->blocks[1].channels[2].samples, ::testing::ElementsAre(6.0));
}

TEST(ParseLvm, LeavesUnrequestedChannelsUndecodedButDecodesTheirTimeColumn) {
  const std::string text = std::string(kHeader) + std::string(kSegment) + "0\t1\tx\n1\t3\ty\n";
  auto d = parse_lvm(text, "mem.lvm", ReadOptions{.channels = {"u"}});
  ASSERT_TRUE(d.has_value()) << d.error().message;
  const Block& b = d->blocks[0];
  EXPECT_TRUE(b.channels[0].decoded);
  EXPECT_TRUE(b.channels[1].decoded);
  EXPECT_FALSE(b.channels[2].decoded);
  EXPECT_EQ(b.channels[2].count, 2U);
}

TEST(ParseLvm, MetadataOnlyDecodesNothingButCountsSamples) {
  const std::string text = std::string(kHeader) + std::string(kSegment) + "0\t1\t2\n1\t3\t4\n";
  auto d = parse_lvm(text, "mem.lvm", ReadOptions{.metadata_only = true});
  ASSERT_TRUE(d.has_value()) << d.error().message;
  for (const Channel& c : d->blocks[0].channels) {
    EXPECT_FALSE(c.decoded);
    EXPECT_EQ(c.count, 2U);
  }
}

TEST(ParseLvm, AGapInAColumnIsAnErrorNamingTheLineAndTheColumn) {
  const std::string text =
      std::string(kHeader) + std::string(kSegment) + "0\t1\t2\n1\t\t4\n2\t5\t6\n";
  EXPECT_THAT(lvm_error(text), HasSubstr("bad.lvm:14: column 2 ('u'): a value after the column"));
}

TEST(ParseLvm, ANonNumericCellNamesTheLineAndTheColumn) {
  const std::string text = std::string(kHeader) + std::string(kSegment) + "0\t1\t2\n1\t3\tabc\n";
  EXPECT_THAT(lvm_error(text), HasSubstr("bad.lvm:13: column 3 ('i'): 'abc' is not a number"));
}

TEST(ParseLvm, RejectsNanInfinityAndOverflow) {
  for (const char* value : {"NaN", "Inf", "-Inf", "1e999"}) {
    const std::string text = std::string(kHeader) + std::string(kSegment) + "0\t1\t" + value + "\n";
    const std::string message = lvm_error(text);
    EXPECT_THAT(message, HasSubstr("bad.lvm:12: column 3 ('i')")) << value;
    EXPECT_THAT(message, HasSubstr("finite")) << value;
  }
}

TEST(ParseLvm, ExtraFieldsWithoutACommentHeadingAreAnError) {
  const std::string text =
      std::string(kHeader) + "Channels\t1\n***End_of_Header***\nX_Value\tu\n0\t1\t2\n";
  EXPECT_THAT(lvm_error(text), HasSubstr("bad.lvm:10: row has more than 2 fields"));
}

TEST(ParseLvm, ATruncatedFileHeaderIsAnError) {
  EXPECT_THAT(lvm_error("LabVIEW Measurement\t\nWriter_Version\t2\nSeparator\tTab\n"),
              HasSubstr("bad.lvm:3: truncated LVM header"));
}

TEST(ParseLvm, ATruncatedSegmentHeaderIsAnError) {
  EXPECT_THAT(
      lvm_error(std::string(kHeader) + "Channels\t2\nSamples\t1\t1\n"),
      HasSubstr("bad.lvm:8: truncated LVM segment header: the header that starts at line 7"));
}

TEST(ParseLvm, AFileWithoutDataRowsIsAnError) {
  EXPECT_THAT(lvm_error(std::string(kHeader) + std::string(kSegment)), HasSubstr("header only"));
}

TEST(ParseLvm, TextThatIsNoLvmIsAnError) {
  EXPECT_THAT(lvm_error("a,b\n1,2\n"),
              HasSubstr("bad.lvm:1: 'a,b'; expected 'LabVIEW Measurement'"));
  EXPECT_THAT(lvm_error(""), HasSubstr("bad.lvm:1: empty file"));
}

TEST(ParseLvm, AnUnknownXColumnsModeIsAnError) {
  EXPECT_THAT(lvm_error("LabVIEW Measurement\nX_Columns\tSome\n***End_of_Header***\n"),
              HasSubstr("bad.lvm:2: X_Columns 'Some'; expected No, One or Multi"));
}

TEST(ReadLvm, AMissingFileIsAnErrorNamingTheFile) {
  auto d = read_lvm("/nonexistent/missing.lvm");
  ASSERT_FALSE(d.has_value());
  EXPECT_THAT(d.error().message, HasSubstr("missing.lvm"));
}

}  // namespace
}  // namespace shearrev::io
