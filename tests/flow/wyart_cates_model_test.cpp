#include "flow/wyart_cates_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "flow/synthetic.hpp"

namespace shearrev::flow {
namespace {

// docs/physics.md section 5 plateau table (phi_0 = 0.64, phi_m = 0.58, A = 1) [D], printed to 4
// significant figures, so compared to 0.05 % (plus the distance of 1e-6/1e6 sigma* from the
// true plateaus, < 1e-6 relative).
struct PlateauRow {
  double phi, low, high;
};
class WcPlateau : public ::testing::TestWithParam<PlateauRow> {};

TEST_P(WcPlateau, MatchesTheTableOfPhysicsSection5) {
  const PlateauRow row = GetParam();
  const WyartCatesParams p;  // defaults are the table's parameters
  auto low = wc_relative_viscosity(1e-6 * p.sigma_star_Pa, row.phi, p);
  auto high = wc_relative_viscosity(1e6 * p.sigma_star_Pa, row.phi, p);
  ASSERT_TRUE(low.has_value() && high.has_value());
  EXPECT_NEAR(*low / row.low, 1.0, 5e-4);
  EXPECT_NEAR(*high / row.high, 1.0, 5e-4);
}
INSTANTIATE_TEST_SUITE_P(
    Table, WcPlateau,
    ::testing::Values(PlateauRow{0.43, 9.29, 14.95}, PlateauRow{0.46, 12.64, 23.36},
                      PlateauRow{0.49, 18.20, 41.53}, PlateauRow{0.50, 20.90, 52.56},
                      PlateauRow{0.51, 24.24, 68.65}, PlateauRow{0.52, 28.44, 93.44},
                      PlateauRow{0.54, 40.96, 210.3}, PlateauRow{0.55, 50.57, 373.8},
                      PlateauRow{0.56, 64.0, 841.0}));

TEST(WcDstVolumeFraction, IsAbout0556WithTheExponentialForm) {
  // docs/physics.md: phi_DST ~ 0.556 (given to 3 digits, so +-0.0006).
  auto phi = wc_dst_volume_fraction({});
  ASSERT_TRUE(phi.has_value());
  EXPECT_NEAR(*phi, 0.556, 6e-4);
}

TEST(WcDstVolumeFraction, IsAbout0569WithExpMinusSigmaStarOverSigma) {
  auto phi = wc_dst_volume_fraction({.beta = 1.0, .form = FrictionFraction::kStretched});
  ASSERT_TRUE(phi.has_value());
  EXPECT_NEAR(*phi, 0.569, 6e-4);
}

TEST(WcDstVolumeFraction, DoesNotExistForStretchedBetaOneHalf) {
  EXPECT_FALSE(
      wc_dst_volume_fraction({.beta = 0.5, .form = FrictionFraction::kStretched}).has_value());
}

TEST(WcFlowCurve, IsSShapedAtPhi057) {
  // gammadot = sigma / (eta0 eta_r): at phi = 0.57 > phi_DST it must decrease somewhere.
  const WyartCatesParams p;
  double previous = 0.0;
  bool decreases = false;
  for (int k = 0; k <= 400; ++k) {
    const double sigma = p.sigma_star_Pa * std::pow(10.0, -3.0 + 6.0 * k / 400.0);
    auto eta = wc_relative_viscosity(sigma, 0.57, p);
    ASSERT_TRUE(eta.has_value());
    const double rate = sigma / *eta;
    if (k > 0 && rate < previous) decreases = true;
    previous = rate;
  }
  EXPECT_TRUE(decreases);
}

TEST(WcThickeningSlope, AgreesWithAFiniteDifference) {
  const WyartCatesParams p{.beta = 0.8, .form = FrictionFraction::kStretched};
  for (double sigma : {1.0, 10.0, 50.0}) {
    const double h = 1e-5;
    const double up = std::log(*wc_relative_viscosity(sigma * std::exp(h), 0.52, p));
    const double dn = std::log(*wc_relative_viscosity(sigma * std::exp(-h), 0.52, p));
    // central difference error ~ h^2 * third derivative: far below 1e-6
    EXPECT_NEAR(wc_thickening_slope(sigma, 0.52, p), (up - dn) / (2 * h), 1e-6);
  }
}

TEST(WcRelativeViscosity, IsAnErrorAtOrAbovePhiM) {
  // phi = 0.60 > phi_m = 0.58: jammed at high stress.
  auto eta = wc_relative_viscosity(1e4, 0.60, {});
  ASSERT_FALSE(eta.has_value());
  EXPECT_NE(eta.error().message.find("diverges"), std::string::npos);
  EXPECT_FALSE(synthetic_wc_flow_curve({.volume_fraction = 0.60}).has_value());
}

TEST(WcRelativeViscosity, AtOrAbovePhiJIsAClearErrorAndTheSlopeIsInfiniteNeverNaN) {
  const WyartCatesParams p;  // phi_0 0.64, phi_m 0.58, sigma* 10 Pa, exponential f
  // Exactly at phi_J(sigma): sigma where f = (0.64 - 0.60)/0.06 = 2/3, i.e. sigma* ln 3.
  const double jam = 10.0 * std::log(3.0);
  EXPECT_NEAR(jamming_fraction(jam, p), 0.60, 1e-12);
  for (double sigma : {jam * (1.0 + 1e-9), 2.0 * jam, 1e6}) {
    auto eta = wc_relative_viscosity(sigma, 0.60, p);
    ASSERT_FALSE(eta.has_value()) << sigma;
    EXPECT_NE(eta.error().message.find("diverges"), std::string::npos);
    EXPECT_EQ(wc_thickening_slope(sigma, 0.60, p), std::numeric_limits<double>::infinity());
  }
  // Below the jam it is finite and large.
  auto below = wc_relative_viscosity(0.9 * jam, 0.60, p);
  ASSERT_TRUE(below.has_value());
  EXPECT_TRUE(std::isfinite(*below) && *below > 100.0);
  EXPECT_TRUE(std::isfinite(wc_thickening_slope(0.9 * jam, 0.60, p)));
  // phi >= phi_0: jammed at every stress, even the smallest.
  EXPECT_FALSE(wc_relative_viscosity(1e-6, 0.65, p).has_value());
  EXPECT_EQ(wc_thickening_slope(1e-6, 0.65, p), std::numeric_limits<double>::infinity());
  // The DST threshold exists and lies below phi_m (never NaN).
  auto dst = wc_dst_volume_fraction(p);
  ASSERT_TRUE(dst.has_value());
  EXPECT_LT(*dst, p.phi_m);
}

}  // namespace
}  // namespace shearrev::flow
