// End-to-end tests of `shearrev reversal`: a direct-form CSV (time, stress, strain) with the
// exact two-component response of docs/physics.md §7.6 goes in; summary.json (its contract keys),
// eta_rev.csv, calibrated.h5 and rates.csv come out, atomically, with the truth recovered.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "apps/run_command.hpp"
#include "io/readers.hpp"
#include "test_paths.hpp"

namespace shearrev {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using shearrev::testing::read_text_file;
using testing::run_shearrev;

const fs::path kDirectProfile = testing::source_dir() / "calibration" / "direct_stress_strain.toml";

// eta_rev = eta_H + eta_C (1 - exp(-max(0, gamma - 0.2) / 0.7)), eta0 = 1 Pa s, white stress noise
// 0.2 Pa, sharp triangle of `legs` legs of strain 10 at `rate`, 1 kHz, rest 0.5 s either side.
struct CsvSpec {
  double rate = 2.0;
  int legs = 5;
  double eta_H = 10.0;
  double eta_C = 20.0;
  double noise_Pa = 0.2;
  std::string metadata;  // extra "# key: value" lines
  unsigned seed = 1;
  double second_rate = 0.0;  // when > 0: the rate of legs rate_change_leg and later [1/s]
  int rate_change_leg = 0;
};
void write_model_csv(const fs::path& path, const CsvSpec& s) {
  std::ofstream out(path);
  out << s.metadata << "time_s,stress_Pa,strain\n";
  std::mt19937 rng(s.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const auto rate_of = [&s](int k) {
    return s.second_rate > 0.0 && k >= s.rate_change_leg ? s.second_rate : s.rate;
  };
  const double dt = 1e-3, t0 = 0.5, amp = 10.0;
  std::vector<double> start(static_cast<std::size_t>(s.legs) + 1, t0);
  for (int k = 0; k < s.legs; ++k) start[k + 1] = start[k] + amp / rate_of(k);
  const double t_end = start.back();
  const auto n = static_cast<std::size_t>((t_end + 0.5) / dt);
  char line[128];
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * dt;
    double x = 0.0, v = 0.0, gamma = 0.0, dir = 0.0, rate = s.rate;
    if (t > t0 && t < t_end) {
      int k = 0;
      while (k + 1 < s.legs && t >= start[k + 1]) ++k;
      rate = rate_of(k);
      const double w = t - start[k];
      dir = (k % 2 == 0) ? 1.0 : -1.0;
      x = ((k % 2 == 0) ? 0.0 : amp) + dir * rate * w;
      v = dir * rate;
      gamma = rate * w;
    } else if (t >= t_end) {
      x = (s.legs % 2 == 1) ? amp : 0.0;
    }
    const double g = 1.0 - std::exp(-std::max(0.0, gamma - 0.2) / 0.7);
    const double stress = s.eta_H * v + dir * s.eta_C * rate * g + s.noise_Pa * gauss(rng);
    std::snprintf(line, sizeof line, "%.6f,%.6f,%.8f\n", t, stress, x + 1e-6 * gauss(rng));
    out << line;
  }
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) {
    if (!l.empty()) lines.push_back(l);
  }
  return lines;
}
std::set<std::string> keys_of(const json& j) {
  std::set<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.insert(k);
  return keys;
}
bool includes(const std::set<std::string>& have, const std::set<std::string>& want) {
  for (const auto& k : want) {
    if (!have.count(k)) return false;
  }
  return true;
}

class ReversalCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::scratch_dir(std::string("rev_cli_") +
                                ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(ReversalCli, WritesTheContractOutputsAndRecoversTheTruth) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.metadata = "# temperature_C: 21.5\n"});
  const fs::path out = dir_ / "out";
  const auto r = run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile",
                               kDirectProfile.string(), "--eta0", "1.0", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  // One input: a short table on stdout.
  EXPECT_NE(r.stdout_text.find("eta_H"), std::string::npos) << r.stdout_text;
  EXPECT_NE(r.stdout_text.find("all"), std::string::npos) << r.stdout_text;

  const json s = json::parse(read_text_file(out / "run" / "summary.json"));
  EXPECT_TRUE(includes(keys_of(s), {"schema", "inputs", "eta0_Pa_s", "temperature_C", "reversals",
                                    "summary", "warnings", "provenance"}));
  EXPECT_EQ(s["schema"], "shearrev.reversal.v1");
  ASSERT_EQ(s["inputs"].size(), 1u);
  EXPECT_EQ(s["inputs"][0]["path"], (dir_ / "run.csv").string());
  EXPECT_EQ(s["inputs"][0]["sha256"].get<std::string>().size(), 64u);
  EXPECT_DOUBLE_EQ(s["eta0_Pa_s"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(s["temperature_C"].get<double>(), 21.5);  // from the file's metadata
  ASSERT_EQ(s["reversals"].size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    const json& rev = s["reversals"][k];
    EXPECT_TRUE(includes(
        keys_of(rev),
        {"index", "time_s", "shear_rate_1_per_s", "eta_H", "eta_H_stderr", "eta_inf",
         "eta_inf_stderr", "eta_C", "eta_C_stderr", "window_start_strain", "stress_before_Pa"}));
    EXPECT_EQ(rev["index"].get<int>(), static_cast<int>(k + 1));
    // Signed rate of the leg after the reversal: the first leg runs up, so the second down.
    EXPECT_NEAR(rev["shear_rate_1_per_s"].get<double>(), (k % 2 == 0) ? -2.0 : 2.0, 1e-3);
    EXPECT_NEAR(rev["time_s"].get<double>(), 0.5 + 5.0 * static_cast<double>(k + 1), 1e-3);
  }
  const json& sum = s["summary"];
  EXPECT_TRUE(includes(keys_of(sum), {"shear_rate_1_per_s", "n_reversals", "eta_H", "eta_H_stderr",
                                      "eta_inf", "eta_inf_stderr", "eta_C", "eta_C_stderr"}));
  EXPECT_EQ(sum["n_reversals"].get<int>(), 4);
  EXPECT_NEAR(sum["shear_rate_1_per_s"].get<double>(), 2.0, 1e-3);
  // Noise 0.2 Pa / (2 * 1) = 0.1 in eta per sample, 95 samples per window, 4 reversals: the
  // summary error is ~0.005. 1 % of eta_H is 20 of them.
  EXPECT_NEAR(sum["eta_H"].get<double>(), 10.0, 0.1);
  EXPECT_NEAR(sum["eta_inf"].get<double>(), 30.0, 0.1);
  EXPECT_NEAR(sum["eta_C"].get<double>(), 20.0, 0.2);
  EXPECT_TRUE(s["warnings"].is_array());
  EXPECT_TRUE(includes(keys_of(s["provenance"]), {"version", "profile", "options"}));
  EXPECT_EQ(s["provenance"]["profile"], kDirectProfile.string());

  // eta_rev.csv: exact header, both rate signs, bins on the 50-per-decade grid.
  const auto curve = lines_of(read_text_file(out / "run" / "eta_rev.csv"));
  ASSERT_GT(curve.size(), 100u);
  EXPECT_EQ(curve[0], "strain,rate_sign,eta_rev,eta_rev_stderr,count,n_reversals");
  bool positive = false, negative = false;
  for (std::size_t i = 1; i < curve.size(); ++i) {
    positive = positive || curve[i].find(",1,") != std::string::npos;
    negative = negative || curve[i].find(",-1,") != std::string::npos;
  }
  EXPECT_TRUE(positive);
  EXPECT_TRUE(negative);

  // rates.csv: the seed's Fig. 2(a) table, one row.
  const auto rates = lines_of(read_text_file(out / "rates.csv"));
  ASSERT_EQ(rates.size(), 2u);
  EXPECT_EQ(rates[0],
            "input,temperature_C,eta0_Pa_s,shear_rate_1_per_s,n_reversals,eta_inf,eta_inf_stderr,"
            "eta_H,eta_H_stderr,eta_C,eta_C_stderr");
  EXPECT_EQ(rates[1].rfind((dir_ / "run.csv").string() + ",21.5,1,", 0), 0u) << rates[1];

  // calibrated.h5 (compact, the default): stress and strain of the whole trace on the uniform
  // time base of the input (1 kHz), and the mask.
  auto h5 = io::read_hdf5(out / "run" / "calibrated.h5");
  ASSERT_TRUE(h5) << h5.error().message;
  ASSERT_EQ(h5->blocks.size(), 1u);
  const Block& b = h5->blocks[0];
  for (const char* name : {"stress_Pa", "strain", "masked"}) {
    const Channel* c = b.find_channel(name);
    ASSERT_NE(c, nullptr) << name;
    EXPECT_EQ(c->samples.size(), 26000u) << name;  // 0.5 + 5 legs * 5 s + 0.5 s at 1 kHz
    ASSERT_TRUE(c->time_base.has_value()) << name;
    EXPECT_DOUBLE_EQ(c->time_base->dt_s, 1e-3) << name;
  }
  EXPECT_EQ(b.find_channel("time_s"), nullptr);
  EXPECT_EQ(b.find_channel("stress_Pa")->unit, "Pa");
  // No temporary files left behind.
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  }
}

