#include "reversal/local_fits.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "reversal/local_rate.hpp"
#include "signal/statistics.hpp"

namespace shearrev::reversal::detail {

double sum_k2(std::size_t k) {  // sum_{j=-k..k} j^2
  const double d = static_cast<double>(k);
  return d * (d + 1.0) * (2.0 * d + 1.0) / 3.0;
}

double effective_strain_noise(TimeAxis t, std::span<const double> x, const signal::Leg& leg,
                              double dt, std::size_t half_width) {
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

std::size_t min_half_width(double min_width_s, double dt) {
  return std::max<std::size_t>(2, static_cast<std::size_t>(std::llround(0.5 * min_width_s / dt)));
}

std::size_t rate_half_width(const RateWindow& o, double dt, double noise, double rate,
                            bool* capped) {
  const auto from_time = [dt](double width) {
    return std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(0.5 * width / dt)));
  };
  const std::size_t lo = min_half_width(o.min_width_s, dt);
  const std::size_t hi = std::max(lo, from_time(o.max_width_s));
  const double q = noise / (dt * o.noise_target * std::abs(rate));
  const double needed = q * q;  // m (m+1) (2m+1) / 3 must reach this
  std::size_t m = lo;
  if (sum_k2(m) < needed) {
    m = std::max(m, static_cast<std::size_t>(std::cbrt(1.5 * needed)));
    while (m < hi && sum_k2(m) < needed) ++m;
  }
  *capped = m >= hi && sum_k2(hi) < needed;
  return std::min(m, hi);
}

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

Quadratic fit_quadratic(TimeAxis t, std::span<const double> x, std::size_t a, std::size_t b,
                        std::size_t centre) {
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

double smoothed_strain(TimeAxis t, std::span<const double> x, std::size_t i, std::size_t m) {
  if (m == 0) return x[i];
  const std::size_t a = i > m ? i - m : 0;
  const std::size_t b = std::min(t.size(), i + m + 1);
  const Quadratic q = fit_quadratic(t, x, a, b, i);
  return q.valid ? q.at(t[i]) : x[i];
}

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

Apex find_apex(TimeAxis t, std::span<const double> x, const signal::Leg& before,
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

double smoothed_strain_scatter(TimeAxis t, std::span<const double> x, const signal::Leg& leg,
                               std::size_t m) {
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

}  // namespace shearrev::reversal::detail
