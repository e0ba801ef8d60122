#include "reversal/analysis.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <span>

#include "core/check.hpp"
#include "reversal/local_rate.hpp"
#include "reversal/log_grid.hpp"
#include "signal/motion.hpp"
#include "signal/statistics.hpp"

namespace shearrev::reversal {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Samples per group of bins for the minimum / recovery diagnostics.
constexpr std::size_t kMinDiagnosticGroupCount = 32;

Status invalid(const char* field, double value, const char* rule) {
  return make_error(ErrorCode::kInvalidArgument, "reversal option {} = {}; expected {}", field,
                    value, rule);
}
}  // namespace

std::string rate_normalisation_name(RateNormalisation n) {
  return n == RateNormalisation::kNominal ? "nominal" : "measured";
}

Expected<RateNormalisation> parse_rate_normalisation(const std::string& name) {
  if (name == "measured") return RateNormalisation::kMeasured;
  if (name == "nominal") return RateNormalisation::kNominal;
  return make_error(ErrorCode::kInvalidArgument,
                    "rate normalisation '{}'; expected 'measured' (the local rate from the strain "
                    "channel) or 'nominal' (the leg's nominal rate)",
                    name);
}

Status ReversalOptions::validate() const {
  if (!(eta0_Pa_s > 0.0) || !std::isfinite(eta0_Pa_s)) {
    return invalid("eta0_Pa_s", eta0_Pa_s,
                   "a finite solvent viscosity > 0 Pa s (pass --eta0 or --temperature)");
  }
  if (nominal_rate_1_per_s &&
      (!(*nominal_rate_1_per_s > 0.0) || !std::isfinite(*nominal_rate_1_per_s))) {
    return invalid("nominal_rate_1_per_s (--rate)", *nominal_rate_1_per_s,
                   "a finite rate magnitude > 0 1/s");
  }
  if (!(hydro_window_min_strain >= 0.0) || !(hydro_window_max_strain > hydro_window_min_strain) ||
      !std::isfinite(hydro_window_max_strain)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "reversal option hydrodynamic window = [{}, {}]; expected 0 <= min < max",
                      hydro_window_min_strain, hydro_window_max_strain);
  }
  if (!(steady_fraction > 0.0 && steady_fraction <= 0.5)) {
    return invalid("steady_fraction", steady_fraction, "0 < fraction <= 0.5");
  }
  if (!(rate_mask_fraction > 0.0 && rate_mask_fraction <= 1.0)) {
    return invalid("rate_mask_fraction", rate_mask_fraction, "0 < fraction <= 1");
  }
  if (!(measured_rate_mask_fraction > 0.0 && measured_rate_mask_fraction <= rate_mask_fraction)) {
    return invalid("measured_rate_mask_fraction", measured_rate_mask_fraction,
                   "0 < fraction <= rate_mask_fraction");
  }
  if (!(max_rate_relative_error > 0.0 && max_rate_relative_error < 1.0)) {
    return invalid("max_rate_relative_error", max_rate_relative_error, "0 < fraction < 1");
  }
  if (!(corrected_lag_mask_time_constants >= 0.0) ||
      !std::isfinite(corrected_lag_mask_time_constants)) {
    return invalid("corrected_lag_mask_time_constants", corrected_lag_mask_time_constants,
                   "a finite value >= 0");
  }
  if (!(lag_mask_time_constants >= 0.0) || !std::isfinite(lag_mask_time_constants)) {
    return invalid("lag_mask_time_constants", lag_mask_time_constants, "a finite value >= 0");
  }
  if (!(rate_group_tolerance > 0.0) || !std::isfinite(rate_group_tolerance)) {
    return invalid("rate_group_tolerance", rate_group_tolerance, "a finite fraction > 0");
  }
  if (!(short_leg_fraction > 0.0 && short_leg_fraction <= 1.0)) {
    return invalid("short_leg_fraction", short_leg_fraction, "0 < fraction <= 1");
  }
  if (!(window_start_warn_strain >= 0.0)) {
    return invalid("window_start_warn_strain", window_start_warn_strain, "a strain >= 0");
  }
  if (!(min_leg_strain > 0.0) || !std::isfinite(min_leg_strain)) {
    return invalid("min_leg_strain", min_leg_strain, "a finite strain > 0");
  }
  if (!(grid_min_strain > 0.0) || !std::isfinite(grid_min_strain)) {
    return invalid("grid_min_strain", grid_min_strain, "a finite strain > 0");
  }
  if (grid_points_per_decade < 1 || grid_points_per_decade > 1000) {
    return invalid("grid_points_per_decade", grid_points_per_decade, "1 <= points <= 1000");
  }
  if (min_blocks < 2) {
    return invalid("min_blocks", static_cast<double>(min_blocks), "at least 2 blocks");
  }
  if (!(rate_window_s > 0.0) || !std::isfinite(rate_window_s)) {
    return invalid("rate_window_s", rate_window_s, "a finite time > 0 s");
  }
  if (!(max_rate_window_s >= rate_window_s) || !std::isfinite(max_rate_window_s)) {
    return invalid("max_rate_window_s", max_rate_window_s, "a finite time >= rate_window_s");
  }
  if (!(rate_noise_target > 0.0 && rate_noise_target < 1.0)) {
    return invalid("rate_noise_target", rate_noise_target, "0 < fraction < 1");
  }
  if (!(rate_mismatch_warn_fraction > 0.0)) {
    return invalid("rate_mismatch_warn_fraction", rate_mismatch_warn_fraction, "a fraction > 0");
  }
  if (!(steady_drift_warn_fraction > 0.0)) {
    return invalid("steady_drift_warn_fraction", steady_drift_warn_fraction, "a fraction > 0");
  }
  if (!(resolution_warn_fraction > 0.0)) {
    return invalid("resolution_warn_fraction", resolution_warn_fraction, "a fraction > 0");
  }
  return legs.validate();
}

namespace {

// Mean and standard error of the mean of independent values (NaN error for fewer than two).
struct Spread {
  double mean = kNaN;
  double standard_error = kNaN;
  std::size_t n = 0;
};
Spread independent_stats(std::span<const double> v) {
  Spread s;
  s.n = v.size();
  if (v.empty()) return s;
  s.mean = signal::mean(v);
  if (v.size() < 2) return s;
  double ss = 0.0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.standard_error =
      std::sqrt(ss / static_cast<double>(v.size() - 1) / static_cast<double>(v.size()));
  return s;
}

double sum_k2(std::size_t k) {  // sum_{j=-k..k} j^2
  const double d = static_cast<double>(k);
  return d * (d + 1.0) * (2.0 * d + 1.0) / 3.0;
}

// The strain noise that the local-rate estimator sees, measured rather than modelled: the
// standard deviation of the local slope over the straight middle half of `leg`, converted back
// to an equivalent white strain noise sigma_x = sd(slope) dt sqrt(sum j^2). Measuring covers
// every kind of noise alike (white, correlated, ADC staircases, where a robust second-difference
// estimate reads 0). At most 4096 strided samples.
double effective_strain_noise(std::span<const double> t, std::span<const double> x,
                              const signal::Leg& leg, double dt, std::size_t half_width) {
  const std::size_t len = leg.end_index - leg.begin_index;
  const std::size_t from = leg.begin_index + len / 4;
  const std::size_t to = leg.begin_index + 3 * len / 4;
  if (to <= from + 2) return 0.0;
  const std::size_t stride = std::max<std::size_t>(1, (to - from) / 4096);
  LocalRate rate(t, x, half_width);
  double sum = 0.0, sum2 = 0.0;
  std::size_t n = 0;
  for (std::size_t i = from; i < to; i += stride) {
    const double r = rate.at(i);
    if (!std::isfinite(r)) continue;
    sum += r;
    sum2 += r * r;
    ++n;
  }
  if (n < 3) return 0.0;
  const double m = sum / static_cast<double>(n);
  const double sd = std::sqrt(
      std::max(0.0, (sum2 - static_cast<double>(n) * m * m) / static_cast<double>(n - 1)));
  return sd * dt * std::sqrt(sum_k2(rate.half_width()));
}

std::size_t min_half_width(const ReversalOptions& o, double dt) {
  return std::max<std::size_t>(2,
                               static_cast<std::size_t>(std::llround(0.5 * o.rate_window_s / dt)));
}

// Half-width (samples) of the local-rate fit: at least rate_window_s wide, wide enough that the
// slope noise sigma_x / sqrt(sum (t - tbar)^2) = sigma_x / (dt sqrt(m (m+1) (2m+1) / 3)) is
// below rate_noise_target |rate|, and at most max_rate_window_s wide.
std::size_t rate_half_width(const ReversalOptions& o, double dt, double noise, double rate,
                            bool* capped) {
  const auto from_time = [dt](double width) {
    return std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(0.5 * width / dt)));
  };
  const std::size_t lo = min_half_width(o, dt);
  const std::size_t hi = std::max(lo, from_time(o.max_rate_window_s));
  const double q = noise / (dt * o.rate_noise_target * std::abs(rate));
  const double needed = q * q;  // m (m+1) (2m+1) / 3 must reach this
  std::size_t m = lo;
  if (sum_k2(m) < needed) {
    m = std::max(m, static_cast<std::size_t>(std::cbrt(1.5 * needed)));
    while (m < hi && sum_k2(m) < needed) ++m;
  }
  *capped = m >= hi && sum_k2(hi) < needed;
  return std::min(m, hi);
}

// Half-width (samples) of the stress-derivative fit of the lag correction: the narrowest centred
// line fit for which the correction tau * slope adds at most the stress noise itself,
// tau / (dt sqrt(sum j^2)) <= 1 (white noise; a wider fit would only blur the reversal).
std::size_t lag_half_width(double tau, double dt) {
  const double needed = (tau / dt) * (tau / dt);
  std::size_t m = 1;
  while (sum_k2(m) < needed && m < 100000) ++m;
  return m;
}

