#include "reversal/offset_model.hpp"

#include <algorithm>

#include "signal/statistics.hpp"

namespace shearrev::reversal::detail {
namespace {

// Mean and standard error of the mean of independent values (NaN error for fewer than two).
struct Spread {
  double mean = std::numeric_limits<double>::quiet_NaN();
  double standard_error = std::numeric_limits<double>::quiet_NaN();
};
Spread spread_of(std::span<const double> v) {
  Spread s;
  if (v.empty()) return s;
  s.mean = signal::mean(v);
  if (v.size() < 2) return s;
  double ss = 0.0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.standard_error =
      std::sqrt(ss / static_cast<double>(v.size() - 1) / static_cast<double>(v.size()));
  return s;
}

}  // namespace

OffsetModel fit_offset(std::span<const LegSteady> legs, double rate_tolerance, bool apply) {
  OffsetModel m;
  m.leg_variance.assign(legs.size(), 0.0);
  std::vector<double> half_sums;
  // The start-up from rest builds its structure from scratch and need not end as steady as a
  // leg after a reversal: it pairs only when there is no other pair.
  const std::size_t first = legs.size() > 2 ? 1 : 0;
  for (std::size_t k = first; k + 1 < legs.size(); ++k) {
    if (!legs[k].usable || !legs[k + 1].usable) continue;
    if (legs[k].rate * legs[k + 1].rate >= 0.0) continue;
    // Antisymmetry holds between legs at the same rate only.
    const double ra = std::abs(legs[k].rate), rb = std::abs(legs[k + 1].rate);
    if (std::max(ra, rb) > (1.0 + rate_tolerance) * std::min(ra, rb)) continue;
    const LegSteady& a = legs[k];
    const LegSteady& b = legs[k + 1];
    if (!std::isfinite(a.stress_Pa) || !std::isfinite(b.stress_Pa)) continue;
    half_sums.push_back(0.5 * (a.stress_Pa + b.stress_Pa));
    m.pair_time.push_back(0.5 * (a.time_s + b.time_s));
    m.pair_first_leg.push_back(k);
    for (std::size_t j : {k, k + 1}) {
      const double se = legs[j].stress_stderr_Pa;
      m.leg_variance[j] = std::isfinite(se) ? se * se : 0.0;
    }
  }
  if (half_sums.empty()) return m;
  const Spread spread = spread_of(half_sums);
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

}  // namespace shearrev::reversal::detail
