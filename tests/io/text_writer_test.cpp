// Text writers: write_delimited and write_lvm, checked by reading their output back.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "core/atomic_file.hpp"
#include "io/readers.hpp"
#include "tests/test_paths.hpp"

namespace shearrev::io {
namespace {
using ::testing::HasSubstr;

Channel make_channel(std::string name, std::string unit, std::vector<double> samples) {
  Channel c;
  c.name = std::move(name);
  c.unit = std::move(unit);
  c.count = samples.size();
  c.samples = std::move(samples);
  c.decoded = true;
  return c;
}

/// Values that need all 17 significant digits to round-trip.
std::vector<double> awkward_values(std::size_t n, double scale) {
  std::vector<double> v(n);
  for (std::size_t k = 0; k < n; ++k) {
    v[k] = scale * std::sin(0.1 + static_cast<double>(k)) / 3.0 + 1e-300 * static_cast<double>(k);
  }
  return v;
}

Dataset uniform_dataset() {
  Dataset d;
  Block b;
  b.name = "run";
  b.properties.set("temperature_C", "20.5");
  b.properties.set("note", "two\nlines");
  b.channels.push_back(make_channel("stress", "Pa", awkward_values(50, 123.0)));
  b.channels.push_back(make_channel("strain rate", "1/s", awkward_values(50, -7e-9)));
  for (Channel& c : b.channels) c.time_base = TimeBase{.t0_s = 0.125, .dt_s = 1.0 / 3.0};
  d.blocks.push_back(std::move(b));
  return d;
}

std::string slurp(const std::filesystem::path& path) {
  auto bytes = read_file_bytes(path);
  return bytes ? *bytes : std::string();
}

TEST(WriteDelimited, RoundTripsSamplesExactlyWithSeventeenDigits) {
  const auto dir = shearrev::testing::scratch_dir("write_delimited_exact");
  const auto path = dir / "out.csv";
  const Dataset original = uniform_dataset();
  ASSERT_TRUE(write_delimited(
      original, path, DelimitedWriteOptions{.write_time_column = false, .significant_digits = 17}));
  auto back = read_delimited(path);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  const Block& b = back->blocks[0];
  EXPECT_EQ(b.name, "out");
  EXPECT_EQ(b.properties.get("temperature_C"), "20.5");
  EXPECT_EQ(b.properties.get("note"), "two lines");
  ASSERT_EQ(b.channels.size(), 2U);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(b.channels[k].name, original.blocks[0].channels[k].name);
    EXPECT_EQ(b.channels[k].unit, original.blocks[0].channels[k].unit);
    EXPECT_EQ(b.channels[k].samples, original.blocks[0].channels[k].samples);  // bit-exact
    ASSERT_TRUE(b.channels[k].time_base.has_value());
    EXPECT_EQ(b.channels[k].time_base->dt_s, 1.0 / 3.0);  // dt_s is written exactly too
    EXPECT_EQ(b.channels[k].time_base->t0_s, 0.125);
  }
}

TEST(WriteDelimited, WritesATimeColumnThatReadsBackAsTheTimeChannel) {
  const auto dir = shearrev::testing::scratch_dir("write_delimited_time");
  const auto path = dir / "out.tsv";
  ASSERT_TRUE(write_delimited(uniform_dataset(), path,
                              DelimitedWriteOptions{.separator = '\t', .significant_digits = 17}));
  const std::string text = slurp(path);
  EXPECT_THAT(text, HasSubstr("# sample_rate_hz: 3\n"));
  EXPECT_THAT(text, HasSubstr("time [s]\tstress [Pa]\tstrain rate [1/s]\n"));
  auto back = read_delimited(path);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  const Block& b = back->blocks[0];
  ASSERT_EQ(b.channels.size(), 3U);
  EXPECT_EQ(b.channels[1].time_channel, "time");
  auto t = sample_times(b, b.channels[1], "out.tsv");
  ASSERT_TRUE(t.has_value()) << t.error().message;
  EXPECT_EQ((*t)[3], 0.125 + 3.0 * (1.0 / 3.0));
}

TEST(WriteDelimited, WritesSemicolonFilesThatReadBack) {
  const auto dir = shearrev::testing::scratch_dir("write_delimited_semicolon");
  const auto path = dir / "out.csv";
  Dataset d;
  Block b;
  b.channels.push_back(make_channel("a;b", "", {1.5, -2.0}));
  b.channels.push_back(make_channel("quote \"q\" (x)", "", {3.0, 4.0}));
  d.blocks.push_back(std::move(b));
  ASSERT_TRUE(write_delimited(d, path, DelimitedWriteOptions{.separator = ';'}));
  auto back = read_delimited(path);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_EQ(back->properties.get("separator"), ";");
  EXPECT_EQ(back->blocks[0].channels[0].name, "a;b");
  EXPECT_EQ(back->blocks[0].channels[1].name, "quote \"q\" (x)");
  EXPECT_EQ(back->blocks[0].channels[1].unit, "");
  EXPECT_THAT(back->blocks[0].channels[0].samples, ::testing::ElementsAre(1.5, -2.0));
}

TEST(WriteDelimited, RoundsToTheRequestedSignificantDigits) {
  const auto dir = shearrev::testing::scratch_dir("write_delimited_digits");
  const auto path = dir / "out.csv";
  Dataset d;
  Block b;
  b.channels.push_back(make_channel("x", "", {1.0 / 3.0}));
  d.blocks.push_back(std::move(b));
  ASSERT_TRUE(write_delimited(d, path, DelimitedWriteOptions{.significant_digits = 4}));
  EXPECT_EQ(slurp(path), "x\n0.3333\n");
}

TEST(WriteDelimited, RejectsUnequalLengthsNonFiniteSamplesAndBadOptions) {
  const auto dir = shearrev::testing::scratch_dir("write_delimited_errors");
  const auto path = dir / "out.csv";
  Dataset d;
  Block b;
  b.name = "blk";
  b.channels.push_back(make_channel("x", "", {1.0, 2.0}));
  b.channels.push_back(make_channel("y", "", {1.0}));
  d.blocks.push_back(b);
  Status s = write_delimited(d, path);
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("channel 'y' has 1 samples but 'x' has 2"));
  d.blocks[0].channels[1] = make_channel("y", "", {1.0, std::nan("")});
  s = write_delimited(d, path);
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("channel 'y' sample 1 is nan"));
  EXPECT_FALSE(write_delimited(d, path, DelimitedWriteOptions{.separator = '|'}));
  EXPECT_FALSE(write_delimited(d, path, DelimitedWriteOptions{.significant_digits = 0}));
  s = write_delimited(d, path, {}, 3);
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("block index 3"));
  EXPECT_FALSE(std::filesystem::exists(path));  // nothing half-written is left behind
}

