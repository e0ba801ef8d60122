// End to end: `shearrev calibrate` on a synthetic Newtonian standard run written as HDF5 and as
// CSV, checking the printed gain, the written profile and the one-line errors of bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "io/readers.hpp"
#include "test_paths.hpp"

namespace {
namespace fs = std::filesystem;
using shearrev::testing::read_text_file;
using shearrev::testing::run_shearrev;
using ::testing::HasSubstr;

// The bundled cone profile's constants: stress per torque 3/(2 pi R^3) at R = 12.5 mm, strain
// gain 0.125 rad/V / 0.1 rad.
constexpr double kStressPerTorque = 3.0 / (2.0 * M_PI * 0.0125 * 0.0125 * 0.0125);
constexpr double kStrainPerVolt = 0.125 / 0.1;
constexpr double kTrueGain = 4.9e-4;     // N m / V (the profile says 5.0e-4)
constexpr double kTrueOffset = -0.0071;  // V

// A 5 Pa s standard at 2/s: rest 0.5 s, four legs of 5 s, rest 0.5 s, 1 kHz, white noise
// 3e-4 V on the torque channel, 16-bit quantisation.
shearrev::Dataset standard_run() {
  std::mt19937 rng(11);
  std::normal_distribution<double> unit(0.0, 1.0);
  const double eta = 5.0, rate = 2.0, dt = 1e-3, rest = 0.5, leg = 10.0 / rate;
  const double lsb = 20.0 / 65536.0;
  const auto n = static_cast<std::size_t>((2 * rest + 4 * leg) / dt);
  shearrev::Channel torque{.name = "torque_V", .unit = "V"},
      strain{.name = "strain_V", .unit = "V"};
  double gamma = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double m = static_cast<double>(k) * dt - rest;
    double v = 0.0;
    if (m >= 0.0 && m < 4 * leg) v = (static_cast<int>(m / leg) % 2 == 0 ? 1.0 : -1.0) * rate;
    gamma += v * dt;
    const double volts = eta * v / kStressPerTorque / kTrueGain + kTrueOffset + 3e-4 * unit(rng);
    torque.samples.push_back(lsb * std::round(volts / lsb));
    strain.samples.push_back(lsb * std::round((gamma / kStrainPerVolt + 0.05) / lsb));
  }
  shearrev::Dataset d;
  d.format = "hdf5";
  shearrev::Block b;
  b.name = "standard";
  b.properties.set("sample_rate_hz", "1000");
  for (auto* c : {&torque, &strain}) {
    c->count = c->samples.size();
    c->decoded = true;
    c->time_base = shearrev::TimeBase{.t0_s = 0.0, .dt_s = dt};
    b.channels.push_back(*c);
  }
  d.blocks.push_back(b);
  return d;
}

double toml_number(const std::string& text, const std::string& key) {
  std::smatch m;
  const std::regex re(key + R"( = ([-+0-9.eE]+))");
  if (!std::regex_search(text, m, re)) return std::nan("");
  return std::stod(m[1]);
}

fs::path cone_profile() {
  return shearrev::testing::source_dir() / "calibration" / "ares_g2_cone25mm_0.1rad.toml";
}

