#pragma once
/// Matching an experimental flow curve onto a simulated one in reduced units: the stress scale
/// sigma0 [Pa] with sigma = sigma0 sigma_reduced (and optionally a viscosity factor c, eta_r,exp =
/// c eta_r,sim), from which the critical load F_CL = sigma0 a^2 follows for particle radius a
/// (the CLM stress unit is F_CL/a^2, docs/physics.md section 6).
///
/// The simulated curve is interpolated in ln eta_r against ln sigma_reduced by a monotone
/// piecewise-cubic Hermite (Fritsch-Carlson slopes: C1, so Ceres sees a smooth objective;
/// written here because lib/fit may not use GSL). Residuals: ln eta_exp - ln c - L(ln
/// sigma/sigma0), weighted by 1/sqrt(se_exp^2 + se_sim^2) (ln units) when both are known. Only
/// experimental points inside the simulated stress range enter; that set is re-determined after
/// each solve until it no longer changes. Start: a grid over ln sigma0 whose cost adds 4 per point
/// outside the overlap (so a sliver of overlap on a plateau cannot win). Standard errors from
/// ceres::Covariance, scaled as in the Wyart-Cates fit.
#include <cstddef>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "fit/fit_result.hpp"
#include "flow/flow_curve.hpp"

namespace shearrev::fit {

struct SimulatedFlowCurve {
  std::vector<double> stress_reduced;  ///< sigma a^2 / F_CL [-], > 0, strictly increasing
  std::vector<double> eta_r;           ///< relative viscosity [-], > 0
  std::vector<double> eta_r_stderr;    ///< [-], >= 0; may be empty
  std::vector<double> eta_hydro;       ///< optional hydrodynamic part [-] (carried, not fitted)
  std::vector<double> eta_contact;     ///< optional contact part [-]
  [[nodiscard]] Status validate() const;
};

struct SimulationMatchOptions {
  bool fit_viscosity_factor = false;   ///< fit c (else c = 1)
  double radius_m = 0.0;               ///< particle radius a [m], >= 0; 0 = no F_CL
  std::size_t min_overlap_points = 3;  ///< experimental points inside the simulated range, >= 2
  int max_iterations = 100;
  [[nodiscard]] Status validate() const;
};

struct SimulationMatch {
  double sigma0_Pa = 0.0, sigma0_Pa_stderr = 0.0;                ///< [Pa]
  double viscosity_factor = 1.0, viscosity_factor_stderr = 0.0;  ///< c [-]
  bool has_critical_load = false;
  double critical_load_N = 0.0, critical_load_N_stderr = 0.0;  ///< F_CL = sigma0 a^2 [N]
  bool has_stderr = false;
  std::vector<FittedParameter> parameters;
  std::size_t n_points_used = 0;     ///< inside the simulated range
  std::size_t n_points_outside = 0;  ///< usable, but outside it
  double rms_ln_residual = 0.0;
  SolverSummary solver;
  std::vector<std::string> warnings;
  [[nodiscard]] std::string brief_report() const;
};

[[nodiscard]] Expected<SimulationMatch> match_simulation(
    const flow::RelativeViscosityCurve& experiment, const SimulatedFlowCurve& simulation,
    const SimulationMatchOptions& options = {});

}  // namespace shearrev::fit
