#include "fit/wyart_cates_fit.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "fit/ceres_support.hpp"

namespace shearrev::fit {

namespace {

struct Point {
  double ln_sigma, ln_eta, sw, phi, head_gap;
};

struct WcResidual {
  Point p;
  flow::FrictionFraction form;
  template <typename T>
  bool operator()(const T* ln_sigma_star, const T* gaps, const T* ln_a, const T* beta, T* r) const {
    using std::exp;
    const T x = T(p.ln_sigma) - ln_sigma_star[0];
    const T one_minus_f = flow::detail::one_minus_friction_fraction(x, beta[0], form);
    const T gap_m = T(p.head_gap) + exp(gaps[0]);
    const T gap_0m = exp(gaps[1]);
    r[0] = p.sw * (T(p.ln_eta) - flow::detail::ln_relative_viscosity(ln_a[0], T(p.phi), gap_m,
                                                                     gap_0m, one_minus_f));
    return true;
  }
};

struct Params {
  double ln_sigma_star = 0.0;
  double gaps[2] = {0.0, 0.0};
  double ln_a = 0.0;
  double beta = 1.0;
};

struct Setup {
  std::vector<Point> points;
  bool known_phi = true;
  double max_phi = 1.0;
  double ln_sigma_lo = 0.0, ln_sigma_hi = 0.0;
  double gap_upper = 0.0;  // ln of the largest allowed gap
  bool all_weighted = true;
};

struct Run {
  Params params;
  ceres::Solver::Summary summary;
};

void build(ceres::Problem& problem, const Setup& s, const WyartCatesFitOptions& o, Params& p) {
  for (const auto& pt : s.points) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<WcResidual, 1, 1, 2, 1, 1>(new WcResidual{pt, o.form}),
        nullptr, &p.ln_sigma_star, p.gaps, &p.ln_a, &p.beta);
  }
  const double three_decades = 3.0 * std::log(10.0);
  problem.SetParameterLowerBound(&p.ln_sigma_star, 0, s.ln_sigma_lo - three_decades);
  problem.SetParameterUpperBound(&p.ln_sigma_star, 0, s.ln_sigma_hi + three_decades);
  for (int k = 0; k < 2; ++k) {
    problem.SetParameterLowerBound(p.gaps, k, std::log(1e-7));
    problem.SetParameterUpperBound(p.gaps, k, s.gap_upper);
  }
  if (o.fit_amplitude) {
    problem.SetParameterLowerBound(&p.ln_a, 0, std::log(1e-3));
    problem.SetParameterUpperBound(&p.ln_a, 0, std::log(1e3));
  } else {
    problem.SetParameterBlockConstant(&p.ln_a);
  }
  if (o.fit_beta && o.form == flow::FrictionFraction::kStretched) {
    problem.SetParameterLowerBound(&p.beta, 0, 0.1);
    problem.SetParameterUpperBound(&p.beta, 0, 10.0);
  } else {
    problem.SetParameterBlockConstant(&p.beta);
  }
}

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

Status WyartCatesFitOptions::validate() const {
  auto bad = [](const char* f, double v, const char* rule) {
    return make_error(ErrorCode::kInvalidArgument, "Wyart-Cates fit options: {} = {} {}", f, v,
                      rule);
  };
  if (!(std::isfinite(beta) && beta >= 0.1 && beta <= 10.0))
    return bad("beta", beta, "must be in [0.1, 10]");
  if (!(std::isfinite(amplitude) && amplitude >= 1e-3 && amplitude <= 1e3)) {
    return bad("amplitude", amplitude, "must be in [1e-3, 1e3]");
  }
  if (n_starts < 1) return bad("n_starts", 0.0, "must be >= 1");
  if (max_iterations < 1) return bad("max_iterations", max_iterations, "must be >= 1");
  if (!(std::isfinite(disagreement_cost_tolerance) && disagreement_cost_tolerance >= 0.0)) {
    return bad("disagreement_cost_tolerance", disagreement_cost_tolerance, "must be >= 0");
  }
  if (fit_beta && form != flow::FrictionFraction::kStretched) {
    return make_error(ErrorCode::kInvalidArgument,
                      "Wyart-Cates fit options: fit_beta needs the stretched form "
                      "exp(-(sigma*/sigma)^beta)");
  }
  return Status::ok();
}

