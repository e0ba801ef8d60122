#include "signal/motion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "signal/statistics.hpp"

namespace shearrev::signal {

Status MotionOptions::validate() const {
  if (!(detect_fraction > 0.0 && detect_fraction < 0.5)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "motion.detect_fraction = {}; expected 0 < fraction < 0.5", detect_fraction);
  }
  if (!(min_baseline_s >= 0.0) || !(baseline_guard_s >= 0.0) || min_baseline_samples < 2) {
    return make_error(ErrorCode::kInvalidArgument,
                      "motion baseline options must be non-negative with at least 2 samples");
  }
  return Status::ok();
}

double median(std::span<const double> x) {
  if (x.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::vector<double> v(x.begin(), x.end());
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

namespace {
// Robust sample-to-sample noise: 1.4826 * MAD of second differences / sqrt(6) (second
// differences cancel the ramps of a piecewise-linear motion; white noise of variance s^2 gives
// them variance 6 s^2), from a strided subset so the cost stays small on 10^7 samples.
double robust_noise(std::span<const double> x) {
  if (x.size() < 4) return 0.0;
  const std::size_t stride = std::max<std::size_t>(1, x.size() / 200000);
  std::vector<double> d;
  d.reserve(x.size() / stride + 1);
  for (std::size_t i = 2; i < x.size(); i += stride) d.push_back(x[i] - 2.0 * x[i - 1] + x[i - 2]);
  const double med = median(d);
  for (double& v : d) v = std::abs(v - med);
  return 1.4826 * median(d) / std::sqrt(6.0);
}

// The time at which the resting level `rest` meets the straight line fitted to samples
// [begin, end) of the adjacent leg. Falls back to `fallback` when the fit is degenerate.
double intersect_with_rest(TimeAxis t, std::span<const double> x, std::size_t begin,
                           std::size_t end, double rest, double fallback) {
  if (end <= begin + 2) return fallback;
  const LinearFit fit = fit_line(t.subspan(begin, end - begin), x.subspan(begin, end - begin));
  if (!fit.valid || fit.slope == 0.0) return fallback;
  return (rest - fit.intercept) / fit.slope;
}
}  // namespace

Expected<MotionWindow> find_motion(TimeAxis t, std::span<const double> x,
                                   const MotionOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  const std::size_t n = x.size();
  if (t.size() != n || n < 8) {
    return make_error(ErrorCode::kInvalidArgument,
                      "motion detection needs at least 8 samples with times (got {} and {})", n,
                      t.size());
  }
  MotionWindow w;
  w.noise_rms = robust_noise(x);
  const auto [mn, mx] = std::minmax_element(x.begin(), x.end());
  const double range = *mx - *mn;
  if (!(range > 20.0 * w.noise_rms) || !(range > 0.0)) {
    return make_error(ErrorCode::kNotFound,
                      "no motion found: the strain signal spans {:.3g} (noise {:.3g}); expected "
                      "a motion much larger than the noise",
                      range, w.noise_rms);
  }
  const double threshold = options.detect_fraction * range + 5.0 * w.noise_rms;
  // Resting values are estimated from the samples of the first and last `min_baseline_s`
  // (at least 8, at most a quarter of the trace): a fixed time, not a fraction of the samples,
  // so a long trace with a short rest still finds its baselines.
  auto edge_samples = [&](bool from_end) {
    std::size_t k = 0;
    if (!from_end) {
      while (k < n && t[k] - t.front() < options.min_baseline_s) ++k;
    } else {
      while (k < n && t.back() - t[n - 1 - k] < options.min_baseline_s) ++k;
    }
    return std::clamp<std::size_t>(k, 8, std::max<std::size_t>(8, n / 4));
  };
  const std::span<const double> head = x.first(std::min(edge_samples(false), n));
  const std::span<const double> tail = x.last(std::min(edge_samples(true), n));
  const double rest0 = median(head);
  const double rest1 = median(tail);
  // An end of the trace that is still moving (a simulator's virtual DAQ starts and ends in
  // motion, with no rest): its edge samples rise or fall strictly, sample by sample, by more
  // than 20 times the noise in all. A rest is flat (equal values, or noise that turns
  // back), and so is the rest part of a short rest before a ramp. The motion then runs to that
  // end of the trace; without this the edge samples' median was taken as a resting level and
  // the motion was cut where the last leg passes it, at a sample time to round-off (so a strain
  // noise of 1e-12 moved the stop by a sample, and the last leg's eta_inf by 0.2 %).
  auto moving = [&](std::span<const double> edge) {
    if (edge.size() < 3) return false;
    const double span = std::abs(edge.back() - edge.front());
    if (!(span > 20.0 * w.noise_rms + 1e-9 * range)) return false;
    const bool rising = edge.back() > edge.front();
    const auto turns = [rising](double a, double b) { return rising ? !(b > a) : !(b < a); };
    return std::adjacent_find(edge.begin(), edge.end(), turns) == edge.end();
  };

  std::size_t first_moving = 0;
  if (!moving(head)) {
    while (first_moving < n && std::abs(x[first_moving] - rest0) <= threshold) ++first_moving;
  }
  std::size_t last_moving = n;
  if (!moving(tail)) {
    while (last_moving > 0 && std::abs(x[last_moving - 1] - rest1) <= threshold) --last_moving;
  }
  if (first_moving >= n || last_moving == 0 || last_moving <= first_moving) {
    return make_error(ErrorCode::kNotFound, "no motion found in the strain signal");
  }

  // Fit the first leg between the detection point and half its way to the first extremum,
  // then intersect with the resting level: that is the nominal start instant.
  auto leg_extent = [&](std::size_t from, int direction) {
    // Walk until the signal has moved 40 % of the range from the rest value, or turns back
    // (a first or last leg shorter than that: a run stopped part-way) by more than a noise-proof
    // margin; then stop at the turning point.
    std::size_t k = from;
    const double rest = direction > 0 ? rest0 : rest1;
    const double turn_margin = 0.02 * range + 5.0 * w.noise_rms;
    double farthest = 0.0;
    std::size_t farthest_k = from;
    while (k < n && k > 0 && std::abs(x[k] - rest) < 0.4 * range) {
      const double d = std::abs(x[k] - rest);
      if (d > farthest) {
        farthest = d;
        farthest_k = k;
      } else if (d < farthest - turn_margin) {
        return farthest_k;
      }
      k += direction > 0 ? 1 : -1;
    }
    return k;
  };
  const std::size_t fit_end = std::min(n, leg_extent(first_moving, +1));
  w.start_time_s = intersect_with_rest(t, x, first_moving, fit_end, rest0, t[first_moving]);
  const std::size_t fit_begin = leg_extent(last_moving - 1, -1);
  w.end_time_s = intersect_with_rest(t, x, std::min(fit_begin + 1, last_moving), last_moving, rest1,
                                     t[last_moving - 1]);
  w.start_time_s = std::clamp(w.start_time_s, t.front(), t[first_moving]);
  w.end_time_s = std::clamp(w.end_time_s, t[last_moving - 1], t.back());

  w.start_index =
      static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), w.start_time_s) - t.begin());
  w.end_index =
      static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), w.end_time_s) - t.begin());

  const double guard = options.baseline_guard_s;
  w.baseline_before_end = static_cast<std::size_t>(
      std::lower_bound(t.begin(), t.end(), w.start_time_s - guard) - t.begin());
  w.baseline_after_begin = static_cast<std::size_t>(
      std::upper_bound(t.begin(), t.end(), w.end_time_s + guard) - t.begin());
  w.baseline_before = w.baseline_before_end >= options.min_baseline_samples &&
                      t[w.baseline_before_end - 1] - t.front() >= options.min_baseline_s;
  w.baseline_after = n - w.baseline_after_begin >= options.min_baseline_samples &&
                     w.baseline_after_begin < n &&
                     t.back() - t[w.baseline_after_begin] >= options.min_baseline_s;
  w.resting_value_before = w.baseline_before ? mean(x.first(w.baseline_before_end)) : x.front();
  w.resting_value_after = w.baseline_after ? mean(x.subspan(w.baseline_after_begin)) : x.back();
  return w;
}

}  // namespace shearrev::signal
