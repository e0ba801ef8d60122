#include "signal/legs.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

#include "signal/statistics.hpp"

namespace shearrev::signal {

Status LegOptions::validate() const {
  if (!(hysteresis_fraction > 0.0 && hysteresis_fraction < 0.5)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "legs.hysteresis_fraction = {}; expected 0 < fraction < 0.5",
                      hysteresis_fraction);
  }
  if (!(hysteresis_noise_multiple >= 0.0) || !std::isfinite(hysteresis_noise_multiple)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "legs.hysteresis_noise_multiple = {}; expected a finite value >= 0",
                      hysteresis_noise_multiple);
  }
  if (!(fit_near_fraction >= 0.0 && fit_near_fraction < fit_far_fraction &&
        fit_far_fraction <= 1.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "legs.fit_near_fraction = {}, legs.fit_far_fraction = {}; expected "
                      "0 <= near < far <= 1",
                      fit_near_fraction, fit_far_fraction);
  }
  if (!(min_leg_amplitude >= 0.0) || !std::isfinite(min_leg_amplitude)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "legs.min_leg_amplitude = {}; expected a finite value >= 0",
                      min_leg_amplitude);
  }
  if (min_fit_samples < 3) {
    return make_error(ErrorCode::kInvalidArgument, "legs.min_fit_samples = {}; expected >= 3",
                      min_fit_samples);
  }
  return Status::ok();
}

double Leg::amplitude() const { return std::abs(end_value - start_value); }

