// Monte Carlo check of the reported standard errors: over many seeds of the synthetic
// generator, the interval estimate +- 1.96 stderr must contain the truth 95 % of the time for
// eta_H and eta_C, within the two-sided 99.9 % binomial interval.
//
// Seeds: 200 by default (400 reversals). Under AddressSanitizer (the asan preset, ~10x slower)
// the default is 50 so the suite stays within the CI budget. SHEARREV_MC_SEEDS=N overrides
// both, e.g. for a long validation run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "calibration/calibrate.hpp"
#include "reversal/analysis.hpp"
#include "reversal/synthetic.hpp"

namespace shearrev::reversal {
namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr int kDefaultSeeds = 50;
#else
constexpr int kDefaultSeeds = 200;
#endif

int seed_count() {
  const char* env = std::getenv("SHEARREV_MC_SEEDS");
  if (env != nullptr) {
    const int n = std::atoi(env);
    if (n > 0) return n;
  }
  return kDefaultSeeds;
}

/// Smallest lo and largest hi with P(X < lo) <= alpha/2 and P(X > hi) <= alpha/2 for
/// X ~ Binomial(n, p): the acceptance region of a two-sided level-alpha test.
struct BinomialInterval {
  int lo = 0, hi = 0;
};
BinomialInterval binomial_interval(int n, double p, double alpha) {
  auto pmf = [&](int k) {
    return std::exp(std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0) +
                    k * std::log(p) + (n - k) * std::log1p(-p));
  };
  BinomialInterval out{0, n};
  double tail = 0.0;
  while (out.lo < n && tail + pmf(out.lo) <= 0.5 * alpha) tail += pmf(out.lo++);
  tail = 0.0;
  while (out.hi > 0 && tail + pmf(out.hi) <= 0.5 * alpha) tail += pmf(out.hi--);
  return out;
}

TEST(BinomialInterval, MatchesTheNormalApproximationForLargeN) {
  // n = 400, p = 0.95: mean 380, sd 4.36; 99.9 % two-sided is about +-3.29 sd = [365.7, 394.3]
  // (the exact interval is a little asymmetric because the distribution is skewed).
  const auto b = binomial_interval(400, 0.95, 1e-3);
  EXPECT_GE(b.lo, 364);
  EXPECT_LE(b.lo, 368);
  EXPECT_GE(b.hi, 392);
  EXPECT_LE(b.hi, 396);
}

