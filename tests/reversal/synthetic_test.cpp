// Unit tests of the synthetic reversal generator (lib/reversal/synthetic.hpp): exact voltages,
// determinism, the ADC, the motor and transducer models, the noise and the truth it reports.
#include "reversal/synthetic.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "signal/statistics.hpp"

namespace shearrev::reversal {
namespace {

// A 25 mm / 0.1 rad cone with round gains: 1 mN m and 0.1 rad per volt.
calibration::InstrumentProfile cone_profile(double time_constant_s = 0.0) {
  calibration::InstrumentProfile p;
  p.name = "test cone";
  p.geometry.radius_m = 0.0125;
  p.geometry.cone_angle_rad = 0.1;
  p.torque.column = "torque_V";
  p.torque.gain_N_m_per_V = 1.0e-3;
  p.torque.time_constant_s = time_constant_s;
  p.strain.column = "strain_V";
  p.strain.gain_rad_per_V = 0.1;
  return p;
}

// Ideal instrument: no motor or transducer lag, no noise, no ADC; offsets kept.
SyntheticReversalOptions ideal_options() {
  return SyntheticReversalOptions{.legs = 3,
                                  .sample_rate_hz = 1000.0,
                                  .motor_response = MotorResponse::kStep,
                                  .transducer_lag = false,
                                  .quantise = false};
}

const Channel& channel(const SyntheticTrace& trace, const char* name) {
  const Channel* c = trace.dataset.blocks.at(0).find_channel(name);
  EXPECT_NE(c, nullptr) << name;
  return *c;
}

TEST(SynthesizeReversal, NoiseFreeVoltagesEqualHandComputedValues) {
  const auto trace = synthesize_reversal(ideal_options(), cone_profile());
  ASSERT_TRUE(trace) << trace.error().message;
  const auto& torque = channel(*trace, "torque_V").samples;
  const auto& strain = channel(*trace, "strain_V").samples;
  // Hand computation (R = 12.5 mm: 3/(2 pi R^3) = 244461.99 Pa/(N m), so 1 Pa is
  // 1/(244461.99 * 1e-3) = 4.0906154e-3 V; alpha = 0.1: strain 1 is 0.1 rad = 1 V):
  // t = 0 s, at rest: the offsets alone.
  EXPECT_DOUBLE_EQ(torque[0], 0.0125);
  EXPECT_DOUBLE_EQ(strain[0], -0.0371);
  // t = 1.5 s, start-up leg (starts at 1 s, rate +2): strain 1.0, g(1.0) = 1 - exp(-0.8/0.7)
  // = 0.68109344, sigma = 0.98 (20*2 + 30*2*0.68109344) = 79.248294 Pa -> 0.33667430 V.
  // Tolerance 1e-12 V: double rounding of a dozen operations on O(1) values.
  EXPECT_NEAR(torque[1500], 0.3366742963395425, 1e-12);
  EXPECT_NEAR(strain[1500], 1.0 - 0.0371, 1e-12);
  // t = 3.55 s, 0.05 s after the first reversal at 3.5 s (strain 5): gamma = 0.1 < gamma_d, so
  // only the hydrodynamic part: sigma = -0.98 * 20 * 2 = -39.2 Pa -> -0.16035212 V.
  EXPECT_NEAR(torque[3550], -39.2 * 4.09061543436171e-3 + 0.0125, 1e-12);
  EXPECT_NEAR(strain[3550], 4.9 - 0.0371, 1e-12);
  // t = 4.5 s: gamma = 2, g = 1 - exp(-1.8/0.7) = 0.92357371,
  // sigma = -0.98 (40 + 60 * 0.92357371) = -93.506134 Pa.
  EXPECT_NEAR(torque[4500], -0.36999763627711046, 1e-12);
  EXPECT_NEAR(strain[4500], 3.0 - 0.0371, 1e-12);
  // After the stop (1 + 2.5 + 5 + 5 = 13.5 s) the strain rests at +5 and the stress is zero.
  EXPECT_NEAR(torque.back(), 0.0125, 1e-12);
  EXPECT_NEAR(strain.back(), 5.0 - 0.0371, 1e-12);
}

TEST(SynthesizeReversal, WritesTheProfileColumnsInVoltsOnAUniformTimeBase) {
  auto profile = cone_profile();
  profile.torque.column = "M_volts";
  profile.strain.column = "theta_volts";
  const auto trace = synthesize_reversal(ideal_options(), profile);
  ASSERT_TRUE(trace) << trace.error().message;
  ASSERT_EQ(trace->dataset.blocks.size(), 1u);
  const Block& block = trace->dataset.blocks[0];
  ASSERT_EQ(block.channels.size(), 2u);
  for (const Channel& c : block.channels) {
    EXPECT_EQ(c.unit, "V");
    EXPECT_TRUE(c.decoded);
    EXPECT_EQ(c.count, c.samples.size());
    ASSERT_TRUE(c.time_base.has_value());
    EXPECT_DOUBLE_EQ(c.time_base->dt_s, 1e-3);
    EXPECT_DOUBLE_EQ(c.time_base->t0_s, 0.0);
  }
  EXPECT_NE(block.find_channel("M_volts"), nullptr);
  EXPECT_NE(block.find_channel("theta_volts"), nullptr);
  // 1 s rest + 2.5 s + 2 * 5 s + 1 s rest = 14.5 s at 1 kHz: 14501 samples.
  EXPECT_EQ(block.channels[0].count, 14501u);
  EXPECT_EQ(block.properties.get_number("sample_rate_hz"), 1000.0);
  EXPECT_EQ(block.properties.get_number("temperature_C"), 20.0);
  EXPECT_EQ(block.properties.get("synth_seed"), "1");
}

TEST(SynthesizeReversal, TheSameSeedGivesIdenticalSamplesAndAnotherSeedDoesNot) {
  SyntheticReversalOptions o{.legs = 2,
                             .sample_rate_hz = 500.0,
                             .torque_noise_V = 1e-3,
                             .strain_noise_V = 1e-3,
                             .noise_ar1 = 0.5,
                             .seed = 42};
  const auto a = synthesize_reversal(o, cone_profile());
  const auto b = synthesize_reversal(o, cone_profile());
  o.seed = 43;
  const auto c = synthesize_reversal(o, cone_profile());
  ASSERT_TRUE(a && b && c);
  EXPECT_EQ(channel(*a, "torque_V").samples, channel(*b, "torque_V").samples);
  EXPECT_EQ(channel(*a, "strain_V").samples, channel(*b, "strain_V").samples);
  EXPECT_NE(channel(*a, "torque_V").samples, channel(*c, "torque_V").samples);
  EXPECT_EQ(a->truth.options.seed, 42u);
}

TEST(SynthesizeReversal, QuantisesEverySampleToTheSixteenBitStep) {
  const SyntheticReversalOptions o{
      .legs = 2, .sample_rate_hz = 500.0, .torque_noise_V = 2e-3, .strain_noise_V = 2e-3};
  const auto trace = synthesize_reversal(o, cone_profile());
  ASSERT_TRUE(trace);
  const double lsb = 20.0 / 65536.0;  // +-10 V over 2^16 codes
  EXPECT_DOUBLE_EQ(trace->truth.torque_lsb_V, lsb);
  for (const Channel& c : trace->dataset.blocks[0].channels) {
    for (double v : c.samples) {
      const double code = v / lsb;
      // code * lsb is exact in binary (lsb is a power of two), so the ratio is an integer.
      ASSERT_EQ(code, std::round(code)) << c.name << " sample " << v;
    }
  }
  EXPECT_EQ(trace->truth.clipped_samples, 0u);
  // The step in stress: lsb / (4.0906154e-3 V/Pa) = 0.074610 Pa.
  EXPECT_NEAR(trace->truth.stress_lsb_Pa, lsb / 4.09061543436171e-3, 1e-12);
}

TEST(SynthesizeReversal, ClipsAtTheAdcRangeAndSaysSo) {
  SyntheticReversalOptions o{.legs = 2, .sample_rate_hz = 200.0, .strain_offset_V = 7.0};
  const auto trace = synthesize_reversal(o, cone_profile());
  ASSERT_TRUE(trace);
  const auto& strain = channel(*trace, "strain_V").samples;
  const double top = 32767.0 * 20.0 / 65536.0;  // largest code of a 16-bit ADC
  EXPECT_DOUBLE_EQ(*std::max_element(strain.begin(), strain.end()), top);
  EXPECT_GT(trace->truth.clipped_samples, 0u);
  ASSERT_FALSE(trace->truth.warnings.empty());
  EXPECT_NE(trace->truth.warnings[0].find("clipped"), std::string::npos);
}

// The largest change of the strain between samples: a continuous strain moving at most at the
// nominal rate changes by at most rate * dt.
double largest_strain_step(const std::vector<double>& volts) {
  double worst = 0.0;
  for (std::size_t k = 1; k < volts.size(); ++k)
    worst = std::max(worst, std::abs(volts[k] - volts[k - 1]));
  return worst;  // V; 1 V is strain 1 with this profile
}

TEST(SynthesizeReversal, MotorLagKeepsTheStrainContinuousAndRoundsTheApex) {
  for (MotorResponse response : {MotorResponse::kLinearRamp, MotorResponse::kFirstOrder}) {
    SCOPED_TRACE(motor_response_name(response));
    SyntheticReversalOptions o = ideal_options();
    o.sample_rate_hz = 10000.0;
    o.shear_rate_1_per_s = 5.0;
    o.motor_response = response;
    o.motor_lag_s = 0.005;
    const auto trace = synthesize_reversal(o, cone_profile());
    ASSERT_TRUE(trace) << trace.error().message;
    const auto& strain = channel(*trace, "strain_V").samples;
    // rate 5/s for 0.1 ms: 5e-4 strain (1e-12 for rounding).
    EXPECT_LE(largest_strain_step(strain), 5.0 * 1e-4 + 1e-12);
    // The measured rate passes through intermediate values during the reversal: some sample
    // difference around the first reversal is below half the nominal step.
    const auto rev = static_cast<std::size_t>(trace->truth.velocity_zero_times_s.at(0) * 1e4);
    double smallest = 1.0;
    for (std::size_t k = rev - 5; k < rev + 5; ++k) {
      smallest = std::min(smallest, std::abs(strain[k + 1] - strain[k]));
    }
    EXPECT_LT(smallest, 0.5 * 5.0e-4);
  }
}

TEST(SynthesizeReversal, StraightLinesOnBothSidesOfAnApexMeetAtTheReportedReversalTime) {
  for (MotorResponse response :
       {MotorResponse::kStep, MotorResponse::kLinearRamp, MotorResponse::kFirstOrder}) {
    SCOPED_TRACE(motor_response_name(response));
    SyntheticReversalOptions o = ideal_options();
    o.motor_response = response;
    o.motor_lag_s = 0.005;
    o.sample_rate_hz = 2000.0;
    o.strain_offset_V = 0.0;
    const auto trace = synthesize_reversal(o, cone_profile());
    ASSERT_TRUE(trace) << trace.error().message;
    const auto& strain = channel(*trace, "strain_V").samples;
    const double dt = 1.0 / o.sample_rate_hz;
    ASSERT_EQ(trace->truth.reversal_times_s.size(), 2u);
    for (double t_rev : trace->truth.reversal_times_s) {
      // Fit 1 s of each side, leaving out 0.1 s (20 motor time constants) around the apex.
      std::vector<double> tl, xl, tr, xr;
      for (std::size_t k = 0; k < strain.size(); ++k) {
        const double t = static_cast<double>(k) * dt;
        if (t > t_rev - 1.1 && t < t_rev - 0.1) {
          tl.push_back(t);
          xl.push_back(strain[k]);
        } else if (t > t_rev + 0.1 && t < t_rev + 1.1) {
          tr.push_back(t);
          xr.push_back(strain[k]);
        }
      }
      const auto left = signal::fit_line(tl, xl);
      const auto right = signal::fit_line(tr, xr);
      const double t_cross = (right.intercept - left.intercept) / (left.slope - right.slope);
      // Noise-free straight lines: agreement to rounding (1e-9 s).
      EXPECT_NEAR(t_cross, t_rev, 1e-9);
    }
  }
}

TEST(SynthesizeReversal, TransducerLagIsTheExactFirstOrderResponse) {
  // Step motor, no contacts: the stress steps from 0 to eta0 eta_H rate at t = 1 s, which the
  // sampled input sees as a ramp over the sample interval before the first moving sample.
  const double tau = 2e-3, dt = 1e-4;
  SyntheticReversalOptions o = ideal_options();
  o.sample_rate_hz = 1.0 / dt;
  o.eta_C = 0.0;
  o.transducer_lag = true;
  o.torque_offset_V = 0.0;
  const auto trace = synthesize_reversal(o, cone_profile(tau));
  ASSERT_TRUE(trace);
  EXPECT_DOUBLE_EQ(trace->truth.torque_time_constant_s, tau);
  const auto& torque = channel(*trace, "torque_V").samples;
  const double steady = 0.98 * 20.0 * 2.0 * 4.09061543436171e-3;
  // First moving sample m: the first with t >= 1 s.
  std::size_t m = 0;
  while (static_cast<double>(m) * dt < 1.0) ++m;
  EXPECT_EQ(torque[m - 1], 0.0);
  for (std::size_t j = 0; j < 60; j += 7) {
    // Response to a ramp from t_{m-1} to t_m, then constant:
    // y = X (1 - (tau/dt)(e^{dt/tau} - 1) e^{-(t - t_{m-1})/tau}).
    const double elapsed = static_cast<double>(j + 1) * dt;
    const double expected =
        steady * (1.0 - tau / dt * std::expm1(dt / tau) * std::exp(-elapsed / tau));
    EXPECT_NEAR(torque[m + j], expected, 1e-12) << "sample " << j << " after the step";
  }
}

TEST(SynthesizeReversal, NoiseHasTheRequestedRmsAndLagOneCorrelation) {
  const double rms = 1e-3, phi = 0.6;
  SyntheticReversalOptions o = ideal_options();
  o.rest_before_s = 4.0;
  o.legs = 1;
  o.sample_rate_hz = 5000.0;
  o.strain_noise_V = rms;
  o.torque_noise_V = rms;
  o.noise_ar1 = phi;
  o.strain_offset_V = 0.0;
  const auto trace = synthesize_reversal(o, cone_profile());
  ASSERT_TRUE(trace);
  const auto& x = channel(*trace, "strain_V").samples;
  // The first 3.9 s are at rest: pure noise, 19500 samples.
  const std::size_t n = 19500;
  double s2 = 0.0, c1 = 0.0;
  for (std::size_t k = 0; k < n; ++k) s2 += x[k] * x[k];
  for (std::size_t k = 1; k < n; ++k) c1 += x[k] * x[k - 1];
  const double measured_rms = std::sqrt(s2 / n);
  const double r1 = c1 / s2;
  // AR(1) with phi 0.6 has n_eff = n (1 - phi^2)/(1 + phi^2) ~ 9200 for the variance, so the
  // rms has a relative standard error ~ 1/sqrt(2 n_eff) = 0.74 %; allow 4 of them (3 %).
  EXPECT_NEAR(measured_rms / rms, 1.0, 0.03);
  // The lag-1 estimate has standard error ~ sqrt((1 - phi^2)/n) = 0.0057; allow 4 of them.
  EXPECT_NEAR(r1, phi, 0.023);
}

TEST(SynthesizeReversal, ReportsReversalTimesRatesAndTheMaterialTruth) {
  const SyntheticReversalOptions o{.legs = 6, .sample_rate_hz = 200.0};
  const auto trace = synthesize_reversal(o, cone_profile());
  ASSERT_TRUE(trace);
  const SyntheticTruth& t = trace->truth;
  // Centred triangle: start at 1 s, first reversal after A/2 / rate = 2.5 s, then every 5 s.
  ASSERT_EQ(t.reversal_times_s.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_DOUBLE_EQ(t.reversal_times_s[k], 3.5 + 5.0 * static_cast<double>(k));
    EXPECT_DOUBLE_EQ(t.reversal_shear_rates_1_per_s[k], k % 2 == 0 ? -2.0 : 2.0);
  }
  EXPECT_DOUBLE_EQ(t.motion_start_s, 1.0);
  EXPECT_DOUBLE_EQ(t.motion_end_s, 28.5);
  // eta_inf = 20 + 30 (1 - exp(-9.8/0.7)).
  EXPECT_NEAR(t.eta_inf, 20.0 + 30.0 * (1.0 - std::exp(-14.0)), 1e-12);
  // gamma_d = 0.2: no contact contribution in [0.01, 0.2], and the 5 ms ramp ends at read-off
  // strain 2 * 5e-3 / 2 = 5e-3 < 0.01: the window read-off is eta_H exactly (Simpson, 1e-9).
  EXPECT_NEAR(t.eta_H_window, 20.0, 1e-9);
  // The read-off measures gamma from the line apex, delta = rate * ramp / 4 = 2.5e-3 beyond the
  // rounded apex, so its window [9, 10] is the material's [9 - delta, 10 - delta]. It also
  // keeps the first 5 % of the next ramp (rate still >= 95 %): 0.05 * 5 ms of a 0.5 s window
  // with eta_H lower by at most 5 %, a change below 20 * 0.05 * 5e-4 = 5e-4.
  const double delta = 2.0 * 0.005 / 4.0;
  EXPECT_NEAR(t.eta_inf_window, model_window_mean(o, 9.0 - delta, 10.0 - delta), 5e-4);
  EXPECT_NEAR(t.eta_C_window, t.eta_inf_window - t.eta_H_window, 1e-12);
  EXPECT_EQ(t.eta_H_window_per_reversal.size(), 5u);
}

TEST(SynthesizeReversal, WindowTruthIncludesEarlyContactRecoveryWhenTheDelayIsShort) {
  SyntheticReversalOptions o{.legs = 3,
                             .sample_rate_hz = 200.0,
                             .recovery_delay_strain = 0.1,
                             .motor_response = MotorResponse::kStep};
  const auto ideal = synthesize_reversal(o, cone_profile());
  ASSERT_TRUE(ideal);
  // Analytic mean of g over [0.01, 0.2] with gamma_d = 0.1, gamma_c = 0.7:
  // (0.1 - 0.7 (1 - exp(-0.1/0.7))) / 0.19 = 0.0353, so eta_H_window = 20 + 30 * 0.0353.
  const double analytic = 20.0 + 30.0 * (0.1 - 0.7 * (1.0 - std::exp(-0.1 / 0.7))) / 0.19;
  EXPECT_NEAR(model_window_mean(o, 0.01, 0.2), analytic, 1e-12);
  // Step motor: the read-off integrates the trace on a grid (Simpson error far below 1e-6).
  EXPECT_NEAR(ideal->truth.eta_H_window, analytic, 1e-6);
  EXPECT_GT(ideal->truth.eta_H_window, 21.0);
  // Linear 5 ms ramp: the read-off's gamma starts delta = rate * ramp / 4 beyond the rounded
  // apex, so it sees the material over [0.01 - delta, 0.2 - delta] (the ramp is over by then).
  o.motor_response = MotorResponse::kLinearRamp;
  const auto ramped = synthesize_reversal(o, cone_profile());
  ASSERT_TRUE(ramped);
  const double delta = 2.0 * 0.005 / 4.0;
  EXPECT_NEAR(ramped->truth.eta_H_window, model_window_mean(o, 0.01 - delta, 0.2 - delta), 1e-6);
}

TEST(SynthesizeReversal, FirstOrderMotorLagLowersTheHydrodynamicReadOff) {
  SyntheticReversalOptions o{.shear_rate_1_per_s = 5.0,
                             .legs = 2,
                             .sample_rate_hz = 200.0,
                             .motor_response = MotorResponse::kFirstOrder,
                             .motor_lag_s = 0.004};
  const auto readoff = ideal_window_readoff(o, 0, 0.01, 0.2);
  ASSERT_TRUE(readoff) << readoff.error().message;
  // After the zero crossing the rate is v0 (1 - 2 e^{-s/tau})·..., still a few per cent short at
  // the window start (strain 0.01 is 2 ms + lag at 5/s), so the read-off sits below eta_H but
  // within a few per cent of it.
  EXPECT_LT(*readoff, 20.0);
  EXPECT_GT(*readoff, 19.0);
  // A step motor gives eta_H exactly.
  o.motor_response = MotorResponse::kStep;
  const auto ideal = ideal_window_readoff(o, 0, 0.01, 0.2);
  ASSERT_TRUE(ideal);
  EXPECT_NEAR(*ideal, 20.0, 1e-9);
}

TEST(SyntheticReversalOptions, ValidateNamesTheOffendingField) {
  auto message = [](SyntheticReversalOptions o) { return o.validate().error().message; };
  EXPECT_TRUE(SyntheticReversalOptions{}.validate());
  EXPECT_NE(message({.shear_rate_1_per_s = -1.0}).find("shear_rate_1_per_s"), std::string::npos);
  EXPECT_NE(message({.legs = 0}).find("legs"), std::string::npos);
  EXPECT_NE(message({.noise_ar1 = 1.0}).find("noise_ar1"), std::string::npos);
  EXPECT_NE(message({.eta_H = 0.0}).find("eta_H"), std::string::npos);
  // A 1 s motor lag on a 5 s leg is not a "lag".
  EXPECT_NE(message({.motor_lag_s = 1.0}).find("motor_lag_s"), std::string::npos);
  EXPECT_NE(message({.adc_bits = 40}).find("adc_bits"), std::string::npos);
  EXPECT_NE(message({.sample_rate_hz = 1e9}).find("samples"), std::string::npos);
}

TEST(SynthesizeReversal, RejectsDirectProfilesAndNonPositiveGains) {
  auto direct = cone_profile();
  direct.direct = true;
  const auto a = synthesize_reversal({}, direct);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("voltage profile"), std::string::npos);
  auto zero_gain = cone_profile();
  zero_gain.torque.gain_N_m_per_V = 0.0;
  const auto b = synthesize_reversal({}, zero_gain);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("gain_N_m_per_V"), std::string::npos);
}

}  // namespace
}  // namespace shearrev::reversal
