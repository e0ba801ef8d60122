#pragma once
/// The shear-reversal read-off of Lin et al., PRL 115, 228304 (2015): from a calibrated stress
/// and strain trace of a triangle-strain protocol, the relative viscosity after each reversal,
/// eta_rev(gamma), its hydrodynamic part eta_H (the plateau right after the reversal), the
/// steady value eta_inf and the contact part eta_C = eta_inf - eta_H (physics.md §3).
///
/// Contract (physics.md §3.2-3.3, §2.4, §8 items 6-8):
///  - The strain is split into legs (signal/legs.hpp); every reversal instant t_rev is where the
///    straight-line fits of strain vs time on both sides of the apex meet. The first leg (from
///    rest) is a start-up, not a reversal.
///  - The nominal rate of a leg is the slope of its straight-line fit, or --rate's magnitude with
///    the leg's sign. eta_rev(t) = sign(rate) sigma(t) / (|rate| eta0), with gamma =
///    |strain(t) - strain(t_rev)| from the MEASURED strain (strain(t_rev) from the line
///    intersection). Nothing is ever divided by a differentiated rate.
///  - Masked samples (used for nothing): those where the measured local rate (a centred line fit
///    over a short window) is below rate_mask_fraction of the nominal rate (motor transition),
///    those within lag_mask_time_constants transducer time constants after the reversal (or the
///    motion start), and the sample nearest the reversal instant itself.
///  - eta_H = mean of eta_rev over hydro_window_min_strain <= gamma <= hydro_window_max_strain;
///    when masking reaches past the window's lower bound the window starts at the first valid
///    strain (window_start_strain; a warning above window_start_warn_strain). eta_inf = mean
///    over the last steady_fraction of the leg's strain. Standard errors by block averaging
///    (signal::block_average), because the noise is correlated; for the short hydrodynamic
///    window at least its naive error times the steady window's sqrt(statistical inefficiency)
///    (same instrument noise, longer window). eta_C's from both in quadrature (disjoint
///    windows). Across reversals: the standard error of the per-reversal values (std/sqrt(n),
///    n >= 2; with one reversal its own errors, and a warning).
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
  /// Samples whose measured rate is below this fraction of the nominal rate are masked; (0, 1].
  double rate_mask_fraction = 0.95;
  /// Samples within this many transducer time constants after a reversal are masked; >= 0.
  double lag_mask_time_constants = 5.0;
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
  /// steady, slip, edge fracture: physics.md §8 item 9); > 0.
  double steady_drift_warn_fraction = 0.02;
  /// Warn when the stress quantisation step exceeds this fraction of the hydrodynamic stress; > 0.
  double resolution_warn_fraction = 0.05;
  /// Apex detection and line fits; its min_leg_amplitude is replaced by min_leg_strain.
  signal::LegOptions legs;

  [[nodiscard]] Status validate() const;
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
  double eta_before_stderr = 0.0;  ///< its block-averaged standard error [-]
  std::size_t masked_samples = 0;  ///< masked samples of the leg after the reversal
  std::size_t hydro_samples = 0;   ///< samples averaged for eta_H
  std::size_t steady_samples = 0;  ///< samples averaged for eta_inf
  /// Relative change of eta_rev across the steady window, from a line fit of eta vs gamma [-].
  double steady_drift_fraction = 0.0;
  double rate_window_s = 0.0;  ///< full width of the local-rate fit used on this leg [s]
};

struct ReversalRecord {
  std::size_t index = 0;             ///< 1 for the first reversal
  double time_s = 0.0;               ///< reversal instant (line intersection) [s]
  double shear_rate_1_per_s = 0.0;   ///< signed nominal rate of the leg after the reversal [1/s]
  double fitted_rate_1_per_s = 0.0;  ///< signed slope of that leg's strain fit [1/s]
  double leg_strain = 0.0;           ///< strain spanned by the leg after the reversal [-]
  double eta_H = 0.0, eta_H_stderr = 0.0;      ///< hydrodynamic relative viscosity [-]
  double eta_inf = 0.0, eta_inf_stderr = 0.0;  ///< steady relative viscosity [-]
  double eta_C = 0.0, eta_C_stderr = 0.0;      ///< contact part eta_inf - eta_H [-]
  double window_start_strain = 0.0;  ///< where the hydrodynamic window actually starts [-]
  double stress_before_Pa = 0.0;     ///< mean stress over the steady part before the reversal [Pa]
  ReversalDiagnostics diagnostics;
};

struct ReversalSummary {
  double shear_rate_1_per_s = 0.0;  ///< mean |nominal rate| over the reversals [1/s]
  std::size_t n_reversals = 0;
  double eta_H = 0.0, eta_H_stderr = 0.0;  ///< mean over reversals, its standard error [-]
  double eta_inf = 0.0, eta_inf_stderr = 0.0;
  double eta_C = 0.0, eta_C_stderr = 0.0;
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
  std::vector<ReversalRecord> reversals;
  ReversalSummary summary;
  std::vector<ReversalCurve> curves;  ///< one per rate sign present (+1 first)
  std::vector<signal::Leg> legs;      ///< the segmentation (legs[0] is the start-up)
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
  /// (sigma_k + sigma_{k+1}) / 2 (physics.md §2.3 item 3) [Pa]; NaN with fewer than two legs.
  double antisymmetry_offset_Pa = 0.0;
  double antisymmetry_offset_stderr_Pa = 0.0;  ///< NaN with fewer than two pairs [Pa]
  double stress_resolution_Pa = 0.0;           ///< from calibration [Pa]

  /// A few lines: rate, eta_H, eta_inf, eta_C with errors, n reversals, warnings count.
  [[nodiscard]] std::string brief_report() const;
};

/// Runs the read-off. Errors (one line): invalid options; a trace with mismatched lengths, too
/// few or non-finite samples, or times that do not increase; no reversal found; a leg shorter
/// than min_leg_strain; masking that covers the whole hydrodynamic window; a window with fewer
/// than two valid samples.
[[nodiscard]] Expected<ReversalResult> analyze_reversals(const calibration::CalibratedTrace& trace,
                                                         const ReversalOptions& options);

}  // namespace shearrev::reversal
