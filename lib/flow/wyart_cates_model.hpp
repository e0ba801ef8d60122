#pragma once
/// The Wyart-Cates (WC) model of shear thickening (Wyart & Cates, PRL 112, 098302 (2014);
/// docs/physics.md section 5), as plain formulas: the synthetic generators of lib/flow and the fits
/// of lib/fit evaluate the same expressions (the templates work with ceres::Jet).
///
///   f(sigma)    fraction of frictional contacts
///               = 1 - exp(-sigma/sigma*)          (kExponential, WC 2014, the default)
///               = exp(-(sigma*/sigma)^beta)       (kStretched)
///   phi_J(f)    = f phi_m + (1 - f) phi_0         (phi_0 frictionless, phi_m frictional jamming)
///   eta_r       = A (1 - phi/phi_J)^-2
///
/// The gap phi_J - phi = (phi_m - phi) + (1 - f)(phi_0 - phi_m) is computed directly so that
/// eta_r stays accurate close to jamming (docs/physics.md section 8 item 10).
#include <cmath>
#include <string_view>

#include "core/status.hpp"

namespace shearrev::flow {

enum class FrictionFraction {
  kExponential,  ///< f = 1 - exp(-sigma/sigma*)
  kStretched,    ///< f = exp(-(sigma*/sigma)^beta)
};
[[nodiscard]] std::string_view friction_fraction_name(FrictionFraction form);
/// "exponential" or "stretched" (the option names of `onset --form` and Python's onset_fit).
[[nodiscard]] Expected<FrictionFraction> parse_friction_fraction(std::string_view name);

struct WyartCatesParams {
  double amplitude = 1.0;       ///< A [-], > 0 (1 in WC)
  double phi_0 = 0.64;          ///< frictionless jamming fraction [-], in (phi_m, 1)
  double phi_m = 0.58;          ///< frictional jamming fraction [-], in (0, phi_0)
  double sigma_star_Pa = 10.0;  ///< onset stress scale sigma* [Pa], > 0
  double beta = 1.0;            ///< stretching exponent (kStretched only) [-], > 0
  FrictionFraction form = FrictionFraction::kExponential;

  [[nodiscard]] Status validate() const;
};

namespace detail {
/// 1 - f as a function of ln(sigma/sigma*), accurate at both ends.
template <typename T>
T one_minus_friction_fraction(const T& ln_sigma_over_star, const T& beta, FrictionFraction form) {
  using std::exp;
  using std::expm1;
  if (form == FrictionFraction::kExponential) return exp(-exp(ln_sigma_over_star));
  return -expm1(-exp(-beta * ln_sigma_over_star));
}
/// ln eta_r from the gap form: ln A - 2 ln(gap / phi_J), gap = phi_J - phi > 0, where
/// gap = gap_m + (1 - f) gap_0m with gap_m = phi_m - phi, gap_0m = phi_0 - phi_m.
template <typename T>
T ln_relative_viscosity(const T& ln_amplitude, const T& phi, const T& gap_m, const T& gap_0m,
                        const T& one_minus_f) {
  using std::log;
  const T gap = gap_m + one_minus_f * gap_0m;
  return ln_amplitude - 2.0 * (log(gap) - log(phi + gap));
}
}  // namespace detail

/// f(sigma) [-] for `params` (sigma > 0).
[[nodiscard]] double friction_fraction(double stress_Pa, const WyartCatesParams& params);
/// phi_J(sigma) [-].
[[nodiscard]] double jamming_fraction(double stress_Pa, const WyartCatesParams& params);
/// eta_r(sigma) at volume fraction phi. Error when params are invalid, sigma <= 0, phi <= 0, or
/// phi >= phi_J(sigma) (the suspension is jammed there: the model diverges).
[[nodiscard]] Expected<double> wc_relative_viscosity(double stress_Pa, double volume_fraction,
                                                     const WyartCatesParams& params);
/// d ln eta_r / d ln sigma (analytic), for phi < phi_J(sigma); +inf when jammed.
[[nodiscard]] double wc_thickening_slope(double stress_Pa, double volume_fraction,
                                         const WyartCatesParams& params);
/// The DST threshold: the smallest phi at which min over sigma of d ln gammadot / d ln sigma
/// = 1 - d ln eta_r / d ln sigma reaches 0 (the flow curve gammadot(sigma) turns S-shaped).
/// Found by bisection on phi in (0, phi_m) to 1e-6; Error when there is no DST below phi_m
/// (e.g. the stretched form with beta = 0.5, docs/physics.md section 5).
[[nodiscard]] Expected<double> wc_dst_volume_fraction(const WyartCatesParams& params);

}  // namespace shearrev::flow
