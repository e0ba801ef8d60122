#include "flow/collapse.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace shearrev::flow {

namespace {
constexpr double kLn10 = 2.302585092994046;

Status validate_log_curve(const LogCurve& c) {
  const std::size_t n = c.log10_x.size();
  if (c.log10_y.size() != n || c.log10_y_stderr.size() != n) {
    return make_error(ErrorCode::kInvalidArgument, "curve '{}': x, y, dy lengths {}, {}, {} differ",
                      c.label, n, c.log10_y.size(), c.log10_y_stderr.size());
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(c.log10_x[i]) || !std::isfinite(c.log10_y[i]) ||
        !(std::isfinite(c.log10_y_stderr[i]) && c.log10_y_stderr[i] > 0.0)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "curve '{}': point {} has x = {}, y = {}, dy = {} (need finite, dy > 0)",
                        c.label, i, c.log10_x[i], c.log10_y[i], c.log10_y_stderr[i]);
    }
    if (i > 0 && !(c.log10_x[i] > c.log10_x[i - 1])) {
      return make_error(ErrorCode::kInvalidArgument, "curve '{}': x not increasing at point {}",
                        c.label, i);
    }
  }
  return Status::ok();
}
}  // namespace

Expected<CollapseQuality> houdayer_hartmann_quality(std::span<const LogCurve> curves) {
  for (const auto& c : curves) SHEARREV_RETURN_IF_ERROR(validate_log_curve(c));
  CollapseQuality q;
  q.per_curve_S.resize(curves.size());
  double sum_over_curves = 0.0;
  for (std::size_t i = 0; i < curves.size(); ++i) {
    const LogCurve& ci = curves[i];
    double sum = 0.0;
    std::size_t count = 0;
    for (std::size_t p = 0; p < ci.log10_x.size(); ++p) {
      const double x = ci.log10_x[p];
      // Weighted sums over the bracketing points of every other curve.
      double k = 0.0, kx = 0.0, kxx = 0.0, ky = 0.0, kxy = 0.0;
      std::size_t n_used = 0;
      for (std::size_t j = 0; j < curves.size(); ++j) {
        if (j == i) continue;
        const auto& xs = curves[j].log10_x;
        if (xs.size() < 2 || x < xs.front() || x > xs.back()) continue;
        auto it = std::upper_bound(xs.begin(), xs.end(), x);
        std::size_t hi = static_cast<std::size_t>(it - xs.begin());
        if (hi == xs.size()) hi = xs.size() - 1;
        const std::size_t lo = hi - 1;
        for (std::size_t m : {lo, hi}) {
          const double w = 1.0 / (curves[j].log10_y_stderr[m] * curves[j].log10_y_stderr[m]);
          const double xm = curves[j].log10_x[m];
          const double ym = curves[j].log10_y[m];
          k += w;
          kx += w * xm;
          kxx += w * xm * xm;
          ky += w * ym;
          kxy += w * xm * ym;
        }
        ++n_used;
      }
      if (n_used == 0) continue;
      const double delta = k * kxx - kx * kx;
      if (!(delta > 0.0)) continue;  // cannot happen with strictly increasing x; kept safe
      const double y_master = (kxx * ky - kx * kxy) / delta + x * (k * kxy - kx * ky) / delta;
      const double var_master = std::max(0.0, (kxx - 2.0 * x * kx + x * x * k) / delta);
      const double dy = ci.log10_y_stderr[p];
      const double r = ci.log10_y[p] - y_master;
      sum += r * r / (dy * dy + var_master);
      ++count;
    }
    if (count > 0) {
      q.per_curve_S[i] = sum / static_cast<double>(count);
      sum_over_curves += *q.per_curve_S[i];
      ++q.n_curves_compared;
      q.n_points_compared += count;
    }
  }
  if (q.n_curves_compared == 0) {
    q.note = curves.size() < 2 ? "fewer than two curves: nothing to compare"
                               : "no point of any curve lies within another curve's x range";
  } else {
    q.S = sum_over_curves / static_cast<double>(q.n_curves_compared);
  }
  return q;
}

double estimate_log10_noise(std::span<const LogCurve> curves) {
  std::vector<double> scaled;
  for (const auto& c : curves) {
    for (std::size_t i = 1; i + 1 < c.log10_x.size(); ++i) {
      const double x0 = c.log10_x[i - 1], x1 = c.log10_x[i], x2 = c.log10_x[i + 1];
      const double w2 = (x1 - x0) / (x2 - x0);
      const double w0 = 1.0 - w2;
      const double r = c.log10_y[i] - (w0 * c.log10_y[i - 1] + w2 * c.log10_y[i + 1]);
      scaled.push_back(std::abs(r) / std::sqrt(1.0 + w0 * w0 + w2 * w2));
    }
  }
  if (scaled.empty()) return 0.0;
  auto mid = scaled.begin() + static_cast<std::ptrdiff_t>(scaled.size() / 2);
  std::nth_element(scaled.begin(), mid, scaled.end());
  return 1.4826 * *mid;  // MAD of a zero-mean normal -> sigma
}

