#include "reversal/analysis.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "reversal/simulated_trace.hpp"
#include "reversal/trace_builder.hpp"

namespace shearrev::reversal {
namespace {

using testing::build_trace;
using testing::model_window_mean;
using testing::TraceSpec;

ReversalOptions options_for(const TraceSpec& spec) {
  ReversalOptions o;
  o.eta0_Pa_s = spec.eta0;
  return o;
}

// The read-off of docs/physics.md §3 as it was before the instrument dynamics were undone: divide
// by the nominal rate, mask 5 transducer time constants.
ReversalOptions nominal_options_for(const TraceSpec& spec) {
  ReversalOptions o = options_for(spec);
  o.rate_normalisation = RateNormalisation::kNominal;
  o.lag_correction = false;
  return o;
}

bool has_warning(const ReversalResult& r, const std::string& text) {
  for (const auto& w : r.warnings) {
    if (w.find(text) != std::string::npos) return true;
  }
  return false;
}

// Noise budget of the default spec: stress noise 0.5 Pa at 2 kHz and rate 1/s with eta0 = 1 is
// an eta_rev noise of 0.5 per sample; the hydrodynamic window (0.19 strain = 380 samples) gives
// a standard error of 0.026 per reversal, 0.013 over 4 reversals, i.e. 0.13 % of eta_H = 10.

TEST(AnalyzeReversals, RecoversEtaHWithinOnePercentWhenContactsRecoverAfterTheWindow) {
  TraceSpec spec;  // gamma_d = 0.2: the window 0.01..0.2 sees the plateau only
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  ASSERT_EQ(result->reversals.size(), 4u);
  EXPECT_EQ(result->summary.n_reversals, 4u);
  // 1 % is ~8 standard errors (see the noise budget above).
  EXPECT_NEAR(result->summary.eta_H, spec.eta_H, 0.01 * spec.eta_H);
  // eta_inf: the model at gamma = 9..10 is eta_H + eta_C (1 - O(1e-5)); window of 2000 samples.
  EXPECT_NEAR(result->summary.eta_inf, spec.eta_H + spec.eta_C, 0.005 * (spec.eta_H + spec.eta_C));
  EXPECT_NEAR(result->summary.eta_C, spec.eta_C, 0.01 * spec.eta_C);
  for (std::size_t k = 0; k < 4; ++k) {
    const ReversalRecord& r = result->reversals[k];
    EXPECT_EQ(r.index, k + 1);
    // Sharp corners at 2 kHz: the intersection is good to a small fraction of a sample.
    EXPECT_NEAR(r.time_s, built.reversal_times[k], 5e-5);
    EXPECT_NEAR(std::abs(r.shear_rate_1_per_s), 1.0, 1e-4);
    EXPECT_GT(r.eta_H_stderr, 0.0);
    EXPECT_LT(r.eta_H_stderr, 0.1);
    // Totals are statistical (+) systematic; eta_C's statistical part is the two disjoint
    // windows' errors in quadrature (the offset model's error cancels in eta_C).
    EXPECT_NEAR(r.eta_C_stderr, std::hypot(r.eta_C_stderr_statistical, r.eta_C_stderr_systematic),
                1e-12);
    EXPECT_NEAR(r.eta_H_stderr, std::hypot(r.eta_H_stderr_statistical, r.eta_H_stderr_systematic),
                1e-12);
    EXPECT_TRUE(r.used);
    // No artefact: the window starts at its nominal 0.01.
    EXPECT_NEAR(r.window_start_strain, 0.01, 1e-3);
    // Steady stress before the reversal: sign of the leg before times (eta_H + eta_C) eta0 rate.
    const double sign_before = (k % 2 == 0) ? 1.0 : -1.0;
    EXPECT_NEAR(r.stress_before_Pa, sign_before * 30.0, 0.15);
    // eta just before the reversal equals eta_inf after it (no offset).
    EXPECT_NEAR(r.diagnostics.eta_before, r.eta_inf, 0.2);
  }
  // Summary standard error is the spread across reversals: comparable to a single reversal's
  // error over sqrt(4), within the (large) scatter of a 4-value standard deviation.
  EXPECT_GT(result->summary.eta_H_stderr, 0.0);
  EXPECT_LT(result->summary.eta_H_stderr, 0.1);
  EXPECT_FALSE(has_warning(*result, "hydrodynamic window starts"));
  EXPECT_FALSE(result->brief_report().empty());
}

TEST(AnalyzeReversals, QuantifiesTheWindowBiasWhenContactRecoveryStartsInsideIt) {
  // gamma_d = 0.1 < 0.2: the window averages eta_C (1 - exp(-(gamma - 0.1)/gamma_c)) over
  // 0.1..0.2 as well. Analytically the bias is
  //   eta_C / 0.19 * (0.1 - gamma_c (1 - exp(-0.1 / gamma_c))) = 0.03587 eta_C
  // for gamma_c = 0.7, i.e. 0.717 here, 7.2 % of eta_H = 10: the read-off overestimates eta_H.
  TraceSpec spec;
  spec.gamma_d = 0.1;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  const double expected_bias = 0.03587 * spec.eta_C;
  EXPECT_NEAR(model_window_mean(spec, 0.01, 0.2) - spec.eta_H, expected_bias, 1e-3);
  // Noise: 0.013 summary error; the first sample of the window sits up to half a sample
  // (2.5e-4 strain) off 0.01. Allow 0.04 (0.4 % of eta_H) around the analytic bias.
  EXPECT_NEAR(result->summary.eta_H - spec.eta_H, expected_bias, 0.04);
  EXPECT_GT(result->summary.eta_H - spec.eta_H, 0.05 * spec.eta_H);
}

TEST(AnalyzeReversals, FindsNoContactPartForANewtonianFluidWithinTwoStandardErrors) {
  TraceSpec spec;
  spec.eta_H = 5.0;
  spec.eta_C = 0.0;
  spec.stress_noise_Pa = 0.3;
  spec.noise_correlation = 0.9;  // correlated noise: block averaging must see through it
  spec.legs = 7;
  spec.seed = 11;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  const ReversalSummary& s = result->summary;
  EXPECT_EQ(s.n_reversals, 6u);
  EXPECT_LT(std::abs(s.eta_C), 2.0 * s.eta_C_stderr) << s.eta_C << " +- " << s.eta_C_stderr;
  EXPECT_NEAR(s.eta_H, spec.eta_H, 0.01 * spec.eta_H);
  EXPECT_NEAR(s.eta_inf, spec.eta_H, 0.01 * spec.eta_H);
  // With AR(1) coefficient 0.9 the correlation time is ~19 samples: a per-reversal error that
  // ignored it would be sqrt(19) = 4.4x too small. The block-averaged error must be at least
  // twice the naive one.
  const ReversalRecord& r = result->reversals[0];
  const double naive =
      0.3 / std::sqrt(static_cast<double>(r.diagnostics.hydro_samples)) / (spec.eta0 * spec.rate);
  EXPECT_GT(r.eta_H_stderr, 2.0 * naive);
  // Recovery strains are meaningless without a contact part.
  for (const auto& rev : result->reversals) {
    if (!(rev.eta_C > 0.0)) {
      EXPECT_TRUE(std::isnan(rev.diagnostics.recovery_50_strain));
    }
  }
}

TEST(AnalyzeReversals, CarriesTheRateSignSoBothDirectionsGiveAPositiveViscosity) {
  TraceSpec spec;
  spec.first_sign = -1.0;  // start-up leg runs backwards
  spec.legs = 4;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  ASSERT_EQ(result->reversals.size(), 3u);
  EXPECT_GT(result->reversals[0].shear_rate_1_per_s, 0.0);
  EXPECT_LT(result->reversals[1].shear_rate_1_per_s, 0.0);
  EXPECT_GT(result->reversals[2].shear_rate_1_per_s, 0.0);
  for (const auto& r : result->reversals) {
    EXPECT_NEAR(r.eta_H, spec.eta_H, 0.02 * spec.eta_H);
    EXPECT_NEAR(r.eta_inf, 30.0, 0.01 * 30.0);
  }
  // Stress before reversal 1 is on the negative start-up leg.
  EXPECT_LT(result->reversals[0].stress_before_Pa, 0.0);
  EXPECT_TRUE(result->legs[0].starts_from_rest);
  EXPECT_LT(result->legs[0].rate, 0.0);
  // Curves for both signs, +1 first.
  ASSERT_EQ(result->curves.size(), 2u);
  EXPECT_EQ(result->curves[0].rate_sign, +1);
  EXPECT_EQ(result->curves[1].rate_sign, -1);
}

TEST(AnalyzeReversals, DividesByTheRateOverrideWithEachLegsSign) {
  TraceSpec spec;
  spec.legs = 3;
  const auto built = build_trace(spec);
  ReversalOptions o = nominal_options_for(spec);
  o.nominal_rate_1_per_s = 1.03;  // 3 % above the actual motor rate: still above the 95 % mask
  auto result = analyze_reversals(built.trace, o);
  ASSERT_TRUE(result) << result.error().message;
  EXPECT_DOUBLE_EQ(result->reversals[0].shear_rate_1_per_s, -1.03);
  EXPECT_DOUBLE_EQ(result->reversals[1].shear_rate_1_per_s, +1.03);
  EXPECT_NEAR(result->reversals[0].fitted_rate_1_per_s, -1.0, 1e-4);
  EXPECT_DOUBLE_EQ(result->summary.shear_rate_1_per_s, 1.03);
  // eta scales as 1/rate: 10/1.03 = 9.709 (0.13 % noise).
  EXPECT_NEAR(result->summary.eta_H, spec.eta_H / 1.03, 0.005 * spec.eta_H);
  EXPECT_FALSE(has_warning(*result, "--rate"));  // 3 % < 5 % mismatch threshold

  o.nominal_rate_1_per_s = 1.2;
  o.rate_mask_fraction = 0.5;  // so the 20 % slower motor is not masked away entirely
  auto mismatched = analyze_reversals(built.trace, o);
  ASSERT_TRUE(mismatched) << mismatched.error().message;
  EXPECT_TRUE(has_warning(*mismatched, "--rate 1.2 1/s differs by 16.7 %"));
}

TEST(AnalyzeReversals, MeasuredNormalisationDividesByTheMotorsRateWhateverTheRateOverride) {
  TraceSpec spec;
  spec.legs = 3;
  const auto built = build_trace(spec);
  ReversalOptions o = options_for(spec);
  o.nominal_rate_1_per_s = 1.03;  // the motor runs at 1: eta_rev divides by what it measured
  auto result = analyze_reversals(built.trace, o);
  ASSERT_TRUE(result) << result.error().message;
  EXPECT_DOUBLE_EQ(result->summary.shear_rate_1_per_s, 1.03);
  // Noise 0.13 % of eta_H (see the budget at the top); 0.5 % is far from the 3 % of the
  // nominal form.
  EXPECT_NEAR(result->summary.eta_H, spec.eta_H, 0.005 * spec.eta_H);
  EXPECT_NEAR(result->reversals[0].diagnostics.hydro_rate_fraction, 1.0 / 1.03, 1e-3);
}

TEST(AnalyzeReversals, RefusesARateOverrideThatMasksEverySample) {
  TraceSpec spec;
  spec.legs = 3;
  const auto built = build_trace(spec);
  ReversalOptions o = nominal_options_for(spec);
  o.nominal_rate_1_per_s = 2.0;  // motor runs at half of it: below 95 % everywhere
  auto result = analyze_reversals(built.trace, o);
  ASSERT_FALSE(result);
  EXPECT_NE(result.error().message.find("every sample of leg 0"), std::string::npos)
      << result.error().message;
}

TEST(AnalyzeReversals, MasksAFiveMillisecondMotorRampAtFivePerSecond) {
  // ARES-G2 velocity step 5 ms at 5 /s (docs/physics.md §2.4): the motor reaches full speed 2.5 ms
  // after the velocity zero, at measured strain 5 * 2.5e-3 = 0.0125 from the intersection apex.
  TraceSpec spec;
  spec.rate = 5.0;
  spec.ramp_s = 5e-3;
  spec.dt_s = 1e-4;  // 10 kHz
  spec.stress_noise_Pa = 1.0;
  spec.legs = 5;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, nominal_options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  for (const auto& r : result->reversals) {
    // Rounded apex, symmetric ramp: the lines still meet at the nominal instant.
    EXPECT_NEAR(r.time_s, built.reversal_times[r.index - 1], 2e-5);
    // The window starts where the motor reaches 95 % of its rate: v = rate 2s/T = 0.95 rate at
    // s = 0.475 T after the velocity zero, at measured strain rate T/4 + rate s^2/T = 0.0119
    // (the apex itself lies rate T/4 short of the line intersection), well below 0.05.
    EXPECT_GT(r.window_start_strain, 0.0118);
    EXPECT_LT(r.window_start_strain, 0.02);
    EXPECT_GT(r.diagnostics.masked_samples, 0u);
  }
  EXPECT_FALSE(has_warning(*result, "hydrodynamic window starts"));
  // Noise: 1 Pa / (5 * 1) = 0.2 per sample, 380 samples per window, 4 reversals: 0.005.
  EXPECT_NEAR(result->summary.eta_H, spec.eta_H, 0.01 * spec.eta_H);

  // Without the rate mask the ramp's slow samples (stress eta_H v < eta_H rate) enter the window.
  ReversalOptions unmasked = nominal_options_for(spec);
  unmasked.rate_mask_fraction = 1e-3;
  unmasked.measured_rate_mask_fraction = 1e-3;
  auto biased = analyze_reversals(built.trace, unmasked);
  ASSERT_TRUE(biased) << biased.error().message;
  EXPECT_LT(biased->summary.eta_H, result->summary.eta_H);
}

TEST(AnalyzeReversals, MeasuredRateStartsTheWindowAt001ThroughAFiveMillisecondMotorRamp) {
  // The same 5 ms ramp at 5 /s: gamma now counts from the rounded apex, where the flow
  // reverses (the ramp ends rate T / 4 = 0.00625 after it), and any slow sample is divided by
  // its own rate, so the window keeps its nominal start 0.01 (the nominal form starts at 0.0119,
  // see the test above).
  TraceSpec spec;
  spec.rate = 5.0;
  spec.ramp_s = 5e-3;
  spec.dt_s = 1e-4;
  spec.stress_noise_Pa = 1.0;
  spec.legs = 5;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  for (const auto& r : result->reversals) {
    EXPECT_NEAR(r.window_start_strain, 0.01, 2e-4);  // one sample is 5e-4 strain at most
    // The apex lies rate T / 4 = 6.25e-3 short of the line intersection (the corner).
    const double corner = (r.index % 2 == 1) ? spec.amplitude : 0.0;
    EXPECT_NEAR(std::abs(r.diagnostics.origin_strain - corner), 5.0 * 5e-3 / 4.0, 2e-4);
  }
  EXPECT_FALSE(has_warning(*result, "hydrodynamic window starts"));
  // Noise 0.005 (see the nominal test); the model is flat in the window, so the read-off is
  // eta_H itself: 4 standard errors.
  EXPECT_NEAR(result->summary.eta_H, spec.eta_H, 0.02);
  EXPECT_NEAR(result->summary.eta_C, spec.eta_C, 0.03);
}

TEST(AnalyzeReversals, UndoesAFirstOrderTransducerLagAndMasksOneTimeConstant) {
  // tau = 2 ms at 2 /s: the lag is deconvolved (sigma + tau dsigma/dt), one tau (4e-3 strain)
  // is masked, so the window starts at 0.01; the corrected read-off must be unbiased to well
  // below the 5-tau mask's residual of 0.06 %.
  TraceSpec spec;
  spec.rate = 2.0;
  spec.tau_s = 2e-3;
  spec.stress_noise_Pa = 0.1;
  spec.dt_s = 2e-4;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  EXPECT_TRUE(result->lag_corrected);
  for (const auto& r : result->reversals) {
    EXPECT_NEAR(r.window_start_strain, 0.01, 4e-4);
    EXPECT_GT(r.diagnostics.lag_fit_window_s, 0.0);
  }
  // Noise: 0.1 Pa / (2 * 1) = 0.05 per sample over 475 samples, 4 reversals: 0.0012; 0.1 % of
  // eta_H is 8 of those.
  EXPECT_NEAR(result->summary.eta_H, spec.eta_H, 0.001 * spec.eta_H);
  // The standard error is no smaller than the noise alone (the correction adds a little).
  EXPECT_GT(result->reversals[0].eta_H_stderr_statistical,
            0.05 / std::sqrt(static_cast<double>(result->reversals[0].diagnostics.hydro_samples)));
  // Without the correction and with no mask, the lagged step biases eta_H by several times more.
  ReversalOptions raw = options_for(spec);
  raw.lag_correction = false;
  raw.lag_mask_time_constants = 0.0;
  auto uncorrected = analyze_reversals(built.trace, raw);
  ASSERT_TRUE(uncorrected) << uncorrected.error().message;
  EXPECT_FALSE(uncorrected->lag_corrected);
  EXPECT_GT(std::abs(uncorrected->summary.eta_H - spec.eta_H),
            5.0 * std::abs(result->summary.eta_H - spec.eta_H));
}

TEST(AnalyzeReversals, MasksFiveTransducerTimeConstantsAfterEachReversal) {
  TraceSpec spec;
  spec.rate = 2.0;
  spec.tau_s = 2e-3;  // 5 tau = 10 ms = strain 0.02 at 2 /s
  spec.stress_noise_Pa = 0.1;
  spec.dt_s = 2e-4;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, nominal_options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  for (const auto& r : result->reversals) {
    // First sample at or after 10 ms: 0.02 + at most one sample (4e-4 strain).
    EXPECT_NEAR(r.window_start_strain, 0.02, 5e-4);
  }
  // The lagged step of size eta_inf + eta_H = 40 leaves 40 e^-5 = 0.27 at 5 tau; averaged over
  // the 90 ms window it biases eta_H by 40 * 2 ms * e^-5 / 90 ms = 0.006 (0.06 %). Allow 0.3 %.
  const double masked_error = std::abs(result->summary.eta_H - spec.eta_H);
  EXPECT_LT(masked_error, 0.003 * spec.eta_H);
  EXPECT_FALSE(has_warning(*result, "hydrodynamic window starts"));

  // Without the time-constant mask the window starts at 0.01 = 2.5 tau: bias
  // 40 * 2 ms * e^-2.5 / 95 ms = 0.069, ten times more, with the same noise realisation.
  ReversalOptions o = nominal_options_for(spec);
  o.lag_mask_time_constants = 0.0;
  auto unmasked = analyze_reversals(built.trace, o);
  ASSERT_TRUE(unmasked) << unmasked.error().message;
  EXPECT_GT(std::abs(unmasked->summary.eta_H - spec.eta_H), 3.0 * masked_error);
}

TEST(AnalyzeReversals, WarnsWhenMaskingPushesTheWindowStartAbove005) {
  TraceSpec spec;
  spec.rate = 2.0;
  spec.tau_s = 6e-3;  // 5 tau = 30 ms = strain 0.06
  spec.dt_s = 2e-4;
  spec.legs = 3;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, nominal_options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  for (const auto& r : result->reversals) EXPECT_NEAR(r.window_start_strain, 0.06, 5e-4);
  EXPECT_TRUE(has_warning(*result, "hydrodynamic window starts at 0.06"));
}

TEST(AnalyzeReversals, RefusesMaskingThatCoversTheWholeHydrodynamicWindow) {
  TraceSpec spec;
  spec.rate = 5.0;
  spec.tau_s = 1e-2;  // 5 tau = 50 ms = strain 0.25 > 0.2
  spec.dt_s = 2e-4;
  spec.legs = 3;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, nominal_options_for(spec));
  ASSERT_FALSE(result);
  EXPECT_NE(result.error().message.find("reaches strain 0.25"), std::string::npos)
      << result.error().message;
}

TEST(AnalyzeReversals, ReportsNoReversalForASingleLeg) {
  TraceSpec spec;
  spec.legs = 1;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_FALSE(result);
  EXPECT_NE(result.error().message.find("no reversal found"), std::string::npos)
      << result.error().message;
  EXPECT_EQ(result.error().message.find('\n'), std::string::npos);
}

TEST(AnalyzeReversals, RefusesLegsShorterThan02Strain) {
  TraceSpec spec;
  spec.amplitude = 0.15;
  spec.rate = 0.5;
  spec.legs = 3;
  spec.strain_noise = 1e-6;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_FALSE(result);
  EXPECT_NE(result.error().message.find("expected legs of at least 0.2"), std::string::npos)
      << result.error().message;
}

TEST(AnalyzeReversals, AveragesTheCurveOverReversalsOnALogStrainGrid) {
  TraceSpec spec;
  spec.legs = 9;  // reversals: 4 into negative legs, 4 into positive legs
  spec.dt_s = 1e-3;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  ASSERT_EQ(result->curves.size(), 2u);
  for (const ReversalCurve& curve : result->curves) {
    ASSERT_FALSE(curve.bins.empty());
    // 50 bins per decade from 1e-3 up to the leg amplitude 10: centres sqrt(e_j e_j+1).
    for (std::size_t j = 1; j < curve.bins.size(); ++j) {
      const CurveBin& b = curve.bins[j];
      EXPECT_NEAR(std::log10(b.strain_high / b.strain_low), 0.02, 1e-12);
      EXPECT_NEAR(b.strain, std::sqrt(b.strain_low * b.strain_high), 1e-12 * b.strain);
      EXPECT_GT(b.strain, curve.bins[j - 1].strain);
    }
    EXPECT_LE(curve.bins.back().strain_high, 10.0 * std::pow(10.0, 0.02) + 1e-9);
    std::size_t total = 0;
    double ratio_sum = 0.0;
    int ratio_n = 0;
    for (const CurveBin& b : curve.bins) {
      total += b.count;
      EXPECT_LE(b.n_reversals, 4u);
      if (b.strain < 1e-2 || b.n_reversals < 4) continue;
      // White eta noise of 0.5 per sample: the bin mean's error is 0.5 / sqrt(count). The curve
      // follows the model within 5 of those plus the model's change across the bin (4.7 % of
      // gamma wide) times its largest slope eta_C / gamma_c.
      const double expected_se = 0.5 / std::sqrt(static_cast<double>(b.count));
      const double g = 1.0 - std::exp(-std::max(0.0, b.strain - spec.gamma_d) / spec.gamma_c);
      const double model = spec.eta_H + spec.eta_C * g;
      const double slope_term = spec.eta_C / spec.gamma_c * 0.047 * b.strain;
      EXPECT_NEAR(b.mean, model, 5.0 * expected_se + slope_term) << "strain " << b.strain;
      if (b.strain < spec.gamma_d) {
        ratio_sum += b.standard_error / expected_se;
        ++ratio_n;
      }
    }
    // The reported errors (spread of 4 reversal means, 3 degrees of freedom each) average to
    // the true error: sqrt(chi2_3 / 3) has mean 0.92; over ~60 plateau bins, within 0.7..1.2.
    ASSERT_GT(ratio_n, 20);
    EXPECT_GT(ratio_sum / ratio_n, 0.7);
    EXPECT_LT(ratio_sum / ratio_n, 1.2);
    // Four reversals of ~10000 samples each, most of them on the grid.
    EXPECT_GT(total, 4u * 9500u);
  }
}

TEST(AnalyzeReversals, ReportsTheMinimumAndTheRecoveryStrains) {
  TraceSpec spec;
  spec.legs = 5;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  // Model: 50 % at gamma_d + gamma_c ln 2 = 0.685, 90 % at gamma_d + gamma_c ln 10 = 1.812.
  // Bins are 4.7 % wide and noisy; allow 5 %.
  for (const auto& r : result->reversals) {
    const ReversalDiagnostics& d = r.diagnostics;
    EXPECT_NEAR(d.recovery_50_strain, 0.2 + 0.7 * std::log(2.0), 0.05 * 0.685);
    EXPECT_NEAR(d.recovery_90_strain, 0.2 + 0.7 * std::log(10.0), 0.05 * 1.812);
    // The minimum is on the plateau, within bin noise (a bin of >= 5 samples: 0.5/sqrt(5)*3).
    EXPECT_NEAR(d.eta_min, spec.eta_H, 0.7);
    EXPECT_LT(d.eta_min_strain, 0.25);
  }
}

TEST(AnalyzeReversals, GivesNoSummaryErrorButKeepsTheReversalsOwnWithOneReversal) {
  TraceSpec spec;
  spec.legs = 2;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  ASSERT_EQ(result->summary.n_reversals, 1u);
  // Not 0: not a number (null in JSON, empty in CSV).
  EXPECT_TRUE(std::isnan(result->summary.eta_H_stderr));
  EXPECT_TRUE(std::isnan(result->summary.eta_inf_stderr));
  EXPECT_TRUE(std::isnan(result->summary.eta_C_stderr));
  EXPECT_DOUBLE_EQ(result->summary.eta_H, result->reversals[0].eta_H);
  EXPECT_GT(result->reversals[0].eta_H_stderr, 0.0);
  EXPECT_TRUE(has_warning(*result, "only one reversal"));
}

TEST(AnalyzeReversals, EstimatesAStressOffsetFromTheAntisymmetryOfTheLegs) {
  TraceSpec spec;
  spec.stress_offset_Pa = 1.5;  // 5 % of the 30 Pa steady stress
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  // Each steady mean has error ~0.5/sqrt(2000) = 0.01 Pa.
  EXPECT_NEAR(result->antisymmetry_offset_Pa, 1.5, 0.05);
  EXPECT_TRUE(has_warning(*result, "not antisymmetric"));
  EXPECT_TRUE(has_warning(*result, "subtracted per cycle"));
  EXPECT_EQ(result->offset_model, "constant");
  // Subtracted from every window: each reversal is offset-free (1.5 Pa is 1.5 on eta_H at
  // eta0 = 1 Pa s and 1 /s), whatever the sign of its leg; noise 0.026 per reversal.
  for (const auto& r : result->reversals) {
    EXPECT_NEAR(r.stress_offset_Pa, 1.5, 0.05);
    EXPECT_NEAR(r.eta_H, spec.eta_H, 0.1);
    EXPECT_NEAR(r.eta_inf, spec.eta_H + spec.eta_C, 0.05);
  }
  ReversalOptions kept = options_for(spec);
  kept.remove_stress_offset = false;
  auto unsubtracted = analyze_reversals(built.trace, kept);
  ASSERT_TRUE(unsubtracted) << unsubtracted.error().message;
  EXPECT_EQ(unsubtracted->offset_model, "none");
  EXPECT_NEAR(unsubtracted->reversals[0].eta_H - spec.eta_H, -1.5, 0.1);  // a - leg
  EXPECT_NEAR(unsubtracted->reversals[1].eta_H - spec.eta_H, +1.5, 0.1);

  spec.stress_offset_Pa = 0.0;
  auto clean = analyze_reversals(build_trace(spec).trace, options_for(spec));
  ASSERT_TRUE(clean) << clean.error().message;
  EXPECT_NEAR(clean->antisymmetry_offset_Pa, 0.0, 0.05);
  EXPECT_FALSE(has_warning(*clean, "not antisymmetric"));
}

TEST(AnalyzeReversals, LeavesAShortLastLegOutOfTheSummaryButListsIt) {
  TraceSpec spec;
  spec.legs = 5;
  spec.last_leg_fraction = 0.4;  // the run was stopped 4 strain into the last leg
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  ASSERT_EQ(result->reversals.size(), 4u);
  EXPECT_TRUE(result->reversals[2].used);
  EXPECT_FALSE(result->reversals[3].used);
  EXPECT_NEAR(result->reversals[3].leg_strain, 4.0, 0.05);
  EXPECT_EQ(result->summary.n_reversals, 3u);
  EXPECT_TRUE(has_warning(*result, "\"used\": false"));
  // The summary is the mean of the three used reversals.
  double mean = 0.0;
  for (std::size_t k = 0; k < 3; ++k) mean += result->reversals[k].eta_H / 3.0;
  EXPECT_NEAR(result->summary.eta_H, mean, 1e-12);
}

TEST(AnalyzeReversals, RefusesLegsWhoseSteadyWindowOverlapsTheHydrodynamicWindow) {
  TraceSpec spec;
  spec.amplitude = 0.21;  // >= 0.2, but its last 10 % starts at 0.189 < 0.2
  spec.rate = 0.5;
  spec.legs = 3;
  spec.strain_noise = 1e-6;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_FALSE(result);
  const std::string& m = result.error().message;
  EXPECT_NE(m.find("spans 0.2"), std::string::npos) << m;
  EXPECT_NE(m.find("overlaps the hydrodynamic window"), std::string::npos) << m;
  EXPECT_NE(m.find("expected legs of at least 0.2222"), std::string::npos) << m;
  EXPECT_EQ(m.find('\n'), std::string::npos);
}

TEST(AnalyzeReversals, GivesOneSummaryPerRateAndNoneAcrossRates) {
  TraceSpec spec;
  spec.legs = 7;
  spec.second_rate = 2.0;
  spec.rate_change_leg = 4;  // reversals 1-3 into legs at 1 /s, 4-6 into legs at 2 /s
  spec.dt_s = 2.5e-4;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  ASSERT_EQ(result->by_rate.size(), 2u);
  EXPECT_NEAR(result->by_rate[0].shear_rate_1_per_s, 1.0, 1e-3);
  EXPECT_NEAR(result->by_rate[1].shear_rate_1_per_s, 2.0, 2e-3);
  EXPECT_EQ(result->by_rate[0].n_reversals, 3u);
  EXPECT_EQ(result->by_rate[1].n_reversals, 3u);
  // The model is rate-independent in eta: both rates give eta_H and eta_C back.
  for (const ReversalSummary& g : result->by_rate) {
    EXPECT_NEAR(g.eta_H, spec.eta_H, 0.01 * spec.eta_H);
    EXPECT_NEAR(g.eta_C, spec.eta_C, 0.01 * spec.eta_C);
    EXPECT_TRUE(std::isfinite(g.eta_H_stderr));
  }
  EXPECT_TRUE(std::isnan(result->summary.eta_H));
  EXPECT_TRUE(std::isnan(result->summary.shear_rate_1_per_s));
  EXPECT_EQ(result->summary.n_reversals, 6u);
  EXPECT_TRUE(has_warning(*result, "one summary per rate"));
  EXPECT_EQ(result->reversals[0].rate_group, 0u);
  EXPECT_EQ(result->reversals[5].rate_group, 1u);
}

TEST(AnalyzeReversals, AnOddNumberOfReversalsAgreesWithItsFirstEvenSubsetDespiteAnOffset) {
  // A constant stress offset of 1.5 Pa: without its removal the + and - legs' offsets cancel
  // only over an even number of reversals (docs/physics.md §2.3 step 3); with it both agree.
  TraceSpec spec;
  spec.stress_offset_Pa = 1.5;
  spec.legs = 6;  // 5 reversals
  const auto odd = analyze_reversals(build_trace(spec).trace, options_for(spec));
  spec.legs = 5;  // the same samples up to the 4th reversal's leg
  const auto even = analyze_reversals(build_trace(spec).trace, options_for(spec));
  ASSERT_TRUE(odd) << odd.error().message;
  ASSERT_TRUE(even) << even.error().message;
  ASSERT_EQ(odd->summary.n_reversals, 5u);
  ASSERT_EQ(even->summary.n_reversals, 4u);
  const auto agree = [](double a, double sa, double b, double sb) {
    return std::abs(a - b) < 2.0 * std::hypot(sa, sb);
  };
  const ReversalSummary& o = odd->summary;
  const ReversalSummary& e = even->summary;
  EXPECT_TRUE(agree(o.eta_H, o.eta_H_stderr, e.eta_H, e.eta_H_stderr))
      << o.eta_H << " +- " << o.eta_H_stderr << " vs " << e.eta_H << " +- " << e.eta_H_stderr;
  EXPECT_TRUE(agree(o.eta_inf, o.eta_inf_stderr, e.eta_inf, e.eta_inf_stderr));
  EXPECT_TRUE(agree(o.eta_C, o.eta_C_stderr, e.eta_C, e.eta_C_stderr));
  // Without the subtraction the odd file's eta_H is off by offset / (5 rate eta0) = 0.3.
  ReversalOptions kept = options_for(spec);
  kept.remove_stress_offset = false;
  spec.legs = 6;
  const auto odd_kept = analyze_reversals(build_trace(spec).trace, kept);
  ASSERT_TRUE(odd_kept) << odd_kept.error().message;
  EXPECT_NEAR(odd_kept->summary.eta_H - o.eta_H, -0.3, 0.05);
}

TEST(AnalyzeReversals, WeighsLogSpacedSamplesByStrainNotByCount) {
  // Noise-free, coarse uniform samples (0.01 strain apart) plus 40 log-spaced samples per decade
  // from 1e-4 to 0.3 strain after each reversal, as the simulator writes them, with a curve that
  // rises inside the window (gamma_d = 0.1). A mean over samples would be dominated by the dense
  // early ones (on the plateau); the mean over strain is the window mean of the model.
  TraceSpec spec;
  spec.legs = 4;
  spec.gamma_d = 0.1;
  spec.stress_noise_Pa = 0.0;
  spec.strain_noise = 0.0;
  const double t_end = spec.rest_before_s + spec.legs * spec.amplitude / spec.rate;
  std::vector<double> times;
  for (double t = 0.0; t < t_end + spec.rest_after_s; t += 0.01) times.push_back(t);
  for (int k = 1; k < spec.legs; ++k) {
    const double t_rev = spec.rest_before_s + k * spec.amplitude / spec.rate;
    times.push_back(t_rev);
    for (int j = 0; j <= 140; ++j) times.push_back(t_rev + 1e-4 * std::pow(10.0, j / 40.0));
  }
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end(),
                          [](double a, double b) { return std::abs(a - b) < 1e-9; }),
              times.end());
  spec.times = times;
  const auto built = build_trace(spec);
  auto result = analyze_reversals(built.trace, options_for(spec));
  ASSERT_TRUE(result) << result.error().message;
  const double truth = model_window_mean(spec, 0.01, 0.2);
  // Trapezoid in strain over ~50 samples of a smooth curve: 0.05 %.
  EXPECT_NEAR(result->summary.eta_H, truth, 5e-4 * truth);
  // The plain sample mean of the same window is far off (the check above can fail).
  double sum = 0.0;
  int count = 0;
  const auto& tr = built.trace;
  const double t_rev = built.reversal_times[0];
  for (std::size_t i = 0; i < tr.time_s.size(); ++i) {
    const double gamma = std::abs(tr.strain[i] - spec.amplitude);
    if (tr.time_s[i] > t_rev && tr.time_s[i] < built.reversal_times[1] && gamma >= 0.01 &&
        gamma <= 0.2) {
      sum += -tr.stress_Pa[i] / (spec.eta0 * spec.rate);
      ++count;
    }
  }
  EXPECT_GT(std::abs(sum / count - truth), 10.0 * 5e-4 * truth);
}