double WyartCatesFit::relative_viscosity_at(double stress_Pa, std::optional<double> phi) const {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (!(stress_Pa > 0.0)) return kNaN;
  if (phi) {
    auto v = flow::wc_relative_viscosity(stress_Pa, *phi, params);
    return v ? *v : kNaN;
  }
  const double friction = flow::friction_fraction(stress_Pa, params);
  const double jam_over_phi = friction / phi_over_phi_m + (1.0 - friction) / phi_over_phi_0;
  const double gap = 1.0 - 1.0 / jam_over_phi;
  if (!(gap > 0.0)) return kNaN;
  return params.amplitude / (gap * gap);
}

std::string WyartCatesFit::brief_report() const {
  std::string out = fmt::format(
      "Wyart-Cates fit, f = {}: {} curves, {} points ({} flagged), rms ln residual {:.3g}; {} "
      "after "
      "{} iterations, cost {:.4g}\n",
      flow::friction_fraction_name(params.form), n_curves, n_points, n_flagged, rms_ln_residual,
      solver.termination, solver.iterations, solver.final_cost);
  for (const auto& p : parameters) {
    out += fmt::format("  {} = {:.6g}{}{} {}\n", p.name, p.value, p.fixed ? " (fixed)" : "",
                       p.has_stderr ? fmt::format(" +- {:.3g}", p.stderr_value) : "", p.unit);
  }
  out +=
      fmt::format("  {} starts{}\n", starts.size(), starts_disagree ? ", DISAGREEING" : " agree");
  for (const auto& w : warnings) out += "  warning: " + w + "\n";
  return out;
}

namespace {

/// The fit's points (flagged ones left out and counted), bounds, and the plateau points of the
/// curve with the largest phi (for the starting gaps).
struct Points {
  Setup s;
  std::vector<std::pair<double, double>> lead;  // (ln sigma, ln eta)
  double lead_phi = -1.0;
};

Expected<Points> collect_points(std::span<const WcCurve> curves, bool known,
                                const WyartCatesFitOptions& options, WyartCatesFit& fit) {
  Points out;
  Setup& s = out.s;
  s.known_phi = known;
  for (const auto& c : curves) {
    if (c.volume_fraction.has_value() != known) {
      return make_error(ErrorCode::kInvalidArgument,
                        "Wyart-Cates fit: curve '{}' {} a volume fraction but curve '{}' {}",
                        c.curve.label, known ? "lacks" : "has", curves.front().curve.label,
                        known ? "has one" : "does not");
    }
    if (known && !(std::isfinite(*c.volume_fraction) && *c.volume_fraction > 0.0 &&
                   *c.volume_fraction < 1.0)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "Wyart-Cates fit: curve '{}': volume fraction {} must be in (0, 1)",
                        c.curve.label, *c.volume_fraction);
    }
  }
  if (!known && curves.size() > 1) {
    return make_error(
        ErrorCode::kInvalidArgument,
        "Wyart-Cates fit: a joint fit of {} curves needs each curve's volume fraction",
        curves.size());
  }
  s.max_phi = 1.0;
  if (known) {
    s.max_phi = 0.0;
    for (const auto& c : curves) s.max_phi = std::max(s.max_phi, *c.volume_fraction);
  }
  s.gap_upper = known ? std::log(std::max(1e-6, 1.0 - s.max_phi)) : std::log(1e3);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& c : curves) {
    const double phi = known ? *c.volume_fraction : 1.0;
    std::vector<std::pair<double, double>> pts;
    for (std::size_t i = 0; i < c.curve.size(); ++i) {
      if (!c.curve.usable(i)) {
        ++fit.n_flagged;
        continue;
      }
      const double sigma = c.curve.stress_Pa[i], eta = c.curve.relative_viscosity[i];
      if (!(std::isfinite(sigma) && sigma > 0.0 && std::isfinite(eta) && eta > 0.0)) {
        return make_error(ErrorCode::kInvalidArgument,
                          "Wyart-Cates fit: curve '{}' point {}: stress {} Pa, eta_r {}: "
                          "non-positive values cannot enter a fit in ln eta_r (flag them)",
                          c.curve.label, i, sigma, eta);
      }
      const double se = c.curve.relative_viscosity_stderr[i] / eta;
      const bool has_se = std::isfinite(se) && se > 0.0;
      s.all_weighted = s.all_weighted && has_se;
      s.points.push_back(
          Point{std::log(sigma), std::log(eta), has_se ? 1.0 / se : 1.0, phi, s.max_phi - phi});
      pts.emplace_back(std::log(sigma), std::log(eta));
      lo = std::min(lo, std::log(sigma));
      hi = std::max(hi, std::log(sigma));
    }
    if (phi > out.lead_phi && pts.size() >= 2) {
      out.lead_phi = phi;
      out.lead = std::move(pts);
    }
  }
  if (!s.all_weighted) {
    for (auto& p : s.points) p.sw = 1.0;
  }
  const std::size_t n_free = 3 + (options.fit_amplitude ? 1 : 0) + (options.fit_beta ? 1 : 0);
  fit.n_points = s.points.size();
  if (s.points.size() < n_free + 1 || out.lead.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "Wyart-Cates fit: {} usable points for {} free parameters (need at least {})",
                      s.points.size(), n_free, n_free + 1);
  }
  s.ln_sigma_lo = lo;
  s.ln_sigma_hi = hi;
  return out;
}

