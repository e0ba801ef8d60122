// End-to-end tests of `shearrev compare`: a synthetic experiment (`shearrev synth` then
// `shearrev reversal`) against a tiny reversal simulation (tests/fixtures/sweep/
// tiny_reversal.toml, 40 particles), read off the same way; the comparison.json/.csv contract,
// and bad input (one line, exit 1, nothing written).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using testing::run_shearrev;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class Compare : public ::testing::Test {
 protected:
  /// Built once for the suite: EXP (reversal result) and SIM (simulate output).
  static void SetUpTestSuite() {
    dir_ = new fs::path(testing::scratch_dir("compare"));
    const fs::path profile = testing::source_dir() / "calibration" / "ares_g2_cone25mm_0.1rad.toml";
    // eta0 0.05 Pa s at 1/s: stress ~0.45 Pa, the simulation's ~0.44 F_CL/a^2 at sigma0 ~1 Pa.
    auto r = run_shearrev({"synth", "reversal", "--profile", profile.string(), "--out",
                           (*dir_ / "exp.csv").string(), "--truth", (*dir_ / "truth.json").string(),
                           "--rate", "1", "--legs", "3", "--eta0", "0.05", "--eta-h", "8",
                           "--eta-c", "1"});
    ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
    r = run_shearrev({"reversal", (*dir_ / "exp.csv").string(), "--profile", profile.string(),
                      "--eta0", "0.05", "--out", (*dir_ / "exp").string()});
    ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
    r = run_shearrev({"simulate",
                      (testing::fixtures_dir() / "sweep" / "tiny_reversal.toml").string(), "--out",
                      (*dir_ / "sim").string(), "--no-progress"});
    ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  }
  static void TearDownTestSuite() { delete dir_; }
  static fs::path* dir_;
};
fs::path* Compare::dir_ = nullptr;

TEST_F(Compare, ReadsOffBothSidesAlikeAndWritesTheContract) {
  const fs::path out = *dir_ / "out";
  auto r = run_shearrev({"compare", (*dir_ / "exp").string(), (*dir_ / "sim").string(), "--out",
                         out.string(), "--critical-load-N", "0.5e-12"});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  std::istringstream csv(slurp(out / "comparison.csv"));
  std::string header, row;
  std::getline(csv, header);
  EXPECT_EQ(header,
            "shear_rate_1_per_s,stress_Pa,stress_reduced,exp_eta_H,exp_eta_H_stderr,exp_eta_inf,"
            "exp_eta_inf_stderr,exp_eta_C,exp_eta_C_stderr,sim_eta_H,sim_eta_H_stderr,"
            "sim_eta_inf,sim_eta_inf_stderr,sim_eta_C,sim_eta_C_stderr,diff_eta_H,"
            "diff_eta_H_stderr,diff_eta_inf,diff_eta_inf_stderr,diff_eta_C,diff_eta_C_stderr");
  ASSERT_TRUE(std::getline(csv, row));
  const json c = json::parse(slurp(out / "comparison.json"));
  EXPECT_EQ(c["schema"], "shearrev.comparison.v1");
  for (const char* k : {"tool_version", "experiment", "simulation", "stress_scale", "rates",
                        "warnings", "provenance"}) {
    EXPECT_TRUE(c.contains(k)) << k;
  }
  const json& s = c["stress_scale"];
  EXPECT_EQ(s["source"], "given");
  // sigma0 = F_CL / a^2 with the simulation's a = 0.7 um (fixture), to rounding.
  EXPECT_NEAR(s["sigma0_Pa"].get<double>(), 0.5e-12 / (0.7e-6 * 0.7e-6), 1e-9);
  ASSERT_EQ(c["rates"].size(), 1U);
  const json& rate = c["rates"][0];
  for (const char* side : {"experiment", "simulation", "difference"}) {
    for (const char* k :
         {"eta_H", "eta_H_stderr", "eta_inf", "eta_inf_stderr", "eta_C", "eta_C_stderr"}) {
      EXPECT_TRUE(rate[side].contains(k)) << side << "." << k;
    }
  }
  // The experiment's read-off recovers the synthetic truth eta_H = 8 (its own tests bound the
  // bias; 5 % here only checks the right number landed in the right field).
  EXPECT_NEAR(rate["experiment"]["eta_H"].get<double>(), 8.0, 0.4);
  EXPECT_GT(rate["simulation"]["eta_inf"].get<double>(), 1.0);
  // Differences are simulation - experiment, stderrs added in quadrature.
  const double d =
      rate["simulation"]["eta_inf"].get<double>() - rate["experiment"]["eta_inf"].get<double>();
  EXPECT_DOUBLE_EQ(rate["difference"]["eta_inf"].get<double>(), d);
  EXPECT_DOUBLE_EQ(rate["stress_reduced"].get<double>(),
                   rate["stress_Pa"].get<double>() / s["sigma0_Pa"].get<double>());
  for (const char* f : {"eta_rev_experiment.csv", "eta_rev_simulation.csv"}) {
    const std::string text = slurp(out / f);
    EXPECT_EQ(text.substr(0, text.find('\n')),
              "strain,rate_sign,eta_rev,eta_rev_stderr,shear_rate_1_per_s")
        << f;
    EXPECT_GT(std::count(text.begin(), text.end(), '\n'), 10) << f;
  }
}

TEST_F(Compare, BadInputIsOneLineExitOneAndNothingWritten) {
  const fs::path out = *dir_ / "bad_out";
  // Not a reversal result: says which file is missing.
  auto r = run_shearrev({"compare", (*dir_ / "sim").string(), (*dir_ / "sim").string(), "--out",
                         out.string(), "--critical-load-N", "0.5e-12"});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("rates.csv missing"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(out));
  // An older schema version is named.
  fs::copy(*dir_ / "exp", *dir_ / "exp_old", fs::copy_options::recursive);
  const fs::path summary = *dir_ / "exp_old" / "exp" / "summary.json";
  json j = json::parse(slurp(summary));
  j["schema"] = "shearrev.reversal.v0";
  std::ofstream(summary) << j.dump();
  r = run_shearrev({"compare", (*dir_ / "exp_old").string(), (*dir_ / "sim").string(), "--out",
                    out.string(), "--critical-load-N", "0.5e-12"});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("schema 'shearrev.reversal.v0'"), std::string::npos)
      << r.stderr_text;
  EXPECT_FALSE(fs::exists(out));
  // A simulation directory without its virtual DAQ file.
  fs::create_directories(*dir_ / "sim_nodaq");
  fs::copy_file(*dir_ / "sim" / "summary.json", *dir_ / "sim_nodaq" / "summary.json");
  r = run_shearrev({"compare", (*dir_ / "exp").string(), (*dir_ / "sim_nodaq").string(), "--out",
                    out.string(), "--critical-load-N", "0.5e-12"});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("virtual_daq.csv missing"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace shearrev
