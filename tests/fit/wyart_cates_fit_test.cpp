#include "fit/wyart_cates_fit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "flow/synthetic.hpp"

namespace shearrev::fit {
namespace {

WcCurve synthetic_curve(double phi, double noise, std::uint64_t seed, std::size_t n = 30,
                        flow::WyartCatesParams model = {}, double lo = 0.1, double hi = 1000.0) {
  auto curve = flow::synthetic_wc_flow_curve({.model = model,
                                              .volume_fraction = phi,
                                              .eta0_Pa_s = 1.0,
                                              .min_stress_Pa = lo,
                                              .max_stress_Pa = hi,
                                              .n_points = n,
                                              .relative_noise = noise,
                                              .seed = seed});
  EXPECT_TRUE(curve.has_value());
  auto rel = flow::relative_viscosity(*curve, 1.0);
  EXPECT_TRUE(rel.has_value());
  return WcCurve{*rel, phi};
}

const FittedParameter& param(const WyartCatesFit& fit, const char* name) {
  const FittedParameter* p = find_parameter(fit.parameters, name);
  EXPECT_NE(p, nullptr) << name;
  static const FittedParameter none;
  return p ? *p : none;
}

TEST(FitWyartCates, RecoversOneCurveWithinTheReportedStderr) {
  const std::vector<WcCurve> curves = {synthetic_curve(0.52, 0.02, 7)};
  auto fit = fit_wyart_cates(curves);
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  // 4 stderr: 1 in 16000 for a correct stderr.
  EXPECT_NEAR(param(*fit, "sigma_star_Pa").value, 10.0,
              4.0 * param(*fit, "sigma_star_Pa").stderr_value);
  EXPECT_NEAR(param(*fit, "phi_0").value, 0.64, 4.0 * param(*fit, "phi_0").stderr_value);
  EXPECT_NEAR(param(*fit, "phi_m").value, 0.58, 4.0 * param(*fit, "phi_m").stderr_value);
  EXPECT_TRUE(param(*fit, "amplitude").fixed);
  EXPECT_TRUE(fit->solver.converged) << fit->solver.message;
  EXPECT_FALSE(fit->starts_disagree);
  EXPECT_EQ(fit->starts.size(), 5u);
  // rms of 2 % log-normal noise over 30 points, minus 3 fitted parameters: ~0.019 +- 0.003.
  EXPECT_NEAR(fit->rms_ln_residual, 0.02, 0.008);
  EXPECT_NE(fit->brief_report().find("sigma_star_Pa"), std::string::npos);
}

TEST(FitWyartCates, JointFitOfThreeVolumeFractionsSharesTheParameters) {
  const std::vector<WcCurve> curves = {synthetic_curve(0.46, 0.02, 1),
                                       synthetic_curve(0.50, 0.02, 2),
                                       synthetic_curve(0.54, 0.02, 3)};
  auto fit = fit_wyart_cates(curves, {.fit_amplitude = true});
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  EXPECT_EQ(fit->n_points, 90u);
  EXPECT_NEAR(param(*fit, "sigma_star_Pa").value, 10.0,
              4.0 * param(*fit, "sigma_star_Pa").stderr_value);
  EXPECT_NEAR(param(*fit, "phi_m").value, 0.58, 4.0 * param(*fit, "phi_m").stderr_value);
  EXPECT_NEAR(param(*fit, "amplitude").value, 1.0, 4.0 * param(*fit, "amplitude").stderr_value);
  EXPECT_LT(param(*fit, "phi_m").stderr_value, 0.01);
}

TEST(FitWyartCates, WithoutVolumeFractionFitsTheRatios) {
  auto c = synthetic_curve(0.52, 0.01, 4);
  c.volume_fraction.reset();
  const std::vector<WcCurve> curves = {c};
  auto fit = fit_wyart_cates(curves);
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  EXPECT_FALSE(fit->volume_fractions_known);
  EXPECT_NEAR(param(*fit, "phi_over_phi_0").value, 0.52 / 0.64,
              4.0 * param(*fit, "phi_over_phi_0").stderr_value);
  EXPECT_NEAR(param(*fit, "phi_over_phi_m").value, 0.52 / 0.58,
              4.0 * param(*fit, "phi_over_phi_m").stderr_value);
}

TEST(FitWyartCates, StretchedFormWithFreeBeta) {
  const flow::WyartCatesParams truth{
      .sigma_star_Pa = 3.0, .beta = 0.8, .form = flow::FrictionFraction::kStretched};
  const std::vector<WcCurve> curves = {synthetic_curve(0.50, 0.01, 5, 40, truth, 0.01, 1e4),
                                       synthetic_curve(0.54, 0.01, 6, 40, truth, 0.01, 1e4)};
  auto fit =
      fit_wyart_cates(curves, {.form = flow::FrictionFraction::kStretched, .fit_beta = true});
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  EXPECT_NEAR(param(*fit, "beta").value, 0.8, 4.0 * param(*fit, "beta").stderr_value);
  EXPECT_NEAR(param(*fit, "sigma_star_Pa").value, 3.0,
              4.0 * param(*fit, "sigma_star_Pa").stderr_value);
}

TEST(FitWyartCates, SigmaStarStderrCoversTheTruthAtTheNominalRate) {
  // 150 independent seeds: coverage of +-1 stderr should be 68.3 %, binomial sd 3.8 %; bounds
  // at ~3.5 sd. The stderr is scaled by max(1, reduced chi^2), which lifts coverage by ~2 %.
  int covered_sigma = 0, covered_phi_m = 0;
  const int n = 150;
  for (int seed = 1; seed <= n; ++seed) {
    const std::vector<WcCurve> curves = {
        synthetic_curve(0.52, 0.03, static_cast<std::uint64_t>(seed))};
    auto fit = fit_wyart_cates(curves, {.n_starts = 2});
    ASSERT_TRUE(fit.has_value()) << fit.error().message;
    const auto& s = param(*fit, "sigma_star_Pa");
    const auto& m = param(*fit, "phi_m");
    if (std::abs(s.value - 10.0) < s.stderr_value) ++covered_sigma;
    if (std::abs(m.value - 0.58) < m.stderr_value) ++covered_phi_m;
  }
  EXPECT_NEAR(static_cast<double>(covered_sigma) / n, 0.683, 0.13);
  EXPECT_NEAR(static_cast<double>(covered_phi_m) / n, 0.683, 0.13);
}

TEST(FitWyartCates, FeaturelessDataGiveAFiniteResultWithWarnings) {
  // A Newtonian suspension (no thickening): sigma* is not pinned down.
  std::vector<double> stress, eta;
  for (int k = 0; k < 20; ++k) {
    stress.push_back(std::pow(10.0, -1.0 + 0.2 * k));
    eta.push_back(20.0 * (1.0 + 0.01 * ((k * 7) % 5 - 2)));
  }
  auto rel = flow::make_relative_viscosity_curve("flat", 20.0, stress, eta);
  ASSERT_TRUE(rel.has_value());
  const std::vector<WcCurve> curves = {{*rel, 0.5}};
  auto fit = fit_wyart_cates(curves);
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  EXPECT_FALSE(fit->warnings.empty());
  for (const auto& p : fit->parameters)
    EXPECT_TRUE(std::isfinite(p.value) && std::isfinite(p.stderr_value));
}

TEST(FitWyartCates, NearPhiMAndOverEightDecadesStaysFinite) {
  const std::vector<WcCurve> curves = {synthetic_curve(0.575, 0.02, 8, 40, {}, 1e-3, 1e5)};
  auto fit = fit_wyart_cates(curves);
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  EXPECT_GT(param(*fit, "phi_m").value, 0.575);
  EXPECT_NEAR(param(*fit, "phi_m").value, 0.58, 4.0 * param(*fit, "phi_m").stderr_value + 1e-6);
  for (const auto& p : fit->parameters)
    EXPECT_TRUE(std::isfinite(p.value) && std::isfinite(p.stderr_value));
}

TEST(FitWyartCates, DataThatOnlyFitWithPhiMBelowPhiGiveAFiniteFitThatSaysSo) {
  // phi = 0.60 above the true phi_m = 0.58: the suspension jams where phi_J(sigma) = 0.60, at
  // sigma = sigma* ln 3 ~ 11 Pa; the data stop at 8 Pa. The fit keeps phi_m > phi by its
  // parametrisation (never a NaN, never a Ceres abort): it must end finite, phi_m above phi,
  // and warn that phi_m is held at its bound or that the fit is poor.
  const std::vector<WcCurve> curves = {synthetic_curve(0.60, 0.02, 12, 30, {}, 0.1, 8.0)};
  auto fit = fit_wyart_cates(curves);
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  for (const auto& p : fit->parameters) {
    EXPECT_TRUE(std::isfinite(p.value) && std::isfinite(p.stderr_value)) << p.name;
  }
  EXPECT_GT(param(*fit, "phi_m").value, 0.60);
  EXPECT_TRUE(std::isfinite(fit->rms_ln_residual));
  std::string all;
  for (const auto& w : fit->warnings) all += w + "\n";
  EXPECT_NE(all.find("phi_m"), std::string::npos) << all;
}

TEST(FitWyartCates, AllPointsFlaggedIsAnError) {
  auto c = synthetic_curve(0.5, 0.02, 1);
  for (auto& f : c.curve.flags) f = flow::kFlagBelowTorqueResolution;
  const std::vector<WcCurve> curves = {c};
  auto fit = fit_wyart_cates(curves);
  ASSERT_FALSE(fit.has_value());
  EXPECT_NE(fit.error().message.find("usable points"), std::string::npos);
}

TEST(FitWyartCates, RejectsMixedOrMissingVolumeFractionsAndBadOptions) {
  auto a = synthetic_curve(0.5, 0.02, 1), b = synthetic_curve(0.52, 0.02, 2);
  b.volume_fraction.reset();
  const std::vector<WcCurve> mixed = {a, b};
  EXPECT_FALSE(fit_wyart_cates(mixed).has_value());
  a.volume_fraction.reset();
  const std::vector<WcCurve> none = {a, b};
  EXPECT_FALSE(fit_wyart_cates(none).has_value());
  a.volume_fraction = 1.2;
  const std::vector<WcCurve> bad_phi = {a};
  EXPECT_FALSE(fit_wyart_cates(bad_phi).has_value());
  const std::vector<WcCurve> one = {synthetic_curve(0.5, 0.02, 1)};
  EXPECT_FALSE(fit_wyart_cates(one, {.fit_beta = true}).has_value());
  EXPECT_FALSE(fit_wyart_cates(one, {.n_starts = 0}).has_value());
}

}  // namespace
}  // namespace shearrev::fit