/// Starting gaps from the plateaus of the lead curve: 1 - phi/phi_J = sqrt(A/eta_r), so
/// gap = phi s / (1 - s); sigma* is set per start.
Params starting_params(Points& pts, bool known, const WyartCatesFitOptions& options) {
  const Setup& s = pts.s;
  auto& lead = pts.lead;
  std::sort(lead.begin(), lead.end());
  const std::size_t m = std::min<std::size_t>(3, lead.size());
  std::vector<double> low, high;
  for (std::size_t i = 0; i < m; ++i) {
    low.push_back(lead[i].second);
    high.push_back(lead[lead.size() - 1 - i].second);
  }
  auto gap_from = [&](double ln_eta) {
    const double sroot = std::clamp(std::sqrt(options.amplitude / std::exp(ln_eta)), 1e-4, 0.9);
    return (known ? pts.lead_phi : 1.0) * sroot / (1.0 - sroot);
  };
  const double gap_high = gap_from(std::max(median_of(high), median_of(low)));
  const double gap_low = gap_from(median_of(low));
  const double head = s.max_phi - (known ? pts.lead_phi : 1.0);
  Params start;
  start.gaps[0] =
      std::clamp(std::log(std::max(gap_high - head, 1e-4)), std::log(1e-6), s.gap_upper);
  start.gaps[1] =
      std::clamp(std::log(std::max(gap_low - gap_high, 1e-3)), std::log(1e-6), s.gap_upper);
  start.ln_a = std::log(options.amplitude);
  start.beta = options.beta;
  return start;
}

