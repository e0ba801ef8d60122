#include "flow/wyart_cates_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace shearrev::flow {

std::string_view friction_fraction_name(FrictionFraction form) {
  return form == FrictionFraction::kExponential ? "1-exp(-sigma/sigma*)"
                                                : "exp(-(sigma*/sigma)^beta)";
}

Expected<FrictionFraction> parse_friction_fraction(std::string_view name) {
  if (name == "exponential") return FrictionFraction::kExponential;
  if (name == "stretched") return FrictionFraction::kStretched;
  return make_error(ErrorCode::kInvalidArgument, "'{}' unknown; expected exponential or stretched",
                    name);
}

Status WyartCatesParams::validate() const {
  auto bad = [](const char* name, double v, const char* rule) {
    return make_error(ErrorCode::kInvalidArgument, "Wyart-Cates parameters: {} = {} {}", name, v,
                      rule);
  };
  if (!(std::isfinite(amplitude) && amplitude > 0.0))
    return bad("amplitude", amplitude, "must be > 0");
  if (!(std::isfinite(phi_m) && phi_m > 0.0 && phi_m < 1.0)) {
    return bad("phi_m", phi_m, "must be in (0, 1)");
  }
  if (!(std::isfinite(phi_0) && phi_0 > phi_m && phi_0 < 1.0)) {
    return bad("phi_0", phi_0, "must be in (phi_m, 1)");
  }
  if (!(std::isfinite(sigma_star_Pa) && sigma_star_Pa > 0.0)) {
    return bad("sigma_star_Pa", sigma_star_Pa, "must be > 0");
  }
  if (!(std::isfinite(beta) && beta > 0.0)) return bad("beta", beta, "must be > 0");
  return Status::ok();
}

double friction_fraction(double stress_Pa, const WyartCatesParams& params) {
  return 1.0 - detail::one_minus_friction_fraction(std::log(stress_Pa / params.sigma_star_Pa),
                                                   params.beta, params.form);
}

double jamming_fraction(double stress_Pa, const WyartCatesParams& params) {
  const double f = friction_fraction(stress_Pa, params);
  return f * params.phi_m + (1.0 - f) * params.phi_0;
}

Expected<double> wc_relative_viscosity(double stress_Pa, double volume_fraction,
                                       const WyartCatesParams& params) {
  SHEARREV_RETURN_IF_ERROR(params.validate());
  if (!(std::isfinite(stress_Pa) && stress_Pa > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "Wyart-Cates: stress {} Pa must be > 0",
                      stress_Pa);
  }
  if (!(std::isfinite(volume_fraction) && volume_fraction > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "Wyart-Cates: volume fraction {} must be > 0",
                      volume_fraction);
  }
  const double one_minus_f = detail::one_minus_friction_fraction(
      std::log(stress_Pa / params.sigma_star_Pa), params.beta, params.form);
  const double gap = (params.phi_m - volume_fraction) + one_minus_f * (params.phi_0 - params.phi_m);
  if (!(gap > 0.0)) {
    return make_error(ErrorCode::kNumerical,
                      "Wyart-Cates: phi = {} >= phi_J({} Pa) = {}: the model diverges (jammed)",
                      volume_fraction, stress_Pa, volume_fraction + gap);
  }
  return std::exp(detail::ln_relative_viscosity(std::log(params.amplitude), volume_fraction,
                                                params.phi_m - volume_fraction,
                                                params.phi_0 - params.phi_m, one_minus_f));
}

double wc_thickening_slope(double stress_Pa, double volume_fraction,
                           const WyartCatesParams& params) {
  // d ln eta_r/d ln sigma = 2 phi (-d phi_J/d ln sigma) / (phi_J (phi_J - phi)), with
  // d phi_J/d ln sigma = -(phi_0 - phi_m) sigma df/dsigma.
  const double x = std::log(stress_Pa / params.sigma_star_Pa);
  double sigma_dfdsigma = 0.0;
  if (params.form == FrictionFraction::kExponential) {
    sigma_dfdsigma = std::exp(x) * std::exp(-std::exp(x));
  } else {
    const double g = std::exp(-params.beta * x);  // (sigma*/sigma)^beta
    sigma_dfdsigma = params.beta * g * std::exp(-g);
  }
  const double phi_j = jamming_fraction(stress_Pa, params);
  const double gap = phi_j - volume_fraction;
  if (!(gap > 0.0)) return std::numeric_limits<double>::infinity();
  return 2.0 * volume_fraction * (params.phi_0 - params.phi_m) * sigma_dfdsigma / (phi_j * gap);
}

Expected<double> wc_dst_volume_fraction(const WyartCatesParams& params) {
  SHEARREV_RETURN_IF_ERROR(params.validate());
  // max over sigma of the thickening slope, on a fine grid in ln(sigma/sigma*) over 16 decades;
  // the slope is smooth with one maximum, so 4000 points resolve it to ~1e-6 relative.
  auto max_slope = [&](double phi) {
    double best = 0.0;
    for (int k = 0; k <= 4000; ++k) {
      const double x = -18.0 + 36.0 * k / 4000.0;
      best = std::max(best, wc_thickening_slope(params.sigma_star_Pa * std::exp(x), phi, params));
    }
    return best;
  };
  double lo = 1e-6;
  double hi = params.phi_m * (1.0 - 1e-9);
  if (max_slope(hi) < 1.0) {
    return make_error(ErrorCode::kNotFound,
                      "Wyart-Cates with f = {}: no discontinuous thickening below phi_m = {}",
                      friction_fraction_name(params.form), params.phi_m);
  }
  while (hi - lo > 1e-7) {
    const double mid = 0.5 * (lo + hi);
    (max_slope(mid) >= 1.0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace shearrev::flow
