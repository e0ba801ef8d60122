#pragma once
/// The onset stress of shear thickening read directly from a flow curve (docs/physics.md section
/// 4.1): the first stress, scanning upwards, where the smoothed log-log slope
/// d ln eta_r / d ln sigma rises through `slope_threshold`.
///
/// Slope: local straight-line least squares of ln eta_r against ln sigma over the point and
/// `half_width` neighbours on each side (fewer at the ends); the crossing is interpolated
/// linearly between the two bracketing points. Uncertainty: a parametric bootstrap (the
/// smoothed curve plus Gaussian noise of the points' ln-stderr, or of the noise estimated from
/// the data when unknown; `n_bootstrap` replicas, seeded), combined in quadrature with the
/// discretisation error spacing/sqrt(12) of the bracketing points.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/status.hpp"
#include "flow/flow_curve.hpp"

namespace shearrev::fit {

struct OnsetStressOptions {
  double slope_threshold = 0.1;   ///< d ln eta_r / d ln sigma threshold, finite
  std::size_t half_width = 2;     ///< smoothing neighbours per side, >= 1
  std::size_t n_bootstrap = 200;  ///< bootstrap replicas, >= 0 (0: discretisation error only)
  std::uint64_t seed = 1;
  [[nodiscard]] Status validate() const;
};

struct OnsetStress {
  bool found = false;                   ///< false: no upward crossing inside the data (see note)
  double onset_stress_Pa = 0.0;         ///< [Pa], 0 when !found
  double onset_stress_Pa_stderr = 0.0;  ///< [Pa]
  double ln_onset_stderr = 0.0;         ///< stderr of ln sigma_onset [-]
  double minimum_viscosity_stress_Pa = 0.0;  ///< where the smoothed eta_r is lowest [Pa]
  double bootstrap_found_fraction = 0.0;     ///< replicas that found a crossing
  std::string note;                          ///< why not found, or a warning
};

/// Error when the curve has fewer than 2 half_width + 1 usable points.
[[nodiscard]] Expected<OnsetStress> onset_stress(const flow::RelativeViscosityCurve& curve,
                                                 const OnsetStressOptions& options = {});

}  // namespace shearrev::fit