TEST(WriteLvm, RoundTripsUniformChannelsOfSeveralBlocksWithXColumnsNo) {
  const auto dir = shearrev::testing::scratch_dir("write_lvm_no");
  const auto path = dir / "out.lvm";
  Dataset d = uniform_dataset();
  d.properties.set("Operator", "shearrev test");
  Block second;
  second.name = "second";
  second.properties.set("Notes", "ramp");
  second.channels.push_back(make_channel("torque", "N m", {1.0, 2.0, 3.0}));
  second.channels.push_back(make_channel("angle", "rad", {0.5}));  // shorter channel
  second.channels[0].time_base = TimeBase{.t0_s = 0.0, .dt_s = 0.01};
  second.channels[1].time_base = TimeBase{.t0_s = 1.0, .dt_s = 0.02};
  d.blocks.push_back(second);
  ASSERT_TRUE(write_lvm(d, path));
  auto back = read_lvm(path);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_EQ(back->properties.get("X_Columns"), "No");
  EXPECT_EQ(back->properties.get("Operator"), "shearrev test");
  ASSERT_EQ(back->blocks.size(), 2U);
  const Block& b1 = back->blocks[0];
  ASSERT_EQ(b1.channels.size(), 2U);
  EXPECT_EQ(b1.properties.get("temperature_C"), "20.5");
  EXPECT_EQ(b1.channels[1].name, "strain rate");
  EXPECT_EQ(b1.channels[1].unit, "1/s");
  EXPECT_EQ(b1.channels[0].samples, d.blocks[0].channels[0].samples);  // bit-exact
  EXPECT_EQ(b1.channels[0].time_base->dt_s, 1.0 / 3.0);
  const Block& b2 = back->blocks[1];
  EXPECT_EQ(b2.properties.get("Notes"), "ramp");
  EXPECT_THAT(b2.channels[1].samples, ::testing::ElementsAre(0.5));
  EXPECT_EQ(b2.channels[1].time_base->t0_s, 1.0);
  EXPECT_EQ(b2.channels[1].time_base->dt_s, 0.02);
}

TEST(WriteLvm, RoundTripsAnExplicitTimeChannelWithXColumnsOne) {
  const auto dir = shearrev::testing::scratch_dir("write_lvm_one");
  const auto path = dir / "out.lvm";
  Dataset d;
  Block b;
  b.channels.push_back(make_channel("t", "s", {0.0, 0.1, 0.35}));
  b.channels.push_back(make_channel("x", "mm", {1.0, 2.0, 3.0}));
  b.channels[1].time_channel = "t";
  d.blocks.push_back(std::move(b));
  ASSERT_TRUE(write_lvm(d, path));
  auto back = read_lvm(path);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_EQ(back->properties.get("X_Columns"), "One");
  const Block& r = back->blocks[0];
  ASSERT_EQ(r.channels.size(), 2U);
  EXPECT_EQ(r.channels[0].name, "X_Value");
  EXPECT_EQ(r.channels[1].time_channel, "X_Value");
  auto t = sample_times(r, r.channels[1], "out.lvm");
  ASSERT_TRUE(t.has_value()) << t.error().message;
  EXPECT_THAT(*t, ::testing::ElementsAre(0.0, 0.1, 0.35));
}

TEST(WriteLvm, RejectsABlockWithoutATimeAxis) {
  const auto dir = shearrev::testing::scratch_dir("write_lvm_no_time");
  Dataset d;
  Block b;
  b.name = "plain";
  b.channels.push_back(make_channel("x", "", {1.0}));
  d.blocks.push_back(std::move(b));
  const Status s = write_lvm(d, dir / "out.lvm");
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("block 'plain' has no single time axis"));
}

TEST(WriteLvm, OutputOfTheDelimitedReaderCanBeWrittenAsLvm) {
  const auto dir = shearrev::testing::scratch_dir("write_lvm_from_csv");
  auto csv = parse_delimited("time [ms],x [V]\n0,1\n500,2\n", "in.csv");
  ASSERT_TRUE(csv.has_value()) << csv.error().message;
  ASSERT_TRUE(write_lvm(*csv, dir / "out.lvm"));
  auto back = read_lvm(dir / "out.lvm");
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_THAT(back->blocks[0].channels[0].samples, ::testing::ElementsAre(0.0, 0.5));
  EXPECT_EQ(back->blocks[0].channels[1].unit, "V");
}

}  // namespace
}  // namespace shearrev::io
