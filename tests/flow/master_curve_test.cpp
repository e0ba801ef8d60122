#include "flow/master_curve.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "calibration/solvent.hpp"
#include "flow/collapse.hpp"
#include "flow/synthetic.hpp"
#include "maxwell_spectrum.hpp"

namespace shearrev::flow {
namespace {

constexpr double kLn10 = 2.302585092994046;

// A master curve with structure (not a power law): log10 y = 1 + 0.5 tanh(1.2 (X - 1)) + 0.1 X.
double master(double log10_x) {
  return 1.0 + 0.5 * std::tanh(1.2 * (log10_x - 1.0)) + 0.1 * log10_x;
}

double true_log10_aT(double t_c, double tref_c, double ea_over_r = 6000.0) {
  return ea_over_r / kLn10 * (1.0 / (t_c + 273.15) - 1.0 / (tref_c + 273.15));
}

/// WLF truth: log10 a_T = -C1 (T - T_ref) / (C2 + T - T_ref), C1 = 8, C2 = 120 K.
double wlf_log10_aT(double t_c, double tref_c) {
  return -8.0 * (t_c - tref_c) / (120.0 + t_c - tref_c);
}

/// States at `temps`, 17 log-spaced x over 3 decades, noise sd `noise` in log10 y, shifted by
/// `law` (Arrhenius E_a/R = 6000 K unless given).
std::vector<ShiftState> tts_states(const std::vector<double>& temps, double tref, double noise,
                                   std::uint64_t seed, double decades = 3.0,
                                   double (*law)(double, double) = nullptr) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<ShiftState> states;
  for (double t : temps) {
    ShiftState s;
    s.label = std::to_string(t);
    s.temperature_C = t;
    const double la = law ? law(t, tref) : true_log10_aT(t, tref);
    for (int k = 0; k < 17; ++k) {
      const double lx = -1.0 + decades * k / 16.0;
      s.x.push_back(std::pow(10.0, lx));
      s.y.push_back(std::pow(10.0, master(lx + la) + noise * normal(rng)));
    }
    states.push_back(std::move(s));
  }
  return states;
}

TEST(HoudayerHartmann, IsNearOneForNoisyCopiesAndLargeForShiftedOnes) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<LogCurve> same, shifted;
  for (int c = 0; c < 6; ++c) {
    LogCurve a, b;
    for (int k = 0; k < 30; ++k) {
      const double x = 0.1 * k + 0.013 * c;
      a.log10_x.push_back(x);
      b.log10_x.push_back(x);
      const double y = master(x);
      a.log10_y.push_back(y + 0.01 * normal(rng));
      b.log10_y.push_back(y + 0.1 * c + 0.01 * normal(rng));
      a.log10_y_stderr.push_back(0.01);
      b.log10_y_stderr.push_back(0.01);
    }
    same.push_back(a);
    shifted.push_back(b);
  }
  auto q_same = houdayer_hartmann_quality(same);
  auto q_shift = houdayer_hartmann_quality(shifted);
  ASSERT_TRUE(q_same.has_value() && q_shift.has_value());
  ASSERT_TRUE(q_same->S && q_shift->S);
  // ~870 compared points: S of an exact collapse is 1 +- ~0.1 (chi^2 scatter, curvature of the
  // local line through a tanh adds a little); offsets of 0.1-0.5 decade at 0.01 noise -> S >> 100.
  EXPECT_NEAR(*q_same->S, 1.0, 0.3);
  EXPECT_GT(*q_shift->S, 100.0);
}

TEST(HoudayerHartmann, IsUndefinedWithoutOverlapOrWithOneCurve) {
  LogCurve a{"a", {0, 1, 2}, {0, 1, 2}, {0.1, 0.1, 0.1}};
  LogCurve b{"b", {5, 6, 7}, {0, 1, 2}, {0.1, 0.1, 0.1}};
  const std::vector<LogCurve> apart = {a, b}, one = {a};
  auto q = houdayer_hartmann_quality(apart);
  ASSERT_TRUE(q.has_value());
  EXPECT_FALSE(q->S.has_value());
  EXPECT_FALSE(q->note.empty());
  auto q1 = houdayer_hartmann_quality(one);
  ASSERT_TRUE(q1.has_value());
  EXPECT_FALSE(q1->S.has_value());
}

