#include "reversal/analysis.hpp"

#include <fmt/format.h>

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
  if (!(lag_mask_time_constants >= 0.0) || !std::isfinite(lag_mask_time_constants)) {
    return invalid("lag_mask_time_constants", lag_mask_time_constants, "a finite value >= 0");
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

struct Stats {
  double mean = kNaN;
  double standard_error = kNaN;
  double naive_stderr = kNaN;  // sd / sqrt(n), as if the samples were independent
  std::size_t n = 0;
};
Stats block_stats(std::span<const double> v, std::size_t min_blocks) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  const signal::BlockAverage b = signal::block_average(v, min_blocks);
  s.mean = b.mean;
  s.standard_error = b.standard_error;
  s.naive_stderr = b.naive_stderr;
  return s;
}

// Mean and standard error of the mean of independent values (NaN error for fewer than two).
Stats independent_stats(std::span<const double> v) {
  Stats s;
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

// Per-bin accumulators of one leg.
struct BinSums {
  std::vector<double> sum, sum2;
  std::vector<std::size_t> count;
  void reset(std::size_t bins) {
    sum.assign(bins, 0.0);
    sum2.assign(bins, 0.0);
    count.assign(bins, 0);
  }
};
// Per-bin accumulators across the reversals of one rate sign.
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

// What one pass over a leg produces.
struct LegPass {
  Stats steady;
  double steady_stress_mean_Pa = kNaN;
  double steady_drift_fraction = 0.0;
  Stats hydro;
  double window_start_strain = kNaN;
  double first_valid_strain = kNaN;
  std::size_t masked = 0;
  std::size_t samples = 0;
  double rate_window_s = 0.0;
};

struct Context {
  std::span<const double> t, stress, strain;
  const ReversalOptions& options;
  double dt = 0.0;
  double strain_noise = 0.0;
  double lag_time_s = 0.0;
  const LogStrainGrid& grid;
  // Scratch buffers sized once for the longest leg: no allocation per sample.
  std::vector<double>& hydro_eta;
  std::vector<double>& steady_eta;
  std::vector<double>& steady_gamma;
  BinSums& bins;
  std::vector<std::uint8_t>& sample_masked;  // one flag per trace sample, set by analyse_leg
  bool rate_window_capped = false;
};

// One O(leg) pass: masks, eta_rev, hydrodynamic and steady windows, and (after a reversal) the
// per-bin sums of eta_rev(gamma).
LegPass analyse_leg(Context& c, const signal::Leg& leg, double nominal_rate, bool after_reversal) {
  const ReversalOptions& o = c.options;
  LegPass out;
  const double sign = nominal_rate >= 0.0 ? 1.0 : -1.0;
  const double abs_rate = std::abs(nominal_rate);
  const double to_eta = sign / (abs_rate * o.eta0_Pa_s);
  const double steady_from = (1.0 - o.steady_fraction) * leg.amplitude();
  const double threshold = o.rate_mask_fraction * abs_rate;
  bool capped = false;
  LocalRate local_rate(c.t, c.strain, rate_half_width(o, c.dt, c.strain_noise, abs_rate, &capped));
  c.rate_window_capped = c.rate_window_capped || capped;
  out.rate_window_s = 2.0 * static_cast<double>(local_rate.half_width()) * c.dt;

  c.hydro_eta.clear();
  c.steady_eta.clear();
  c.steady_gamma.clear();
  if (after_reversal) c.bins.reset(c.grid.size());
  double steady_stress_sum = 0.0;
  bool have_first = false;
  std::size_t bin_hint = 0;
  const double hydro_max = o.hydro_window_max_strain;
  out.samples = leg.end_index - leg.begin_index;
  for (std::size_t i = leg.begin_index; i < leg.end_index; ++i) {
    const double since = c.t[i] - leg.start_time_s;
    const bool reversal_sample = i == leg.begin_index && since < 0.5 * c.dt;
    // `!(x >= y)` also masks a NaN local rate (a window of one sample).
    if (reversal_sample || since < c.lag_time_s || !(sign * local_rate.at(i) >= threshold)) {
      ++out.masked;
      c.sample_masked[i] = 1;
      continue;
    }
    const double gamma = std::abs(c.strain[i] - leg.start_value);
    const double eta = c.stress[i] * to_eta;
    if (after_reversal) {
      if (!have_first) {
        have_first = true;
        out.first_valid_strain = gamma;
        out.window_start_strain = std::max(o.hydro_window_min_strain, gamma);
      }
      if (gamma >= out.window_start_strain && gamma <= hydro_max) c.hydro_eta.push_back(eta);
      const std::size_t bin = c.grid.find_near(gamma, bin_hint);
      if (bin < c.grid.size()) {
        bin_hint = bin;
        c.bins.sum[bin] += eta;
        c.bins.sum2[bin] += eta * eta;
        ++c.bins.count[bin];
      }
    }
    if (gamma >= steady_from) {
      c.steady_eta.push_back(eta);
      c.steady_gamma.push_back(gamma);
      steady_stress_sum += c.stress[i];
    }
  }
  out.steady = block_stats(c.steady_eta, o.min_blocks);
  if (!c.steady_eta.empty()) {
    out.steady_stress_mean_Pa = steady_stress_sum / static_cast<double>(c.steady_eta.size());
    const signal::LinearFit drift = signal::fit_line(c.steady_gamma, c.steady_eta);
    if (drift.valid && out.steady.mean != 0.0) {
      out.steady_drift_fraction =
          drift.slope * o.steady_fraction * leg.amplitude() / std::abs(out.steady.mean);
    }
  }
  out.hydro = block_stats(c.hydro_eta, o.min_blocks);
  // The hydrodynamic window is short (~100-400 samples), so block averaging there cannot reach
  // blocks much longer than a few samples and under-reports strongly correlated noise. The
  // steady window of the same leg is several times longer and carries the same instrument
  // noise: its statistical inefficiency (block / naive variance ratio) is applied to the
  // hydrodynamic window too, and the larger of the two estimates is reported.
  if (after_reversal && out.steady.naive_stderr > 0.0 && std::isfinite(out.hydro.naive_stderr)) {
    const double inefficiency = out.steady.standard_error / out.steady.naive_stderr;
    out.hydro.standard_error =
        std::max(out.hydro.standard_error, out.hydro.naive_stderr * inefficiency);
  }
  return out;
}

// Minimum and recovery strains from the binned eta_rev(gamma) of one reversal. Sparse bins
// (small strains, low sample rates) are merged with their neighbours until each group holds
// kMinDiagnosticGroupCount samples, so that the minimum is not just the deepest noise dip.
void bin_diagnostics(const LogStrainGrid& grid, const BinSums& bins, double window_start,
                     double eta_H, double eta_C, ReversalDiagnostics& d) {
  d.eta_min = kNaN;
  d.eta_min_strain = kNaN;
  d.recovery_50_strain = kNaN;
  d.recovery_90_strain = kNaN;
  struct Group {
    double strain, mean;
  };
  std::vector<Group> groups;
  double sum = 0.0, low = 0.0;
  std::size_t count = 0;
  for (std::size_t j = 0; j < grid.size(); ++j) {
    if (bins.count[j] == 0 || grid.lower_edge(j) < window_start) continue;
    if (count == 0) low = grid.lower_edge(j);
    sum += bins.sum[j];
    count += bins.count[j];
    if (count >= kMinDiagnosticGroupCount) {
      groups.push_back({std::sqrt(low * grid.upper_edge(j)), sum / static_cast<double>(count)});
      sum = 0.0;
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

}  // namespace

Expected<ReversalResult> analyze_reversals(const calibration::CalibratedTrace& trace,
                                           const ReversalOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  SHEARREV_RETURN_IF_ERROR(check_trace(trace));
  const std::span<const double> t(trace.time_s);
  const std::span<const double> strain(trace.strain);
  const std::span<const double> stress(trace.stress_Pa);
  const std::size_t n = t.size();

  ReversalResult result;
  result.warnings = trace.warnings;
  result.eta0_Pa_s = options.eta0_Pa_s;
  result.drift_removed = trace.drift_removed;
  result.drift_Pa_per_s = trace.drift_Pa_per_s;
  result.stress_resolution_Pa = trace.stress_resolution_Pa;
  result.sample_interval_s = (t.back() - t.front()) / static_cast<double>(n - 1);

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

  std::vector<double> hydro_eta, steady_eta, steady_gamma;
  hydro_eta.reserve(longest_leg);
  steady_eta.reserve(longest_leg);
  steady_gamma.reserve(longest_leg);
  BinSums bins;
  result.sample_masked.assign(n, 0);
  Context context{t,
                  stress,
                  strain,
                  options,
                  result.sample_interval_s,
                  result.strain_noise_rms,
                  options.lag_mask_time_constants * trace.torque_time_constant_s,
                  grid,
                  hydro_eta,
                  steady_eta,
                  steady_gamma,
                  bins,
                  result.sample_masked};
  CurveSums positive(grid.size()), negative(grid.size());

  auto nominal_rate_of = [&](const signal::Leg& leg) {
    const double sign = leg.rate >= 0.0 ? 1.0 : -1.0;
    return options.nominal_rate_1_per_s ? sign * *options.nominal_rate_1_per_s : leg.rate;
  };

  std::vector<double> leg_steady_stress(legs.size(), kNaN);
  double worst_rate_mismatch = 0.0;
  std::size_t worst_rate_leg = 0;
  LegPass previous;
  for (std::size_t k = 0; k < legs.size(); ++k) {
    const signal::Leg& leg = legs[k];
    const double nominal = nominal_rate_of(leg);
    const double mismatch = std::abs(std::abs(leg.rate) / std::abs(nominal) - 1.0);
    if (mismatch > worst_rate_mismatch) {
      worst_rate_mismatch = mismatch;
      worst_rate_leg = k;
    }
    const bool after_reversal = k > 0;
    LegPass pass = analyse_leg(context, leg, nominal, after_reversal);
    leg_steady_stress[k] = pass.steady_stress_mean_Pa;
    if (pass.masked == pass.samples) {
      return make_error(ErrorCode::kNotFound,
                        "strain: every sample of leg {} (t = {:.6g} s to {:.6g} s) is masked: its "
                        "measured rate stays below {:.3g} of the nominal {:.4g} 1/s; expected a "
                        "leg at the nominal rate (check --rate)",
                        k, leg.start_time_s, leg.end_time_s, options.rate_mask_fraction, nominal);
    }
    if (pass.steady.n < 2) {
      return make_error(ErrorCode::kNotFound,
                        "strain: leg {} (t = {:.6g} s to {:.6g} s) has {} valid samples in its "
                        "steady window (the last {:.3g} of its strain); expected at least 2",
                        k, leg.start_time_s, leg.end_time_s, pass.steady.n,
                        options.steady_fraction);
    }
    if (!after_reversal) {
      previous = pass;
      continue;
    }
    result.masked_samples += pass.masked;
    result.analysed_samples += pass.samples;
    ReversalRecord r;
    r.index = k;
    r.time_s = leg.start_time_s;
    r.shear_rate_1_per_s = nominal;
    r.fitted_rate_1_per_s = leg.rate;
    r.leg_strain = leg.amplitude();
    if (std::isnan(pass.window_start_strain)) {
      return make_error(ErrorCode::kNotFound,
                        "reversal {} at t = {:.6g} s: every sample of the following leg is masked "
                        "(measured rate below {:.3g} of the nominal {:.4g} 1/s); expected a leg "
                        "at the nominal rate (check --rate)",
                        k, r.time_s, options.rate_mask_fraction, nominal);
    }
    if (pass.window_start_strain >= options.hydro_window_max_strain || pass.hydro.n < 2) {
      return make_error(
          ErrorCode::kNotFound,
          "reversal {} at t = {:.6g} s: masking (motor transition, {:g} transducer time "
          "constants of {:.3g} s) reaches strain {:.3g} and leaves {} valid samples in the "
          "hydrodynamic window up to {:.3g}; expected at least 2 (a slower rate, a faster "
          "transducer or a higher sample rate)",
          k, r.time_s, options.lag_mask_time_constants, trace.torque_time_constant_s,
          pass.window_start_strain, pass.hydro.n, options.hydro_window_max_strain);
    }
    r.eta_H = pass.hydro.mean;
    r.eta_H_stderr = pass.hydro.standard_error;
    r.eta_inf = pass.steady.mean;
    r.eta_inf_stderr = pass.steady.standard_error;
    r.eta_C = r.eta_inf - r.eta_H;
    r.eta_C_stderr = std::hypot(r.eta_H_stderr, r.eta_inf_stderr);
    r.window_start_strain = pass.window_start_strain;
    r.stress_before_Pa = previous.steady_stress_mean_Pa;
    ReversalDiagnostics& d = r.diagnostics;
    d.eta_before = previous.steady.mean;
    d.eta_before_stderr = previous.steady.standard_error;
    d.masked_samples = pass.masked;
    d.hydro_samples = pass.hydro.n;
    d.steady_samples = pass.steady.n;
    d.steady_drift_fraction = pass.steady_drift_fraction;
    d.rate_window_s = pass.rate_window_s;
    bin_diagnostics(grid, bins, r.window_start_strain, r.eta_H, r.eta_C, d);

    CurveSums& curve = nominal >= 0.0 ? positive : negative;
    curve.used = true;
    for (std::size_t j = 0; j < grid.size(); ++j) {
      if (bins.count[j] == 0) continue;
      const double m = bins.sum[j] / static_cast<double>(bins.count[j]);
      curve.sum_means[j] += m;
      curve.sum_means2[j] += m * m;
      curve.pooled_sum[j] += bins.sum[j];
      curve.pooled_sum2[j] += bins.sum2[j];
      curve.count[j] += bins.count[j];
      ++curve.n_reversals[j];
    }

    if (r.window_start_strain > options.window_start_warn_strain) {
      result.warnings.push_back(fmt::format(
          "reversal {} at t = {:.6g} s: masking reaches strain {:.3g}, so the hydrodynamic "
          "window starts at {:.3g}, above {:.3g}; eta_H may miss the start of the plateau",
          k, r.time_s, pass.first_valid_strain, r.window_start_strain,
          options.window_start_warn_strain));
    }
    if (std::abs(d.steady_drift_fraction) > options.steady_drift_warn_fraction) {
      result.warnings.push_back(fmt::format(
          "reversal {} at t = {:.6g} s: eta_rev changes by {:.1f} % across the steady window; "
          "the leg may not reach steady state (or slip / edge fracture)",
          k, r.time_s, 100.0 * d.steady_drift_fraction));
    }
    if (r.leg_strain < 0.9 * max_leg_strain) {
      result.warnings.push_back(fmt::format(
          "reversal {} at t = {:.6g} s: the leg after it spans only {:.3g} of strain (longest "
          "leg {:.3g}); its eta_inf may not be steady",
          k, r.time_s, r.leg_strain, max_leg_strain));
    }
    result.reversals.push_back(r);
    previous = pass;
  }

  if (options.nominal_rate_1_per_s && worst_rate_mismatch > options.rate_mismatch_warn_fraction) {
    result.warnings.push_back(fmt::format(
        "--rate {:.4g} 1/s differs by {:.1f} % from the fitted strain rate {:.4g} 1/s of leg {}",
        *options.nominal_rate_1_per_s, 100.0 * worst_rate_mismatch,
        std::abs(legs[worst_rate_leg].rate), worst_rate_leg));
  }
  if (context.rate_window_capped) {
    result.warnings.push_back(fmt::format(
        "the strain noise ({:.3g}) is too large for a local rate within {:.3g} of nominal over "
        "max_rate_window_s = {:.3g} s; samples may be masked at random",
        result.strain_noise_rms, options.rate_noise_target, options.max_rate_window_s));
  }

  // Summary across reversals.
  ReversalSummary& s = result.summary;
  const std::size_t nr = result.reversals.size();
  SHEARREV_CHECK(nr >= 1, "segment_triangle returned no reversal");
  std::vector<double> values(nr);
  auto across = [&](auto field) {
    for (std::size_t i = 0; i < nr; ++i) values[i] = field(result.reversals[i]);
    return independent_stats(values);
  };
  s.n_reversals = nr;
  s.shear_rate_1_per_s =
      across([](const ReversalRecord& r) { return std::abs(r.shear_rate_1_per_s); }).mean;
  const Stats h = across([](const ReversalRecord& r) { return r.eta_H; });
  const Stats inf = across([](const ReversalRecord& r) { return r.eta_inf; });
  const Stats contact = across([](const ReversalRecord& r) { return r.eta_C; });
  s.eta_H = h.mean;
  s.eta_inf = inf.mean;
  s.eta_C = contact.mean;
  if (nr >= 2) {
    s.eta_H_stderr = h.standard_error;
    s.eta_inf_stderr = inf.standard_error;
    s.eta_C_stderr = contact.standard_error;
  } else {
    s.eta_H_stderr = result.reversals[0].eta_H_stderr;
    s.eta_inf_stderr = result.reversals[0].eta_inf_stderr;
    s.eta_C_stderr = result.reversals[0].eta_C_stderr;
    result.warnings.push_back(
        "only one reversal: the summary standard errors are that reversal's within-window "
        "block-averaging errors, not a spread across reversals");
  }
  double min_rate = std::numeric_limits<double>::infinity(), max_rate = 0.0;
  for (const ReversalRecord& r : result.reversals) {
    min_rate = std::min(min_rate, std::abs(r.shear_rate_1_per_s));
    max_rate = std::max(max_rate, std::abs(r.shear_rate_1_per_s));
  }
  if (max_rate > 1.05 * min_rate) {
    result.warnings.push_back(fmt::format(
        "the reversals run at different rates ({:.4g} to {:.4g} 1/s); the summary averages them",
        min_rate, max_rate));
  }

  // Stress offset from the +/- antisymmetry of consecutive steady legs.
  std::vector<double> half_sums;
  double steady_magnitude = 0.0;
  for (std::size_t k = 0; k + 1 < legs.size(); ++k) {
    if (legs[k].rate * legs[k + 1].rate >= 0.0) continue;
    half_sums.push_back(0.5 * (leg_steady_stress[k] + leg_steady_stress[k + 1]));
    steady_magnitude += 0.5 * (std::abs(leg_steady_stress[k]) + std::abs(leg_steady_stress[k + 1]));
  }
  const Stats offset = independent_stats(half_sums);
  result.antisymmetry_offset_Pa = offset.mean;
  result.antisymmetry_offset_stderr_Pa = offset.standard_error;
  if (!half_sums.empty()) {
    steady_magnitude /= static_cast<double>(half_sums.size());
    const bool significant =
        std::isnan(offset.standard_error) || std::abs(offset.mean) > 3.0 * offset.standard_error;
    if (significant && std::abs(offset.mean) > 0.02 * steady_magnitude) {
      result.warnings.push_back(fmt::format(
          "the steady stresses of + and - legs are not antisymmetric: offset {:.4g} Pa ({:.1f} % "
          "of the steady stress {:.4g} Pa); check the torque offset and drift",
          offset.mean, 100.0 * std::abs(offset.mean) / steady_magnitude, steady_magnitude));
    }
  }
  const double hydro_stress = std::abs(s.eta_H) * s.shear_rate_1_per_s * options.eta0_Pa_s;
  if (trace.stress_resolution_Pa > options.resolution_warn_fraction * hydro_stress) {
    result.warnings.push_back(fmt::format(
        "the stress resolution {:.3g} Pa is {:.1f} % of the hydrodynamic stress {:.3g} Pa; use a "
        "more sensitive transducer range or average more reversals",
        trace.stress_resolution_Pa, 100.0 * trace.stress_resolution_Pa / hydro_stress,
        hydro_stress));
  }

  // Curves per rate sign.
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
        const double c = static_cast<double>(b.count);
        const double pooled_mean = curve->pooled_sum[j] / c;
        const double var =
            std::max(0.0, (curve->pooled_sum2[j] - c * pooled_mean * pooled_mean) / (c - 1.0));
        b.standard_error = std::sqrt(var / c);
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
  out += fmt::format("  masked {} of {} samples after reversals; drift {}; {} warning(s)\n",
                     masked_samples, analysed_samples,
                     drift_removed ? fmt::format("removed ({:.3g} Pa/s)", drift_Pa_per_s)
                                   : std::string("not removed"),
                     warnings.size());
  return out;
}

}  // namespace shearrev::reversal
