#pragma once
/// Local fits of sampled signals used by the reversal read-off (detail: not an API of its own):
/// window sizes from the noise, the noise the fits see, centred quadratics and the strain apex.
#include <cstddef>
#include <span>

#include "signal/legs.hpp"

namespace shearrev::reversal::detail {

/// sum_{j=-k..k} j^2 = k (k+1) (2k+1) / 3: the spread of a centred line fit's abscissae.
[[nodiscard]] double sum_k2(std::size_t k);

/// How wide the local-rate fit may be: at least min_width_s, at most max_width_s [s], and wide
/// enough that its slope noise is below noise_target of the nominal rate (ReversalOptions'
/// rate_window_s, max_rate_window_s, rate_noise_target).
struct RateWindow {
  double min_width_s = 1e-3;
  double max_width_s = 0.05;
  double noise_target = 0.01;
};
/// The narrowest half-width (samples, >= 2) of a fit min_width_s wide at interval dt [s].
[[nodiscard]] std::size_t min_half_width(double min_width_s, double dt);
/// Half-width (samples) of the local-rate fit: at least min_width_s wide, wide enough that the
/// slope noise sigma_x / sqrt(sum (t - tbar)^2) = sigma_x / (dt sqrt(m (m+1) (2m+1) / 3)) is
/// below noise_target |rate|, and at most max_width_s wide (`*capped` then says so).
[[nodiscard]] std::size_t rate_half_width(const RateWindow& window, double dt, double noise,
                                          double rate, bool* capped);
/// Half-width (samples) of the stress-derivative fit of the lag correction: the narrowest
/// centred line fit for which the correction tau * slope adds at most the stress noise itself,
/// tau / (dt sqrt(sum j^2)) <= 1 (white noise; a wider fit would only blur the reversal).
[[nodiscard]] std::size_t lag_half_width(double tau, double dt);

/// The strain noise that the local-rate estimator sees, measured rather than modelled: the
/// standard deviation of the local slope over the straight middle half of `leg`, converted back
/// to an equivalent white strain noise sigma_x = sd(slope) dt sqrt(sum j^2). Measuring covers
/// every kind of noise alike (white, correlated, ADC staircases, where a robust
/// second-difference estimate reads 0). At most 4096 strided samples.
[[nodiscard]] double effective_strain_noise(TimeAxis t, std::span<const double> x,
                                            const signal::Leg& leg, double dt,
                                            std::size_t half_width);

/// Least-squares quadratic x ~ c0 + c1 u + c2 u^2 over samples [a, b) with u = (t - t_ref) /
/// scale (scaled so the 3x3 normal equations stay well conditioned), by Cramer's rule: small
/// enough that a general solver would only add overhead. `valid` is false for fewer than three
/// samples or a singular system.
struct Quadratic {
  double c0 = 0.0, c1 = 0.0, c2 = 0.0;
  double t_ref = 0.0, scale = 1.0;
  bool valid = false;
  [[nodiscard]] double at(double t) const {
    const double u = (t - t_ref) / scale;
    return c0 + c1 * u + c2 * u * u;
  }
};
[[nodiscard]] Quadratic fit_quadratic(TimeAxis t, std::span<const double> x, std::size_t a,
                                      std::size_t b, std::size_t centre);

/// The value at sample i of a centred quadratic over +-m samples (clipped to the trace): noise
/// averaged down, and a motor ramp's curvature followed to second order, unlike the centred
/// line fit whose value is biased by x'' h^2 / 6 there. m = 0: the sample itself.
[[nodiscard]] double smoothed_strain(TimeAxis t, std::span<const double> x, std::size_t i,
                                     std::size_t m);
/// Noise of that value over the noise of one sample, for 2m+1 equally spaced samples (the
/// Savitzky-Golay quadratic smoothing coefficient at the centre): sqrt(3 (3m^2 + 3m - 1) /
/// ((2m - 1)(2m + 1)(2m + 3))); 1 for m = 0.
[[nodiscard]] double smoothed_strain_noise_factor(std::size_t m);
/// Scatter of smoothed_strain(., m) about the straight line of the middle half of `leg`, where
/// the motion is uniform: the noise of one smoothed value, whatever the noise's correlation.
/// At most 256 strided points; 0 for m = 0.
[[nodiscard]] double smoothed_strain_scatter(TimeAxis t, std::span<const double> x,
                                             const signal::Leg& leg, std::size_t m);

/// The apex of the measured strain at the start of `leg` (where the motor velocity is zero and
/// the flow reverses). Its strain value is the vertex of a least-squares quadratic over
/// +-apex_half samples centred where the local rate (a centred line fit over +-rate_half
/// samples) changes sign: centring on the extreme raw sample instead would pick a noise dip and
/// bias the origin by about the noise. For a noise-free trace (a simulation, whose apex is a
/// sharp corner that a quadratic would round off) the extreme sample itself.
struct Apex {
  std::size_t index = 0;
  double time_s = 0.0;
  double strain = 0.0;
};
[[nodiscard]] Apex find_apex(TimeAxis t, std::span<const double> x, const signal::Leg& before,
                             const signal::Leg& leg, double sign_after, std::size_t rate_half,
                             std::size_t apex_half, bool noise_free);

}  // namespace shearrev::reversal::detail