TEST_F(ReversalCli, CalibratedOutputIsFullOrNoneOnRequest) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.legs = 3});
  const auto full =
      run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--calibrated", "full", "--out", (dir_ / "full").string()});
  ASSERT_EQ(full.exit_code, 0) << full.stderr_text;
  auto h5 = io::read_hdf5(dir_ / "full" / "run" / "calibrated.h5");
  ASSERT_TRUE(h5) << h5.error().message;
  ASSERT_NE(h5->blocks.at(0).find_channel("time_s"), nullptr);
  EXPECT_EQ(h5->blocks.at(0).find_channel("time_s")->unit, "s");
  const auto none =
      run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--calibrated", "none", "--out", (dir_ / "none").string()});
  ASSERT_EQ(none.exit_code, 0) << none.stderr_text;
  EXPECT_TRUE(fs::exists(dir_ / "none" / "run" / "summary.json"));
  EXPECT_FALSE(fs::exists(dir_ / "none" / "run" / "calibrated.h5"));
  const auto bad =
      run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--calibrated", "some", "--out", (dir_ / "bad").string()});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_EQ(bad.stderr_lines().size(), 1u) << bad.stderr_text;
  EXPECT_NE(bad.stderr_text.find("'some'"), std::string::npos) << bad.stderr_text;
  EXPECT_FALSE(fs::exists(dir_ / "bad"));
}

TEST_F(ReversalCli, TheCalibratedOutputIsItselfAValidInput) {
  write_model_csv(dir_ / "first.csv", CsvSpec{});
  ASSERT_EQ(run_shearrev({"reversal", (dir_ / "first.csv").string(), "--profile",
                          kDirectProfile.string(), "--eta0", "1", "--out", (dir_ / "a").string()})
                .exit_code,
            0);
  const auto again =
      run_shearrev({"reversal", (dir_ / "a" / "first" / "calibrated.h5").string(), "--profile",
                    kDirectProfile.string(), "--eta0", "1", "--out", (dir_ / "b").string()});
  ASSERT_EQ(again.exit_code, 0) << again.stderr_text;
  const json s1 = json::parse(read_text_file(dir_ / "a" / "first" / "summary.json"));
  const json s2 = json::parse(read_text_file(dir_ / "b" / "calibrated" / "summary.json"));
  // Same samples (the direct profile leaves stress as is and zeroes an already-zero strain).
  EXPECT_NEAR(s1["summary"]["eta_H"].get<double>(), s2["summary"]["eta_H"].get<double>(), 1e-6);
}

