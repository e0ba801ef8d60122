// End to end: the built `shearrev` binary's `info` and `convert` subcommands, run as a user
// would run them, checking exit code, stdout and stderr.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "io/readers.hpp"
#include "test_paths.hpp"

namespace {
namespace fs = std::filesystem;
using shearrev::Block;
using shearrev::Channel;
using shearrev::Dataset;
using shearrev::testing::read_text_file;
using shearrev::testing::run_shearrev;
using ::testing::HasSubstr;
namespace io = shearrev::io;

Channel make_channel(std::string name, std::string unit, std::vector<double> samples) {
  Channel c;
  c.name = std::move(name);
  c.unit = std::move(unit);
  c.count = samples.size();
  c.samples = std::move(samples);
  c.decoded = true;
  return c;
}

std::vector<double> ramp(std::size_t n, double step) {
  std::vector<double> v(n);
  for (std::size_t k = 0; k < n; ++k) v[k] = static_cast<double>(k) * step;
  return v;
}

/// Block 0 uniformly sampled (25 samples, so `first` is cut at 10); block 1 with a time channel.
Dataset two_block_dataset() {
  Dataset d;
  d.format = "tdms";
  Block a;
  a.name = "sweep γ̇";
  a.properties.set("temperature_K", "298.15");
  Channel stress = make_channel("stress", "Pa", ramp(25, 0.5));
  stress.time_base = shearrev::TimeBase{.t0_s = 0.0, .dt_s = 0.001};
  Channel strain = make_channel("strain", "1", ramp(25, 0.25));
  strain.time_base = shearrev::TimeBase{.t0_s = 0.0, .dt_s = 0.001};
  a.channels = {stress, strain};
  Block b;
  b.name = "step";
  Channel time = make_channel("time", "s", {0.0, 0.5, 1.25});  // not evenly spaced
  Channel torque = make_channel("torque", "N m", {1.0, 2.0, 3.0});
  torque.time_channel = "time";
  b.channels = {time, torque};
  d.blocks = {a, b};
  return d;
}

/// Checks the documented `info --json` shape and returns the parsed document.
nlohmann::json parse_info_json(const std::string& text) {
  const nlohmann::json doc = nlohmann::json::parse(text);  // throws unless exactly one document
  EXPECT_TRUE(doc.is_object());
  EXPECT_TRUE(doc.at("format").is_string());
  EXPECT_TRUE(doc.at("blocks").is_array());
  for (const auto& block : doc.at("blocks")) {
    EXPECT_TRUE(block.at("name").is_string());
    EXPECT_TRUE(block.at("properties").is_object());
    for (const auto& [key, value] : block.at("properties").items()) {
      EXPECT_TRUE(value.is_string()) << key;
    }
    EXPECT_TRUE(block.at("channels").is_array());
    for (const auto& channel : block.at("channels")) {
      EXPECT_TRUE(channel.at("name").is_string());
      EXPECT_TRUE(channel.at("unit").is_string());
      EXPECT_TRUE(channel.at("count").is_number_integer());
      EXPECT_TRUE(channel.at("dt_s").is_number() || channel.at("dt_s").is_null());
      EXPECT_TRUE(channel.at("first").is_array());
      EXPECT_LE(channel.at("first").size(), 10U);
      for (const auto& x : channel.at("first")) EXPECT_TRUE(x.is_number());
    }
  }
  return doc;
}

class InfoConvertTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = shearrev::testing::scratch_dir(
        std::string("apps_") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write_csv(const std::string& name, const std::string& text) {
    const fs::path path = dir_ / name;
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }

  fs::path dir_;
};

constexpr const char* kCsv =
    "time [s],stress [Pa],strain [1]\n"
    "0,1.5,0.125\n"
    "0.001,-2.25,0.25\n"
    "0.002,3,0.375\n"
    "0.003,1e-05,0.5\n";

TEST_F(InfoConvertTest, InfoJsonDescribesAnHdf5FileInTheDocumentedShape) {
  const fs::path h5 = dir_ / "two.h5";
  ASSERT_TRUE(io::write_hdf5(two_block_dataset(), h5));
  const auto r = run_shearrev({"info", h5.string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_EQ(r.stderr_text, "");
  const nlohmann::json doc = parse_info_json(r.stdout_text);
  EXPECT_EQ(doc["format"], "hdf5");
  ASSERT_EQ(doc["blocks"].size(), 2U);
  const auto& a = doc["blocks"][0];
  EXPECT_EQ(a["name"], "sweep γ̇");
  EXPECT_EQ(a["properties"]["temperature_K"], "298.15");
  ASSERT_EQ(a["channels"].size(), 2U);
  EXPECT_EQ(a["channels"][0]["name"], "stress");
  EXPECT_EQ(a["channels"][0]["unit"], "Pa");
  EXPECT_EQ(a["channels"][0]["count"], 25);
  EXPECT_EQ(a["channels"][0]["dt_s"], 0.001);
  EXPECT_EQ(a["channels"][0]["first"].size(), 10U);
  EXPECT_EQ(a["channels"][0]["first"][3], 1.5);
  const auto& b = doc["blocks"][1];
  EXPECT_TRUE(b["channels"][1]["dt_s"].is_null()) << "explicit time channel: no uniform dt";
  EXPECT_EQ(b["channels"][1]["first"], nlohmann::json::array({1.0, 2.0, 3.0}));
}

TEST_F(InfoConvertTest, InfoJsonDescribesACsvFileAsOneBlockNamedAfterTheStem) {
  const fs::path csv = write_csv("run42.csv", kCsv);
  const auto r = run_shearrev({"info", "--json", csv.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const nlohmann::json doc = parse_info_json(r.stdout_text);
  EXPECT_EQ(doc["format"], "csv");
  ASSERT_EQ(doc["blocks"].size(), 1U);
  EXPECT_EQ(doc["blocks"][0]["name"], "run42");
  const auto& channels = doc["blocks"][0]["channels"];
  ASSERT_EQ(channels.size(), 3U);
  EXPECT_EQ(channels[1]["name"], "stress");
  EXPECT_EQ(channels[1]["unit"], "Pa");
  EXPECT_EQ(channels[1]["count"], 4);
  EXPECT_EQ(channels[1]["first"], nlohmann::json::array({1.5, -2.25, 3.0, 1e-05}));
}

TEST_F(InfoConvertTest, InfoJsonDescribesATdmsFileWithOneBlockPerGroup) {
  const fs::path tdms = dir_ / "two.tdms";
  const auto written = io::write_tdms(two_block_dataset(), tdms);
  ASSERT_TRUE(written) << written.error().message;
  const auto r = run_shearrev({"info", tdms.string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const nlohmann::json doc = parse_info_json(r.stdout_text);
  EXPECT_EQ(doc["format"], "tdms");
  ASSERT_EQ(doc["blocks"].size(), 2U);
  EXPECT_EQ(doc["blocks"][0]["name"], "sweep γ̇");
  EXPECT_EQ(doc["blocks"][1]["name"], "step");
  EXPECT_EQ(doc["blocks"][0]["channels"][0]["count"], 25);
  EXPECT_EQ(doc["blocks"][0]["channels"][0]["first"][2], 1.0);
}

TEST_F(InfoConvertTest, InfoTableListsEveryChannelWithUnitAndCount) {
  const fs::path h5 = dir_ / "two.h5";
  ASSERT_TRUE(io::write_hdf5(two_block_dataset(), h5));
  const auto r = run_shearrev({"info", h5.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_THAT(r.stdout_text, HasSubstr("format: hdf5, 2 blocks, 4 channels"));
  EXPECT_THAT(r.stdout_text, HasSubstr("block 1: step"));
  for (const char* name : {"stress", "strain", "time", "torque", "N m", "25", "0.001"}) {
    EXPECT_THAT(r.stdout_text, HasSubstr(name));
  }
}

TEST_F(InfoConvertTest, InfoOnAMissingFileFailsWithOneLineNamingIt) {
  const fs::path missing = dir_ / "absent.h5";
  const auto r = run_shearrev({"info", missing.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.stdout_text, "");
  const auto lines = r.stderr_lines();
  ASSERT_EQ(lines.size(), 1U) << r.stderr_text;
  EXPECT_THAT(lines[0], HasSubstr(missing.string()));
}

TEST_F(InfoConvertTest, InfoOnAForeignHdf5FileSaysWhatWasExpected) {
  const fs::path foreign = dir_ / "foreign.h5";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fcreate(foreign.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  ASSERT_GE(H5Fclose(file), 0);
  const auto r = run_shearrev({"info", foreign.string()});
  EXPECT_EQ(r.exit_code, 1);
  const auto lines = r.stderr_lines();
  ASSERT_EQ(lines.size(), 1U) << r.stderr_text;
  EXPECT_THAT(lines[0], HasSubstr("attribute 'shearrev_layout' is missing"));
  EXPECT_THAT(lines[0], HasSubstr("shearrev.dataset.v1"));
}

TEST_F(InfoConvertTest, ConvertCsvToHdf5AndBackKeepsTheValues) {
  const fs::path csv = write_csv("in.csv", kCsv);
  const fs::path h5 = dir_ / "mid.h5";
  const fs::path back = dir_ / "back.csv";
  auto r = run_shearrev({"convert", csv.string(), h5.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  r = run_shearrev({"convert", h5.string(), back.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;

  const auto original = io::read_any(csv);
  const auto mid = io::read_any(h5);
  const auto round_trip = io::read_any(back);
  ASSERT_TRUE(original) << original.error().message;
  ASSERT_TRUE(mid) << mid.error().message;
  ASSERT_TRUE(round_trip) << round_trip.error().message;
  EXPECT_EQ(mid->format, "hdf5");
  const Block& want = original->blocks.at(0);
  for (const Dataset* got : {&*mid, &*round_trip}) {
    const Block& block = got->blocks.at(0);
    for (const char* name : {"stress", "strain"}) {
      const Channel* w = want.find_channel(name);
      const Channel* g = block.find_channel(name);
      ASSERT_NE(w, nullptr) << name;
      ASSERT_NE(g, nullptr) << name;
      EXPECT_EQ(g->unit, w->unit);
      // Every value has at most 4 significant digits, well within the writer's 10, so the text
      // round trip is exact.
      EXPECT_EQ(g->samples, w->samples) << name;
      auto t_want = shearrev::sample_times(want, *w, "want");
      auto t_got = shearrev::sample_times(block, *g, "got");
      ASSERT_TRUE(t_want) << t_want.error().message;
      ASSERT_TRUE(t_got) << t_got.error().message;
      EXPECT_EQ(*t_got, *t_want) << name;
    }
  }
}

TEST_F(InfoConvertTest, ConvertHdf5ToTdmsAndBackKeepsTheValues) {
  const fs::path h5 = dir_ / "two.h5";
  const fs::path tdms = dir_ / "two.tdms";
  const fs::path back = dir_ / "back.h5";
  const Dataset original = two_block_dataset();
  ASSERT_TRUE(io::write_hdf5(original, h5));
  auto r = run_shearrev({"convert", h5.string(), tdms.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  r = run_shearrev({"convert", tdms.string(), back.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const auto read = io::read_hdf5(back);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(read->blocks.size(), 2U);
  for (std::size_t b = 0; b < 2; ++b) {
    EXPECT_EQ(read->blocks[b].name, original.blocks[b].name);
    for (const Channel& w : original.blocks[b].channels) {
      const Channel* g = read->blocks[b].find_channel(w.name);
      ASSERT_NE(g, nullptr) << w.name;
      EXPECT_EQ(g->samples, w.samples) << "float64 in every format: exact";
    }
  }
}

TEST_F(InfoConvertTest, ConvertSelectsOneBlockForCsv) {
  const fs::path h5 = dir_ / "two.h5";
  const fs::path csv = dir_ / "step.csv";
  ASSERT_TRUE(io::write_hdf5(two_block_dataset(), h5));
  auto r = run_shearrev({"convert", h5.string(), csv.string(), "--block", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const auto read = io::read_any(csv);
  ASSERT_TRUE(read) << read.error().message;
  const Channel* torque = read->blocks.at(0).find_channel("torque");
  ASSERT_NE(torque, nullptr) << read->blocks.at(0).channel_list();
  EXPECT_EQ(torque->samples, (std::vector<double>{1.0, 2.0, 3.0}));

  r = run_shearrev({"convert", h5.string(), csv.string(), "--block", "2"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr("--block 2 is out of range"));
}

TEST_F(InfoConvertTest, ConvertRefusesToOverwriteItsInput) {
  const fs::path csv = write_csv("in.csv", kCsv);
  const std::string other_spelling = (dir_ / "." / "in.csv").string();
  for (const std::string& out : {csv.string(), other_spelling}) {
    const auto r = run_shearrev({"convert", csv.string(), out});
    EXPECT_EQ(r.exit_code, 1) << out;
    const auto lines = r.stderr_lines();
    ASSERT_EQ(lines.size(), 1U) << r.stderr_text;
    EXPECT_THAT(lines[0], HasSubstr("refusing to convert a file onto itself"));
  }
  EXPECT_EQ(read_text_file(csv), kCsv) << "the input is untouched";
}

TEST_F(InfoConvertTest, ConvertIntoAMissingDirectoryFailsAndLeavesNoFile) {
  const fs::path csv = write_csv("in.csv", kCsv);
  for (const char* name : {"out.h5", "out.csv", "out.tdms"}) {
    const fs::path out = dir_ / "missing" / name;
    const auto r = run_shearrev({"convert", csv.string(), out.string()});
    EXPECT_EQ(r.exit_code, 1) << name;
    const auto lines = r.stderr_lines();
    ASSERT_EQ(lines.size(), 1U) << r.stderr_text;
    EXPECT_THAT(lines[0], HasSubstr(out.string()));
  }
  EXPECT_FALSE(fs::exists(dir_ / "missing"));
}

TEST_F(InfoConvertTest, ConvertBelowARegularFileFailsAndLeavesNoFile) {
  // A path under a regular file cannot be created even by root (who ignores permissions).
  const fs::path csv = write_csv("in.csv", kCsv);
  const fs::path out = csv / "out.h5";
  const auto r = run_shearrev({"convert", csv.string(), out.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr(out.string()));
  EXPECT_EQ(read_text_file(csv), kCsv);
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++entries;
  EXPECT_EQ(entries, 1) << "no temporary file is left behind";
}

TEST_F(InfoConvertTest, ConvertIntoAReadOnlyDirectoryFailsAndLeavesNoFile) {
  if (::geteuid() == 0) GTEST_SKIP() << "root ignores directory permissions";
  const fs::path csv = write_csv("in.csv", kCsv);
  const fs::path locked = dir_ / "locked";
  fs::create_directory(locked);
  fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
  const auto r = run_shearrev({"convert", csv.string(), (locked / "out.h5").string()});
  fs::permissions(locked, fs::perms::owner_all);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(fs::is_empty(locked));
}

TEST_F(InfoConvertTest, ConvertToAnUnknownExtensionFails) {
  const fs::path csv = write_csv("in.csv", kCsv);
  const auto r = run_shearrev({"convert", csv.string(), (dir_ / "out.xlsx").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.stderr_text, HasSubstr("unknown output extension"));
  EXPECT_FALSE(fs::exists(dir_ / "out.xlsx"));
}

}  // namespace