namespace {

// A fitted line in point-slope form about its own centroid, x = x_mean + slope (t - t_mean),
// which keeps intersections accurate even when t carries a large offset.
struct Line {
  double t_mean = 0.0;
  double x_mean = 0.0;
  double slope = 0.0;
  double slope_stderr = 0.0;
  [[nodiscard]] double at(double time) const { return x_mean + slope * (time - t_mean); }
};

Line fit_range(TimeAxis t, std::span<const double> x, std::size_t begin, std::size_t end) {
  const auto ts = t.subspan(begin, end - begin);
  const auto xs = x.subspan(begin, end - begin);
  const LinearFit fit = fit_line(ts, xs);
  Line line;
  line.t_mean = fit.x_mean;  // mean(ts), mean(xs)
  line.x_mean = fit.y_mean;
  line.slope = fit.slope;
  line.slope_stderr = fit.slope_stderr;
  return line;
}

// Samples of the leg bounded by `limit` (exclusive, walking in `step` direction from `apex`) whose
// distance from x[apex] lies in [near, far]: returns [first, last) in increasing index order.
struct Range {
  std::size_t begin = 0;
  std::size_t end = 0;
  [[nodiscard]] std::size_t size() const { return end > begin ? end - begin : 0; }
};
Range walk_from(std::span<const double> x, std::size_t apex, std::size_t limit, bool forward,
                double near, double far) {
  const double apex_value = x[apex];
  std::size_t i = apex;
  auto can_step = [&] { return forward ? i + 1 < limit : i > limit; };
  auto step = [&] { forward ? ++i : --i; };
  while (can_step() && std::abs(x[i] - apex_value) < near) step();
  const std::size_t inner = i;
  while (can_step() && std::abs(x[i] - apex_value) <= far) step();
  const std::size_t outer = i;
  return forward ? Range{inner, outer} : Range{outer + 1, inner + 1};
}

// Runs work(k) for every k < n, in `threads` contiguous blocks of k, one per thread (the
// calling one included); one thread below kMinItemsPerThread items a thread.
template <typename Work>
void for_each_index(std::size_t n, unsigned threads, const Work& work) {
  constexpr std::size_t kMinItemsPerThread = 8;
  const std::size_t parts =
      std::clamp<std::size_t>(n / kMinItemsPerThread, 1, std::max(1u, threads));
  auto block = [&](std::size_t part) {
    for (std::size_t k = n * part / parts; k < n * (part + 1) / parts; ++k) work(k);
  };
  std::vector<std::thread> pool;
  pool.reserve(parts - 1);
  for (std::size_t part = 1; part < parts; ++part) pool.emplace_back(block, part);
  block(0);
  for (std::thread& thread : pool) thread.join();
}

// Step 1 of segment_triangle: the apexes, a running extreme that the signal leaves by more than
// the hysteresis h, in one pass over [begin, end). Error when there is none.
Expected<std::vector<std::size_t>> find_apexes(TimeAxis t, std::span<const double> x,
                                               std::size_t begin, std::size_t end, double range,
                                               double h) {
  std::vector<std::size_t> apexes;
  int direction = 0;
  std::size_t extreme = begin;
  for (std::size_t i = begin; i < end; ++i) {
    const double v = x[i];
    if (direction == 0) {
      if (std::abs(v - x[begin]) > h) {
        direction = v > x[begin] ? +1 : -1;
        extreme = i;
      }
      continue;
    }
    const bool further = direction > 0 ? v > x[extreme] : v < x[extreme];
    if (further) {
      extreme = i;
    } else if (std::abs(x[extreme] - v) > h) {
      apexes.push_back(extreme);
      direction = -direction;
      extreme = i;
    }
  }
  if (apexes.empty()) {
    return make_error(ErrorCode::kNotFound,
                      "no reversal found: between t = {:.6g} s and {:.6g} s the signal spans "
                      "{:.4g} without turning back by more than the hysteresis {:.3g}; expected "
                      "a triangle wave with at least one apex",
                      t[begin], t[end - 1], range, h);
  }
  return apexes;
}

// Step 2: the raw corner points of the legs: motion start, apexes, and the last leg's end at its
// extreme in its own direction: that is where the motor stopped even when the motion window runs
// on into the final rest (or the recording ends mid-leg).
std::vector<std::size_t> leg_corners(std::span<const double> x,
                                     const std::vector<std::size_t>& apexes, std::size_t begin,
                                     std::size_t end) {
  std::vector<std::size_t> corners;
  corners.reserve(apexes.size() + 2);
  corners.push_back(begin);
  corners.insert(corners.end(), apexes.begin(), apexes.end());
  const double last_direction = x[apexes.back()] > x[end - 1] ? -1.0 : 1.0;
  std::size_t stop = apexes.back();
  for (std::size_t i = apexes.back(); i < end; ++i) {
    if (last_direction * (x[i] - x[stop]) > 0.0) stop = i;
  }
  corners.push_back(stop);
  return corners;
}

// The corner-to-corner amplitude of leg `leg`.
double raw_amplitude(std::span<const double> x, const std::vector<std::size_t>& corners,
                     std::size_t leg) {
  return std::abs(x[corners[leg + 1]] - x[corners[leg]]);
}

// The fitted lines' values on both sides of each reversal instant (they differ by the fits'
// scatter; a leg's end value is their mean).
struct ApexValues {
  std::vector<double> left, right;
};

// Step 3: the reversal instants, where the lines fitted on both sides of each apex intersect,
// into out.reversal_times_s. The fits are the bulk of the work (O(leg) each) and pure functions
// of their samples, so they are computed first, on up to `threads` threads (the same bits on any
// number); the checks then go in apex order, so the first error is the serial one.
Expected<ApexValues> reversal_instants(TimeAxis t, std::span<const double> x,
                                       const std::vector<std::size_t>& apexes,
                                       const std::vector<std::size_t>& corners,
                                       const LegOptions& options, unsigned threads,
                                       TriangleSegmentation& out) {
  struct ApexFit {
    Range left, right;
    Line l, r;
  };
  std::vector<ApexFit> apex_fits(apexes.size());
  for_each_index(apexes.size(), threads, [&](std::size_t k) {
    const std::size_t apex = apexes[k];
    const double a_left = raw_amplitude(x, corners, k);
    const double a_right = raw_amplitude(x, corners, k + 1);
    ApexFit& f = apex_fits[k];
    f.left = walk_from(x, apex, corners[k], false, options.fit_near_fraction * a_left,
                       options.fit_far_fraction * a_left);
    f.right = walk_from(x, apex, corners[k + 2] + 1, true, options.fit_near_fraction * a_right,
                        options.fit_far_fraction * a_right);
    if (f.left.size() < options.min_fit_samples || f.right.size() < options.min_fit_samples) return;
    f.l = fit_range(t, x, f.left.begin, f.left.end);
    f.r = fit_range(t, x, f.right.begin, f.right.end);
  });
  ApexValues values{.left = std::vector<double>(apexes.size()),
                    .right = std::vector<double>(apexes.size())};
  for (std::size_t k = 0; k < apexes.size(); ++k) {
    const std::size_t apex = apexes[k];
    const Range& left = apex_fits[k].left;
    const Range& right = apex_fits[k].right;
    if (left.size() < options.min_fit_samples || right.size() < options.min_fit_samples) {
      return make_error(ErrorCode::kNotFound,
                        "reversal {} near t = {:.6g} s: only {} and {} samples on the straight "
                        "parts before and after the apex; expected at least {} on each side",
                        k + 1, t[apex], left.size(), right.size(), options.min_fit_samples);
    }
    const Line& l = apex_fits[k].l;
    const Line& r = apex_fits[k].r;
    if (!(l.slope * r.slope < 0.0)) {
      return make_error(ErrorCode::kNotFound,
                        "reversal {} near t = {:.6g} s: the legs before and after the apex have "
                        "slopes {:.4g} and {:.4g} per s; expected opposite signs",
                        k + 1, t[apex], l.slope, r.slope);
    }
    // l.at(t) == r.at(t)  =>  t = (r.x - l.x + l.slope l.t - r.slope r.t) / (l.slope - r.slope)
    double t_rev =
        (r.x_mean - l.x_mean + l.slope * l.t_mean - r.slope * r.t_mean) / (l.slope - r.slope);
    // The lines can only meet between the two fitted ranges; clamp against pathological fits.
    t_rev = std::clamp(t_rev, t[left.end - 1], t[right.begin]);
    out.reversal_times_s.push_back(t_rev);
    values.left[k] = l.at(t_rev);
    values.right[k] = r.at(t_rev);
  }
  return values;
}

// A leg's straight part (its sample count) and the line fitted to it.
struct SteadyFit {
  std::size_t samples = 0;
  Line line;
};

// Step 4: each leg's time and index span (between the reversal instants; the motion window at
// the ends) into out.legs, and the line fitted to its straight part, away from both corners by
// fit_near_fraction of the raw amplitude; on up to `threads` threads as in step 3.
std::vector<SteadyFit> fit_steady_parts(TimeAxis t, std::span<const double> x,
                                        const MotionWindow& motion,
                                        const std::vector<std::size_t>& corners, std::size_t begin,
                                        std::size_t end, const LegOptions& options,
                                        unsigned threads, TriangleSegmentation& out) {
  const std::size_t n_legs = corners.size() - 1;
  out.legs.resize(n_legs);
  std::vector<SteadyFit> steady_fits(n_legs);
  for_each_index(n_legs, threads, [&](std::size_t k) {
    Leg& leg = out.legs[k];
    leg.starts_from_rest = k == 0;
    leg.start_time_s = k == 0 ? motion.start_time_s : out.reversal_times_s[k - 1];
    leg.end_time_s = k + 1 < n_legs ? out.reversal_times_s[k] : motion.end_time_s;
    leg.begin_index = k == 0
                          ? begin
                          : static_cast<std::size_t>(
                                std::lower_bound(t.begin(), t.end(), leg.start_time_s) - t.begin());
    leg.end_index = k + 1 < n_legs
                        ? static_cast<std::size_t>(
                              std::lower_bound(t.begin(), t.end(), leg.end_time_s) - t.begin())
                        : end;
    const double margin = options.fit_near_fraction * raw_amplitude(x, corners, k);
    std::size_t a = leg.begin_index;
    std::size_t b = leg.end_index;
    const double x_start = x[corners[k]];
    const double x_end = x[corners[k + 1]];
    while (a < b && std::abs(x[a] - x_start) < margin) ++a;
    while (b > a && std::abs(x[b - 1] - x_end) < margin) --b;
    steady_fits[k].samples = b - a;
    if (b - a >= options.min_fit_samples) steady_fits[k].line = fit_range(t, x, a, b);
  });
  return steady_fits;
}

// Step 5, in leg order (the first error is the serial one): each leg's rate from its straight
// part's line and its end values (the reversal instants' line values; the first leg's start and
// the last leg's stop from its own line), checked against min_fit_samples and min_leg_amplitude.
Status finish_legs(TimeAxis t, std::span<const double> x, const std::vector<std::size_t>& corners,
                   std::size_t end, const std::vector<SteadyFit>& steady_fits,
                   const ApexValues& apex_values, const LegOptions& options,
                   TriangleSegmentation& out) {
  const std::size_t n_legs = out.legs.size();
  const std::vector<double>& left_value = apex_values.left;
  const std::vector<double>& right_value = apex_values.right;
  for (std::size_t k = 0; k < n_legs; ++k) {
    Leg& leg = out.legs[k];
    if (steady_fits[k].samples < options.min_fit_samples) {
      return make_error(ErrorCode::kNotFound,
                        "leg {} (t = {:.6g} s to {:.6g} s) has {} samples on its straight part; "
                        "expected at least {}",
                        k, leg.start_time_s, leg.end_time_s, steady_fits[k].samples,
                        options.min_fit_samples);
    }
    const Line& fit = steady_fits[k].line;
    leg.rate = fit.slope;
    leg.rate_stderr = fit.slope_stderr;
    leg.start_value =
        k == 0 ? fit.at(leg.start_time_s) : 0.5 * (left_value[k - 1] + right_value[k - 1]);
    if (k + 1 < n_legs) {
      leg.end_value = 0.5 * (left_value[k] + right_value[k]);
    } else {
      // Where the fitted line reaches the leg's extreme, if that comes before the motion end.
      const double stop_time = fit.t_mean + (x[corners[k + 1]] - fit.x_mean) / fit.slope;
      if (std::isfinite(stop_time) && stop_time > leg.start_time_s && stop_time < leg.end_time_s) {
        leg.end_time_s = stop_time;
        leg.end_index = std::min(
            end,
            static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), stop_time) - t.begin()) +
                1);
      }
      leg.end_value = fit.at(leg.end_time_s);
    }
    if (leg.amplitude() < options.min_leg_amplitude) {
      return make_error(ErrorCode::kInvalidArgument,
                        "leg {} (t = {:.6g} s to {:.6g} s) spans {:.4g}; expected legs of at "
                        "least {:.4g}",
                        k, leg.start_time_s, leg.end_time_s, leg.amplitude(),
                        options.min_leg_amplitude);
    }
  }
  return Status::ok();
}

}  // namespace

