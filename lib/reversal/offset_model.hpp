#pragma once
/// The stress offset model of the reversal read-off (docs/physics.md §2.3 step 3; detail): fitted
/// to the half-sums of the steady stresses of consecutive + and - legs, subtracted per cycle.
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace shearrev::reversal::detail {

/// What the offset model needs of one leg's steady window.
struct LegSteady {
  double stress_Pa = std::numeric_limits<double>::quiet_NaN();  ///< signed mean stress [Pa]
  double time_s = 0.0;                                          ///< window's mean time [s]
  double stress_stderr_Pa = 0.0;                                ///< its statistical error [Pa]
  double rate = 0.0;                                            ///< signed leg rate [1/s]
  bool usable = false;                                          ///< a leg the summaries use
};

struct OffsetModel {
  std::string kind = "none";
  double intercept = 0.0;  // at t_ref [Pa]
  double slope = 0.0;      // [Pa/s]
  double t_ref = 0.0;
  double mean = std::numeric_limits<double>::quiet_NaN(),
         mean_stderr =
             std::numeric_limits<double>::quiet_NaN();  // plain mean of the half-sums (reported)
  // The model is linear in the legs' steady stresses S_j: o(t) = sum_j c_j(t) S_j. Kept to
  // propagate its error into each window, including its correlation with the window's own leg.
  std::vector<std::size_t> pair_first_leg;  // half-sum i = (S_k + S_k+1) / 2 with k = this
  std::vector<double> pair_time;            // [s]
  double sxx = 0.0;                         // sum (tau_i - t_ref)^2 (linear model)
  std::vector<double> leg_variance;         // Var S_j from its window [Pa^2]; 0 if unused
  double inflation = 1.0;  // (spread / within-window error)^2 when the half-sums scatter more

  [[nodiscard]] double at(double t) const { return intercept + slope * (t - t_ref); }
  // c_j(t): each half-sum i contributes a_i(t) / 2 to both of its legs.
  [[nodiscard]] double coefficient(std::size_t leg, double t) const {
    double c = 0.0;
    const double n = static_cast<double>(pair_time.size());
    for (std::size_t i = 0; i < pair_time.size(); ++i) {
      if (pair_first_leg[i] != leg && pair_first_leg[i] + 1 != leg) continue;
      double a = 1.0 / n;
      if (kind == "linear" && sxx > 0.0) a += (t - t_ref) * (pair_time[i] - t_ref) / sxx;
      c += 0.5 * a;
    }
    return c;
  }
  // Var o(t) [Pa^2], inflated by the half-sums' own scatter.
  [[nodiscard]] double variance(double t) const {
    double v = 0.0;
    for (std::size_t j = 0; j < leg_variance.size(); ++j) {
      if (leg_variance[j] == 0.0) continue;
      const double c = coefficient(j, t);
      v += c * c * leg_variance[j];
    }
    return inflation * v;
  }
  // Var of S_k - o(t) for a window on leg k's steady part (1) or elsewhere (0): the window's own
  // variance is added by the caller; here the offset's part, minus the covariance with S_k.
  [[nodiscard]] double variance_against(std::size_t leg, bool shares_leg, double t) const {
    double v = variance(t);
    if (shares_leg && leg < leg_variance.size()) v -= 2.0 * coefficient(leg, t) * leg_variance[leg];
    return v;
  }
};
/// The model from the legs' steady windows: half-sums of consecutive legs of opposite sign and
/// equal rate (within rate_tolerance); the start-up leg pairs only when there is no other pair.
/// A constant, or a line in time when there are at least four half-sums and the slope is
/// significant at 3 standard errors; kind "none" (but mean and its error reported) when
/// `apply` is false.
[[nodiscard]] OffsetModel fit_offset(std::span<const LegSteady> legs, double rate_tolerance,
                                     bool apply);

}  // namespace shearrev::reversal::detail
