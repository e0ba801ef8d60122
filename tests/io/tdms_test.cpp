// Tests of the TDMS reader and writer: the real files in shared/data/formats/tdms, writer round
// trips, every data type, segment and chunk rules, DAQmx raw data with NI_Scale chains, and
// every error case. Small files are built byte by byte with the helpers below, following NI's
// "TDMS File Format Internal Structure" (and npTDMS for the DAQmx index).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "io/readers.hpp"
#include "test_paths.hpp"

namespace shearrev::io {
namespace {

using ::testing::HasSubstr;

// --- byte builder ------------------------------------------------------------------------------
class Bytes {
 public:
  explicit Bytes(bool big_endian = false) : big_endian_(big_endian) {}
  template <typename T>
  Bytes& put(T value) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &value, sizeof(T));
    if (big_endian_ && sizeof(T) > 1) std::reverse(b, b + sizeof(T));
    data_.append(reinterpret_cast<const char*>(b), sizeof(T));
    return *this;
  }
  Bytes& u8(std::uint8_t v) { return put(v); }
  Bytes& u32(std::uint32_t v) { return put(v); }
  Bytes& u64(std::uint64_t v) { return put(v); }
  Bytes& str(std::string_view s) {
    u32(static_cast<std::uint32_t>(s.size()));
    data_.append(s);
    return *this;
  }
  Bytes& raw(std::string_view s) {
    data_.append(s);
    return *this;
  }
  /// tdsTypeTimeStamp: fractions then seconds in little-endian files, reversed in big-endian.
  Bytes& timestamp(std::int64_t seconds, std::uint64_t fractions) {
    if (big_endian_) return put(seconds).put(fractions);
    return put(fractions).put(seconds);
  }
  [[nodiscard]] bool big_endian() const { return big_endian_; }
  [[nodiscard]] const std::string& data() const { return data_; }

 private:
  bool big_endian_;
  std::string data_;
};

constexpr std::uint32_t kMeta = 1u << 1, kNewObjList = 1u << 2, kRawData = 1u << 3,
                        kInterleaved = 1u << 5, kBigEndian = 1u << 6, kDaqmx = 1u << 7;

/// One object in a segment's metadata: path, raw data index bytes, encoded properties.
struct Obj {
  std::string path;
  std::string index;
  std::vector<std::string> properties;
};

std::string no_data(bool be) { return Bytes(be).u32(0xFFFFFFFF).data(); }
std::string same_as_previous(bool be) { return Bytes(be).u32(0).data(); }
std::string numeric_index(bool be, std::uint32_t type, std::uint64_t count) {
  return Bytes(be).u32(20).u32(type).u32(1).u64(count).data();
}
std::string string_index(bool be, std::uint64_t count, std::uint64_t bytes) {
  return Bytes(be).u32(28).u32(0x20).u32(1).u64(count).u64(bytes).data();
}
struct Scaler {
  std::uint32_t type_code;  ///< DAQmx code: 3 = i16, 5 = i32, 0 = u8 ...
  std::uint32_t buffer;
  std::uint32_t offset;  ///< byte offset (format changing) or bit offset (digital line)
  std::uint32_t scale_id;
};
std::string daqmx_index(bool be, std::uint64_t chunk, const std::vector<Scaler>& scalers,
                        const std::vector<std::uint32_t>& widths, bool digital = false) {
  Bytes b(be);
  b.u32(digital ? 0x126A : 0x1269).u32(0xFFFFFFFF).u32(1).u64(chunk);
  b.u32(static_cast<std::uint32_t>(scalers.size()));
  for (const Scaler& s : scalers) {
    b.u32(s.type_code).u32(s.buffer).u32(s.offset);
    if (digital) {
      b.u8(0);
    } else {
      b.u32(0);
    }
    b.u32(s.scale_id);
  }
  b.u32(static_cast<std::uint32_t>(widths.size()));
  for (std::uint32_t w : widths) b.u32(w);
  return b.data();
}

std::string prop_string(bool be, std::string_view name, std::string_view value) {
  return Bytes(be).str(name).u32(0x20).str(value).data();
}
std::string prop_f64(bool be, std::string_view name, double value) {
  return Bytes(be).str(name).u32(10).put(value).data();
}
std::string prop_u32(bool be, std::string_view name, std::uint32_t value) {
  return Bytes(be).str(name).u32(7).u32(value).data();
}
std::string prop_i32(bool be, std::string_view name, std::int32_t value) {
  return Bytes(be).str(name).u32(3).put(value).data();
}

std::string metadata(bool be, const std::vector<Obj>& objects) {
  Bytes b(be);
  b.u32(static_cast<std::uint32_t>(objects.size()));
  for (const Obj& o : objects) {
    b.str(o.path).raw(o.index).u32(static_cast<std::uint32_t>(o.properties.size()));
    for (const std::string& p : o.properties) b.raw(p);
  }
  return b.data();
}

/// Lead-in + metadata + raw data. `next_offset`/`raw_offset` override the computed offsets.
std::string segment(std::uint32_t toc, const std::string& meta, const std::string& raw,
                    std::optional<std::uint64_t> next_offset = std::nullopt,
                    std::optional<std::uint64_t> raw_offset = std::nullopt) {
  const bool be = (toc & kBigEndian) != 0;
  Bytes b(be);
  b.raw("TDSm");
  const std::string mask = Bytes(false).u32(toc).data();  // the ToC is always little-endian
  b.raw(mask);
  b.u32(4713);
  b.u64(next_offset.value_or(meta.size() + raw.size()));
  b.u64(raw_offset.value_or(meta.size()));
  return b.data() + meta + raw;
}

template <typename T>
std::string values(bool be, const std::vector<T>& v) {
  Bytes b(be);
  for (T x : v) b.put(x);
  return b.data();
}

Dataset parse_ok(const std::string& bytes, const ReadOptions& options = {}) {
  auto result = parse_tdms(bytes, "mem.tdms", options);
  EXPECT_TRUE(result.has_value()) << (result ? "" : result.error().message);
  return result ? std::move(result).value() : Dataset{};
}

Error parse_error(const std::string& bytes) {
  auto result = parse_tdms(bytes, "mem.tdms");
  EXPECT_FALSE(result.has_value());
  return result ? Error{} : result.error();
}

const Channel& channel(const Dataset& d, std::string_view block, std::string_view name) {
  for (const Block& b : d.blocks) {
    if (b.name != block) continue;
    if (const Channel* c = b.find_channel(name)) return *c;
  }
  ADD_FAILURE() << "no channel " << block << "/" << name;
  static const Channel kEmpty;
  return kEmpty;
}

std::vector<double> dvec(std::initializer_list<double> v) { return v; }

