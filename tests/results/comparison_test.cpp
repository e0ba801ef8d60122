// `compare`'s pairing of experiment and simulation and its files (lib/results/comparison):
// nearest in ln(reduced stress) within the tolerance, differences with errors in quadrature
// (checked against numbers worked by hand), the CSV header of the contract, the JSON round trip
// and one-line errors.
#include "results/comparison.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace shearrev::results {
namespace {

ReadoffPoint point(std::string path, double stress_Pa, double stress_reduced, double eta_H,
                   double eta_H_stderr) {
  ReadoffPoint p;
  p.path = std::move(path);
  p.rate_1_per_s = 1.0;
  p.stress_Pa = stress_Pa;
  p.stress_reduced = stress_reduced;
  p.eta_H = eta_H;
  p.eta_H_stderr = eta_H_stderr;
  p.eta_inf = 2.0 * eta_H;
  p.eta_inf_stderr = 1.0;
  p.eta_C = eta_H;
  p.eta_C_stderr = 0.0;
  return p;
}

TEST(PairByReducedStress, PairsTheNearestInLnWithinTheFactorAndAddsErrorsInQuadrature) {
  // sigma0 = 2 Pa: the experiment sits at reduced 0.5, 1 and 5.
  const std::vector<ReadoffPoint> exp = {point("e1", 1.0, 0, 10.0, 3.0),
                                         point("e2", 2.0, 0, 20.0, 1.0),
                                         point("e3", 10.0, 0, 30.0, 1.0)};
  const std::vector<ReadoffPoint> sim = {point("s1", 0, 0.45, 14.0, 4.0),
                                         point("s2", 0, 1.2, 18.0, 0.0),
                                         point("s3", 0, 3.0, 25.0, 1.0)};
  const Pairing p = pair_by_reduced_stress(exp, sim, 2.0, 1.5);
  ASSERT_EQ(p.rates.size(), 2U);
  EXPECT_EQ(p.rates[0].experiment.path, "e1");
  EXPECT_EQ(p.rates[0].simulation.path, "s1");  // 0.5 / 0.45 = 1.11 < 1.5
  EXPECT_DOUBLE_EQ(p.rates[0].stress_reduced, 0.5);
  EXPECT_DOUBLE_EQ(p.rates[0].difference.eta_H, 4.0);         // 14 - 10
  EXPECT_DOUBLE_EQ(p.rates[0].difference.eta_H_stderr, 5.0);  // sqrt(3^2 + 4^2)
  EXPECT_DOUBLE_EQ(p.rates[0].difference.eta_inf, 8.0);
  EXPECT_DOUBLE_EQ(p.rates[0].difference.eta_inf_stderr, std::sqrt(2.0));
  EXPECT_EQ(p.rates[1].simulation.path, "s2");  // 1.2 / 1 = 1.2 < 1.5
  EXPECT_DOUBLE_EQ(p.rates[1].difference.eta_H, -2.0);
  // e3 at 5 is a factor 1.67 from s3 at 3: not compared; s3 matched nothing.
  ASSERT_EQ(p.warnings.size(), 2U);
  EXPECT_NE(p.warnings[0].find("experiment e3"), std::string::npos) << p.warnings[0];
  EXPECT_NE(p.warnings[1].find("simulated run s3"), std::string::npos) << p.warnings[1];
  // A wider tolerance takes e3 too.
  EXPECT_EQ(pair_by_reduced_stress(exp, sim, 2.0, 1.7).rates.size(), 3U);
}

Comparison example() {
  Comparison c;
  c.experiment_path = "exp";
  c.experiment_inputs = {"exp/a.csv"};
  c.simulation_path = "sim";
  c.simulation_runs = {"sim/runs/x"};
  c.stress_scale = StressScale{.sigma0_Pa = 2.0,
                               .sigma0_Pa_stderr = 0.1,
                               .critical_load_N = std::nan(""),
                               .radius_m = 1e-6,
                               .source = "fitted"};
  MatchedRate m;
  m.experiment = point("exp/a", 1.0, 0, 10.0, 3.0);
  m.simulation = point("sim/runs/x", 0, 0.45, 14.0, 4.0);
  m.stress_reduced = 0.5;
  m.difference = Difference::of(m.simulation, m.experiment);
  c.rates = {m};
  c.warnings = {"w"};
  c.match_tolerance = 1.5;
  c.reversal_options = {{"steady_fraction", 0.1}};
  c.tool_version = "0.0";
  return c;
}

TEST(ComparisonFiles, TheCsvHeaderIsTheContractAndRowsFollowIt) {
  EXPECT_EQ(comparison_csv_header(),
            "shear_rate_1_per_s,stress_Pa,stress_reduced,exp_eta_H,exp_eta_H_stderr,exp_eta_inf,"
            "exp_eta_inf_stderr,exp_eta_C,exp_eta_C_stderr,sim_eta_H,sim_eta_H_stderr,"
            "sim_eta_inf,sim_eta_inf_stderr,sim_eta_C,sim_eta_C_stderr,diff_eta_H,"
            "diff_eta_H_stderr,diff_eta_inf,diff_eta_inf_stderr,diff_eta_C,diff_eta_C_stderr\n");
  const std::string csv = comparison_csv(example());
  EXPECT_EQ(csv.substr(comparison_csv_header().size()),
            "1,1,0.5,10,3,20,1,10,0,14,4,28,1,14,0,4,5,8,1.414213562,4,0\n");
}

TEST(ComparisonFiles, TheJsonReadsBackWhatWasWritten) {
  const Comparison c = example();
  const nlohmann::json j = comparison_json(c);
  EXPECT_EQ(j["schema"], "shearrev.comparison.v1");
  EXPECT_TRUE(j["stress_scale"]["critical_load_N"].is_null());
  EXPECT_EQ(j["rates"][0]["difference"]["eta_H_stderr"], 5.0);
  EXPECT_EQ(j["provenance"]["match"]["tolerance_factor"], 1.5);
  auto back = parse_comparison(j, "comparison.json");
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->rates.size(), 1U);
  EXPECT_EQ(back->rates[0].simulation.path, "sim/runs/x");
  EXPECT_EQ(back->rates[0].simulation.eta_H, 14.0);
  EXPECT_EQ(back->rates[0].difference.eta_H_stderr, 5.0);
  EXPECT_TRUE(std::isnan(back->stress_scale.critical_load_N));
  EXPECT_EQ(back->stress_scale.source, "fitted");
  EXPECT_EQ(back->warnings, c.warnings);
  EXPECT_EQ(back->reversal_options, c.reversal_options);
  // What was read back writes the same rows.
  EXPECT_EQ(comparison_csv(*back), comparison_csv(c));
}

TEST(ComparisonFiles, AWrongTypeIsAOneLineErrorNamingTheFileAndTheKey) {
  nlohmann::json j = comparison_json(example());
  j["rates"][0]["simulation"]["eta_C"] = "x\ny";
  auto r = parse_comparison(j, "out/comparison.json");
  ASSERT_FALSE(r);
  const std::string m = r.error().message;
  EXPECT_NE(m.find("out/comparison.json: rates[0].simulation.eta_C"), std::string::npos) << m;
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  j = comparison_json(example());
  j["schema"] = "shearrev.reversal.v1";
  r = parse_comparison(j, "c.json");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("expected 'shearrev.comparison.v1'"), std::string::npos);
}

}  // namespace
}  // namespace shearrev::results