class CalibrateCli : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = shearrev::testing::scratch_dir("calibrate_cli"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(CalibrateCli, FitsTheGainFromAnHdf5StandardAndWritesANewProfile) {
  const fs::path data = dir_ / "standard.h5";
  ASSERT_TRUE(shearrev::io::write_any(standard_run(), data));
  const fs::path out = dir_ / "new.toml";
  auto r = run_shearrev({"calibrate", data.string(), "--profile", cone_profile().string(),
                         "--standard-viscosity", "5.0", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_THAT(r.stdout_text, HasSubstr("torque gain"));
  EXPECT_THAT(r.stdout_text, HasSubstr("+-"));
  EXPECT_THAT(r.stdout_text, HasSubstr("residual rms"));
  ASSERT_TRUE(fs::exists(out));
  const std::string text = read_text_file(out);
  // Four legs of ~3700 steady samples with 3e-4 V noise against a 0.084 V signal: the gain's
  // standard error is ~1e-4 relative; 1e-3 (10 standard errors) is a safe bound that still
  // catches any systematic error in the pipeline.
  EXPECT_NEAR(toml_number(text, "gain_N_m_per_V"), kTrueGain, 1e-3 * kTrueGain);
  // The offset's standard error is ~3e-4/sqrt(15000) = 2.5e-6 V; allow 10 of them.
  EXPECT_NEAR(toml_number(text, "offset_V"), kTrueOffset, 2.5e-5);
  EXPECT_EQ(toml_number(text, "version"), 2.0);
  EXPECT_THAT(text, HasSubstr("derived_from = \"shearrev calibrate " + data.string() + " sha256 "));
  EXPECT_THAT(text, HasSubstr("standard 5 Pa s from profile"));
  EXPECT_TRUE(std::regex_search(text, std::regex(R"(valid_from = \d{4}-\d{2}-\d{2}\n)")));
  // The new profile is itself a valid profile for the next run (and keeps "auto" on request).
  const fs::path again = dir_ / "again.toml";
  r = run_shearrev({"calibrate", data.string(), "--profile", out.string(), "--standard-viscosity",
                    "5", "--out", again.string(), "--keep-auto-offset"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const std::string text2 = read_text_file(again);
  EXPECT_THAT(text2, HasSubstr("offset_V = \"auto\""));
  EXPECT_EQ(toml_number(text2, "version"), 3.0);
}

TEST_F(CalibrateCli, ReadsACsvStandardToo) {
  const fs::path data = dir_ / "standard.csv";
  ASSERT_TRUE(shearrev::io::write_any(standard_run(), data));
  const fs::path out = dir_ / "new.toml";
  auto r = run_shearrev({"calibrate", data.string(), "--profile", cone_profile().string(),
                         "--standard-viscosity", "5.0", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_NEAR(toml_number(read_text_file(out), "gain_N_m_per_V"), kTrueGain, 1e-3 * kTrueGain);
}

TEST_F(CalibrateCli, BadInputGivesOneLineAndExitCodeOneWithoutOutput) {
  const fs::path data = dir_ / "standard.h5";
  ASSERT_TRUE(shearrev::io::write_any(standard_run(), data));
  const fs::path out = dir_ / "new.toml";
  const fs::path bad_profile = dir_ / "bad.toml";
  {
    std::string text = read_text_file(cone_profile());
    const std::string gain = "gain_N_m_per_V = 5.0e-4";
    ASSERT_NE(text.find(gain), std::string::npos);
    text.replace(text.find(gain), gain.size(), "gain_N_m_per_V = -5.0e-4");
    std::ofstream(bad_profile) << text;
  }
  struct Case {
    std::vector<std::string> args;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {{"calibrate", (dir_ / "missing.h5").string(), "--profile", cone_profile().string(),
        "--standard-viscosity", "5", "--out", out.string()},
       "missing.h5"},
      {{"calibrate", data.string(), "--profile", bad_profile.string(), "--standard-viscosity", "5",
        "--out", out.string()},
       "channels.torque.gain_N_m_per_V"},
      {{"calibrate", data.string(), "--profile", cone_profile().string(), "--standard-viscosity=-5",
        "--out", out.string()},
       "standard viscosity"},
      {{"calibrate", data.string(), "--profile", cone_profile().string(), "--standard-viscosity",
        "5", "--out", cone_profile().string()},
       "refusing to overwrite"},
      {{"calibrate", data.string(), "--profile", cone_profile().string(), "--standard-viscosity",
        "5", "--out", (dir_ / "no_such_dir" / "x.toml").string()},
       "no_such_dir"},
  };
  for (const Case& c : cases) {
    auto r = run_shearrev(c.args);
    EXPECT_EQ(r.exit_code, 1) << c.expected << ": " << r.stderr_text;
    ASSERT_EQ(r.stderr_lines().size(), 1u) << r.stderr_text;
    EXPECT_THAT(r.stderr_lines()[0], HasSubstr(c.expected));
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST_F(CalibrateCli, AMissingChannelListsTheChannelsInTheFile) {
  shearrev::Dataset d = standard_run();
  d.blocks[0].channels[0].name = "Torque";
  const fs::path data = dir_ / "renamed.h5";
  ASSERT_TRUE(shearrev::io::write_any(d, data));
  auto r = run_shearrev({"calibrate", data.string(), "--profile", cone_profile().string(),
                         "--standard-viscosity", "5", "--out", (dir_ / "new.toml").string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1u) << r.stderr_text;
  EXPECT_THAT(r.stderr_lines()[0], HasSubstr("'torque_V'"));
  EXPECT_THAT(r.stderr_lines()[0], HasSubstr("'Torque'"));
}

}  // namespace
