#pragma once
/// The shear-reversal read-off of Lin et al., PRL 115, 228304 (2015): from a calibrated stress
/// and strain trace of a triangle-strain protocol, the relative viscosity after each reversal,
/// eta_rev(gamma), its hydrodynamic part eta_H (the plateau right after the reversal), the
/// steady value eta_inf and the contact part eta_C = eta_inf - eta_H (docs/physics.md §3).
///
/// Contract (docs/physics.md §3.2-3.3, §2.3-2.5, §8 items 6-8):
///  - The strain is split into legs (signal/legs.hpp); every reversal instant t_rev is where the
///    straight-line fits of strain vs time on both sides of the apex meet. The first leg (from
///    rest) is a start-up, not a reversal.
///  - The nominal rate of a leg is the slope of its straight-line fit, or --rate's magnitude with
///    the leg's sign.
///  - Rate normalisation (`rate_normalisation`):
///     * measured (default, docs/physics.md §2.5): eta_rev(t) = sigma(t) / (gammadot_local(t) eta0)
///       with gammadot_local the measured rate (a centred straight-line fit of the strain over a
///       window sized from the strain noise, reversal/local_rate.hpp). Hydrodynamic stress is
///       proportional to the instantaneous rate (Stokes flow), so this stays right while the
///       motor is still reaching its rate after the reversal. gamma is counted from the apex of
///       the measured strain (where the motor velocity is zero and the flow reverses; a local
///       quadratic fit), not from the line intersection, which lies up to 0.7 rate x motor lag
///       beyond it. Masked: samples where gammadot_local < measured_rate_mask_fraction of
///       nominal or its relative standard error exceeds max_rate_relative_error, samples whose
///       local fits reach across the apex, and - once the motor has first reached
///       rate_mask_fraction of nominal - every later sample below that (the deceleration into
///       the next reversal is not steady flow).
///     * nominal (docs/physics.md §3.2): eta_rev = sign(rate) sigma / (|rate| eta0) with gamma from
///       the line-intersection apex; samples below rate_mask_fraction of nominal are masked.
///  - Transducer lag (`lag_correction`, docs/physics.md §2.5): with the profile's first-order time
///    constant tau, sigma = sigma_meas + tau d sigma_meas / dt, the derivative from a centred
///    line fit of the stress whose width is the narrowest that keeps the correction's noise at
///    most the stress noise itself (tau / (dt sqrt(sum j^2)) <= 1). The first
///    corrected_lag_mask_time_constants tau after the reversal are masked. Without the
///    correction, lag_mask_time_constants tau are masked instead.
///  - Window means are means over strain, trapezoidal in gamma: each valid sample i carries the
///    strain increment gammadot_local,i (t_{i+1} - t_{i-1}) / 2, so a trace with log-spaced
///    samples (the simulator's output after a reversal) and a uniformly sampled one are weighted
///    alike. In physics terms the hydrodynamic read-off is the work-conjugate mean
///        eta_H = (1 / eta0) integral sigma dt / integral gammadot dt = <sigma / gammadot>_gamma,
///    the stress averaged over strain, not over time or samples. With the measured rate the local
///    rate cancels from this ratio, so its noise does not enter the mean.
///    The means run to the window's exact edges: past its first and last samples the trapezoid
///    goes on along the straight line to the valid sample outside, as far as the edge (so eta_H
///    is continuous in the sample positions; a sample on an edge cannot flip it by round-off).
///    The steady window starts at its exact edge likewise; it ends at the leg's last valid
///    sample (the deceleration into the next reversal is masked).
///    Measured mode with the lag correction: the window's share of tau dsigma/dt is integrated
///    exactly, tau (sigma_meas at the window's end - at its start), not as a sum of local slopes
///    (whose O(h^2 sigma''') error biased eta_H right after a fast reversal).
///  - eta_H = that mean over hydro_window_min_strain <= gamma <= hydro_window_max_strain; when
///    masking reaches past the window's lower bound the window starts at the first valid strain
///    (window_start_strain; a warning above window_start_warn_strain). eta_inf = the mean over
///    the last steady_fraction of each leg's strain. eta_C = eta_inf - eta_H.
///  - Stress offset (docs/physics.md §2.3 step 3, `remove_stress_offset`): the half-sums of the
///    steady stresses of consecutive + and - legs are fitted with a constant (or, with at least
///    four of them and a slope significant at 3 standard errors, a line in time); the model's
///    value is subtracted from the stress of every window of every cycle (reported per
///    reversal as stress_offset_Pa). eta_C does not depend on it.
///  - Standard errors are the total statistical (+) systematic, each also reported alone.
///    Statistical, per reversal: the steady window measures the instrument noise (block
///    averaging, signal::weighted_block_average, of its uncorrected stress, where the signal is
///    flat); a shorter window's error is that per-sample noise through its own weights times the
///    steady window's statistical inefficiency (its own scatter is no measure of noise while the
///    motor ramps and contacts recover), plus the two small terms of the lag correction's ends
///    and, measured mode, of the strain span's ends; plus the offset model's error. Across
///    reversals (`across_reversal_errors`): the larger of the spread of the per-reversal values
///    (std / sqrt(n)) and the pooled per-reversal errors (so 3-6 reversals do not under-report by
///    chance; the default, for instrument traces), or the spread alone (simulated traces, see
///    AcrossReversalErrors); null with one reversal.
///    (The strain span's end noise is measured as the scatter of the smoothed strain on the leg's
///    straight part.) Systematic, from the data: eta_H: the residual of the lag model (the relative
///    error of tau that the stop at the end of the run shows, where the stress follows the motor's
///    decaying rate) times the correction the window received; eta_inf: half the change across the
///    steady window (its line fit), the difference between the window mean and eta_rev at the end
///    of the leg; eta_C: both in quadrature. Each counts only beyond two of its own standard
///    errors, sqrt(max(0, d^2 - 4 se^2)), so noise alone does not inflate a right model's error.
///  - Rates: reversals are grouped by nominal rate (within rate_group_tolerance); each group
///    gets its own summary (ReversalResult::by_rate); `summary` is that group's when there is
///    one, else not a number. A last leg shorter than short_leg_fraction of the longest other
///    leg (the run was stopped) is listed with used = false and left out of the summaries.
///  - O(n) in the number of samples, with no per-sample allocation.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calibration/calibrated_trace.hpp"
#include "core/status.hpp"
#include "signal/legs.hpp"