// --- the real files ---------------------------------------------------------------------------
constexpr std::size_t kBigEndianValues = 3500;  // see BigEndianExampleHasTwoSegmentsOfPhaseSweep

TEST(TdmsRealFiles, BigEndianExampleHasTwoSegmentsOfPhaseSweep) {
  const auto path = testing::shared_formats_dir() / "tdms" / "big_endian.tdms";
  SHEARREV_REQUIRE_SHARED_FILE(path);
  auto bytes = read_file_bytes(path);
  ASSERT_TRUE(bytes);
  ASSERT_GE(bytes->size(), 8u);
  EXPECT_EQ(static_cast<unsigned char>((*bytes)[4]), 0x4E);  // the ToC mask, little-endian

  auto result = read_tdms(path);
  ASSERT_TRUE(result) << result.error().message;
  ASSERT_EQ(result->blocks.size(), 1u);
  const Block& block = result->blocks[0];
  EXPECT_EQ(block.name, "Measured Data");
  const Channel* phase = block.find_channel("Phase sweep");
  ASSERT_NE(phase, nullptr);
  // shared/data/formats/README.md says 1000 values (500 per segment), but the second segment's
  // raw data is 48000 bytes: six repetitions of its 8000-byte chunk (500 values of each of the
  // two f64 channels), so TDMS (and npTDMS) gives 500 + 6 * 500 = 3500 values per channel.
  ASSERT_EQ(phase->count, kBigEndianValues);
  ASSERT_TRUE(phase->decoded);
  ASSERT_EQ(phase->samples.size(), kBigEndianValues);
  // The repeated chunks continue the sine sweep: no step between neighbours, across the
  // segment and chunk boundaries (every 500 samples), is larger than the sweep's own steps
  // (at most 0.0635 within the first chunk; 0.07 leaves room for the sweep's growth).
  for (std::size_t i = 1; i < phase->samples.size(); ++i) {
    ASSERT_LT(std::fabs(phase->samples[i] - phase->samples[i - 1]), 0.07) << "sample " << i;
  }
  // The expected values are given to 7 decimals in shared/data/formats/README.md.
  const std::vector<double> first_ten{0,         0.0634176, 0.1265799, 0.1892325, 0.2511234,
                                      0.3120033, 0.3716271, 0.4297548, 0.4861524, 0.5405928};
  for (std::size_t i = 0; i < first_ten.size(); ++i) {
    EXPECT_NEAR(phase->samples[i], first_ten[i], 5e-8) << "sample " << i;
  }
  ASSERT_TRUE(phase->time_base.has_value());
  EXPECT_DOUBLE_EQ(phase->time_base->dt_s, 0.001);
  EXPECT_DOUBLE_EQ(phase->time_base->t0_s, 0.0);
  const Channel* amplitude = block.find_channel("Amplitude sweep");
  ASSERT_NE(amplitude, nullptr);
  EXPECT_EQ(amplitude->count, kBigEndianValues);
  EXPECT_EQ(phase->properties.get("tdms_data_type"), "f64");
  // An all-zero timestamp is the TDMS epoch.
  EXPECT_EQ(phase->properties.get("wf_start_time"), "1904-01-01T00:00:00.000000Z");
}

TEST(TdmsRealFiles, RawTimestampsFileHas128ValuesAndAPlausibleStartTime) {
  const auto path = testing::shared_formats_dir() / "tdms" / "raw_timestamps.tdms";
  SHEARREV_REQUIRE_SHARED_FILE(path);
  auto result = read_tdms(path);
  ASSERT_TRUE(result) << result.error().message;
  const Channel& ch = channel(*result, "Untitled", "Untitled");
  EXPECT_EQ(ch.count, 128u);
  EXPECT_EQ(ch.samples.size(), 128u);
  ASSERT_TRUE(ch.time_base.has_value());
  EXPECT_DOUBLE_EQ(ch.time_base->dt_s, 0.001);
  auto start = ch.properties.get("wf_start_time");
  ASSERT_TRUE(start.has_value());
  ASSERT_EQ(start->size(), 27u) << *start;
  const int year = std::stoi(start->substr(0, 4));
  EXPECT_GE(year, 2000) << *start;
  EXPECT_LE(year, 2030) << *start;
  EXPECT_EQ(start->back(), 'Z');
  EXPECT_EQ(result->properties.get("name"), "raw_timestamps");
}

TEST(TdmsRealFiles, MetadataOnlyReadFillsCountsWithoutSamples) {
  const auto path = testing::shared_formats_dir() / "tdms" / "big_endian.tdms";
  SHEARREV_REQUIRE_SHARED_FILE(path);
  auto result = read_tdms(path, ReadOptions{.metadata_only = true});
  ASSERT_TRUE(result) << result.error().message;
  for (const Channel& ch : result->blocks.at(0).channels) {
    EXPECT_EQ(ch.count, kBigEndianValues);
    EXPECT_FALSE(ch.decoded);
    EXPECT_TRUE(ch.samples.empty());
  }
}

TEST(TdmsRealFiles, OnlyRequestedChannelsAreDecoded) {
  const auto path = testing::shared_formats_dir() / "tdms" / "big_endian.tdms";
  SHEARREV_REQUIRE_SHARED_FILE(path);
  auto result = read_tdms(path, ReadOptions{.channels = {"phase SWEEP"}});
  ASSERT_TRUE(result) << result.error().message;
  const Channel& phase = channel(*result, "Measured Data", "Phase sweep");
  const Channel& amplitude = channel(*result, "Measured Data", "Amplitude sweep");
  EXPECT_TRUE(phase.decoded);
  EXPECT_EQ(phase.samples.size(), kBigEndianValues);
  EXPECT_FALSE(amplitude.decoded);
  EXPECT_TRUE(amplitude.samples.empty());
  EXPECT_EQ(amplitude.count, kBigEndianValues);
}

// --- writer round trips -----------------------------------------------------------------------
Dataset example_dataset() {
  Dataset d;
  d.properties.set("title", "shear reversal run 7");
  Block a;
  a.name = "Rheometer";
  a.properties.set("geometry", "cone-plate 40 mm");
  Channel torque;
  torque.name = "Torque";
  torque.unit = "N.m";
  for (int i = 0; i < 23; ++i) torque.samples.push_back(1e-3 * std::sin(0.3 * i) + i * 1e-9);
  torque.count = torque.samples.size();
  torque.decoded = true;
  torque.time_base = TimeBase{.t0_s = 0.25, .dt_s = 0.01};
  torque.properties.set("wf_start_time", "2024-02-06T17:12:08.552882Z");
  torque.properties.set("sensor", "it's \"quoted\"");
  Channel angle;
  angle.name = "Angle 'rad'";
  for (int i = 0; i < 16; ++i) angle.samples.push_back(-0.5 * i + 1.0 / 3.0);
  angle.count = angle.samples.size();
  angle.decoded = true;
  a.channels = {torque, angle};
  Block b;
  b.name = "Empty group";
  Channel none;
  none.name = "Nothing";
  none.decoded = true;
  b.channels = {none};
  d.blocks = {a, b};
  return d;
}

