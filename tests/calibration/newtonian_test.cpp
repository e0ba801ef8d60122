#include "calibration/newtonian.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "calibration/profile.hpp"

namespace shearrev::calibration {
namespace {

using ::testing::HasSubstr;

InstrumentProfile cone_profile(double torque_gain = 5e-4) {
  InstrumentProfile p;
  p.name = "test";
  p.valid_from = "2020-01-01";
  p.version = 4;
  p.source_path = "old.toml";
  p.geometry =
      Geometry{.kind = GeometryKind::kConePlate, .radius_m = 0.0125, .cone_angle_rad = 0.1};
  p.torque = TorqueChannel{
      .column = "torque_V", .gain_N_m_per_V = torque_gain, .offset = {}, .time_constant_s = 5e-4};
  p.strain = StrainChannel{.column = "strain_V", .gain_rad_per_V = 0.125, .offset = {}};
  return p;
}

// A Newtonian standard under the triangle protocol, through an instrument model: the motor
// slews between +-rate in `ramp_s` (ARES-G2: 5 ms), the transducer is a first-order low-pass
// of time constant tau, the torque voltage carries an offset, a linear drift, white noise, mains
// hum and 16-bit +-10 V quantisation.
struct Standard {
  double eta = 5.0;   // Pa s
  double rate = 2.0;  // 1/s
  int legs = 4;
  double dt = 5e-4;     // s
  double rest_s = 0.5;  // before and after
  double ramp_s = 5e-3;
  double tau_s = 5e-4;
  double true_gain = 4.8e-4;  // N m / V: the instrument, vs the profile's nominal 5e-4
  double offset_V = 0.0123;
  double drift_V_per_s = 0.0;
  double noise_V = 3e-4;
  double hum_V = 1e-4;  // 50 Hz
  bool quantise = true;
  double sign = 1.0;  // -1: an inverted torque channel
  unsigned seed = 7;
};

Block make_standard(const Standard& s, const InstrumentProfile& p) {
  std::mt19937 rng(s.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> phase(0.0, 2 * M_PI);
  const double hum_phase = phase(rng);
  const double leg_s = 10.0 / s.rate;
  const double t_end = 2 * s.rest_s + s.legs * leg_s;
  const auto n = static_cast<std::size_t>(t_end / s.dt);
  const double spt = p.geometry.stress_per_torque();
  const double k_strain = p.strain.gain_rad_per_V * p.geometry.strain_per_angle();
  const double lsb = 20.0 / 65536.0;
  auto adc = [&](double v) { return s.quantise ? lsb * std::round(v / lsb) : v; };
  const double slew = 2.0 * s.rate / s.ramp_s;
  const double lag = 1.0 - std::exp(-s.dt / s.tau_s);
  double v = 0.0, gamma = 0.0, sigma = 0.0;
  Channel torque{.name = "torque_V", .unit = "V"}, strain{.name = "strain_V", .unit = "V"};
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * s.dt;
    const double m = t - s.rest_s;
    double command = 0.0;
    if (m >= 0.0 && m < s.legs * leg_s)
      command = (static_cast<int>(m / leg_s) % 2 == 0 ? 1.0 : -1.0) * s.rate;
    v += std::clamp(command - v, -slew * s.dt, slew * s.dt);
    gamma += v * s.dt;
    sigma += (s.eta * v - sigma) * lag;
    const double volts = s.sign * sigma / spt / s.true_gain + s.offset_V + s.drift_V_per_s * t +
                         s.noise_V * unit(rng) +
                         s.hum_V * std::sin(2 * M_PI * 50.0 * t + hum_phase);
    torque.samples.push_back(adc(volts));
    strain.samples.push_back(adc(gamma / k_strain - 0.3 + 2e-5 * unit(rng)));
  }
  for (Channel* c : {&torque, &strain}) {
    c->count = c->samples.size();
    c->decoded = true;
    c->time_base = TimeBase{.t0_s = 0.0, .dt_s = s.dt};
  }
  Block b;
  b.name = "standard";
  b.channels = {torque, strain};
  return b;
}

NewtonianFitOptions options_for(const Standard& s) {
  return NewtonianFitOptions{.standard_viscosity_Pa_s = s.eta};
}

TEST(FitNewtonianStandard, RecoversAKnownGainAndOffsetWithinTheirStandardErrors) {
  const InstrumentProfile p = cone_profile();
  const Standard s;
  auto fit = fit_newtonian_standard(make_standard(s, p), p, "std.csv", options_for(s));
  ASSERT_TRUE(fit) << fit.error().message;
  // 3 standard errors: a correct error bar misses by more with probability 0.3 %; the seed is
  // fixed, so this is deterministic, and the coverage test below checks the error bars.
  EXPECT_NEAR(fit->gain_N_m_per_V, s.true_gain, 3 * fit->gain_stderr);
  EXPECT_NEAR(fit->offset_V, s.offset_V, 3 * fit->offset_stderr);
  // Error bars are informative: 4 legs of ~7000 steady samples with 3e-4 V noise against a
  // 0.085 V signal give a relative gain error near 1e-4; 1e-3 would mean a broken estimate.
  EXPECT_LT(fit->gain_stderr / fit->gain_N_m_per_V, 1e-3);
  EXPECT_GT(fit->gain_stderr, 0.0);
  EXPECT_EQ(fit->legs.size(), 4u);
  EXPECT_EQ(fit->legs_positive, 2u);
  EXPECT_EQ(fit->legs_negative, 2u);
  for (const auto& leg : fit->legs) EXPECT_NEAR(std::abs(leg.rate_1_per_s), s.rate, 1e-3 * s.rate);
  // Per-sample residual = white noise (+) hum (+) quantisation: sqrt(3e-4^2 + 1e-4^2/2 +
  // lsb^2/12) = 3.2e-4 V; 10 % covers the sampling scatter of an rms over 28000 samples.
  const double lsb = 20.0 / 65536.0;
  const double expected_rms =
      std::sqrt(s.noise_V * s.noise_V + s.hum_V * s.hum_V / 2 + lsb * lsb / 12);
  EXPECT_NEAR(fit->residual_rms_V, expected_rms, 0.1 * expected_rms);
  ASSERT_TRUE(fit->baseline_offset_V.has_value());
  EXPECT_TRUE(fit->warnings.empty()) << fit->warnings.front();
  EXPECT_THAT(fit->brief_report(), HasSubstr("torque gain"));
}

TEST(FitNewtonianStandard, ErrorBarsCoverTheTruthAtTheStatedRate) {
  // 200 short runs (4 legs of 1000 samples). If the standard errors are right, |z| < 2 holds
  // with probability >= 0.954 (more with the Birge scaling, which only widens them); the
  // binomial standard deviation over 200 runs is 0.015, so 0.90 is a > 3.5-sigma bound.
  const InstrumentProfile p = cone_profile();
  int covered = 0;
  double sum_stderr = 0.0, sum_sq_error = 0.0;
  const int runs = 200;
  for (int seed = 1; seed <= runs; ++seed) {
    Standard s;
    s.dt = 2e-3;
    s.rate = 5.0;
    s.rest_s = 0.3;
    s.hum_V = 0.0;
    s.seed = static_cast<unsigned>(seed);
    auto fit = fit_newtonian_standard(make_standard(s, p), p, "std.csv", options_for(s));
    ASSERT_TRUE(fit) << fit.error().message;
    const double error = fit->gain_N_m_per_V - s.true_gain;
    covered += std::abs(error) < 2 * fit->gain_stderr;
    sum_stderr += fit->gain_stderr;
    sum_sq_error += error * error;
  }
  RecordProperty("covered_2_sigma", covered);
  EXPECT_GE(covered, static_cast<int>(0.90 * runs));
  // And they are not needlessly wide: the mean reported error within a factor 0.7-2 of the
  // actual scatter (the Birge factor with 2 dof inflates it by ~1.2 on average).
  const double ratio = (sum_stderr / runs) / std::sqrt(sum_sq_error / runs);
  RecordProperty("stderr_over_scatter_x1000", static_cast<int>(1000 * ratio));
  EXPECT_GT(ratio, 0.7);
  EXPECT_LT(ratio, 2.0);
}

TEST(FitNewtonianStandard, RemovesALinearVoltageDrift) {
  const InstrumentProfile p = cone_profile();
  Standard s;
  s.drift_V_per_s = 1e-3;  // 21 mV over the run, a quarter of the signal
  auto fit = fit_newtonian_standard(make_standard(s, p), p, "std.csv", options_for(s));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_TRUE(fit->drift_removed);
  // Drift from two baseline means of ~1000 samples each over ~20 s: standard error ~7e-7 V/s.
  EXPECT_NEAR(fit->drift_V_per_s, s.drift_V_per_s, 5e-6);
  EXPECT_NEAR(fit->gain_N_m_per_V, s.true_gain, 3 * fit->gain_stderr);
}

TEST(FitNewtonianStandard, WorksWithoutARestBaseline) {
  const InstrumentProfile p = cone_profile();
  Standard s;
  s.rest_s = 0.0;
  auto fit = fit_newtonian_standard(make_standard(s, p), p, "std.csv", options_for(s));
  ASSERT_TRUE(fit) << fit.error().message;
  EXPECT_FALSE(fit->baseline_offset_V.has_value());
  EXPECT_NEAR(fit->gain_N_m_per_V, s.true_gain, 3 * fit->gain_stderr);
  EXPECT_NEAR(fit->offset_V, s.offset_V, 3 * fit->offset_stderr);
}

TEST(FitNewtonianStandard, RejectsAnInvertedTorqueChannel) {
  const InstrumentProfile p = cone_profile();
  Standard s;
  s.sign = -1.0;
  auto fit = fit_newtonian_standard(make_standard(s, p), p, "std.csv", options_for(s));
  ASSERT_FALSE(fit);
  EXPECT_THAT(fit.error().message, HasSubstr("std.csv"));
  EXPECT_THAT(fit.error().message, HasSubstr("inverted sign"));
}

TEST(FitNewtonianStandard, NeedsLegsOfBothSigns) {
  const InstrumentProfile p = cone_profile();
  Standard s;
  s.legs = 1;
  auto fit = fit_newtonian_standard(make_standard(s, p), p, "std.csv", options_for(s));
  ASSERT_FALSE(fit);
  EXPECT_THAT(fit.error().message, HasSubstr("std.csv"));
}

TEST(FitNewtonianStandard, RejectsADirectProfileAndABadViscosity) {
  InstrumentProfile direct = cone_profile();
  direct.direct = true;
  direct.direct_channels = DirectChannels{.stress_column = "stress_Pa", .strain_column = "strain"};
  const Standard s;
  const Block b = make_standard(s, cone_profile());
  auto fit = fit_newtonian_standard(b, direct, "std.csv", options_for(s));
  ASSERT_FALSE(fit);
  EXPECT_THAT(fit.error().message, HasSubstr("direct form"));
  EXPECT_FALSE(fit_newtonian_standard(b, cone_profile(), "std.csv", NewtonianFitOptions{}));
}

TEST(DeriveProfile, BumpsTheVersionAndStoresTheFitAndItsOrigin) {
  const InstrumentProfile old = cone_profile();
  NewtonianFit fit;
  fit.gain_N_m_per_V = 4.8e-4;
  fit.offset_V = 0.0123;
  const InstrumentProfile p = derive_profile(old, fit, "2030-05-06", "shearrev calibrate x", false);
  EXPECT_EQ(p.version, old.version + 1);
  EXPECT_EQ(p.valid_from, "2030-05-06");
  EXPECT_EQ(p.derived_from, "shearrev calibrate x");
  EXPECT_EQ(p.torque.gain_N_m_per_V, 4.8e-4);
  EXPECT_FALSE(p.torque.offset.automatic);
  EXPECT_EQ(p.torque.offset.volts, 0.0123);
  EXPECT_EQ(p.strain.gain_rad_per_V, old.strain.gain_rad_per_V);
  EXPECT_TRUE(p.validate());
  EXPECT_TRUE(derive_profile(old, fit, "2030-05-06", "x", true).torque.offset.automatic);
}

}  // namespace
}  // namespace shearrev::calibration
