#pragma once
/// Finding when a strain-controlled motor starts and stops moving, from the strain (or motor
/// angle voltage) signal alone. Works in any linear unit of the signal (V, rad, strain).
#include <cstddef>
#include <span>

#include "core/status.hpp"
#include "core/time_axis.hpp"

namespace shearrev::signal {

struct MotionOptions {
  /// A sample belongs to the motion once it is farther than this fraction of the total range
  /// from the resting value. 0 < threshold < 0.5.
  double detect_fraction = 0.02;
  /// Minimum resting time for a quiescent baseline to count [s], >= 0.
  double min_baseline_s = 0.05;
  /// Minimum number of resting samples for a baseline to count, >= 2.
  std::size_t min_baseline_samples = 20;
  /// Samples within this time of the motion start/end are excluded from baselines [s], >= 0.
  double baseline_guard_s = 0.01;

  [[nodiscard]] Status validate() const;
};

struct MotionWindow {
  std::size_t start_index = 0;   ///< first sample at or after the start instant
  std::size_t end_index = 0;     ///< one past the last sample before the stop instant
  double start_time_s = 0.0;     ///< start instant: resting line meets the first leg's line [s]
  double end_time_s = 0.0;       ///< stop instant: last leg's line meets the final resting line [s]
  bool baseline_before = false;  ///< a quiescent baseline before motion exists
  bool baseline_after = false;   ///< and one after motion stops
  std::size_t baseline_before_end = 0;   ///< baseline before = [0, baseline_before_end)
  std::size_t baseline_after_begin = 0;  ///< baseline after = [baseline_after_begin, n)
  double resting_value_before = 0.0;     ///< mean signal over the baseline before
  double resting_value_after = 0.0;      ///< mean signal over the baseline after
  double noise_rms = 0.0;                ///< sample-to-sample noise of the signal (robust)
};

/// Finds the motion window of a signal that rests, moves (any piecewise-linear path with total
/// range R) and possibly rests again. Error (kNotFound) when the signal never moves by more than
/// the noise. `t` must be increasing and the same length as `x`.
[[nodiscard]] Expected<MotionWindow> find_motion(TimeAxis t, std::span<const double> x,
                                                 const MotionOptions& options = {});

/// Median of a copy of the samples (robust location); NaN when empty.
[[nodiscard]] double median(std::span<const double> x);

}  // namespace shearrev::signal
