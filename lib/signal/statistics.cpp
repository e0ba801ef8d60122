#include "signal/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace shearrev::signal {

namespace {

// The bodies of mean and fit_line over any indexable x (a span, or a uniform time axis' at(i)
// wrapped below), so each kind's loop is compiled without a branch and sums in the same order.
template <class X>
double mean_impl(const X& x, std::size_t n) {
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  double s = 0.0;
  for (std::size_t i = 0; i < n; ++i) s += x[i];
  return s / static_cast<double>(n);
}

template <class X>
LinearFit fit_line_impl(const X& x, std::size_t nx, std::span<const double> y) {
  LinearFit fit;
  const std::size_t n = std::min(nx, y.size());
  fit.n = n;
  if (n < 2) return fit;
  // mean(x) and mean(y) in one loop: two independent sums, each in mean()'s order (the same
  // bits), at the cost of one dependent chain of additions instead of two.
  double sx = 0.0, sy = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    sx += x[i];
    sy += y[i];
  }
  const double xm = sx / static_cast<double>(n);
  const double ym = sy / static_cast<double>(n);
  fit.x_mean = xm;
  fit.y_mean = ym;
  double sxx = 0.0, sxy = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = x[i] - xm;
    sxx += dx * dx;
    sxy += dx * (y[i] - ym);
  }
  if (!(sxx > 0.0)) return fit;
  fit.slope = sxy / sxx;
  fit.intercept = ym - fit.slope * xm;
  double ssr = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = y[i] - (fit.intercept + fit.slope * x[i]);
    ssr += r * r;
  }
  const double dof = n > 2 ? static_cast<double>(n - 2) : 1.0;
  const double s2 = ssr / dof;
  fit.residual_rms = std::sqrt(s2);
  fit.slope_stderr = std::sqrt(s2 / sxx);
  fit.intercept_stderr = std::sqrt(s2 * (1.0 / static_cast<double>(n) + xm * xm / sxx));
  fit.valid = true;
  return fit;
}

// at(i) of TimeAxis::visit as something indexable.
template <class At>
struct Indexed {
  At at;
  double operator[](std::size_t i) const { return at(i); }
};
template <class At>
Indexed(At) -> Indexed<At>;

}  // namespace

double mean(std::span<const double> x) { return mean_impl(x, x.size()); }

LinearFit fit_line(std::span<const double> x, std::span<const double> y) {
  return fit_line_impl(x, x.size(), y);
}

double mean_of_times(const TimeAxis& t) {
  return t.visit([&](auto at) { return mean_impl(Indexed{at}, t.size()); });
}

LinearFit fit_line_of_times(const TimeAxis& t, std::span<const double> y) {
  return t.visit([&](auto at) { return fit_line_impl(Indexed{at}, t.size(), y); });
}

BlockAverage block_average(std::span<const double> x, std::size_t min_blocks) {
  BlockAverage out;
  out.n = x.size();
  if (x.empty()) {
    out.mean = std::numeric_limits<double>::quiet_NaN();
    out.standard_error = std::numeric_limits<double>::quiet_NaN();
    out.naive_stderr = out.standard_error;
    return out;
  }
  out.mean = mean(x);
  if (x.size() < 2) {
    out.standard_error = std::numeric_limits<double>::infinity();
    out.naive_stderr = out.standard_error;
    return out;
  }
  // Level 0 uses the samples themselves; each level halves the series by pair averaging.
  std::vector<double> level(x.begin(), x.end());
  double best = 0.0;
  std::size_t best_block = 1;
  std::size_t block = 1;
  bool first = true;
  min_blocks = std::max<std::size_t>(min_blocks, 2);
  while (level.size() >= min_blocks || first) {
    const std::size_t m = level.size();
    double var = 0.0;
    for (double v : level) var += (v - out.mean) * (v - out.mean);
    var /= static_cast<double>(m - 1);
    const double se = std::sqrt(var / static_cast<double>(m));
    if (first) {
      out.naive_stderr = se;
      first = false;
    }
    if (se > best) {
      best = se;
      best_block = block;
    }
    if (m < 2 * min_blocks) break;
    const std::size_t half = m / 2;
    for (std::size_t i = 0; i < half; ++i) level[i] = 0.5 * (level[2 * i] + level[2 * i + 1]);
    level.resize(half);
    block *= 2;
  }
  out.standard_error = best;
  out.block_size = best_block;
  return out;
}

