#include "fit/simulation_match.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "fit/ceres_support.hpp"
#include "flow/collapse.hpp"

namespace shearrev::fit {

namespace {
inline double scalar(double v) { return v; }
template <typename T, int N>
double scalar(const ceres::Jet<T, N>& j) {
  return j.a;
}

/// Monotone cubic Hermite interpolation (Fritsch & Carlson, SIAM J. Numer. Anal. 17, 238 (1980)).
struct Hermite {
  std::vector<double> x, y, m;
  void init(std::vector<double> xs, std::vector<double> ys) {
    x = std::move(xs);
    y = std::move(ys);
    const std::size_t n = x.size();
    std::vector<double> d(n - 1);
    for (std::size_t i = 0; i + 1 < n; ++i) d[i] = (y[i + 1] - y[i]) / (x[i + 1] - x[i]);
    m.assign(n, 0.0);
    m[0] = d[0];
    m[n - 1] = d[n - 2];
    for (std::size_t i = 1; i + 1 < n; ++i) {
      m[i] = d[i - 1] * d[i] <= 0.0 ? 0.0 : 0.5 * (d[i - 1] + d[i]);
    }
    for (std::size_t i = 0; i + 1 < n; ++i) {
      if (d[i] == 0.0) {
        m[i] = m[i + 1] = 0.0;
        continue;
      }
      const double a = m[i] / d[i], b = m[i + 1] / d[i];
      const double s = a * a + b * b;
      if (s > 9.0) {
        const double t = 3.0 / std::sqrt(s);
        m[i] = t * a * d[i];
        m[i + 1] = t * b * d[i];
      }
    }
  }
  [[nodiscard]] bool inside(double xq) const { return xq >= x.front() && xq <= x.back(); }
  template <typename T>
  T eval(const T& xq) const {
    const double xs = std::clamp(scalar(xq), x.front(), x.back());
    auto it = std::upper_bound(x.begin(), x.end(), xs);
    std::size_t k = static_cast<std::size_t>(it - x.begin());
    k = std::clamp<std::size_t>(k, 1, x.size() - 1) - 1;
    const double h = x[k + 1] - x[k];
    const T t = (xq - x[k]) / h;
    const T t2 = t * t, t3 = t2 * t;
    return (2.0 * t3 - 3.0 * t2 + 1.0) * y[k] + (t3 - 2.0 * t2 + t) * (h * m[k]) +
           (-2.0 * t3 + 3.0 * t2) * y[k + 1] + (t3 - t2) * (h * m[k + 1]);
  }
  [[nodiscard]] double eval_linear(double xq) const {  // for the stderr, plain linear
    auto it = std::upper_bound(x.begin(), x.end(), xq);
    std::size_t k =
        std::clamp<std::size_t>(static_cast<std::size_t>(it - x.begin()), 1, x.size() - 1) - 1;
    const double t = (xq - x[k]) / (x[k + 1] - x[k]);
    return (1.0 - t) * y[k] + t * y[k + 1];
  }
};

struct MatchResidual {
  const Hermite* sim;
  double ln_sigma, ln_eta, sw;
  template <typename T>
  bool operator()(const T* ln_sigma0, const T* ln_c, T* r) const {
    r[0] = sw * (T(ln_eta) - ln_c[0] - sim->eval(T(ln_sigma) - ln_sigma0[0]));
    return true;
  }
};
}  // namespace

Status SimulatedFlowCurve::validate() const {
  const std::size_t n = stress_reduced.size();
  if (n < 3) {
    return make_error(ErrorCode::kInvalidArgument, "simulated flow curve: {} rows (need >= 3)", n);
  }
  if (eta_r.size() != n || (!eta_r_stderr.empty() && eta_r_stderr.size() != n) ||
      (!eta_hydro.empty() && eta_hydro.size() != n) ||
      (!eta_contact.empty() && eta_contact.size() != n)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "simulated flow curve: column lengths differ (stress_reduced has {})", n);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!(std::isfinite(stress_reduced[i]) && stress_reduced[i] > 0.0) ||
        !(std::isfinite(eta_r[i]) && eta_r[i] > 0.0) ||
        (!eta_r_stderr.empty() && !(std::isfinite(eta_r_stderr[i]) && eta_r_stderr[i] >= 0.0))) {
      return make_error(ErrorCode::kInvalidArgument,
                        "simulated flow curve: row {}: stress_reduced {}, eta_r {} (need > 0) or a "
                        "bad eta_r_stderr",
                        i + 1, stress_reduced[i], eta_r[i]);
    }
    if (i > 0 && !(stress_reduced[i] > stress_reduced[i - 1])) {
      return make_error(ErrorCode::kInvalidArgument,
                        "simulated flow curve: row {}: stress_reduced not increasing", i + 1);
    }
  }
  return Status::ok();
}