TEST(BuildMasterCurve, RecoversArrheniusHorizontalShiftsWithinTheirStderr) {
  const std::vector<double> temps = {0, 10, 20, 30, 40, 50, 60};
  const auto states = tts_states(temps, 20.0, 0.01, 11);
  auto result = build_master_curve(states, {.reference_temperature_C = 20.0});
  ASSERT_TRUE(result.has_value()) << result.error().message;
  for (const auto& s : result->shifts) {
    const double truth = true_log10_aT(s.temperature_C, 20.0);
    // 4.5 stderr: a 1-in-100000 miss for a correct stderr; the stderr itself must be small
    // (noise 0.01 over ~10 overlapping points of slope ~0.5: ~0.005).
    EXPECT_NEAR(s.log10_aT, truth, 4.5 * s.log10_aT_stderr + 1e-9) << s.label;
    EXPECT_LT(s.log10_aT_stderr, 0.02);
  }
  ASSERT_TRUE(result->quality_after[0].S && result->quality_before[0].S);
  EXPECT_LT(*result->quality_after[0].S, 3.0);
  EXPECT_GT(*result->quality_before[0].S, 30.0);
  ASSERT_TRUE(result->arrhenius.valid);
  EXPECT_NEAR(result->arrhenius.Ea_over_R_K, 6000.0, 5.0 * result->arrhenius.Ea_over_R_K_stderr);
  EXPECT_TRUE(result->wlf.valid) << result->wlf.note;
  EXPECT_FALSE(result->brief_report().empty());
}

TEST(BuildMasterCurve, AReferenceTemperatureBetweenStatesIsInterpolated) {
  const std::vector<double> temps = {0, 10, 20, 30, 40};
  const auto states = tts_states(temps, 25.0, 0.005, 5);
  auto result = build_master_curve(states, {.reference_temperature_C = 25.0});
  ASSERT_TRUE(result.has_value()) << result.error().message;
  EXPECT_DOUBLE_EQ(result->reference_temperature_C, 25.0);
  for (const auto& s : result->shifts) {
    EXPECT_NEAR(s.log10_aT, true_log10_aT(s.temperature_C, 25.0), 4.5 * s.log10_aT_stderr)
        << s.label;
    EXPECT_GT(s.log10_aT_stderr, 0.0) << "no state is the reference itself";
  }
}

TEST(BuildMasterCurve, VerticalShiftsUndoAnEta0ErrorAndHorizontalShiftsStayNearZero) {
  // docs/physics.md 7.6 item 3: WC flow curves, sigma* = 10 Pa, five temperatures through Cheng's
  // eta0(T) at C_m = 0.983; the assumed eta0 is off by c_T, so b_T must come out as 1/c_T.
  const std::vector<double> temps = {5, 15, 20, 30, 40};
  const std::vector<double> c = {1.3, 0.8, 1.0, 1.15, 0.7};
  SyntheticSweepOptions o;
  o.curve = {.model = {.sigma_star_Pa = 10.0},
             .volume_fraction = 0.52,
             .min_stress_Pa = 0.1,
             .max_stress_Pa = 1000.0,
             .n_points = 25,
             .relative_noise = 0.01,
             .seed = 21};
  o.temperatures_C = temps;
  o.eta0 = [](double t) { return *calibration::cheng_viscosity(0.983, t); };
  o.eta0_error_factors = c;
  auto sweep = synthetic_wc_sweep(o);
  ASSERT_TRUE(sweep.has_value()) << sweep.error().message;
  std::vector<ShiftState> states;
  for (std::size_t i = 0; i < temps.size(); ++i) {
    auto rel = relative_viscosity(sweep->curves[i], sweep->assumed_eta0_Pa_s[i]);
    ASSERT_TRUE(rel.has_value());
    states.push_back({rel->label, temps[i], rel->stress_Pa, rel->relative_viscosity, {}, {}, {}});
  }
  auto result = build_master_curve(states, {.vertical = true, .reference_temperature_C = 20.0});
  ASSERT_TRUE(result.has_value()) << result.error().message;
  for (std::size_t i = 0; i < temps.size(); ++i) {
    const auto& s = result->shifts[i];
    EXPECT_NEAR(s.log10_bT, std::log10(1.0 / c[i]), 4.5 * s.log10_bT_stderr + 1e-9) << s.label;
    EXPECT_NEAR(s.log10_aT, 0.0, 4.5 * s.log10_aT_stderr + 1e-9) << s.label;
    EXPECT_LT(s.log10_bT_stderr, 0.01);  // noise 0.0043 in log10, ~25 points per state
  }
  // A physics-driven collapse with the wrong eta0 is poor; with the true eta0 it is good.
  std::vector<RelativeViscosityCurve> wrong, right;
  for (std::size_t i = 0; i < temps.size(); ++i) {
    wrong.push_back(*relative_viscosity(sweep->curves[i], sweep->assumed_eta0_Pa_s[i]));
    right.push_back(*relative_viscosity(sweep->curves[i], sweep->true_eta0_Pa_s[i]));
  }
  auto q_wrong = collapse_relative_viscosity(wrong);
  auto q_right = collapse_relative_viscosity(right);
  ASSERT_TRUE(q_wrong.has_value() && q_right.has_value());
  EXPECT_GT(*q_wrong->quality.S, 10.0 * *q_right->quality.S);
  EXPECT_LT(*q_right->quality.S, 3.0);
}

