#include "fit/ceres_support.hpp"

#include <glog/logging.h>

#include <mutex>
#include <numeric>

namespace shearrev::fit {

const FittedParameter* find_parameter(const std::vector<FittedParameter>& params,
                                      const std::string& name) {
  for (const auto& p : params) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

namespace detail {

ceres::Solver::Options quiet_solver_options(int max_iterations) {
  static std::once_flag once;
  // Ceres reports rank deficiency and similar through glog at WARNING/ERROR; a library must
  // not print, so only FATAL (which would be our bug) stays visible.
  std::call_once(once, [] { FLAGS_minloglevel = google::GLOG_FATAL; });
  ceres::Solver::Options options;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = 1e-12;
  options.gradient_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  options.num_threads = 1;
  return options;
}

SolverSummary summarize(const ceres::Solver::Summary& summary) {
  SolverSummary s;
  s.termination = ceres::TerminationTypeToString(summary.termination_type);
  s.converged = summary.termination_type == ceres::CONVERGENCE;
  s.iterations = static_cast<int>(summary.iterations.size());
  s.initial_cost = summary.initial_cost;
  s.final_cost = summary.final_cost;
  s.message = summary.message;
  return s;
}

bool covariance(ceres::Problem& problem, const std::vector<const double*>& blocks,
                const std::vector<int>& sizes, std::vector<double>& out) {
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::DENSE_SVD;
  options.null_space_rank = 0;  // rank-deficient -> fail, reported as "no stderr"
  options.min_reciprocal_condition_number = 1e-14;
  options.num_threads = 1;
  ceres::Covariance cov(options);
  if (!cov.Compute(blocks, &problem)) return false;
  const int total = std::accumulate(sizes.begin(), sizes.end(), 0);
  out.assign(static_cast<std::size_t>(total * total), 0.0);
  return cov.GetCovarianceMatrix(blocks, out.data());
}

}  // namespace detail
}  // namespace shearrev::fit
