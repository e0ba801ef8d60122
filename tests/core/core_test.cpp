#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/dataset.hpp"
#include "core/sha256.hpp"
#include "core/status.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {

TEST(Sha256, MatchesTheFipsExampleVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, ThePortableRoundsMatchTheFipsVectorsToo) {
  EXPECT_EQ(detail::sha256_hex_portable("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(detail::sha256_hex_portable(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, TheAcceleratedRoundsGiveThePortableDigestAtEveryLengthAndAlignment) {
  // Lengths around the block size and the padding boundary (55, 56, 64), many blocks, and a
  // file read in 1 MB pieces; on a CPU without SHA extensions both sides are the portable code.
  std::string bytes(3 * (1 << 20) + 17, '\0');
  std::uint32_t x = 12345;
  for (char& c : bytes) {
    x = x * 1664525u + 1013904223u;
    c = static_cast<char>(x >> 24);
  }
  for (const std::size_t n : {0u, 1u, 55u, 56u, 63u, 64u, 65u, 119u, 128u, 1000u, 65537u}) {
    for (const std::size_t offset : {0u, 1u, 7u}) {
      const std::string_view piece(bytes.data() + offset, n);
      EXPECT_EQ(sha256_hex(piece), detail::sha256_hex_portable(piece)) << n << " " << offset;
    }
  }
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "shearrev_sha256_test.bin";
  {
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  auto file = sha256_file(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(file.has_value());
  EXPECT_EQ(*file, detail::sha256_hex_portable(bytes));
  RecordProperty("accelerated", sha256_accelerated() ? "yes" : "no");
}

TEST(Expected, CarriesEitherAValueOrAnError) {
  Expected<int> good = 3;
  ASSERT_TRUE(good);
  EXPECT_EQ(*good, 3);
  Expected<int> bad = make_error(ErrorCode::kParse, "{}:{}: bad", "f.csv", 7);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "f.csv:7: bad");
  EXPECT_EQ(bad.error().code, ErrorCode::kParse);
}

TEST(Properties, ParseNumbersWithADecimalComma) {
  Properties p;
  p.set("sample_rate_hz", "2000");
  p.set("temperature_C", " 20,5 ");
  p.set("name", "abc");
  EXPECT_DOUBLE_EQ(*p.get_number("sample_rate_hz"), 2000.0);
  EXPECT_DOUBLE_EQ(*p.get_number("temperature_C"), 20.5);
  EXPECT_FALSE(p.get_number("name").has_value());
  EXPECT_FALSE(p.get_number("missing").has_value());
  p.set("name", "def");
  EXPECT_EQ(*p.get("name"), "def");
  EXPECT_EQ(p.size(), 3u);
}

TEST(Block, RequireChannelListsTheChannelsThatAreThere) {
  Block b;
  b.name = "run1";
  b.channels.push_back(Channel{.name = "torque_V"});
  b.channels.push_back(Channel{.name = "strain_V"});
  auto found = require_channel(b, "STRAIN_V", "x.csv");
  ASSERT_TRUE(found);
  EXPECT_EQ((*found)->name, "strain_V");
  auto missing = require_channel(b, "stress", "x.csv");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("'torque_V', 'strain_V'"), std::string::npos);
  EXPECT_NE(missing.error().message.find("x.csv"), std::string::npos);
}

// Regression (fuzz_checkpoint): a channel named "\n" in a file made the missing-channel error
// two lines.
TEST(Block, RequireChannelNamesControlCharactersEscapedSoTheErrorStaysOneLine) {
  Block b;
  b.name = "blo\nck";
  b.channels.push_back(Channel{.name = "\n"});
  b.channels.push_back(Channel{.name = "y\r\t"});
  auto missing = require_channel(b, "x\n", "restart.h5");
  ASSERT_FALSE(missing);
  const std::string& m = missing.error().message;
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  EXPECT_EQ(m.find('\r'), std::string::npos) << m;
  EXPECT_NE(m.find("'\\x0a', 'y\\x0d\\x09'"), std::string::npos) << m;
  EXPECT_NE(m.find("block 'blo\\x0ack'"), std::string::npos) << m;
}

TEST(SampleTimes, ComeFromTheUniformTimeBaseOrTheTimeChannel) {
  Block b;
  Channel v{.name = "v",
            .samples = {1, 2, 3},
            .count = 3,
            .decoded = true,
            .time_base = TimeBase{.t0_s = 1.0, .dt_s = 0.5}};
  b.channels.push_back(v);
  auto t = sample_times(b, b.channels[0], "f");
  ASSERT_TRUE(t);
  EXPECT_EQ(*t, (std::vector<double>{1.0, 1.5, 2.0}));
  Channel w{.name = "w", .samples = {1, 2}, .count = 2, .decoded = true, .time_channel = "time"};
  b.channels.push_back(w);
  EXPECT_FALSE(sample_times(b, b.channels[1], "f"));
}

TEST(UniformTimeBase, AcceptsEvenlySpacedTimesPrintedWithTenDigitsAndRejectsJitter) {
  // 10^5 samples at 3 kHz from t = 1000 s printed with 10 significant digits (as
  // write_delimited does): a resolution of 1e-6 s, so rounding errors up to 5e-7 s = 1.5e-3 of
  // an interval, which the 4e-9 |t| term of the tolerance admits.
  std::vector<double> t(100000);
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double exact = 1000.0 + static_cast<double>(k) / 3000.0;
    t[k] = std::stod(fmt::format("{:.10g}", exact));
  }
  const auto base = uniform_time_base(t);
  ASSERT_TRUE(base.has_value());
  EXPECT_NEAR(base->dt_s, 1.0 / 3000.0, 1e-10);  // (t_last - t_0) / (n - 1): 1e-11 s
  EXPECT_EQ(base->t0_s, 1000.0);
  // A sample 3 % of an interval late is not a uniform clock; nor are < 2 samples or a clock
  // that does not advance.
  t[500] += 1e-5;  // 3 % of an interval
  EXPECT_FALSE(uniform_time_base(t).has_value());
  EXPECT_FALSE(uniform_time_base(std::vector<double>{1.0}).has_value());
  EXPECT_FALSE(uniform_time_base(std::vector<double>{1.0, 1.0, 1.0}).has_value());
  EXPECT_FALSE(uniform_time_base(std::vector<double>{0.0, 0.1, 0.35}).has_value());
}

TEST(UniformTimeBase, OfAChannelComesFromItsBaseItsTimeChannelOrItsOwnTimes) {
  Block b;
  b.channels.push_back(make_channel("Time", {0.0, 0.25, 0.5}, "s"));
  b.channels.push_back(make_channel("x", {1.0, 2.0, 3.0}, "V"));
  b.channels.push_back(make_channel("y", {1.0, 2.0, 3.0}, "V"));
  b.channels[1].time_channel = "time";  // found case-insensitively, as find_channel does
  b.channels[2].time_base = TimeBase{.t0_s = 1.0, .dt_s = 0.5};
  EXPECT_DOUBLE_EQ(effective_uniform_time_base(b, b.channels[1])->dt_s, 0.25);
  EXPECT_DOUBLE_EQ(effective_uniform_time_base(b, b.channels[0])->dt_s, 0.25);  // the time itself
  EXPECT_DOUBLE_EQ(effective_uniform_time_base(b, b.channels[2])->t0_s, 1.0);
  b.channels[0].samples = {0.0, 0.1, 0.35};
  EXPECT_FALSE(effective_uniform_time_base(b, b.channels[1]).has_value());
  EXPECT_FALSE(effective_uniform_time_base(b, b.channels[0]).has_value());
  Properties p;
  p.set("a", "1");
  EXPECT_TRUE(p.erase("a"));
  EXPECT_FALSE(p.erase("a"));
  EXPECT_TRUE(p.empty());
}

TEST(AtomicFile, LeavesNoTemporaryBehindAndReplacesTheTarget) {
  const auto dir = testing::scratch_dir("atomic");
  const auto target = dir / "out.txt";
  ASSERT_TRUE(write_file_atomic(target, "first"));
  ASSERT_TRUE(write_file_atomic(target, "second"));
  EXPECT_EQ(*read_file_bytes(target), "second");
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
  Status failed =
      write_via_temporary(dir / "never.h5", [](const std::filesystem::path& tmp) -> Status {
        std::ofstream(tmp) << "half";
        return make_error(ErrorCode::kIo, "simulated failure");
      });
  EXPECT_FALSE(failed);
  EXPECT_FALSE(std::filesystem::exists(dir / "never.h5"));
  files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
  std::filesystem::remove_all(dir);
}

TEST(EnsureWritableDirectory, RejectsAPathUnderARegularFile) {
  const auto dir = testing::scratch_dir("writable");
  ASSERT_TRUE(write_file_atomic(dir / "file", "x"));
  Status s = ensure_writable_directory(dir / "file" / "sub");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("file"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace shearrev
