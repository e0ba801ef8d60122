#include "reversal/analysis.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <optional>
#include <span>
#include <thread>

#include "core/check.hpp"
#include "reversal/local_fits.hpp"
#include "reversal/local_rate.hpp"
#include "reversal/log_grid.hpp"
#include "reversal/offset_model.hpp"
#include "reversal/stop_lag_residual.hpp"
#include "reversal/window_stats.hpp"
#include "signal/motion.hpp"
#include "signal/statistics.hpp"

namespace shearrev::reversal {

using namespace detail;  // the read-off's pieces (local_fits, window_stats, offset_model, ...)

namespace {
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

std::string across_reversal_errors_name(AcrossReversalErrors e) {
  return e == AcrossReversalErrors::kSpread ? "spread" : "spread_or_pooled";
}

Expected<AcrossReversalErrors> parse_across_reversal_errors(const std::string& name) {
  if (name == "spread_or_pooled") return AcrossReversalErrors::kSpreadOrPooled;
  if (name == "spread") return AcrossReversalErrors::kSpread;
  return make_error(ErrorCode::kInvalidArgument,
                    "across-reversal errors '{}'; expected 'spread_or_pooled' (the larger of the "
                    "reversals' spread and their pooled errors, for instrument traces) or "
                    "'spread' (the spread alone, for simulated traces)",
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
  TimeAxis t;
  std::span<const double> stress, strain;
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
  // The valid samples just outside the hydrodynamic window (its ends are interpolated to the
  // exact window edges between them and the window's first and last samples).
  std::optional<SampleTerms> before_window, after_window;
  // The last valid full-rate sample before the steady window (its start is interpolated to the
  // exact edge between it and the window's first sample).
  std::optional<SampleTerms> before_steady;
  std::vector<double> scratch;        // steady drift fit
  std::vector<double> weights;        // window weights
  std::vector<std::size_t> bin_slot;  // grid bin -> index into the pass' bins, or npos
  std::vector<std::uint8_t>& sample_masked;
  bool rate_window_capped = false;
};

// The fits and thresholds of one leg's pass (what analyse_leg decides before its loop).
struct LegSetup {
  double sign = 1.0;      // of the nominal rate
  double abs_rate = 0.0;  // |nominal rate| [1/s]
  std::size_t rate_half = 0, lag_half = 0, straddle = 0;
  double rate_sigma = 0.0;  // noise of one local slope [1/s]
  double steady_from = 0.0, full_rate = 0.0, low_rate = 0.0;
};

// Origin of gamma and time: the strain apex after a reversal (measured mode), else the line
// intersection (nominal mode, and the start-up from rest).
Apex leg_origin(const Context& c, const signal::Leg* before, const signal::Leg& leg,
                const LegSetup& setup) {
  if (before == nullptr || !c.measured)
    return Apex{leg.begin_index, leg.start_time_s, leg.start_value};
  // The narrowest quadratic whose vertex noise stays below 0.1 % of the hydrodynamic window:
  // a wider one would bend around a motor's asymmetric rounding of the apex (a shift of the
  // origin moves the whole window along a curve that may already rise in it).
  std::size_t apex_half = 2;
  while (apex_half < setup.rate_half && c.strain_noise * smoothed_strain_noise_factor(apex_half) >
                                            1e-3 * c.options.hydro_window_max_strain) {
    ++apex_half;
  }
  return find_apex(c.t, c.strain, *before, leg, setup.sign, setup.rate_half, apex_half,
                   c.noise_free);
}

// What sample i contributes, once it is valid: gamma, the (lag-corrected) stress, its eta_rev
// and the values and weights of the windows.
SampleTerms sample_terms(const Context& c, std::size_t i, double rate, double lag_slope,
                         const signal::Leg& leg, const Apex& origin, const LegSetup& setup) {
  const ReversalOptions& o = c.options;
  const std::size_t n = c.t.size();
  SampleTerms s;
  s.index = i;
  s.time = c.t[i];
  s.rate = rate;
  s.half_before = i > 0 ? 0.5 * (c.t[i] - c.t[i - 1]) : 0.0;
  s.half_after = i + 1 < n ? 0.5 * (c.t[i + 1] - c.t[i]) : 0.0;
  s.gamma = c.measured ? setup.sign * (c.strain[i] - origin.strain)
                       : std::abs(c.strain[i] - leg.start_value);
  const double raw_stress = c.stress[i];
  const double lag_stress = c.lag_corrected ? c.tau * lag_slope : 0.0;
  s.stress = raw_stress + lag_stress;
  const double to_eta = setup.sign / (o.eta0_Pa_s * (c.measured ? rate : setup.abs_rate));
  s.eta = s.stress * to_eta;
  s.lag_term = lag_stress * to_eta;
  if (c.measured) {
    s.value = setup.sign * s.stress / o.eta0_Pa_s;
    s.raw = setup.sign * raw_stress / o.eta0_Pa_s;
  } else {
    s.value = s.eta;
    s.raw = setup.sign * raw_stress / (o.eta0_Pa_s * setup.abs_rate);
  }
  return s;
}

// The sample's share of its eta_rev(gamma) bin (strain-weighted like the windows).
void add_to_bin(Context& c, LegPass& out, const SampleTerms& s, std::size_t& bin_hint) {
  const std::size_t bin = s.gamma > 0.0 ? c.grid.find_near(s.gamma, bin_hint) : c.grid.size();
  if (bin >= c.grid.size()) return;
  bin_hint = bin;
  std::size_t& slot = c.bin_slot[bin];
  if (slot == static_cast<std::size_t>(-1)) {
    slot = out.bins.size();
    out.bins.push_back(BinEntry{.bin = bin});
  }
  const double weight = c.measured ? s.dt() : s.dt() * s.rate;
  BinEntry& e = out.bins[slot];
  e.num += weight * s.value;
  e.den += weight;
  e.norm += c.measured ? s.dt() * s.rate : weight;
  e.sum_wt += weight * s.time;
  e.eta_sum += s.eta;
  e.eta_sum2 += s.eta * s.eta;
  ++e.count;
}

// The steady window's mean, noise and drift.
void finish_steady(Context& c, const signal::Leg& leg, const LegSetup& setup, LegPass& out) {
  const ReversalOptions& o = c.options;
  // The window starts at the exact edge, as the hydrodynamic window does (finish_hydro): the
  // trapezoid goes on from the first sample along the line to the valid sample before, as far
  // as steady_from. Without this a sample on the edge (the simulator writes one every output
  // interval, and 0.9 of a leg is a multiple of it) is in or out by round-off: a strain noise of
  // 1e-12 moved eta_inf by -0.7 ... +0.7 % on the N = 60 seed-point run.
  const std::size_t real_samples = c.steady.size();
  if (real_samples > 0 && c.before_steady) {
    const SampleTerms first = terms_at(c.steady, 0);
    const double f = edge_fraction(first.gamma, c.before_steady->gamma, setup.steady_from);
    if (f > 0.0) prepend(c.steady, lerp(first, *c.before_steady, f));
  }
  const std::size_t skip = c.steady.size() - real_samples;  // the interpolated start, if any
  // The steady window lies on the leg's straight part, so its strain span is the leg's fitted
  // rate times its duration (no end effect; the deceleration into the next reversal, masked,
  // would bend a local fit at its end).
  const double steady_duration =
      c.steady.size() > 1
          ? c.steady.time.back() - c.steady.time.front()
          : (c.steady.size() == 1 ? c.steady.half_before[0] + c.steady.half_after[0] : 0.0);
  out.steady = window_mean(c.steady, c.measured, std::abs(leg.rate) * steady_duration, c.weights);
  steady_noise(c.steady, c.weights, o.min_blocks, out.steady);
  out.steady.n = real_samples;  // the interpolated start is not a sample of its own
  if (out.steady.n < 3) return;
  // Drift across the steady window: a line of eta against gamma (the samples only); its slope
  // error from the residuals, inflated by the window's statistical inefficiency (correlated
  // noise).
  c.scratch.resize(out.steady.n);
  for (std::size_t i = 0; i < out.steady.n; ++i)
    c.scratch[i] = c.steady.value[skip + i] * out.steady.scale;
  const signal::LinearFit drift = signal::fit_line(
      std::span<const double>(c.steady.gamma).subspan(skip, out.steady.n), c.scratch);
  if (!drift.valid) return;
  const double inefficiency =
      out.steady.naive_stderr > 0.0 ? out.steady.standard_error / out.steady.naive_stderr : 1.0;
  out.steady_slope = drift.slope;
  out.steady_slope_stderr = drift.slope_stderr * std::max(1.0, inefficiency);
  if (out.steady.mean != 0.0) {
    out.steady_drift_fraction =
        drift.slope * o.steady_fraction * out.leg_strain / std::abs(out.steady.mean);
  }
}

// The hydrodynamic window's mean and error, and what the lag correction changed in it.
void finish_hydro(Context& c, const signal::Leg& leg, const LegSetup& setup, LegPass& out) {
  // Its strain span from centred quadratics at its first and last samples (the motor may still
  // be ramping there).
  const std::size_t end_half = c.noise_free ? 0 : setup.rate_half;
  const std::size_t real_samples = c.hydro.size();
  double hydro_span = kNaN;
  double front_fraction = 0.0, back_fraction = 0.0;  // of the interpolated ends
  if (real_samples > 0) {
    // The strain coordinate of the span: measured mode, the smoothed strain from the origin
    // (its noise is what the end-noise term below models); nominal mode, the sample's gamma.
    auto span_gamma = [&](const SampleTerms& s) {
      return c.measured ? setup.sign * (smoothed_strain(c.t, c.strain, s.index, end_half) -
                                        out.origin.strain)
                        : s.gamma;
    };
    const SampleTerms first = terms_at(c.hydro, 0);
    const SampleTerms last = terms_at(c.hydro, real_samples - 1);
    const double g_first = span_gamma(first), g_last = span_gamma(last);
    hydro_span = g_last - g_first;
    // The window's ends at the exact edges: the trapezoid goes on from the first (last) sample
    // along the straight line to the valid sample before (after) the window, as far as the
    // edge. Without this the mean would cover [gamma_first, gamma_last] instead of the window,
    // and a sample lying on an edge (the simulator writes samples at 0.01 and 0.2 exactly)
    // would be in or out by round-off, moving eta_H by several percent on sparse samples.
    if (c.before_window) {
      const double g_before = span_gamma(*c.before_window);
      const double f = edge_fraction(g_first, g_before, out.window_start_strain);
      front_fraction = f;
      if (f > 0.0) {
        prepend(c.hydro, lerp(first, *c.before_window, f));
        hydro_span += f * (g_first - g_before);
      }
    }
    if (c.after_window) {
      const double g_after = span_gamma(*c.after_window);
      const double f = edge_fraction(g_last, g_after, c.options.hydro_window_max_strain);
      back_fraction = f;
      if (f > 0.0) {
        add(c.hydro, lerp(last, *c.after_window, f));
        hydro_span += f * (g_after - g_last);
      }
    }
  }
  out.hydro = window_mean(c.hydro, c.measured, hydro_span, c.weights);
  out.hydro.n = real_samples;  // the interpolated ends are not samples of their own
  modelled_noise(out.steady, out.hydro);
  // Measured mode: the span's two ends carry the strain noise, a relative error
  // sqrt(2) * (noise of one smoothed end value) / span of the mean. That noise is measured, as
  // the scatter of the smoothed strain about the leg's straight line (any correlation included).
  if (c.measured && out.hydro.n > 0 && hydro_span > 0.0) {
    const double end_noise = smoothed_strain_scatter(c.t, c.strain, leg, end_half);
    out.hydro.standard_error = std::hypot(out.hydro.standard_error,
                                          out.hydro.mean * std::sqrt(2.0) * end_noise / hydro_span);
  }
  if (!c.lag_corrected || out.hydro.n == 0) return;
  if (c.measured && out.hydro.sum_w > 0.0) {
    // Measured mode weighs each sample by its time interval, so the window's share of the
    // correction, tau integral dsigma_meas/dt dt, is exactly tau (sigma_meas(t_b) -
    // sigma_meas(t_a)) between the window's exact edges: taken so, from the raw stress, instead
    // of summing the per-sample local slopes. A centred line's slope is off by
    // ~ sigma''' h^2 (sum j^4 / sum j^2) / 6, which right after a fast reversal (the transducer
    // still catching up with the motor's ramp) biased eta_H high: +0.08 % at 5 /s with a 4 ms
    // motor, +0.3 % with a 1 ms one (tests/reversal/instrument_dynamics_test.cpp).
    double raw_integral = 0.0;
    for (std::size_t i = 0; i < c.hydro.size(); ++i) raw_integral += c.weights[i] * c.hydro.raw[i];
    const double lag_integral = c.tau * (c.hydro.raw.back() - c.hydro.raw.front());
    out.hydro.mean = (raw_integral + lag_integral) / out.hydro.sum_w * out.hydro.scale;
    out.lag_correction_eta = lag_integral / out.hydro.sum_w * out.hydro.scale;
    if (out.hydro.duration_s > 0.0) {
      out.hydro.stress_Pa =
          setup.sign * c.options.eta0_Pa_s * (raw_integral + lag_integral) / out.hydro.duration_s;
    }
    // Its noise: that of the two end values, each a sample or interpolated between two.
    if (std::isfinite(out.steady.sample_sigma)) {
      auto end_factor = [](double f) { return f * f + (1.0 - f) * (1.0 - f); };
      const double ends = c.tau / out.hydro.sum_w * out.steady.sample_sigma *
                          std::sqrt(end_factor(front_fraction) + end_factor(back_fraction)) *
                          std::abs(out.hydro.scale);
      out.hydro.standard_error = std::hypot(out.hydro.standard_error, ends);
    }
    return;
  }
  // Nominal mode (strain weights): what the correction changed eta_H by, its strain-weighted
  // mean over the window.
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < c.hydro.size(); ++i) {
    num += c.weights[i] * c.hydro.lag_term[i];
    den += c.weights[i];
  }
  out.lag_correction_eta = den > 0.0 ? num / den : 0.0;
  // The lag correction's derivative noise telescopes in a window mean to
  // tau (sigma(t_b) - sigma(t_a)) / T, whose two ends are local fits of 2m+1 samples: a small
  // term the white-noise model leaves out.
  if (out.hydro.duration_s > 0.0 && std::isfinite(out.steady.sample_sigma)) {
    const double ends = c.tau / out.hydro.duration_s * out.steady.sample_sigma *
                        std::sqrt(2.0 / (2.0 * static_cast<double>(setup.lag_half) + 1.0)) *
                        std::abs(out.hydro.scale);
    out.hydro.standard_error = std::hypot(out.hydro.standard_error, ends);
  }
}

// One O(leg) pass: origin, masks, eta_rev, the windows and (after a reversal) the per-bin sums.
LegPass analyse_leg(Context& c, const signal::Leg* before, const signal::Leg& leg,
                    double nominal_rate) {
  const ReversalOptions& o = c.options;
  const bool after_reversal = before != nullptr;
  LegPass out;
  LegSetup setup;
  setup.sign = nominal_rate >= 0.0 ? 1.0 : -1.0;
  setup.abs_rate = std::abs(nominal_rate);
  bool capped = false;
  setup.rate_half =
      rate_half_width(RateWindow{o.rate_window_s, o.max_rate_window_s, o.rate_noise_target}, c.dt,
                      c.strain_noise, setup.abs_rate, &capped);
  c.rate_window_capped = c.rate_window_capped || capped;
  setup.rate_sigma = c.strain_noise / (c.dt * std::sqrt(sum_k2(setup.rate_half)));
  setup.lag_half = c.lag_corrected ? lag_half_width(c.tau, c.dt) : 0;
  LocalRate local_rate(c.t, c.strain, setup.rate_half);
  LocalRate stress_slope(c.t, c.stress, std::max<std::size_t>(1, setup.lag_half));
  out.rate_half = setup.rate_half;
  out.lag_half = setup.lag_half;
  out.rate_window_s = 2.0 * static_cast<double>(setup.rate_half) * c.dt;
  out.lag_window_s = c.lag_corrected ? 2.0 * static_cast<double>(setup.lag_half) * c.dt : 0.0;
  out.origin = leg_origin(c, before, leg, setup);
  out.leg_strain = setup.sign * (leg.end_value - out.origin.strain);
  out.kappa = setup.sign / (o.eta0_Pa_s * (c.measured ? 1.0 : setup.abs_rate));
  // The local fits of samples this close to the apex reach across it.
  setup.straddle = after_reversal && c.measured ? std::max(setup.rate_half, setup.lag_half) : 0;
  setup.steady_from = (1.0 - o.steady_fraction) * out.leg_strain;
  setup.full_rate = o.rate_mask_fraction * setup.abs_rate;
  setup.low_rate =
      (c.measured ? o.measured_rate_mask_fraction : o.rate_mask_fraction) * setup.abs_rate;

  c.hydro.clear();
  c.steady.clear();
  c.before_window.reset();
  c.after_window.reset();
  c.before_steady.reset();
  bool reached_full_rate = !c.measured;  // nominal mode: one threshold throughout
  bool have_first = false;
  std::size_t bin_hint = 0;
  out.samples = leg.end_index - leg.begin_index;
  for (std::size_t i = leg.begin_index; i < leg.end_index; ++i) {
    const double rate = setup.sign * local_rate.at(i);
    const double since = c.t[i] - out.origin.time_s;
    // The sample at a sharp reversal corner (a simulation's apex, where the two legs' line fits
    // meet to round-off) is masked in whichever leg the segmentation put it: at a leg's start
    // within half a sample interval of the reversal, at its end within round-off of the next
    // one (there the segmentation's choice flips with a strain noise of 1e-12, and with it
    // whether the steady window ends at the corner: -0.7 ... +0.7 % in eta_inf on the N = 60
    // seed-point run). An instrument trace decelerates there, so its corner sample is masked by
    // its rate anyway.
    const bool reversal_sample =
        (i == leg.begin_index && c.t[i] - leg.start_time_s < 0.5 * c.dt) ||
        (i + 1 == leg.end_index && std::abs(leg.end_time_s - c.t[i]) < 1e-6 * c.dt);
    const bool near_apex =
        setup.straddle > 0 &&
        (i > out.origin.index ? i - out.origin.index : out.origin.index - i) <= setup.straddle;
    if (rate >= setup.full_rate) reached_full_rate = true;
    // `!(x >= y)` also masks a NaN local rate (a window of one sample). Once at full rate, only
    // a drop beyond the rate's own noise is a deceleration.
    const double floor_rate =
        reached_full_rate
            ? (c.measured ? setup.full_rate - 3.0 * setup.rate_sigma : setup.full_rate)
            : setup.low_rate;
    bool masked = reversal_sample || near_apex || since < c.lag_mask_s || !(rate >= floor_rate);
    if (!masked && c.measured && setup.rate_sigma > o.max_rate_relative_error * rate) {
      masked = true;
    }
    if (masked) {
      ++out.masked;
      c.sample_masked[i] = 1;
      continue;
    }
    const SampleTerms s = sample_terms(c, i, rate, c.lag_corrected ? stress_slope.at(i) : 0.0, leg,
                                       out.origin, setup);
    if (after_reversal) {
      if (!have_first) {
        have_first = true;
        out.first_valid_strain = s.gamma;
        out.window_start_strain = std::max(o.hydro_window_min_strain, s.gamma);
      }
      if (s.gamma >= out.window_start_strain && s.gamma <= o.hydro_window_max_strain) {
        add(c.hydro, s);
      } else if (c.hydro.size() == 0 && s.gamma < out.window_start_strain) {
        c.before_window = s;
      } else if (c.hydro.size() > 0 && s.gamma > o.hydro_window_max_strain && !c.after_window) {
        c.after_window = s;
      }
      add_to_bin(c, out, s, bin_hint);
    }
    if (rate >= setup.full_rate) {
      if (s.gamma >= setup.steady_from) {
        add(c.steady, s);
      } else {
        c.before_steady = s;
      }
    }
  }
  for (const BinEntry& e : out.bins) c.bin_slot[e.bin] = static_cast<std::size_t>(-1);
  finish_steady(c, leg, setup, out);
  if (after_reversal) finish_hydro(c, leg, setup, out);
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
  // A uniform time base that is certainly finite and increasing leaves only the samples to
  // check (the same first error either way: its times cannot fail).
  const TimeAxis t = trace.time_s;
  const bool times_ok = t.certainly_increasing();
  for (std::size_t i = 0; i < n; ++i) {
    if ((!times_ok && !std::isfinite(t[i])) || !std::isfinite(trace.stress_Pa[i]) ||
        !std::isfinite(trace.strain[i])) {
      return make_error(ErrorCode::kInvalidArgument,
                        "calibrated trace: sample {} is not finite (t = {}, stress = {}, strain = "
                        "{}); expected finite numbers",
                        i, t[i], trace.stress_Pa[i], trace.strain[i]);
    }
    if (!times_ok && i > 0 && !(t[i] > t[i - 1])) {
      return make_error(ErrorCode::kInvalidArgument,
                        "calibrated trace: time at sample {} ({} s) does not increase from {} s", i,
                        t[i], t[i - 1]);
    }
  }
  return Status::ok();
}

// Statistical mean and error across the reversals of one group: the larger of the spread
// (std / sqrt(n)) and the pooled per-reversal errors, or the spread alone (`spread_only`);
// NaN error with one value. `scatter` is the spread's standard deviation (one value's scatter).
struct Across {
  double mean = kNaN;
  double standard_error = kNaN;
  double scatter = kNaN;
};
Across across(std::span<const double> values, std::span<const double> errors,
              bool spread_only = false) {
  Across a;
  const Spread s = independent_stats(values);
  a.mean = s.mean;
  if (values.size() < 2) return a;
  a.scatter = s.standard_error * std::sqrt(static_cast<double>(values.size()));
  if (spread_only) {
    a.standard_error = s.standard_error;
    return a;
  }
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

// Below this many samples per thread the per-leg passes stay on one thread (thread start-up
// would cost more than it saves).
constexpr std::size_t kMinSamplesPerThread = 200000;

// The read-off of one trace, step by step (each step a method; state shared through members).
class ReadOff {
 public:
  ReadOff(const calibration::CalibratedTrace& trace, const ReversalOptions& options)
      : trace_(trace),
        options_(options),
        t_(trace.time_s),
        strain_(trace.strain),
        stress_(trace.stress_Pa),
        measured_(options.rate_normalisation == RateNormalisation::kMeasured) {}

  Expected<ReversalResult> run() {
    SHEARREV_RETURN_IF_ERROR(segment());
    SHEARREV_RETURN_IF_ERROR(pass_legs());
    SHEARREV_RETURN_IF_ERROR(choose_legs());
    check_lag_model();
    fit_stress_offset();
    make_records();
    summarise_rates();
    add_warnings();
    build_curves();
    return std::move(result_);
  }

 private:
  [[nodiscard]] const std::vector<signal::Leg>& legs() const { return result_.legs; }
  [[nodiscard]] double nominal_rate_of(const signal::Leg& leg) const {
    const double sign = leg.rate >= 0.0 ? 1.0 : -1.0;
    return options_.nominal_rate_1_per_s ? sign * *options_.nominal_rate_1_per_s : leg.rate;
  }
  // eta change of a window for the offset model.
  [[nodiscard]] double offset_eta(const LegPass& p, const WindowStats& w) const {
    return subtract_ ? p.kappa * w.scale * offset_.at(w.time_s) : 0.0;
  }
  // Statistical error of a window's mean after the offset is subtracted: its own, and the
  // offset model's (less its covariance with the window's own leg, for a steady window).
  [[nodiscard]] double corrected_stderr(std::size_t leg, const LegPass& p, const WindowStats& w,
                                        bool steady_window) const {
    if (!subtract_) return w.standard_error;
    const double k2 = (p.kappa * w.scale) * (p.kappa * w.scale);
    const double v = w.standard_error * w.standard_error +
                     k2 * offset_.variance_against(leg, steady_window, w.time_s);
    return std::sqrt(std::max(0.0, v));
  }

  // Legs, strain noise, the curve grid, the result's trace diagnostics.
  Status segment() {
    const std::size_t n = t_.size();
    result_.warnings = trace_.warnings;
    result_.eta0_Pa_s = options_.eta0_Pa_s;
    result_.drift_removed = trace_.drift_removed;
    result_.drift_Pa_per_s = trace_.drift_Pa_per_s;
    result_.stress_resolution_Pa = trace_.stress_resolution_Pa;
    result_.sample_interval_s = (t_.back() - t_.front()) / static_cast<double>(n - 1);
    result_.rate_normalisation = options_.rate_normalisation;
    result_.torque_time_constant_s = trace_.torque_time_constant_s;
    result_.lag_corrected = options_.lag_correction && trace_.torque_time_constant_s > 0.0;
    SHEARREV_ASSIGN_OR_RETURN(const signal::MotionWindow motion, signal::find_motion(t_, strain_));
    signal::LegOptions leg_options = options_.legs;
    leg_options.min_leg_amplitude = options_.min_leg_strain;
    auto segmentation = signal::segment_triangle(
        t_, strain_, motion, leg_options,
        options_.threads == 0 ? std::thread::hardware_concurrency() : options_.threads);
    if (!segmentation) return segmentation.error().with_context("strain");
    result_.legs = std::move(segmentation->legs);
    result_.hysteresis_strain = segmentation->hysteresis;
    // Measured on the first leg after a reversal (a full leg; the start-up may be shorter).
    result_.strain_noise_rms =
        effective_strain_noise(t_, strain_, legs()[1], result_.sample_interval_s,
                               min_half_width(options_.rate_window_s, result_.sample_interval_s));
    for (const signal::Leg& leg : legs()) {
      max_leg_strain_ = std::max(max_leg_strain_, leg.amplitude());
      longest_leg_ = std::max(longest_leg_, leg.end_index - leg.begin_index);
    }
    grid_.emplace(options_.grid_min_strain,
                  std::max(max_leg_strain_, 10.0 * options_.grid_min_strain),
                  options_.grid_points_per_decade);
    if (!trace_.torque_time_constant_known) {
      result_.warnings.emplace_back(
          "the profile gives no time_constant_s for the stress channel: no transducer-lag "
          "correction or mask is applied (state time_constant_s = 0 for a lag-free stress)");
    }
    return Status::ok();
  }

  // One O(leg) pass per leg.
  Status pass_legs() {
    const double tau = trace_.torque_time_constant_s;
    result_.sample_masked.assign(t_.size(), 0);
    Context c{
        .t = t_,
        .stress = stress_,
        .strain = strain_,
        .options = options_,
        .measured = measured_,
        .dt = result_.sample_interval_s,
        .strain_noise = result_.strain_noise_rms,
        .noise_free = result_.strain_noise_rms <= 1e-9 * max_leg_strain_,
        .tau = tau,
        .lag_corrected = result_.lag_corrected,
        .lag_mask_s = tau * (result_.lag_corrected ? options_.corrected_lag_mask_time_constants
                                                   : options_.lag_mask_time_constants),
        .grid = *grid_,
        .hydro = {},
        .steady = {},
        .scratch = {},
        .weights = {},
        .bin_slot = std::vector<std::size_t>(grid_->size(), static_cast<std::size_t>(-1)),
        .sample_masked = result_.sample_masked};
    for (WindowSamples* w : {&c.hydro, &c.steady}) w->reserve(longest_leg_);
    c.scratch.reserve(longest_leg_);
    c.weights.reserve(longest_leg_);
    passes_.resize(legs().size());
    std::vector<double> nominal(legs().size());
    for (std::size_t k = 0; k < legs().size(); ++k) nominal[k] = nominal_rate_of(legs()[k]);
    // Each leg's pass reads the trace and writes only its own LegPass and its own samples'
    // mask entries (legs are disjoint index ranges), so the legs can run on several threads,
    // each with its own scratch (a copy of the context); nothing is summed across legs here,
    // so the result is the serial one bit for bit. Legs are handed out in order by a counter.
    bool disjoint = true;
    for (std::size_t k = 1; k < legs().size(); ++k) {
      disjoint = disjoint && legs()[k].begin_index >= legs()[k - 1].end_index;
    }
    unsigned threads =
        options_.threads == 0 ? std::thread::hardware_concurrency() : options_.threads;
    threads = std::clamp<unsigned>(threads, 1u, static_cast<unsigned>(legs().size()));
    if (!disjoint || t_.size() < kMinSamplesPerThread * 2) threads = 1;
    std::atomic<std::size_t> next{0};
    auto work = [&](Context& ctx) {
      for (std::size_t k = next++; k < legs().size(); k = next++) {
        passes_[k] = analyse_leg(ctx, k > 0 ? &legs()[k - 1] : nullptr, legs()[k], nominal[k]);
      }
    };
    std::vector<Context> contexts(threads - 1, c);
    std::vector<std::thread> pool;
    pool.reserve(contexts.size());
    for (Context& ctx : contexts) pool.emplace_back([&work, &ctx] { work(ctx); });
    work(c);
    for (std::thread& thread : pool) thread.join();
    for (const Context& ctx : contexts)
      c.rate_window_capped = c.rate_window_capped || ctx.rate_window_capped;
    for (std::size_t k = 0; k < legs().size(); ++k) {
      const signal::Leg& leg = legs()[k];
      const double mismatch = std::abs(std::abs(leg.rate) / std::abs(nominal[k]) - 1.0);
      if (mismatch > worst_rate_mismatch_) {
        worst_rate_mismatch_ = mismatch;
        worst_rate_leg_ = k;
      }
      const LegPass& pass = passes_[k];
      if (pass.masked == pass.samples) {
        return make_error(
            ErrorCode::kNotFound,
            "strain: every sample of leg {} (t = {:.6g} s to {:.6g} s) is masked: its "
            "measured rate stays below {:.3g} of the nominal {:.4g} 1/s; expected a "
            "leg at the nominal rate (check --rate)",
            k, leg.start_time_s, leg.end_time_s,
            measured_ ? options_.measured_rate_mask_fraction : options_.rate_mask_fraction,
            nominal[k]);
      }
    }

    rate_window_capped_ = c.rate_window_capped;
    return Status::ok();
  }

  // Which legs count, and the checks every counted leg must pass.
  Status choose_legs() {
    // A last leg clearly shorter than the other reversal legs(): the run was stopped.
    used_.assign(legs().size(), true);
    if (legs().size() > 2) {
      double longest_other = 0.0;
      for (std::size_t k = 1; k + 1 < legs().size(); ++k) {
        longest_other = std::max(longest_other, legs()[k].amplitude());
      }
      const signal::Leg& last = legs().back();
      if (last.amplitude() < options_.short_leg_fraction * longest_other) {
        used_.back() = false;
        result_.warnings.push_back(fmt::format(
            "reversal {} at t = {:.6g} s: the leg after it spans only {:.3g} of strain, less than "
            "{:.0f} % of the other legs ({:.3g}; the run was stopped?): it is listed with "
            "\"used\": false and left out of the summary",
            legs().size() - 1, last.start_time_s, last.amplitude(),
            100.0 * options_.short_leg_fraction, longest_other));
      }
    }
    // Every counted leg needs a steady window apart from the hydrodynamic one, and two samples in
    // it; the start-up leg is only used for its steady window.
    const double shortest_usable =
        options_.hydro_window_max_strain / (1.0 - options_.steady_fraction);
    for (std::size_t k = 0; k < legs().size(); ++k) {
      if (!used_[k]) continue;
      const LegPass& pass = passes_[k];
      if (k > 0 &&
          (1.0 - options_.steady_fraction) * pass.leg_strain <= options_.hydro_window_max_strain) {
        return make_error(
            ErrorCode::kInvalidArgument,
            "strain: leg {} (t = {:.6g} s to {:.6g} s) spans {:.4g} of strain, so its "
            "steady window (the last {:.3g} of it) overlaps the hydrodynamic window "
            "up to {:.3g}; expected legs of at least {:.4g} strain",
            k, legs()[k].start_time_s, legs()[k].end_time_s, pass.leg_strain,
            options_.steady_fraction, options_.hydro_window_max_strain, shortest_usable);
      }
      if (pass.steady.n < 2) {
        return make_error(ErrorCode::kNotFound,
                          "strain: leg {} (t = {:.6g} s to {:.6g} s) has {} valid samples in its "
                          "steady window (the last {:.3g} of its strain); expected at least 2",
                          k, legs()[k].start_time_s, legs()[k].end_time_s, pass.steady.n,
                          options_.steady_fraction);
      }
      if (k == 0) continue;
      if (std::isnan(pass.window_start_strain)) {
        return make_error(
            ErrorCode::kNotFound,
            "reversal {} at t = {:.6g} s: every sample of the following leg is masked "
            "(measured rate below {:.3g} of the nominal {:.4g} 1/s); expected a leg "
            "at the nominal rate (check --rate)",
            k, legs()[k].start_time_s, options_.measured_rate_mask_fraction,
            nominal_rate_of(legs()[k]));
      }
      if (pass.window_start_strain >= options_.hydro_window_max_strain || pass.hydro.n < 2) {
        return make_error(
            ErrorCode::kNotFound,
            "reversal {} at t = {:.6g} s: masking (motor transition, {:g} transducer time "
            "constants of {:.3g} s) reaches strain {:.3g} and leaves {} valid samples in the "
            "hydrodynamic window up to {:.3g}; expected at least 2 (a slower rate, a faster "
            "transducer or a higher sample rate)",
            k, legs()[k].start_time_s,
            result_.lag_corrected ? options_.corrected_lag_mask_time_constants
                                  : options_.lag_mask_time_constants,
            trace_.torque_time_constant_s, pass.window_start_strain, pass.hydro.n,
            options_.hydro_window_max_strain);
      }
    }

    return Status::ok();
  }

  // The lag model's residual at the stop.
  void check_lag_model() {
    result_.lag_model_residual = kNaN;
    result_.lag_model_residual_stderr = kNaN;
    if (result_.lag_corrected && trace_.has_baseline_after) {
      const LegPass& last = passes_.back();
      const LagResidual lr =
          stop_lag_residual(t_, stress_, strain_, legs().back(), trace_.torque_time_constant_s,
                            last.rate_half, std::max<std::size_t>(2, last.lag_half),
                            options_.rate_mask_fraction * std::abs(nominal_rate_of(legs().back())));
      result_.lag_model_residual = lr.value;
      result_.lag_model_residual_stderr = lr.standard_error;
    }
  }

  // The stress offset model, subtracted per cycle.
  void fit_stress_offset() {
    std::vector<LegSteady> steady(legs().size());
    for (std::size_t k = 0; k < legs().size(); ++k) {
      const WindowStats& w = passes_[k].steady;
      steady[k] =
          LegSteady{.stress_Pa = w.stress_Pa,
                    .time_s = w.time_s,
                    .stress_stderr_Pa = w.standard_error / std::abs(passes_[k].kappa * w.scale),
                    .rate = legs()[k].rate,
                    .usable = used_[k]};
    }
    offset_ = fit_offset(steady, options_.rate_group_tolerance, options_.remove_stress_offset);
    result_.antisymmetry_offset_Pa = offset_.mean;
    result_.antisymmetry_offset_stderr_Pa = offset_.mean_stderr;
    result_.offset_model = offset_.kind;
    result_.offset_slope_Pa_per_s = offset_.slope;
    subtract_ = offset_.kind != "none";
  }

  // Per-reversal records (offset removed) and their bins' means.
  void make_records() {
    bin_means_.resize(legs().size());
    for (std::size_t k = 1; k < legs().size(); ++k) {
      const signal::Leg& leg = legs()[k];
      const LegPass& pass = passes_[k];
      const LegPass& previous = passes_[k - 1];
      const double nominal = nominal_rate_of(leg);
      ReversalRecord r;
      r.index = k;
      r.time_s = leg.start_time_s;
      r.shear_rate_1_per_s = nominal;
      r.fitted_rate_1_per_s = leg.rate;
      r.leg_strain = pass.leg_strain;
      r.used = used_[k];
      r.eta_H = pass.hydro.mean - offset_eta(pass, pass.hydro);
      r.eta_H_stderr_statistical = corrected_stderr(k, pass, pass.hydro, false);
      r.eta_inf = pass.steady.mean - offset_eta(pass, pass.steady);
      r.eta_inf_stderr_statistical = corrected_stderr(k, pass, pass.steady, true);
      r.eta_C = r.eta_inf - r.eta_H;
      // Disjoint windows; the offset term is common to both and cancels in eta_C (to the drift
      // over one leg), so eta_C carries the two window errors only.
      r.eta_C_stderr_statistical =
          std::hypot(pass.hydro.standard_error, pass.steady.standard_error);
      r.window_start_strain = pass.window_start_strain;
      r.stress_offset_Pa = subtract_ ? offset_.at(pass.hydro.time_s) : 0.0;
      r.stress_before_Pa =
          previous.steady.stress_Pa - (subtract_ ? offset_.at(previous.steady.time_s) : 0.0);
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
      std::vector<double>& means = bin_means_[k];
      means.resize(pass.bins.size());
      for (std::size_t j = 0; j < pass.bins.size(); ++j) {
        const BinEntry& e = pass.bins[j];
        const double t_bin = e.den > 0.0 ? e.sum_wt / e.den : pass.hydro.time_s;
        const double o = subtract_ ? offset_.at(t_bin) : 0.0;
        means[j] = (e.num - pass.kappa * o * e.den) / e.norm;
      }
      bin_diagnostics(*grid_, pass.bins, means, r.window_start_strain, r.eta_H, r.eta_C, d);
      result_.masked_samples += pass.masked;
      result_.analysed_samples += pass.samples;
      result_.reversals.push_back(r);
    }
    SHEARREV_CHECK(!result_.reversals.empty(), "segment_triangle returned no reversal");
  }

  // Rate groups and their summaries; the per-reversal totals.
  void summarise_rates() {
    const std::vector<std::vector<std::size_t>> groups = group_by_rate();
    for (const auto& members : groups) result_.by_rate.push_back(summary_of(members));
    finish_totals();
  }

  // Used reversals grouped by nominal rate (within rate_group_tolerance, increasing rate);
  // unused ones are assigned the group of the nearest rate (for their systematic errors).
  std::vector<std::vector<std::size_t>> group_by_rate() {
    std::vector<std::size_t> order;
    for (std::size_t i = 0; i < result_.reversals.size(); ++i) {
      if (result_.reversals[i].used) order.push_back(i);
    }
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return std::abs(result_.reversals[a].shear_rate_1_per_s) <
             std::abs(result_.reversals[b].shear_rate_1_per_s);
    });
    std::vector<std::vector<std::size_t>> groups;
    double group_rate = 0.0;
    for (std::size_t i : order) {
      const double rate = std::abs(result_.reversals[i].shear_rate_1_per_s);
      if (groups.empty() || rate > (1.0 + options_.rate_group_tolerance) * group_rate) {
        groups.emplace_back();
        group_rate = rate;
      }
      groups.back().push_back(i);
      result_.reversals[i].rate_group = groups.size() - 1;
    }
    // Unused reversals join the group of the nearest rate (for their systematic errors).
    for (ReversalRecord& r : result_.reversals) {
      if (r.used || groups.empty()) continue;
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t g = 0; g < groups.size(); ++g) {
        const double d =
            std::abs(std::abs(result_.reversals[groups[g].front()].shear_rate_1_per_s) -
                     std::abs(r.shear_rate_1_per_s));
        if (d < best) {
          best = d;
          r.rate_group = g;
        }
      }
    }
    return groups;
  }

