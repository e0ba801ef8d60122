// End-to-end accuracy: synthetic raw voltages (reversal/synthetic.hpp) -> calibrate_block ->
// analyze_reversals must give back the truth at the rates of Lin et al. (0.5-5 1/s) and several
// noise levels, within tolerances derived from the noise below.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "calibration/calibrate.hpp"
#include "calibration/profile_toml.hpp"
#include "io/readers.hpp"
#include "reversal/analysis.hpp"
#include "reversal/synthetic.hpp"
#include "test_paths.hpp"

namespace shearrev::reversal {
namespace {

calibration::InstrumentProfile bundled_profile() {
  auto p = calibration::load_profile(shearrev::testing::source_dir() / "calibration" /
                                     "ares_g2_cone25mm_0.1rad.toml");
  EXPECT_TRUE(p) << p.error().message;
  return p ? *p : calibration::InstrumentProfile{};
}

struct NoiseLevel {
  const char* name;
  double noise_V;         ///< torque noise rms [V]
  double strain_noise_V;  ///< strain noise rms [V]: the motor-angle output is cleaner
  double ar1;             ///< AR(1) coefficient
  double hum_V;           ///< 50 Hz hum amplitude on the torque channel [V]
  double drift_V_per_s;
};

// Quantisation only (no noise), white noise, and correlated noise with hum and drift.
const NoiseLevel kNoiseLevels[] = {
    {"adc_only", 0.0, 0.0, 0.0, 0.0, 0.0},
    {"white_1mV", 1e-3, 0.2e-3, 0.0, 0.0, 0.0},
    {"ar1_3mV_hum_drift", 3e-3, 0.5e-3, 0.7, 0.5e-3, 2e-5},
};

struct RecoveryCase {
  SyntheticReversalOptions options;
  SyntheticTrace trace;
  calibration::CalibratedTrace calibrated;
  ReversalResult result;
};

// Runs synth -> calibrate -> analyse; failures are reported through gtest.
::testing::AssertionResult run_pipeline(const SyntheticReversalOptions& o,
                                        const calibration::InstrumentProfile& profile,
                                        RecoveryCase& out,
                                        const calibration::CalibrationOptions& calibration = {}) {
  out.options = o;
  auto trace = synthesize_reversal(o, profile);
  if (!trace) return ::testing::AssertionFailure() << "synth: " << trace.error().message;
  out.trace = std::move(*trace);
  auto calibrated = calibration::calibrate_block(out.trace.dataset.blocks.at(0), profile,
                                                 "synthetic", calibration);
  if (!calibrated)
    return ::testing::AssertionFailure() << "calibrate: " << calibrated.error().message;
  out.calibrated = std::move(*calibrated);
  auto result = analyze_reversals(out.calibrated, ReversalOptions{.eta0_Pa_s = o.eta0_Pa_s});
  if (!result) return ::testing::AssertionFailure() << "analyse: " << result.error().message;
  out.result = std::move(*result);
  return ::testing::AssertionSuccess();
}

/// Error budget of one reversal's read-off, in relative-viscosity units.
struct Budget {
  double eta_per_volt = 0.0;  ///< one torque volt in eta units: 1 / (V per Pa * rate * eta0)
  double sample_sigma = 0.0;  ///< per-sample noise (incl. quantisation) in eta units
  double correlation = 1.0;   ///< AR(1) variance inflation of a mean, (1 + phi)/(1 - phi)
};

Budget budget(const RecoveryCase& c) {
  const SyntheticTruth& t = c.trace.truth;
  Budget b;
  const double volts_per_Pa = 1.0 / (t.stress_per_torque_Pa_per_N_m * t.torque_gain_N_m_per_V);
  b.eta_per_volt = 1.0 / (volts_per_Pa * t.shear_rate_1_per_s * t.eta0_Pa_s);
  const double noise_V = c.options.torque_noise_V;
  const double lsb = t.torque_lsb_V;
  // Quantisation adds lsb^2/12 of variance when the noise dithers it (noise >= lsb).
  b.sample_sigma = b.eta_per_volt * std::sqrt(noise_V * noise_V + lsb * lsb / 12.0);
  b.correlation = (1.0 + c.options.noise_ar1) / (1.0 - c.options.noise_ar1);
  return b;
}

/// Expected standard error of a mean over n samples of the noise, eta units.
double expected_stderr(const Budget& b, std::size_t n) {
  return b.sample_sigma * std::sqrt(b.correlation / static_cast<double>(n));
}

/// The default (measured-rate) read-off divides each window's stress integral by its strain
/// span, whose two ends are centred quadratics over the rate window's 2m + 1 samples: a
/// relative error sqrt(2) sigma_x f(m) / span, with sigma_x the strain noise (white noise and
/// the ADC step, from the generator's settings) and f(m) the Savitzky-Golay quadratic's noise
/// factor at the centre. The noise model of this test, not the analysis' own estimate.
double expected_span_stderr(const RecoveryCase& c, const Budget& b, const ReversalRecord& r,
                            double eta, double span) {
  const SyntheticTruth& t = c.trace.truth;
  const double lsb_strain =
      c.options.quantise ? t.torque_lsb_V * t.strain_per_angle_1_per_rad * t.strain_gain_rad_per_V
                         : 0.0;
  const double sigma_x =
      std::sqrt(t.strain_noise * t.strain_noise + lsb_strain * lsb_strain / 12.0);
  const double m = std::round(0.5 * r.diagnostics.rate_window_s * c.options.sample_rate_hz);
  const double f = std::sqrt(3.0 * (3.0 * m * m + 3.0 * m - 1.0) /
                             ((2.0 * m - 1.0) * (2.0 * m + 1.0) * (2.0 * m + 3.0)));
  // AR(1) noise (the same coefficient on both channels) averages down by its variance
  // inflation less: the white-noise factor times sqrt((1 + phi) / (1 - phi)).
  return std::abs(eta) * std::sqrt(2.0) * sigma_x * f * std::sqrt(b.correlation) / span;
}

/// Deterministic errors not in a window's standard error, eta units:
///  - the offset (and drift line) from the quiescent baselines: two means of rest_s * fs samples
///    each, so an offset error of 5 sigma/sqrt(n_baseline) (AR-inflated), or without noise half
///    an ADC step from the baseline plus half a step in the window (no dither);
///  - mains hum: the mean of A sin over a window of duration T is at most A / (pi f T);
///  - transducer lag: after the motor ramp ends (t_e) the low-pass output still trails the
///    ramp by slope * tau e^{-(t - t_e)/tau}; averaged over the window [t_a, t_b] at most
///    (2 eta_H tau / ramp) tau e^{-max(0, t_a - t_e)/tau} / (t_b - t_a), plus the contact part's
///    step of eta_C at the zero crossing, decayed to eta_C tau e^{-(t_a - T)/tau} / (t_b - t_a).
double offset_bound(const RecoveryCase& c, const Budget& b) {
  const SyntheticReversalOptions& o = c.options;
  const double baseline_n = std::min(o.rest_before_s, o.rest_after_s) * o.sample_rate_hz * 0.8;
  if (o.torque_noise_V > 0.0) {
    return 5.0 * b.sample_sigma * std::sqrt(b.correlation / baseline_n) * std::sqrt(2.0);
  }
  return b.eta_per_volt * c.trace.truth.torque_lsb_V;
}

double hum_bound(const RecoveryCase& c, const Budget& b, double window_s) {
  const SyntheticReversalOptions& o = c.options;
  return b.eta_per_volt * o.mains_hum_V / (std::numbers::pi * o.mains_frequency_hz * window_s);
}

/// Transducer-lag residual in the hydrodynamic window [eta units]: the analysis masks 5 time
/// constants from the reversal instant, but the 5 ms motor ramp ends later (half a ramp after
/// it), so at the window start the low-pass output still trails by slope * tau = 2 eta_H tau /
/// ramp (the hydrodynamic ramp), plus eta_C e^{-(ramp/2)/tau} (the contact part's step at the
/// velocity zero), both decaying as e^{-(t - t_e)/tau} after the ramp end t_e. The samples from
/// the window start t_a on sum to e^{-max(0, t_a - t_e)/tau} dt / (1 - e^{-dt/tau}); divided by
/// the window's duration that bounds the bias of the mean.
double lag_bound_hydro(const RecoveryCase& c, double window_start) {
  const SyntheticReversalOptions& o = c.options;
  const double tau = c.trace.truth.torque_time_constant_s;
  if (!(tau > 0.0)) return 0.0;
  const double v0 = o.shear_rate_1_per_s;
  const double dt = 1.0 / o.sample_rate_hz;
  const double window_s = (0.2 - window_start) / v0;
  const double t_a = window_start / v0;  // from the reversal instant
  const double t_e = 0.5 * o.motor_lag_s;
  const double ramp = std::max(o.motor_lag_s, dt);
  const double at_ramp_end = 2.0 * o.eta_H * tau / ramp + o.eta_C * std::exp(-t_e / tau);
  const double discrete_sum = dt / -std::expm1(-dt / tau);
  return at_ramp_end * std::exp(-std::max(0.0, t_a - t_e) / tau) * discrete_sum / window_s;
}

double systematic_bound_hydro(const RecoveryCase& c, const Budget& b, double window_start) {
  const double window_s = (0.2 - window_start) / c.options.shear_rate_1_per_s;
  return offset_bound(c, b) + hum_bound(c, b, window_s) + lag_bound_hydro(c, window_start);
}

/// For the steady window: the offset and hum terms, plus the samples of the next motor ramp
/// that the local-rate mask may let in (half a rate window plus half the ramp plus one sample,
/// each off by at most eta_inf) over the window's samples.
double systematic_bound_steady(const RecoveryCase& c, const Budget& b, const ReversalRecord& r) {
  const SyntheticReversalOptions& o = c.options;
  const double window_s = 0.1 * o.strain_amplitude / o.shear_rate_1_per_s;
  const double ramp_samples =
      (0.5 * r.diagnostics.rate_window_s + 0.5 * o.motor_lag_s) * o.sample_rate_hz + 1.0;
  const double ramp = ramp_samples * c.trace.truth.eta_inf /
                      static_cast<double>(std::max<std::size_t>(1, r.diagnostics.steady_samples));
  return offset_bound(c, b) + hum_bound(c, b, window_s) + ramp;
}

class RecoveryAcrossRatesAndNoise
    : public ::testing::TestWithParam<std::tuple<double, std::size_t>> {};

TEST_P(RecoveryAcrossRatesAndNoise, RecoversEtaHEtaInfAndEtaCWithinTheNoiseBudget) {
  const double rate = std::get<0>(GetParam());
  const NoiseLevel& level = kNoiseLevels[std::get<1>(GetParam())];
  const auto profile = bundled_profile();
  // Silica-like (docs/physics.md §7.1): eta0 0.98 Pa s, eta_H 20, eta_C 30; 3 legs = 2 reversals.
  SyntheticReversalOptions o{.shear_rate_1_per_s = rate,
                             .legs = 3,
                             .sample_rate_hz = 5000.0,
                             .torque_drift_V_per_s = level.drift_V_per_s,
                             .mains_hum_V = level.hum_V,
                             .torque_noise_V = level.noise_V,
                             .strain_noise_V = level.strain_noise_V,
                             .noise_ar1 = level.ar1,
                             .seed = 1000 + static_cast<std::uint64_t>(rate * 10)};
  RecoveryCase c;
  ASSERT_TRUE(run_pipeline(o, profile, c));
  const SyntheticTruth& truth = c.trace.truth;
  const ReversalResult& res = c.result;
  ASSERT_EQ(res.reversals.size(), truth.reversal_times_s.size());
  const Budget b = budget(c);

  for (std::size_t k = 0; k < res.reversals.size(); ++k) {
    SCOPED_TRACE("reversal " + std::to_string(k + 1));
    const ReversalRecord& r = res.reversals[k];
    // Reversal instant: the line-fit intersection has a standard error ~ strain noise /
    // (rate sqrt(n)) ~ 1e-5 s; two samples is far outside that and still catches a wrong apex.
    EXPECT_NEAR(r.time_s, truth.reversal_times_s[k], 2.0 / o.sample_rate_hz);
    // Fitted rate: the slope of thousands of samples; 0.5 % allows the strain LSB (3.8e-4).
    EXPECT_NEAR(r.shear_rate_1_per_s, truth.reversal_shear_rates_1_per_s[k], 5e-3 * rate);

    // Truth for the window the analysis actually used.
    const auto eta_h_truth = ideal_window_readoff(o, k, r.window_start_strain, 0.2);
    ASSERT_TRUE(eta_h_truth) << eta_h_truth.error().message;
    const double eta_inf_truth = truth.eta_inf_window_per_reversal[k];
    const double eta_c_truth = eta_inf_truth - *eta_h_truth;

    const double sys_h = systematic_bound_hydro(c, b, r.window_start_strain);
    const double sys_inf = systematic_bound_steady(c, b, r);
    const double se_h =
        std::hypot(expected_stderr(b, r.diagnostics.hydro_samples),
                   expected_span_stderr(c, b, r, r.eta_H, 0.2 - r.window_start_strain));
    const double se_inf = expected_stderr(b, r.diagnostics.steady_samples);

    // 1. Against the REPORTED standard errors: 5 sigma (a false failure ~ 6e-7 per check) plus
    //    the deterministic budget.
    EXPECT_NEAR(r.eta_H, *eta_h_truth, 5.0 * r.eta_H_stderr + sys_h);
    EXPECT_NEAR(r.eta_inf, eta_inf_truth, 5.0 * r.eta_inf_stderr + sys_inf);
    EXPECT_NEAR(r.eta_C, eta_c_truth, 5.0 * r.eta_C_stderr + sys_h + sys_inf);
    // 2. Against the standard errors EXPECTED from the noise level and the window's sample count
    //    (independent of the analysis' own error estimate).
    EXPECT_NEAR(r.eta_H, *eta_h_truth, 5.0 * se_h + sys_h);
    EXPECT_NEAR(r.eta_inf, eta_inf_truth, 5.0 * se_inf + sys_inf);
    EXPECT_NEAR(r.eta_C, eta_c_truth, 5.0 * std::hypot(se_h, se_inf) + sys_h + sys_inf);
    // 3. docs/physics.md §7.6: eta_H within 1 %.
    EXPECT_NEAR(r.eta_H, *eta_h_truth, 0.01 * *eta_h_truth);
    // 4. The reported standard error is of the right size when there is noise: block averaging
    //    over >= 16 blocks has ~18 % scatter per level and keeps the largest level, and short
    //    blocks under-estimate AR(1) errors by up to ~20 %; [0.5, 2.5] x expected holds all that.
    //    Where the lag transient inside the window is not small against the noise (5 1/s), block
    //    averaging rightly counts it as correlated scatter and the upper bound does not apply.
    if (o.torque_noise_V > 0.0) {
      EXPECT_GT(r.eta_H_stderr, 0.5 * se_h);
      if (lag_bound_hydro(c, r.window_start_strain) < 0.5 * se_h) {
        EXPECT_LT(r.eta_H_stderr, 2.5 * se_h);
      }
      EXPECT_GT(r.eta_inf_stderr, 0.5 * se_inf);
      EXPECT_LT(r.eta_inf_stderr, 2.5 * se_inf);
    }
    // The window starts where the masks allow: at 0.01, or later by the end of the motor ramp
    // (half of it after the reversal) widened by half the local-rate window and two samples, or
    // by the 5 tau transducer mask.
    EXPECT_GE(r.window_start_strain, 0.01);
    const double mask_end_s =
        std::max(0.5 * o.motor_lag_s + 0.5 * r.diagnostics.rate_window_s + 2.0 / o.sample_rate_hz,
                 5.0 * truth.torque_time_constant_s + 1.0 / o.sample_rate_hz);
    EXPECT_LE(r.window_start_strain, std::max(0.01, rate * mask_end_s) + 1e-9);
  }
  // Across reversals: the mean of the per-reversal values, against the mean of their truths.
  double truth_mean = 0.0, worst_sys = 0.0;
  for (std::size_t k = 0; k < res.reversals.size(); ++k) {
    const double start = res.reversals[k].window_start_strain;
    truth_mean += *ideal_window_readoff(o, k, start, 0.2);
    worst_sys = std::max(worst_sys, systematic_bound_hydro(c, b, start));
  }
  truth_mean /= static_cast<double>(res.reversals.size());
  const ReversalRecord& first = res.reversals[0];
  const double se_h_mean =
      std::hypot(expected_stderr(b, first.diagnostics.hydro_samples),
                 expected_span_stderr(c, b, first, first.eta_H, 0.2 - first.window_start_strain)) /
      std::sqrt(static_cast<double>(res.reversals.size()));
  EXPECT_NEAR(res.summary.eta_H, truth_mean, 5.0 * se_h_mean + worst_sys);
  EXPECT_NEAR(res.summary.shear_rate_1_per_s, rate, 5e-3 * rate);
  EXPECT_EQ(res.summary.n_reversals, truth.reversal_times_s.size());
  // Drift: removed when there was some.
  if (o.torque_drift_V_per_s != 0.0) {
    EXPECT_TRUE(res.drift_removed);
  }
}

INSTANTIATE_TEST_SUITE_P(
    LinRates, RecoveryAcrossRatesAndNoise,
    ::testing::Combine(::testing::Values(0.5, 1.0, 2.0, 5.0), ::testing::Values(0u, 1u, 2u)),
    [](const ::testing::TestParamInfo<std::tuple<double, std::size_t>>& param_info) {
      const double rate = std::get<0>(param_info.param);
      const std::string r = rate < 1.0 ? "0p5" : std::to_string(static_cast<int>(rate));
      return "rate_" + r + "_" + kNoiseLevels[std::get<1>(param_info.param)].name;
    });

TEST(SyntheticRecovery, NewtonianFluidGivesZeroContactPart) {
  // docs/physics.md §7.6 test 1: eta_C = 0 through the full instrument model; eta_H = eta_inf.
  const auto profile = bundled_profile();
  const SyntheticReversalOptions o{.shear_rate_1_per_s = 2.0,
                                   .legs = 3,
                                   .eta_H = 40.0,
                                   .eta_C = 0.0,
                                   .torque_noise_V = 1e-3,
                                   .strain_noise_V = 1e-3,
                                   .seed = 7};
  RecoveryCase c;
  ASSERT_TRUE(run_pipeline(o, profile, c));
  const Budget b = budget(c);
  for (const ReversalRecord& r : c.result.reversals) {
    EXPECT_NEAR(r.eta_C, 0.0, 5.0 * r.eta_C_stderr + 2.0 * systematic_bound_hydro(c, b, 0.02));
    EXPECT_NEAR(r.eta_H, 40.0, 5.0 * r.eta_H_stderr + systematic_bound_hydro(c, b, 0.02));
  }
}

TEST(SyntheticRecovery, ShortRecoveryDelayBiasesEtaHExactlyAsTheWindowTruthSays) {
  // docs/physics.md §7.6 test 2 with gamma_d = 0.1: contacts rebuild inside the window, eta_H read
  // off is above the material eta_H by eta_C <g>_window, and the estimate follows the window
  // truth, not the parameter.
  const auto profile = bundled_profile();
  const SyntheticReversalOptions o{.shear_rate_1_per_s = 1.0,
                                   .legs = 3,
                                   .recovery_delay_strain = 0.1,
                                   .torque_noise_V = 1e-3,
                                   .strain_noise_V = 1e-3,
                                   .seed = 11};
  RecoveryCase c;
  ASSERT_TRUE(run_pipeline(o, profile, c));
  const Budget b = budget(c);
  for (std::size_t k = 0; k < c.result.reversals.size(); ++k) {
    const ReversalRecord& r = c.result.reversals[k];
    const auto truth = ideal_window_readoff(o, k, r.window_start_strain, 0.2);
    ASSERT_TRUE(truth);
    // The bias is ~ 30 * 0.035 = 1.06: the estimate is far closer to the window truth than to
    // the material eta_H. (Its standard error is ~0.25, not ~0.003: block averaging counts the
    // rise of eta_rev across the window as correlated scatter.)
    EXPECT_GT(*truth - o.eta_H, 0.9);
    EXPECT_LT(std::abs(r.eta_H - *truth), 0.1 * std::abs(r.eta_H - o.eta_H));
    // ... and the window truth is recovered.
    EXPECT_NEAR(r.eta_H, *truth,
                5.0 * r.eta_H_stderr + systematic_bound_hydro(c, b, r.window_start_strain));
  }
}

TEST(SyntheticRecovery, EveryWriterRoundTripsToTheSameAnswer) {
  // "writing any supported format": the same trace through CSV, TDMS and HDF5 gives the same
  // read-off. CSV holds 10 significant digits, far below the 0.3 mV ADC step, so all three agree
  // to 1e-6 relative.
  const auto profile = bundled_profile();
  const SyntheticReversalOptions o{.shear_rate_1_per_s = 5.0,
                                   .legs = 2,
                                   .sample_rate_hz = 2000.0,
                                   .torque_noise_V = 1e-3,
                                   .strain_noise_V = 1e-3,
                                   .seed = 3};
  auto trace = synthesize_reversal(o, profile);
  ASSERT_TRUE(trace);
  const auto dir = shearrev::testing::scratch_dir("synth_formats");
  std::vector<double> eta_h;
  for (const char* ext : {".csv", ".tdms", ".h5"}) {
    SCOPED_TRACE(ext);
    const auto path = dir / (std::string("trace") + ext);
    const Status written = io::write_any(trace->dataset, path);
    ASSERT_TRUE(written) << written.error().message;
    auto data = io::read_any(path);
    ASSERT_TRUE(data) << data.error().message;
    ASSERT_FALSE(data->blocks.empty());
    auto calibrated = calibration::calibrate_block(data->blocks[0], profile, path.string());
    ASSERT_TRUE(calibrated) << calibrated.error().message;
    auto result = analyze_reversals(*calibrated, ReversalOptions{.eta0_Pa_s = o.eta0_Pa_s});
    ASSERT_TRUE(result) << result.error().message;
    ASSERT_EQ(result->reversals.size(), 1u);
    eta_h.push_back(result->reversals[0].eta_H);
  }
  EXPECT_NEAR(eta_h[1], eta_h[0], 1e-6 * eta_h[0]);
  EXPECT_NEAR(eta_h[2], eta_h[0], 1e-6 * eta_h[0]);
  std::filesystem::remove_all(dir);
}

// The options of the bundled example, exactly as the command in data/README.md gives them.
SyntheticReversalOptions bundled_example_options() {
  return SyntheticReversalOptions{.shear_rate_1_per_s = 2.0,
                                  .legs = 4,
                                  .sample_rate_hz = 5000.0,
                                  .eta0_Pa_s = 0.98,
                                  .eta_H = 20.0,
                                  .eta_C = 30.0,
                                  .temperature_C = 20.0,
                                  .torque_drift_V_per_s = 2e-5,
                                  .mains_hum_V = 0.5e-3,
                                  .torque_noise_V = 2e-3,
                                  .strain_noise_V = 0.3e-3,
                                  .noise_ar1 = 0.5,
                                  .seed = 2015};
}

TEST(BundledExample, IsReproducedByTheCommandInTheDataReadme) {
  const auto path =
      shearrev::testing::source_dir() / "data" / "example" / "silica_reversal_2per_s.csv";
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  auto file = io::read_any(path);
  ASSERT_TRUE(file) << file.error().message;
  const auto profile = bundled_profile();
  auto regenerated = synthesize_reversal(bundled_example_options(), profile);
  ASSERT_TRUE(regenerated);
  const Block& block = file->blocks.at(0);
  EXPECT_EQ(block.properties.get_number("temperature_C"), 20.0);
  EXPECT_EQ(block.properties.get_number("sample_rate_hz"), 5000.0);
  for (const Channel& expected : regenerated->dataset.blocks[0].channels) {
    const Channel* got = block.find_channel(expected.name);
    ASSERT_NE(got, nullptr) << expected.name;
    ASSERT_EQ(got->samples.size(), expected.samples.size()) << expected.name;
    for (std::size_t k = 0; k < got->samples.size(); ++k) {
      // The CSV keeps 10 significant digits: 5e-10 relative, and never more than a few 1e-12 V
      // here (|V| < 5 V).
      ASSERT_NEAR(got->samples[k], expected.samples[k],
                  5e-10 * std::abs(expected.samples[k]) + 1e-15)
          << expected.name << " sample " << k;
    }
  }
}

TEST(BundledExample, AnalysisRecoversItsTruth) {
  const auto path =
      shearrev::testing::source_dir() / "data" / "example" / "silica_reversal_2per_s.csv";
  auto file = io::read_any(path);
  ASSERT_TRUE(file) << file.error().message;
  const auto profile = bundled_profile();
  RecoveryCase c;
  ASSERT_TRUE(run_pipeline(bundled_example_options(), profile, c));
  auto calibrated = calibration::calibrate_block(file->blocks.at(0), profile, path.string());
  ASSERT_TRUE(calibrated) << calibrated.error().message;
  auto result = analyze_reversals(*calibrated, ReversalOptions{.eta0_Pa_s = 0.98});
  ASSERT_TRUE(result) << result.error().message;
  ASSERT_EQ(result->reversals.size(), 3u);
  const Budget b = budget(c);
  for (std::size_t k = 0; k < 3; ++k) {
    const ReversalRecord& r = result->reversals[k];
    const auto eta_h = ideal_window_readoff(c.options, k, r.window_start_strain, 0.2);
    ASSERT_TRUE(eta_h);
    // Same budget as the recovery tests: 5 reported standard errors plus the systematic terms.
    EXPECT_NEAR(r.eta_H, *eta_h,
                5.0 * r.eta_H_stderr + systematic_bound_hydro(c, b, r.window_start_strain));
    EXPECT_NEAR(r.eta_inf, c.trace.truth.eta_inf_window_per_reversal[k],
                5.0 * r.eta_inf_stderr + systematic_bound_steady(c, b, r));
  }
  EXPECT_TRUE(result->drift_removed);
}

}  // namespace
}  // namespace shearrev::reversal