TEST(AnalyzeReversals, IntegratesToTheExactWindowEdgesSoSparseSamplesOnAnEdgeDoNotFlipEtaH) {
  // Noise-free, sparse samples as a simulator writes them: 8 per decade after each reversal
  // from gamma = 1e-3, plus samples exactly at the window's edges gamma = 0.01 and 0.2, and
  // coarse uniform ones (0.05 strain) elsewhere, with a curve that rises inside the window
  // (gamma_d = 0.1). Truth: the model's mean over exactly 0.01..0.2.
  TraceSpec spec;
  spec.legs = 4;
  spec.amplitude = 3.0;
  spec.gamma_d = 0.1;
  spec.gamma_c = 0.2;
  spec.stress_noise_Pa = 0.0;
  spec.strain_noise = 0.0;
  const double t_end = spec.rest_before_s + spec.legs * spec.amplitude / spec.rate;
  std::vector<double> times;
  for (double t = 0.0; t < t_end + spec.rest_after_s; t += 0.05) times.push_back(t);
  for (int k = 1; k < spec.legs; ++k) {
    const double t_rev = spec.rest_before_s + k * spec.amplitude / spec.rate;
    times.push_back(t_rev);
    for (int j = 0; j <= 20; ++j) times.push_back(t_rev + 1e-3 * std::pow(10.0, j / 8.0));
    times.push_back(t_rev + 0.01 / spec.rate);
    times.push_back(t_rev + 0.2 / spec.rate);
  }
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end(),
                          [](double a, double b) { return std::abs(a - b) < 1e-9; }),
              times.end());
  spec.times = times;
  const auto built = build_trace(spec);
  const double truth = model_window_mean(spec, 0.01, 0.2);
  // The trapezoid's own error over the window: at most h^2 max|eta''| / 12 with h the largest
  // spacing in the window (0.2 (1 - 10^(-1/8)) = 0.051) and |eta''| <= eta_C / gamma_c^2.
  const double h = 0.2 * (1.0 - std::pow(10.0, -1.0 / 8.0));
  const double trapezoid_bound = h * h * spec.eta_C / (spec.gamma_c * spec.gamma_c) / 12.0;
  std::vector<double> eta_H;
  for (double scale : {1.0, 1.0 + 1e-12, 1.0 - 1e-12}) {
    calibration::CalibratedTrace trace = built.trace;
    for (double& g : trace.strain) g *= scale;
    auto result = analyze_reversals(trace, options_for(spec));
    ASSERT_TRUE(result) << result.error().message;
    EXPECT_NEAR(result->summary.eta_H, truth, trapezoid_bound) << "strain x " << scale;
    eta_H.push_back(result->summary.eta_H);
  }
  // A relative change of 1e-12 in the strains moves eta_H by round-off only (a window that
  // ended at its last inner sample lost or kept the edge sample, 0.05 strain of 0.19, by it).
  EXPECT_NEAR(eta_H[1], eta_H[0], 1e-9 * eta_H[0]);
  EXPECT_NEAR(eta_H[2], eta_H[0], 1e-9 * eta_H[0]);
}

