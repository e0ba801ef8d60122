#include "fit/eta0_fit.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "flow/synthetic.hpp"

namespace shearrev::fit {
namespace {

// Cheng table of physics.md 4.2 [D], mPa s, printed to 4 significant figures: 0.1 %.
TEST(ChengViscosity, MatchesTheTableOfPhysicsSection42) {
  struct Row {
    double t, c, mpas;
  };
  for (const Row r :
       {Row{20, 0.0, 1.005}, Row{20, 1.0, 1413.8}, Row{25, 0.5, 5.00}, Row{0, 0.8, 256.4},
        Row{40, 0.9, 61.5}, Row{50, 0.8, 13.77}, Row{10, 0.9, 499.7}}) {
    EXPECT_NEAR(cheng_viscosity_Pa_s(r.c, r.t) * 1e3 / r.mpas, 1.0, 1e-3) << r.t << " " << r.c;
  }
  // Lin's silica solvent: C_m = 0.983 gives 0.98 Pa s at 20 C (physics.md 4.2), to 1 %.
  EXPECT_NEAR(cheng_viscosity_Pa_s(0.983, 20.0), 0.98, 0.01);
}

PlateauViscosity make_plateau(std::string label, double t, double eta, double se,
                              std::size_t n = 5) {
  return {.label = std::move(label),
          .temperature_C = t,
          .eta0_Pa_s = eta,
          .eta0_Pa_s_stderr = se,
          .n_points = n};
}

std::vector<PlateauViscosity> arrhenius_plateaus(double ea_over_r, double eta_ref, double rel_noise,
                                                 std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<PlateauViscosity> out;
  for (double t : {5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0}) {
    const double eta = eta_ref * std::exp(ea_over_r * (1.0 / (t + 273.15) - 1.0 / 293.15));
    out.push_back(make_plateau(std::to_string(t), t, eta * std::exp(rel_noise * normal(rng)),
                               eta * rel_noise));
  }
  return out;
}

TEST(PlateauViscosity, IgnoresSubResolutionLowRatePoints) {
  // eta0 = 0.02 Pa s, rates 1e-3..100 1/s, torque noise 1e-8 N m: the low-rate points are
  // garbage (even negative); after flagging, the median of the rest is within 1 %.
  auto curve = flow::synthetic_newtonian_curve({.eta0_Pa_s = 0.02, .seed = 4});
  ASSERT_TRUE(curve.has_value());
  auto flagged = flow::flag_points(*curve);
  ASSERT_TRUE(flagged.has_value());
  auto plateau = plateau_viscosity(flagged->curve);
  ASSERT_TRUE(plateau.has_value()) << plateau.error().message;
  EXPECT_NEAR(plateau->eta0_Pa_s / 0.02, 1.0, 0.01);
  EXPECT_GT(plateau->n_flagged, 0u);
  EXPECT_GT(plateau->eta0_Pa_s_stderr, 0.0);
}

TEST(PlateauViscosity, AllPointsFlaggedIsAnError) {
  auto curve = flow::synthetic_newtonian_curve({.eta0_Pa_s = 1e-4, .max_rate_1_per_s = 1.0});
  ASSERT_TRUE(curve.has_value());
  auto flagged = flow::flag_points(*curve);
  ASSERT_TRUE(flagged.has_value());
  ASSERT_EQ(flagged->summary.n_usable, 0u);
  auto plateau = plateau_viscosity(flagged->curve);
  ASSERT_FALSE(plateau.has_value());
  EXPECT_NE(plateau.error().message.find("0 usable points"), std::string::npos);
}

TEST(FitEta0, RecoversArrheniusParametersWithinTheirStderr) {
  const auto plateaus = arrhenius_plateaus(5000.0, 0.98, 0.01, 3);
  auto fit = fit_eta0(plateaus, {.reference_temperature_C = 20.0});
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  const auto* ea = find_parameter(fit->parameters, "Ea_over_R_K");
  const auto* ref = find_parameter(fit->parameters, "eta_ref_Pa_s");
  ASSERT_TRUE(ea && ref);
  ASSERT_TRUE(ea->has_stderr && ref->has_stderr);
  // 4 stderr: fails by chance 1 in 16000 runs for correct stderr.
  EXPECT_NEAR(ea->value, 5000.0, 4.0 * ea->stderr_value);
  EXPECT_NEAR(ref->value, 0.98, 4.0 * ref->stderr_value);
  // 1 % noise: stderr of Ea/R ~ 0.01 / (sd of 1/T * sqrt(8)) ~ 30 K.
  EXPECT_LT(ea->stderr_value, 100.0);
  EXPECT_NEAR(fit->rms_ln_residual, 0.01, 0.008);
  EXPECT_NEAR(*fit->eta0_at(20.0), 0.98, 0.02);
}

TEST(FitEta0, VftWithFixedT0RecoversTheOthers) {
  std::vector<PlateauViscosity> plateaus;
  for (double t : {0.0, 10.0, 20.0, 30.0, 40.0, 50.0}) {
    const double eta = 1e-3 * std::exp(800.0 / (t + 273.15 - 150.0));
    plateaus.push_back(make_plateau("", t, eta, eta * 0.005));
  }
  auto fit = fit_eta0(plateaus, {.model = Eta0ModelKind::kVft, .fixed_T0_K = 150.0});
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  const auto* b = find_parameter(fit->parameters, "B_K");
  const auto* t0 = find_parameter(fit->parameters, "T0_K");
  ASSERT_TRUE(b && t0);
  EXPECT_TRUE(t0->fixed);
  EXPECT_NEAR(b->value, 800.0, 1e-3);  // exact data: only solver tolerance
  EXPECT_LT(fit->rms_ln_residual, 1e-6);
}

TEST(FitEta0, FreeVftOverANarrowWindowWarnsAboutT0) {
  auto plateaus = arrhenius_plateaus(5000.0, 0.98, 0.01, 5);
  auto fit = fit_eta0(plateaus, {.model = Eta0ModelKind::kVft});
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  bool warned = false;
  for (const auto& w : fit->warnings) warned = warned || w.find("T0") != std::string::npos;
  EXPECT_TRUE(warned);
  for (const auto& p : fit->parameters)
    EXPECT_TRUE(std::isfinite(p.value) && std::isfinite(p.stderr_value));
}

TEST(FitEta0, WlfReproducesVftData) {
  std::vector<PlateauViscosity> plateaus;
  for (double t : {0.0, 10.0, 20.0, 30.0, 40.0, 50.0}) {
    const double eta = 1e-3 * std::exp(800.0 / (t + 273.15 - 150.0));
    plateaus.push_back(make_plateau("", t, eta, eta * 0.005));
  }
  auto fit = fit_eta0(plateaus, {.model = Eta0ModelKind::kWlf, .reference_temperature_C = 20.0});
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  // WLF = VFT with C2 = T_ref - T0 = 143.15 K, C1 = B / (ln10 C2) = 2.4271.
  EXPECT_NEAR(find_parameter(fit->parameters, "C2_K")->value, 143.15, 0.5);
  EXPECT_NEAR(find_parameter(fit->parameters, "C1")->value, 800.0 / (std::log(10.0) * 143.15),
              0.01);
  EXPECT_LT(fit->rms_ln_residual, 1e-4);
}

TEST(FitEta0, ChengRecoversTheGlycerolMassFraction) {
  std::vector<PlateauViscosity> plateaus;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> normal(0.0, 0.01);
  for (double t : {5.0, 20.0, 35.0, 50.0}) {
    const double eta = cheng_viscosity_Pa_s(0.983, t) * std::exp(normal(rng));
    plateaus.push_back(make_plateau("", t, eta, 0.01 * eta));
  }
  auto fit = fit_eta0(plateaus, {.model = Eta0ModelKind::kCheng});
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  const auto* c = find_parameter(fit->parameters, "glycerol_mass_fraction");
  ASSERT_TRUE(c && c->has_stderr);
  EXPECT_NEAR(c->value, 0.983, 4.0 * c->stderr_value + 1e-6);
}

TEST(FitEta0, RejectsNonPositiveViscositiesAndASingleTemperature) {
  auto plateaus = arrhenius_plateaus(5000.0, 0.98, 0.01, 3);
  plateaus[2].eta0_Pa_s = -1.0;
  auto bad = fit_eta0(plateaus);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("non-positive"), std::string::npos);
  std::vector<PlateauViscosity> one = {make_plateau("a", 20.0, 1.0, 0.01)};
  EXPECT_FALSE(fit_eta0(one).has_value());
  EXPECT_FALSE(parse_eta0_model("linear").has_value());
  EXPECT_EQ(*parse_eta0_model("VFT"), Eta0ModelKind::kVft);
}

// --- plateau robust to a torque offset ----------------------------------------------------

/// An oil like the RheoCompass file's 75 C test: eta0 = 10.4 mPa s, 25 rates 0.01..100 1/s,
/// 30514 Pa per N m (its stress/torque ratio), 0.5 % stress noise, 5 nN m torque noise and a
/// constant torque offset (the file's offset is ~0.09 uN m).
Expected<flow::FlaggedCurve> oil_curve(double torque_offset_N_m, std::uint64_t seed) {
  auto curve = flow::synthetic_newtonian_curve({.eta0_Pa_s = 0.0104,
                                                .min_rate_1_per_s = 0.01,
                                                .max_rate_1_per_s = 100.0,
                                                .n_points = 25,
                                                .relative_noise = 0.005,
                                                .torque_noise_N_m = 5e-9,
                                                .torque_offset_N_m = torque_offset_N_m,
                                                .stress_per_torque_Pa_per_N_m = 30514.0,
                                                .seed = seed});
  if (!curve) return curve.error();
  return flow::flag_points(*curve);
}

TEST(PlateauViscosity, OffsetFitRecoversEta0WhereATorqueOffsetBiasesTheMedian) {
  const double offset_torque = 9e-8;
  auto flagged = oil_curve(offset_torque, 21);
  ASSERT_TRUE(flagged.has_value()) << flagged.error().message;
  auto median = plateau_viscosity(flagged->curve);
  auto offset = plateau_viscosity(flagged->curve,
                                  {.estimator = PlateauOptions::Estimator::kLinearWithOffset});
  ASSERT_TRUE(median.has_value() && offset.has_value());
  // The median of eta = eta0 + offset/rate over the usable rates is ~15 % high (as on the real
  // file; its MAD stderr, ~6 %, hides that: eta drifts with the rate); the point noise is 0.5 %.
  EXPECT_GT(median->eta0_Pa_s / 0.0104, 1.10);
  EXPECT_LT(std::abs(offset->eta0_Pa_s / 0.0104 - 1.0), 0.03);
  // The offset fit: eta0 and the offset within 4 of their stderr (the Monte Carlo test below
  // checks those stderrs).
  EXPECT_EQ(offset->estimator, PlateauOptions::Estimator::kLinearWithOffset);
  ASSERT_TRUE(offset->has_offset);
  EXPECT_GT(offset->eta0_Pa_s_stderr, 0.0);
  EXPECT_LT(std::abs(offset->eta0_Pa_s - 0.0104), 4.0 * offset->eta0_Pa_s_stderr);
  EXPECT_LT(std::abs(offset->offset_Pa - offset_torque * 30514.0), 4.0 * offset->offset_Pa_stderr);
  EXPECT_NEAR(offset->torque_offset_N_m / offset_torque, 1.0, 0.2);  // 4 stderr here is ~15 %
  EXPECT_EQ(offset->n_points, median->n_points);
  EXPECT_TRUE(offset->warnings.empty());
}

TEST(PlateauViscosity, OffsetFitStderrMatchesItsScatterOverSeeds) {
  // 400 noisy curves with the offset (0.5 % relative + 5 nN m absolute torque noise, errors not
  // given): the stderr is the HC3 sandwich, so it must match the actual scatter of eta0 - the
  // chi^2-scaled one it replaced was 1.8x too large (pull sd 0.55). Measured: scatter 3.47e-5,
  // mean stderr 3.73e-5 Pa s (ratio 1.07), pull sd 0.94; bounds 1 +- 0.2 (the sample sd of 400
  // pulls has sd ~0.04, the HC3 stderr's own noise widens the tails). The estimator's bias is
  // -2.4e-5 Pa s = -0.23 % (0.7 of a stderr; the relative weights come from the fitted model and
  // the lowest points are selected by the torque resolution): bounded at 0.5 %, 30x smaller than
  // the median's 15 % bias that the offset fit removes.
  double sum2 = 0.0, err = 0.0, err2 = 0.0, se = 0.0;
  const int n = 400;
  const double truth = 0.0104;
  for (int k = 0; k < n; ++k) {
    auto flagged = oil_curve(9e-8, 1000 + static_cast<std::uint64_t>(k));
    ASSERT_TRUE(flagged.has_value());
    auto p = plateau_viscosity(flagged->curve,
                               {.estimator = PlateauOptions::Estimator::kLinearWithOffset});
    ASSERT_TRUE(p.has_value() && p->has_offset);
    const double d = p->eta0_Pa_s - truth;
    err += d;
    err2 += d * d;
    se += p->eta0_Pa_s_stderr;
    const double pull = d / p->eta0_Pa_s_stderr;
    sum2 += pull * pull;
  }
  const double bias = err / n, scatter = std::sqrt(err2 / n - bias * bias);
  const double mean_se = se / n;
  const double pull_rms = std::sqrt(sum2 / n);
  EXPECT_LT(std::abs(bias) / truth, 0.005);
  EXPECT_GT(mean_se / scatter, 0.8);
  EXPECT_LT(mean_se / scatter, 1.25);
  // The rms pull includes the bias (0.7 stderr): sqrt(0.94^2 + 0.6^2) ~ 1.1 measured.
  EXPECT_GT(pull_rms, 0.8);
  EXPECT_LT(pull_rms, 1.4);
  RecordProperty("bias_relative", std::to_string(bias / truth));
  RecordProperty("stderr_over_scatter", std::to_string(mean_se / scatter));
  RecordProperty("pull_rms", std::to_string(pull_rms));
}

TEST(PlateauViscosity, OffsetFitIsUnbiasedWithoutAnOffset) {
  auto flagged = oil_curve(0.0, 22);
  ASSERT_TRUE(flagged.has_value());
  auto offset = plateau_viscosity(flagged->curve,
                                  {.estimator = PlateauOptions::Estimator::kLinearWithOffset});
  ASSERT_TRUE(offset.has_value() && offset->has_offset);
  EXPECT_LT(std::abs(offset->eta0_Pa_s - 0.0104), 4.0 * offset->eta0_Pa_s_stderr);
  EXPECT_LT(std::abs(offset->offset_Pa), 4.0 * offset->offset_Pa_stderr);
}

TEST(PlateauViscosity, OffsetFitFallsBackToTheMedianWithTwoPoints) {
  flow::FlowCurve curve{.label = "two", .temperature_C = 20.0};
  for (double rate : {1.0, 10.0}) {
    curve.points.push_back({.stress_Pa = 0.01 * rate + 1e-3,
                            .shear_rate_1_per_s = rate,
                            .viscosity_Pa_s = 0.01 + 1e-3 / rate});
  }
  auto p = plateau_viscosity(curve, {.estimator = PlateauOptions::Estimator::kLinearWithOffset});
  ASSERT_TRUE(p.has_value()) << p.error().message;
  EXPECT_EQ(p->estimator, PlateauOptions::Estimator::kMedian);
  EXPECT_FALSE(p->has_offset);
  ASSERT_EQ(p->warnings.size(), 1u);
  EXPECT_NE(p->warnings[0].find("needs >= 3"), std::string::npos) << p->warnings[0];
  EXPECT_NEAR(p->eta0_Pa_s, std::sqrt(0.011 * 0.0101), 1e-12);  // median of 2 in ln eta
}

TEST(PlateauViscosity, EstimatorNamesRoundTrip) {
  for (auto e : {PlateauOptions::Estimator::kMedian, PlateauOptions::Estimator::kWeightedMean,
                 PlateauOptions::Estimator::kLinearWithOffset}) {
    EXPECT_EQ(*parse_plateau_estimator(plateau_estimator_name(e)), e);
  }
  EXPECT_FALSE(parse_plateau_estimator("mode").has_value());
}

// --- eta0(T) uncertainty by the delta method ----------------------------------------------

TEST(Eta0RelativeStderr, EqualsTheHandComputedArrheniusDeltaMethod) {
  // ln eta0 = ln eta_ref + E (1/T - 1/T_ref): var = (se_ref/eta_ref)^2 + u^2 se_E^2
  // + 2 u cov(E, eta_ref)/eta_ref, u = 1/T - 1/T_ref.
  Eta0Fit fit;
  fit.model = Eta0ModelKind::kArrhenius;
  fit.reference_temperature_C = 35.0;
  fit.parameters = {{"Ea_over_R_K", 3000.0, 100.0, true, false, "K"},
                    {"eta_ref_Pa_s", 0.1, 0.002, true, false, "Pa s"},
                    {"T_ref_C", 35.0, 0.0, false, true, "C"}};
  fit.covariance_names = {"Ea_over_R_K", "eta_ref_Pa_s"};
  const double cov = 0.3 * 100.0 * 0.002;  // correlation 0.3
  fit.covariance = {100.0 * 100.0, cov, cov, 0.002 * 0.002};
  // At T_ref only the prefactor's error remains: 0.002 / 0.1.
  EXPECT_NEAR(*fit.eta0_relative_stderr_at(35.0), 0.02, 1e-15);
  const double u = 1.0 / 283.15 - 1.0 / 308.15;
  const double hand = std::sqrt(0.02 * 0.02 + u * u * 1e4 + 2.0 * u * cov / 0.1);
  EXPECT_NEAR(*fit.eta0_relative_stderr_at(10.0), hand, 1e-15);
  // Without a covariance the diagonal from the stderrs is used (correlation dropped).
  fit.covariance_names.clear();
  fit.covariance.clear();
  EXPECT_NEAR(*fit.eta0_relative_stderr_at(10.0), std::sqrt(0.02 * 0.02 + u * u * 1e4), 1e-15);
}

TEST(Eta0RelativeStderr, FittedCovarianceMatchesTheStderrsAndAFiniteDifferenceGradient) {
  std::vector<PlateauViscosity> plateaus;
  std::mt19937_64 rng(8);
  std::normal_distribution<double> normal(0.0, 0.01);
  for (double t : {0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0}) {
    const double eta = 2e-4 * std::exp(900.0 / (t + 273.15 - 160.0)) * std::exp(normal(rng));
    plateaus.push_back(make_plateau("", t, eta, 0.01 * eta));
  }
  for (auto model : {Eta0ModelKind::kArrhenius, Eta0ModelKind::kVft, Eta0ModelKind::kWlf}) {
    auto fit = fit_eta0(plateaus, {.model = model, .T0_prior_K = 160.0});
    ASSERT_TRUE(fit.has_value()) << fit.error().message;
    const std::size_t k = fit->covariance_names.size();
    ASSERT_EQ(fit->covariance.size(), k * k);
    ASSERT_GE(k, 2u);
    // Diagonal = stderr^2 (the same scaled covariance), to rounding.
    for (std::size_t i = 0; i < k; ++i) {
      const auto* p = find_parameter(fit->parameters, fit->covariance_names[i]);
      ASSERT_NE(p, nullptr) << fit->covariance_names[i];
      EXPECT_NEAR(fit->covariance[i * k + i], p->stderr_value * p->stderr_value,
                  1e-9 * p->stderr_value * p->stderr_value);
    }
    // The analytic gradient against central differences of ln eta0_at (relative step 1e-6,
    // truncation error ~1e-12 relative; allow 1e-5 of the result).
    for (double t : {5.0, 33.0, 58.0}) {
      double var = 0.0;
      std::vector<double> g(k);
      for (std::size_t i = 0; i < k; ++i) {
        Eta0Fit up = *fit, down = *fit;
        auto bump = [&](Eta0Fit& f, double sign) {
          for (auto& p : f.parameters) {
            if (p.name == fit->covariance_names[i]) p.value *= 1.0 + sign * 1e-6;
          }
        };
        bump(up, 1.0);
        bump(down, -1.0);
        const double h = 2e-6 * find_parameter(fit->parameters, fit->covariance_names[i])->value;
        g[i] = (std::log(*up.eta0_at(t)) - std::log(*down.eta0_at(t))) / h;
      }
      for (std::size_t i = 0; i < k; ++i) {
        for (std::size_t j = 0; j < k; ++j) var += g[i] * fit->covariance[i * k + j] * g[j];
      }
      auto rel = fit->eta0_relative_stderr_at(t);
      ASSERT_TRUE(rel.has_value()) << rel.error().message;
      EXPECT_NEAR(*rel, std::sqrt(var), 1e-5 * std::sqrt(var)) << eta0_model_name(model) << t;
      EXPECT_GT(*rel, 0.0);
    }
  }
}

// --- the selected Newtonian plateau (issue 12) --------------------------------------------------

#if defined(__SANITIZE_ADDRESS__)
constexpr int kDefaultPlateauSeeds = 100;  // the asan build runs ~10x slower
#else
constexpr int kDefaultPlateauSeeds = 200;
#endif
/// Seeds of the plateau Monte Carlo: SHEARREV_MC_SEEDS overrides (as in tests/reversal).
int plateau_seeds() {
  const char* env = std::getenv("SHEARREV_MC_SEEDS");
  if (env != nullptr && std::atoi(env) > 0) return std::atoi(env);
  return kDefaultPlateauSeeds;
}

/// A synthetic Newtonian oil shaped like the RheoCompass file of issue 12: Arrhenius
/// eta0 = 11.3 mPa s exp(2700 K (1/T - 1/348.15 K)), 25 rates 0.01..100 1/s, 30514 Pa per N m,
/// a constant +90 nN m torque offset, 0.3 % relative and 20 nN m absolute torque noise (the
/// 0.1 uN m resolution is 5x the noise: the low-rate points are resolution-limited), readings
/// rounded to 1 nN m; then flagged at the resolution. `dip_N_m`: a torque error between 1 and
/// 5 1/s like the file's (its viscosity dips 4-7 % there), which is not constant.
constexpr double kOilEaOverR = 2700.0;
double oil_eta0(double t_C) {
  return 0.0113 * std::exp(kOilEaOverR * (1.0 / (t_C + 273.15) - 1.0 / 348.15));
}
Expected<flow::FlaggedCurve> synthetic_oil(double t_C, std::uint64_t seed, double dip_N_m = 0.0) {
  auto curve = flow::synthetic_newtonian_curve({.eta0_Pa_s = oil_eta0(t_C),
                                                .temperature_C = t_C,
                                                .min_rate_1_per_s = 0.01,
                                                .max_rate_1_per_s = 100.0,
                                                .n_points = 25,
                                                .relative_noise = 0.003,
                                                .torque_noise_N_m = 2e-8,
                                                .torque_offset_N_m = 9e-8,
                                                .torque_step_N_m = 1e-9,
                                                .stress_per_torque_Pa_per_N_m = 30514.0,
                                                .seed = seed});
  if (!curve) return curve.error();
  for (auto& p : curve->points) {
    if (p.shear_rate_1_per_s > 0.9 && p.shear_rate_1_per_s < 5.0) {
      p.torque_N_m -= dip_N_m;
      p.stress_Pa = p.torque_N_m * 30514.0;
      p.viscosity_Pa_s = p.stress_Pa / p.shear_rate_1_per_s;
    }
  }
  return flow::flag_points(*curve);
}

const PlateauOptions kSelected{.estimator = PlateauOptions::Estimator::kSelectedPlateau};

TEST(SelectedPlateau, RecoversEta0AndEaOverROfAnOilWithATorqueOffsetWithHonestStderrs) {
  // 11 temperatures 80..30 C, 200 seeds (100 under asan). What must hold (issue 12): E_a/R within 1
  // % of the truth, each eta0 within 1 %, stderr/scatter in 0.8..1.5. Measured at 200 seeds: see
  // RecordProperty below (|bias| <= 0.05 %, stderr/scatter 0.99-1.15 per temperature, E_a/R bias
  // -0.02 %, stderr/scatter 0.90, worst single eta0 0.59 % off). The bounds are the issue's; the
  // bias bound 1 % is ~70 standard errors of the mean bias (0.18 % / sqrt(200)).
  const std::vector<double> temps = {80, 75, 70, 65, 60, 55, 50, 45, 40, 35, 30};
  const int seeds = plateau_seeds();
  std::vector<double> err(temps.size(), 0.0), err2(temps.size(), 0.0), se(temps.size(), 0.0);
  double ea = 0.0, ea2 = 0.0, ea_se = 0.0, worst = 0.0;
  for (int k = 0; k < seeds; ++k) {
    std::vector<PlateauViscosity> plateaus;
    for (std::size_t i = 0; i < temps.size(); ++i) {
      auto oil = synthetic_oil(temps[i], 5000 + 100 * static_cast<std::uint64_t>(k) + i);
      ASSERT_TRUE(oil.has_value()) << oil.error().message;
      auto p = plateau_viscosity(oil->curve, kSelected);
      ASSERT_TRUE(p.has_value()) << p.error().message;
      ASSERT_EQ(p->estimator, PlateauOptions::Estimator::kSelectedPlateau) << p->warnings.at(0);
      const double rel = p->eta0_Pa_s / oil_eta0(temps[i]) - 1.0;
      err[i] += rel;
      err2[i] += rel * rel;
      se[i] += p->eta0_Pa_s_stderr / oil_eta0(temps[i]);
      worst = std::max(worst, std::abs(rel));
      plateaus.push_back(*p);
    }
    auto fit = fit_eta0(plateaus, {.reference_temperature_C = 55.0});
    ASSERT_TRUE(fit.has_value()) << fit.error().message;
    const auto* e = find_parameter(fit->parameters, "Ea_over_R_K");
    ASSERT_TRUE(e != nullptr && e->has_stderr);
    ea += e->value;
    ea2 += e->value * e->value;
    ea_se += e->stderr_value;
  }
  const double n = seeds;
  for (std::size_t i = 0; i < temps.size(); ++i) {
    const double bias = err[i] / n;
    const double scatter = std::sqrt(err2[i] / n - bias * bias);
    const double ratio = se[i] / n / scatter;
    EXPECT_LT(std::abs(bias), 0.01) << "T = " << temps[i];
    EXPECT_GT(ratio, 0.8) << "T = " << temps[i];
    EXPECT_LT(ratio, 1.5) << "T = " << temps[i];
    RecordProperty("eta0_" + std::to_string(static_cast<int>(temps[i])) + "C",
                   fmt::format("bias {:+.4f} % scatter {:.4f} % stderr/scatter {:.3f}", 100 * bias,
                               100 * scatter, ratio));
  }
  const double ea_mean = ea / n, ea_scatter = std::sqrt(ea2 / n - ea_mean * ea_mean);
  EXPECT_LT(std::abs(ea_mean / kOilEaOverR - 1.0), 0.01);
  EXPECT_GT(ea_se / n / ea_scatter, 0.8);
  EXPECT_LT(ea_se / n / ea_scatter, 1.5);
  RecordProperty("Ea_over_R",
                 fmt::format("mean {:.2f} K (truth {}) scatter {:.2f} K mean stderr "
                             "{:.2f} K stderr/scatter {:.3f}; worst eta0 error {:.3f} %",
                             ea_mean, kOilEaOverR, ea_scatter, ea_se / n, ea_se / n / ea_scatter,
                             100 * worst));
}

TEST(SelectedPlateau, IsPulledFarLessByAStructuredDipThanTheOffsetFitOverEveryPoint) {
  // The file's shape: a torque error of -80 nN m at 1-5 1/s (not a constant offset; at 75 C it
  // is 5-7 % of those points' torque, 2.4 sd of the noise model's 33 nN m). The old default,
  // the offset fit over every usable point, weights those points most and is pulled low; the
  // selected plateau weights them 1/sd^2 among the higher-torque points. Measured over 50 seeds
  // at 75 C: offset fit -4.2 %, selected plateau +0.37 % (mean); bounds -2 % and 0.5 % (the
  // mean of 50 seeds scatters by ~0.03 %).
  double offset_bias = 0.0, selected_bias = 0.0;
  const int n = 50;
  for (int k = 0; k < n; ++k) {
    auto oil = synthetic_oil(75.0, 700 + static_cast<std::uint64_t>(k), 8e-8);
    ASSERT_TRUE(oil.has_value());
    auto offset =
        plateau_viscosity(oil->curve, {.estimator = PlateauOptions::Estimator::kLinearWithOffset});
    auto selected = plateau_viscosity(oil->curve, kSelected);
    ASSERT_TRUE(offset.has_value() && selected.has_value());
    offset_bias += (offset->eta0_Pa_s / oil_eta0(75.0) - 1.0) / n;
    selected_bias += (selected->eta0_Pa_s / oil_eta0(75.0) - 1.0) / n;
    EXPECT_DOUBLE_EQ(selected->plateau_rate_max_1_per_s, 100.0);
  }
  EXPECT_LT(offset_bias, -0.02);
  EXPECT_LT(std::abs(selected_bias), 0.005);
  RecordProperty("offset_fit_bias", std::to_string(offset_bias));
  RecordProperty("selected_bias", std::to_string(selected_bias));
}

TEST(SelectedPlateau, SaysWhereThePlateauEndsAndWhy) {
  // Exact Newtonian stresses above 10 1/s, a point 5 % low at 6.81 1/s, torque known.
  flow::FlowCurve curve{.label = "handmade", .temperature_C = 25.0};
  for (double rate : {3.16, 4.64, 6.81, 10.0, 14.7, 21.5, 31.6, 46.4, 68.1, 100.0}) {
    const double stress = 0.0113 * rate * (rate == 6.81 ? 0.95 : 1.0);
    curve.points.push_back({.stress_Pa = stress,
                            .shear_rate_1_per_s = rate,
                            .viscosity_Pa_s = stress / rate,
                            .torque_N_m = stress / 30514.0});
  }
  auto p = plateau_viscosity(curve, kSelected);
  ASSERT_TRUE(p.has_value()) << p.error().message;
  EXPECT_EQ(p->estimator, PlateauOptions::Estimator::kSelectedPlateau);
  EXPECT_DOUBLE_EQ(p->plateau_rate_min_1_per_s, 10.0);
  EXPECT_DOUBLE_EQ(p->plateau_rate_max_1_per_s, 100.0);
  EXPECT_EQ(p->n_plateau_points, 7U);
  EXPECT_EQ(p->n_points, 10U);  // the usable points, as eta0.csv reports them
  EXPECT_NEAR(p->eta0_Pa_s, 0.0113, 1e-9);
  EXPECT_DOUBLE_EQ(p->torque_floor_N_m, 1e-7);
  EXPECT_THAT(p->plateau_selection, ::testing::HasSubstr("ends above 6.81 1/s"));
}

TEST(SelectedPlateau, FallsBackToTheOffsetFitWhenTooFewPointsClearTheTorqueFloor) {
  // Torques of 0.2-0.8 uN m: none reaches 10 x 0.1 uN m.
  flow::FlowCurve curve{.label = "weak", .temperature_C = 25.0};
  for (double torque : {2e-7, 4e-7, 6e-7, 8e-7}) {
    const double stress = torque * 30514.0;
    curve.points.push_back({.stress_Pa = stress,
                            .shear_rate_1_per_s = stress / 0.01,
                            .viscosity_Pa_s = 0.01,
                            .torque_N_m = torque});
  }
  auto p = plateau_viscosity(curve, kSelected);
  ASSERT_TRUE(p.has_value()) << p.error().message;
  EXPECT_EQ(p->estimator, PlateauOptions::Estimator::kLinearWithOffset);
  ASSERT_EQ(p->warnings.size(), 1U);
  EXPECT_THAT(p->warnings[0], ::testing::HasSubstr("the torque floor"));
  EXPECT_NEAR(p->eta0_Pa_s, 0.01, 1e-9);
  EXPECT_EQ(*parse_plateau_estimator("auto"), PlateauOptions::Estimator::kSelectedPlateau);
  EXPECT_FALSE(PlateauOptions{.seed_points = 2}.validate());
}

}  // namespace
}  // namespace shearrev::fit