// Least-squares quadratic x ~ c0 + c1 u + c2 u^2 over samples [a, b) with u = (t - t_ref) /
// scale (scaled so the 3x3 normal equations stay well conditioned), by Cramer's rule: small
// enough that a general solver would only add overhead. `valid` is false for fewer than three
// samples or a singular system.
struct Quadratic {
  double c0 = 0.0, c1 = 0.0, c2 = 0.0;
  double t_ref = 0.0, scale = 1.0;
  bool valid = false;
  [[nodiscard]] double at(double t) const {
    const double u = (t - t_ref) / scale;
    return c0 + c1 * u + c2 * u * u;
  }
};
Quadratic fit_quadratic(std::span<const double> t, std::span<const double> x, std::size_t a,
                        std::size_t b, std::size_t centre) {
  Quadratic q;
  q.t_ref = t[centre];
  q.scale = std::max(t[b - 1] - t[centre], t[centre] - t[a]);
  if (!(q.scale > 0.0) || b - a < 3) return q;
  const double x_ref = x[centre];
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, y0 = 0, y1 = 0, y2 = 0;
  for (std::size_t i = a; i < b; ++i) {
    const double u = (t[i] - q.t_ref) / q.scale;
    const double y = x[i] - x_ref;
    const double u2 = u * u;
    s0 += 1.0;
    s1 += u;
    s2 += u2;
    s3 += u2 * u;
    s4 += u2 * u2;
    y0 += y;
    y1 += u * y;
    y2 += u2 * y;
  }
  const auto det3 = [](double a11, double a12, double a13, double a21, double a22, double a23,
                       double a31, double a32, double a33) {
    return a11 * (a22 * a33 - a23 * a32) - a12 * (a21 * a33 - a23 * a31) +
           a13 * (a21 * a32 - a22 * a31);
  };
  const double d = det3(s0, s1, s2, s1, s2, s3, s2, s3, s4);
  if (!(std::abs(d) > 1e-300)) return q;
  q.c0 = x_ref + det3(y0, s1, s2, y1, s2, s3, y2, s3, s4) / d;
  q.c1 = det3(s0, y0, s2, s1, y1, s3, s2, y2, s4) / d;
  q.c2 = det3(s0, s1, y0, s1, s2, y1, s2, s3, y2) / d;
  q.valid = true;
  return q;
}

// The strain at sample i from a centred quadratic over +-m samples (clipped to the trace):
// noise averaged down, and a motor ramp's curvature followed to second order, unlike the
// centred line fit whose value is biased by x'' h^2 / 6 there.
double smoothed_strain(std::span<const double> t, std::span<const double> x, std::size_t i,
                       std::size_t m) {
  if (m == 0) return x[i];
  const std::size_t a = i > m ? i - m : 0;
  const std::size_t b = std::min(t.size(), i + m + 1);
  const Quadratic q = fit_quadratic(t, x, a, b, i);
  return q.valid ? q.at(t[i]) : x[i];
}

// Noise of that value over the noise of one sample, for 2m+1 equally spaced samples (the
// Savitzky-Golay quadratic smoothing coefficient at the centre): sqrt(3 (3m^2 + 3m - 1) /
// ((2m - 1)(2m + 1)(2m + 3))); 1 for m = 0.
double smoothed_strain_noise_factor(std::size_t m) {
  if (m == 0) return 1.0;
  const double d = static_cast<double>(m);
  return std::sqrt(3.0 * (3.0 * d * d + 3.0 * d - 1.0) /
                   ((2.0 * d - 1.0) * (2.0 * d + 1.0) * (2.0 * d + 3.0)));
}

// The apex of the measured strain at the start of `leg` (where the motor velocity is zero and
// the flow reverses). Its strain value is the vertex of a least-squares quadratic over
// +-apex_half samples centred where the local rate (a centred line fit over +-rate_half samples)
// changes sign: centring on the extreme raw sample instead would pick a noise dip and bias the
// origin by about the noise. For a noise-free trace (a simulation, whose apex is a sharp corner
// that a quadratic would round off) the extreme sample itself.
struct Apex {
  std::size_t index = 0;
  double time_s = 0.0;
  double strain = 0.0;
};
Apex find_apex(std::span<const double> t, std::span<const double> x, const signal::Leg& before,
               const signal::Leg& leg, double sign_after, std::size_t rate_half,
               std::size_t apex_half, bool noise_free) {
  // Search +-5 % of the shorter leg around the reversal instant (a motor lag is at most a few
  // per cent of a leg, and the extreme lies within a lag of the line intersection).
  const double span =
      0.05 * std::min(before.end_time_s - before.start_time_s, leg.end_time_s - leg.start_time_s);
  const auto at_time = [&](double time) {
    return static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), time) - t.begin());
  };
  const std::size_t lo = std::max(before.begin_index, at_time(leg.start_time_s - span));
  const std::size_t hi =
      std::min(leg.end_index, std::max(lo + 1, at_time(leg.start_time_s + span)));
  std::size_t best = lo;
  for (std::size_t i = lo; i < hi; ++i) {
    if (sign_after * x[i] < sign_after * x[best]) best = i;
  }
  Apex apex{best, t[best], x[best]};
  if (noise_free) return apex;
  // The sign change of the local rate nearest the line intersection.
  LocalRate rate(t, x, rate_half);
  std::size_t centre = best;
  double nearest = std::numeric_limits<double>::infinity();
  double previous = sign_after * rate.at(lo);
  for (std::size_t i = lo + 1; i < hi; ++i) {
    const double r = sign_after * rate.at(i);
    if (previous <= 0.0 && r > 0.0) {
      const std::size_t k = std::abs(previous) < r ? i - 1 : i;
      const double distance = std::abs(t[k] - leg.start_time_s);
      if (distance < nearest) {
        nearest = distance;
        centre = k;
      }
    }
    previous = r;
  }
  const std::size_t h = std::max<std::size_t>(2, apex_half);
  const std::size_t a = centre > h ? centre - h : 0;
  const std::size_t b = std::min(t.size(), centre + h + 1);
  const Quadratic q = fit_quadratic(t, x, a, b, centre);
  if (!q.valid) return apex;
  // A minimum of sign_after * x needs sign_after * c2 > 0; the vertex must lie in the window.
  double u_vertex = 0.0;
  if (sign_after * q.c2 > 0.0) u_vertex = std::clamp(-q.c1 / (2.0 * q.c2), -1.0, 1.0);
  apex.time_s = t[centre] + u_vertex * q.scale;
  apex.strain = q.at(apex.time_s);
  apex.index = std::min(at_time(apex.time_s), t.size() - 1);
  return apex;
}

// Samples of one window: `value` enters the mean, `raw` (the same without the lag correction)
// the noise estimate. Each sample keeps the two half-intervals of time to its neighbours, so the
// window mean is a trapezoid over the window's own samples (the first and last keep only their
// inner half-interval) whatever the sample spacing.
struct WindowSamples {
  std::vector<double> value, raw, gamma, time, half_before, half_after, rate, stress;
  std::vector<double> eta, lag_term;  // per-sample eta_rev and the lag correction's part of it
  std::vector<std::size_t> index;     // into the trace
  void clear() {
    for (auto* v : {&value, &raw, &gamma, &time, &half_before, &half_after, &rate, &stress, &eta,
                    &lag_term}) {
      v->clear();
    }
    index.clear();
  }
  void reserve(std::size_t n) {
    for (auto* v : {&value, &raw, &gamma, &time, &half_before, &half_after, &rate, &stress, &eta,
                    &lag_term}) {
      v->reserve(n);
    }
    index.reserve(n);
  }
  [[nodiscard]] std::size_t size() const { return value.size(); }
};

// What a sample contributes (computed once per valid sample).
struct SampleTerms {
  std::size_t index = 0;
  double value = 0.0, raw = 0.0, gamma = 0.0, time = 0.0;
  double half_before = 0.0, half_after = 0.0;  // [s]
  double rate = 0.0, stress = 0.0, eta = 0.0;
  double lag_term = 0.0;  // tau dsigma/dt in eta units: what the lag correction added to eta
  [[nodiscard]] double dt() const { return half_before + half_after; }
};
void add(WindowSamples& w, const SampleTerms& s) {
  w.value.push_back(s.value);
  w.raw.push_back(s.raw);
  w.gamma.push_back(s.gamma);
  w.time.push_back(s.time);
  w.half_before.push_back(s.half_before);
  w.half_after.push_back(s.half_after);
  w.rate.push_back(s.rate);
  w.stress.push_back(s.stress);
  w.eta.push_back(s.eta);
  w.lag_term.push_back(s.lag_term);
  w.index.push_back(s.index);
}

// A window's mean and statistical error, in eta units. In measured mode the stored values are
// sign sigma / eta0 and each sample weighs its time interval dt; the mean is scaled by
// T / (strain span of the window), so eta = integral sigma dt / (eta0 integral dgamma), the
// mean over strain. In nominal mode the values are already eta, each sample weighs its strain
// interval rate dt, and the scale is 1.
struct WindowStats {
  double mean = kNaN;
  double standard_error = kNaN;  // statistical
  double naive_stderr = kNaN;    // as if the samples were independent
  std::size_t n = 0;
  double scale = 1.0;          // multiplies the stored values to give eta
  double sum_w = 0.0;          // sum of weights
  double sum_w2 = 0.0;         // sum of squared weights
  double sample_sigma = kNaN;  // per-sample scatter of the raw values (value units)
  double time_s = kNaN;        // weighted mean time [s] (where an offset model is evaluated)
  double duration_s = 0.0;
  double mean_rate = kNaN;  // time-averaged measured rate [1/s]
  double stress_Pa = kNaN;  // time-averaged signed corrected stress [Pa]
};

// The weights of a window's samples, into `weights`: the trapezoid rule over the window's own
// samples, each weighing half the time to its neighbours in the window (so a masked sample
// inside it is bridged, not dropped from the integral), the first and last only their inner
// half-interval; a lone sample its own interval.
void window_weights(const WindowSamples& w, bool measured, std::vector<double>& weights) {
  const std::size_t n = w.size();
  weights.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double dt = n == 1 ? w.half_before[0] + w.half_after[0]
                             : 0.5 * (w.time[std::min(i + 1, n - 1)] - w.time[i > 0 ? i - 1 : 0]);
    weights[i] = measured ? dt : dt * w.rate[i];
  }
}