TEST(ReadOffSimulatedTrace, DoesNotMoveUnderAStrainNoiseOf1e12AtSharpCornersAndEnds) {
  // A virtual DAQ trace as the simulator writes it: no rest before or after (it starts at the
  // first output and ends at the last apex, moving), sharp corners with a sample on each apex,
  // log-spaced samples after each reversal and uniform ones (an exact divisor of the leg, so
  // one falls on 0.9 of it, the steady window's start). Every edge the read-off has (the hydro
  // window's, the steady window's start, the corner sample between two legs, the motion's ends)
  // then sits on a sample, and a relative strain noise of 1e-12 must move the result by
  // round-off only: it moved eta_inf by -0.7 ... +0.7 % through the steady window's start, the
  // corner sample and the motion end (each fixed on its own).
  const double leg = 1.5, rate = 0.5, step = 0.0046875;  // 320 steps per leg
  const int legs = 5;
  std::vector<double> t, strain, stress;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  double corner = 0.0;
  for (int k = 0; k < legs; ++k) {
    const double sign = k % 2 == 0 ? 1.0 : -1.0;
    std::vector<double> g;
    if (k > 0) {
      for (int j = 0; j <= 24; ++j) g.push_back(1e-4 * std::pow(10.0, j / 8.0));
    }
    for (int j = k == 0 ? 1 : 0; j * step <= leg + 1e-12; ++j) g.push_back(j * step);
    std::sort(g.begin(), g.end());
    g.erase(std::unique(g.begin(), g.end(), [](double a, double b) { return b - a < 1e-12; }),
            g.end());
    if (k > 0) g.erase(g.begin());  // gamma = 0 is the previous leg's apex sample
    const double eta_h = 14.0 + gauss(rng), eta_c = 70.0 + 10.0 * gauss(rng);
    for (double gamma : g) {
      t.push_back((k * leg + gamma) / rate);
      strain.push_back(corner + sign * gamma);
      const double recovered = 1.0 - std::exp(-std::max(0.0, gamma - 0.1) / 0.3);
      stress.push_back(sign * rate * (eta_h + recovered * (eta_c + 20.0 * gauss(rng))));
    }
    corner += sign * leg;
  }
  auto read = [&](double noise, std::uint64_t seed) {
    std::mt19937_64 r(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<double> x = strain;
    for (double& v : x) v *= 1.0 + noise * u(r);
    Block block;
    block.channels = {make_channel("time_s", t, "s"), make_channel("stress_Pa", stress, "Pa"),
                      make_channel("strain", x)};
    return read_off_simulated_trace(block, "sim", ReversalOptions{}, 1.0, rate);
  };
  auto base = read(0.0, 0);
  ASSERT_TRUE(base) << base.error().message;
  ASSERT_EQ(base->summary.n_reversals, 4u);
  // The motion runs to the trace's end: the last leg is a whole one.
  EXPECT_NEAR(base->reversals.back().leg_strain, leg, 1e-12);
  EXPECT_TRUE(base->reversals.back().used);
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    auto noisy = read(1e-12, seed);
    ASSERT_TRUE(noisy) << noisy.error().message;
    const ReversalSummary& a = base->summary;
    const ReversalSummary& b = noisy->summary;
    EXPECT_NEAR(b.eta_H, a.eta_H, 1e-9 * a.eta_H) << "seed " << seed;
    EXPECT_NEAR(b.eta_inf, a.eta_inf, 1e-9 * a.eta_inf) << "seed " << seed;
    EXPECT_NEAR(b.eta_C, a.eta_C, 1e-9 * a.eta_C) << "seed " << seed;
    EXPECT_NEAR(b.eta_H_stderr, a.eta_H_stderr, 1e-6 * a.eta_H_stderr) << "seed " << seed;
  }
}