Status SimulationMatchOptions::validate() const {
  if (!(std::isfinite(radius_m) && radius_m >= 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "simulation match: radius_m = {} must be >= 0",
                      radius_m);
  }
  if (min_overlap_points < 2) {
    return make_error(ErrorCode::kInvalidArgument,
                      "simulation match: min_overlap_points must be >= 2");
  }
  if (max_iterations < 1) {
    return make_error(ErrorCode::kInvalidArgument, "simulation match: max_iterations must be >= 1");
  }
  return Status::ok();
}

std::string SimulationMatch::brief_report() const {
  std::string out = fmt::format(
      "simulation match: sigma0 = {:.5g} +- {:.3g} Pa, c = {:.4g} +- {:.3g}, {} points used ({} "
      "outside), rms ln residual {:.3g}, {}\n",
      sigma0_Pa, sigma0_Pa_stderr, viscosity_factor, viscosity_factor_stderr, n_points_used,
      n_points_outside, rms_ln_residual, solver.termination);
  if (has_critical_load) {
    out += fmt::format("  F_CL = sigma0 a^2 = {:.5g} +- {:.3g} N\n", critical_load_N,
                       critical_load_N_stderr);
  }
  for (const auto& w : warnings) out += "  warning: " + w + "\n";
  return out;
}

namespace {

// The data of one match: the simulated curve ln eta_r(ln sigma_reduced) as a monotone Hermite
// interpolant (and its relative stderr, linear), and the experiment's usable points in logs.
struct MatchData {
  Hermite sim, sim_se;
  std::vector<double> lx, ly, lse;  ///< ln stress [ln Pa], ln eta_r, relative stderr
  bool weighted = false;            ///< both sides carry stderr
  std::size_t n_free = 1;           ///< free parameters: ln sigma0 (and ln c)
  std::size_t need = 2;             ///< overlapping points needed

  // The weight of point i at shift ln_s0: 1 / (the experiment's and the simulation's relative
  // stderr in quadrature), or 1 unweighted.
  [[nodiscard]] double weight(std::size_t i, double ln_s0) const {
    if (!weighted) return 1.0;
    const double ss = sim_se.eval_linear(std::clamp(lx[i] - ln_s0, sim.x.front(), sim.x.back()));
    return 1.0 / std::sqrt(lse[i] * lse[i] + ss * ss);
  }
  // The points whose shifted stress lies inside the simulated range.
  [[nodiscard]] std::vector<std::size_t> in_range(double ln_s0) const {
    std::vector<std::size_t> in;
    for (std::size_t i = 0; i < lx.size(); ++i) {
      if (sim.inside(lx[i] - ln_s0)) in.push_back(i);
    }
    return in;
  }
};

// Step 1 of match_simulation: both curves in logs, and the point count the fit needs.
Expected<MatchData> match_data(const flow::RelativeViscosityCurve& experiment,
                               const SimulatedFlowCurve& simulation,
                               const SimulationMatchOptions& options) {
  MatchData d;
  {
    std::vector<double> xs, ys, ses;
    for (std::size_t i = 0; i < simulation.stress_reduced.size(); ++i) {
      xs.push_back(std::log(simulation.stress_reduced[i]));
      ys.push_back(std::log(simulation.eta_r[i]));
      ses.push_back(
          simulation.eta_r_stderr.empty() ? 0.0 : simulation.eta_r_stderr[i] / simulation.eta_r[i]);
    }
    d.sim.init(xs, ys);
    d.sim_se.x = xs;
    d.sim_se.y = ses;
  }
  const bool sim_has_se = !simulation.eta_r_stderr.empty();
  bool exp_has_se = true;
  for (std::size_t i = 0; i < experiment.size(); ++i) {
    if (!experiment.usable(i)) continue;
    d.lx.push_back(std::log(experiment.stress_Pa[i]));
    d.ly.push_back(std::log(experiment.relative_viscosity[i]));
    const double s = experiment.relative_viscosity_stderr[i] / experiment.relative_viscosity[i];
    d.lse.push_back(s);
    exp_has_se = exp_has_se && std::isfinite(s) && s > 0.0;
  }
  d.n_free = options.fit_viscosity_factor ? 2 : 1;
  d.need = std::max(options.min_overlap_points, d.n_free + 1);
  if (d.lx.size() < d.need) {
    return make_error(ErrorCode::kInvalidArgument,
                      "simulation match: curve '{}' has {} usable points (need {})",
                      experiment.label, d.lx.size(), d.need);
  }
  d.weighted = exp_has_se && sim_has_se;
  return d;
}

// Without stderr, the grid's noise scale in ln eta: estimated from the experiment's scatter about
// a smooth curve (flow::estimate_log10_noise of the points in stress order), at least 1e-3.
double unweighted_noise(const MatchData& d) {
  flow::LogCurve lc;
  for (std::size_t i = 0; i < d.lx.size(); ++i) {
    lc.log10_x.push_back(d.lx[i] / std::log(10.0));
    lc.log10_y.push_back(d.ly[i] / std::log(10.0));
  }
  std::vector<std::size_t> order(d.lx.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return d.lx[a] < d.lx[b]; });
  flow::LogCurve sorted;
  for (std::size_t i : order) {
    sorted.log10_x.push_back(lc.log10_x[i]);
    sorted.log10_y.push_back(lc.log10_y[i]);
  }
  return std::max(1e-3, flow::estimate_log10_noise(std::span<const flow::LogCurve>(&sorted, 1)) *
                            std::log(10.0));
}