TEST(StandardErrorCoverage, NinetyFivePercentIntervalsCoverTheTruthAtTheStatedRate) {
  // The bundled ARES-G2 profile's constants (calibration/ares_g2_cone25mm_0.1rad.toml) with the
  // true offsets given as numbers: offset estimation from the baseline is a common error of a
  // whole trace that no per-window standard error claims to include, so it is left out here
  // (the recovery test budgets for it separately).
  calibration::InstrumentProfile profile;
  profile.name = "coverage";
  profile.valid_from = "2015-01-01";
  profile.torque = {.column = "torque_V",
                    .gain_N_m_per_V = 5.0e-4,
                    .offset = {.automatic = false, .volts = 0.0125},
                    .time_constant_s = 0.5e-3};
  profile.strain = {.column = "strain_V",
                    .gain_rad_per_V = 0.125,
                    .offset = {.automatic = false, .volts = -0.0371}};
  const calibration::CalibrationOptions calibration_options{.remove_drift = false};

  // Correlated noise (AR(1), phi = 0.5) is the case block averaging exists for. 2 kHz and two
  // reversals keep one run at ~29 000 samples. 2 mV torque noise is 0.125 in eta per sample,
  // i.e. a window standard error ~ 0.016, 6x the ADC step (0.019/sqrt(12) per sample, dithered).
  SyntheticReversalOptions o{.shear_rate_1_per_s = 2.0,
                             .legs = 3,
                             .sample_rate_hz = 2000.0,
                             .torque_noise_V = 2e-3,
                             .strain_noise_V = 0.3e-3,
                             .noise_ar1 = 0.5};
  const int seeds = seed_count();
  int n = 0, covered_h = 0, covered_c = 0;
  double sum_z_h = 0.0, sum_z2_h = 0.0;
  for (int s = 0; s < seeds; ++s) {
    o.seed = 90000 + static_cast<std::uint64_t>(s);
    auto trace = synthesize_reversal(o, profile);
    ASSERT_TRUE(trace) << trace.error().message;
    auto calibrated =
        calibration::calibrate_block(trace->dataset.blocks[0], profile, "mc", calibration_options);
    ASSERT_TRUE(calibrated) << calibrated.error().message;
    auto result = analyze_reversals(*calibrated, ReversalOptions{.eta0_Pa_s = o.eta0_Pa_s});
    ASSERT_TRUE(result) << "seed " << o.seed << ": " << result.error().message;
    ASSERT_EQ(result->reversals.size(), 2u);
    for (std::size_t k = 0; k < result->reversals.size(); ++k) {
      const ReversalRecord& r = result->reversals[k];
      // Truth as the read-off defines it, for the window the analysis actually used.
      const auto eta_h = ideal_window_readoff(o, k, r.window_start_strain, 0.2);
      ASSERT_TRUE(eta_h) << eta_h.error().message;
      const double eta_c = trace->truth.eta_inf_window_per_reversal[k] - *eta_h;
      ++n;
      const double z_h = (r.eta_H - *eta_h) / r.eta_H_stderr;
      const double z_c = (r.eta_C - eta_c) / r.eta_C_stderr;
      covered_h += std::abs(z_h) <= 1.96 ? 1 : 0;
      covered_c += std::abs(z_c) <= 1.96 ? 1 : 0;
      sum_z_h += z_h;
      sum_z2_h += z_h * z_h;
    }
  }
  const auto bounds = binomial_interval(n, 0.95, 1e-3);
  RecordProperty("reversals", n);
  RecordProperty("covered_eta_H", covered_h);
  RecordProperty("covered_eta_C", covered_c);
  std::printf(
      "coverage over %d reversals (%d seeds): eta_H %d, eta_C %d; 99.9 %% acceptance "
      "[%d, %d]; z(eta_H) mean %.3f rms %.3f\n",
      n, seeds, covered_h, covered_c, bounds.lo, bounds.hi, sum_z_h / n, std::sqrt(sum_z2_h / n));
  EXPECT_GE(covered_h, bounds.lo);
  EXPECT_LE(covered_h, bounds.hi);
  EXPECT_GE(covered_c, bounds.lo);
  EXPECT_LE(covered_c, bounds.hi);
  // No bias: the mean of z has standard error ~ 1/sqrt(n); 4 of them.
  EXPECT_NEAR(sum_z_h / n, 0.0, 4.0 / std::sqrt(static_cast<double>(n)));
}

