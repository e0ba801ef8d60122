#pragma once
/// Free-shifting master curves (time-temperature or stress-temperature superposition) with
/// shift factors, their standard errors, a collapse metric and shift-factor laws.
///
/// Convention (Ferry): for state s,
///   x_reduced = a_T x      (log10 x_reduced = log10 x + log10 a_T; e.g. omega_reduced = a_T omega)
///   y_reduced = y / b_T    (log10 y_reduced = log10 y - log10 b_T)
/// with log10 a_T = log10 b_T = 0 at the reference state. All logarithms of shift factors are
/// base 10. For viscosity-like time scaling, a_T > 1 below T_ref. With eta_r = eta/eta0 as y,
/// an eta0 assumed c_T times too large gives b_T = 1/c_T (docs/physics.md section 4.1 / 7.6).
///
/// Method (written here because lib/flow may not use Ceres and the problem is small and dense):
///  1. Start: consecutive states (sorted by temperature when all have one) are matched
///     pairwise on their overlap: piecewise-linear interpolation in log-log, a grid over the
///     horizontal shift that keeps >= min_overlap_points points in the overlap (the pair cost is
///     the weighted chi^2 of the overlap plus 4 per point outside it, so a sliver of overlap
///     between two plateaus does not beat the true superposition), a
///     golden-section refinement, and the vertical shift in closed form (inverse-variance
///     weighted mean of the log residuals, as in Lennon, McKinley & Swan, mastercurves,
///     docs/physics.md section 4.4a). A pair that cannot overlap is an Error naming both states.
///  2. Refinement: one joint weighted least-squares fit of all shifts together with a cubic
///     B-spline master curve per y channel (uniform knots, knots_per_decade, a weak
///     second-difference penalty), by Levenberg-Marquardt. Every point enters once, so the
///     covariance (J^T W J)^-1, scaled by the reduced chi^2, gives honest standard errors
///     (checked by a Monte Carlo test). Rank-deficient shifts (a flat curve shifted
///     horizontally, pure power laws shifted both ways) are an Error, never an infinite stderr.
///  3. Reference: a reference temperature between measured states is allowed. The fit is
///     anchored at the nearest state; then log10 a_T = c + m (1/T - 1/T_ref) (Arrhenius in 1/T,
///     weighted least squares over all states) gives the anchor's offset c at T_ref, which is
///     subtracted from every shift; the full shift covariance is carried through that linear
///     map (plus the line's misfit variance); log10 b_T likewise with a straight line in T.
///  4. Laws fitted to the shifts: WLF log10 a_T = -C1 (T - T_ref) / (C2 + T - T_ref) and
///     Arrhenius log10 a_T = (E_a/R)/ln10 (1/T - 1/T_ref), by generalised least squares with the
///     joint fit's full covariance of the anchor-relative shifts (model: law(T) - law(T_anchor)),
///     since the shifts are correlated (shared anchor noise, shared spline); standard errors
///     scaled by max(1, reduced chi^2). A Monte Carlo test checks their coverage.
///  5. Collapse metric: the Houdayer-Hartmann S (collapse.hpp) before and after shifting.
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/dataset.hpp"
#include "core/status.hpp"
#include "flow/collapse.hpp"
#include "flow/flow_curve.hpp"

namespace shearrev::flow {

/// One state: positive x and y (any channels: sigma and eta_r, omega and G', ...).
struct ShiftState {
  std::string label;
  double temperature_C = kNaN;            ///< [degC]; needed for a reference temperature and laws
  std::vector<double> x;                  ///< > 0, any unit (the same for every state)
  std::vector<double> y;                  ///< > 0
  std::vector<double> y2;                 ///< optional second channel fitted with the same shifts
  std::vector<double> y_relative_stderr;  ///< optional dy/y per point (empty or NaN = unknown)
  std::vector<double> y2_relative_stderr;
};

/// One block's chosen channels as a state of free shifting: only the points at which every
/// channel is finite and > 0 (a log-log fit can take no others), and per channel the points
/// left out.
struct ChannelPoints {
  struct LeftOut {
    std::string channel;              ///< its name
    std::vector<std::size_t> points;  ///< indices into the block's samples
  };
  ShiftState state;
  std::vector<LeftOut> left_out;  ///< per channel with any, in the order x, y, y2
  std::size_t n_left_out = 0;     ///< points left out (for any channel)
};
/// `y2` may be null. Error when the channels differ in length (naming them and their lengths).
[[nodiscard]] Expected<ChannelPoints> channel_points(std::string label, double temperature_C,
                                                     const Channel& x, const Channel& y,
                                                     const Channel* y2);

/// The usable points of an eta_r(sigma) curve as a state: x = stress [Pa], y = eta_r [-],
/// y_relative_stderr = its relative stderr (NaN where unknown or not > 0); label and
/// temperature the curve's.
[[nodiscard]] ShiftState shift_state(const RelativeViscosityCurve& curve);

/// Free shifting's states within `tolerance_K` [K] of an earlier merged state joined into it
/// (the last such when several): every per-point vector concatenated in input order, the labels
/// joined "a + b", the temperature that of the first member (the measured channels are shifted
/// as they are, so no temperature is averaged). `into`, when given, receives for each input
/// state the index of the merged state it went into.
[[nodiscard]] std::vector<ShiftState> merge_same_temperature(
    std::span<const ShiftState> states, double tolerance_K = 0.5,
    std::vector<std::size_t>* into = nullptr);

struct MasterCurveOptions {
  bool horizontal = true;  ///< fit log10 a_T
  bool vertical = false;   ///< fit log10 b_T
  /// Reference temperature [degC]; every state needs a temperature. Unset: reference_state.
  std::optional<double> reference_temperature_C;
  std::size_t reference_state = 0;     ///< index into the states when no temperature is given
  double max_abs_log10_shift = 8.0;    ///< search range of each pairwise shift [decades], > 0
  std::size_t min_overlap_points = 3;  ///< points that must overlap in a pair, >= 2
  /// Standard error of log10 y for every point, > 0; 0 = per-point stderr, else estimated from
  /// the data (estimate_log10_noise).
  double log10_uncertainty = 0.0;
  double knots_per_decade = 4.0;  ///< B-spline knot density, > 0
  double smoothing = 1e-3;        ///< second-difference penalty, relative, >= 0
  int max_iterations = 100;       ///< Levenberg-Marquardt iterations, >= 1

