// Monte Carlo check of the reported standard errors: over many seeds of the synthetic
// generator, the interval estimate +- 1.96 stderr must contain the truth 95 % of the time for
// eta_H and eta_C, within the two-sided 99.9 % binomial interval.
//
// Seeds: 200 by default (400 reversals). Under AddressSanitizer (the asan preset, ~10x slower)
// the default is 50 so the suite stays within the CI budget. SHEARREV_MC_SEEDS=N overrides
// both, e.g. for a long validation run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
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

}  // namespace
}  // namespace shearrev::reversal
