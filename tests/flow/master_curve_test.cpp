#include "flow/master_curve.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "calibration/solvent.hpp"
#include "flow/collapse.hpp"
#include "flow/synthetic.hpp"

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

/// States at `temps`, 17 log-spaced x over 3 decades, noise sd `noise` in log10 y.
std::vector<ShiftState> tts_states(const std::vector<double>& temps, double tref, double noise,
                                   std::uint64_t seed, double decades = 3.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<ShiftState> states;
  for (double t : temps) {
    ShiftState s;
    s.label = std::to_string(t);
    s.temperature_C = t;
    const double la = true_log10_aT(t, tref);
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
  // physics.md 7.6 item 3: WC flow curves, sigma* = 10 Pa, five temperatures through Cheng's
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