TEST(BuildMasterCurve, FitsTwoChannelsWithSharedShifts) {
  // Maxwell model G' = w^2/(1+w^2), G'' = w/(1+w^2) (tau = 1 at T_ref), 3 decades per state.
  std::vector<ShiftState> states;
  std::mt19937_64 rng(8);
  std::normal_distribution<double> normal(0.0, 0.01);
  for (double t : {10.0, 20.0, 30.0, 40.0}) {
    ShiftState s;
    s.label = std::to_string(t);
    s.temperature_C = t;
    const double a = std::pow(10.0, true_log10_aT(t, 20.0));
    for (int k = 0; k < 17; ++k) {
      const double w = std::pow(10.0, -1.5 + 3.0 * k / 16.0);
      const double wr = a * w;
      s.x.push_back(w);
      s.y.push_back(wr * wr / (1 + wr * wr) * std::pow(10.0, normal(rng)));
      s.y2.push_back(wr / (1 + wr * wr) * std::pow(10.0, normal(rng)));
    }
    states.push_back(std::move(s));
  }
  auto result = build_master_curve(states, {.reference_temperature_C = 20.0});
  ASSERT_TRUE(result.has_value()) << result.error().message;
  ASSERT_EQ(result->quality_after.size(), 2u);
  for (const auto& s : result->shifts) {
    EXPECT_NEAR(s.log10_aT, true_log10_aT(s.temperature_C, 20.0), 4.5 * s.log10_aT_stderr + 1e-9);
  }
}

TEST(BuildMasterCurve, ShiftStderrCoversTheTruthAtTheNominalRate) {
  // 100 seeds x 4 non-reference shifts. A correct stderr covers the truth in 68.3 % of cases;
  // shifts of one seed are correlated (shared reference), so take 100 effective samples:
  // binomial sd 4.7 %, bounds at ~3 sd.
  int covered = 0, total = 0;
  for (std::uint64_t seed = 1; seed <= 100; ++seed) {
    const auto states = tts_states({0, 15, 30, 45, 60}, 30.0, 0.02, seed);
    auto result = build_master_curve(states, {.reference_temperature_C = 30.0});
    ASSERT_TRUE(result.has_value()) << result.error().message;
    for (const auto& s : result->shifts) {
      if (s.temperature_C == 30.0) continue;
      ++total;
      if (std::abs(s.log10_aT - true_log10_aT(s.temperature_C, 30.0)) < s.log10_aT_stderr)
        ++covered;
    }
  }
  const double fraction = static_cast<double>(covered) / total;
  EXPECT_GT(fraction, 0.683 - 0.14);
  EXPECT_LT(fraction, 0.683 + 0.14);
}

/// Fraction of |estimate - truth| < stderr over Monte Carlo seeds, for the laws' constants.
struct LawCoverage {
  int n = 0, c1 = 0, c2 = 0, ea = 0, c1_independent = 0;
};

