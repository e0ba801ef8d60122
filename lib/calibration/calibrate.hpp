#pragma once
/// Volts -> torque/angle -> shear stress [Pa] and strain [-], for one block of a data file.
///
/// Voltage form (docs/physics.md section 2.3): sigma = (V_torque - O_t) g_t * 3/(2 pi R^3)
/// (cone) or 2/(pi R^3) (plate, at the rim); gamma = (V_strain - O_s) g_s / alpha (cone) or R/h
/// (plate).
/// Offsets: a number from the profile, or "auto" = the mean of the quiescent baseline before
/// motion (error when there is none). The strain is always zeroed at its resting value before
/// motion when that baseline exists.
///
/// Drift: when `remove_drift` and there are quiescent baselines both before and after motion,
/// the straight line through the two baseline means (at their mean times) is subtracted from
/// the stress, so both baselines average to zero; the trace reports it (drift_removed,
/// drift_Pa_per_s) and warns when the drift over the motion is large against the stress.
///
/// Direct form (simulations, exports: the file holds stress [Pa] and strain [-]): the stress is
/// used as is, because such files are already zeroed and a "baseline" may hold real residual
/// stress; only when the profile gives [channels.stress] offset_Pa is an offset applied ("auto"
/// then also enables the drift removal above). The strain is zeroed at its rest value before
/// motion, like in the voltage form (the reversal analysis only uses strain differences).
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "calibration/calibrated_trace.hpp"
#include "calibration/profile.hpp"
#include "core/dataset.hpp"
#include "core/status.hpp"
#include "signal/motion.hpp"

namespace shearrev::calibration {

struct CalibrationOptions {
  signal::MotionOptions motion;  ///< motion and baseline detection on the strain signal
  bool remove_drift = true;      ///< remove the linear stress drift between the two baselines
  /// Warn when the drift removed over the motion exceeds this fraction of the median |stress|
  /// during motion; > 0.
  double drift_warning_fraction = 0.05;
  /// Warn when the stress quantisation step exceeds this fraction of the median |stress|; > 0.
  double resolution_warning_fraction = 0.05;

  [[nodiscard]] Status validate() const;
};

/// The channel names calibration reads (for io::ReadOptions::channels): torque and strain (or
/// stress and strain), and the profile's time column when it has one.
[[nodiscard]] std::vector<std::string> required_channels(const InstrumentProfile& profile);

/// Calibrates one block. Errors (one line, naming `file_name`, the block and the channel): a
/// missing channel (listing those present), an undecoded channel, channels of different
/// lengths, too few samples, a non-finite sample (with its index), times that do not increase,
/// no motion in the strain signal, "auto" offsets without a baseline before motion.
[[nodiscard]] Expected<CalibratedTrace> calibrate_block(const Block& block,
                                                        const InstrumentProfile& profile,
                                                        std::string_view file_name,
                                                        const CalibrationOptions& options = {});

/// The same, into `out`, reusing the capacity of its sample vectors (for repeated calls on large
/// files: on 10^7 samples, first-touching 240 MB of fresh output dominates the cost). On error
/// `out` holds no valid result.
Status calibrate_block_into(const Block& block, const InstrumentProfile& profile,
                            std::string_view file_name, const CalibrationOptions& options,
                            CalibratedTrace& out);

/// The same as calibrate_block, taking over the stress and strain channels' samples: the
/// calibrated values are computed in their own storage, so a 10^7-sample trace is not held
/// twice (the reversal pipeline's peak memory). On success those two channels of `block` are
/// left empty; on error `block` is unchanged where the error was found before the transform
/// (every check precedes it).
[[nodiscard]] Expected<CalibratedTrace> calibrate_block_consuming(
    Block& block, const InstrumentProfile& profile, std::string_view file_name,
    const CalibrationOptions& options = {});

/// Robust estimate of the quantisation step of a signal: the 10th percentile of the positive
/// gaps between consecutive distinct values (ignoring gaps below 1e-9 of the largest |value|),
/// from at most 65536 evenly strided samples. 0 when all values are equal. Same unit as x.
[[nodiscard]] double quantisation_step(std::span<const double> x);

/// The fewest samples calibrate_block accepts.
inline constexpr std::size_t kMinCalibrationSamples = 32;

}  // namespace shearrev::calibration
