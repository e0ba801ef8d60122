#pragma once
/// Wyart-Cates fits of relative-viscosity flow curves eta_r(sigma) (docs/physics.md section 5 and
/// section 8 item 10), one curve or several volume fractions jointly (shared sigma*, phi_0,
/// phi_m, A, beta).
///
/// Residuals are in ln eta_r (weighted by 1/(stderr/eta_r) when every point has a stderr).
/// Parametrisation keeps the model finite everywhere (phi_J > max phi): with known volume
/// fractions, phi_m = max(phi) + exp(g_m) and phi_0 = phi_m + exp(g_0), bounded so that
/// 1e-7 <= gaps and phi_m <= 1; ln sigma* is bounded to 3 decades beyond the data; A (when
/// free) within [1e-3, 1e3]; beta (when free) within [0.1, 10]. With no volume fraction (one
/// curve only), the model depends on phi only through x_0 = phi/phi_0 and x_m = phi/phi_m, which
/// are fitted instead (1/x_m = 1 + exp(g_m), 1/x_0 = 1/x_m + exp(g_0)); A is then degenerate
/// with x_0 unless held (the default holds A = 1).
///
/// Several sigma* starts spread evenly over the data's stress decades are solved (Ceres,
/// automatic derivatives, dense QR); the best is kept, and when another start reaches a cost
/// within `disagreement_cost_tolerance` at a sigma* more than max(3 stderr, 20 %) away, the
/// result says the starts disagree. Standard errors come from ceres::Covariance (delta method
/// for the derived phi_0, phi_m, ratios), scaled by max(1, reduced chi^2) with stderr weights and
/// by the reduced chi^2 without.
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "fit/fit_result.hpp"
#include "flow/flow_curve.hpp"
#include "flow/wyart_cates_model.hpp"

namespace shearrev::fit {

struct WcCurve {
  flow::RelativeViscosityCurve curve;     ///< its usable points enter the fit
  std::optional<double> volume_fraction;  ///< phi in (0, 1); all curves or none
};

struct WyartCatesFitOptions {
  flow::FrictionFraction form = flow::FrictionFraction::kExponential;
  double beta = 1.0;           ///< stretched exponent (start value when fitted), in [0.1, 10]
  bool fit_beta = false;       ///< fit beta (kStretched only)
  double amplitude = 1.0;      ///< A (start value when fitted), in [1e-3, 1e3]
  bool fit_amplitude = false;  ///< fit A (WC: A = 1)
  std::size_t n_starts = 5;    ///< sigma* starts, >= 1
  int max_iterations = 200;    ///< per start, >= 1
  double disagreement_cost_tolerance = 0.05;  ///< relative cost gap that counts as "similar", >= 0

  [[nodiscard]] Status validate() const;
};

struct WcStart {
  double sigma_star_start_Pa = 0.0;  ///< [Pa]
  double sigma_star_Pa = 0.0;        ///< where it ended [Pa]
  double cost = 0.0;                 ///< final cost (1/2 sum r^2)
  bool converged = false;
};

struct WyartCatesFit {
  flow::WyartCatesParams params;  ///< best fit (phi_0/phi_m only meaningful with known phi)
  bool volume_fractions_known = true;
  double phi_over_phi_0 = 0.0;  ///< x_0 of the first curve [-]
  double phi_over_phi_m = 0.0;  ///< x_m of the first curve [-]
  /// sigma_star_Pa, then phi_0 and phi_m (or phi_over_phi_0, phi_over_phi_m), amplitude, beta.
  std::vector<FittedParameter> parameters;
  SolverSummary solver;  ///< of the best start
  std::vector<WcStart> starts;
  bool starts_disagree = false;
  double rms_ln_residual = 0.0;
  std::size_t n_points = 0;   ///< usable points fitted
  std::size_t n_flagged = 0;  ///< points left out (flags)
  std::size_t n_curves = 0;
  std::vector<std::string> warnings;

  /// The fitted eta_r [-] at `stress_Pa` [Pa] for the curve of volume fraction `phi` (NaN
  /// outside the model's domain: stress <= 0 or jammed). Without a volume fraction it is
  /// evaluated from the fitted ratios: phi_J / phi = f / x_m + (1 - f) / x_0, with f the
  /// library's friction fraction (flow::friction_fraction).
  [[nodiscard]] double relative_viscosity_at(double stress_Pa, std::optional<double> phi) const;
  [[nodiscard]] std::string brief_report() const;
};

/// Errors: invalid options; no curve; phi given for some curves only, or missing for a joint
/// fit; phi outside (0, 1); fewer usable points than free parameters + 1.
[[nodiscard]] Expected<WyartCatesFit> fit_wyart_cates(std::span<const WcCurve> curves,
                                                      const WyartCatesFitOptions& options = {});

}  // namespace shearrev::fit