BlockAverage weighted_block_average(std::span<const double> x, std::span<const double> w,
                                    std::size_t min_blocks) {
  BlockAverage out;
  const std::size_t n = std::min(x.size(), w.size());
  out.n = n;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double total = 0.0, weighted = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    total += w[i];
    weighted += w[i] * x[i];
  }
  if (n == 0 || !(total > 0.0)) {
    out.mean = kNaN;
    out.standard_error = kNaN;
    out.naive_stderr = kNaN;
    return out;
  }
  out.mean = weighted / total;
  if (n < 2) {
    out.standard_error = std::numeric_limits<double>::infinity();
    out.naive_stderr = out.standard_error;
    return out;
  }
  std::vector<double> weight(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(n));
  std::vector<double> value(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(n));
  double best = 0.0;
  std::size_t best_block = 1, block = 1;
  bool first = true;
  min_blocks = std::max<std::size_t>(min_blocks, 2);
  while (value.size() >= min_blocks || first) {
    const std::size_t m = value.size();
    double sum = 0.0;
    for (std::size_t b = 0; b < m; ++b) {
      const double d = value[b] - out.mean;
      sum += weight[b] * weight[b] * d * d;
    }
    const double se =
        std::sqrt(static_cast<double>(m) / static_cast<double>(m - 1) * sum / (total * total));
    if (first) {
      out.naive_stderr = se;
      first = false;
    }
    if (se > best) {
      best = se;
      best_block = block;
    }
    if (m < 2 * min_blocks) break;
    // Pair-merge; an odd last block is dropped, as in block_average (its weight leaves the
    // level's total, which is recomputed).
    const std::size_t half = m / 2;
    total = 0.0;
    for (std::size_t b = 0; b < half; ++b) {
      const double wa = weight[2 * b], wb = weight[2 * b + 1];
      const double ws = wa + wb;
      value[b] = ws > 0.0 ? (wa * value[2 * b] + wb * value[2 * b + 1]) / ws
                          : 0.5 * (value[2 * b] + value[2 * b + 1]);
      weight[b] = ws;
      total += ws;
    }
    value.resize(half);
    weight.resize(half);
    block *= 2;
    if (!(total > 0.0)) break;
  }
  out.standard_error = best;
  out.block_size = best_block;
  return out;
}

// The arithmetic of both fixed-block averages is the simulator's since its first summary.json
// (lib/sim's former block_average): the same operations in the same order, so the numbers of a
// fixed-seed `shearrev simulate` run are unchanged bit for bit.
BlockAverage fixed_block_average(std::span<const double> x, std::size_t blocks) {
  BlockAverage out;
  const std::size_t n = x.size();
  out.n = n;
  if (n == 0) return out;
  double sum = 0.0;
  for (double v : x) sum += v;
  out.mean = sum / static_cast<double>(n);
  const std::size_t nb = std::min(blocks, n);
  out.block_size = nb > 0 ? n / nb : n;
  if (n >= 2) {
    double ss = 0.0;
    for (double v : x) ss += (v - out.mean) * (v - out.mean);
    out.naive_stderr = std::sqrt(ss / static_cast<double>(n - 1) / static_cast<double>(n));
  }
  if (nb < 2) return out;
  std::vector<double> means(nb, 0.0);
  for (std::size_t b = 0; b < nb; ++b) {
    const std::size_t lo = b * n / nb;
    const std::size_t hi = (b + 1) * n / nb;
    double s = 0.0;
    for (std::size_t k = lo; k < hi; ++k) s += x[k];
    means[b] = s / static_cast<double>(hi - lo);
  }
  double m = 0.0;
  for (double v : means) m += v;
  m /= static_cast<double>(nb);
  double var = 0.0;
  for (double v : means) var += (v - m) * (v - m);
  var /= static_cast<double>(nb - 1);
  out.standard_error = std::sqrt(var / static_cast<double>(nb));
  return out;
}

BlockAverage weighted_fixed_block_average(std::span<const double> x, std::span<const double> w,
                                          std::size_t blocks) {
  BlockAverage out;
  const std::size_t n = x.size();
  if (n == 0 || w.size() != n) return out;
  out.n = n;
  double total = 0.0;
  double sum = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    total += w[k];
    sum += w[k] * x[k];
  }
  if (!(total > 0.0)) return out;
  out.mean = sum / total;
  const std::size_t nb = std::min(blocks, n);
  out.block_size = nb > 0 ? n / nb : n;
  if (n >= 2) {
    // Every sample its own block: the weighted standard error of weighted_block_average's level 0.
    double ss = 0.0;
    for (std::size_t k = 0; k < n; ++k) ss += w[k] * w[k] * (x[k] - out.mean) * (x[k] - out.mean);
    out.naive_stderr =
        std::sqrt(static_cast<double>(n) / static_cast<double>(n - 1) * ss / (total * total));
  }
  if (nb < 2) return out;
  // Each sample goes to the block that holds the midpoint of its weight interval.
  std::vector<double> block_sum(nb, 0.0);
  std::vector<double> block_weight(nb, 0.0);
  double cumulative = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double mid = cumulative + 0.5 * w[k];
    cumulative += w[k];
    const auto b = std::min<std::size_t>(
        static_cast<std::size_t>(mid / total * static_cast<double>(nb)), nb - 1);
    block_sum[b] += w[k] * x[k];
    block_weight[b] += w[k];
  }
  std::vector<double> means;
  for (std::size_t b = 0; b < nb; ++b) {
    if (block_weight[b] > 0.0) means.push_back(block_sum[b] / block_weight[b]);
  }
  if (means.size() < 2) return out;
  double m = 0.0;
  for (double v : means) m += v;
  m /= static_cast<double>(means.size());
  double var = 0.0;
  for (double v : means) var += (v - m) * (v - m);
  var /= static_cast<double>(means.size() - 1);
  out.standard_error = std::sqrt(var / static_cast<double>(means.size()));
  return out;
}

}  // namespace shearrev::signal
