#pragma once
/// Internal helpers for the Ceres-based fits of lib/fit (not for other modules).
///
/// Ceres must never print and never abort: solver options are silent, glog's minimum level is
/// raised once (Ceres logs through glog; the library never prints), and every input is
/// validated before a Problem is built (Ceres CHECKs abort the process).
#include <ceres/ceres.h>

#include <vector>

#include "fit/fit_result.hpp"

namespace shearrev::fit::detail {

/// Silences glog (idempotent) and returns quiet trust-region options (dense QR).
[[nodiscard]] ceres::Solver::Options quiet_solver_options(int max_iterations);

[[nodiscard]] SolverSummary summarize(const ceres::Solver::Summary& summary);

/// Covariance of the given parameter blocks (each of the listed sizes), ambient space,
/// row-major flattened into `out` (size = total^2). False when rank-deficient.
bool covariance(ceres::Problem& problem, const std::vector<const double*>& blocks,
                const std::vector<int>& sizes, std::vector<double>& out);

}  // namespace shearrev::fit::detail
