#pragma once
/// A check of the transducer-lag model against the data (detail of the reversal read-off).
#include <cstddef>
#include <limits>
#include <span>

#include "signal/legs.hpp"

namespace shearrev::reversal::detail {

/// The lag model's residual from the data (docs/physics.md §2.5, "what remains"), read where the
/// answer is known: the stop at the end of the run. While the motor decelerates and after it
/// has stopped, the stress follows the motor (sigma = a gammadot: hydrodynamic and overdamped
/// contact forces alike) and a first-order transducer with time constant tau' records sigma_m
/// with sigma_m + tau' dsigma_m/dt = a gammadot. Integrated over consecutive blocks b of the stop
/// (no derivative of noisy samples):
///     int_b sigma_m dt = a Delta_b gamma - tau' Delta_b sigma_m + o T_b,
/// with o a residual stress offset, the block-end values of strain and stress from centred
/// quadratics over +-smooth_half samples (noise averaged down, curvature kept). Least squares over
/// the blocks gives tau', and e = tau'/tau - 1 is the relative error of the profile's tau (0 for
/// a right model). The blocks' integrals have independent noise, so the standard error comes
/// from the residuals (k - 3 degrees of freedom). NaN without a rest after the motion.
struct LagResidual {
  double value = std::numeric_limits<double>::quiet_NaN();           ///< e = tau'/tau - 1 [-]
  double standard_error = std::numeric_limits<double>::quiet_NaN();  ///< [-]
};
/// `last`: the last leg; `tau` the profile's time constant [s]; `full_rate` the rate below
/// which the leg counts as decelerating [strain/s]; half-widths of the fits in samples.
[[nodiscard]] LagResidual stop_lag_residual(TimeAxis t, std::span<const double> stress,
                                            std::span<const double> strain, const signal::Leg& last,
                                            double tau, std::size_t rate_half,
                                            std::size_t smooth_half, double full_rate);

}  // namespace shearrev::reversal::detail
