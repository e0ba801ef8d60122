#pragma once
/// Torque-gain calibration from a Newtonian standard run with the triangle protocol
/// (docs/physics.md section 2.3, step 2).
///
/// On the steady part of every leg (away from the reversals, where the motor and the transducer
/// have settled) the true stress is eta_std * gammadot_leg, with gammadot_leg the slope of a
/// straight-line fit of the (calibrated) strain against time. The true torque is
/// M = sigma_true / stress_per_torque, and the torque voltage follows V = M / gain + offset.
/// Legs of both rate signs separate the gain from the offset.
///
/// The fit is a weighted linear least-squares regression of the legs' mean voltages on their
/// true torques, each leg weighted by 1/se^2 with se the block-averaged standard error of its
/// mean (Flyvbjerg-Petersen, so correlated noise such as mains hum is not mistaken for
/// independent samples). When the legs scatter more than their standard errors allow
/// (reduced chi^2 > 1 with at least one degree of freedom), the covariance is scaled by the
/// reduced chi^2 (Birge ratio), so the reported errors never claim more than the data support.
/// A linear torque drift between the quiescent baselines (when both exist) is removed from the
/// voltages first.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calibration/calibrate.hpp"
#include "calibration/profile.hpp"
#include "core/dataset.hpp"
#include "core/status.hpp"
#include "signal/legs.hpp"

namespace shearrev::calibration {

struct NewtonianFitOptions {
  double standard_viscosity_Pa_s = 0.0;  ///< viscosity of the standard at the run's T [Pa s], > 0
  CalibrationOptions calibration;        ///< motion detection; remove_drift applies to the volts
  signal::LegOptions legs;               ///< leg segmentation of the strain signal
  /// Fraction of each leg's duration left out after the reversal (or start) that opens it and
  /// before the one that closes it. [0, 0.9), and their sum < 0.9.
  double skip_after_reversal_fraction = 0.2;
  double skip_before_reversal_fraction = 0.05;
  /// At least this long is left out after a reversal [s], >= 0: the ARES-G2 velocity step is
  /// 5 ms (docs/physics.md 2.2).
  double min_skip_s = 0.02;
  /// And at least this many transducer time constants, >= 0.
  double skip_time_constants = 10.0;
  /// Legs with fewer steady samples are not used, >= 2.
  std::size_t min_leg_samples = 20;

  [[nodiscard]] Status validate() const;
};

/// One leg's contribution to the fit.
struct NewtonianLeg {
  std::size_t begin_index = 0;  ///< steady samples [begin_index, end_index)
  std::size_t end_index = 0;
  double rate_1_per_s = 0.0;     ///< signed strain rate of the leg (line fit) [1/s]
  double true_torque_N_m = 0.0;  ///< eta_std * rate / stress_per_torque [N m]
  double mean_V = 0.0;           ///< mean torque voltage over the steady samples [V]
  double mean_V_stderr = 0.0;    ///< its block-averaged standard error [V]
  double residual_V = 0.0;       ///< mean_V minus the fitted line [V]
};

struct NewtonianFit {
  double gain_N_m_per_V = 0.0;           ///< fitted torque gain [N m / V]
  double gain_stderr = 0.0;              ///< its standard error [N m / V]
  double offset_V = 0.0;                 ///< fitted torque offset (voltage at zero torque) [V]
  double offset_stderr = 0.0;            ///< [V]
  double gain_offset_correlation = 0.0;  ///< correlation coefficient of the two estimates
  double residual_rms_V = 0.0;     ///< rms of the per-sample residuals over the steady parts [V]
  double relative_residual = 0.0;  ///< residual_rms_V / rms of the fitted signal M/gain [-]
  double reduced_chi2 = 0.0;       ///< of the leg means against their standard errors
  std::size_t degrees_of_freedom = 0;  ///< legs used - 2
  bool covariance_scaled = false;      ///< errors scaled by sqrt(reduced_chi2) (Birge ratio)
  std::size_t samples_used = 0;
  std::vector<NewtonianLeg> legs;  ///< the legs used, in time order
  std::size_t legs_positive = 0;   ///< legs with a positive rate
  std::size_t legs_negative = 0;
  bool drift_removed = false;               ///< linear voltage drift between the baselines removed
  double drift_V_per_s = 0.0;               ///< [V / s]
  std::optional<double> baseline_offset_V;  ///< mean torque voltage at rest before motion [V]
  double standard_viscosity_Pa_s = 0.0;
  double stress_per_torque_Pa_per_N_m = 0.0;
  std::vector<std::string> warnings;  ///< one line each, naming the file

  /// A few lines: gain +- stderr, offset +- stderr, residuals, legs and warnings.
  [[nodiscard]] std::string brief_report() const;
};

/// Fits the torque gain and offset of `profile` (voltage form only) from a Newtonian standard
/// run in `block`. The strain channel is calibrated with the profile's strain gain and offset.
/// Errors (one line, naming the file): a direct-form profile, the calibration errors of
/// calibrate_block, no reversal, fewer than one usable leg of each rate sign, a torque voltage
/// that does not rise with the torque (gain <= 0: wrong column or inverted sign).
[[nodiscard]] Expected<NewtonianFit> fit_newtonian_standard(const Block& block,
                                                            const InstrumentProfile& profile,
                                                            std::string_view file_name,
                                                            const NewtonianFitOptions& options);

/// The profile written by `shearrev calibrate`: `old` with the fitted gain, the fitted numeric
/// offset (or "auto" when `keep_auto_offset`), version + 1, the given valid_from and
/// derived_from, and no source_path.
[[nodiscard]] InstrumentProfile derive_profile(const InstrumentProfile& old,
                                               const NewtonianFit& fit, std::string valid_from,
                                               std::string derived_from, bool keep_auto_offset);

}  // namespace shearrev::calibration
