// Read-off accuracy at the rates where thickening happens (issue 11): synthetic raw voltages
// through a lagging instrument (first-order motor 4 ms, first-order transducer 2 ms, 16-bit ADC
// at 2 kHz, white noise) with an eta_rev(gamma) that already rises inside the hydrodynamic
// window (contact recovery from gamma_d = 0.1 < 0.2), calibrated and read off with the defaults
// (measured-rate normalisation, lag deconvolution).
//
// Truth: the material law averaged uniformly over strain, eta_H over 0.01..0.2 and eta_inf over
// the last 10 % of the leg, i.e. SyntheticTruth::eta_*_material, which does not depend on the
// instrument model (an independent check of the read-off, unlike the generator's nominal-rate
// window values).
//
// Seeds: 200 per rate by default (800 traces); 40 under AddressSanitizer; SHEARREV_MC_SEEDS=N
// overrides.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "calibration/calibrate.hpp"
#include "calibration/profile_toml.hpp"
#include "reversal/analysis.hpp"
#include "reversal/synthetic.hpp"
#include "test_paths.hpp"

namespace shearrev::reversal {
namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr int kDefaultSeeds = 40;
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

calibration::InstrumentProfile lagging_profile() {
  auto p = calibration::load_profile(shearrev::testing::source_dir() / "calibration" /
                                     "ares_g2_cone25mm_0.1rad.toml");
  EXPECT_TRUE(p) << p.error().message;
  calibration::InstrumentProfile profile = p ? *p : calibration::InstrumentProfile{};
  profile.torque.time_constant_s = 2e-3;  // the transducer of the instrument model below
  profile.torque.time_constant_given = true;
  return profile;
}

SyntheticReversalOptions lagging_instrument(double rate, std::uint64_t seed) {
  return SyntheticReversalOptions{.shear_rate_1_per_s = rate,
                                  .legs = 6,
                                  .sample_rate_hz = 2000.0,
                                  .recovery_delay_strain = 0.1,
                                  .motor_response = MotorResponse::kFirstOrder,
                                  .motor_lag_s = 4e-3,
                                  .transducer_lag = true,
                                  .torque_noise_V = 1e-3,
                                  .strain_noise_V = 0.2e-3,
                                  .seed = seed};
}

struct Outcome {
  ReversalResult result;
  SyntheticTruth truth;
};

::testing::AssertionResult read_off(const SyntheticReversalOptions& o,
                                    const calibration::InstrumentProfile& profile,
                                    const ReversalOptions& options, Outcome& out) {
  auto trace = synthesize_reversal(o, profile);
  if (!trace) return ::testing::AssertionFailure() << trace.error().message;
  auto calibrated = calibration::calibrate_block(trace->dataset.blocks[0], profile, "synthetic");
  if (!calibrated) return ::testing::AssertionFailure() << calibrated.error().message;
  auto result = analyze_reversals(*calibrated, options);
  if (!result) return ::testing::AssertionFailure() << result.error().message;
  out.result = std::move(*result);
  out.truth = trace->truth;
  return ::testing::AssertionSuccess();
}

struct RateTally {
  int n = 0;
  int covered_h = 0, covered_c = 0;
  double sum_err_h = 0, sum_err2_h = 0, sum_err_c = 0, sum_err2_c = 0;
  double sum_se_h = 0, sum_se_c = 0;
  double worst_rel_h = 0, worst_rel_c = 0;
  void add(double err_h, double se_h, double err_c, double se_c, double truth_h, double truth_c) {
    ++n;
    covered_h += std::abs(err_h) < 2.0 * se_h ? 1 : 0;
    covered_c += std::abs(err_c) < 2.0 * se_c ? 1 : 0;
    sum_err_h += err_h;
    sum_err2_h += err_h * err_h;
    sum_err_c += err_c;
    sum_err2_c += err_c * err_c;
    sum_se_h += se_h;
    sum_se_c += se_c;
    worst_rel_h = std::max(worst_rel_h, std::abs(err_h) / truth_h);
    worst_rel_c = std::max(worst_rel_c, std::abs(err_c) / truth_c);
  }
  [[nodiscard]] double scatter(double sum, double sum2) const {
    const double m = sum / n;
    return std::sqrt(std::max(0.0, (sum2 - n * m * m) / (n - 1)));
  }
};

TEST(InstrumentDynamics, ReadOffIsAccurateAndItsErrorsHonestFromHalfToFivePerSecond) {
  const auto profile = lagging_profile();
  const int seeds = seed_count();
  for (double rate : {0.5, 1.0, 2.0, 5.0}) {
    SCOPED_TRACE("rate " + std::to_string(rate));
    RateTally tally;
    for (int s = 0; s < seeds; ++s) {
      const auto o = lagging_instrument(rate, 7000 + static_cast<std::uint64_t>(s));
      Outcome out;
      ASSERT_TRUE(read_off(o, profile, ReversalOptions{.eta0_Pa_s = o.eta0_Pa_s}, out))
          << "seed " << o.seed;
      const ReversalSummary& sum = out.result.summary;
      ASSERT_EQ(sum.n_reversals, 5u);
      const double truth_h = out.truth.eta_H_material;
      const double truth_c = out.truth.eta_C_material;
      tally.add(sum.eta_H - truth_h, sum.eta_H_stderr, sum.eta_C - truth_c, sum.eta_C_stderr,
                truth_h, truth_c);
      // The window starts at 0.01 at every rate: no adaptive start, no warning.
      for (const ReversalRecord& r : out.result.reversals) {
        EXPECT_NEAR(r.window_start_strain, 0.01, 2.0 * rate / 2000.0) << "seed " << o.seed;
      }
    }
    const double mean_h = tally.sum_err_h / tally.n;
    const double mean_c = tally.sum_err_c / tally.n;
    const double scatter_h = tally.scatter(tally.sum_err_h, tally.sum_err2_h);
    const double scatter_c = tally.scatter(tally.sum_err_c, tally.sum_err2_c);
    const double se_h = tally.sum_se_h / tally.n;
    const double se_c = tally.sum_se_c / tally.n;
    std::printf(
        "rate %.1f /s, %d traces: eta_H error %+.4f %% (worst %.3f %%), coverage(2 se) %.3f, "
        "se/scatter %.2f; eta_C error %+.4f %% (worst %.3f %%), coverage %.3f, se/scatter %.2f\n",
        rate, tally.n, 100.0 * mean_h / 21.07, 100.0 * tally.worst_rel_h,
        static_cast<double>(tally.covered_h) / tally.n, se_h / scatter_h, 100.0 * mean_c / 30.0,
        100.0 * tally.worst_rel_c, static_cast<double>(tally.covered_c) / tally.n,
        se_c / scatter_c);
    // Issue 11: every trace within 0.3 % (eta_H) and 1 % (eta_C) of the truth ...
    EXPECT_LT(tally.worst_rel_h, 0.003);
    EXPECT_LT(tally.worst_rel_c, 0.01);
    // ... |error| < 2 reported standard errors in at least 90 % of the traces ...
    EXPECT_GE(tally.covered_h, static_cast<int>(std::ceil(0.9 * tally.n)));
    EXPECT_GE(tally.covered_c, static_cast<int>(std::ceil(0.9 * tally.n)));
    // ... and the reported error no more than twice the observed scatter (not inflated).
    EXPECT_LT(se_h, 2.0 * scatter_h);
    EXPECT_LT(se_c, 2.0 * scatter_c);
  }
}

TEST(InstrumentDynamics, TheUncorrectedReadOffIsBiasedLowAtFivePerSecond) {
  // The same instrument read with the nominal rate and the 5-tau mask: the motor is still a few
  // per cent short of its rate where the mask ends (docs/physics.md §2.5), so eta_H comes out low
  // by more than the 0.3 % the corrected read-off keeps.
  const auto profile = lagging_profile();
  const auto o = lagging_instrument(5.0, 99);
  Outcome corrected, nominal;
  ASSERT_TRUE(read_off(o, profile, ReversalOptions{.eta0_Pa_s = o.eta0_Pa_s}, corrected));
  ASSERT_TRUE(read_off(o, profile,
                       ReversalOptions{.eta0_Pa_s = o.eta0_Pa_s,
                                       .rate_normalisation = RateNormalisation::kNominal,
                                       .lag_correction = false},
                       nominal));
  const double truth = corrected.truth.eta_H_material;
  EXPECT_LT(std::abs(corrected.result.summary.eta_H - truth), 0.003 * truth);
  EXPECT_LT(nominal.result.summary.eta_H, truth * (1.0 - 0.005));
  EXPECT_FALSE(corrected.result.reversals.empty());
  EXPECT_GT(nominal.result.reversals[0].window_start_strain, 0.04);
  EXPECT_NEAR(corrected.result.reversals[0].window_start_strain, 0.01, 5e-3);
}

}  // namespace
}  // namespace shearrev::reversal