/// Segment count and ToC masks of a TDMS file, walking its lead-ins.
std::vector<std::uint32_t> toc_masks(const std::string& bytes) {
  std::vector<std::uint32_t> masks;
  std::size_t pos = 0;
  while (pos + 28 <= bytes.size()) {
    std::uint32_t toc = 0;
    std::memcpy(&toc, bytes.data() + pos + 4, 4);
    std::uint64_t next = 0;
    std::memcpy(&next, bytes.data() + pos + 12, 8);
    if ((toc & kBigEndian) != 0) next = __builtin_bswap64(next);
    masks.push_back(toc);
    pos += 28 + next;
  }
  return masks;
}

struct RoundTripCase {
  bool big_endian;
  bool interleaved;
  std::size_t segment_samples;
};

class TdmsRoundTrip : public ::testing::TestWithParam<RoundTripCase> {};

TEST_P(TdmsRoundTrip, ReadsBackWhatTheWriterWrote) {
  const RoundTripCase c = GetParam();
  const Dataset original = example_dataset();
  const auto dir = testing::scratch_dir("tdms_round_trip");
  const auto path = dir / "out.tdms";
  ASSERT_TRUE(write_tdms(original, path,
                         TdmsWriteOptions{.big_endian = c.big_endian,
                                          .interleaved = c.interleaved,
                                          .segment_samples = c.segment_samples}));
  auto bytes = read_file_bytes(path);
  ASSERT_TRUE(bytes);
  const auto masks = toc_masks(*bytes);
  const std::size_t expected_segments = c.segment_samples == 0 ? 1 : (23 + 6) / 7;
  ASSERT_EQ(masks.size(), expected_segments);
  for (std::size_t s = 0; s < masks.size(); ++s) {
    EXPECT_EQ((masks[s] & kBigEndian) != 0, c.big_endian);
    EXPECT_EQ((masks[s] & kNewObjList) != 0, s == 0);
  }
  // Interleaving needs equal counts: with several segments the first holds 7 samples of each
  // data channel; in one segment the channels' 23 and 16 samples are written contiguously.
  if (c.interleaved && c.segment_samples > 0) {
    EXPECT_NE(masks[0] & kInterleaved, 0u);
  } else {
    EXPECT_EQ(masks[0] & kInterleaved, 0u);
  }

  auto result = read_tdms(path);
  ASSERT_TRUE(result) << result.error().message;
  EXPECT_EQ(result->format, "tdms");
  EXPECT_EQ(result->properties.get("title"), "shear reversal run 7");
  ASSERT_EQ(result->blocks.size(), 2u);
  for (std::size_t b = 0; b < 2; ++b) {
    const Block& want = original.blocks[b];
    const Block& got = result->blocks[b];
    EXPECT_EQ(got.name, want.name);
    for (const auto& [k, v] : want.properties.entries()) EXPECT_EQ(got.properties.get(k), v);
    ASSERT_EQ(got.channels.size(), want.channels.size());
    for (std::size_t i = 0; i < want.channels.size(); ++i) {
      const Channel& w = want.channels[i];
      const Channel& g = got.channels[i];
      EXPECT_EQ(g.name, w.name);
      EXPECT_EQ(g.unit, w.unit);
      EXPECT_EQ(g.count, w.samples.size());
      EXPECT_EQ(g.samples, w.samples);  // f64 is stored bit for bit
      ASSERT_EQ(g.time_base.has_value(), w.time_base.has_value());
      if (w.time_base) {
        EXPECT_EQ(g.time_base->dt_s, w.time_base->dt_s);
        EXPECT_EQ(g.time_base->t0_s, w.time_base->t0_s);
      }
      for (const auto& [k, v] : w.properties.entries()) EXPECT_EQ(g.properties.get(k), v) << k;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    AllLayouts, TdmsRoundTrip,
    ::testing::Values(RoundTripCase{false, false, 0}, RoundTripCase{true, false, 0},
                      RoundTripCase{false, true, 0}, RoundTripCase{true, true, 0},
                      RoundTripCase{false, false, 7}, RoundTripCase{true, false, 7},
                      RoundTripCase{false, true, 7}, RoundTripCase{true, true, 7}),
    [](const ::testing::TestParamInfo<RoundTripCase>& param_info) {
      const RoundTripCase& p = param_info.param;
      return std::string(p.big_endian ? "BigEndian" : "LittleEndian") +
             (p.interleaved ? "Interleaved" : "Contiguous") +
             (p.segment_samples == 0 ? "OneSegment" : "SeveralSegments");
    });

TEST(TdmsWriter, LaterSegmentsReuseThePreviousRawDataIndex) {
  Dataset d;
  Block b;
  b.name = "g";
  Channel ch;
  ch.name = "x";
  ch.samples = {1, 2, 3, 4, 5, 6};
  ch.count = 6;
  ch.decoded = true;
  b.channels = {ch};
  d.blocks = {b};
  const auto path = testing::scratch_dir("tdms_reuse") / "reuse.tdms";
  ASSERT_TRUE(write_tdms(d, path, TdmsWriteOptions{.segment_samples = 2}));
  auto bytes = read_file_bytes(path);
  ASSERT_TRUE(bytes);
  // Second segment: lead-in of the first + its length, then metadata: 1 object, its path,
  // then the raw data index header 0x00000000.
  std::uint64_t first_length = 0;
  std::memcpy(&first_length, bytes->data() + 12, 8);
  const std::size_t second = 28 + first_length;
  const std::string path_element = "/'g'/'x'";
  const std::string expected_meta = Bytes().u32(1).str(path_element).u32(0).u32(0).data();
  EXPECT_EQ(bytes->substr(second + 28, expected_meta.size()), expected_meta);
  auto result = parse_ok(*bytes);
  EXPECT_EQ(channel(result, "g", "x").samples, dvec({1, 2, 3, 4, 5, 6}));
}

TEST(TdmsWriter, WritesWfStartTimeAsATimestamp) {
  const auto path = testing::scratch_dir("tdms_ts") / "ts.tdms";
  ASSERT_TRUE(write_tdms(example_dataset(), path));
  auto bytes = read_file_bytes(path);
  ASSERT_TRUE(bytes);
  const std::string key = Bytes().str("wf_start_time").u32(0x44).data();
  EXPECT_NE(bytes->find(key), std::string::npos);
}

TEST(TdmsWriter, RefusesChannelsThatWereNotDecoded) {
  Dataset d = example_dataset();
  d.blocks[0].channels[0].samples.clear();
  d.blocks[0].channels[0].decoded = false;
  const auto path = testing::scratch_dir("tdms_undecoded") / "u.tdms";
  Status s = write_tdms(d, path);
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("Torque"));
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(TdmsWriter, RefusesDuplicateGroupNames) {
  Dataset d = example_dataset();
  d.blocks[1].name = d.blocks[0].name;
  Status s = write_tdms(d, testing::scratch_dir("tdms_dup") / "d.tdms");
  ASSERT_FALSE(s);
  EXPECT_THAT(s.error().message, HasSubstr("Rheometer"));
}

// --- data types ---------------------------------------------------------------------------------
class TdmsTypes : public ::testing::TestWithParam<bool> {};

TEST_P(TdmsTypes, DecodesEveryNumericTypeBooleansAndTimestamps) {
  const bool be = GetParam();
  const std::string g = "/'types'";
  std::vector<Obj> objs{{"/", no_data(be), {}}, {g, no_data(be), {}}};
  std::string raw;
  auto add = [&](const std::string& name, std::uint32_t type, const std::string& data) {
    objs.push_back({g + "/'" + name + "'", numeric_index(be, type, 3), {}});
    raw += data;
  };
  add("i8", 1, values<std::int8_t>(be, {-128, 0, 127}));
  add("i16", 2, values<std::int16_t>(be, {-32768, 1, 32767}));
  add("i32", 3, values<std::int32_t>(be, {std::numeric_limits<std::int32_t>::min(), -1, 7}));
  add("i64", 4, values<std::int64_t>(be, {-(std::int64_t{1} << 53), 0, std::int64_t{1} << 53}));
  add("u8", 5, values<std::uint8_t>(be, {0, 1, 255}));
  add("u16", 6, values<std::uint16_t>(be, {0, 2, 65535}));
  add("u32", 7, values<std::uint32_t>(be, {0, 3, 4294967295u}));
  add("u64", 8, values<std::uint64_t>(be, {0, 4, std::uint64_t{1} << 60}));
  add("f32", 9, values<float>(be, {-1.5f, 0.1f, 3.0e38f}));
  add("f64", 10, values<double>(be, {-2.5, 0.1, 1e300}));
  add("bool", 0x21, values<std::uint8_t>(be, {0, 1, 7}));
  // Timestamps: 1 s apart, then 2^-1 s later: relative seconds 0, 1, 1.5.
  add("time", 0x44,
      Bytes(be)
          .timestamp(3788907771, 0)
          .timestamp(3788907772, 0)
          .timestamp(3788907772, std::uint64_t{1} << 63)
          .data());
  const std::string file =
      segment(kMeta | kNewObjList | kRawData | (be ? kBigEndian : 0), metadata(be, objs), raw);
  const Dataset d = parse_ok(file);
  auto check = [&](const std::string& name, std::vector<double> expected) {
    const Channel& ch = channel(d, "types", name);
    EXPECT_EQ(ch.samples, expected) << name;
    EXPECT_EQ(ch.count, 3u) << name;
  };
  check("i8", {-128, 0, 127});
  check("i16", {-32768, 1, 32767});
  check("i32", {-2147483648.0, -1, 7});
  check("i64", {-9007199254740992.0, 0, 9007199254740992.0});
  check("u8", {0, 1, 255});
  check("u16", {0, 2, 65535});
  check("u32", {0, 3, 4294967295.0});
  check("u64", {0, 4, 1152921504606846976.0});
  check("f32", {-1.5, static_cast<double>(0.1f), static_cast<double>(3.0e38f)});
  check("f64", {-2.5, 0.1, 1e300});
  check("bool", {0, 1, 1});
  check("time", {0, 1, 1.5});
  const Channel& time = channel(d, "types", "time");
  EXPECT_EQ(time.unit, "s");
  EXPECT_EQ(time.properties.get("tdms_timestamp_origin"), "2024-01-24T02:22:51.000000Z");
}

TEST_P(TdmsTypes, RendersPropertiesOfEveryTypeAsStrings) {
  const bool be = GetParam();
  auto prop = [&](std::string_view name, std::uint32_t type, const std::string& value) {
    return Bytes(be).str(name).u32(type).raw(value).data();
  };
  std::vector<std::string> props{
      prop("i8", 1, values<std::int8_t>(be, {-5})),
      prop("i16", 2, values<std::int16_t>(be, {-300})),
      prop("i32", 3, values<std::int32_t>(be, {-70000})),
      prop("i64", 4, values<std::int64_t>(be, {-5000000000})),
      prop("u8", 5, values<std::uint8_t>(be, {200})),
      prop("u16", 6, values<std::uint16_t>(be, {60000})),
      prop("u32", 7, values<std::uint32_t>(be, {4000000000u})),
      prop("u64", 8, values<std::uint64_t>(be, {18000000000000000000u})),
      prop("f32", 9, values<float>(be, {0.25f})),
      prop("f64", 10, values<double>(be, {0.1})),
      prop("f64 unit", 0x1A, values<double>(be, {2.5})),
      prop("bool", 0x21, values<std::uint8_t>(be, {1})),
      prop("string", 0x20, Bytes(be).str("Ünïcode").data()),
      prop("time", 0x44, Bytes(be).timestamp(0, std::uint64_t{1} << 63).data()),
      prop("complex", 0x10000D, values<double>(be, {1.5, -2.0})),
  };
  const std::string file = segment(kMeta | kNewObjList | (be ? kBigEndian : 0),
                                   metadata(be, {{"/", no_data(be), props}}), "");
  const Dataset d = parse_ok(file);
  const Properties& p = d.properties;
  EXPECT_EQ(p.get("i8"), "-5");
  EXPECT_EQ(p.get("i16"), "-300");
  EXPECT_EQ(p.get("i32"), "-70000");
  EXPECT_EQ(p.get("i64"), "-5000000000");
  EXPECT_EQ(p.get("u8"), "200");
  EXPECT_EQ(p.get("u16"), "60000");
  EXPECT_EQ(p.get("u32"), "4000000000");
  EXPECT_EQ(p.get("u64"), "18000000000000000000");
  EXPECT_EQ(p.get("f32"), "0.25");
  EXPECT_EQ(p.get("f64"), "0.1");
  EXPECT_EQ(p.get("f64 unit"), "2.5");
  EXPECT_EQ(p.get("bool"), "true");
  EXPECT_EQ(p.get("string"), "Ünïcode");
  EXPECT_EQ(p.get("time"), "1904-01-01T00:00:00.500000Z");
  EXPECT_EQ(p.get("complex"), "1.5-2i");
}

INSTANTIATE_TEST_SUITE_P(BothByteOrders, TdmsTypes, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& param_info) {
                           return param_info.param ? "BigEndian" : "LittleEndian";
                         });

TEST(TdmsReader, KeepsStringChannelsAsUndecodedChannelsWithTheirCount) {
  const std::string strings = Bytes().u32(3).u32(5).raw("abcde").data();  // "abc", "de"
  const std::string file =
      segment(kMeta | kNewObjList | kRawData,
              metadata(false, {{"/'g'/'s'", string_index(false, 2, strings.size()), {}},
                               {"/'g'/'x'", numeric_index(false, 10, 2), {}}}),
              strings + values<double>(false, {1.0, 2.0}));
  const Dataset d = parse_ok(file);
  const Channel& s = channel(d, "g", "s");
  EXPECT_EQ(s.count, 2u);
  EXPECT_FALSE(s.decoded);
  EXPECT_EQ(s.properties.get("tdms_data_type"), "string");
  EXPECT_EQ(channel(d, "g", "x").samples, dvec({1.0, 2.0}));
}

TEST(TdmsReader, RefusesComplexChannelsUnlessTheyAreLeftOut) {
  const std::string file =
      segment(kMeta | kNewObjList | kRawData,
              metadata(false, {{"/'g'/'z'", numeric_index(false, 0x08000C, 1), {}},
                               {"/'g'/'x'", numeric_index(false, 10, 1), {}}}),
              values<float>(false, {1.0f, 2.0f}) + values<double>(false, {3.0}));
  const Error e = parse_error(file);
  EXPECT_EQ(e.code, ErrorCode::kUnsupported);
  EXPECT_THAT(e.message, HasSubstr("complex64"));
  EXPECT_THAT(e.message, HasSubstr("/'g'/'z'"));
  const Dataset d = parse_ok(file, ReadOptions{.channels = {"x"}});
  EXPECT_EQ(channel(d, "g", "x").samples, dvec({3.0}));
  EXPECT_EQ(channel(d, "g", "z").count, 1u);
}

TEST(TdmsReader, RefusesExtendedFloatDataWithAClearError) {
  const std::string file = segment(kMeta | kNewObjList | kRawData,
                                   metadata(false, {{"/'g'/'e'", numeric_index(false, 11, 1), {}}}),
                                   std::string(16, '\0'));
  const Error e = parse_error(file);
  EXPECT_EQ(e.code, ErrorCode::kUnsupported);
  EXPECT_THAT(e.message, HasSubstr("extended"));
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte "));
}

// --- segments and chunks ----------------------------------------------------------------------
TEST(TdmsReader, CarriesRawDataIndexesAndPropertiesAcrossSegments) {
  const bool be = false;
  const std::string a = "/'g'/'a'", b = "/'g'/'b'", c = "/'g'/'c'";
  std::string file;
  // 1: a and b, two f64 each; a has unit V.
  file +=
      segment(kMeta | kNewObjList | kRawData,
              metadata(be, {{"/'g'", no_data(be), {prop_string(be, "kind", "first")}},
                            {a, numeric_index(be, 10, 2), {prop_string(be, "unit_string", "V")}},
                            {b, numeric_index(be, 10, 2), {}}}),
              values<double>(be, {1, 2, 10, 20}));
  // 2: metadata lists only b, "same as previous"; a keeps its index; a's unit changes; the
  // group's property changes; c is appended with one i16 value.
  file += segment(kMeta | kRawData,
                  metadata(be, {{b, same_as_previous(be), {}},
                                {a, same_as_previous(be), {prop_string(be, "unit_string", "mV")}},
                                {"/'g'", no_data(be), {prop_string(be, "kind", "second")}},
                                {c, numeric_index(be, 2, 1), {}}}),
                  values<double>(be, {3, 4, 30, 40}) + values<std::int16_t>(be, {-7}));
  // 3: no metadata at all: the same objects and indexes again.
  file += segment(kRawData, "", values<double>(be, {5, 6, 50, 60}) + values<std::int16_t>(be, {8}));
  // 4: b stops (0xFFFFFFFF) without a new object list; a and c continue.
  file += segment(kMeta | kRawData, metadata(be, {{b, no_data(be), {}}}),
                  values<double>(be, {7, 8}) + values<std::int16_t>(be, {9}));
  // 5: a new object list with only c: a and b have no data here.
  file += segment(kMeta | kNewObjList | kRawData, metadata(be, {{c, same_as_previous(be), {}}}),
                  values<std::int16_t>(be, {11}));
  const Dataset d = parse_ok(file);
  EXPECT_EQ(channel(d, "g", "a").samples, dvec({1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(channel(d, "g", "b").samples, dvec({10, 20, 30, 40, 50, 60}));
  EXPECT_EQ(channel(d, "g", "c").samples, dvec({-7, 8, 9, 11}));
  EXPECT_EQ(channel(d, "g", "a").unit, "mV");
  EXPECT_EQ(d.blocks.at(0).properties.get("kind"), "second");
  // Channel order is the order of first appearance.
  ASSERT_EQ(d.blocks.at(0).channels.size(), 3u);
  EXPECT_EQ(d.blocks[0].channels[2].name, "c");
}

TEST(TdmsReader, ReadsChunksRepeatedWithinASegment) {
  // Raw data three times the chunk size: [a0 a1 b0] [a2 a3 b1] [a4 a5 b2].
  const std::string file = segment(kMeta | kNewObjList | kRawData,
                                   metadata(false, {{"/'g'/'a'", numeric_index(false, 3, 2), {}},
                                                    {"/'g'/'b'", numeric_index(false, 3, 1), {}}}),
                                   values<std::int32_t>(false, {0, 1, 100, 2, 3, 101, 4, 5, 102}));
  const Dataset d = parse_ok(file);
  EXPECT_EQ(channel(d, "g", "a").samples, dvec({0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(channel(d, "g", "b").samples, dvec({100, 101, 102}));
}

TEST(TdmsReader, SharesAShortFinalChunkInProportionLikeNpTdms) {
  // Chunk: a 4 x i16, b 4 x i16 (16 bytes); data: one chunk and a half. The final half chunk
  // holds 2 values of each channel: [a4 a5 b4 b5].
  const std::string file =
      segment(kMeta | kNewObjList | kRawData,
              metadata(false, {{"/'g'/'a'", numeric_index(false, 2, 4), {}},
                               {"/'g'/'b'", numeric_index(false, 2, 4), {}}}),
              values<std::int16_t>(false, {0, 1, 2, 3, 10, 11, 12, 13, 4, 5, 14, 15}));
  const Dataset d = parse_ok(file);
  EXPECT_EQ(channel(d, "g", "a").samples, dvec({0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(channel(d, "g", "b").samples, dvec({10, 11, 12, 13, 14, 15}));
}

TEST(TdmsReader, ReadsASegmentLeftOpenByACrashToTheEndOfTheFile) {
  // Next segment offset 0xFFFFFFFFFFFFFFFF: the segment runs to EOF and its partial chunk is
  // filled in order: a gets its 4 values, b the 1 that is there.
  const std::string meta = metadata(false, {{"/'g'/'a'", numeric_index(false, 2, 4), {}},
                                            {"/'g'/'b'", numeric_index(false, 2, 4), {}}});
  const std::string file =
      segment(kMeta | kNewObjList | kRawData, meta,
              values<std::int16_t>(false, {0, 1, 2, 3, 10, 11, 12, 13, 4, 5, 6, 7, 14}),
              0xFFFFFFFFFFFFFFFFull);
  const Dataset d = parse_ok(file);
  EXPECT_EQ(channel(d, "g", "a").samples, dvec({0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(channel(d, "g", "b").samples, dvec({10, 11, 12, 13, 14}));
}

TEST(TdmsReader, ReadsInterleavedChannelsOfDifferentWidths) {
  for (bool be : {false, true}) {
    Bytes raw(be);
    for (int i = 0; i < 3; ++i)
      raw.put<std::int16_t>(static_cast<std::int16_t>(i)).put<float>(0.5f * i);
    const std::string file =
        segment(kMeta | kNewObjList | kRawData | kInterleaved | (be ? kBigEndian : 0),
                metadata(be, {{"/'g'/'a'", numeric_index(be, 2, 3), {}},
                              {"/'g'/'b'", numeric_index(be, 9, 3), {}}}),
                raw.data());
    const Dataset d = parse_ok(file);
    EXPECT_EQ(channel(d, "g", "a").samples, dvec({0, 1, 2}));
    EXPECT_EQ(channel(d, "g", "b").samples, dvec({0, 0.5, 1.0}));
  }
}

TEST(TdmsReader, AppliesNiScaleToOrdinaryChannelsMarkedUnscaled) {
  auto file_with_status = [](std::string_view status) {
    return segment(kMeta | kNewObjList | kRawData,
                   metadata(false, {{"/'g'/'x'",
                                     numeric_index(false, 2, 3),
                                     {prop_string(false, "NI_Scaling_Status", status),
                                      prop_u32(false, "NI_Number_Of_Scales", 1),
                                      prop_string(false, "NI_Scale[0]_Scale_Type", "Linear"),
                                      prop_f64(false, "NI_Scale[0]_Linear_Slope", 2.0),
                                      prop_f64(false, "NI_Scale[0]_Linear_Y_Intercept", 10.0)}}}),
                   values<std::int16_t>(false, {1, 2, 3}));
  };
  const Dataset scaled = parse_ok(file_with_status("unscaled"));
  EXPECT_EQ(channel(scaled, "g", "x").samples, dvec({12, 14, 16}));
  EXPECT_EQ(channel(scaled, "g", "x").properties.get("NI_Scaling_Status"), "scaled");
  const Dataset already = parse_ok(file_with_status("scaled"));
  EXPECT_EQ(channel(already, "g", "x").samples, dvec({1, 2, 3}));
}

// --- DAQmx ------------------------------------------------------------------------------------
/// A one-segment DAQmx file: channels interleaved in one raw buffer, each channel's properties
/// given. `rows` is the raw buffer, already encoded.
std::string daqmx_file(bool be, const std::vector<Obj>& channels, const std::string& rows,
                       std::optional<std::uint64_t> next_offset = std::nullopt) {
  std::vector<Obj> objs{{"/", no_data(be), {}}, {"/'Task'", no_data(be), {}}};
  objs.insert(objs.end(), channels.begin(), channels.end());
  return segment(kMeta | kNewObjList | kRawData | kDaqmx | kInterleaved | (be ? kBigEndian : 0),
                 metadata(be, objs), rows, next_offset);
}

std::vector<std::string> linear_scale_props(bool be, double slope, double intercept) {
  return {prop_string(be, "NI_Scaling_Status", "unscaled"),
          prop_u32(be, "NI_Number_Of_Scales", 2),
          prop_string(be, "NI_Scale[1]_Scale_Type", "Linear"),
          prop_f64(be, "NI_Scale[1]_Linear_Slope", slope),
          prop_f64(be, "NI_Scale[1]_Linear_Y_Intercept", intercept),
          prop_u32(be, "NI_Scale[1]_Linear_Input_Source", 0),
          prop_string(be, "unit_string", "Volts"),
          prop_f64(be, "wf_increment", 1e-4)};
}

TEST(TdmsDaqmx, ScalesInt16RawDataLinearlyInBothByteOrders) {
  for (bool be : {false, true}) {
    // Two channels in one 4-byte row: ai0 at byte 0, ai1 at byte 2.
    Bytes rows(be);
    const std::vector<std::int16_t> ai0{-3, 0, 7, 100}, ai1{1, -1, 2, -2};
    for (std::size_t i = 0; i < ai0.size(); ++i) rows.put(ai0[i]).put(ai1[i]);
    const std::string file = daqmx_file(be,
                                        {{"/'Task'/'ai0'", daqmx_index(be, 4, {{3, 0, 0, 0}}, {4}),
                                          linear_scale_props(be, 0.5, 1.0)},
                                         {"/'Task'/'ai1'", daqmx_index(be, 4, {{3, 0, 2, 0}}, {4}),
                                          linear_scale_props(be, -2.0, 0.0)}},
                                        rows.data());
    const Dataset d = parse_ok(file);
    // 0.5 * raw + 1 and -2 * raw are exact in binary floating point.
    EXPECT_EQ(channel(d, "Task", "ai0").samples, dvec({-0.5, 1.0, 4.5, 51.0})) << be;
    EXPECT_EQ(channel(d, "Task", "ai1").samples, dvec({-2.0, 2.0, -4.0, 4.0})) << be;
    EXPECT_EQ(channel(d, "Task", "ai0").unit, "Volts");
    EXPECT_EQ(channel(d, "Task", "ai0").properties.get("tdms_data_type"), "daqmx i16");
    EXPECT_EQ(channel(d, "Task", "ai0").properties.get("NI_Scaling_Status"), "scaled");
    ASSERT_TRUE(channel(d, "Task", "ai0").time_base.has_value());
  }
}

TEST(TdmsDaqmx, ScalesInt32RawDataThroughAPolynomial) {
  const bool be = false;
  std::vector<std::string> props{prop_string(be, "NI_Scaling_Status", "unscaled"),
                                 prop_i32(be, "NI_Number_Of_Scales", 2),
                                 prop_string(be, "NI_Scale[1]_Scale_Type", "Polynomial"),
                                 prop_i32(be, "NI_Scale[1]_Polynomial_Coefficients_Size", 3),
                                 prop_f64(be, "NI_Scale[1]_Polynomial_Coefficients[0]", 1.0),
                                 prop_f64(be, "NI_Scale[1]_Polynomial_Coefficients[1]", 2.0),
                                 prop_f64(be, "NI_Scale[1]_Polynomial_Coefficients[2]", 3.0),
                                 prop_u32(be, "NI_Scale[1]_Polynomial_Input_Source", 0)};
  const std::string file =
      daqmx_file(be, {{"/'Task'/'ai0'", daqmx_index(be, 4, {{5, 0, 0, 0}}, {4}), props}},
                 values<std::int32_t>(be, {-2, 0, 1, 10}));
  const Dataset d = parse_ok(file);
  // 1 + 2x + 3x^2, exact for these small integers.
  EXPECT_EQ(channel(d, "Task", "ai0").samples, dvec({9, 1, 6, 321}));
}

TEST(TdmsDaqmx, AppliesALinearThenAPolynomialScaleInOrder) {
  const bool be = false;
  std::vector<std::string> props{prop_string(be, "NI_Scaling_Status", "unscaled"),
                                 prop_u32(be, "NI_Number_Of_Scales", 3),
                                 prop_string(be, "NI_Scale[1]_Scale_Type", "Linear"),
                                 prop_f64(be, "NI_Scale[1]_Linear_Slope", 2.0),
                                 prop_f64(be, "NI_Scale[1]_Linear_Y_Intercept", -1.0),
                                 prop_u32(be, "NI_Scale[1]_Linear_Input_Source", 0),
                                 prop_string(be, "NI_Scale[2]_Scale_Type", "Polynomial"),
                                 prop_u32(be, "NI_Scale[2]_Polynomial_Coefficients_Size", 3),
                                 prop_f64(be, "NI_Scale[2]_Polynomial_Coefficients[0]", 0.5),
                                 prop_f64(be, "NI_Scale[2]_Polynomial_Coefficients[1]", 0.0),
                                 prop_f64(be, "NI_Scale[2]_Polynomial_Coefficients[2]", 1.0),
                                 prop_u32(be, "NI_Scale[2]_Polynomial_Input_Source", 1)};
  Bytes rows(be);
  for (std::int16_t v : {1, 2, 3}) rows.put(v).put<std::int16_t>(0);
  const std::string file = daqmx_file(
      be, {{"/'Task'/'ai0'", daqmx_index(be, 3, {{3, 0, 0, 0}}, {4}), props}}, rows.data());
  const Dataset d = parse_ok(file);
  // raw 1, 2, 3 -> 2x - 1 = 1, 3, 5 -> 0.5 + y^2 = 1.5, 9.5, 25.5 (exact).
  EXPECT_EQ(channel(d, "Task", "ai0").samples, dvec({1.5, 9.5, 25.5}));
}

TEST(TdmsDaqmx, NamesAnUnsupportedScaleType) {
  const bool be = false;
  std::vector<std::string> props{prop_string(be, "NI_Scaling_Status", "unscaled"),
                                 prop_u32(be, "NI_Number_Of_Scales", 2),
                                 prop_string(be, "NI_Scale[1]_Scale_Type", "Thermocouple"),
                                 prop_u32(be, "NI_Scale[1]_Thermocouple_Input_Source", 0)};
  const std::string file =
      daqmx_file(be, {{"/'Task'/'tc0'", daqmx_index(be, 1, {{3, 0, 0, 0}}, {2}), props}},
                 values<std::int16_t>(be, {5}));
  const Error e = parse_error(file);
  EXPECT_EQ(e.code, ErrorCode::kUnsupported);
  EXPECT_THAT(e.message, HasSubstr("Thermocouple"));
  EXPECT_THAT(e.message, HasSubstr("mem.tdms"));
  EXPECT_THAT(e.message, HasSubstr("tc0"));
  // Not requested, not scaled, no error.
  EXPECT_TRUE(parse_tdms(file, "mem.tdms", ReadOptions{.metadata_only = true}));
}

TEST(TdmsDaqmx, ReadsDigitalLineScalersBitByBit) {
  const bool be = false;
  // One u8 per row; line 0 is bit 0, line 1 is bit 3.
  std::vector<Obj> chans{
      {"/'Task'/'line0'", daqmx_index(be, 4, {{0, 0, 0, 0}}, {1}, /*digital=*/true), {}},
      {"/'Task'/'line1'", daqmx_index(be, 4, {{0, 0, 3, 0}}, {1}, /*digital=*/true), {}}};
  const std::string file =
      daqmx_file(be, chans, values<std::uint8_t>(be, {0x00, 0x01, 0x08, 0x09}));
  const Dataset d = parse_ok(file);
  EXPECT_EQ(channel(d, "Task", "line0").samples, dvec({0, 1, 0, 1}));
  EXPECT_EQ(channel(d, "Task", "line1").samples, dvec({0, 0, 1, 1}));
}

TEST(TdmsDaqmx, ReadsRepeatedChunksAndAShortFinalChunk) {
  const bool be = false;
  Bytes rows(be);
  // Chunk of 2 rows, 2 full chunks and half a chunk: 5 rows.
  for (std::int16_t i = 0; i < 5; ++i) rows.put<std::int16_t>(i).put<std::int16_t>(-i);
  const std::string file = daqmx_file(
      be,
      {{"/'Task'/'a'", daqmx_index(be, 2, {{3, 0, 0, 0}}, {4}), linear_scale_props(be, 1.0, 0.0)},
       {"/'Task'/'b'", daqmx_index(be, 2, {{3, 0, 2, 0}}, {4}), linear_scale_props(be, 1.0, 0.0)}},
      rows.data());
  const Dataset d = parse_ok(file);
  EXPECT_EQ(channel(d, "Task", "a").samples, dvec({0, 1, 2, 3, 4}));
  EXPECT_EQ(channel(d, "Task", "b").samples, dvec({0, -1, -2, -3, -4}));
}

TEST(TdmsDaqmx, RejectsAScalerOutsideItsRawBuffer) {
  const bool be = false;
  const std::string file = daqmx_file(
      be, {{"/'Task'/'a'", daqmx_index(be, 1, {{3, 0, 3, 0}}, {4}), {}}}, std::string(4, '\0'));
  const Error e = parse_error(file);
  EXPECT_EQ(e.code, ErrorCode::kCorrupt);
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte "));
  EXPECT_THAT(e.message, HasSubstr("DAQmx scaler"));
}

// --- errors -------------------------------------------------------------------------------------
std::string small_valid_file() {
  return segment(kMeta | kNewObjList | kRawData,
                 metadata(false, {{"/", no_data(false), {prop_string(false, "name", "n")}},
                                  {"/'g'", no_data(false), {}},
                                  {"/'g'/'x'", numeric_index(false, 10, 4), {}}}),
                 values<double>(false, {1, 2, 3, 4}));
}

TEST(TdmsErrors, ATruncatedSegmentNamesTheFileTheOffsetAndWhatWasExpected) {
  const std::string full = small_valid_file();
  const auto dir = testing::scratch_dir("tdms_truncated");
  const auto path = dir / "cut.tdms";
  ASSERT_TRUE(write_file_atomic(path, full.substr(0, full.size() - 5)));
  auto result = read_tdms(path);
  ASSERT_FALSE(result);
  EXPECT_EQ(result.error().code, ErrorCode::kCorrupt);
  EXPECT_THAT(result.error().message, HasSubstr(path.string() + ": byte 0: truncated segment"));
  EXPECT_THAT(result.error().message, HasSubstr("bytes follow the lead-in"));
  EXPECT_EQ(result.error().message.find('\n'), std::string::npos);
}

TEST(TdmsErrors, ALeadInRawDataOffsetPastTheEndIsAnError) {
  const std::string meta = metadata(false, {{"/'g'/'x'", numeric_index(false, 10, 1), {}}});
  const std::string file = segment(kMeta | kNewObjList | kRawData, meta, values<double>(false, {1}),
                                   0xFFFFFFFFFFFFFFFFull, std::uint64_t{1} << 40);
  const Error e = parse_error(file);
  EXPECT_EQ(e.code, ErrorCode::kCorrupt);
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte 0: lead-in raw data offset"));
  EXPECT_THAT(e.message, HasSubstr("past the end of the file"));
}

TEST(TdmsErrors, ARawDataOffsetBeyondItsSegmentIsAnError) {
  const std::string meta = metadata(false, {{"/'g'/'x'", numeric_index(false, 10, 1), {}}});
  std::string file = segment(kMeta | kNewObjList | kRawData, meta, values<double>(false, {1}),
                             meta.size() + 8, meta.size() + 9);
  file += std::string(8, '\0');  // so that the offset stays inside the file
  const Error e = parse_error(file);
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte 0: lead-in raw data offset"));
  EXPECT_THAT(e.message, HasSubstr("exceeds the next segment offset"));
}

TEST(TdmsErrors, ALaterTruncatedSegmentNamesItsOwnOffset) {
  const std::string first = small_valid_file();
  const std::string file = first + first.substr(0, first.size() - 1);
  const Error e = parse_error(file);
  EXPECT_THAT(e.message,
              HasSubstr(fmt::format("mem.tdms: byte {}: truncated segment", first.size())));
}

TEST(TdmsErrors, ATruncatedLeadInIsAnError) {
  const Error e = parse_error(small_valid_file() + "TDSm\x0e");
  EXPECT_THAT(e.message, HasSubstr("truncated lead-in"));
  EXPECT_THAT(e.message, HasSubstr("expected a 28-byte lead-in"));
}

TEST(TdmsErrors, AWrongSegmentTagIsAnError) {
  std::string file = small_valid_file();
  file[3] = 'h';
  const Error e = parse_error(file);
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte 0: expected segment tag 'TDSm'"));
}

TEST(TdmsErrors, AnAbsurdObjectCountIsRejectedBeforeAllocating) {
  const std::string meta = Bytes().u32(0xFFFFFFFF).data() + std::string(16, '\0');
  const Error e = parse_error(segment(kMeta | kNewObjList, meta, ""));
  EXPECT_EQ(e.code, ErrorCode::kCorrupt);
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte 28: object count 4294967295"));
}

TEST(TdmsErrors, AnAbsurdPropertyCountIsRejected) {
  const std::string meta = Bytes().u32(1).str("/").u32(0xFFFFFFFF).u32(100000000).data();
  const Error e = parse_error(segment(kMeta | kNewObjList, meta, ""));
  EXPECT_THAT(e.message, HasSubstr("property count 100000000"));
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte "));
}

TEST(TdmsErrors, AHugeStringLengthIsRejected) {
  const std::string meta = Bytes().u32(1).u32(0x7FFFFFFF).raw("/").data() + std::string(16, '\0');
  const Error e = parse_error(segment(kMeta | kNewObjList, meta, ""));
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte 32: object path claims 2147483647 bytes"));
}

TEST(TdmsErrors, AValueCountWhoseByteSizeOverflowsIsRejected) {
  const std::string meta =
      metadata(false, {{"/'g'/'x'", numeric_index(false, 10, std::uint64_t{1} << 62), {}}});
  const Error e = parse_error(segment(kMeta | kNewObjList | kRawData, meta, std::string(8, '\0')));
  EXPECT_EQ(e.code, ErrorCode::kCorrupt);
  EXPECT_THAT(e.message, HasSubstr("overflow"));
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte "));
}

TEST(TdmsErrors, AHugeValueCountReadsOnlyTheValuesThatAreThere) {
  // 10^12 values declared, 3 present: a final chunk cut short by the writer.
  const std::string meta =
      metadata(false, {{"/'g'/'x'", numeric_index(false, 10, 1000000000000), {}}});
  const Dataset d =
      parse_ok(segment(kMeta | kNewObjList | kRawData, meta, values<double>(false, {1, 2, 3})));
  EXPECT_EQ(channel(d, "g", "x").samples, dvec({1, 2, 3}));
}

TEST(TdmsErrors, SameAsPreviousWithoutAPreviousIndexIsAnError) {
  const std::string meta = metadata(false, {{"/'g'/'x'", same_as_previous(false), {}}});
  const Error e = parse_error(segment(kMeta | kNewObjList | kRawData, meta, std::string(8, '\0')));
  EXPECT_THAT(e.message, HasSubstr("no earlier segment gave it one"));
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte "));
}

TEST(TdmsErrors, AMalformedObjectPathIsAnError) {
  const std::string meta = metadata(false, {{"/'g'/'x", no_data(false), {}}});
  const Error e = parse_error(segment(kMeta | kNewObjList, meta, ""));
  EXPECT_THAT(e.message, HasSubstr("mem.tdms: byte 32: object path"));
}

TEST(TdmsErrors, EverySingleBitFlipOfASmallFileParsesOrFailsCleanly) {
  // A deterministic mini-fuzz: the reader must return a value or an Error for every mutant,
  // never crash or throw (the libFuzzer target fuzz_tdms explores much further).
  const std::string base = small_valid_file();
  std::size_t errors = 0;
  for (std::size_t i = 0; i < base.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      std::string mutant = base;
      mutant[i] = static_cast<char>(mutant[i] ^ (1 << bit));
      auto result = parse_tdms(mutant, "mutant.tdms");
      if (!result) {
        ++errors;
        EXPECT_THAT(result.error().message, HasSubstr("mutant.tdms")) << i << ":" << bit;
      }
    }
  }
  EXPECT_GT(errors, 0u);
}

}  // namespace
}  // namespace shearrev::io
