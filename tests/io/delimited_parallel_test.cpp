// The delimited reader's chunked parse on several threads (issue 16): every sample, count,
// property and error must be what the serial parse gives, wherever the chunk boundaries fall.
// The chunks are made tiny (TextHooks::min_chunk_bytes) so that files of a few hundred bytes
// are cut at every kind of place: inside runs of blank and comment lines, next to CRLF and CR
// line ends, at the last line without a line end.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include "io/readers.hpp"

namespace shearrev::io {
namespace {
using ::testing::HasSubstr;

Expected<Dataset> parse_with(std::string_view text, unsigned threads, std::size_t min_chunk,
                             const ReadOptions& options = {}) {
  return parse_delimited(text, "mem.csv", options,
                         TextHooks{.threads = threads, .min_chunk_bytes = min_chunk});
}

/// Bit-for-bit equality of two datasets' channels (memcmp of the doubles, so -0.0 and 0.0 and
/// every last bit count) and of their counts, names, units and time bases.
void expect_identical(const Dataset& a, const Dataset& b) {
  ASSERT_EQ(a.blocks.size(), b.blocks.size());
  EXPECT_EQ(a.properties.entries(), b.properties.entries());
  for (std::size_t k = 0; k < a.blocks.size(); ++k) {
    const Block& x = a.blocks[k];
    const Block& y = b.blocks[k];
    ASSERT_EQ(x.channels.size(), y.channels.size());
    for (std::size_t c = 0; c < x.channels.size(); ++c) {
      const Channel& p = x.channels[c];
      const Channel& q = y.channels[c];
      EXPECT_EQ(p.name, q.name);
      EXPECT_EQ(p.unit, q.unit);
      EXPECT_EQ(p.count, q.count);
      EXPECT_EQ(p.decoded, q.decoded);
      EXPECT_EQ(p.time_channel, q.time_channel);
      ASSERT_EQ(p.samples.size(), q.samples.size()) << p.name;
      if (!p.samples.empty()) {  // memcmp of the empty vectors' null data() is undefined
        EXPECT_EQ(
            0, std::memcmp(p.samples.data(), q.samples.data(), p.samples.size() * sizeof(double)))
            << p.name;
      }
    }
  }
}

/// A table with random numbers in every style the fast and slow number paths see (plain,
/// exponent, '+', spaces, quotes), blank and comment lines in runs, and the given line end.
std::string random_table(std::mt19937& rng, std::size_t rows, std::string_view eol,
                         bool trailing_eol) {
  std::uniform_real_distribution<double> value(-1e3, 1e3);
  std::uniform_int_distribution<int> style(0, 19);
  std::string text = "# sample_rate_hz: 1000" + std::string(eol) +
                     "time [s],torque [V],strain [V],note" + std::string(eol);
  char buffer[64];
  for (std::size_t r = 0; r < rows; ++r) {
    const int s = style(rng);
    if (s == 0) text += eol;                               // a blank line
    if (s == 1) text += "# a comment" + std::string(eol);  // a comment line
    if (s == 2) text += " , , ," + std::string(eol);       // a line of separators only
    std::snprintf(buffer, sizeof buffer, "%.17g", 1e-3 * static_cast<double>(r));
    text += buffer;
    for (int c = 0; c < 2; ++c) {
      const double v = value(rng);
      switch (style(rng) % 5) {
        case 0:
          std::snprintf(buffer, sizeof buffer, ",%.17g", v);
          break;
        case 1:
          std::snprintf(buffer, sizeof buffer, ",%.6e", v);
          break;
        case 2:
          std::snprintf(buffer, sizeof buffer, ", %+.4f ", v);
          break;
        case 3:
          std::snprintf(buffer, sizeof buffer, ",\"%.3f\"", v);
          break;
        default:
          std::snprintf(buffer, sizeof buffer, ",%.1f", v);
          break;
      }
      text += buffer;
    }
    text += ",7";  // a column of the same number
    if (r + 1 < rows || trailing_eol) text += eol;
  }
  return text;
}

TEST(ParallelDelimitedParse, GivesTheSerialSamplesBitForBitWhereverTheChunksAreCut) {
  std::mt19937 rng(16);
  for (const std::string_view eol : {std::string_view("\n"), std::string_view("\r\n")}) {
    for (const bool trailing : {true, false}) {
      const std::string text = random_table(rng, 400, eol, trailing);
      auto serial = parse_with(text, 1, 1u << 30);
      ASSERT_TRUE(serial.has_value()) << serial.error().message;
      ASSERT_EQ(serial->blocks.at(0).channels.at(1).samples.size(), 400u);
      for (const unsigned threads : {2u, 3u, 7u, 64u}) {
        for (const std::size_t chunk : {std::size_t{1}, std::size_t{37}, std::size_t{500}}) {
          SCOPED_TRACE(::testing::Message() << "threads " << threads << " chunk " << chunk
                                            << " eol " << eol.size() << " trailing " << trailing);
          auto parallel = parse_with(text, threads, chunk);
          ASSERT_TRUE(parallel.has_value()) << parallel.error().message;
          expect_identical(*serial, *parallel);
        }
      }
    }
  }
}

TEST(ParallelDelimitedParse, ReadsAClassicMacFileWithOnlyCarriageReturnsInChunks) {
  std::mt19937 rng(3);
  const std::string text = random_table(rng, 200, "\r", true);
  auto serial = parse_with(text, 1, 1u << 30);
  ASSERT_TRUE(serial.has_value()) << serial.error().message;
  auto parallel = parse_with(text, 4, 16);
  ASSERT_TRUE(parallel.has_value()) << parallel.error().message;
  expect_identical(*serial, *parallel);
  EXPECT_EQ(parallel->blocks.at(0).channels.at(0).samples.size(), 200u);
}

TEST(ParallelDelimitedParse, ReadsWhitespaceColumnsAndDecimalCommasAsTheSerialParseDoes) {
  std::string blanks = "#1: time\n#2: shear strain\n#3: stress\n";
  std::string semicolons = "t [s];x [V]\n";
  for (int r = 0; r < 300; ++r) {
    blanks += std::to_string(r) + "  " + std::to_string(0.25 * r) + "   -" + std::to_string(r * 7) +
              "e-3 \n";
    if (r % 17 == 0) blanks += "# note\n\n";
    semicolons += std::to_string(r) + ";" + std::to_string(r) + "," + std::to_string(r % 10) + "\n";
  }
  for (const std::string* text : {&blanks, &semicolons}) {
    auto serial = parse_with(*text, 1, 1u << 30);
    ASSERT_TRUE(serial.has_value()) << serial.error().message;
    for (const std::size_t chunk : {std::size_t{1}, std::size_t{50}}) {
      auto parallel = parse_with(*text, 5, chunk);
      ASSERT_TRUE(parallel.has_value()) << parallel.error().message;
      expect_identical(*serial, *parallel);
    }
  }
}

TEST(ParallelDelimitedParse, ChecksTheEncodingInPiecesWithoutCuttingAMultiByteCharacter) {
  // UTF-8 comments full of two- and three-byte characters (a piece boundary falls inside one
  // unless the cut moves past continuation bytes), then the same file with one Windows-1252
  // byte, which must be transcoded exactly as the serial detection does.
  std::string utf8 =
      "# operator: J\xC3\xBCrgen \xC2\xB5\xC2\xB0\xE2\x82\xAC\ntime [s],torque [V]\n";
  for (int r = 0; r < 400; ++r) {
    utf8 += std::to_string(r) + "," + std::to_string(r % 13) + "\n";
    if (r % 7 == 0)
      utf8 +=
          "# \xC2\xB0"
          "C \xE2\x82\xAC\xC2\xB5\xC2\xB5\n";
  }
  std::string cp1252 = utf8;
  cp1252.insert(cp1252.find("time"), "# \xB5m\n");
  for (const std::string* text : {&utf8, &cp1252}) {
    auto serial = parse_with(*text, 1, 1u << 30);
    ASSERT_TRUE(serial.has_value()) << serial.error().message;
    for (const std::size_t chunk : {std::size_t{1}, std::size_t{5}, std::size_t{333}}) {
      auto parallel = parse_with(*text, 4, chunk);
      ASSERT_TRUE(parallel.has_value()) << parallel.error().message;
      expect_identical(*serial, *parallel);
      EXPECT_EQ(parallel->properties.get("encoding"), serial->properties.get("encoding"));
    }
  }
  EXPECT_EQ(parse_with(cp1252, 4, 5)->properties.get("encoding"), std::string("windows-1252"));
  EXPECT_EQ(parse_with(utf8, 4, 5)->properties.get("encoding"), std::string("utf-8"));
}

TEST(ParallelDelimitedParse, ConvertsOnlyTheRequestedChannelsInEveryChunk) {
  std::mt19937 rng(5);
  const std::string text = random_table(rng, 300, "\n", true);
  const ReadOptions only_strain{.channels = {"strain"}};
  auto serial = parse_with(text, 1, 1u << 30, only_strain);
  auto parallel = parse_with(text, 3, 64, only_strain);
  ASSERT_TRUE(serial.has_value() && parallel.has_value());
  expect_identical(*serial, *parallel);
  const Block& block = parallel->blocks.at(0);
  EXPECT_FALSE(block.channels.at(1).decoded);  // torque
  EXPECT_TRUE(block.channels.at(2).decoded);   // strain
  EXPECT_TRUE(block.channels.at(0).decoded);   // its time channel
  EXPECT_EQ(block.channels.at(1).count, 300u);
}

TEST(ParallelDelimitedParse, ReportsTheFirstBadCellInFileOrderWithItsTrueLineNumber) {
  std::string text = "a,b\n";
  for (int r = 0; r < 500; ++r) text += std::to_string(r) + "," + std::to_string(2 * r) + "\n";
  // Line 1 is the header, so the row r sits on line r + 2. Two bad cells, in two chunks.
  auto spoil = [&text](int row, std::string_view cell) {
    const std::string line = std::to_string(row) + "," + std::to_string(2 * row) + "\n";
    const std::size_t at = text.find("\n" + line) + 1;
    text.replace(at, line.size(), std::to_string(row) + "," + std::string(cell) + "\n");
  };
  spoil(321, "1.2.3");
  spoil(77, "oops");
  for (const unsigned threads : {1u, 2u, 8u}) {
    auto result = parse_with(text, threads, 40);
    ASSERT_FALSE(result.has_value());
    EXPECT_THAT(result.error().message, HasSubstr("mem.csv:79: column 2 ('b'): 'oops'")) << threads;
  }
  // A row with too many fields in a late chunk is named by its line too.
  std::string ragged = "a,b\n";
  for (int r = 0; r < 200; ++r) ragged += r == 150 ? "1,2,3\n" : "1,2\n";
  auto result = parse_with(ragged, 4, 16);
  ASSERT_FALSE(result.has_value());
  EXPECT_THAT(result.error().message, HasSubstr("mem.csv:152: row has 3 fields"));
}

TEST(ParallelDelimitedParse, LetsGoOfEveryByteRangeItWasHandedOnlyInsideTheBuffer) {
  std::mt19937 rng(9);
  const std::string text = random_table(rng, 3000, "\n", true);
  std::size_t calls = 0;
  bool inside = true;
  const TextHooks hooks{
      .threads = 2, .min_chunk_bytes = 64, .release = [&](const char* begin, const char* end) {
        ++calls;
        inside = inside && begin >= text.data() && end <= text.data() + text.size() && begin <= end;
      }};
  auto result = parse_delimited(text, "mem.csv", ReadOptions{}, hooks);
  ASSERT_TRUE(result.has_value()) << result.error().message;
  EXPECT_GE(calls, 1u);  // at least the whole buffer after the encoding check
  EXPECT_TRUE(inside);
  auto serial = parse_with(text, 1, 1u << 30);
  ASSERT_TRUE(serial.has_value());
  expect_identical(*serial, *result);
}

TEST(ReadDelimited, ReadsALargeMappedFileOnSeveralThreadsAsOnOne) {
  std::mt19937 rng(11);
  // ~11 MB: mapped, two chunks of 4 MB or more, and pages given back every 8 MB.
  const std::string text = random_table(rng, 250000, "\n", true);
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "shearrev_parallel_read_test.csv";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
  auto one = read_delimited(path, ReadOptions{.threads = 1});
  auto all = read_delimited(path, ReadOptions{.threads = 0});
  std::filesystem::remove(path);
  ASSERT_TRUE(one.has_value() && all.has_value());
  // Same data as from memory with tiny chunks (the mapping's page release must not change a bit).
  auto tiny = parse_with(text, 4, 4096);
  ASSERT_TRUE(tiny.has_value());
  one->path = all->path = tiny->path;
  expect_identical(*one, *all);
  expect_identical(*one, *tiny);
}

}  // namespace
}  // namespace shearrev::io
