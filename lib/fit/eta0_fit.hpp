#pragma once
/// Solvent viscosity eta0(T) from Newtonian flow curves at several temperatures: one plateau
/// viscosity per temperature, then a model fitted in ln eta0 (physics.md sections 4.2, 4.3).
///
/// Models (T_K = T_C + 273.15):
///   arrhenius  ln eta0 = ln eta_ref + (E_a/R)(1/T_K - 1/T_ref_K)          params Ea_over_R_K,
///   eta_ref_Pa_s vft        ln eta0 = ln A + B/(T_K - T0_K)                           params
///   A_Pa_s, B_K, T0_K wlf        ln eta0 = ln eta_ref - ln10 C1 (T - T_ref)/(C2 + T - T_ref)
///   params eta_ref_Pa_s, C1, C2_K cheng      glycerol-water, Cheng (2008), physics.md 4.2 param
///   glycerol_mass_fraction
/// Arrhenius is linear in (ln eta_ref, E_a/R) and solved in closed form; the others by Ceres
/// with bounds. VFT (and WLF, which is VFT reparametrised) is badly conditioned over a narrow T
/// window (section 8 item 11): T0 can be fixed, or held by a Gaussian prior, and a warning says
/// when T0 is poorly determined.
///
/// Weights: 1/(relative stderr of each plateau)^2 when every plateau has one, else equal.
/// Standard errors: the covariance, scaled by max(1, reduced chi^2) (never below what the point
/// errors alone imply); unscaled when there are no spare degrees of freedom.
#include <cstddef>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "fit/fit_result.hpp"
#include "flow/flow_curve.hpp"

namespace shearrev::fit {

struct PlateauOptions {
  enum class Estimator {
    kMedian,        ///< exp(median ln eta) of the usable points (robust, the default)
    kWeightedMean,  ///< inverse-variance weighted mean of ln eta (needs point stderr)
    /// sigma = eta0 gammadot + sigma_offset by weighted linear least squares: robust to a
    /// constant stress (torque) offset, which biases eta = sigma/gammadot at low rates.
    kLinearWithOffset,
  };
  Estimator estimator = Estimator::kMedian;
  std::size_t min_points = 1;  ///< usable points needed, >= 1
  [[nodiscard]] Status validate() const;
};

/// "median" | "mean" | "offset" (the names of `shearrev eta0 --plateau`).
[[nodiscard]] std::string_view plateau_estimator_name(PlateauOptions::Estimator estimator);
[[nodiscard]] Expected<PlateauOptions::Estimator> parse_plateau_estimator(std::string_view name);

/// One plateau viscosity per state.
struct PlateauViscosity {
  std::string label;
  double temperature_C = 0.0;     ///< [degC]
  double eta0_Pa_s = 0.0;         ///< [Pa s]
  double eta0_Pa_s_stderr = 0.0;  ///< [Pa s]; 0 with a single point of unknown error
  std::size_t n_points = 0;       ///< usable points used
  std::size_t n_flagged = 0;      ///< points left out (flags)
  /// The estimator actually used (kLinearWithOffset falls back to kMedian, with a warning).
  PlateauOptions::Estimator estimator = PlateauOptions::Estimator::kMedian;
  bool has_offset = false;        ///< true when the offset was fitted (kLinearWithOffset)
  double offset_Pa = 0.0;         ///< fitted constant stress offset sigma_offset [Pa]
  double offset_Pa_stderr = 0.0;  ///< its standard error [Pa]
  /// The offset as a torque [N m] (offset / median(stress/torque) of the usable points); NaN
  /// when no point has a torque.
  double torque_offset_N_m = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::string> warnings;  ///< fallbacks
};

/// Plateau of the usable (unflagged) points of `curve` (call flow::flag_points first so the
/// sub-resolution low-rate points are excluded). Median: stderr = 1.2533 * 1.4826 MAD(ln eta)
/// / sqrt(n) * eta0 (the asymptotic stderr of a normal median); with 2 points, the half range.
/// Linear with offset: sigma_i = eta0 gammadot_i + sigma_offset, weights 1/se(sigma_i)^2 with
/// se(sigma_i) = viscosity stderr * gammadot when every point has one, else proportional to
/// the model stress (relative errors, iterated twice from the measured stresses). Stderr: with
/// point errors, (X^T W X)^-1 scaled by max(1, reduced chi^2); without, the HC3 sandwich
/// covariance (honest whatever the weights; the real noise mixes relative and absolute torque
/// noise): on an oil-like curve its mean is 1.07x the actual scatter, with a bias of -0.2 %
/// (tests/fit Monte Carlo). Needs >= 3 points and two distinct rates, and eta0 > 0, else the
/// median is used with a warning.
/// Errors: fewer than min_points usable points, no temperature.
/// Caveat: when the torque noise is comparable to the resolution used for flagging, points just
/// above it are selected for positive noise and bias the plateau upwards; flag at >= 5x the
/// torque noise (the ARES-G2 steady limit 0.1 uN m is 100x its 1 nN m resolution).
[[nodiscard]] Expected<PlateauViscosity> plateau_viscosity(const flow::FlowCurve& curve,
                                                           const PlateauOptions& options = {});

enum class Eta0ModelKind { kArrhenius, kVft, kWlf, kCheng };
[[nodiscard]] std::string_view eta0_model_name(Eta0ModelKind model);
/// "arrhenius" | "vft" | "wlf" | "cheng" (case-insensitive).
[[nodiscard]] Expected<Eta0ModelKind> parse_eta0_model(std::string_view name);

struct Eta0FitOptions {
  Eta0ModelKind model = Eta0ModelKind::kArrhenius;
  /// T_ref [degC] of Arrhenius and WLF; unset = the mean of the measured temperatures.
  std::optional<double> reference_temperature_C;
  std::optional<double> fixed_T0_K;  ///< VFT/WLF: hold T0 at this value [K], >= 0
  std::optional<double> T0_prior_K;  ///< VFT/WLF: Gaussian prior mean on T0 [K]
  double T0_prior_sigma_K = 10.0;    ///< its standard deviation [K], > 0
  int max_iterations = 200;          ///< >= 1
  [[nodiscard]] Status validate() const;
};

struct Eta0Fit {
  Eta0ModelKind model = Eta0ModelKind::kArrhenius;
  double reference_temperature_C = 0.0;     ///< T_ref used (Arrhenius, WLF) [degC]
  std::vector<FittedParameter> parameters;  ///< names as in the header comment
  double rms_ln_residual = 0.0;             ///< sqrt(mean (ln eta0 - model)^2)
  std::vector<double> ln_residuals;         ///< per plateau, in input order
  std::size_t n_temperatures = 0;
  SolverSummary solver;
  std::vector<std::string> warnings;  ///< conditioning, missing stderr, ...
  /// Covariance of the free parameters named in `covariance_names` (library names, units as in
  /// `parameters`), row-major n x n, scaled like the stderrs; empty when not available.
  std::vector<std::string> covariance_names;
  std::vector<double> covariance;

