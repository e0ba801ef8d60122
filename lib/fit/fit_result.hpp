#pragma once
/// What every fit in lib/fit reports besides its values: fitted parameters with standard errors
/// and units, and the solver's summary (termination reason, iterations, cost). This header does
/// not include Ceres, so callers (apps, reports) need not see it.
#include <optional>
#include <string>
#include <vector>

namespace shearrev::fit {

struct FittedParameter {
  std::string name;           ///< "sigma_star_Pa", "Ea_over_R_K", ...
  double value = 0.0;         ///< in `unit`
  double stderr_value = 0.0;  ///< standard error in `unit`; 0 when !has_stderr or fixed
  bool has_stderr = false;    ///< false when the covariance could not be computed
  bool fixed = false;         ///< held at its value, not fitted
  std::string unit;           ///< "Pa", "K", "Pa s", "" for dimensionless
};

/// The part of ceres::Solver::Summary a user needs.
struct SolverSummary {
  std::string termination;  ///< "CONVERGENCE", "NO_CONVERGENCE", "linear least squares", ...
  bool converged = false;
  int iterations = 0;
  double initial_cost = 0.0;  ///< 1/2 sum of squared (weighted) residuals
  double final_cost = 0.0;
  std::string message;  ///< Ceres' own one-line message
};

/// The parameter called `name`, or nullptr.
[[nodiscard]] const FittedParameter* find_parameter(const std::vector<FittedParameter>& params,
                                                    const std::string& name);

}  // namespace shearrev::fit