namespace shearrev::reversal {

/// How eta_rev is normalised (see the contract above).
enum class RateNormalisation {
  kMeasured,  ///< by the measured local rate, gamma from the strain apex (default)
  kNominal,   ///< by the nominal leg rate, gamma from the line-intersection apex
};
/// "measured" / "nominal".
[[nodiscard]] std::string rate_normalisation_name(RateNormalisation n);
/// Parses "measured" / "nominal"; an error naming the value and the choices otherwise.
[[nodiscard]] Expected<RateNormalisation> parse_rate_normalisation(const std::string& name);

/// How the statistical errors across the reversals of a rate group are taken (see the contract).
enum class AcrossReversalErrors {
  /// The larger of the spread (std / sqrt(n)) and the pooled per-reversal errors (default). The
  /// per-reversal errors model an instrument's noise, measured where the signal is flat (the
  /// steady window) and carried to the shorter windows.
  kSpreadOrPooled,
  /// The spread alone, and each reversal's own statistical errors replaced by the spread's
  /// standard deviation (what one reversal scatters by) when the group has at least two. For
  /// traces without instrument noise (the simulator's virtual DAQ): there the steady window's
  /// scatter is the suspension's own stress fluctuation, not noise, and carried to the
  /// hydrodynamic window it over-states eta_H's error 3-8x (and under-states eta_inf's:
  /// the fluctuation's correlation strain exceeds the steady window). Successive reversals of a
  /// simulation are independent to the measured precision (data/sim/README.md), so their spread
  /// is the error.
  kSpread,
};
/// "spread_or_pooled" / "spread".
[[nodiscard]] std::string across_reversal_errors_name(AcrossReversalErrors e);
/// Parses "spread_or_pooled" / "spread"; an error naming the value and the choices otherwise.
[[nodiscard]] Expected<AcrossReversalErrors> parse_across_reversal_errors(const std::string& name);

struct ReversalOptions {
  /// Solvent viscosity eta0 [Pa s]; required, finite and > 0.
  double eta0_Pa_s = 0.0;
  /// Nominal rate magnitude [1/s] overriding the fitted leg slopes (--rate); > 0 when given.
  std::optional<double> nominal_rate_1_per_s;
  /// Hydrodynamic window in strain since the reversal [-]; 0 <= min < max.
  double hydro_window_min_strain = 0.01;
  double hydro_window_max_strain = 0.2;
  /// eta_inf is the mean over the last `steady_fraction` of each leg's strain; 0 < f <= 0.5.
  double steady_fraction = 0.1;
  /// Rate normalisation of eta_rev (--rate-normalisation).
  RateNormalisation rate_normalisation = RateNormalisation::kMeasured;
  /// Samples whose measured rate is below this fraction of the nominal rate are masked in
  /// nominal mode, and in the steady part of a leg in measured mode; (0, 1].
  double rate_mask_fraction = 0.95;
  /// Measured mode: samples right after a reversal whose measured rate is below this fraction
  /// of nominal are masked (there the rate's relative error grows); (0, rate_mask_fraction].
  double measured_rate_mask_fraction = 0.3;
  /// Measured mode: samples whose local rate has a relative standard error above this are
  /// masked; (0, 1).
  double max_rate_relative_error = 0.05;
  /// Undo the first-order transducer lag with the profile's time constant (--no-lag-correction
  /// turns it off).
  bool lag_correction = true;
  /// Samples within this many transducer time constants after a reversal are masked when the
  /// lag is corrected; >= 0.
  double corrected_lag_mask_time_constants = 1.0;
  /// ... and when it is not corrected; >= 0.
  double lag_mask_time_constants = 5.0;
  /// Subtract the +/- antisymmetry stress offset per cycle (docs/physics.md §2.3 step 3). Off for
  /// simulated traces, which have no instrument offset.
  bool remove_stress_offset = true;
  /// Reversals whose nominal rates differ by less than this fraction form one rate group with
  /// its own summary; > 0.
  double rate_group_tolerance = 0.05;
  /// A last leg shorter than this fraction of the longest other leg is left out of the
  /// summaries (a stopped run); (0, 1].
  double short_leg_fraction = 0.9;
  /// Warn when the hydrodynamic window has to start above this strain [-]; >= 0.
  double window_start_warn_strain = 0.05;
  /// Every leg must span at least this strain [-]; > 0.
  double min_leg_strain = 0.2;
  /// eta_rev(gamma) curve: log-strain grid from `grid_min_strain` to the largest leg strain at
  /// `grid_points_per_decade` bins per decade. grid_min_strain > 0; 1 <= points <= 1000.
  double grid_min_strain = 1e-3;
  int grid_points_per_decade = 50;
  /// Block averaging keeps levels with at least this many blocks; >= 2.
  std::size_t min_blocks = 16;
  /// Local-rate estimator: centred line fit over at least this full width [s], > 0 ...
  double rate_window_s = 1e-3;
  /// ... widened until the estimator's noise (from the strain noise) is below this fraction of
  /// the nominal rate, so noise alone does not mask samples; 0 < f < 1 ...
  double rate_noise_target = 0.01;
  /// ... but never wider than this [s]; >= rate_window_s.
  double max_rate_window_s = 0.05;
  /// Warn when --rate differs from a fitted leg rate by more than this fraction; > 0.
  double rate_mismatch_warn_fraction = 0.05;
  /// Warn when eta_rev changes by more than this fraction across a steady window (not yet
  /// steady, slip, edge fracture: docs/physics.md §8 item 9); > 0.
  double steady_drift_warn_fraction = 0.02;
  /// Warn when the stress quantisation step exceeds this fraction of the hydrodynamic stress; > 0.
  double resolution_warn_fraction = 0.05;
  /// Errors across the reversals of a group (--across-reversal-errors).
  AcrossReversalErrors across_reversal_errors = AcrossReversalErrors::kSpreadOrPooled;
  /// Apex detection and line fits; its min_leg_amplitude is replaced by min_leg_strain.
  signal::LegOptions legs;
  /// Threads for the per-leg passes (each leg is analysed on its own; the result is the same
  /// bit for bit for every value, so it is not a provenance option and visit() leaves it out);
  /// 0: every hardware thread.
  unsigned threads = 1;

