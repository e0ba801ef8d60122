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
    /// The Newtonian plateau chosen from the data (plateau_viscosity: "Selected plateau"),
    /// then sigma = eta0 gammadot + sigma_offset over it alone. `shearrev eta0`'s default.
    kSelectedPlateau,
  };
  Estimator estimator = Estimator::kMedian;
  std::size_t min_points = 1;  ///< usable points needed, >= 1

  // --- kSelectedPlateau (the header comment of plateau_viscosity says why each value) -----
  /// Transducer resolution M_res [N m], >= 0: the torque floor is max(M_res, |fitted torque
  /// offset|). Default: the ARES-G2 steady low-torque limit 0.1 uN m (as flow::FlagOptions).
  double torque_resolution_N_m = 1e-7;
  /// Geometry factor [Pa per N m], >= 0, for points without a torque (0 = unknown: the floor
  /// is then the fitted stress offset alone).
  double stress_per_torque_Pa_per_N_m = 0.0;
  /// A plateau point needs |torque| >= this many times the torque floor, >= 1.
  double min_torque_factor = 10.0;
  /// The plateau ends at the first point (going down in rate) more than this many standard
  /// deviations of its noise off the fit through the points above it, > 0.
  double flatness_z = 3.0;
  /// Smallest relative point noise assumed [-], > 0 (printed exports round to 3-5 digits).
  double min_relative_noise = 1e-3;
  /// The highest-rate points that start the plateau, >= 3 (two parameters plus one check).
  std::size_t seed_points = 3;

  [[nodiscard]] Status validate() const;
};

/// "median" | "mean" | "offset" | "auto" (the names of `shearrev eta0 --plateau`; "auto" is
/// kSelectedPlateau).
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
  bool has_offset = false;  ///< true when the offset was fitted (kLinearWithOffset, kSelected)
  double offset_Pa = 0.0;   ///< fitted constant stress offset sigma_offset [Pa]
  double offset_Pa_stderr = 0.0;  ///< its standard error [Pa]
  /// The offset as a torque [N m] (offset / median(stress/torque) of the usable points); NaN
  /// when no point has a torque.
  double torque_offset_N_m = std::numeric_limits<double>::quiet_NaN();
  /// The points the plateau value comes from: their number and shear-rate range [1/s] (every
  /// usable point except for kSelectedPlateau, where they are the selected plateau).
  std::size_t n_plateau_points = 0;
  double plateau_rate_min_1_per_s = std::numeric_limits<double>::quiet_NaN();
  double plateau_rate_max_1_per_s = std::numeric_limits<double>::quiet_NaN();
  /// kSelectedPlateau: the torque floor [N m] (NaN when no point has a torque), the relative
  /// point noise [-] and the absolute stress noise [Pa] of the noise model, and one line saying
  /// where and why the plateau ends.
  double torque_floor_N_m = std::numeric_limits<double>::quiet_NaN();
  double relative_noise = std::numeric_limits<double>::quiet_NaN();
  double absolute_noise_Pa = std::numeric_limits<double>::quiet_NaN();
  std::string plateau_selection;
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
///
/// Selected plateau (kSelectedPlateau), as an expert reads a Newtonian flow curve: the plateau
/// is the contiguous range of the highest shear rates where the torque is well above what the
/// transducer can resolve and eta(gammadot) is flat within its noise; eta0 is fitted there only.
///  1. Torque floor M_f = max(M_res, |M_off|), M_off the torque offset of the "offset" fit over
///     all usable points (a badly zeroed transducer raises the floor with it). Candidates:
///     |M| >= min_torque_factor M_f (10: a decade above the floor, where an error of the
///     floor's size is <= 10 % of a point before the offset fit removes its constant part).
///     Without any torque (no column, no geometry factor) the floor is |sigma_off| alone.
///  2. Noise model of a point: sd(sigma)^2 = (eps m)^2 + (s_abs)^2, m the model stress.
///     eps: the rms relative deviation of sigma/gammadot from its mean over the upper half of
///     the candidates (>= 3; there the absolute part is negligible), at least
///     min_relative_noise. s_abs = M_f k / 3, k = median sigma/M: the transducer noise taken
///     as a third of its resolution, a resolution (limit of detection) being 3 sd of the zero
///     reading (IUPAC's 3-sigma convention).
///  3. Flatness: start from the seed_points highest-rate candidates; going down in rate, fit
///     sigma = eta0 gammadot + sigma_off (weights 1/sd^2) through the points kept so far and
///     keep the next point while |sigma - fit| <= flatness_z sqrt(sd^2 + var(fit)) (3: a
///     Gaussian point fails by chance 0.3 % of the time). The first point that fails, or the
///     first below the torque criterion, ends the plateau (it must be contiguous).
///  4. eta0 and sigma_off: the weighted fit over the plateau (weights 1/sd^2, so points near
///     the floor cannot dominate), stderr from the HC3 sandwich (honest whatever the weights).
/// Measured (tests/fit Monte Carlo, 11 temperatures, constant offset, resolution-limited low
/// rates, 200 seeds): eta0 |bias| <= 0.05 %, stderr/scatter 0.99-1.15 (E_a/R fitted from
/// them: bias -0.02 %, stderr/scatter 0.90); on the RheoCompass oil file at 75 C,
/// 11.31 +- 0.02 mPa s from 10-100 1/s (the offset fit over its 23 usable points: 10.88 +- 0.14).
/// Points it leaves in with low weight: a torque dip of 2.4 noise sd at 1-5 1/s moves eta0 by
/// +0.4 % (the offset fit over every point: -4.2 %; tests/fit).
/// Fewer than seed_points candidates: the offset fit over all usable points, with a warning.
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