/// The reported parameters from the final solution and its covariance (scaled by the reduced
/// chi2, at least 1 with stderr weights): sigma*, phi_0 and phi_m (or their ratios to phi when
/// phi is unknown), amplitude and beta.
void report_parameters(const Setup& s, const Params& p, std::span<const WcCurve> curves,
                       const WyartCatesFitOptions& options, const std::vector<double>& cov,
                       bool cov_ok, double final_cost, WyartCatesFit& fit) {
  const bool known = s.known_phi;
  const bool free_a = options.fit_amplitude;
  const bool free_b = options.fit_beta;
  const std::size_t n_free = 3 + (free_a ? 1 : 0) + (free_b ? 1 : 0);
  const std::size_t k = n_free;
  const double chi2 = 2.0 * final_cost;
  const std::size_t dof = s.points.size() - n_free;
  const double red = chi2 / static_cast<double>(dof);
  const double scale = s.all_weighted ? std::max(1.0, red) : red;
  auto v = [&](std::size_t i, std::size_t j) { return cov_ok ? cov[i * k + j] * scale : 0.0; };
  auto push = [&](std::string name, double value, double var, bool fixed, std::string unit) {
    FittedParameter fp{std::move(name), value, 0.0, cov_ok && !fixed, fixed, std::move(unit)};
    if (fp.has_stderr) fp.stderr_value = std::sqrt(std::max(0.0, var));
    fit.parameters.push_back(std::move(fp));
  };
  const double sigma_star = std::exp(p.ln_sigma_star);
  const double em = std::exp(p.gaps[0]), e0 = std::exp(p.gaps[1]);
  push("sigma_star_Pa", sigma_star, sigma_star * sigma_star * v(0, 0), false, "Pa");
  fit.params.sigma_star_Pa = sigma_star;
  fit.params.amplitude = std::exp(p.ln_a);
  fit.params.beta = p.beta;
  fit.params.form = options.form;
  if (known) {
    const double phi_m = s.max_phi + em;
    const double phi_0 = phi_m + e0;
    push("phi_0", phi_0, em * em * v(1, 1) + e0 * e0 * v(2, 2) + 2.0 * em * e0 * v(1, 2), false,
         "");
    push("phi_m", phi_m, em * em * v(1, 1), false, "");
    fit.params.phi_0 = phi_0;
    fit.params.phi_m = phi_m;
    fit.phi_over_phi_0 = *curves.front().volume_fraction / phi_0;
    fit.phi_over_phi_m = *curves.front().volume_fraction / phi_m;
  } else {
    const double d = 1.0 + em + e0;
    const double xm = 1.0 / (1.0 + em), x0 = 1.0 / d;
    const double dxm = -em * xm * xm;
    const double dx0m = -em / (d * d), dx00 = -e0 / (d * d);
    push("phi_over_phi_0", x0,
         dx0m * dx0m * v(1, 1) + dx00 * dx00 * v(2, 2) + 2.0 * dx0m * dx00 * v(1, 2), false, "");
    push("phi_over_phi_m", xm, dxm * dxm * v(1, 1), false, "");
    fit.phi_over_phi_0 = x0;
    fit.phi_over_phi_m = xm;
    // phi_0/phi_m are not determined; report them as if phi = 1 would be misleading, so params
    // carry the ratios' reciprocals (phi_J in units of phi).
    fit.params.phi_0 = 1.0 / x0 > 1.0 / xm ? std::min(0.999, 1.0 / x0) : 0.999;
    fit.params.phi_m = std::min(fit.params.phi_0 * 0.999, 1.0 / xm);
  }
  const std::size_t ia = 3;
  push("amplitude", std::exp(p.ln_a), free_a ? std::exp(2.0 * p.ln_a) * v(ia, ia) : 0.0, !free_a,
       "");
  if (options.form == flow::FrictionFraction::kStretched) {
    const std::size_t ib = free_a ? 4 : 3;
    push("beta", p.beta, free_b ? v(ib, ib) : 0.0, !free_b, "");
  }
}

/// The rms ln residual (unweighted) and the warnings: starts that disagree, sigma* outside the
/// data, gaps at their bounds, no convergence.
void diagnose(const Setup& s, const Params& p, const std::vector<Run>& runs,
              const WyartCatesFitOptions& options, double se_ln, double best_cost,
              WyartCatesFit& fit) {
  const bool known = s.known_phi;
  const double lo = s.ln_sigma_lo, hi = s.ln_sigma_hi;
  const double em = std::exp(p.gaps[0]), e0 = std::exp(p.gaps[1]);
  const double sigma_star = std::exp(p.ln_sigma_star);
  double ss = 0.0;
  for (const auto& pt : s.points) {
    const double x = pt.ln_sigma - p.ln_sigma_star;
    const double omf = flow::detail::one_minus_friction_fraction(x, p.beta, options.form);
    const double r =
        pt.ln_eta - flow::detail::ln_relative_viscosity(p.ln_a, pt.phi, pt.head_gap + em, e0, omf);
    ss += r * r;
  }
  fit.rms_ln_residual = std::sqrt(ss / static_cast<double>(s.points.size()));
  for (const auto& r : runs) {
    const double dl = std::abs(r.params.ln_sigma_star - p.ln_sigma_star);
    if (r.summary.final_cost <= best_cost * (1.0 + options.disagreement_cost_tolerance) + 1e-12 &&
        dl > std::max(3.0 * se_ln, std::log(1.2))) {
      fit.starts_disagree = true;
      fit.warnings.push_back(fmt::format(
          "starts disagree: sigma* = {:.4g} Pa (cost {:.4g}) and {:.4g} Pa (cost {:.4g}) fit about "
          "equally well; the data do not pin sigma* down",
          sigma_star, best_cost, std::exp(r.params.ln_sigma_star), r.summary.final_cost));
      break;
    }
  }
  if (p.ln_sigma_star < lo || p.ln_sigma_star > hi) {
    fit.warnings.push_back(fmt::format(
        "sigma* = {:.4g} Pa lies outside the measured stresses [{:.4g}, {:.4g}] Pa (extrapolated)",
        sigma_star, std::exp(lo), std::exp(hi)));
  }
  for (int g = 0; g < 2; ++g) {
    if (p.gaps[g] <= std::log(1e-7) + 1e-9 || p.gaps[g] >= s.gap_upper - 1e-9) {
      fit.warnings.push_back(fmt::format(
          "{} at its bound: the data do not constrain it",
          g == 0 ? (known ? "phi_m" : "phi/phi_m") : (known ? "phi_0 - phi_m" : "phi/phi_0")));
    }
  }
  if (!fit.solver.converged) {
    fit.warnings.push_back("the best start did not converge: " + fit.solver.message);
  }
}

}  // namespace