// The fit's parameters, ln sigma0 and ln c, and the bounds of ln sigma0 (any overlap).
struct MatchStart {
  double ln_s0 = 0.0, ln_c = 0.0;
  double lo = 0.0, hi = 0.0;
};

// Step 2: a grid start over all sigma0 that give any overlap. Cost: chi^2 of the overlap plus 4
// (a 2-sigma miss) per usable point outside it, so that a sliver of overlap on a flat plateau
// (matched perfectly by a free viscosity factor) does not beat the true match. Without stderr,
// the noise is estimated from the data to put both terms on one scale.
Expected<MatchStart> grid_start(const MatchData& d, const flow::RelativeViscosityCurve& experiment,
                                const SimulationMatchOptions& options) {
  const double grid_noise = d.weighted ? 1.0 : unweighted_noise(d);
  MatchStart start;
  start.lo = *std::min_element(d.lx.begin(), d.lx.end()) - d.sim.x.back();
  start.hi = *std::max_element(d.lx.begin(), d.lx.end()) - d.sim.x.front();
  const double g_lo = start.lo, g_hi = start.hi;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= 400; ++k) {
    const double t = g_lo + (g_hi - g_lo) * k / 400.0;
    const auto in = d.in_range(t);
    if (in.size() < d.need) continue;
    double sw = 0.0, swr = 0.0, swrr = 0.0;
    for (std::size_t i : in) {
      const double w = d.weight(i, t) * d.weight(i, t);
      const double r = d.ly[i] - d.sim.eval(d.lx[i] - t);
      sw += w;
      swr += w * r;
      swrr += w * r * r;
    }
    const double c = options.fit_viscosity_factor ? swr / sw : 0.0;
    const double chi2 = (swrr - 2.0 * c * swr + c * c * sw) / (grid_noise * grid_noise);
    const double cost = chi2 + 4.0 * static_cast<double>(d.lx.size() - in.size());
    if (cost < best_cost) {
      best_cost = cost;
      start.ln_s0 = t;
      start.ln_c = c;
    }
  }
  if (!std::isfinite(best_cost)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "simulation match: curve '{}' and the simulated curve never overlap in {} "
                      "points for any sigma0 (compare their eta_r ranges)",
                      experiment.label, d.need);
  }
  return start;
}

// The refined fit: the points used and the parameters' variances (scaled by the reduced chi^2,
// at least 1 when weighted).
struct MatchRefinement {
  std::vector<std::size_t> used;
  double var_s0 = 0.0, var_c = 0.0;
  bool cov_ok = false;
};