  // The summary of one rate group: means, statistical errors (spread or pooled, and the offset
  // model's common part), systematic errors from the data.
  ReversalSummary summary_of(const std::vector<std::size_t>& members) {
    ReversalSummary s;
    const bool spread_only = options_.across_reversal_errors == AcrossReversalErrors::kSpread;
    s.n_reversals = members.size();
    std::vector<double> v, e, rates, lag_eta, slope, slope_se, steady_span;
    auto collect = [&](auto value, auto error) {
      v.clear();
      e.clear();
      for (std::size_t i : members) {
        v.push_back(value(result_.reversals[i]));
        e.push_back(error(result_.reversals[i]));
      }
      return across(v, e, spread_only);
    };
    for (std::size_t i : members) {
      const ReversalRecord& r = result_.reversals[i];
      rates.push_back(std::abs(r.shear_rate_1_per_s));
      const ReversalDiagnostics& d = r.diagnostics;
      lag_eta.push_back(d.lag_correction);
      if (std::isfinite(d.steady_slope)) {
        slope.push_back(d.steady_slope);
        slope_se.push_back(d.steady_slope_stderr);
        steady_span.push_back(options_.steady_fraction * r.leg_strain);
      }
    }
    s.shear_rate_1_per_s = signal::mean(rates);
    const Across h =
        collect([](const ReversalRecord& r) { return r.eta_H; },
                [&](const ReversalRecord& r) { return passes_[r.index].hydro.standard_error; });
    const Across inf =
        collect([](const ReversalRecord& r) { return r.eta_inf; },
                [&](const ReversalRecord& r) { return passes_[r.index].steady.standard_error; });
    const Across contact =
        collect([](const ReversalRecord& r) { return r.eta_C; },
                [](const ReversalRecord& r) { return r.eta_C_stderr_statistical; });
    // The offset model's error is common to every reversal, so the spread does not show it: it
    // enters the mean through the mean of each leg's signed coefficients, which nearly cancel
    // over alternating legs.
    double c_h = 0.0, c_inf = 0.0;
    if (subtract_) {
      for (std::size_t j = 0; j < legs().size(); ++j) {
        if (offset_.leg_variance[j] == 0.0) continue;
        double a_h = 0.0, a_inf = 0.0;
        for (std::size_t i : members) {
          const LegPass& p = passes_[result_.reversals[i].index];
          a_h += p.kappa * p.hydro.scale * offset_.coefficient(j, p.hydro.time_s);
          a_inf += p.kappa * p.steady.scale * offset_.coefficient(j, p.steady.time_s);
        }
        const double nm = static_cast<double>(members.size());
        c_h += (a_h / nm) * (a_h / nm) * offset_.leg_variance[j];
        c_inf += (a_inf / nm) * (a_inf / nm) * offset_.leg_variance[j];
      }
      c_h = std::sqrt(offset_.inflation * c_h);
      c_inf = std::sqrt(offset_.inflation * c_inf);
    }
    if (spread_only && members.size() >= 2) {
      // Each reversal's own errors become what one reversal scatters by (see
      // AcrossReversalErrors::kSpread); the totals below add the systematic parts.
      for (std::size_t i : members) {
        ReversalRecord& r = result_.reversals[i];
        r.eta_H_stderr_statistical = h.scatter;
        r.eta_inf_stderr_statistical = inf.scatter;
        r.eta_C_stderr_statistical = contact.scatter;
      }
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
        correction * net_of_noise(result_.lag_model_residual, result_.lag_model_residual_stderr);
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
    return s;
  }

  // Per-reversal totals with their group's systematic parts; the file's summary.
  void finish_totals() {
    // Per-reversal totals carry their group's systematic parts.
    for (ReversalRecord& r : result_.reversals) {
      const ReversalSummary* g = result_.by_rate.empty() ? nullptr : &result_.by_rate[r.rate_group];
      r.eta_H_stderr_systematic = g != nullptr ? g->eta_H_stderr_systematic : 0.0;
      r.eta_inf_stderr_systematic = g != nullptr ? g->eta_inf_stderr_systematic : 0.0;
      r.eta_C_stderr_systematic = g != nullptr ? g->eta_C_stderr_systematic : 0.0;
      r.eta_H_stderr = std::hypot(r.eta_H_stderr_statistical, r.eta_H_stderr_systematic);
      r.eta_inf_stderr = std::hypot(r.eta_inf_stderr_statistical, r.eta_inf_stderr_systematic);
      r.eta_C_stderr = std::hypot(r.eta_C_stderr_statistical, r.eta_C_stderr_systematic);
    }
    used_count_ = 0;
    for (const ReversalRecord& r : result_.reversals) used_count_ += r.used ? 1 : 0;
    if (result_.by_rate.size() == 1) {
      result_.summary = result_.by_rate.front();
    } else {
      ReversalSummary& s = result_.summary;
      s = ReversalSummary{};
      s.n_reversals = used_count_;
      for (double* f :
           {&s.shear_rate_1_per_s, &s.eta_H, &s.eta_H_stderr, &s.eta_H_stderr_statistical,
            &s.eta_H_stderr_systematic, &s.eta_inf, &s.eta_inf_stderr,
            &s.eta_inf_stderr_statistical, &s.eta_inf_stderr_systematic, &s.eta_C, &s.eta_C_stderr,
            &s.eta_C_stderr_statistical, &s.eta_C_stderr_systematic}) {
        *f = kNaN;
      }
      std::string list;
      for (const ReversalSummary& g : result_.by_rate) {
        list += fmt::format("{}{:.4g}", list.empty() ? "" : ", ", g.shear_rate_1_per_s);
      }
      result_.warnings.push_back(fmt::format(
          "the reversals run at {} different rates ({} 1/s): one summary per rate (by_rate), none "
          "across them",
          result_.by_rate.size(), list));
    }
  }

  void add_warnings() {
    for (const ReversalRecord& r : result_.reversals) {
      const ReversalDiagnostics& d = r.diagnostics;
      if (r.window_start_strain > options_.window_start_warn_strain) {
        result_.warnings.push_back(fmt::format(
            "reversal {} at t = {:.6g} s: masking reaches strain {:.3g}, so the hydrodynamic "
            "window starts at {:.3g}, above {:.3g}; eta_H may miss the start of the plateau",
            r.index, r.time_s, passes_[r.index].first_valid_strain, r.window_start_strain,
            options_.window_start_warn_strain));
      }
      if (std::abs(d.steady_drift_fraction) > options_.steady_drift_warn_fraction) {
        result_.warnings.push_back(fmt::format(
            "reversal {} at t = {:.6g} s: eta_rev changes by {:.1f} % across the steady window; "
            "the leg may not reach steady state (or slip / edge fracture)",
            r.index, r.time_s, 100.0 * d.steady_drift_fraction));
      }
    }
    if (options_.nominal_rate_1_per_s &&
        worst_rate_mismatch_ > options_.rate_mismatch_warn_fraction) {
      result_.warnings.push_back(fmt::format(
          "--rate {:.4g} 1/s differs by {:.1f} % from the fitted strain rate {:.4g} 1/s of leg {}",
          *options_.nominal_rate_1_per_s, 100.0 * worst_rate_mismatch_,
          std::abs(legs()[worst_rate_leg_].rate), worst_rate_leg_));
    }
    if (rate_window_capped_) {
      result_.warnings.push_back(fmt::format(
          "the strain noise ({:.3g}) is too large for a local rate within {:.3g} of nominal over "
          "max_rate_window_s = {:.3g} s; samples may be masked at random",
          result_.strain_noise_rms, options_.rate_noise_target, options_.max_rate_window_s));
    }
    if (used_count_ == 1) {
      result_.warnings.emplace_back(
          "only one reversal: the summary standard errors need a spread across reversals and are "
          "not given (null); the reversal's own within-window errors are in its record");
    }
    if (std::isfinite(offset_.mean)) {
      double steady_magnitude = 0.0;
      std::size_t m = 0;
      for (std::size_t k = 0; k < legs().size(); ++k) {
        if (!used_[k] || !std::isfinite(passes_[k].steady.stress_Pa)) continue;
        steady_magnitude += std::abs(passes_[k].steady.stress_Pa);
        ++m;
      }
      steady_magnitude /= static_cast<double>(std::max<std::size_t>(1, m));
      const bool significant =
          !std::isfinite(offset_.mean_stderr) || std::abs(offset_.mean) > 3.0 * offset_.mean_stderr;
      if (significant && std::abs(offset_.mean) > 0.02 * steady_magnitude) {
        result_.warnings.push_back(fmt::format(
            "the steady stresses of + and - legs are not antisymmetric: offset {:.4g} Pa ({:.1f} % "
            "of the steady stress {:.4g} Pa); {}; check the torque offset and drift",
            offset_.mean, 100.0 * std::abs(offset_.mean) / steady_magnitude, steady_magnitude,
            subtract_ ? "it is subtracted per cycle" : "it is not subtracted"));
      }
    }
    const ReversalSummary& s0 = result_.by_rate.front();
    const double hydro_stress = std::abs(s0.eta_H) * s0.shear_rate_1_per_s * options_.eta0_Pa_s;
    if (trace_.stress_resolution_Pa > options_.resolution_warn_fraction * hydro_stress) {
      result_.warnings.push_back(fmt::format(
          "the stress resolution {:.3g} Pa is {:.1f} % of the hydrodynamic stress {:.3g} Pa; use a "
          "more sensitive transducer range or average more reversals",
          trace_.stress_resolution_Pa, 100.0 * trace_.stress_resolution_Pa / hydro_stress,
          hydro_stress));
    }
  }

  // The eta_rev(gamma) curve per rate sign (used reversals).
  void build_curves() {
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
    CurveSums positive(grid_->size()), negative(grid_->size());
    for (const ReversalRecord& r : result_.reversals) {
      if (!r.used) continue;
      CurveSums& curve = r.shear_rate_1_per_s >= 0.0 ? positive : negative;
      curve.used = true;
      const LegPass& pass = passes_[r.index];
      for (std::size_t j = 0; j < pass.bins.size(); ++j) {
        const BinEntry& e = pass.bins[j];
        const double m = bin_means_[r.index][j];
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
      for (std::size_t j = 0; j < grid_->size(); ++j) {
        if (curve->count[j] == 0) continue;
        CurveBin b;
        b.strain = grid_->centre(j);
        b.strain_low = grid_->lower_edge(j);
        b.strain_high = grid_->upper_edge(j);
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
          const double var = std::max(
              0.0, (curve->pooled_sum2[j] - cnt * pooled_mean * pooled_mean) / (cnt - 1.0));
          b.standard_error = std::sqrt(var / cnt);
        } else {
          b.standard_error = kNaN;
        }
        out.bins.push_back(b);
      }
      result_.curves.push_back(std::move(out));
    }
  }

  const calibration::CalibratedTrace& trace_;
  const ReversalOptions& options_;
  TimeAxis t_;
  std::span<const double> strain_, stress_;
  bool measured_ = true;
  ReversalResult result_;
  std::optional<LogStrainGrid> grid_;
  double max_leg_strain_ = 0.0;
  std::size_t longest_leg_ = 0;
  std::vector<LegPass> passes_;
  std::vector<bool> used_;
  double worst_rate_mismatch_ = 0.0;
  std::size_t worst_rate_leg_ = 0;
  bool rate_window_capped_ = false;
  OffsetModel offset_;
  bool subtract_ = false;
  std::vector<std::vector<double>> bin_means_;
  std::size_t used_count_ = 0;
};

}  // namespace

Expected<ReversalResult> analyze_reversals(const calibration::CalibratedTrace& trace,
                                           const ReversalOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  SHEARREV_RETURN_IF_ERROR(check_trace(trace));
  return ReadOff(trace, options).run();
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
