#pragma once
/// Strain-weighted window means of the reversal read-off and their statistical errors (detail:
/// not an API of its own; see analysis.hpp for the contract).
#include <cstddef>
#include <limits>
#include <vector>

namespace shearrev::reversal::detail {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Samples of one window: `value` enters the mean, `raw` (the same without the lag correction)
/// the noise estimate. Each sample keeps the two half-intervals of time to its neighbours, so the
/// window mean is a trapezoid over the window's own samples (the first and last keep only their
/// inner half-interval) whatever the sample spacing.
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

/// What a sample contributes (computed once per valid sample).
struct SampleTerms {
  std::size_t index = 0;
  double value = 0.0, raw = 0.0, gamma = 0.0, time = 0.0;
  double half_before = 0.0, half_after = 0.0;  // [s]
  double rate = 0.0, stress = 0.0, eta = 0.0;
  double lag_term = 0.0;  // tau dsigma/dt in eta units: what the lag correction added to eta
  [[nodiscard]] double dt() const { return half_before + half_after; }
};
void add(WindowSamples& w, const SampleTerms& s);
/// `s` as the window's new first sample (O(window); once per window).
void prepend(WindowSamples& w, const SampleTerms& s);
/// Sample k of the window, as the terms it was added with.
[[nodiscard]] SampleTerms terms_at(const WindowSamples& w, std::size_t k);
/// The point a fraction f of the way from `a` to `b`: every term interpolated linearly, the
/// index (and so the local fits) kept from `a`, no half-intervals of its own.
[[nodiscard]] SampleTerms lerp(const SampleTerms& a, const SampleTerms& b, double f);
/// How far (0..1) from the inner sample at strain `inner` towards the outer one at `outer` the
/// window edge `edge` lies; 0 when the inner sample is on or beyond the edge or the two do not
/// bracket it in order.
[[nodiscard]] double edge_fraction(double inner, double outer, double edge);

/// A window's mean and statistical error, in eta units. In measured mode the stored values are
/// sign sigma / eta0 and each sample weighs its time interval dt; the mean is scaled by
/// T / (strain span of the window), so eta = integral sigma dt / (eta0 integral dgamma), the
/// mean over strain. In nominal mode the values are already eta, each sample weighs its strain
/// interval rate dt, and the scale is 1.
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

/// The weights of a window's samples, into `weights`: the trapezoid rule over the window's own
/// samples, each weighing half the time to its neighbours in the window (so a masked sample
/// inside it is bridged, not dropped from the integral), the first and last only their inner
/// half-interval; a lone sample its own interval. Nominal mode: times the sample's rate.
void window_weights(const WindowSamples& w, bool measured, std::vector<double>& weights);

/// Mean and its scale, weights and the time-averaged rate and stress of a window (its weights
/// are left in `weights`). `strain_span` (measured mode): the strain travelled from the
/// window's first to its last sample.
[[nodiscard]] WindowStats window_mean(const WindowSamples& w, bool measured, double strain_span,
                                      std::vector<double>& weights);

/// The steady window measures the instrument noise: block averaging of its raw (uncorrected)
/// values, where the signal is flat and the rate is at nominal. `weights` from window_mean.
void steady_noise(const WindowSamples& w, const std::vector<double>& weights,
                  std::size_t min_blocks, WindowStats& s);

/// A short window's statistical error from the steady window's noise: the weighted mean of
/// samples with per-sample scatter sigma has error sigma sqrt(sum w^2) / sum w for white noise,
/// times the statistical inefficiency of the same instrument noise measured on the steady
/// window. Its own scatter is no measure of noise: right after a reversal the raw stress still
/// follows the motor's ramp and the contact recovery, and the measured-rate normalisation
/// carries rate noise that cancels exactly in the strain-weighted mean.
void modelled_noise(const WindowStats& steady, WindowStats& s);

}  // namespace shearrev::reversal::detail