TEST(BuildMasterCurve, WlfConstantsStderrCoversTheTruthAtTheNominalRate) {
  // 200 seeds of 7 states shifted by WLF (C1 = 8, C2 = 120 K) at T_ref = 30 C, 2 % noise.
  // Correct stderr: 68.3 % coverage; 200 independent seeds give a binomial sd of 3.3 %, so the
  // bounds at 0.683 +- 0.10 are 3 sd. The same shifts fitted as independent (fit_wlf_shifts,
  // the old way) cover C1 far less often: the shifts share the anchor's noise and the spline.
  LawCoverage cov;
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    const auto states =
        tts_states({0, 10, 20, 30, 40, 50, 60}, 30.0, 0.02, seed, 3.0, &wlf_log10_aT);
    auto result = build_master_curve(states, {.reference_temperature_C = 30.0});
    ASSERT_TRUE(result.has_value()) << result.error().message;
    ASSERT_TRUE(result->wlf.valid) << result->wlf.note;
    ++cov.n;
    if (std::abs(result->wlf.C1 - 8.0) < result->wlf.C1_stderr) ++cov.c1;
    if (std::abs(result->wlf.C2_K - 120.0) < result->wlf.C2_K_stderr) ++cov.c2;
    const WlfFit independent = fit_wlf_shifts(result->shifts, 30.0);
    if (std::abs(independent.C1 - 8.0) < independent.C1_stderr) ++cov.c1_independent;
  }
  const double f1 = static_cast<double>(cov.c1) / cov.n, f2 = static_cast<double>(cov.c2) / cov.n;
  const double fi = static_cast<double>(cov.c1_independent) / cov.n;
  EXPECT_GT(f1, 0.683 - 0.10);
  EXPECT_LT(f1, 0.683 + 0.10);
  EXPECT_GT(f2, 0.683 - 0.10);
  EXPECT_LT(f2, 0.683 + 0.10);
  EXPECT_LT(fi, f1) << "independent weighting should not cover better than the full covariance";
  RecordProperty("C1_coverage", std::to_string(f1));
  RecordProperty("C2_coverage", std::to_string(f2));
  RecordProperty("C1_coverage_independent", std::to_string(fi));
}

TEST(BuildMasterCurve, ArrheniusStderrCoversTheTruthAlsoWithAReferenceBetweenStates) {
  // Arrhenius shifts (E_a/R = 6000 K), reference at a measured state (30 C) and between states
  // (35 C, re-referenced through the Arrhenius line with the covariance carried along):
  // E_a/R and every re-referenced shift must cover the truth at 68.3 % (3 sd bounds as above;
  // the shifts of one seed are correlated, so their bound uses the 200 seeds, not 1400 values).
  for (double tref : {30.0, 35.0}) {
    int n = 0, ea = 0, shifts = 0, shifts_covered = 0;
    for (std::uint64_t seed = 1; seed <= 200; ++seed) {
      const auto states = tts_states({0, 10, 20, 30, 40, 50, 60}, tref, 0.02, seed);
      auto result = build_master_curve(states, {.reference_temperature_C = tref});
      ASSERT_TRUE(result.has_value()) << result.error().message;
      ASSERT_TRUE(result->arrhenius.valid) << result->arrhenius.note;
      ++n;
      if (std::abs(result->arrhenius.Ea_over_R_K - 6000.0) < result->arrhenius.Ea_over_R_K_stderr)
        ++ea;
      for (const auto& s : result->shifts) {
        if (s.log10_aT_stderr == 0.0) continue;  // the reference state itself
        ++shifts;
        if (std::abs(s.log10_aT - true_log10_aT(s.temperature_C, tref)) < s.log10_aT_stderr)
          ++shifts_covered;
      }
      ASSERT_EQ(result->log10_aT_covariance.size(), 49u);
    }
    const double fe = static_cast<double>(ea) / n;
    const double fs = static_cast<double>(shifts_covered) / shifts;
    EXPECT_GT(fe, 0.683 - 0.10) << "T_ref " << tref;
    EXPECT_LT(fe, 0.683 + 0.10) << "T_ref " << tref;
    EXPECT_GT(fs, 0.683 - 0.10) << "T_ref " << tref;
    EXPECT_LT(fs, 0.683 + 0.10) << "T_ref " << tref;
    RecordProperty("Ea_coverage_tref_" + std::to_string(static_cast<int>(tref)),
                   std::to_string(fe));
    RecordProperty("shift_coverage_tref_" + std::to_string(static_cast<int>(tref)),
                   std::to_string(fs));
  }
}