TEST(AnalyzeReversals, RejectsTracesWithMismatchedLengthsOrNonFiniteSamples) {
  TraceSpec spec;
  spec.legs = 2;
  auto built = build_trace(spec);
  auto trace = built.trace;
  trace.stress_Pa.pop_back();
  auto r1 = analyze_reversals(trace, options_for(spec));
  ASSERT_FALSE(r1);
  EXPECT_NE(r1.error().message.find("expected equal lengths"), std::string::npos);
  trace = built.trace;
  trace.strain[1234] = std::nan("");
  auto r2 = analyze_reversals(trace, options_for(spec));
  ASSERT_FALSE(r2);
  EXPECT_NE(r2.error().message.find("sample 1234"), std::string::npos) << r2.error().message;
}

TEST(SimulatedTraceOptions, KeepTheWindowsAndReplaceWhatBelongsToTheInstrument) {
  ReversalOptions exp;  // an experiment's options, every kind of field off its default
  exp.eta0_Pa_s = 0.05;
  exp.nominal_rate_1_per_s = 3.0;
  exp.hydro_window_min_strain = 0.02;
  exp.hydro_window_max_strain = 0.25;
  exp.steady_fraction = 0.2;
  exp.grid_points_per_decade = 20;
  exp.lag_mask_time_constants = 7.0;
  exp.remove_stress_offset = true;
  exp.rate_window_s = 0.02;
  exp.max_rate_window_s = 0.4;
  exp.rate_noise_target = 0.05;
  const ReversalOptions o = simulated_trace_options(exp, 1e-3, 0.5);
  // What eta_H, eta_inf and eta_C mean: the experiment's.
  EXPECT_EQ(o.hydro_window_min_strain, 0.02);
  EXPECT_EQ(o.hydro_window_max_strain, 0.25);
  EXPECT_EQ(o.steady_fraction, 0.2);
  EXPECT_EQ(o.grid_points_per_decade, 20);
  // The instrument's: the simulation's eta0 and rate, no lag mask, no offset, default widths.
  const ReversalOptions defaults;
  EXPECT_EQ(o.eta0_Pa_s, 1e-3);
  ASSERT_TRUE(o.nominal_rate_1_per_s.has_value());
  EXPECT_EQ(*o.nominal_rate_1_per_s, 0.5);
  EXPECT_EQ(o.lag_mask_time_constants, 0.0);
  EXPECT_FALSE(o.remove_stress_offset);
  EXPECT_EQ(o.rate_window_s, defaults.rate_window_s);
  EXPECT_EQ(o.max_rate_window_s, defaults.max_rate_window_s);
  EXPECT_EQ(o.rate_noise_target, defaults.rate_noise_target);
  // No instrument noise to model: the errors from the reversals' spread.
  EXPECT_EQ(exp.across_reversal_errors, AcrossReversalErrors::kSpreadOrPooled);
  EXPECT_EQ(o.across_reversal_errors, AcrossReversalErrors::kSpread);
  EXPECT_TRUE(o.validate()) << o.validate().error().message;
}