// Mean and its scale, weights and the time-averaged rate and stress of a window. `strain_span`
// (measured mode): the strain travelled from the window's first to its last sample.
WindowStats window_mean(const WindowSamples& w, bool measured, double strain_span,
                        std::vector<double>& weights) {
  WindowStats s;
  s.n = w.size();
  window_weights(w, measured, weights);
  if (s.n == 0) return s;
  double sum_w = 0.0, w2 = 0.0, weighted = 0.0, wt = 0.0;
  double sum_dt = 0.0, dt_rate = 0.0, dt_stress = 0.0;
  for (std::size_t i = 0; i < s.n; ++i) {
    const double wi = weights[i];
    const double dt = measured ? wi : (w.rate[i] != 0.0 ? wi / w.rate[i] : 0.0);
    sum_w += wi;
    w2 += wi * wi;
    weighted += wi * w.value[i];
    wt += wi * w.time[i];
    sum_dt += dt;
    dt_rate += dt * w.rate[i];
    dt_stress += dt * w.stress[i];
  }
  if (!(sum_w > 0.0)) return s;
  s.scale = measured ? (strain_span > 0.0 ? sum_dt / strain_span : kNaN) : 1.0;
  s.sum_w = sum_w;
  s.sum_w2 = w2;
  s.mean = weighted / sum_w * s.scale;
  s.time_s = wt / sum_w;
  s.duration_s = sum_dt;
  s.mean_rate = sum_dt > 0.0 ? dt_rate / sum_dt : kNaN;
  s.stress_Pa = sum_dt > 0.0 ? dt_stress / sum_dt : kNaN;
  return s;
}

// The steady window measures the instrument noise: block averaging of its raw (uncorrected)
// values, where the signal is flat and the rate is at nominal.
void steady_noise(const WindowSamples& w, const std::vector<double>& weights,
                  std::size_t min_blocks, WindowStats& s) {
  if (s.n == 0 || !(s.sum_w > 0.0)) return;
  const signal::BlockAverage b = signal::weighted_block_average(w.raw, weights, min_blocks);
  s.standard_error = std::abs(s.scale) * b.standard_error;
  s.naive_stderr = std::abs(s.scale) * b.naive_stderr;
  double sum = 0.0;
  for (std::size_t i = 0; i < s.n; ++i) {
    const double d = w.raw[i] - b.mean;
    sum += weights[i] * d * d;
  }
  s.sample_sigma = std::sqrt(sum / s.sum_w);
}

// A short window's statistical error from the steady window's noise: the weighted mean of
// samples with per-sample scatter sigma has error sigma sqrt(sum w^2) / sum w for white noise,
// times the statistical inefficiency of the same instrument noise measured on the steady window.
// Its own scatter is no measure of noise: right after a reversal the raw stress still follows
// the motor's ramp and the contact recovery, and the measured-rate normalisation carries rate
// noise that cancels exactly in the strain-weighted mean.
void modelled_noise(const WindowStats& steady, WindowStats& s) {
  if (s.n == 0 || !(s.sum_w > 0.0)) return;
  const double inefficiency =
      steady.naive_stderr > 0.0 ? std::max(1.0, steady.standard_error / steady.naive_stderr) : 1.0;
  s.naive_stderr = steady.sample_sigma * std::sqrt(s.sum_w2) / s.sum_w * std::abs(s.scale);
  s.standard_error = s.naive_stderr * inefficiency;
  s.sample_sigma = steady.sample_sigma;
}

// One non-empty bin of one reversal's eta_rev(gamma).
struct BinEntry {
  std::size_t bin = 0;
  double num = 0.0;   // sum weight * value
  double den = 0.0;   // sum weight
  double norm = 0.0;  // divides num (measured: sum dt * rate; nominal: sum weight)
  double sum_wt = 0.0;
  double eta_sum = 0.0, eta_sum2 = 0.0;  // per-sample eta (single-reversal spread)
  std::size_t count = 0;
};

// What one pass over a leg produces.
struct LegPass {
  WindowStats steady, hydro;
  double lag_correction_eta = 0.0;          // what the lag correction changed eta_H by [-]
  std::size_t rate_half = 0, lag_half = 0;  // the local fits' half-widths [samples]
  double steady_slope = kNaN, steady_slope_stderr = kNaN;  // eta per unit strain
  double steady_drift_fraction = 0.0;
  double window_start_strain = kNaN;
  double first_valid_strain = kNaN;
  double leg_strain = 0.0;  // from the origin to the leg's end value
  Apex origin;
  double kappa = 0.0;  // stored value per Pa of stress (offset coefficient)
  std::size_t masked = 0;
  std::size_t samples = 0;
  double rate_window_s = 0.0;
  double lag_window_s = 0.0;
  std::vector<BinEntry> bins;
};

struct Context {
  std::span<const double> t, stress, strain;
  const ReversalOptions& options;
  bool measured = true;
  double dt = 0.0;
  double strain_noise = 0.0;
  bool noise_free = false;
  double tau = 0.0;  // transducer time constant used for correction or mask [s]
  bool lag_corrected = false;
  double lag_mask_s = 0.0;
  const LogStrainGrid& grid;
  // Scratch sized once for the longest leg: no allocation per sample.
  WindowSamples hydro, steady;
  std::vector<double> scratch;        // steady drift fit
  std::vector<double> weights;        // window weights
  std::vector<std::size_t> bin_slot;  // grid bin -> index into the pass' bins, or npos
  std::vector<std::uint8_t>& sample_masked;
  bool rate_window_capped = false;
};

// Scatter of the smoothed strain (smoothed_strain over +-m) about the straight line of the
// middle half of `leg`, where the motion is uniform: the noise of one smoothed end value,
// whatever the noise's correlation. At most 256 strided points; 0 for m = 0 (no smoothing on a
// noise-free trace).
double smoothed_strain_scatter(std::span<const double> t, std::span<const double> x,
                               const signal::Leg& leg, std::size_t m) {
  if (m == 0) return 0.0;
  const std::size_t len = leg.end_index - leg.begin_index;
  const std::size_t from = leg.begin_index + len / 4;
  const std::size_t to = leg.begin_index + 3 * len / 4;
  if (to <= from + 2 * m + 8) return 0.0;
  const signal::LinearFit line =
      signal::fit_line(t.subspan(from, to - from), x.subspan(from, to - from));
  if (!line.valid) return 0.0;
  const std::size_t stride = std::max<std::size_t>(1, (to - from) / 256);
  double sum2 = 0.0;
  std::size_t n = 0;
  for (std::size_t i = from + m; i + m < to; i += stride) {
    const double r = smoothed_strain(t, x, i, m) - (line.intercept + line.slope * t[i]);
    sum2 += r * r;
    ++n;
  }
  return n > 3 ? std::sqrt(sum2 / static_cast<double>(n - 3)) : 0.0;
}

// The lag model's residual from the data (physics.md §2.5, "what remains"), read where the
// answer is known: the stop at the end of the run. While the motor decelerates and after it
// has stopped, the stress follows the motor (sigma = a gammadot: hydrodynamic and overdamped
// contact forces alike) and a first-order transducer with time constant tau' records sigma_m
// with sigma_m + tau' dsigma_m/dt = a gammadot. Integrated over consecutive blocks b of the stop
// (no derivative of noisy samples):
//     int_b sigma_m dt = a Delta_b gamma - tau' Delta_b sigma_m + o T_b,
// with o a residual stress offset, the block-end values of strain and stress from centred
// quadratics over +-smooth_half samples (noise averaged down, curvature kept). Least squares over
// the blocks gives tau', and e = tau'/tau - 1 is the relative error of the profile's tau (0 for
// a right model). The blocks' integrals have independent noise, so the standard error comes
// from the residuals (k - 3 degrees of freedom). NaN without a rest after the motion.
struct LagResidual {
  double value = kNaN, standard_error = kNaN;
};
LagResidual stop_lag_residual(std::span<const double> t, std::span<const double> stress,
                              std::span<const double> strain, const signal::Leg& last, double tau,
                              std::size_t rate_half, std::size_t smooth_half, double full_rate) {
  LagResidual out;
  const std::size_t n = t.size();
  const double sign = last.rate >= 0.0 ? 1.0 : -1.0;
  LocalRate rate(t, strain, rate_half);
  // From the last sample at full rate (scanning back from the leg's end) for 40 tau, in blocks
  // of 2 tau (at least 4 samples), at most to the end of the trace.
  std::size_t from = last.end_index > 0 ? last.end_index - 1 : 0;
  while (from > last.begin_index && !(sign * rate.at(from) >= full_rate)) --from;
  if (from <= last.begin_index || from < smooth_half) return out;
  const double dt = (t.back() - t.front()) / static_cast<double>(n - 1);
  const std::size_t block = std::max<std::size_t>(4, static_cast<std::size_t>(2.0 * tau / dt));
  constexpr std::size_t kBlocks = 20;
  if (from + kBlocks * block + smooth_half >= n) return out;
  Eigen::MatrixXd x(kBlocks, 3);
  Eigen::VectorXd y(kBlocks);
  const auto smoothed = [&](std::span<const double> v, std::size_t i) {
    return smoothed_strain(t, v, i, smooth_half);  // a centred quadratic of any signal
  };
  for (std::size_t b = 0; b < kBlocks; ++b) {
    const std::size_t i0 = from + b * block;
    const std::size_t i1 = i0 + block;
    double integral = 0.0;
    for (std::size_t i = i0 + 1; i <= i1; ++i) {
      integral += 0.5 * (stress[i] + stress[i - 1]) * (t[i] - t[i - 1]);
    }
    y(static_cast<Eigen::Index>(b)) = integral;
    x(static_cast<Eigen::Index>(b), 0) = smoothed(strain, i1) - smoothed(strain, i0);
    x(static_cast<Eigen::Index>(b), 1) = -(smoothed(stress, i1) - smoothed(stress, i0));
    x(static_cast<Eigen::Index>(b), 2) = t[i1] - t[i0];
  }
  // Columns of very different size: solve the scaled problem by a rank-revealing QR.
  const Eigen::Vector3d scale = x.colwise().norm().transpose().cwiseMax(1e-300);
  const Eigen::MatrixXd xs = x * scale.cwiseInverse().asDiagonal();
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(xs);
  if (qr.rank() < 3) return out;
  const Eigen::Vector3d beta = scale.cwiseInverse().asDiagonal() * qr.solve(y);
  const double dof = static_cast<double>(kBlocks) - 3.0;
  const double s2 = (y - x * beta).squaredNorm() / dof;
  const Eigen::Matrix3d cov = s2 * (x.transpose() * x).inverse();
  out.value = beta(1) / tau - 1.0;
  out.standard_error = std::sqrt(std::max(0.0, cov(1, 1))) / tau;
  return out;
}