TEST_F(ReversalCli, WritesOneRatesRowPerInputAndNoTableForSeveralInputs) {
  write_model_csv(dir_ / "slow.csv", CsvSpec{.rate = 1.0, .legs = 3, .eta_C = 5.0});
  write_model_csv(dir_ / "fast.csv", CsvSpec{.rate = 4.0, .legs = 3, .eta_C = 25.0, .seed = 2});
  const auto r = run_shearrev({"reversal", (dir_ / "slow.csv").string(),
                               (dir_ / "fast.csv").string(), "--profile", kDirectProfile.string(),
                               "--eta0", "1", "--out", (dir_ / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const auto rates = lines_of(read_text_file(dir_ / "out" / "rates.csv"));
  ASSERT_EQ(rates.size(), 3u);
  EXPECT_NE(rates[1].find("slow.csv"), std::string::npos);
  EXPECT_NE(rates[2].find("fast.csv"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir_ / "out" / "slow" / "summary.json"));
  EXPECT_TRUE(fs::exists(dir_ / "out" / "fast" / "calibrated.h5"));
  EXPECT_EQ(r.stdout_text.find("eta_inf  "), std::string::npos);  // no per-reversal table
  const json fast = json::parse(read_text_file(dir_ / "out" / "fast" / "summary.json"));
  EXPECT_NEAR(fast["summary"]["eta_C"].get<double>(), 25.0, 0.3);
}

TEST_F(ReversalCli, TheRateOptionOverridesTheFittedRate) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.legs = 3});
  // Nominal normalisation divides by the given rate ...
  const auto r = run_shearrev(
      {"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(), "--eta0", "1",
       "--rate", "2.05", "--rate-normalisation", "nominal", "--out", (dir_ / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json s = json::parse(read_text_file(dir_ / "out" / "run" / "summary.json"));
  EXPECT_DOUBLE_EQ(s["summary"]["shear_rate_1_per_s"].get<double>(), 2.05);
  EXPECT_DOUBLE_EQ(s["reversals"][0]["shear_rate_1_per_s"].get<double>(), -2.05);
  EXPECT_NEAR(s["summary"]["eta_H"].get<double>(), 10.0 * 2.0 / 2.05, 0.1);
  EXPECT_DOUBLE_EQ(s["provenance"]["options"]["nominal_rate_1_per_s"].get<double>(), 2.05);
  EXPECT_EQ(s["provenance"]["rate_normalisation"], "nominal");
  // ... the default, measured normalisation by the motor's own rate (2 /s here).
  const auto m =
      run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--rate", "2.05", "--out", (dir_ / "measured").string()});
  ASSERT_EQ(m.exit_code, 0) << m.stderr_text;
  const json ms = json::parse(read_text_file(dir_ / "measured" / "run" / "summary.json"));
  EXPECT_NEAR(ms["summary"]["eta_H"].get<double>(), 10.0, 0.05);
  EXPECT_EQ(ms["provenance"]["rate_normalisation"], "measured");
}

TEST_F(ReversalCli, SaysWhatItCorrectedAndGivesBothPartsOfEveryError) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.legs = 4});
  const auto r =
      run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--out", (dir_ / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json s = json::parse(read_text_file(dir_ / "out" / "run" / "summary.json"));
  // The bundled direct profile states time_constant_s = 0: nothing to correct, no warning.
  EXPECT_EQ(s["provenance"]["transducer_time_constant_s"].get<double>(), 0.0);
  EXPECT_FALSE(s["provenance"]["lag_correction_applied"].get<bool>());
  EXPECT_EQ(s["provenance"]["stress_offset_model"], "constant");
  EXPECT_EQ(r.stderr_text.find("time_constant_s"), std::string::npos) << r.stderr_text;
  for (const char* part : {"eta_H", "eta_inf", "eta_C"}) {
    const std::string name = part;
    const json& sum = s["summary"];
    const double total = sum[name + "_stderr"].get<double>();
    const double stat = sum[name + "_stderr_statistical"].get<double>();
    const double sys = sum[name + "_stderr_systematic"].get<double>();
    EXPECT_NEAR(total, std::hypot(stat, sys), 1e-12 * total) << name;
    for (const json& rev : s["reversals"]) {
      EXPECT_TRUE(rev.contains(name + "_stderr_statistical"));
      EXPECT_TRUE(rev.contains(name + "_stderr_systematic"));
    }
  }
  for (const json& rev : s["reversals"]) {
    EXPECT_TRUE(rev["used"].get<bool>());
    EXPECT_TRUE(rev["stress_offset_Pa"].is_number());
  }
  ASSERT_EQ(s["summary"]["by_rate"].size(), 1u);
  EXPECT_EQ(s["summary"]["by_rate"][0]["eta_H"], s["summary"]["eta_H"]);
  // --no-lag-correction is recorded.
  const auto off =
      run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--no-lag-correction", "--out", (dir_ / "off").string()});
  ASSERT_EQ(off.exit_code, 0) << off.stderr_text;
  const json so = json::parse(read_text_file(dir_ / "off" / "run" / "summary.json"));
  EXPECT_FALSE(so["provenance"]["options"]["lag_correction"].get<bool>());
  // --no-offset-removal keeps the stress as calibrated: no model subtracted, its mean reported.
  const auto kept =
      run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--no-offset-removal", "--out", (dir_ / "kept").string()});
  ASSERT_EQ(kept.exit_code, 0) << kept.stderr_text;
  const json sk = json::parse(read_text_file(dir_ / "kept" / "run" / "summary.json"));
  EXPECT_FALSE(sk["provenance"]["options"]["remove_stress_offset"].get<bool>());
  EXPECT_EQ(sk["provenance"]["stress_offset_model"], "none");
  for (const json& rev : sk["reversals"]) EXPECT_EQ(rev["stress_offset_Pa"].get<double>(), 0.0);
}