TEST(ReversalOptions, ValidateNamesTheFieldTheValueAndTheRule) {
  ReversalOptions o;  // eta0 missing
  Status s = o.validate();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("eta0_Pa_s = 0"), std::string::npos) << s.error().message;
  o.eta0_Pa_s = 1.0;
  EXPECT_TRUE(o.validate());
  o.steady_fraction = 0.7;
  s = o.validate();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("steady_fraction = 0.7"), std::string::npos);
  o.steady_fraction = 0.1;
  o.nominal_rate_1_per_s = -1.0;
  EXPECT_FALSE(o.validate());
}

}  // namespace
}  // namespace shearrev::reversal

namespace shearrev::reversal {
namespace {

// Issue 16: a uniform time base is no longer stored but computed (t0 + i dt) on access; the
// read-off must not see the difference, on one thread or several.
TEST(AnalyzeReversals, GivesTheSameResultBitForBitFromAUniformTimeBaseAsFromItsStoredTimes) {
  TraceSpec spec;
  spec.tau_s = 2e-3;  // the lag correction reads times too
  spec.noise_correlation = 0.3;
  const auto built = build_trace(spec);
  calibration::CalibratedTrace uniform = built.trace;
  const std::size_t n = built.trace.time_s.size();
  uniform.time_s = SampleTimes::uniform(TimeBase{.t0_s = 0.0, .dt_s = spec.dt_s}, n);
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(uniform.time_s[i], built.trace.time_s[i]) << i;
  ASSERT_TRUE(uniform.time_s.is_uniform());
  ASSERT_FALSE(built.trace.time_s.is_uniform());
  for (unsigned threads : {1u, 2u}) {
    ReversalOptions o = options_for(spec);
    o.threads = threads;
    auto a = analyze_reversals(built.trace, o);
    auto b = analyze_reversals(uniform, o);
    ASSERT_TRUE(a) << a.error().message;
    ASSERT_TRUE(b) << b.error().message;
    EXPECT_EQ(a->summary.eta_H, b->summary.eta_H);
    EXPECT_EQ(a->summary.eta_H_stderr, b->summary.eta_H_stderr);
    EXPECT_EQ(a->summary.eta_inf, b->summary.eta_inf);
    EXPECT_EQ(a->summary.eta_C, b->summary.eta_C);
    EXPECT_EQ(a->summary.eta_C_stderr, b->summary.eta_C_stderr);
    EXPECT_EQ(a->sample_interval_s, b->sample_interval_s);
    ASSERT_EQ(a->reversals.size(), b->reversals.size());
    for (std::size_t k = 0; k < a->reversals.size(); ++k) {
      const ReversalRecord &x = a->reversals[k], &y = b->reversals[k];
      EXPECT_EQ(x.time_s, y.time_s) << k;
      EXPECT_EQ(x.shear_rate_1_per_s, y.shear_rate_1_per_s) << k;
      EXPECT_EQ(x.eta_H, y.eta_H) << k;
      EXPECT_EQ(x.eta_inf, y.eta_inf) << k;
      EXPECT_EQ(x.eta_H_stderr, y.eta_H_stderr) << k;
      EXPECT_EQ(x.window_start_strain, y.window_start_strain) << k;
      EXPECT_EQ(x.used, y.used) << k;
    }
    ASSERT_EQ(a->legs.size(), b->legs.size());
    for (std::size_t k = 0; k < a->legs.size(); ++k) {
      EXPECT_EQ(a->legs[k].start_time_s, b->legs[k].start_time_s) << k;
      EXPECT_EQ(a->legs[k].end_time_s, b->legs[k].end_time_s) << k;
      EXPECT_EQ(a->legs[k].begin_index, b->legs[k].begin_index) << k;
    }
    ASSERT_EQ(a->curves.size(), b->curves.size());
    for (std::size_t c = 0; c < a->curves.size(); ++c) {
      ASSERT_EQ(a->curves[c].bins.size(), b->curves[c].bins.size());
      for (std::size_t i = 0; i < a->curves[c].bins.size(); ++i) {
        EXPECT_EQ(a->curves[c].bins[i].mean, b->curves[c].bins[i].mean) << c << " " << i;
      }
    }
    EXPECT_EQ(a->sample_masked, b->sample_masked);
    EXPECT_EQ(a->warnings, b->warnings);
  }
}

}  // namespace
}  // namespace shearrev::reversal