// A simulation-like trace: exact strain, no instrument noise, and what varies is the
// suspension. Each leg k has its own hydrodynamic plateau h_k and contact level c_k (a packing's
// reversal-to-reversal variation), and the contact stress fluctuates (AR(1) in strain, amplitude
// A, correlation strain ell) in proportion to how far the contacts have recovered:
//   eta_rev(gamma) = h_k + g(gamma) (c_k + A x(gamma)),  g = 1 - exp(-max(0, gamma - gd) / gc).
// The numbers resemble the simulator's seed point (data/sim/README.md: per-reversal eta_H
// scatter 0.6-1.4 around ~14, eta_inf scatter 23-32 around ~95). Truth: the ensemble mean of the
// window means, h + c W(lo, hi) with W the window mean of g (x has zero mean).
struct SimulationLike {
  int legs = 13;  // 12 reversals
  double leg_strain = 1.5, rate = 1.0, dt_s = 5e-4, eta0 = 1.0;
  double h = 14.0, h_sd = 1.0, c = 70.0, c_sd = 10.0, amplitude = 25.0, ell = 0.3;
  double gd = 0.15, gc = 0.3;
  [[nodiscard]] double g(double gamma) const {
    return 1.0 - std::exp(-std::max(0.0, gamma - gd) / gc);
  }
  [[nodiscard]] double window_mean_g(double lo, double hi) const {
    const int m = 20000;
    double sum = 0.0;
    for (int i = 0; i <= m; ++i) sum += (i == 0 || i == m ? 0.5 : 1.0) * g(lo + (hi - lo) * i / m);
    return sum / m;
  }
  [[nodiscard]] calibration::CalibratedTrace trace(std::uint64_t seed) const {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> gauss(0.0, 1.0);
    const double rest = 0.5, t_leg = leg_strain / rate;
    const auto n_rest = static_cast<std::size_t>(rest / dt_s);
    const auto n_leg = static_cast<std::size_t>(std::llround(t_leg / dt_s));
    const double rho = std::exp(-rate * dt_s / ell);
    calibration::CalibratedTrace tr;
    std::vector<double> times;
    double x = gauss(rng), corner = 0.0, t = 0.0;
    auto push = [&](double stress, double strain) {
      times.push_back(t);
      tr.stress_Pa.push_back(stress);
      tr.strain.push_back(strain);
      t += dt_s;
    };
    for (std::size_t i = 0; i < n_rest; ++i) push(0.0, 0.0);
    tr.motion_start_index = times.size();
    for (int k = 0; k < legs; ++k) {
      const double direction = k % 2 == 0 ? 1.0 : -1.0;
      const double h_k = h + h_sd * gauss(rng), c_k = c + c_sd * gauss(rng);
      for (std::size_t i = k == 0 ? 1 : 0; i < n_leg; ++i) {
        const double gamma = rate * dt_s * static_cast<double>(i);
        x = rho * x + std::sqrt(1.0 - rho * rho) * gauss(rng);
        const double eta = h_k + g(gamma) * (c_k + amplitude * x);
        push(eta0 * direction * rate * eta, corner + direction * gamma);
      }
      corner += direction * leg_strain;
    }
    push(0.0, corner);  // the apex of the last leg, then rest
    tr.motion_end_index = times.size();
    for (std::size_t i = 0; i < n_rest; ++i) push(0.0, corner);
    tr.time_s = std::move(times);
    tr.has_baseline_before = tr.has_baseline_after = true;
    return tr;
  }
};

// P(|T| <= x) for Student's t with nu degrees of freedom (Simpson's rule on the density).
double student_t_coverage(double x, double nu) {
  const int m = 4000;
  const double c = std::exp(std::lgamma(0.5 * (nu + 1.0)) - std::lgamma(0.5 * nu)) /
                   std::sqrt(nu * std::acos(-1.0));
  const auto f = [&](double t) { return c * std::pow(1.0 + t * t / nu, -0.5 * (nu + 1.0)); };
  double sum = f(0.0) + f(x);
  for (int i = 1; i < m; ++i) sum += (i % 2 == 1 ? 4.0 : 2.0) * f(x * i / m);
  return 2.0 * sum * x / (3.0 * m);
}