// One O(leg) pass: origin, masks, eta_rev, the windows and (after a reversal) the per-bin sums.
LegPass analyse_leg(Context& c, const signal::Leg* before, const signal::Leg& leg,
                    double nominal_rate) {
  const ReversalOptions& o = c.options;
  const bool after_reversal = before != nullptr;
  LegPass out;
  const double sign = nominal_rate >= 0.0 ? 1.0 : -1.0;
  const double abs_rate = std::abs(nominal_rate);
  bool capped = false;
  const std::size_t rate_half = rate_half_width(o, c.dt, c.strain_noise, abs_rate, &capped);
  LocalRate local_rate(c.t, c.strain, rate_half);
  c.rate_window_capped = c.rate_window_capped || capped;
  out.rate_window_s = 2.0 * static_cast<double>(rate_half) * c.dt;
  // Noise of one local slope [1/s] (white strain noise through the centred fit).
  const double rate_sigma = c.strain_noise / (c.dt * std::sqrt(sum_k2(rate_half)));
  const std::size_t lag_half = c.lag_corrected ? lag_half_width(c.tau, c.dt) : 0;
  LocalRate stress_slope(c.t, c.stress, std::max<std::size_t>(1, lag_half));
  out.lag_window_s = c.lag_corrected ? 2.0 * static_cast<double>(lag_half) * c.dt : 0.0;

  // Origin of gamma and time.
  if (after_reversal && c.measured) {
    // The narrowest quadratic whose vertex noise stays below 0.1 % of the hydrodynamic window:
    // a wider one would bend around a motor's asymmetric rounding of the apex (a shift of the
    // origin moves the whole window along a curve that may already rise in it).
    std::size_t apex_half = 2;
    while (apex_half < rate_half && c.strain_noise * smoothed_strain_noise_factor(apex_half) >
                                        1e-3 * o.hydro_window_max_strain) {
      ++apex_half;
    }
    out.origin = find_apex(c.t, c.strain, *before, leg, sign, rate_half, apex_half, c.noise_free);
  } else {
    out.origin = Apex{leg.begin_index, leg.start_time_s, leg.start_value};
  }
  out.leg_strain = sign * (leg.end_value - out.origin.strain);
  // The local fits of samples this close to the apex reach across it.
  const std::size_t straddle = after_reversal && c.measured ? std::max(rate_half, lag_half) : 0;
  out.kappa = sign / (o.eta0_Pa_s * (c.measured ? 1.0 : abs_rate));

  c.hydro.clear();
  c.steady.clear();
  const double steady_from = (1.0 - o.steady_fraction) * out.leg_strain;
  const double full_rate = o.rate_mask_fraction * abs_rate;
  const double low_rate =
      (c.measured ? o.measured_rate_mask_fraction : o.rate_mask_fraction) * abs_rate;
  const double hydro_max = o.hydro_window_max_strain;
  bool reached_full_rate = !c.measured;  // nominal mode: one threshold throughout
  bool have_first = false;
  std::size_t bin_hint = 0;
  out.samples = leg.end_index - leg.begin_index;
  const std::size_t n = c.t.size();
  for (std::size_t i = leg.begin_index; i < leg.end_index; ++i) {
    const double rate = sign * local_rate.at(i);
    const double since = c.t[i] - out.origin.time_s;
    const bool reversal_sample = i == leg.begin_index && c.t[i] - leg.start_time_s < 0.5 * c.dt;
    const bool near_apex =
        straddle > 0 &&
        (i > out.origin.index ? i - out.origin.index : out.origin.index - i) <= straddle;
    if (rate >= full_rate) reached_full_rate = true;
    // `!(x >= y)` also masks a NaN local rate (a window of one sample).
    // Once at full rate, only a drop beyond the rate's own noise is a deceleration.
    const double floor_rate =
        reached_full_rate ? (c.measured ? full_rate - 3.0 * rate_sigma : full_rate) : low_rate;
    bool masked = reversal_sample || near_apex || since < c.lag_mask_s || !(rate >= floor_rate);
    if (!masked && c.measured && rate_sigma > o.max_rate_relative_error * rate) masked = true;
    if (masked) {
      ++out.masked;
      c.sample_masked[i] = 1;
      continue;
    }
    SampleTerms s;
    s.index = i;
    s.time = c.t[i];
    s.rate = rate;
    s.half_before = i > 0 ? 0.5 * (c.t[i] - c.t[i - 1]) : 0.0;
    s.half_after = i + 1 < n ? 0.5 * (c.t[i + 1] - c.t[i]) : 0.0;
    s.gamma = c.measured ? sign * (c.strain[i] - out.origin.strain)
                         : std::abs(c.strain[i] - leg.start_value);
    const double raw_stress = c.stress[i];
    const double lag_stress = c.lag_corrected ? c.tau * stress_slope.at(i) : 0.0;
    s.stress = raw_stress + lag_stress;
    const double weight = c.measured ? s.dt() : s.dt() * rate;
    const double to_eta = sign / (o.eta0_Pa_s * (c.measured ? rate : abs_rate));
    s.eta = s.stress * to_eta;
    s.lag_term = lag_stress * to_eta;
    if (c.measured) {
      s.value = sign * s.stress / o.eta0_Pa_s;
      s.raw = sign * raw_stress / o.eta0_Pa_s;
    } else {
      s.value = s.eta;
      s.raw = sign * raw_stress / (o.eta0_Pa_s * abs_rate);
    }
    if (after_reversal) {
      if (!have_first) {
        have_first = true;
        out.first_valid_strain = s.gamma;
        out.window_start_strain = std::max(o.hydro_window_min_strain, s.gamma);
      }
      if (s.gamma >= out.window_start_strain && s.gamma <= hydro_max) add(c.hydro, s);
      const std::size_t bin = s.gamma > 0.0 ? c.grid.find_near(s.gamma, bin_hint) : c.grid.size();
      if (bin < c.grid.size()) {
        bin_hint = bin;
        std::size_t& slot = c.bin_slot[bin];
        if (slot == static_cast<std::size_t>(-1)) {
          slot = out.bins.size();
          out.bins.push_back(BinEntry{.bin = bin});
        }
        BinEntry& e = out.bins[slot];
        e.num += weight * s.value;
        e.den += weight;
        e.norm += c.measured ? s.dt() * s.rate : weight;
        e.sum_wt += weight * s.time;
        e.eta_sum += s.eta;
        e.eta_sum2 += s.eta * s.eta;
        ++e.count;
      }
    }
    if (s.gamma >= steady_from && rate >= full_rate) add(c.steady, s);
  }
  for (const BinEntry& e : out.bins) c.bin_slot[e.bin] = static_cast<std::size_t>(-1);

  // Strain spans: the steady window lies on the leg's straight part, so its span is the leg's
  // fitted rate times its duration (no end effect; the deceleration into the next reversal,
  // masked, would bend a local fit at its end). The windows after the reversal take theirs from
  // centred quadratics at their first and last samples (the motor may still be ramping there).
  const std::size_t end_half = c.noise_free ? 0 : rate_half;
  const auto span_of = [&](const WindowSamples& w) {
    if (w.size() < 1) return kNaN;
    return sign * (smoothed_strain(c.t, c.strain, w.index.back(), end_half) -
                   smoothed_strain(c.t, c.strain, w.index.front(), end_half));
  };
  const double steady_duration =
      c.steady.size() > 1
          ? c.steady.time.back() - c.steady.time.front()
          : (c.steady.size() == 1 ? c.steady.half_before[0] + c.steady.half_after[0] : 0.0);
  out.steady = window_mean(c.steady, c.measured, std::abs(leg.rate) * steady_duration, c.weights);
  steady_noise(c.steady, c.weights, o.min_blocks, out.steady);
  if (out.steady.n >= 3) {
    // Drift across the steady window: a line of eta against gamma; its slope error from the
    // residuals, inflated by the window's statistical inefficiency (correlated noise).
    c.scratch.resize(out.steady.n);
    for (std::size_t i = 0; i < out.steady.n; ++i) {
      c.scratch[i] = c.steady.value[i] * out.steady.scale;
    }
    const signal::LinearFit drift = signal::fit_line(c.steady.gamma, c.scratch);
    if (drift.valid) {
      const double inefficiency =
          out.steady.naive_stderr > 0.0 ? out.steady.standard_error / out.steady.naive_stderr : 1.0;
      out.steady_slope = drift.slope;
      out.steady_slope_stderr = drift.slope_stderr * std::max(1.0, inefficiency);
      if (out.steady.mean != 0.0) {
        out.steady_drift_fraction =
            drift.slope * o.steady_fraction * out.leg_strain / std::abs(out.steady.mean);
      }
    }
  }
  if (!after_reversal) return out;
  const double hydro_span = span_of(c.hydro);
  out.hydro = window_mean(c.hydro, c.measured, hydro_span, c.weights);
  modelled_noise(out.steady, out.hydro);
  // Measured mode: the span's two ends carry the strain noise, a relative error
  // sqrt(2) * (noise of one smoothed end value) / span of the mean. That noise is measured, as
  // the scatter of the smoothed strain about the leg's straight line (any correlation included).
  if (c.measured && out.hydro.n > 0 && hydro_span > 0.0) {
    const double end_noise = smoothed_strain_scatter(c.t, c.strain, leg, end_half);
    out.hydro.standard_error = std::hypot(out.hydro.standard_error,
                                          out.hydro.mean * std::sqrt(2.0) * end_noise / hydro_span);
  }
  out.rate_half = rate_half;
  out.lag_half = lag_half;
  // What the correction changed eta_H by: its strain-weighted mean over the window.
  if (c.lag_corrected && out.hydro.n > 0) {
    double num = 0.0, den = 0.0;
    for (std::size_t i = 0; i < c.hydro.size(); ++i) {
      const double sw = c.measured ? c.weights[i] * c.hydro.rate[i] : c.weights[i];
      num += sw * c.hydro.lag_term[i];
      den += sw;
    }
    out.lag_correction_eta = den > 0.0 ? num / den : 0.0;
  }
  // The lag correction's derivative noise telescopes in a window mean to
  // tau (sigma(t_b) - sigma(t_a)) / T, whose two ends are local fits of 2m+1 samples: a small
  // term the white-noise model leaves out.
  if (c.lag_corrected && out.hydro.n > 0 && out.hydro.duration_s > 0.0 &&
      std::isfinite(out.steady.sample_sigma)) {
    const double ends = c.tau / out.hydro.duration_s * out.steady.sample_sigma *
                        std::sqrt(2.0 / (2.0 * static_cast<double>(lag_half) + 1.0)) *
                        std::abs(out.hydro.scale);
    out.hydro.standard_error = std::hypot(out.hydro.standard_error, ends);
  }
  return out;
}