TEST_F(ReversalCli, WarnsWhenTheProfileGivesNoTransducerTimeConstant) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.legs = 3});
  std::ofstream(dir_ / "profile.toml") << "[instrument]\nname = \"no lag given\"\n"
                                          "valid_from = 2015-01-01\n\n[channels.stress]\n"
                                          "column = \"stress_Pa\"\n\n[channels.strain]\n"
                                          "column = \"strain\"\n\n[channels.time]\n"
                                          "column = \"time_s\"\n";
  const auto r = run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile",
                               (dir_ / "profile.toml").string(), "--eta0", "1", "--out",
                               (dir_ / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("no time_constant_s"), std::string::npos) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("no transducer-lag correction or mask"), std::string::npos);
}

TEST_F(ReversalCli, AnUnknownRateNormalisationIsAOneLineError) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.legs = 3});
  const auto r = run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile",
                               kDirectProfile.string(), "--eta0", "1", "--rate-normalisation",
                               "local", "--out", (dir_ / "out").string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1u) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("'local'"), std::string::npos) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("'measured'"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

TEST_F(ReversalCli, AcrossReversalErrorsSpreadIsRecordedAndAnUnknownValueIsAOneLineError) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.legs = 5});
  auto r = run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile",
                         kDirectProfile.string(), "--eta0", "1", "--across-reversal-errors",
                         "spread", "--out", (dir_ / "spread").string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json s = json::parse(read_text_file(dir_ / "spread" / "run" / "summary.json"));
  EXPECT_EQ(s["provenance"]["options"]["across_reversal_errors"], "spread");
  // Each reversal's statistical error is the group's scatter: sqrt(n) x the summary's.
  const double n = s["summary"]["n_reversals"].get<double>();
  for (const auto& rec : s["reversals"]) {
    EXPECT_NEAR(rec["eta_H_stderr_statistical"].get<double>(),
                std::sqrt(n) * s["summary"]["eta_H_stderr_statistical"].get<double>(), 1e-9);
  }
  r = run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--across-reversal-errors", "pooled", "--out",
                    (dir_ / "out").string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1u) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("'pooled'"), std::string::npos) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("'spread_or_pooled'"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

TEST_F(ReversalCli, OneReversalGivesNullSummaryErrorsAndEmptyCells) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.legs = 2});
  const auto r =
      run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--out", (dir_ / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json s = json::parse(read_text_file(dir_ / "out" / "run" / "summary.json"));
  for (const char* key : {"eta_H_stderr", "eta_inf_stderr", "eta_C_stderr"}) {
    EXPECT_TRUE(s["summary"][key].is_null()) << key;
  }
  EXPECT_TRUE(s["reversals"][0]["eta_H_stderr"].is_number());
  const auto rows = lines_of(read_text_file(dir_ / "out" / "rates.csv"));
  ASSERT_EQ(rows.size(), 2u);
  // ...,eta_inf,eta_inf_stderr,eta_H,eta_H_stderr,eta_C,eta_C_stderr: the errors are empty.
  EXPECT_NE(rows[1].find(",,"), std::string::npos) << rows[1];
  EXPECT_EQ(rows[1].back(), ',') << rows[1];
}