TEST(StandardErrorCoverage,
     OnASimulationLikeTraceTheReversalsSpreadCoversTheTruthAndTheNoiseModelOverStatesIt) {
  const SimulationLike model;
  const ReversalOptions windows{.eta0_Pa_s = model.eta0};
  const double truth_h = model.h + model.c * model.window_mean_g(windows.hydro_window_min_strain,
                                                                 windows.hydro_window_max_strain);
  const double truth_inf =
      model.h + model.c * model.window_mean_g((1.0 - windows.steady_fraction) * model.leg_strain,
                                              model.leg_strain);
  const double truth_c = truth_inf - truth_h;
  ReversalOptions spread = windows;
  spread.remove_stress_offset = false;  // as simulated_trace_options: no instrument offset
  spread.across_reversal_errors = AcrossReversalErrors::kSpread;
  ReversalOptions pooled = spread;
  pooled.across_reversal_errors = AcrossReversalErrors::kSpreadOrPooled;
  const int seeds = seed_count();
  int covered_h = 0, covered_c = 0, covered_pooled_h = 0;
  double ratio_h = 0.0, ratio_inf = 0.0, sum_z_h = 0.0;
  for (int s = 0; s < seeds; ++s) {
    const calibration::CalibratedTrace trace = model.trace(70000 + static_cast<std::uint64_t>(s));
    auto a = analyze_reversals(trace, spread);
    auto b = analyze_reversals(trace, pooled);
    ASSERT_TRUE(a) << a.error().message;
    ASSERT_TRUE(b) << b.error().message;
    ASSERT_EQ(a->summary.n_reversals, 12u);
    const ReversalSummary& x = a->summary;
    const ReversalSummary& y = b->summary;
    // The same read-off: the mode changes the errors only.
    ASSERT_EQ(x.eta_H, y.eta_H);
    ASSERT_EQ(x.eta_C, y.eta_C);
    covered_h += std::abs(x.eta_H - truth_h) <= 1.96 * x.eta_H_stderr ? 1 : 0;
    sum_z_h += (x.eta_H - truth_h) / x.eta_H_stderr;
    covered_c += std::abs(x.eta_C - truth_c) <= 1.96 * x.eta_C_stderr ? 1 : 0;
    covered_pooled_h += std::abs(y.eta_H - truth_h) <= 1.96 * y.eta_H_stderr ? 1 : 0;
    ratio_h += y.eta_H_stderr / x.eta_H_stderr / seeds;
    // Each reversal's error is the group's scatter: sqrt(n) times the summary's.
    for (const ReversalRecord& r : a->reversals) {
      ASSERT_NEAR(r.eta_H_stderr, x.eta_H_stderr * std::sqrt(12.0), 1e-9 * r.eta_H_stderr);
    }
    double model_inf = 0.0;
    for (const ReversalRecord& r : b->reversals) model_inf += r.eta_inf_stderr / 12.0;
    ratio_inf += model_inf / (x.eta_inf_stderr * std::sqrt(12.0)) / seeds;
  }
  // 12 reversals: the spread's standardised error is Student's t with 11 degrees of freedom.
  const double p = student_t_coverage(1.96, 11.0);
  const auto bounds = binomial_interval(seeds, p, 1e-3);
  std::printf(
      "simulation-like traces (%d seeds, 12 reversals): 1.96-stderr coverage eta_H %d, eta_C %d "
      "(expected %.3f, 99.9 %% acceptance [%d, %d]); larger-of-spread-and-pooled eta_H %d, its "
      "error %.2fx the spread's; per-reversal eta_inf noise model %.2fx the scatter\n",
      seeds, covered_h, covered_c, p, bounds.lo, bounds.hi, covered_pooled_h, ratio_h, ratio_inf);
  RecordProperty("covered_eta_H", covered_h);
  RecordProperty("covered_eta_C", covered_c);
  RecordProperty("covered_pooled_eta_H", covered_pooled_h);
  EXPECT_GE(covered_h, bounds.lo);
  EXPECT_LE(covered_h, bounds.hi);
  EXPECT_GE(covered_c, bounds.lo);
  EXPECT_LE(covered_c, bounds.hi);
  EXPECT_NEAR(sum_z_h / seeds, 0.0, 4.0 / std::sqrt(static_cast<double>(seeds)));  // no bias
  // The default's noise model, measured on the steady window where the contacts fluctuate,
  // over-states eta_H's error (1.79x at 200 seeds, 1.81x at 1000; it covers 199 / 200 and
  // 997 / 1000) and under-states each reversal's eta_inf error (0.09x its scatter): why a
  // simulated trace is read with the spread.
  EXPECT_GT(ratio_h, 1.5);
  EXPECT_LT(ratio_inf, 0.5);
}

}  // namespace
}  // namespace shearrev::reversal
