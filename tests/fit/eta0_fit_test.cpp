#include "fit/eta0_fit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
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

std::vector<PlateauViscosity> arrhenius_plateaus(double ea_over_r, double eta_ref, double rel_noise,
                                                 std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<PlateauViscosity> out;
  for (double t : {5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0}) {
    const double eta = eta_ref * std::exp(ea_over_r * (1.0 / (t + 273.15) - 1.0 / 293.15));
    out.push_back(
        {std::to_string(t), t, eta * std::exp(rel_noise * normal(rng)), eta * rel_noise, 10, 0});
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
    plateaus.push_back({"", t, eta, eta * 0.005, 5, 0});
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
    plateaus.push_back({"", t, eta, eta * 0.005, 5, 0});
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
    plateaus.push_back({"", t, eta, 0.01 * eta, 5, 0});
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
  std::vector<PlateauViscosity> one = {{"a", 20.0, 1.0, 0.01, 3, 0}};
  EXPECT_FALSE(fit_eta0(one).has_value());
  EXPECT_FALSE(parse_eta0_model("linear").has_value());
  EXPECT_EQ(*parse_eta0_model("VFT"), Eta0ModelKind::kVft);
}

}  // namespace
}  // namespace shearrev::fit