  [[nodiscard]] Status validate() const;

  /// Calls v(name, field) for every option, in declaration order (the provenance key names;
  /// nested leg options as "legs.<name>"). The one list that writes provenance and reads it
  /// back, so an option cannot be left out of either. `Self` is ReversalOptions, const or not.
  template <typename Self, typename Visitor>
  static void visit(Self& o, Visitor&& v) {
    v("eta0_Pa_s", o.eta0_Pa_s);
    v("nominal_rate_1_per_s", o.nominal_rate_1_per_s);
    v("hydro_window_min_strain", o.hydro_window_min_strain);
    v("hydro_window_max_strain", o.hydro_window_max_strain);
    v("steady_fraction", o.steady_fraction);
    v("rate_normalisation", o.rate_normalisation);
    v("rate_mask_fraction", o.rate_mask_fraction);
    v("measured_rate_mask_fraction", o.measured_rate_mask_fraction);
    v("max_rate_relative_error", o.max_rate_relative_error);
    v("lag_correction", o.lag_correction);
    v("corrected_lag_mask_time_constants", o.corrected_lag_mask_time_constants);
    v("lag_mask_time_constants", o.lag_mask_time_constants);
    v("remove_stress_offset", o.remove_stress_offset);
    v("rate_group_tolerance", o.rate_group_tolerance);
    v("short_leg_fraction", o.short_leg_fraction);
    v("window_start_warn_strain", o.window_start_warn_strain);
    v("min_leg_strain", o.min_leg_strain);
    v("grid_min_strain", o.grid_min_strain);
    v("grid_points_per_decade", o.grid_points_per_decade);
    v("min_blocks", o.min_blocks);
    v("rate_window_s", o.rate_window_s);
    v("rate_noise_target", o.rate_noise_target);
    v("max_rate_window_s", o.max_rate_window_s);
    v("rate_mismatch_warn_fraction", o.rate_mismatch_warn_fraction);
    v("steady_drift_warn_fraction", o.steady_drift_warn_fraction);
    v("resolution_warn_fraction", o.resolution_warn_fraction);
    v("across_reversal_errors", o.across_reversal_errors);
    v("legs.hysteresis_fraction", o.legs.hysteresis_fraction);
    v("legs.hysteresis_noise_multiple", o.legs.hysteresis_noise_multiple);
    v("legs.fit_near_fraction", o.legs.fit_near_fraction);
    v("legs.fit_far_fraction", o.legs.fit_far_fraction);
    v("legs.min_leg_amplitude", o.legs.min_leg_amplitude);
    v("legs.min_fit_samples", o.legs.min_fit_samples);
  }
};

struct ReversalDiagnostics {
  /// Minimum of the binned eta_rev(gamma) of this reversal, over groups of neighbouring bins
  /// holding at least 32 samples from the window start on [-].
  double eta_min = 0.0;
  double eta_min_strain = 0.0;  ///< strain since the reversal where it occurs [-]
  /// Strains where eta_rev first reaches eta_H + 0.5 eta_C and eta_H + 0.9 eta_C after the
  /// minimum [-]; NaN when it never does (or eta_C <= 0).
  double recovery_50_strain = 0.0;
  double recovery_90_strain = 0.0;
  double eta_before = 0.0;         ///< eta over the steady window of the leg before [-]
  double eta_before_stderr = 0.0;  ///< its statistical standard error [-]
  std::size_t masked_samples = 0;  ///< masked samples of the leg after the reversal
  std::size_t hydro_samples = 0;   ///< samples averaged for eta_H
  std::size_t steady_samples = 0;  ///< samples averaged for eta_inf
  /// Relative change of eta_rev across the steady window, from a line fit of eta vs gamma [-].
  double steady_drift_fraction = 0.0;
  double rate_window_s = 0.0;  ///< full width of the local-rate fit used on this leg [s]
  /// Full width of the stress-derivative fit of the lag correction [s]; 0 when not corrected.
  double lag_fit_window_s = 0.0;
  /// Origin of gamma: the time [s] and strain [-] of the apex (measured mode) or of the line
  /// intersection (nominal mode).
  double origin_time_s = 0.0;
  double origin_strain = 0.0;
  /// Mean measured rate over the hydrodynamic window over the nominal rate [-] (< 1 while the
  /// motor is still reaching its rate).
  double hydro_rate_fraction = 0.0;
  /// What the lag correction changed eta_H by (strain-weighted mean of tau dsigma/dt over
  /// eta0 rate in the window) [-].
  double lag_correction = 0.0;
  /// Slope of eta_rev against gamma over the steady window [1/strain] and its standard error.
  double steady_slope = 0.0;
  double steady_slope_stderr = 0.0;
};

struct ReversalRecord {
  std::size_t index = 0;             ///< 1 for the first reversal
  double time_s = 0.0;               ///< reversal instant (line intersection) [s]
  double shear_rate_1_per_s = 0.0;   ///< signed nominal rate of the leg after the reversal [1/s]
  double fitted_rate_1_per_s = 0.0;  ///< signed slope of that leg's strain fit [1/s]
  double leg_strain = 0.0;           ///< strain spanned by the leg after the reversal [-]
  /// false for a last leg that is shorter than the others (left out of the summaries).
  bool used = true;
  std::size_t rate_group = 0;  ///< index into ReversalResult::by_rate
  /// eta_H, eta_inf, eta_C [-] with their total standard errors (statistical (+) systematic,
  /// in quadrature) and both parts.
  double eta_H = 0.0, eta_H_stderr = 0.0;
  double eta_H_stderr_statistical = 0.0, eta_H_stderr_systematic = 0.0;
  double eta_inf = 0.0, eta_inf_stderr = 0.0;
  double eta_inf_stderr_statistical = 0.0, eta_inf_stderr_systematic = 0.0;
  double eta_C = 0.0, eta_C_stderr = 0.0;
  double eta_C_stderr_statistical = 0.0, eta_C_stderr_systematic = 0.0;
  double window_start_strain = 0.0;  ///< where the hydrodynamic window actually starts [-]
  /// Mean stress over the steady part before the reversal, offset removed [Pa].
  double stress_before_Pa = 0.0;
  /// Stress offset subtracted from this cycle's windows (the offset model at the hydrodynamic
  /// window) [Pa]; 0 when remove_stress_offset is off.
  double stress_offset_Pa = 0.0;
  ReversalDiagnostics diagnostics;
};

struct ReversalSummary {
  double shear_rate_1_per_s = 0.0;  ///< mean |nominal rate| over the reversals [1/s]
  std::size_t n_reversals = 0;      ///< reversals averaged (used ones of this rate)
  /// Means over reversals [-] and their total standard errors (NaN with one reversal), with the
  /// statistical and systematic parts.
  double eta_H = 0.0, eta_H_stderr = 0.0;
  double eta_H_stderr_statistical = 0.0, eta_H_stderr_systematic = 0.0;
  double eta_inf = 0.0, eta_inf_stderr = 0.0;
  double eta_inf_stderr_statistical = 0.0, eta_inf_stderr_systematic = 0.0;
  double eta_C = 0.0, eta_C_stderr = 0.0;
  double eta_C_stderr_statistical = 0.0, eta_C_stderr_systematic = 0.0;
};

/// One bin of the eta_rev(gamma) curve of one rate sign, averaged over reversals.
struct CurveBin {
  double strain = 0.0;      ///< geometric bin centre [-]
  double strain_low = 0.0;  ///< bin edges [-]
  double strain_high = 0.0;
  double mean = 0.0;  ///< mean over reversals of the per-reversal bin means [-]
  /// Standard error: of the per-reversal bin means (>= 2 reversals), else sample std/sqrt(count).
  double standard_error = 0.0;
  std::size_t count = 0;        ///< samples in the bin, all reversals
  std::size_t n_reversals = 0;  ///< reversals with at least one sample in the bin
};

struct ReversalCurve {
  int rate_sign = +1;          ///< sign of the rate after the reversal: +1 or -1
  std::vector<CurveBin> bins;  ///< non-empty bins only, increasing strain
};

struct ReversalResult {
  std::vector<ReversalRecord> reversals;  ///< every reversal, used or not
  /// The summary of the one rate present; with several rates every value is NaN (see by_rate)
  /// and n_reversals counts all used reversals.
  ReversalSummary summary;
  std::vector<ReversalSummary> by_rate;  ///< one per rate group, increasing rate
  std::vector<ReversalCurve> curves;     ///< one per rate sign present (+1 first)
  std::vector<signal::Leg> legs;         ///< the segmentation (legs[0] is the start-up)
  /// The trace's calibration warnings first, then the analysis' own; one line each.
  std::vector<std::string> warnings;