  [[nodiscard]] Status validate() const;
};

struct StateShift {
  std::string label;
  double temperature_C = kNaN;   ///< [degC]
  double log10_aT = 0.0;         ///< horizontal shift, log10 of a_T (x_reduced = a_T x)
  double log10_aT_stderr = 0.0;  ///< 0 for the reference state
  double log10_bT = 0.0;         ///< vertical shift, log10 of b_T (y_reduced = y / b_T)
  double log10_bT_stderr = 0.0;
  std::size_t n_points = 0;
};

/// WLF fit of the shifts: log10 a_T = -C1 (T - T_ref) / (C2 + T - T_ref).
struct WlfFit {
  bool valid = false;
  double C1 = 0.0, C1_stderr = 0.0;      ///< [-]
  double C2_K = 0.0, C2_K_stderr = 0.0;  ///< [K]
  double T_ref_C = kNaN;                 ///< [degC]
  double rms_residual = 0.0;             ///< in log10 a_T
  std::string note;                      ///< why invalid, or conditioning remarks

  /// log10 a_T of the law at `temperature_C` [degC]; NaN when invalid or at/below the pole
  /// (C2 + T - T_ref <= 0).
  [[nodiscard]] double log10_aT(double temperature_C) const;
};
/// Arrhenius fit of the shifts: log10 a_T = (E_a/R) / ln 10 (1/T_K - 1/T_ref_K).
struct ArrheniusShiftFit {
  bool valid = false;
  double Ea_over_R_K = 0.0, Ea_over_R_K_stderr = 0.0;  ///< [K]
  double T_ref_C = kNaN;
  double rms_residual = 0.0;
  std::string note;

  /// log10 a_T of the law at `temperature_C` [degC]; NaN when invalid.
  [[nodiscard]] double log10_aT(double temperature_C) const;
};

struct MasterCurveResult {
  std::vector<StateShift> shifts;               ///< one per input state, in input order
  double reference_temperature_C = kNaN;        ///< [degC] (NaN when the states have none)
  std::size_t anchor_state = 0;                 ///< the state the fit was anchored at
  std::vector<CollapseQuality> quality_before;  ///< per y channel, unshifted
  std::vector<CollapseQuality> quality_after;   ///< per y channel, shifted
  /// Covariance of the final log10 a_T [decades^2], n x n column-major in input order (empty
  /// without horizontal shifts). Shifts share the reference state's noise and the master-curve
  /// spline, so they are correlated; the laws below are fitted with this covariance.
  std::vector<double> log10_aT_covariance;
  WlfFit wlf;
  ArrheniusShiftFit arrhenius;
  double log10_noise = 0.0;   ///< the dy used where points had none
  double reduced_chi2 = 0.0;  ///< of the joint fit
  int iterations = 0;
  bool converged = false;
  std::vector<std::string> warnings;

  [[nodiscard]] std::string brief_report() const;
};

/// Shifts the states onto one master curve. Errors: invalid options, a state with fewer than
/// 2 points or non-positive values (named), inconsistent y2 channels, a missing temperature
/// when a reference temperature is asked for, a pair without overlap, unidentified shifts.
/// A single state gives shift 0 and undefined S (with a warning), not an Error.
[[nodiscard]] Expected<MasterCurveResult> build_master_curve(
    std::span<const ShiftState> states, const MasterCurveOptions& options = {});

/// Fits WLF and Arrhenius laws to shifts relative to `reference_temperature_C` (states with
/// T = T_ref are skipped), treating them as independent with their stderr (floored at 1e-4).
/// Exposed for shifts from elsewhere; build_master_curve uses the full covariance instead.
[[nodiscard]] WlfFit fit_wlf_shifts(std::span<const StateShift> shifts,
                                    double reference_temperature_C);
[[nodiscard]] ArrheniusShiftFit fit_arrhenius_shifts(std::span<const StateShift> shifts,
                                                     double reference_temperature_C);

}  // namespace shearrev::flow