Expected<TriangleSegmentation> segment_triangle(TimeAxis t, std::span<const double> x,
                                                const MotionWindow& motion,
                                                const LegOptions& options, unsigned threads) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  const std::size_t n = x.size();
  if (t.size() != n) {
    return make_error(ErrorCode::kInvalidArgument,
                      "leg segmentation: {} times for {} samples; expected equal lengths", t.size(),
                      n);
  }
  const std::size_t begin = motion.start_index;
  const std::size_t end = std::min(motion.end_index, n);
  if (end <= begin || end - begin < 4 * options.min_fit_samples) {
    return make_error(ErrorCode::kNotFound,
                      "no reversal found: the motion window holds {} samples; expected a "
                      "triangle wave with at least {}",
                      end > begin ? end - begin : 0, 4 * options.min_fit_samples);
  }

  const auto [lo, hi] = std::minmax_element(x.begin() + static_cast<std::ptrdiff_t>(begin),
                                            x.begin() + static_cast<std::ptrdiff_t>(end));
  const double range = *hi - *lo;
  TriangleSegmentation out;
  out.hysteresis = std::max(options.hysteresis_fraction * range,
                            options.hysteresis_noise_multiple * motion.noise_rms);

  SHEARREV_ASSIGN_OR_RETURN(const std::vector<std::size_t> apexes,
                            find_apexes(t, x, begin, end, range, out.hysteresis));
  const std::vector<std::size_t> corners = leg_corners(x, apexes, begin, end);
  SHEARREV_ASSIGN_OR_RETURN(const ApexValues apex_values,
                            reversal_instants(t, x, apexes, corners, options, threads, out));
  const std::vector<SteadyFit> steady_fits =
      fit_steady_parts(t, x, motion, corners, begin, end, options, threads, out);
  SHEARREV_RETURN_IF_ERROR(finish_legs(t, x, corners, end, steady_fits, apex_values, options, out));
  return out;
}

}  // namespace shearrev::signal