  /// eta0 [Pa s] of the fitted model at `temperature_C`; Error outside the model's domain.
  [[nodiscard]] Expected<double> eta0_at(double temperature_C) const;
  /// Standard error of ln eta0 (= delta eta0 / eta0) at `temperature_C` by the delta method,
  /// g^T C g with g = d ln eta0 / d p (analytic; central difference for Cheng) and C the
  /// covariance; without a covariance, the diagonal from the parameters' stderrs (correlations
  /// ignored). Error outside the model's domain or when no free parameter has a stderr.
  [[nodiscard]] Expected<double> eta0_relative_stderr_at(double temperature_C) const;
  [[nodiscard]] std::string brief_report() const;
};

/// Fits `model` to plateaus (need >= 2 temperatures; >= 3 for VFT/WLF unless T0 is fixed).
/// Errors: invalid options, too few temperatures, non-positive eta0 (a log fit), Cheng outside
/// 0-100 degC.
[[nodiscard]] Expected<Eta0Fit> fit_eta0(std::span<const PlateauViscosity> plateaus,
                                         const Eta0FitOptions& options = {});

/// Cheng (2008) glycerol-water viscosity [Pa s] (templated for automatic differentiation); the
/// same formula as calibration::cheng_viscosity, checked against physics.md's table in tests.
template <typename T>
T cheng_viscosity_Pa_s(const T& mass_fraction, double temperature_C) {
  using std::exp;
  using std::pow;
  const double t = temperature_C;
  const double mu_w = 1.790 * std::exp((-1230.0 - t) * t / (36100.0 + 360.0 * t));
  const double mu_g = 12100.0 * std::exp((-1233.0 + t) * t / (9900.0 + 70.0 * t));
  const double a = 0.705 - 0.0017 * t;
  const double b = (4.9 + 0.036 * t) * std::pow(a, 2.5);
  const T c = mass_fraction;
  const T alpha = 1.0 - c + a * b * c * (1.0 - c) / (a * c + b * (1.0 - c));
  // mu_w^alpha mu_g^(1 - alpha), in mPa s -> Pa s
  return exp(alpha * std::log(mu_w) + (1.0 - alpha) * std::log(mu_g)) * 1e-3;
}

}  // namespace shearrev::fit
