// End to end: `shearrev info --json FILE` on the real instrument exports in shared/data/formats
// (one block per TRIOS step / RheoCompass test, units converted to SI) and on a RepTate-style
// fixture; a truncated export fails with one line naming the file and the place.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "apps/run_command.hpp"
#include "test_paths.hpp"

namespace {
namespace fs = std::filesystem;
using shearrev::testing::run_shearrev;
using ::testing::HasSubstr;

nlohmann::json info_json(const fs::path& path) {
  const auto r = run_shearrev({"info", "--json", path.string()});
  EXPECT_EQ(r.exit_code, 0) << r.stderr_text;
  return nlohmann::json::parse(r.stdout_text);
}

const nlohmann::json* find_channel(const nlohmann::json& block, const std::string& name) {
  for (const auto& c : block.at("channels")) {
    if (c.at("name") == name) return &c;
  }
  return nullptr;
}

TEST(InfoVendor, ShowsOneBlockPerTriosStepWithSiUnits) {
  const fs::path file = shearrev::testing::shared_formats_dir() / "trios" /
                        "hermes_ARESG2_freqsweep_TTS_150to-40C_LIMS.txt";
  SHEARREV_REQUIRE_SHARED_FILE(file);
  const nlohmann::json doc = info_json(file);
  EXPECT_EQ(doc.at("format"), "trios");
  ASSERT_EQ(doc.at("blocks").size(), 20U);
  const auto& step = doc.at("blocks")[0];
  EXPECT_EQ(step.at("name"), "Frequency sweep (150.0 \u00b0C)");
  const auto* torque = find_channel(step, "Oscillation torque");
  ASSERT_NE(torque, nullptr);
  EXPECT_EQ(torque->at("unit"), "N m");
  EXPECT_EQ(torque->at("count"), 17);
  // The step's time column, in seconds, is every channel's time channel.
  EXPECT_EQ(step.at("properties").at("time_channel"), "Step time");
  const auto* time = find_channel(step, "Step time");
  ASSERT_NE(time, nullptr);
  EXPECT_EQ(time->at("unit"), "s");
  // The table view names it for each channel.
  const auto r = run_shearrev({"info", file.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_THAT(r.stdout_text, HasSubstr("by 'Step time'"));
}

TEST(InfoVendor, ShowsOneBlockPerRheoCompassTestInBothEncodings) {
  const fs::path dir = shearrev::testing::shared_formats_dir() / "antonpaar";
  const fs::path cp1252 = dir / "rheocompass_12T_viscosity_curves_cp1252.txt";
  const fs::path utf16 = dir / "rheocompass_LO80C_utf16le.txt";
  SHEARREV_REQUIRE_SHARED_FILE(cp1252);
  SHEARREV_REQUIRE_SHARED_FILE(utf16);
  const nlohmann::json all = info_json(cp1252);
  EXPECT_EQ(all.at("format"), "rheocompass");
  ASSERT_EQ(all.at("blocks").size(), 12U);
  const nlohmann::json one = info_json(utf16);
  ASSERT_EQ(one.at("blocks").size(), 1U);
  EXPECT_EQ(one.at("blocks")[0].at("name"), all.at("blocks")[0].at("name"));
  const auto* eta = find_channel(one.at("blocks")[0], "Viscosity");
  ASSERT_NE(eta, nullptr);
  EXPECT_EQ(eta->at("unit"), "Pa s");
  EXPECT_EQ(eta->at("count"), 25);
  EXPECT_EQ(one.at("blocks")[0].at("properties").at("time_channel"), "Time");
  EXPECT_EQ(all.at("blocks")[0].at("properties").at("time_channel"), "Time");
}

TEST(InfoVendor, ReadsARepTateFile) {
  const fs::path file = shearrev::testing::fixtures_dir() / "reptate" / "PS_T160.tts";
  const nlohmann::json doc = info_json(file);
  EXPECT_EQ(doc.at("format"), "reptate");
  ASSERT_EQ(doc.at("blocks").size(), 1U);
  EXPECT_EQ(doc.at("blocks")[0].at("properties").at("temperature_C"), "160");
}

TEST(InfoVendor, ATruncatedExportFailsWithOneLineNamingFileAndLine) {
  const fs::path file = shearrev::testing::shared_formats_dir() / "antonpaar" /
                        "rheocompass_12T_viscosity_curves_cp1252.txt";
  SHEARREV_REQUIRE_SHARED_FILE(file);
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  std::string text = s.str();
  // Cut after point 12 of the sixth test's table, at a line end (as a full disk would).
  std::size_t at = 0;
  for (int k = 0; k < 6; ++k) at = text.find("Test:", at + 1);
  at = text.find("\n\t13\t", at);
  ASSERT_NE(at, std::string::npos);
  text.resize(at + 1);
  const fs::path dir = shearrev::testing::scratch_dir("info_vendor_truncated");
  const fs::path cut = dir / "cut.txt";
  std::ofstream(cut, std::ios::binary) << text;
  const auto r = run_shearrev({"info", "--json", cut.string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_THAT(r.stderr_text, HasSubstr(cut.string() + ":"));
  EXPECT_THAT(r.stderr_text, HasSubstr("has 12 data rows but 'Interval and data points:' "
                                       "announces 25 (file truncated?)"));
  EXPECT_TRUE(r.stdout_text.empty());
  fs::remove_all(dir);
}

}  // namespace