// Minimum and recovery strains from the binned eta_rev(gamma) of one reversal. Sparse bins
// (small strains, low sample rates) are merged with their neighbours until each group holds
// kMinDiagnosticGroupCount samples, so that the minimum is not just the deepest noise dip.
void bin_diagnostics(const LogStrainGrid& grid, const std::vector<BinEntry>& bins,
                     const std::vector<double>& bin_means, double window_start, double eta_H,
                     double eta_C, ReversalDiagnostics& d) {
  d.eta_min = kNaN;
  d.eta_min_strain = kNaN;
  d.recovery_50_strain = kNaN;
  d.recovery_90_strain = kNaN;
  struct Group {
    double strain, mean;
  };
  std::vector<Group> groups;
  double sum = 0.0, weight = 0.0, low = 0.0;
  std::size_t count = 0;
  for (std::size_t k = 0; k < bins.size(); ++k) {
    const BinEntry& e = bins[k];
    if (e.count == 0 || grid.lower_edge(e.bin) < window_start) continue;
    if (count == 0) low = grid.lower_edge(e.bin);
    sum += bin_means[k] * e.den;
    weight += e.den;
    count += e.count;
    if (count >= kMinDiagnosticGroupCount && weight > 0.0) {
      groups.push_back({std::sqrt(low * grid.upper_edge(e.bin)), sum / weight});
      sum = weight = 0.0;
      count = 0;
    }
  }
  if (groups.empty()) return;
  std::size_t g_min = 0;
  for (std::size_t g = 1; g < groups.size(); ++g) {
    if (groups[g].mean < groups[g_min].mean) g_min = g;
  }
  d.eta_min = groups[g_min].mean;
  d.eta_min_strain = groups[g_min].strain;
  if (!(eta_C > 0.0)) return;
  const auto crossing = [&](double fraction) {
    const double level = eta_H + fraction * eta_C;
    for (std::size_t g = g_min; g < groups.size(); ++g) {
      if (groups[g].mean < level) continue;
      if (g == g_min) return groups[g].strain;
      // Linear interpolation in log strain between the last group below and this one.
      const Group& a = groups[g - 1];
      const Group& b = groups[g];
      const double u = (level - a.mean) / (b.mean - a.mean);
      return std::exp(std::log(a.strain) + u * (std::log(b.strain) - std::log(a.strain)));
    }
    return kNaN;
  };
  d.recovery_50_strain = crossing(0.5);
  d.recovery_90_strain = crossing(0.9);
}

Status check_trace(const calibration::CalibratedTrace& trace) {
  const std::size_t n = trace.time_s.size();
  if (trace.stress_Pa.size() != n || trace.strain.size() != n) {
    return make_error(ErrorCode::kInvalidArgument,
                      "calibrated trace: {} times, {} stresses, {} strains; expected equal lengths",
                      n, trace.stress_Pa.size(), trace.strain.size());
  }
  if (n < 32) {
    return make_error(ErrorCode::kInvalidArgument,
                      "calibrated trace: {} samples; expected at least 32", n);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(trace.time_s[i]) || !std::isfinite(trace.stress_Pa[i]) ||
        !std::isfinite(trace.strain[i])) {
      return make_error(ErrorCode::kInvalidArgument,
                        "calibrated trace: sample {} is not finite (t = {}, stress = {}, strain = "
                        "{}); expected finite numbers",
                        i, trace.time_s[i], trace.stress_Pa[i], trace.strain[i]);
    }
    if (i > 0 && !(trace.time_s[i] > trace.time_s[i - 1])) {
      return make_error(ErrorCode::kInvalidArgument,
                        "calibrated trace: time at sample {} ({} s) does not increase from {} s", i,
                        trace.time_s[i], trace.time_s[i - 1]);
    }
  }
  return Status::ok();
}

// The stress offset model of physics.md §2.3 step 3 from the half-sums of consecutive +/- legs.
struct OffsetModel {
  std::string kind = "none";
  double intercept = 0.0;  // at t_ref [Pa]
  double slope = 0.0;      // [Pa/s]
  double t_ref = 0.0;
  double mean = kNaN, mean_stderr = kNaN;  // plain mean of the half-sums (reported)
  // The model is linear in the legs' steady stresses S_j: o(t) = sum_j c_j(t) S_j. Kept to
  // propagate its error into each window, including its correlation with the window's own leg.
  std::vector<std::size_t> pair_first_leg;  // half-sum i = (S_k + S_k+1) / 2 with k = this
  std::vector<double> pair_time;            // [s]
  double sxx = 0.0;                         // sum (tau_i - t_ref)^2 (linear model)
  std::vector<double> leg_variance;         // Var S_j from its window [Pa^2]; 0 if unused
  double inflation = 1.0;  // (spread / within-window error)^2 when the half-sums scatter more

  [[nodiscard]] double at(double t) const { return intercept + slope * (t - t_ref); }
  // c_j(t): each half-sum i contributes a_i(t) / 2 to both of its legs.
  [[nodiscard]] double coefficient(std::size_t leg, double t) const {
    double c = 0.0;
    const double n = static_cast<double>(pair_time.size());
    for (std::size_t i = 0; i < pair_time.size(); ++i) {
      if (pair_first_leg[i] != leg && pair_first_leg[i] + 1 != leg) continue;
      double a = 1.0 / n;
      if (kind == "linear" && sxx > 0.0) a += (t - t_ref) * (pair_time[i] - t_ref) / sxx;
      c += 0.5 * a;
    }
    return c;
  }
  // Var o(t) [Pa^2], inflated by the half-sums' own scatter.
  [[nodiscard]] double variance(double t) const {
    double v = 0.0;
    for (std::size_t j = 0; j < leg_variance.size(); ++j) {
      if (leg_variance[j] == 0.0) continue;
      const double c = coefficient(j, t);
      v += c * c * leg_variance[j];
    }
    return inflation * v;
  }
  // Var of S_k - o(t) for a window on leg k's steady part (1) or elsewhere (0): the window's own
  // variance is added by the caller; here the offset's part, minus the covariance with S_k.
  [[nodiscard]] double variance_against(std::size_t leg, bool shares_leg, double t) const {
    double v = variance(t);
    if (shares_leg && leg < leg_variance.size()) v -= 2.0 * coefficient(leg, t) * leg_variance[leg];
    return v;
  }
};
OffsetModel fit_offset(const std::vector<LegPass>& passes, const std::vector<signal::Leg>& legs,
                       const std::vector<bool>& leg_usable, double rate_tolerance, bool apply) {
  OffsetModel m;
  m.leg_variance.assign(legs.size(), 0.0);
  std::vector<double> half_sums;
  // The start-up from rest builds its structure from scratch and need not end as steady as a
  // leg after a reversal: it pairs only when there is no other pair.
  const std::size_t first = legs.size() > 2 ? 1 : 0;
  for (std::size_t k = first; k + 1 < legs.size(); ++k) {
    if (!leg_usable[k] || !leg_usable[k + 1]) continue;
    if (legs[k].rate * legs[k + 1].rate >= 0.0) continue;
    // Antisymmetry holds between legs at the same rate only.
    const double ra = std::abs(legs[k].rate), rb = std::abs(legs[k + 1].rate);
    if (std::max(ra, rb) > (1.0 + rate_tolerance) * std::min(ra, rb)) continue;
    const WindowStats& a = passes[k].steady;
    const WindowStats& b = passes[k + 1].steady;
    if (!std::isfinite(a.stress_Pa) || !std::isfinite(b.stress_Pa)) continue;
    half_sums.push_back(0.5 * (a.stress_Pa + b.stress_Pa));
    m.pair_time.push_back(0.5 * (a.time_s + b.time_s));
    m.pair_first_leg.push_back(k);
    for (std::size_t j : {k, k + 1}) {
      const WindowStats& w = passes[j].steady;
      const double se = w.standard_error / std::abs(passes[j].kappa * w.scale);
      m.leg_variance[j] = std::isfinite(se) ? se * se : 0.0;
    }
  }
  if (half_sums.empty()) return m;
  const Spread spread = independent_stats(half_sums);
  m.kind = "constant";  // provisionally, for the propagation below
  m.t_ref = signal::mean(m.pair_time);
  const double within_se = std::sqrt(m.variance(m.t_ref));
  // Consecutive half-sums share a leg, so their spread alone is a rough error; the propagated
  // within-window error is a floor under it, and a larger spread inflates the model's error.
  m.mean = spread.mean;
  m.mean_stderr =
      std::isfinite(spread.standard_error) ? std::max(spread.standard_error, within_se) : within_se;
  if (within_se > 0.0 && std::isfinite(spread.standard_error)) {
    m.inflation =
        std::max(1.0, (spread.standard_error / within_se) * (spread.standard_error / within_se));
  }
  if (!apply) {
    m.kind = "none";
    return m;
  }
  m.intercept = m.mean;
  if (half_sums.size() >= 4) {
    const signal::LinearFit line = signal::fit_line(m.pair_time, half_sums);
    if (line.valid && std::abs(line.slope) > 3.0 * line.slope_stderr) {
      m.kind = "linear";
      m.slope = line.slope;
      m.intercept = line.intercept + line.slope * m.t_ref;
      for (double tau : m.pair_time) m.sxx += (tau - m.t_ref) * (tau - m.t_ref);
    }
  }
  return m;
}

