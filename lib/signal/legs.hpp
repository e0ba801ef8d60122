#pragma once
/// Segmenting a triangle-wave strain (or motor-angle) signal into its straight legs, and locating
/// every reversal instant by intersecting straight-line fits on both sides of each apex.
///
/// Why line intersection: the apex of a measured triangle is rounded by the motor's velocity
/// step (5 ms on an ARES-G2) and blurred by noise, so the sample of the extreme strain is a poor
/// estimate of when the motor reversed. The two legs are straight away from the apex; their
/// fitted lines meet at the nominal reversal instant with a precision far below one sample
/// (docs/physics.md §3.2). Works in any linear unit of the signal (V, rad, strain).
#include <cstddef>
#include <span>
#include <vector>

#include "core/status.hpp"
#include "signal/motion.hpp"

namespace shearrev::signal {

struct LegOptions {
  /// An apex is accepted once the signal has come back from its running extreme by more than
  /// the hysteresis: max(hysteresis_fraction * (motion range), hysteresis_noise_multiple *
  /// noise_rms). Noise excursions smaller than that never create a reversal. 0 < f < 0.5.
  double hysteresis_fraction = 0.1;
  /// Noise floor of the hysteresis, in units of MotionWindow::noise_rms, >= 0.
  double hysteresis_noise_multiple = 10.0;
  /// The line fits on both sides of an apex use samples whose distance from the apex value lies
  /// in [fit_near_fraction, fit_far_fraction] of that leg's amplitude, which excludes the rounded
  /// region near the apex. 0 <= near < far <= 1.
  double fit_near_fraction = 0.02;
  double fit_far_fraction = 0.45;
  /// Every leg must span at least this much of the signal (same unit as x), >= 0. The reversal
  /// pipeline passes 0.2 strain (the end of the hydrodynamic window).
  double min_leg_amplitude = 0.0;
  /// Minimum number of samples in each line fit, >= 3.
  std::size_t min_fit_samples = 5;

  [[nodiscard]] Status validate() const;
};

struct Leg {
  std::size_t begin_index = 0;  ///< samples [begin_index, end_index) lie inside the leg
  std::size_t end_index = 0;
  double start_time_s = 0.0;  ///< motion start (first leg) or the reversal that opens it [s]
  double end_time_s = 0.0;    ///< the reversal that closes it, or the motion end [s]
  /// Signed slope of the straight-line fit of x against t over the leg's steady part (the leg
  /// without fit_near_fraction of its amplitude at either end) [x unit / s].
  double rate = 0.0;
  double rate_stderr = 0.0;       ///< standard error of `rate` from the fit residuals [x unit / s]
  bool starts_from_rest = false;  ///< the first leg: a start-up from rest, not a reversal
  double start_value = 0.0;       ///< x at start_time_s from the fitted line(s) [x unit]
  double end_value = 0.0;         ///< x at end_time_s from the fitted line(s) [x unit]
  /// |end_value - start_value| [x unit].
  [[nodiscard]] double amplitude() const;
};

struct TriangleSegmentation {
  std::vector<Leg> legs;                 ///< in time order; legs[0].starts_from_rest
  std::vector<double> reversal_times_s;  ///< reversal k opens legs[k + 1] [s]
  double hysteresis = 0.0;               ///< the hysteresis used [x unit]
};

/// Splits the motion window of a triangle-wave signal into legs and finds every reversal.
/// `t` strictly increasing, same length as `x`; `motion` from find_motion on the same signal.
/// Errors (kNotFound / kInvalidArgument, one line): no reversal in the motion window; a leg
/// spanning less than options.min_leg_amplitude; too few samples to fit a leg. The line fits
/// run on up to `threads` threads (the result is the same bits for every value).
[[nodiscard]] Expected<TriangleSegmentation> segment_triangle(TimeAxis t, std::span<const double> x,
                                                              const MotionWindow& motion,
                                                              const LegOptions& options = {},
                                                              unsigned threads = 1);

}  // namespace shearrev::signal