Expected<LogCurve> make_log_curve(std::string label, std::span<const double> x,
                                  std::span<const double> y,
                                  std::span<const double> y_relative_stderr) {
  if (x.size() != y.size() ||
      (!y_relative_stderr.empty() && y_relative_stderr.size() != x.size())) {
    return make_error(ErrorCode::kInvalidArgument, "curve '{}': {} x, {} y, {} stderr values",
                      label, x.size(), y.size(), y_relative_stderr.size());
  }
  std::vector<std::size_t> order(x.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!(std::isfinite(x[i]) && x[i] > 0.0 && std::isfinite(y[i]) && y[i] > 0.0)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "curve '{}': point {} has x = {}, y = {}: non-positive or non-finite "
                        "values handed to a log-log fit",
                        label, i, x[i], y[i]);
    }
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return x[a] < x[b]; });
  LogCurve c;
  c.label = std::move(label);
  for (std::size_t k = 0; k < order.size();) {
    std::size_t e = k;
    double sy = 0.0, sd = 0.0;
    std::size_t nd = 0;
    while (e < order.size() && x[order[e]] == x[order[k]]) {
      sy += std::log10(y[order[e]]);
      if (!y_relative_stderr.empty() && std::isfinite(y_relative_stderr[order[e]]) &&
          y_relative_stderr[order[e]] > 0.0) {
        sd += y_relative_stderr[order[e]] / kLn10;
        ++nd;
      }
      ++e;
    }
    const double m = static_cast<double>(e - k);
    c.log10_x.push_back(std::log10(x[order[k]]));
    c.log10_y.push_back(sy / m);
    // NaN marks "unknown"; callers fill it in before using the curve for S.
    c.log10_y_stderr.push_back(nd == e - k ? sd / m / std::sqrt(m) : kNaN);
    k = e;
  }
  return c;
}

Status PhysicsCollapseOptions::validate() const {
  if (!(std::isfinite(log10_uncertainty) && log10_uncertainty >= 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "collapse options: log10_uncertainty = {} must be finite and >= 0",
                      log10_uncertainty);
  }
  return Status::ok();
}

namespace detail {
/// Fills unknown dy with `fallback`, or with the option when it is set.
void fill_uncertainty(std::vector<LogCurve>& curves, double forced, double fallback) {
  for (auto& c : curves) {
    for (double& d : c.log10_y_stderr) {
      if (forced > 0.0) {
        d = forced;
      } else if (!(std::isfinite(d) && d > 0.0)) {
        d = fallback;
      }
    }
  }
}
}  // namespace detail

Expected<PhysicsCollapse> collapse_relative_viscosity(
    std::span<const RelativeViscosityCurve> curves, const PhysicsCollapseOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  PhysicsCollapse out;
  for (const auto& c : curves) {
    std::vector<double> x, y, d;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (!c.usable(i)) continue;
      x.push_back(c.stress_Pa[i]);
      y.push_back(c.relative_viscosity[i]);
      d.push_back(c.relative_viscosity_stderr[i] / c.relative_viscosity[i]);
    }
    if (c.usable_count() < c.size()) {
      out.warnings.push_back(fmt::format("curve '{}': {} of {} points flagged and left out",
                                         c.label, c.size() - c.usable_count(), c.size()));
    }
    if (x.size() < 2) {
      out.warnings.push_back(
          fmt::format("curve '{}': fewer than 2 usable points, left out of the collapse", c.label));
      continue;
    }
    SHEARREV_ASSIGN_OR_RETURN(LogCurve lc, make_log_curve(c.label, x, y, d));
    out.curves.push_back(std::move(lc));
  }
  if (out.curves.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "physics-driven collapse: no curve has 2 usable points ({} curves given)",
                      curves.size());
  }
  double noise = options.log10_uncertainty;
  if (noise == 0.0) {
    noise = estimate_log10_noise(out.curves);
    if (!(noise > 0.0)) noise = 0.01;
  }
  out.log10_noise = noise;
  detail::fill_uncertainty(out.curves, options.log10_uncertainty, noise);
  SHEARREV_ASSIGN_OR_RETURN(out.quality, houdayer_hartmann_quality(out.curves));
  return out;
}

}  // namespace shearrev::flow
