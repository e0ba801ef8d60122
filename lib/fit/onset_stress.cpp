#include "fit/onset_stress.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <random>
#include <vector>

#include "flow/collapse.hpp"

namespace shearrev::fit {

namespace {
/// Local-line slopes and smoothed values.
void local_lines(const std::vector<double>& x, const std::vector<double>& y, std::size_t h,
                 std::vector<double>& slope, std::vector<double>& smooth) {
  const std::size_t n = x.size();
  slope.assign(n, 0.0);
  smooth.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i >= h ? i - h : 0;
    const std::size_t b = std::min(n - 1, i + h);
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double m = static_cast<double>(b - a + 1);
    for (std::size_t k = a; k <= b; ++k) {
      sx += x[k];
      sy += y[k];
      sxx += x[k] * x[k];
      sxy += x[k] * y[k];
    }
    const double det = m * sxx - sx * sx;
    slope[i] = det > 0.0 ? (m * sxy - sx * sy) / det : 0.0;
    smooth[i] = sy / m + slope[i] * (x[i] - sx / m);
  }
}

/// ln sigma of the first upward crossing, or nullopt; `bracket` gets the lower index.
std::optional<double> crossing(const std::vector<double>& x, const std::vector<double>& slope,
                               double thr, std::size_t& bracket) {
  if (slope.empty() || slope[0] > thr) return std::nullopt;
  for (std::size_t i = 1; i < slope.size(); ++i) {
    if (slope[i - 1] <= thr && slope[i] > thr) {
      bracket = i - 1;
      const double t = (thr - slope[i - 1]) / (slope[i] - slope[i - 1]);
      return x[i - 1] + t * (x[i] - x[i - 1]);
    }
  }
  return std::nullopt;
}
}  // namespace

Status OnsetStressOptions::validate() const {
  if (!std::isfinite(slope_threshold)) {
    return make_error(ErrorCode::kInvalidArgument, "onset options: slope_threshold must be finite");
  }
  if (half_width < 1) {
    return make_error(ErrorCode::kInvalidArgument, "onset options: half_width = 0 must be >= 1");
  }
  return Status::ok();
}

Expected<OnsetStress> onset_stress(const flow::RelativeViscosityCurve& curve,
                                   const OnsetStressOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < curve.size(); ++i) {
    if (curve.usable(i) && curve.stress_Pa[i] > 0.0 && curve.relative_viscosity[i] > 0.0)
      idx.push_back(i);
  }
  if (idx.size() < 2 * options.half_width + 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "onset stress: curve '{}' has {} usable points (need {})", curve.label,
                      idx.size(), 2 * options.half_width + 1);
  }
  std::sort(idx.begin(), idx.end(),
            [&](std::size_t a, std::size_t b) { return curve.stress_Pa[a] < curve.stress_Pa[b]; });
  std::vector<double> x, y, se;
  bool all_se = true;
  for (std::size_t i : idx) {
    x.push_back(std::log(curve.stress_Pa[i]));
    y.push_back(std::log(curve.relative_viscosity[i]));
    const double s = curve.relative_viscosity_stderr[i] / curve.relative_viscosity[i];
    se.push_back(s);
    all_se = all_se && std::isfinite(s) && s > 0.0;
  }
  if (!all_se) {
    flow::LogCurve lc;
    for (std::size_t k = 0; k < x.size(); ++k) {
      lc.log10_x.push_back(x[k] / std::log(10.0));
      lc.log10_y.push_back(y[k] / std::log(10.0));
    }
    const double noise =
        flow::estimate_log10_noise(std::span<const flow::LogCurve>(&lc, 1)) * std::log(10.0);
    std::fill(se.begin(), se.end(), noise);
  }
  std::vector<double> slope, smooth;
  local_lines(x, y, options.half_width, slope, smooth);
  OnsetStress out;
  out.minimum_viscosity_stress_Pa = std::exp(
      x[static_cast<std::size_t>(std::min_element(smooth.begin(), smooth.end()) - smooth.begin())]);
  std::size_t bracket = 0;
  const auto c = crossing(x, slope, options.slope_threshold, bracket);
  if (!c) {
    out.note = slope[0] > options.slope_threshold
                   ? fmt::format(
                         "the slope exceeds {} already at the lowest stress: onset at or "
                         "below {:.4g} Pa",
                         options.slope_threshold, std::exp(x.front()))
                   : fmt::format("the slope never exceeds {} (no thickening in the data)",
                                 options.slope_threshold);
    return out;
  }
  out.found = true;
  out.onset_stress_Pa = std::exp(*c);
  const double disc = (x[bracket + 1] - x[bracket]) / std::sqrt(12.0);
  double boot_var = 0.0;
  if (options.n_bootstrap > 0) {
    std::mt19937_64 rng(options.seed);
    std::normal_distribution<double> normal(0.0, 1.0);
    std::vector<double> yb(y.size()), sb, mb, found;
    for (std::size_t r = 0; r < options.n_bootstrap; ++r) {
      for (std::size_t k = 0; k < y.size(); ++k) yb[k] = smooth[k] + se[k] * normal(rng);
      local_lines(x, yb, options.half_width, sb, mb);
      std::size_t br = 0;
      if (auto cb = crossing(x, sb, options.slope_threshold, br)) found.push_back(*cb);
    }
    out.bootstrap_found_fraction = static_cast<double>(found.size()) / options.n_bootstrap;
    if (found.size() >= 2) {
      const double mean = std::accumulate(found.begin(), found.end(), 0.0) / found.size();
      for (double f : found) boot_var += (f - mean) * (f - mean);
      boot_var /= static_cast<double>(found.size() - 1);
    }
    if (out.bootstrap_found_fraction < 0.5) {
      out.note = fmt::format(
          "onset poorly determined: only {:.0f} % of bootstrap replicas cross "
          "the threshold",
          100.0 * out.bootstrap_found_fraction);
    }
  }
  out.ln_onset_stderr = std::sqrt(boot_var + disc * disc);
  out.onset_stress_Pa_stderr = out.onset_stress_Pa * out.ln_onset_stderr;
  return out;
}

}  // namespace shearrev::fit
