#pragma once
/// Collapse quality of a family of curves in log-log coordinates, and the physics-driven master
/// curve eta_r = eta/eta0(T) against sigma (docs/physics.md section 4.1).
///
/// Quality metric: the Houdayer-Hartmann reduced chi^2 S (Houdayer & Hartmann, PRB 70, 014418
/// (2004); as implemented in pyfssa; docs/physics.md section 4.4b). For each point (i, j) the
/// master-curve value Y_ij and its variance dY_ij^2 come from a weighted straight-line least
/// squares through the two bracketing points of every *other* curve; then
///   S = mean over curves of the mean over their compared points of
///       (y_ij - Y_ij)^2 / (dy_ij^2 + dY_ij^2).
/// S ~ 1 for a collapse within the noise, S >> 1 otherwise. Points outside every other curve's
/// x range are not compared; with no comparable point at all S is undefined (std::nullopt,
/// with a reason) - never NaN.
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "flow/flow_curve.hpp"

namespace shearrev::flow {

/// One curve in log10 coordinates: x strictly increasing; dy = standard error of log10 y, > 0.
struct LogCurve {
  std::string label;
  std::vector<double> log10_x;
  std::vector<double> log10_y;
  std::vector<double> log10_y_stderr;
};

struct CollapseQuality {
  std::optional<double> S;            ///< reduced chi^2 [-]; nullopt when nothing overlaps
  std::size_t n_points_compared = 0;  ///< points that had bracketing points on another curve
  std::size_t n_curves_compared = 0;  ///< curves with at least one compared point
  std::vector<std::optional<double>> per_curve_S;  ///< the per-curve means (nullopt: no overlap)
  std::string note;                                ///< why S is undefined, when it is
};

/// S for `curves` (each validated: finite values, x strictly increasing, dy > 0; Error naming
/// the curve and the point otherwise).
[[nodiscard]] Expected<CollapseQuality> houdayer_hartmann_quality(std::span<const LogCurve> curves);

/// Standard deviation of log10 y about a locally straight curve, pooled over curves: each
/// interior point is compared with the line through its two neighbours (variance (1 + w1^2 +
/// w2^2) sigma^2 for interpolation weights w1, w2); the median absolute deviation of those
/// scaled residuals gives a robust estimate. Returns 0 when no curve has 3 points. Curvature
/// of the true curve biases it up slightly (conservative).
[[nodiscard]] double estimate_log10_noise(std::span<const LogCurve> curves);

/// Sorts (x, y, dy) by x and averages points with equal x. Error for non-finite or
/// non-positive x or y ("non-positive values handed to a log fit"), naming `label` and index.
[[nodiscard]] Expected<LogCurve> make_log_curve(std::string label, std::span<const double> x,
                                                std::span<const double> y,
                                                std::span<const double> y_relative_stderr = {});

struct PhysicsCollapseOptions {
  /// Standard error of log10 eta_r used for every point, > 0; 0 = from each point's stderr,
  /// or (when unknown) estimated from the data with estimate_log10_noise.
  double log10_uncertainty = 0.0;
  [[nodiscard]] Status validate() const;
};

struct PhysicsCollapse {
  std::vector<LogCurve> curves;  ///< log10 eta_r against log10 sigma, usable points only
  CollapseQuality quality;
  double log10_noise = 0.0;           ///< the noise used where points had no stderr
  std::vector<std::string> warnings;  ///< flagged points, curves left out (fewer than 2 points)
};

/// The physics-driven master curve: every curve's usable points as log10 eta_r vs log10 sigma,
/// and how well they collapse. Error when no curve has 2 usable points.
[[nodiscard]] Expected<PhysicsCollapse> collapse_relative_viscosity(
    std::span<const RelativeViscosityCurve> curves, const PhysicsCollapseOptions& options = {});

namespace detail {
/// Replaces every dy by `forced` when it is > 0, else fills unknown (NaN) dy with `fallback`.
void fill_uncertainty(std::vector<LogCurve>& curves, double forced, double fallback);
}  // namespace detail

}  // namespace shearrev::flow
