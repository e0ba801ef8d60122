// End-to-end tests of `shearrev compare`: a synthetic experiment (`shearrev synth` then
// `shearrev reversal`) against a tiny reversal simulation (tests/fixtures/sweep/
// tiny_reversal.toml, 40 particles), read off the same way; the comparison.json/.csv contract,
// and bad input (one line, exit 1, nothing written); and a FITTED sigma0 recovered from a
// simulated sweep with a known response (CompareFittedSigma0, below).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using shearrev::testing::read_text_file;
using testing::run_shearrev;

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
  std::istringstream csv(read_text_file(out / "comparison.csv"));
  std::string header, row;
  std::getline(csv, header);
  EXPECT_EQ(header,
            "shear_rate_1_per_s,stress_Pa,stress_reduced,exp_eta_H,exp_eta_H_stderr,exp_eta_inf,"
            "exp_eta_inf_stderr,exp_eta_C,exp_eta_C_stderr,sim_eta_H,sim_eta_H_stderr,"
            "sim_eta_inf,sim_eta_inf_stderr,sim_eta_C,sim_eta_C_stderr,diff_eta_H,"
            "diff_eta_H_stderr,diff_eta_inf,diff_eta_inf_stderr,diff_eta_C,diff_eta_C_stderr");
  ASSERT_TRUE(std::getline(csv, row));
  const json c = json::parse(read_text_file(out / "comparison.json"));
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
  // The simulated side is read exactly as the simulator read its own trace (one function,
  // lib/reversal/simulated_trace; virtual_daq.csv holds 17 digits): the same numbers as the
  // simulation's summary.json, to round-off.
  const json sim = json::parse(read_text_file(*dir_ / "sim" / "summary.json"));
  const json& own = sim["reversal"]["readoff"];
  for (const char* k : {"eta_H", "eta_inf", "eta_C", "eta_H_stderr"}) {
    const double v = own[k].get<double>();
    EXPECT_NEAR(rate["simulation"][k].get<double>(), v, 1e-12 * std::abs(v)) << k;
  }
  // Differences are simulation - experiment, stderrs added in quadrature.
  const double d =
      rate["simulation"]["eta_inf"].get<double>() - rate["experiment"]["eta_inf"].get<double>();
  EXPECT_DOUBLE_EQ(rate["difference"]["eta_inf"].get<double>(), d);
  EXPECT_DOUBLE_EQ(rate["stress_reduced"].get<double>(),
                   rate["stress_Pa"].get<double>() / s["sigma0_Pa"].get<double>());
  for (const char* f : {"eta_rev_experiment.csv", "eta_rev_simulation.csv"}) {
    const std::string text = read_text_file(out / f);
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
  json j = json::parse(read_text_file(summary));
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

// --- a fitted sigma0 (no --critical-load-N) against a known truth ------------------------------
//
// The simulation side is a `shearrev sweep`-like directory written here: five runs at reduced
// rates 0.1 * 2^k whose virtual_daq.csv traces follow a known reversal response, the law of
// lib/reversal/synthetic (eta_rev(gamma) = eta_H + eta_C (1 - exp(-(gamma - 0.2) / 0.7)) past
// gamma = 0.2, legs of strain 5), sampled as `shearrev simulate` samples (every 0.05 of strain
// plus 10 log-spaced outputs per decade from 1e-4 after each reversal), noise-free. eta_H = 8 at
// every rate and eta_inf = 9 * 1.5^k (shear thickening, d ln eta / d ln sigma ~ 0.37, so the
// stress scale is well determined). SI scales: eta0 0.02 Pa s, a = 1 um, F_CL = 1 pN.
//
// The experiment is `shearrev synth reversal` + `shearrev reversal` at the three middle runs'
// states with sigma0 = 40 Pa: stress = 40 Pa x the run's reduced stress eta_inf r / (6 pi), i.e.
// rate = 40 r / (6 pi eta0) with eta0 = 0.5 Pa s, the same eta_H and eta_C and the same law,
// and torque noise so that the read-off's standard errors are real.
constexpr double kSimEta0 = 0.02, kSimRadius = 1e-6, kSimForce = 1e-12;
constexpr double kLeg = 5.0, kDelay = 0.2, kRecovery = 0.7, kEtaH = 8.0;
constexpr double kTrueSigma0 = 40.0, kExpEta0 = 0.5;

double recovered(double gamma) {
  return gamma <= kDelay ? 0.0 : -std::expm1(-(gamma - kDelay) / kRecovery);
}
double sim_rate(int k) { return 0.1 * std::pow(2.0, k); }
double sim_eta_inf(int k) { return 9.0 * std::pow(1.5, k); }
double sim_eta_C(int k) { return (sim_eta_inf(k) - kEtaH) / recovered(kLeg); }

/// One run directory as `shearrev simulate` leaves it (the files compare reads).
void write_simulated_run(const fs::path& dir, int k) {
  fs::create_directories(dir);
  const double rate_unit =
      kSimForce / (6.0 * std::numbers::pi * kSimEta0 * kSimRadius * kSimRadius);
  const double rate = sim_rate(k) * rate_unit;  // [1/s]
  std::vector<double> since;                    // strain since the start of a leg
  for (int j = 1; j <= static_cast<int>(std::lround(kLeg / 0.05)); ++j) since.push_back(0.05 * j);
  for (int j = 0;; ++j) {
    const double g = 1e-4 * std::pow(10.0, j / 10.0);
    if (g >= kLeg) break;
    since.push_back(g);
  }
  std::sort(since.begin(), since.end());
  // One output where a log-spaced strain meets a regular one (1e-4 * 10^3 and 2 * 0.05).
  since.erase(std::unique(since.begin(), since.end(),
                          [](double a, double b) { return std::abs(a - b) <= 1e-9 * b; }),
              since.end());
  std::string csv = "time_s [s],strain,stress_Pa [Pa]\n";
  for (int leg = 0; leg < 3; ++leg) {
    const double sign = leg % 2 == 0 ? 1.0 : -1.0;
    for (double g : since) {
      const double eta = kEtaH + sim_eta_C(k) * recovered(g);
      csv += fmt::format("{:.12g},{:.12g},{:.12g}\n", (leg * kLeg + g) / rate,
                         sign > 0 ? g : kLeg - g, sign * eta * kSimEta0 * rate);
    }
  }
  std::ofstream(dir / "virtual_daq.csv") << csv;
  const json summary = {
      {"schema", "shearrev.simulation.v1"},
      {"virtual_daq",
       {{"path", "virtual_daq.csv"},
        {"eta0_Pa_s", kSimEta0},
        {"radius_m", kSimRadius},
        {"critical_load_N", kSimForce},
        {"rate_unit_per_s", rate_unit},
        {"stress_unit_Pa", kSimForce / (kSimRadius * kSimRadius)}}},
      {"provenance", {{"options", {{"shear_rate", sim_rate(k)}, {"output_interval", 0.05}}}}},
      {"warnings", json::array()}};
  std::ofstream(dir / "summary.json") << summary.dump(2);
}

/// A sweep output of the runs `ks` (sweep.json lists them as finished).
fs::path write_simulated_sweep(const fs::path& dir, const std::vector<int>& ks) {
  json runs = json::array();
  for (int k : ks) {
    const std::string run = fmt::format("runs/shear_rate={}", sim_rate(k));
    write_simulated_run(dir / run, k);
    runs.push_back({{"dir", run}, {"status", "ok"}});
  }
  std::ofstream(dir / "sweep.json")
      << json{{"schema", "shearrev.sweep.v1"}, {"runs", runs}}.dump(2);
  return dir;
}

class CompareFittedSigma0 : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(testing::scratch_dir("compare_fitted"));
    write_simulated_sweep(*dir_ / "sim", {0, 1, 2, 3, 4});
    const std::string profile =
        (testing::source_dir() / "calibration" / "ares_g2_cone25mm_0.1rad.toml").string();
    std::vector<std::string> reversal = {"reversal"};
    for (int k = 1; k <= 3; ++k) {
      const double rate = kTrueSigma0 * sim_rate(k) / (6.0 * std::numbers::pi * kExpEta0);
      const fs::path file = *dir_ / fmt::format("exp_{}.csv", k);
      auto r = run_shearrev({"synth",
                             "reversal",
                             "--profile",
                             profile,
                             "--out",
                             file.string(),
                             "--truth",
                             (*dir_ / fmt::format("truth_{}.json", k)).string(),
                             "--rate",
                             fmt::format("{:.17g}", rate),
                             "--legs",
                             "5",
                             "--amplitude",
                             "5",
                             "--sample-rate",
                             "1000",
                             "--eta0",
                             fmt::format("{}", kExpEta0),
                             "--eta-h",
                             fmt::format("{}", kEtaH),
                             "--eta-c",
                             fmt::format("{:.17g}", sim_eta_C(k)),
                             "--no-adc",
                             "--torque-noise-V",
                             "0.002",
                             "--strain-noise-V",
                             "0",
                             "--seed",
                             std::to_string(k)});
      ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
      reversal.push_back(file.string());
    }
    reversal.insert(reversal.end(), {"--profile", profile, "--eta0", fmt::format("{}", kExpEta0),
                                     "--out", (*dir_ / "exp").string()});
    auto r = run_shearrev(reversal);
    ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path* dir_;
};
fs::path* CompareFittedSigma0::dir_ = nullptr;