using test_data::maxwell_loss;
using test_data::maxwell_storage;

TEST(BuildMasterCurve, WlfStderrIsHonestForGPrimeAndGDoublePrimeFittedTogether) {
  // The scenario of FlowCli.MastercurveRecoversWlfShiftsOfGPrimeAndGDoublePrime (7 states,
  // 0.1-100 rad/s, 17 points, 1 % noise on each modulus, WLF C1 = 8, C2 = 120 K at 30 C) over
  // 100 seeds: coverage of C1 at 68.3 % +- 0.14 (3 binomial sd) and the rms of
  // (C1 - 8)/stderr within 1 +- 0.21 (3 sd of an rms of 100 standard normals).
  int n = 0, covered = 0;
  double zz = 0.0;
  for (std::uint64_t seed = 1; seed <= 100; ++seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal(0.0, 1.0);
    std::vector<ShiftState> states;
    for (double t : {0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0}) {
      ShiftState s;
      s.label = std::to_string(t);
      s.temperature_C = t;
      const double a = std::pow(10.0, wlf_log10_aT(t, 30.0));
      for (int i = 0; i < 17; ++i) {
        const double w = 0.1 * std::pow(10.0, 3.0 * i / 16.0);
        s.x.push_back(w);
        s.y.push_back(maxwell_storage(a * w) * std::exp(0.01 * normal(rng)));
        s.y2.push_back(maxwell_loss(a * w) * std::exp(0.01 * normal(rng)));
      }
      states.push_back(std::move(s));
    }
    auto result = build_master_curve(states, {.reference_temperature_C = 30.0});
    ASSERT_TRUE(result.has_value()) << result.error().message;
    ASSERT_TRUE(result->wlf.valid) << result->wlf.note;
    const double z = (result->wlf.C1 - 8.0) / result->wlf.C1_stderr;
    ++n;
    if (std::abs(z) < 1.0) ++covered;
    zz += z * z;
  }
  const double fraction = static_cast<double>(covered) / n, rms = std::sqrt(zz / n);
  EXPECT_GT(fraction, 0.683 - 0.14);
  EXPECT_LT(fraction, 0.683 + 0.14);
  EXPECT_GT(rms, 1.0 - 0.21);
  EXPECT_LT(rms, 1.0 + 0.21);
  RecordProperty("C1_coverage", std::to_string(fraction));
  RecordProperty("C1_rms_z", std::to_string(rms));
}

TEST(BuildMasterCurve, WlfFitsShiftsReferencedBetweenStates) {
  // T_ref = 35 C lies between states; the law is fitted to the anchor-relative shifts with the
  // model W(T) - W(T_anchor), so it recovers the WLF truth at 35 C: C1' = C1 C2/(C2 + 5) and
  // C2' = C2 + 5 K for the truth C1 = 8, C2 = 120 K at 30 C. 1 % noise; 4 stderr.
  const auto states = tts_states({0, 10, 20, 30, 40, 50, 60}, 30.0, 0.01, 5, 3.0, &wlf_log10_aT);
  auto result = build_master_curve(states, {.reference_temperature_C = 35.0});
  ASSERT_TRUE(result.has_value()) << result.error().message;
  ASSERT_TRUE(result->wlf.valid) << result->wlf.note;
  EXPECT_NEAR(result->wlf.C1, 8.0 * 120.0 / 125.0, 4.0 * result->wlf.C1_stderr);
  EXPECT_NEAR(result->wlf.C2_K, 125.0, 4.0 * result->wlf.C2_K_stderr);
  EXPECT_DOUBLE_EQ(result->wlf.T_ref_C, 35.0);
  EXPECT_NEAR(result->wlf.log10_aT(35.0), 0.0, 1e-12);
}