// Step 3: weighted least squares by Ceres on the overlapping points, repeated (at most 6 times)
// until the overlap no longer changes with the fitted sigma0. Moves p's ln_s0 and ln_c.
Expected<MatchRefinement> refine_match(const MatchData& d, const SimulationMatchOptions& options,
                                       MatchStart& p, SimulationMatch& out) {
  ceres::Solver::Options solver_options = detail::quiet_solver_options(options.max_iterations);
  MatchRefinement fit;
  double& ln_s0 = p.ln_s0;
  double& ln_c = p.ln_c;
  for (int outer = 0; outer < 6; ++outer) {
    fit.used = d.in_range(ln_s0);
    if (fit.used.size() < d.need) {
      return make_error(ErrorCode::kNumerical,
                        "simulation match: the fit moved sigma0 to {:.4g} Pa where only {} points "
                        "overlap the simulation",
                        std::exp(ln_s0), fit.used.size());
    }
    ceres::Problem problem;
    for (std::size_t i : fit.used) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<MatchResidual, 1, 1, 1>(
                                   new MatchResidual{&d.sim, d.lx[i], d.ly[i], d.weight(i, ln_s0)}),
                               nullptr, &ln_s0, &ln_c);
    }
    problem.SetParameterLowerBound(&ln_s0, 0, p.lo);
    problem.SetParameterUpperBound(&ln_s0, 0, p.hi);
    if (!options.fit_viscosity_factor) problem.SetParameterBlockConstant(&ln_c);
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    out.solver = detail::summarize(summary);
    std::vector<const double*> blocks = {&ln_s0};
    std::vector<int> sizes = {1};
    if (options.fit_viscosity_factor) {
      blocks.push_back(&ln_c);
      sizes.push_back(1);
    }
    std::vector<double> cov;
    fit.cov_ok = detail::covariance(problem, blocks, sizes, cov);
    const double red = 2.0 * summary.final_cost / static_cast<double>(fit.used.size() - d.n_free);
    const double scale = d.weighted ? std::max(1.0, red) : red;
    if (fit.cov_ok) {
      fit.var_s0 = cov[0] * scale;
      fit.var_c = options.fit_viscosity_factor ? cov[3] * scale : 0.0;
    }
    if (d.in_range(ln_s0) == fit.used) break;
  }
  return fit;
}

// Step 4: the result's parameters (sigma0, c and F_CL = sigma0 a^2 with their stderr), counts,
// rms ln residual and warnings.
void report_match(const MatchData& d, const SimulationMatchOptions& options, const MatchStart& p,
                  const MatchRefinement& fit, SimulationMatch& out) {
  const bool cov_ok = fit.cov_ok;
  out.has_stderr = cov_ok;
  out.sigma0_Pa = std::exp(p.ln_s0);
  out.sigma0_Pa_stderr = cov_ok ? out.sigma0_Pa * std::sqrt(std::max(0.0, fit.var_s0)) : 0.0;
  out.viscosity_factor = std::exp(p.ln_c);
  out.viscosity_factor_stderr =
      cov_ok ? out.viscosity_factor * std::sqrt(std::max(0.0, fit.var_c)) : 0.0;
  out.parameters.push_back(
      FittedParameter{"sigma0_Pa", out.sigma0_Pa, out.sigma0_Pa_stderr, cov_ok, false, "Pa"});
  out.parameters.push_back(
      FittedParameter{"viscosity_factor", out.viscosity_factor, out.viscosity_factor_stderr,
                      cov_ok && options.fit_viscosity_factor, !options.fit_viscosity_factor, ""});
  if (options.radius_m > 0.0) {
    const double a2 = options.radius_m * options.radius_m;
    out.has_critical_load = true;
    out.critical_load_N = out.sigma0_Pa * a2;
    out.critical_load_N_stderr = out.sigma0_Pa_stderr * a2;
    out.parameters.push_back(FittedParameter{"critical_load_N", out.critical_load_N,
                                             out.critical_load_N_stderr, cov_ok, false, "N"});
  }
  out.n_points_used = fit.used.size();
  out.n_points_outside = d.lx.size() - fit.used.size();
  double ss = 0.0;
  for (std::size_t i : fit.used) {
    const double r = d.ly[i] - p.ln_c - d.sim.eval(d.lx[i] - p.ln_s0);
    ss += r * r;
  }
  out.rms_ln_residual = std::sqrt(ss / static_cast<double>(fit.used.size()));
  if (!cov_ok) out.warnings.emplace_back("covariance not available: no stderr");
  if (out.n_points_outside > 0) {
    out.warnings.push_back(fmt::format("{} of {} points lie outside the simulated stress range",
                                       out.n_points_outside, d.lx.size()));
  }
  if (!d.weighted) {
    out.warnings.emplace_back("stderr missing (experiment or simulation): equal weights");
  }
}

}  // namespace

Expected<SimulationMatch> match_simulation(const flow::RelativeViscosityCurve& experiment,
                                           const SimulatedFlowCurve& simulation,
                                           const SimulationMatchOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  SHEARREV_RETURN_IF_ERROR(simulation.validate());
  SHEARREV_ASSIGN_OR_RETURN(const MatchData d, match_data(experiment, simulation, options));
  SHEARREV_ASSIGN_OR_RETURN(MatchStart p, grid_start(d, experiment, options));
  SimulationMatch out;
  SHEARREV_ASSIGN_OR_RETURN(const MatchRefinement fit, refine_match(d, options, p, out));
  report_match(d, options, p, fit, out);
  return out;
}

}  // namespace shearrev::fit