// Statistical mean and error across the reversals of one group: the larger of the spread
// (std / sqrt(n)) and the pooled per-reversal errors; NaN error with one value.
struct Across {
  double mean = kNaN;
  double standard_error = kNaN;
};
Across across(std::span<const double> values, std::span<const double> errors) {
  Across a;
  const Spread s = independent_stats(values);
  a.mean = s.mean;
  if (values.size() < 2) return a;
  double pooled = 0.0;
  for (double e : errors) pooled += e * e;
  pooled = std::sqrt(pooled) / static_cast<double>(values.size());
  a.standard_error = std::isfinite(pooled) ? std::max(s.standard_error, pooled) : s.standard_error;
  return a;
}

// A bias estimate net of its own noise: sqrt(max(0, d^2 - (2 se)^2)). A deviation that is not
// significant at two standard errors counts as none (noise alone gives more than that in 5 %
// of files, so the systematic part does not inflate the error of a right model); a large one
// counts nearly fully.
double net_of_noise(double d, double se) {
  if (!std::isfinite(d)) return 0.0;
  if (!std::isfinite(se)) se = 0.0;
  return std::sqrt(std::max(0.0, d * d - 4.0 * se * se));
}

}  // namespace

Expected<ReversalResult> analyze_reversals(const calibration::CalibratedTrace& trace,
                                           const ReversalOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  SHEARREV_RETURN_IF_ERROR(check_trace(trace));
  const std::span<const double> t(trace.time_s);
  const std::span<const double> strain(trace.strain);
  const std::span<const double> stress(trace.stress_Pa);
  const std::size_t n = t.size();
  const bool measured = options.rate_normalisation == RateNormalisation::kMeasured;

  ReversalResult result;
  result.warnings = trace.warnings;
  result.eta0_Pa_s = options.eta0_Pa_s;
  result.drift_removed = trace.drift_removed;
  result.drift_Pa_per_s = trace.drift_Pa_per_s;
  result.stress_resolution_Pa = trace.stress_resolution_Pa;
  result.sample_interval_s = (t.back() - t.front()) / static_cast<double>(n - 1);
  result.rate_normalisation = options.rate_normalisation;
  result.torque_time_constant_s = trace.torque_time_constant_s;
  result.lag_corrected = options.lag_correction && trace.torque_time_constant_s > 0.0;

  SHEARREV_ASSIGN_OR_RETURN(const signal::MotionWindow motion, signal::find_motion(t, strain));
  signal::LegOptions leg_options = options.legs;
  leg_options.min_leg_amplitude = options.min_leg_strain;
  auto segmentation = signal::segment_triangle(t, strain, motion, leg_options);
  if (!segmentation) return segmentation.error().with_context("strain");
  result.legs = std::move(segmentation->legs);
  result.hysteresis_strain = segmentation->hysteresis;
  const std::vector<signal::Leg>& legs = result.legs;
  // Measured on the first leg after a reversal (a full leg; the start-up may be shorter).
  result.strain_noise_rms =
      effective_strain_noise(t, strain, legs[1], result.sample_interval_s,
                             min_half_width(options, result.sample_interval_s));

  double max_leg_strain = 0.0;
  std::size_t longest_leg = 0;
  for (const signal::Leg& leg : legs) {
    max_leg_strain = std::max(max_leg_strain, leg.amplitude());
    longest_leg = std::max(longest_leg, leg.end_index - leg.begin_index);
  }
  const LogStrainGrid grid(options.grid_min_strain,
                           std::max(max_leg_strain, 10.0 * options.grid_min_strain),
                           options.grid_points_per_decade);

  if (!trace.torque_time_constant_known) {
    result.warnings.push_back(
        "the profile gives no time_constant_s for the stress channel: no transducer-lag "
        "correction or mask is applied (state time_constant_s = 0 for a lag-free stress)");
  }
  const double tau = trace.torque_time_constant_s;
  result.sample_masked.assign(n, 0);
  Context c{.t = t,
            .stress = stress,
            .strain = strain,
            .options = options,
            .measured = measured,
            .dt = result.sample_interval_s,
            .strain_noise = result.strain_noise_rms,
            .noise_free = result.strain_noise_rms <= 1e-9 * max_leg_strain,
            .tau = tau,
            .lag_corrected = result.lag_corrected,
            .lag_mask_s = tau * (result.lag_corrected ? options.corrected_lag_mask_time_constants
                                                      : options.lag_mask_time_constants),
            .grid = grid,
            .hydro = {},
            .steady = {},
            .scratch = {},
            .weights = {},
            .bin_slot = std::vector<std::size_t>(grid.size(), static_cast<std::size_t>(-1)),
            .sample_masked = result.sample_masked};
  for (WindowSamples* w : {&c.hydro, &c.steady}) w->reserve(longest_leg);
  c.scratch.reserve(longest_leg);
  c.weights.reserve(longest_leg);

  auto nominal_rate_of = [&](const signal::Leg& leg) {
    const double sign = leg.rate >= 0.0 ? 1.0 : -1.0;
    return options.nominal_rate_1_per_s ? sign * *options.nominal_rate_1_per_s : leg.rate;
  };

  // --- one pass per leg ---------------------------------------------------------------------
  std::vector<LegPass> passes(legs.size());
  double worst_rate_mismatch = 0.0;
  std::size_t worst_rate_leg = 0;
  for (std::size_t k = 0; k < legs.size(); ++k) {
    const signal::Leg& leg = legs[k];
    const double nominal = nominal_rate_of(leg);
    const double mismatch = std::abs(std::abs(leg.rate) / std::abs(nominal) - 1.0);
    if (mismatch > worst_rate_mismatch) {
      worst_rate_mismatch = mismatch;
      worst_rate_leg = k;
    }
    passes[k] = analyse_leg(c, k > 0 ? &legs[k - 1] : nullptr, leg, nominal);
    const LegPass& pass = passes[k];
    if (pass.masked == pass.samples) {
      return make_error(ErrorCode::kNotFound,
                        "strain: every sample of leg {} (t = {:.6g} s to {:.6g} s) is masked: its "
                        "measured rate stays below {:.3g} of the nominal {:.4g} 1/s; expected a "
                        "leg at the nominal rate (check --rate)",
                        k, leg.start_time_s, leg.end_time_s,
                        measured ? options.measured_rate_mask_fraction : options.rate_mask_fraction,
                        nominal);
    }
  }

  // --- which legs count ---------------------------------------------------------------------
  // A last leg clearly shorter than the other reversal legs: the run was stopped.
  std::vector<bool> used(legs.size(), true);
  if (legs.size() > 2) {
    double longest_other = 0.0;
    for (std::size_t k = 1; k + 1 < legs.size(); ++k) {
      longest_other = std::max(longest_other, legs[k].amplitude());
    }
    const signal::Leg& last = legs.back();
    if (last.amplitude() < options.short_leg_fraction * longest_other) {
      used.back() = false;
      result.warnings.push_back(fmt::format(
          "reversal {} at t = {:.6g} s: the leg after it spans only {:.3g} of strain, less than "
          "{:.0f} % of the other legs ({:.3g}; the run was stopped?): it is listed with "
          "\"used\": false and left out of the summary",
          legs.size() - 1, last.start_time_s, last.amplitude(), 100.0 * options.short_leg_fraction,
          longest_other));
    }
  }
  // Every counted leg needs a steady window apart from the hydrodynamic one, and two samples in
  // it; the start-up leg is only used for its steady window.
  const double shortest_usable = options.hydro_window_max_strain / (1.0 - options.steady_fraction);
  for (std::size_t k = 0; k < legs.size(); ++k) {
    if (!used[k]) continue;
    const LegPass& pass = passes[k];
    if (k > 0 &&
        (1.0 - options.steady_fraction) * pass.leg_strain <= options.hydro_window_max_strain) {
      return make_error(ErrorCode::kInvalidArgument,
                        "strain: leg {} (t = {:.6g} s to {:.6g} s) spans {:.4g} of strain, so its "
                        "steady window (the last {:.3g} of it) overlaps the hydrodynamic window "
                        "up to {:.3g}; expected legs of at least {:.4g} strain",
                        k, legs[k].start_time_s, legs[k].end_time_s, pass.leg_strain,
                        options.steady_fraction, options.hydro_window_max_strain, shortest_usable);
    }
    if (pass.steady.n < 2) {
      return make_error(ErrorCode::kNotFound,
                        "strain: leg {} (t = {:.6g} s to {:.6g} s) has {} valid samples in its "
                        "steady window (the last {:.3g} of its strain); expected at least 2",
                        k, legs[k].start_time_s, legs[k].end_time_s, pass.steady.n,
                        options.steady_fraction);
    }
    if (k == 0) continue;
    if (std::isnan(pass.window_start_strain)) {
      return make_error(ErrorCode::kNotFound,
                        "reversal {} at t = {:.6g} s: every sample of the following leg is masked "
                        "(measured rate below {:.3g} of the nominal {:.4g} 1/s); expected a leg "
                        "at the nominal rate (check --rate)",
                        k, legs[k].start_time_s, options.measured_rate_mask_fraction,
                        nominal_rate_of(legs[k]));
    }
    if (pass.window_start_strain >= options.hydro_window_max_strain || pass.hydro.n < 2) {
      return make_error(
          ErrorCode::kNotFound,
          "reversal {} at t = {:.6g} s: masking (motor transition, {:g} transducer time "
          "constants of {:.3g} s) reaches strain {:.3g} and leaves {} valid samples in the "
          "hydrodynamic window up to {:.3g}; expected at least 2 (a slower rate, a faster "
          "transducer or a higher sample rate)",
          k, legs[k].start_time_s,
          result.lag_corrected ? options.corrected_lag_mask_time_constants
                               : options.lag_mask_time_constants,
          tau, pass.window_start_strain, pass.hydro.n, options.hydro_window_max_strain);
    }
  }

  // --- the lag model's residual at the stop ------------------------------------------------
  result.lag_model_residual = kNaN;
  result.lag_model_residual_stderr = kNaN;
  if (result.lag_corrected && trace.has_baseline_after) {
    const LegPass& last = passes.back();
    const LagResidual lr =
        stop_lag_residual(t, stress, strain, legs.back(), tau, last.rate_half,
                          std::max<std::size_t>(2, last.lag_half),
                          options.rate_mask_fraction * std::abs(nominal_rate_of(legs.back())));
    result.lag_model_residual = lr.value;
    result.lag_model_residual_stderr = lr.standard_error;
  }

  // --- stress offset per cycle --------------------------------------------------------------
  const OffsetModel offset =
      fit_offset(passes, legs, used, options.rate_group_tolerance, options.remove_stress_offset);
  result.antisymmetry_offset_Pa = offset.mean;
  result.antisymmetry_offset_stderr_Pa = offset.mean_stderr;
  result.offset_model = offset.kind;
  result.offset_slope_Pa_per_s = offset.slope;
  const bool subtract = offset.kind != "none";
  // eta change of a window for the offset model.
  const auto offset_eta = [&](const LegPass& p, const WindowStats& w) {
    return subtract ? p.kappa * w.scale * offset.at(w.time_s) : 0.0;
  };
  // Statistical error of a window's mean after the offset is subtracted: its own, and the
  // offset model's (less its covariance with the window's own leg, for a steady window).
  const auto corrected_stderr = [&](std::size_t leg, const LegPass& p, const WindowStats& w,
                                    bool steady_window) {
    if (!subtract) return w.standard_error;
    const double k2 = (p.kappa * w.scale) * (p.kappa * w.scale);
    const double v = w.standard_error * w.standard_error +
                     k2 * offset.variance_against(leg, steady_window, w.time_s);
    return std::sqrt(std::max(0.0, v));
  };

  // --- per-reversal records -----------------------------------------------------------------
  std::vector<std::vector<double>> bin_means(legs.size());
  for (std::size_t k = 1; k < legs.size(); ++k) {
    const signal::Leg& leg = legs[k];
    const LegPass& pass = passes[k];
    const LegPass& previous = passes[k - 1];
    const double nominal = nominal_rate_of(leg);
    ReversalRecord r;
    r.index = k;
    r.time_s = leg.start_time_s;
    r.shear_rate_1_per_s = nominal;
    r.fitted_rate_1_per_s = leg.rate;
    r.leg_strain = pass.leg_strain;
    r.used = used[k];
    r.eta_H = pass.hydro.mean - offset_eta(pass, pass.hydro);
    r.eta_H_stderr_statistical = corrected_stderr(k, pass, pass.hydro, false);
    r.eta_inf = pass.steady.mean - offset_eta(pass, pass.steady);
    r.eta_inf_stderr_statistical = corrected_stderr(k, pass, pass.steady, true);
    r.eta_C = r.eta_inf - r.eta_H;
    // Disjoint windows; the offset term is common to both and cancels in eta_C (to the drift
    // over one leg), so eta_C carries the two window errors only.
    r.eta_C_stderr_statistical = std::hypot(pass.hydro.standard_error, pass.steady.standard_error);
    r.window_start_strain = pass.window_start_strain;
    r.stress_offset_Pa = subtract ? offset.at(pass.hydro.time_s) : 0.0;
    r.stress_before_Pa =
        previous.steady.stress_Pa - (subtract ? offset.at(previous.steady.time_s) : 0.0);
    ReversalDiagnostics& d = r.diagnostics;
    d.eta_before = previous.steady.mean - offset_eta(previous, previous.steady);
    d.eta_before_stderr = corrected_stderr(k - 1, previous, previous.steady, true);
    d.masked_samples = pass.masked;
    d.hydro_samples = pass.hydro.n;
    d.steady_samples = pass.steady.n;
    d.steady_drift_fraction = pass.steady_drift_fraction;
    d.rate_window_s = pass.rate_window_s;
    d.lag_fit_window_s = pass.lag_window_s;
    d.origin_time_s = pass.origin.time_s;
    d.origin_strain = pass.origin.strain;
    d.hydro_rate_fraction = pass.hydro.mean_rate / std::abs(nominal);
    d.steady_slope = pass.steady_slope;
    d.steady_slope_stderr = pass.steady_slope_stderr;
    d.lag_correction = pass.lag_correction_eta;
    // Bin means of this reversal, offset removed.
    std::vector<double>& means = bin_means[k];
    means.resize(pass.bins.size());
    for (std::size_t j = 0; j < pass.bins.size(); ++j) {
      const BinEntry& e = pass.bins[j];
      const double t_bin = e.den > 0.0 ? e.sum_wt / e.den : pass.hydro.time_s;
      const double o = subtract ? offset.at(t_bin) : 0.0;
      means[j] = (e.num - pass.kappa * o * e.den) / e.norm;
    }
    bin_diagnostics(grid, pass.bins, means, r.window_start_strain, r.eta_H, r.eta_C, d);
    result.masked_samples += pass.masked;
    result.analysed_samples += pass.samples;
    result.reversals.push_back(r);
  }
  SHEARREV_CHECK(!result.reversals.empty(), "segment_triangle returned no reversal");

  // --- rate groups and their summaries ------------------------------------------------------
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < result.reversals.size(); ++i) {
    if (result.reversals[i].used) order.push_back(i);
  }
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return std::abs(result.reversals[a].shear_rate_1_per_s) <
           std::abs(result.reversals[b].shear_rate_1_per_s);
  });
  std::vector<std::vector<std::size_t>> groups;
  double group_rate = 0.0;
  for (std::size_t i : order) {
    const double rate = std::abs(result.reversals[i].shear_rate_1_per_s);
    if (groups.empty() || rate > (1.0 + options.rate_group_tolerance) * group_rate) {
      groups.emplace_back();
      group_rate = rate;
    }
    groups.back().push_back(i);
    result.reversals[i].rate_group = groups.size() - 1;
  }
  // Unused reversals join the group of the nearest rate (for their systematic errors).
  for (ReversalRecord& r : result.reversals) {
    if (r.used || groups.empty()) continue;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t g = 0; g < groups.size(); ++g) {
      const double d = std::abs(std::abs(result.reversals[groups[g].front()].shear_rate_1_per_s) -
                                std::abs(r.shear_rate_1_per_s));
      if (d < best) {
        best = d;
        r.rate_group = g;
      }
    }
  }
  for (const auto& members : groups) {
    ReversalSummary s;
    s.n_reversals = members.size();
    std::vector<double> v, e, rates, lag_eta, slope, slope_se, steady_span;
    auto collect = [&](auto value, auto error) {
      v.clear();
      e.clear();
      for (std::size_t i : members) {
        v.push_back(value(result.reversals[i]));
        e.push_back(error(result.reversals[i]));
      }
      return across(v, e);
    };
    for (std::size_t i : members) {
      const ReversalRecord& r = result.reversals[i];
      rates.push_back(std::abs(r.shear_rate_1_per_s));
      const ReversalDiagnostics& d = r.diagnostics;
      lag_eta.push_back(d.lag_correction);
      if (std::isfinite(d.steady_slope)) {
        slope.push_back(d.steady_slope);
        slope_se.push_back(d.steady_slope_stderr);
        steady_span.push_back(options.steady_fraction * r.leg_strain);
      }
    }
    s.shear_rate_1_per_s = signal::mean(rates);
    const Across h =
        collect([](const ReversalRecord& r) { return r.eta_H; },
                [&](const ReversalRecord& r) { return passes[r.index].hydro.standard_error; });
    const Across inf =
        collect([](const ReversalRecord& r) { return r.eta_inf; },
                [&](const ReversalRecord& r) { return passes[r.index].steady.standard_error; });
    const Across contact =
        collect([](const ReversalRecord& r) { return r.eta_C; },
                [](const ReversalRecord& r) { return r.eta_C_stderr_statistical; });
    // The offset model's error is common to every reversal, so the spread does not show it: it
    // enters the mean through the mean of each leg's signed coefficients, which nearly cancel
    // over alternating legs.
    double c_h = 0.0, c_inf = 0.0;
    if (subtract) {
      for (std::size_t j = 0; j < legs.size(); ++j) {
        if (offset.leg_variance[j] == 0.0) continue;
        double a_h = 0.0, a_inf = 0.0;
        for (std::size_t i : members) {
          const LegPass& p = passes[result.reversals[i].index];
          a_h += p.kappa * p.hydro.scale * offset.coefficient(j, p.hydro.time_s);
          a_inf += p.kappa * p.steady.scale * offset.coefficient(j, p.steady.time_s);
        }
        const double nm = static_cast<double>(members.size());
        c_h += (a_h / nm) * (a_h / nm) * offset.leg_variance[j];
        c_inf += (a_inf / nm) * (a_inf / nm) * offset.leg_variance[j];
      }
      c_h = std::sqrt(offset.inflation * c_h);
      c_inf = std::sqrt(offset.inflation * c_inf);
    }
    s.eta_H = h.mean;
    s.eta_inf = inf.mean;
    s.eta_C = contact.mean;
    s.eta_H_stderr_statistical = std::hypot(h.standard_error, c_h);
    s.eta_inf_stderr_statistical = std::hypot(inf.standard_error, c_inf);
    s.eta_C_stderr_statistical = contact.standard_error;
    // Systematic parts from the data (see the header).
    // eta_H: the lag correction times the relative error of its time constant that the stop
    // shows (beyond two of its standard errors).
    const double correction = lag_eta.empty() ? 0.0 : std::abs(signal::mean(lag_eta));
    s.eta_H_stderr_systematic =
        correction * net_of_noise(result.lag_model_residual, result.lag_model_residual_stderr);
    const Across slopes = across(slope, slope_se);
    const double span = steady_span.empty() ? 0.0 : signal::mean(steady_span);
    s.eta_inf_stderr_systematic =
        slope.size() >= 2
            ? 0.5 * span * net_of_noise(slopes.mean, slopes.standard_error)
            : (slope.size() == 1 ? 0.5 * span * net_of_noise(slope[0], slope_se[0]) : 0.0);
    s.eta_C_stderr_systematic = std::hypot(s.eta_H_stderr_systematic, s.eta_inf_stderr_systematic);
    s.eta_H_stderr = std::hypot(s.eta_H_stderr_statistical, s.eta_H_stderr_systematic);
    s.eta_inf_stderr = std::hypot(s.eta_inf_stderr_statistical, s.eta_inf_stderr_systematic);
    s.eta_C_stderr = std::hypot(s.eta_C_stderr_statistical, s.eta_C_stderr_systematic);
    result.by_rate.push_back(s);
  }
  // Per-reversal totals carry their group's systematic parts.
  for (ReversalRecord& r : result.reversals) {
    const ReversalSummary* g = result.by_rate.empty() ? nullptr : &result.by_rate[r.rate_group];
    r.eta_H_stderr_systematic = g != nullptr ? g->eta_H_stderr_systematic : 0.0;
    r.eta_inf_stderr_systematic = g != nullptr ? g->eta_inf_stderr_systematic : 0.0;
    r.eta_C_stderr_systematic = g != nullptr ? g->eta_C_stderr_systematic : 0.0;
    r.eta_H_stderr = std::hypot(r.eta_H_stderr_statistical, r.eta_H_stderr_systematic);
    r.eta_inf_stderr = std::hypot(r.eta_inf_stderr_statistical, r.eta_inf_stderr_systematic);
    r.eta_C_stderr = std::hypot(r.eta_C_stderr_statistical, r.eta_C_stderr_systematic);
  }
  std::size_t used_count = 0;
  for (const ReversalRecord& r : result.reversals) used_count += r.used ? 1 : 0;
  if (result.by_rate.size() == 1) {
    result.summary = result.by_rate.front();
  } else {
    ReversalSummary& s = result.summary;
    s = ReversalSummary{};
    s.n_reversals = used_count;
    for (double* f : {&s.shear_rate_1_per_s, &s.eta_H, &s.eta_H_stderr, &s.eta_H_stderr_statistical,
                      &s.eta_H_stderr_systematic, &s.eta_inf, &s.eta_inf_stderr,
                      &s.eta_inf_stderr_statistical, &s.eta_inf_stderr_systematic, &s.eta_C,
                      &s.eta_C_stderr, &s.eta_C_stderr_statistical, &s.eta_C_stderr_systematic}) {
      *f = kNaN;
    }
    std::string list;
    for (const ReversalSummary& g : result.by_rate) {
      list += fmt::format("{}{:.4g}", list.empty() ? "" : ", ", g.shear_rate_1_per_s);
    }
    result.warnings.push_back(fmt::format(
        "the reversals run at {} different rates ({} 1/s): one summary per rate (by_rate), none "
        "across them",
        result.by_rate.size(), list));
  }

  // --- warnings -----------------------------------------------------------------------------
  for (const ReversalRecord& r : result.reversals) {
    const ReversalDiagnostics& d = r.diagnostics;
    if (r.window_start_strain > options.window_start_warn_strain) {
      result.warnings.push_back(fmt::format(
          "reversal {} at t = {:.6g} s: masking reaches strain {:.3g}, so the hydrodynamic "
          "window starts at {:.3g}, above {:.3g}; eta_H may miss the start of the plateau",
          r.index, r.time_s, passes[r.index].first_valid_strain, r.window_start_strain,
          options.window_start_warn_strain));
    }
    if (std::abs(d.steady_drift_fraction) > options.steady_drift_warn_fraction) {
      result.warnings.push_back(fmt::format(
          "reversal {} at t = {:.6g} s: eta_rev changes by {:.1f} % across the steady window; "
          "the leg may not reach steady state (or slip / edge fracture)",
          r.index, r.time_s, 100.0 * d.steady_drift_fraction));
    }
  }
  if (options.nominal_rate_1_per_s && worst_rate_mismatch > options.rate_mismatch_warn_fraction) {
    result.warnings.push_back(fmt::format(
        "--rate {:.4g} 1/s differs by {:.1f} % from the fitted strain rate {:.4g} 1/s of leg {}",
        *options.nominal_rate_1_per_s, 100.0 * worst_rate_mismatch,
        std::abs(legs[worst_rate_leg].rate), worst_rate_leg));
  }
  if (c.rate_window_capped) {
    result.warnings.push_back(fmt::format(
        "the strain noise ({:.3g}) is too large for a local rate within {:.3g} of nominal over "
        "max_rate_window_s = {:.3g} s; samples may be masked at random",
        result.strain_noise_rms, options.rate_noise_target, options.max_rate_window_s));
  }
  if (used_count == 1) {
    result.warnings.push_back(
        "only one reversal: the summary standard errors need a spread across reversals and are "
        "not given (null); the reversal's own within-window errors are in its record");
  }
  if (std::isfinite(offset.mean)) {
    double steady_magnitude = 0.0;
    std::size_t m = 0;
    for (std::size_t k = 0; k < legs.size(); ++k) {
      if (!used[k] || !std::isfinite(passes[k].steady.stress_Pa)) continue;
      steady_magnitude += std::abs(passes[k].steady.stress_Pa);
      ++m;
    }
    steady_magnitude /= static_cast<double>(std::max<std::size_t>(1, m));
    const bool significant =
        !std::isfinite(offset.mean_stderr) || std::abs(offset.mean) > 3.0 * offset.mean_stderr;
    if (significant && std::abs(offset.mean) > 0.02 * steady_magnitude) {
      result.warnings.push_back(fmt::format(
          "the steady stresses of + and - legs are not antisymmetric: offset {:.4g} Pa ({:.1f} % "
          "of the steady stress {:.4g} Pa); {}; check the torque offset and drift",
          offset.mean, 100.0 * std::abs(offset.mean) / steady_magnitude, steady_magnitude,
          subtract ? "it is subtracted per cycle" : "it is not subtracted"));
    }
  }
  const ReversalSummary& s0 = result.by_rate.front();
  const double hydro_stress = std::abs(s0.eta_H) * s0.shear_rate_1_per_s * options.eta0_Pa_s;
  if (trace.stress_resolution_Pa > options.resolution_warn_fraction * hydro_stress) {
    result.warnings.push_back(fmt::format(
        "the stress resolution {:.3g} Pa is {:.1f} % of the hydrodynamic stress {:.3g} Pa; use a "
        "more sensitive transducer range or average more reversals",
        trace.stress_resolution_Pa, 100.0 * trace.stress_resolution_Pa / hydro_stress,
        hydro_stress));
  }

  // --- curves per rate sign (used reversals) ------------------------------------------------
  struct CurveSums {
    std::vector<double> sum_means, sum_means2, pooled_sum, pooled_sum2;
    std::vector<std::size_t> n_reversals, count;
    explicit CurveSums(std::size_t bins)
        : sum_means(bins),
          sum_means2(bins),
          pooled_sum(bins),
          pooled_sum2(bins),
          n_reversals(bins),
          count(bins) {}
    bool used = false;
  };
  CurveSums positive(grid.size()), negative(grid.size());
  for (const ReversalRecord& r : result.reversals) {
    if (!r.used) continue;
    CurveSums& curve = r.shear_rate_1_per_s >= 0.0 ? positive : negative;
    curve.used = true;
    const LegPass& pass = passes[r.index];
    for (std::size_t j = 0; j < pass.bins.size(); ++j) {
      const BinEntry& e = pass.bins[j];
      const double m = bin_means[r.index][j];
      curve.sum_means[e.bin] += m;
      curve.sum_means2[e.bin] += m * m;
      curve.pooled_sum[e.bin] += e.eta_sum;
      curve.pooled_sum2[e.bin] += e.eta_sum2;
      curve.count[e.bin] += e.count;
      ++curve.n_reversals[e.bin];
    }
  }
  for (const auto* curve : {&positive, &negative}) {
    if (!curve->used) continue;
    ReversalCurve out;
    out.rate_sign = curve == &positive ? +1 : -1;
    for (std::size_t j = 0; j < grid.size(); ++j) {
      if (curve->count[j] == 0) continue;
      CurveBin b;
      b.strain = grid.centre(j);
      b.strain_low = grid.lower_edge(j);
      b.strain_high = grid.upper_edge(j);
      b.count = curve->count[j];
      b.n_reversals = curve->n_reversals[j];
      const double nrev = static_cast<double>(b.n_reversals);
      b.mean = curve->sum_means[j] / nrev;
      if (b.n_reversals >= 2) {
        const double var =
            std::max(0.0, (curve->sum_means2[j] - nrev * b.mean * b.mean) / (nrev - 1.0));
        b.standard_error = std::sqrt(var / nrev);
      } else if (b.count >= 2) {
        const double cnt = static_cast<double>(b.count);
        const double pooled_mean = curve->pooled_sum[j] / cnt;
        const double var =
            std::max(0.0, (curve->pooled_sum2[j] - cnt * pooled_mean * pooled_mean) / (cnt - 1.0));
        b.standard_error = std::sqrt(var / cnt);
      } else {
        b.standard_error = kNaN;
      }
      out.bins.push_back(b);
    }
    result.curves.push_back(std::move(out));
  }
  return result;
}