// Points -> starting parameters -> n_starts solves spread over the measured stresses -> the
// best solved again for its covariance -> reported parameters -> diagnosis.
Expected<WyartCatesFit> fit_wyart_cates(std::span<const WcCurve> curves,
                                        const WyartCatesFitOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  if (curves.empty()) return make_error(ErrorCode::kInvalidArgument, "Wyart-Cates fit: no curves");
  const bool known = curves.front().volume_fraction.has_value();
  WyartCatesFit fit;
  fit.volume_fractions_known = known;
  fit.n_curves = curves.size();
  SHEARREV_ASSIGN_OR_RETURN(Points pts, collect_points(curves, known, options, fit));
  const Setup& s = pts.s;
  const double lo = s.ln_sigma_lo, hi = s.ln_sigma_hi;
  const Params start = starting_params(pts, known, options);

  ceres::Solver::Options solver_options = detail::quiet_solver_options(options.max_iterations);
  std::vector<Run> runs;
  for (std::size_t k = 0; k < options.n_starts; ++k) {
    const double t =
        options.n_starts == 1 ? 0.5 : static_cast<double>(k) / (options.n_starts - 1.0);
    Run run;
    run.params = start;
    run.params.ln_sigma_star = lo + t * (hi - lo);
    ceres::Problem problem;
    build(problem, s, options, run.params);
    ceres::Solve(solver_options, &problem, &run.summary);
    fit.starts.push_back(WcStart{std::exp(lo + t * (hi - lo)), std::exp(run.params.ln_sigma_star),
                                 run.summary.final_cost,
                                 run.summary.termination_type == ceres::CONVERGENCE});
    runs.push_back(run);
  }
  std::size_t best = 0;
  for (std::size_t k = 1; k < runs.size(); ++k) {
    if (runs[k].summary.final_cost < runs[best].summary.final_cost) best = k;
  }
  // Final solve from the best parameters, to own a problem for the covariance.
  Params p = runs[best].params;
  ceres::Problem problem;
  build(problem, s, options, p);
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  fit.solver = detail::summarize(summary);
  fit.solver.iterations += static_cast<int>(runs[best].summary.iterations.size());
  fit.solver.initial_cost = runs[best].summary.initial_cost;

  std::vector<const double*> blocks = {&p.ln_sigma_star, p.gaps};
  std::vector<int> sizes = {1, 2};
  if (options.fit_amplitude) {
    blocks.push_back(&p.ln_a);
    sizes.push_back(1);
  }
  if (options.fit_beta) {
    blocks.push_back(&p.beta);
    sizes.push_back(1);
  }
  std::vector<double> cov;
  const bool cov_ok = detail::covariance(problem, blocks, sizes, cov);
  if (!cov_ok) {
    fit.warnings.push_back("covariance not available (rank-deficient Jacobian): no stderr");
  }
  report_parameters(s, p, curves, options, cov, cov_ok, summary.final_cost, fit);
  const std::size_t n_free = 3 + (options.fit_amplitude ? 1 : 0) + (options.fit_beta ? 1 : 0);
  const double chi2 = 2.0 * summary.final_cost;
  const double red = chi2 / static_cast<double>(s.points.size() - n_free);
  const double scale = s.all_weighted ? std::max(1.0, red) : red;
  const double se_ln = cov_ok ? std::sqrt(std::max(0.0, cov[0] * scale)) : 0.0;
  diagnose(s, p, runs, options, se_ln, summary.final_cost, fit);
  for (const auto& fp : fit.parameters) {
    if (!std::isfinite(fp.value) || !std::isfinite(fp.stderr_value)) {
      return make_error(ErrorCode::kNumerical, "Wyart-Cates fit: parameter {} is not finite",
                        fp.name);
    }
  }
  return fit;
}

}  // namespace shearrev::fit