TEST_F(CompareFittedSigma0, RecoversTheTrueSigma0AndCriticalLoadAndPairsTheComponents) {
  const fs::path out = *dir_ / "out";
  auto r = run_shearrev(
      {"compare", (*dir_ / "exp").string(), (*dir_ / "sim").string(), "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json c = json::parse(read_text_file(out / "comparison.json"));
  const json& s = c["stress_scale"];
  EXPECT_EQ(s["source"], "fitted");
  const double sigma0 = s["sigma0_Pa"].get<double>(), se = s["sigma0_Pa_stderr"].get<double>();
  // Both read-offs see the same law through the same windows (the experiment's ideal window
  // values and the simulated read-off agree to 1e-4 relative), so what is left is the
  // experiment's noise, which the fit's standard error carries: 4 stderr (a correct fit fails
  // with probability < 1e-4). The stderr itself must be a real, small number (< 1 %).
  EXPECT_GT(se, 0.0);
  EXPECT_LT(se, 0.01 * kTrueSigma0);
  EXPECT_LT(std::abs(sigma0 - kTrueSigma0), 4.0 * se) << sigma0 << " +- " << se;
  // F_CL = sigma0 a^2 with the simulation's radius (no --radius-m given).
  EXPECT_DOUBLE_EQ(s["radius_m"].get<double>(), kSimRadius);
  EXPECT_NEAR(s["critical_load_N"].get<double>(), sigma0 * kSimRadius * kSimRadius,
              1e-12 * sigma0 * kSimRadius * kSimRadius);
  EXPECT_LT(std::abs(s["critical_load_N"].get<double>() - kTrueSigma0 * kSimRadius * kSimRadius),
            4.0 * se * kSimRadius * kSimRadius);

  // Each experimental rate is paired with the run it was made from; the outer two runs with none.
  ASSERT_EQ(c["rates"].size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const int k = static_cast<int>(i) + 1;
    const json& rate = c["rates"][i];
    EXPECT_EQ(fs::path(rate["simulation_run"].get<std::string>()).filename().string(),
              fmt::format("shear_rate={}", sim_rate(k)));
    // Reduced stresses of the pair agree as well as sigma0 is known (4 stderr, relative).
    EXPECT_NEAR(
        rate["stress_reduced"].get<double>() / rate["simulation_stress_reduced"].get<double>(), 1.0,
        4.0 * se / sigma0 + 0.002)
        << "the experiment's eta_inf read-off noise moves its stress by ~0.1 %";
    // The components of both sides agree within 4 of the difference's stderr (the simulated
    // side is noise-free, so that is the experiment's read-off error), and both are the truth.
    for (const char* q : {"eta_H", "eta_inf", "eta_C"}) {
      const double d = rate["difference"][q].get<double>();
      const double d_se = rate["difference"][std::string(q) + "_stderr"].get<double>();
      EXPECT_GT(d_se, 0.0) << q;
      EXPECT_LT(std::abs(d), 4.0 * d_se) << q << " at run " << k;
    }
    EXPECT_NEAR(rate["simulation"]["eta_H"].get<double>(), kEtaH, 1e-6);
    // The simulated steady read-off is the window mean of the law: eta_inf(5) less 3e-4.
    EXPECT_NEAR(rate["simulation"]["eta_inf"].get<double>() / sim_eta_inf(k), 1.0, 1e-3);
  }
  const auto warnings = c["warnings"].get<std::vector<std::string>>();
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find("shear_rate=0.1 "), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[1].find("shear_rate=1.6 "), std::string::npos) << warnings[1];
  std::istringstream csv(read_text_file(out / "comparison.csv"));
  EXPECT_EQ(std::count(std::istreambuf_iterator<char>(csv), std::istreambuf_iterator<char>(), '\n'),
            4);
}

TEST_F(CompareFittedSigma0, NeedsThreeSimulatedRatesToFitSigma0) {
  const fs::path sim = write_simulated_sweep(*dir_ / "sim_two", {1, 2});
  const fs::path out = *dir_ / "out_two";
  auto r = run_shearrev({"compare", (*dir_ / "exp").string(), sim.string(), "--out", out.string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1U) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("need >= 3"), std::string::npos) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("--critical-load-N"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace shearrev