TEST(BuildMasterCurve, HandlesCurvesSpanningEightDecades) {
  std::vector<ShiftState> states;
  for (double t : {10.0, 20.0, 30.0}) {
    ShiftState s;
    s.label = std::to_string(t);
    s.temperature_C = t;
    const double la = true_log10_aT(t, 20.0);
    for (int k = 0; k < 33; ++k) {
      const double lx = -4.0 + 8.0 * k / 32.0;
      s.x.push_back(std::pow(10.0, lx));
      s.y.push_back(std::pow(10.0, master(lx + la)));
    }
    states.push_back(std::move(s));
  }
  auto result =
      build_master_curve(states, {.reference_temperature_C = 20.0, .log10_uncertainty = 0.01});
  ASSERT_TRUE(result.has_value()) << result.error().message;
  for (const auto& s : result->shifts) {
    EXPECT_TRUE(std::isfinite(s.log10_aT) && std::isfinite(s.log10_aT_stderr));
    // noiseless data, dy = 0.01 assumed: the residual scaling makes the stderr tiny; the spline
    // (4 knots per decade) reproduces the tanh to ~1e-3, so shifts are good to ~0.01.
    EXPECT_NEAR(s.log10_aT, true_log10_aT(s.temperature_C, 20.0), 0.01);
  }
}

TEST(BuildMasterCurve, CurvesWithoutACommonYRangeAreAClearError) {
  std::vector<ShiftState> states(2);
  for (int k = 0; k < 10; ++k) {
    states[0].x.push_back(std::pow(10.0, 0.1 * k));
    states[0].y.push_back(1.0 + 0.1 * k);
    states[1].x.push_back(std::pow(10.0, 0.1 * k));
    states[1].y.push_back(100.0 + 10.0 * k);
  }
  states[0].label = "cold";
  states[1].label = "hot";
  auto result = build_master_curve(states);
  ASSERT_FALSE(result.has_value());
  EXPECT_NE(result.error().message.find("cold"), std::string::npos);
  EXPECT_NE(result.error().message.find("share no y range"), std::string::npos);
  // With vertical shifts only, x ranges that do not overlap are the error.
  for (auto& x : states[1].x) x *= 1e6;
  auto vertical_only = build_master_curve(states, {.horizontal = false, .vertical = true});
  ASSERT_FALSE(vertical_only.has_value());
  EXPECT_NE(vertical_only.error().message.find("overlap"), std::string::npos);
}

TEST(BuildMasterCurve, ASingleStateGivesZeroShiftAndUndefinedS) {
  const auto states = tts_states({20.0}, 20.0, 0.01, 1);
  auto result = build_master_curve(states);
  ASSERT_TRUE(result.has_value());
  EXPECT_EQ(result->shifts.size(), 1u);
  EXPECT_EQ(result->shifts[0].log10_aT, 0.0);
  EXPECT_FALSE(result->quality_after[0].S.has_value());
  EXPECT_FALSE(result->warnings.empty());
}

TEST(BuildMasterCurve, RejectsNonPositiveValuesNamingTheStateAndPoint) {
  auto states = tts_states({10.0, 20.0}, 20.0, 0.01, 1);
  states[1].y[4] = -1.0;
  auto result = build_master_curve(states);
  ASSERT_FALSE(result.has_value());
  EXPECT_NE(result.error().message.find("point 4"), std::string::npos);
}

TEST(BuildMasterCurve, AFlatCurveShiftedHorizontallyIsNotIdentified) {
  std::vector<ShiftState> states(2);
  std::mt19937_64 rng(2);
  std::normal_distribution<double> normal(0.0, 0.01);
  for (int s = 0; s < 2; ++s) {
    states[static_cast<std::size_t>(s)].label = s == 0 ? "a" : "b";
    for (int k = 0; k < 15; ++k) {
      states[static_cast<std::size_t>(s)].x.push_back(std::pow(10.0, 0.2 * k));
      states[static_cast<std::size_t>(s)].y.push_back(std::pow(10.0, 1.0 + normal(rng)));
    }
  }
  auto result = build_master_curve(states);
  // Either a clear error, or a finite result: never NaN.
  if (result.has_value()) {
    for (const auto& s : result->shifts) {
      EXPECT_TRUE(std::isfinite(s.log10_aT) && std::isfinite(s.log10_aT_stderr));
    }
  } else {
    EXPECT_NE(result.error().message.find("not identified"), std::string::npos);
  }
}

}  // namespace
}  // namespace shearrev::flow
