#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "fit/onset_stress.hpp"
#include "fit/simulation_match.hpp"
#include "flow/synthetic.hpp"

namespace shearrev::fit {
namespace {

flow::RelativeViscosityCurve wc_curve(double phi, double noise, std::uint64_t seed,
                                      std::size_t n = 40) {
  auto curve = flow::synthetic_wc_flow_curve({.volume_fraction = phi,
                                              .min_stress_Pa = 0.01,
                                              .max_stress_Pa = 1e4,
                                              .n_points = n,
                                              .relative_noise = noise,
                                              .seed = seed});
  EXPECT_TRUE(curve.has_value());
  return *flow::relative_viscosity(*curve, 1.0);
}

/// Where the exact WC slope first exceeds `thr` (bisection on ln sigma).
double exact_onset(double phi, double thr) {
  const flow::WyartCatesParams p;
  double lo = std::log(0.01), hi = std::log(10.0);
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (flow::wc_thickening_slope(std::exp(mid), phi, p) > thr ? hi : lo) = mid;
  }
  return std::exp(0.5 * (lo + hi));
}

TEST(OnsetStress, MatchesTheModelSlopeCrossingWithinItsUncertainty) {
  const auto curve = wc_curve(0.52, 0.01, 3);
  auto onset = onset_stress(curve);
  ASSERT_TRUE(onset.has_value()) << onset.error().message;
  ASSERT_TRUE(onset->found) << onset->note;
  const double truth = exact_onset(0.52, 0.1);
  // Smoothing over 5 points (1/2 decade) biases the crossing a little towards lower stress
  // (the slope is convex there), so allow 4 stderr plus 25 %.
  EXPECT_NEAR(std::log(onset->onset_stress_Pa / truth), 0.0, 4.0 * onset->ln_onset_stderr + 0.25);
  EXPECT_GT(onset->onset_stress_Pa_stderr, 0.0);
  EXPECT_GT(onset->bootstrap_found_fraction, 0.9);
}

TEST(OnsetStress, NoThickeningIsReportedNotInvented) {
  std::vector<double> s, e;
  for (int k = 0; k < 20; ++k) {
    s.push_back(std::pow(10.0, 0.2 * k));
    e.push_back(30.0 * std::pow(s.back(), -0.05));
  }
  auto curve = flow::make_relative_viscosity_curve("thinning", 20.0, s, e);
  ASSERT_TRUE(curve.has_value());
  auto onset = onset_stress(*curve);
  ASSERT_TRUE(onset.has_value());
  EXPECT_FALSE(onset->found);
  EXPECT_EQ(onset->onset_stress_Pa, 0.0);
  EXPECT_NE(onset->note.find("never exceeds"), std::string::npos);
}

TEST(OnsetStress, TooFewPointsIsAnError) {
  const std::vector<double> s = {1, 2, 3}, e = {1, 2, 3};
  auto curve = flow::make_relative_viscosity_curve("short", 20.0, s, e);
  EXPECT_FALSE(onset_stress(*curve).has_value());
}

SimulatedFlowCurve simulated_wc(double phi) {
  // The simulator's flow curve in reduced units: WC with sigma* = 1 (in F_CL/a^2).
  SimulatedFlowCurve sim;
  const flow::WyartCatesParams p{.sigma_star_Pa = 1.0};
  for (int k = 0; k <= 24; ++k) {
    const double s = std::pow(10.0, -2.0 + 4.0 * k / 24.0);
    sim.stress_reduced.push_back(s);
    sim.eta_r.push_back(*flow::wc_relative_viscosity(s, phi, p));
    sim.eta_r_stderr.push_back(0.02 * sim.eta_r.back());
  }
  return sim;
}

TEST(MatchSimulation, RecoversTheStressScaleAndTheCriticalLoad) {
  // Experiment: sigma* = 10 Pa, i.e. sigma0 = 10 Pa against the sim's sigma* = 1.
  const auto experiment = wc_curve(0.52, 0.02, 5, 30);
  auto match = match_simulation(experiment, simulated_wc(0.52), {.radius_m = 1e-6});
  ASSERT_TRUE(match.has_value()) << match.error().message;
  ASSERT_TRUE(match->has_stderr);
  EXPECT_NEAR(match->sigma0_Pa, 10.0, 4.0 * match->sigma0_Pa_stderr);
  EXPECT_LT(match->sigma0_Pa_stderr, 1.0);
  ASSERT_TRUE(match->has_critical_load);
  EXPECT_DOUBLE_EQ(match->critical_load_N, match->sigma0_Pa * 1e-12);
  EXPECT_GT(match->n_points_outside, 0u);  // the experiment spans more decades than the sim
}

TEST(MatchSimulation, FitsAViscosityFactor) {
  auto experiment = wc_curve(0.52, 0.02, 6, 30);
  for (double& e : experiment.relative_viscosity) e *= 1.3;
  for (double& e : experiment.relative_viscosity_stderr) e *= 1.3;
  auto match = match_simulation(experiment, simulated_wc(0.52), {.fit_viscosity_factor = true});
  ASSERT_TRUE(match.has_value()) << match.error().message;
  EXPECT_NEAR(match->viscosity_factor, 1.3, 4.0 * match->viscosity_factor_stderr);
  EXPECT_NEAR(match->sigma0_Pa, 10.0, 4.0 * match->sigma0_Pa_stderr);
}

TEST(MatchSimulation, RejectsABadSimulatedTable) {
  auto sim = simulated_wc(0.52);
  sim.stress_reduced[3] = sim.stress_reduced[2];
  auto match = match_simulation(wc_curve(0.52, 0.02, 5), sim);
  ASSERT_FALSE(match.has_value());
  EXPECT_NE(match.error().message.find("row 4"), std::string::npos);
}

}  // namespace
}  // namespace shearrev::fit
