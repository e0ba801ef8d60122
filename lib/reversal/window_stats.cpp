#include "reversal/window_stats.hpp"

#include <algorithm>
#include <cmath>

#include "signal/statistics.hpp"

namespace shearrev::reversal::detail {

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

void prepend(WindowSamples& w, const SampleTerms& s) {
  w.value.insert(w.value.begin(), s.value);
  w.raw.insert(w.raw.begin(), s.raw);
  w.gamma.insert(w.gamma.begin(), s.gamma);
  w.time.insert(w.time.begin(), s.time);
  w.half_before.insert(w.half_before.begin(), s.half_before);
  w.half_after.insert(w.half_after.begin(), s.half_after);
  w.rate.insert(w.rate.begin(), s.rate);
  w.stress.insert(w.stress.begin(), s.stress);
  w.eta.insert(w.eta.begin(), s.eta);
  w.lag_term.insert(w.lag_term.begin(), s.lag_term);
  w.index.insert(w.index.begin(), s.index);
}

SampleTerms terms_at(const WindowSamples& w, std::size_t k) {
  SampleTerms s;
  s.index = w.index[k];
  s.value = w.value[k];
  s.raw = w.raw[k];
  s.gamma = w.gamma[k];
  s.time = w.time[k];
  s.half_before = w.half_before[k];
  s.half_after = w.half_after[k];
  s.rate = w.rate[k];
  s.stress = w.stress[k];
  s.eta = w.eta[k];
  s.lag_term = w.lag_term[k];
  return s;
}

SampleTerms lerp(const SampleTerms& a, const SampleTerms& b, double f) {
  auto mix = [f](double x, double y) { return x + f * (y - x); };
  SampleTerms s;
  s.index = a.index;
  s.value = mix(a.value, b.value);
  s.raw = mix(a.raw, b.raw);
  s.gamma = mix(a.gamma, b.gamma);
  s.time = mix(a.time, b.time);
  s.rate = mix(a.rate, b.rate);
  s.stress = mix(a.stress, b.stress);
  s.eta = mix(a.eta, b.eta);
  s.lag_term = mix(a.lag_term, b.lag_term);
  return s;
}

double edge_fraction(double inner, double outer, double edge) {
  const double gap = outer - inner;
  const double to_edge = edge - inner;
  if (!(gap != 0.0) || !(to_edge / gap > 0.0)) return 0.0;
  return std::min(1.0, to_edge / gap);
}

void window_weights(const WindowSamples& w, bool measured, std::vector<double>& weights) {
  const std::size_t n = w.size();
  weights.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double dt = n == 1 ? w.half_before[0] + w.half_after[0]
                             : 0.5 * (w.time[std::min(i + 1, n - 1)] - w.time[i > 0 ? i - 1 : 0]);
    weights[i] = measured ? dt : dt * w.rate[i];
  }
}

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

void modelled_noise(const WindowStats& steady, WindowStats& s) {
  if (s.n == 0 || !(s.sum_w > 0.0)) return;
  const double inefficiency =
      steady.naive_stderr > 0.0 ? std::max(1.0, steady.standard_error / steady.naive_stderr) : 1.0;
  s.naive_stderr = steady.sample_sigma * std::sqrt(s.sum_w2) / s.sum_w * std::abs(s.scale);
  s.standard_error = s.naive_stderr * inefficiency;
  s.sample_sigma = steady.sample_sigma;
}

}  // namespace shearrev::reversal::detail