TEST_F(ReversalCli, TwoRatesInOneFileGiveOneSummaryAndOneRatesRowEach) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.legs = 7, .second_rate = 4.0, .rate_change_leg = 4});
  const auto r =
      run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--out", (dir_ / "out").string()});
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const json s = json::parse(read_text_file(dir_ / "out" / "run" / "summary.json"));
  ASSERT_EQ(s["summary"]["by_rate"].size(), 2u);
  EXPECT_NEAR(s["summary"]["by_rate"][0]["shear_rate_1_per_s"].get<double>(), 2.0, 0.01);
  EXPECT_NEAR(s["summary"]["by_rate"][1]["shear_rate_1_per_s"].get<double>(), 4.0, 0.02);
  EXPECT_TRUE(s["summary"]["eta_H"].is_null());
  for (const json& g : s["summary"]["by_rate"]) {
    EXPECT_NEAR(g["eta_H"].get<double>(), 10.0, 0.1);
    EXPECT_EQ(g["n_reversals"].get<int>(), 3);
  }
  const auto rows = lines_of(read_text_file(dir_ / "out" / "rates.csv"));
  EXPECT_EQ(rows.size(), 3u);
}

TEST_F(ReversalCli, FailsCleanlyWithoutEta0AndWritesNothing) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.legs = 3});
  const auto r = run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile",
                               kDirectProfile.string(), "--out", (dir_ / "out").string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1u) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("run.csv"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

TEST_F(ReversalCli, AnOutputPathThatIsAFileIsAOneLineErrorAndNothingIsWritten) {
  write_model_csv(dir_ / "run.csv", CsvSpec{.legs = 3});
  std::ofstream(dir_ / "taken") << "not a directory";
  const auto r =
      run_shearrev({"reversal", (dir_ / "run.csv").string(), "--profile", kDirectProfile.string(),
                    "--eta0", "1", "--out", (dir_ / "taken").string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1u) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("taken"), std::string::npos);
  EXPECT_EQ(read_text_file(dir_ / "taken"), "not a directory");
}

TEST_F(ReversalCli, InputsWithTheSameNameAreRefusedBeforeAnythingIsWritten) {
  fs::create_directories(dir_ / "a");
  fs::create_directories(dir_ / "b");
  write_model_csv(dir_ / "a" / "run.csv", CsvSpec{.legs = 3});
  write_model_csv(dir_ / "b" / "run.csv", CsvSpec{.legs = 3});
  const auto r = run_shearrev(
      {"reversal", (dir_ / "a" / "run.csv").string(), (dir_ / "b" / "run.csv").string(),
       "--profile", kDirectProfile.string(), "--eta0", "1", "--out", (dir_ / "out").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.stderr_text.find("share the name"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

TEST_F(ReversalCli, AFailingSecondInputLeavesNoOutputOfTheFirst) {
  write_model_csv(dir_ / "good.csv", CsvSpec{.legs = 3});
  write_model_csv(dir_ / "oneleg.csv", CsvSpec{.legs = 1});
  const auto r = run_shearrev({"reversal", (dir_ / "good.csv").string(),
                               (dir_ / "oneleg.csv").string(), "--profile", kDirectProfile.string(),
                               "--eta0", "1", "--out", (dir_ / "out").string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.stderr_lines().size(), 1u) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("oneleg.csv"), std::string::npos);
  EXPECT_NE(r.stderr_text.find("no reversal found"), std::string::npos) << r.stderr_text;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

}  // namespace
}  // namespace shearrev