  // Diagnostics of the whole trace.
  double eta0_Pa_s = 0.0;          ///< the eta0 used [Pa s]
  double sample_interval_s = 0.0;  ///< mean sampling interval [s]
  /// Strain noise as the local-rate estimator sees it (measured from the scatter of the local
  /// slope on the first full leg), used to size the rate window [-].
  double strain_noise_rms = 0.0;
  double hysteresis_strain = 0.0;    ///< apex-detection hysteresis [-]
  std::size_t masked_samples = 0;    ///< masked samples over every leg after a reversal
  std::size_t analysed_samples = 0;  ///< samples of every leg after a reversal
  /// One flag per sample of the trace: 1 where the read-off masked the sample (motor
  /// transition, transducer lag, the reversal sample itself) on any leg, the start-up included;
  /// 0 elsewhere (also before and after the motion, where no leg is analysed).
  std::vector<std::uint8_t> sample_masked;
  bool drift_removed = false;   ///< from calibration
  double drift_Pa_per_s = 0.0;  ///< from calibration [Pa/s]
  /// Stress offset estimated from the +/- antisymmetry of consecutive steady legs: the mean of
  /// (sigma_k + sigma_{k+1}) / 2 (docs/physics.md §2.3 item 3) [Pa]; NaN with fewer than two legs.
  double antisymmetry_offset_Pa = 0.0;
  double antisymmetry_offset_stderr_Pa = 0.0;  ///< standard error of that mean [Pa]
  /// The offset model subtracted per cycle: "constant", "linear" (a significant drift), or
  /// "none" (remove_stress_offset off, or no +/- pair of legs).
  std::string offset_model = "none";
  double offset_slope_Pa_per_s = 0.0;  ///< slope of the linear model [Pa/s] (0 otherwise)
  double stress_resolution_Pa = 0.0;   ///< from calibration [Pa]
  /// What the read-off did, for provenance.
  RateNormalisation rate_normalisation = RateNormalisation::kMeasured;
  double torque_time_constant_s = 0.0;  ///< tau used by the lag correction or mask [s]
  bool lag_corrected = false;           ///< the transducer lag was deconvolved
  /// The lag model's residual: the relative error of tau that the stop at the end of the run
  /// shows (there the stress follows the motor's decaying rate; see analysis.cpp) [-], 0 for a
  /// right model; NaN without a correction or a rest after the motion.
  double lag_model_residual = 0.0;
  double lag_model_residual_stderr = 0.0;  ///< its standard error [-]

  /// A few lines: rate, eta_H, eta_inf, eta_C with errors, n reversals, warnings count.
  [[nodiscard]] std::string brief_report() const;
};

/// Runs the read-off. Errors (one line): invalid options; a trace with mismatched lengths, too
/// few or non-finite samples, or times that do not increase; no reversal found; a leg shorter
/// than min_leg_strain; a used leg so short that its steady window overlaps the hydrodynamic
/// window (naming the leg strain and the smallest usable one); masking that covers the whole
/// hydrodynamic window; a window with fewer than two valid samples.
[[nodiscard]] Expected<ReversalResult> analyze_reversals(const calibration::CalibratedTrace& trace,
                                                         const ReversalOptions& options);

}  // namespace shearrev::reversal