std::string ReversalResult::brief_report() const {
  const ReversalSummary& s = summary;
  std::string out = fmt::format(
      "shear reversal: {} reversal(s) at |rate| = {:.4g} 1/s, eta0 = {:.4g} Pa s\n"
      "  eta_H   = {:.4g} +- {:.2g}\n"
      "  eta_inf = {:.4g} +- {:.2g}\n"
      "  eta_C   = {:.4g} +- {:.2g}\n",
      s.n_reversals, s.shear_rate_1_per_s, eta0_Pa_s, s.eta_H, s.eta_H_stderr, s.eta_inf,
      s.eta_inf_stderr, s.eta_C, s.eta_C_stderr);
  out += fmt::format(
      "  rate normalisation {}; transducer lag {}; masked {} of {} samples after reversals; "
      "drift {}; {} warning(s)\n",
      rate_normalisation_name(rate_normalisation),
      lag_corrected ? fmt::format("corrected (tau = {:.3g} s)", torque_time_constant_s)
                    : std::string("not corrected"),
      masked_samples, analysed_samples,
      drift_removed ? fmt::format("removed ({:.3g} Pa/s)", drift_Pa_per_s)
                    : std::string("not removed"),
      warnings.size());
  return out;
}

}  // namespace shearrev::reversal
