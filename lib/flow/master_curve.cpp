#include "flow/master_curve.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace shearrev::flow {

Expected<ChannelPoints> channel_points(std::string label, double temperature_C, const Channel& x,
                                       const Channel& y, const Channel* y2) {
  const std::size_t n = x.samples.size();
  if (y.samples.size() != n || (y2 != nullptr && y2->samples.size() != n)) {
    return make_error(ErrorCode::kParse,
                      "channels '{}' ({} samples) and '{}' ({}) differ in length", x.name, n,
                      y.name, y.samples.size());
  }
  ChannelPoints out;
  out.state.label = std::move(label);
  out.state.temperature_C = temperature_C;
  const Channel* channels[3] = {&x, &y, y2};
  std::vector<std::size_t> bad[3];
  for (std::size_t i = 0; i < n; ++i) {
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      if (channels[k] == nullptr) continue;
      const double v = channels[k]->samples[i];
      if (std::isfinite(v) && v > 0.0) continue;
      bad[k].push_back(i);
      ok = false;
    }
    if (!ok) {
      ++out.n_left_out;
      continue;
    }
    out.state.x.push_back(x.samples[i]);
    out.state.y.push_back(y.samples[i]);
    if (y2 != nullptr) out.state.y2.push_back(y2->samples[i]);
  }
  for (int k = 0; k < 3; ++k) {
    if (!bad[k].empty()) out.left_out.push_back({channels[k]->name, std::move(bad[k])});
  }
  return out;
}

ShiftState shift_state(const RelativeViscosityCurve& curve) {
  ShiftState s;
  s.label = curve.label;
  s.temperature_C = curve.temperature_C;
  for (std::size_t i = 0; i < curve.size(); ++i) {
    if (!curve.usable(i)) continue;
    s.x.push_back(curve.stress_Pa[i]);
    s.y.push_back(curve.relative_viscosity[i]);
    const double se = curve.relative_viscosity_stderr[i] / curve.relative_viscosity[i];
    s.y_relative_stderr.push_back(std::isfinite(se) && se > 0.0 ? se : kNaN);
  }
  return s;
}

std::vector<ShiftState> merge_same_temperature(std::span<const ShiftState> states,
                                               double tolerance_K, std::vector<std::size_t>* into) {
  std::vector<ShiftState> merged;
  if (into != nullptr) into->clear();
  const auto append = [](std::vector<double>& to, const std::vector<double>& from) {
    to.insert(to.end(), from.begin(), from.end());
  };
  for (const ShiftState& s : states) {
    std::optional<std::size_t> target;
    for (std::size_t k = 0; k < merged.size(); ++k) {
      if (std::abs(merged[k].temperature_C - s.temperature_C) <= tolerance_K) target = k;
    }
    if (!target) {
      merged.push_back(s);
      if (into != nullptr) into->push_back(merged.size() - 1);
      continue;
    }
    ShiftState& m = merged[*target];
    m.label += " + " + s.label;
    append(m.x, s.x);
    append(m.y, s.y);
    append(m.y2, s.y2);
    append(m.y_relative_stderr, s.y_relative_stderr);
    append(m.y2_relative_stderr, s.y2_relative_stderr);
    if (into != nullptr) into->push_back(*target);
  }
  return merged;
}

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLn10 = 2.302585092994046;

/// A state in log coordinates: one LogCurve per y channel, all on the same x.
struct StateData {
  std::vector<LogCurve> channels;
  [[nodiscard]] const std::vector<double>& x() const { return channels.front().log10_x; }
};

/// Piecewise-linear interpolation of y and of dy; false outside [x_front, x_back].
bool interpolate(const LogCurve& c, double x, double& y, double& dy) {
  const auto& xs = c.log10_x;
  if (xs.size() < 2 || x < xs.front() || x > xs.back()) return false;
  auto it = std::upper_bound(xs.begin(), xs.end(), x);
  std::size_t hi = static_cast<std::size_t>(it - xs.begin());
  if (hi == xs.size()) hi = xs.size() - 1;
  const std::size_t lo = hi - 1;
  const double t = (x - xs[lo]) / (xs[hi] - xs[lo]);
  y = (1.0 - t) * c.log10_y[lo] + t * c.log10_y[hi];
  dy = std::hypot((1.0 - t) * c.log10_y_stderr[lo], t * c.log10_y_stderr[hi]);
  return true;
}

double median_spacing(const std::vector<double>& x) {
  std::vector<double> d;
  for (std::size_t i = 1; i < x.size(); ++i) d.push_back(x[i] - x[i - 1]);
  if (d.empty()) return 1.0;
  auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid;
}

struct PairEval {
  double cost = kInf;  ///< mean weighted squared residual over the overlap
  double db = 0.0;     ///< log10 b_hi - log10 b_lo at this da
  std::size_t n = 0;
};

/// Matches `hi` shifted by da (log10 a_hi - log10 a_lo) onto `lo`, both directions.
PairEval pair_cost(const StateData& lo, const StateData& hi, double da, bool vertical,
                   std::size_t min_overlap) {
  double sw = 0.0, swr = 0.0, swrr = 0.0;
  std::size_t n = 0;
  for (std::size_t c = 0; c < lo.channels.size(); ++c) {
    const LogCurve& a = lo.channels[c];
    const LogCurve& b = hi.channels[c];
    double yi = 0.0, di = 0.0;
    for (std::size_t p = 0; p < b.log10_x.size(); ++p) {
      if (!interpolate(a, b.log10_x[p] + da, yi, di)) continue;
      const double r = b.log10_y[p] - yi;
      const double w = 1.0 / (b.log10_y_stderr[p] * b.log10_y_stderr[p] + di * di);
      sw += w;
      swr += w * r;
      swrr += w * r * r;
      ++n;
    }
    for (std::size_t p = 0; p < a.log10_x.size(); ++p) {
      if (!interpolate(b, a.log10_x[p] - da, yi, di)) continue;
      const double r = yi - a.log10_y[p];
      const double w = 1.0 / (a.log10_y_stderr[p] * a.log10_y_stderr[p] + di * di);
      sw += w;
      swr += w * r;
      swrr += w * r * r;
      ++n;
    }
  }
  PairEval e;
  e.n = n;
  if (n < min_overlap || sw <= 0.0) return e;
  e.db = vertical ? swr / sw : 0.0;
  // sum w (r - db)^2 = swrr - 2 db swr + db^2 sw. Every point left outside the overlap costs
  // kMissingPointCost (a 2-sigma miss): a plain mean over the overlap would let two flat
  // plateaus "match" at a sliver of overlap as well as the true superposition does.
  constexpr double kMissingPointCost = 4.0;
  std::size_t n_max = 0;
  for (std::size_t c = 0; c < lo.channels.size(); ++c) {
    n_max += lo.channels[c].log10_x.size() + hi.channels[c].log10_x.size();
  }
  const double chi2 = std::max(0.0, swrr - 2.0 * e.db * swr + e.db * e.db * sw);
  e.cost = (chi2 + kMissingPointCost * static_cast<double>(n_max - n)) / static_cast<double>(n_max);
  return e;
}

/// Best relative shift of `hi` against `lo`: grid, then golden section.
Expected<PairEval> match_pair(const StateData& lo, const StateData& hi, const std::string& lo_name,
                              const std::string& hi_name, const MasterCurveOptions& o,
                              double& da_out) {
  if (!o.horizontal) {
    da_out = 0.0;
    PairEval e = pair_cost(lo, hi, 0.0, o.vertical, o.min_overlap_points);
    if (!std::isfinite(e.cost)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "master curve: states '{}' and '{}' overlap in only {} points (need {}) "
                        "and horizontal shifting is off",
                        lo_name, hi_name, e.n, o.min_overlap_points);
    }
    return e;
  }
  if (!o.vertical) {
    // Horizontal shifts can only superpose curves whose y ranges overlap.
    auto count_inside = [](const LogCurve& from, const LogCurve& into) {
      // Plain variables, not a structured binding: clang 14 (the fuzz build) cannot capture one.
      const auto range = std::minmax_element(into.log10_y.begin(), into.log10_y.end());
      const double mn = *range.first;
      const double mx = *range.second;
      return static_cast<std::size_t>(std::count_if(from.log10_y.begin(), from.log10_y.end(),
                                                    [&](double y) { return y >= mn && y <= mx; }));
    };
    const std::size_t inside =
        count_inside(hi.channels[0], lo.channels[0]) + count_inside(lo.channels[0], hi.channels[0]);
    if (inside < o.min_overlap_points) {
      return make_error(ErrorCode::kInvalidArgument,
                        "master curve: states '{}' and '{}' share no y range ({} points of one lie "
                        "within the other's, need {}): horizontal shifting cannot superpose them "
                        "(allow a vertical shift?)",
                        lo_name, hi_name, inside, o.min_overlap_points);
    }
  }
  const double lo_bound = std::max(-o.max_abs_log10_shift, lo.x().front() - hi.x().back());
  const double hi_bound = std::min(o.max_abs_log10_shift, lo.x().back() - hi.x().front());
  if (!(hi_bound >= lo_bound)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "master curve: states '{}' and '{}' cannot overlap within +-{} decades",
                      lo_name, hi_name, o.max_abs_log10_shift);
  }
  double h = 0.5 * std::min(median_spacing(lo.x()), median_spacing(hi.x()));
  std::size_t n_grid = static_cast<std::size_t>(std::ceil((hi_bound - lo_bound) / h)) + 1;
  n_grid = std::clamp<std::size_t>(n_grid, 2, 2000);
  h = (hi_bound - lo_bound) / static_cast<double>(n_grid - 1);
  double best_da = 0.0;
  PairEval best;
  for (std::size_t k = 0; k < n_grid; ++k) {
    const double da = lo_bound + h * static_cast<double>(k);
    PairEval e = pair_cost(lo, hi, da, o.vertical, o.min_overlap_points);
    if (e.cost < best.cost) {
      best = e;
      best_da = da;
    }
  }
  if (!std::isfinite(best.cost)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "master curve: states '{}' and '{}' never overlap in {} points within "
                      "+-{} decades",
                      lo_name, hi_name, o.min_overlap_points, o.max_abs_log10_shift);
  }
  // Golden-section refinement inside the best grid cell's neighbourhood.
  double a = std::max(lo_bound, best_da - h), b = std::min(hi_bound, best_da + h);
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - g * (b - a), d = a + g * (b - a);
  PairEval fc = pair_cost(lo, hi, c, o.vertical, o.min_overlap_points);
  PairEval fd = pair_cost(lo, hi, d, o.vertical, o.min_overlap_points);
  for (int it = 0; it < 40 && b - a > 1e-7; ++it) {
    if (fc.cost < fd.cost) {
      b = d;
      d = c;
      fd = fc;
      c = b - g * (b - a);
      fc = pair_cost(lo, hi, c, o.vertical, o.min_overlap_points);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + g * (b - a);
      fd = pair_cost(lo, hi, d, o.vertical, o.min_overlap_points);
    }
  }
  if (fc.cost < best.cost) {
    best = fc;
    best_da = c;
  }
  if (fd.cost < best.cost) {
    best = fd;
    best_da = d;
  }
  da_out = best_da;
  return best;
}

/// Uniform cubic B-spline on [x0, x0 + n_int h]: basis values and x-derivatives at x for the
/// four coefficients starting at `first`; extrapolates with the end polynomials.
struct SplineBasis {
  double x0 = 0.0, h = 1.0;
  int n_int = 1;
  [[nodiscard]] int n_coef() const { return n_int + 3; }
  void eval(double x, int& first, double b[4], double db[4]) const {
    const double u = (x - x0) / h;
    int i = static_cast<int>(std::floor(u));
    i = std::clamp(i, 0, n_int - 1);
    const double t = u - i;
    const double s = 1.0 - t;
    b[0] = s * s * s / 6.0;
    b[1] = (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0;
    b[2] = (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0;
    b[3] = t * t * t / 6.0;
    db[0] = -0.5 * s * s / h;
    db[1] = (1.5 * t * t - 2.0 * t) / h;
    db[2] = (-1.5 * t * t + t + 0.5) / h;
    db[3] = 0.5 * t * t / h;
    first = i;
  }
};

/// The joint problem: shifts of the free states plus spline coefficients per channel.
struct JointProblem {
  const std::vector<StateData>* states = nullptr;
  std::vector<int> a_index, b_index;  // parameter index per state, -1 = fixed at 0
  int n_shift = 0;
  SplineBasis basis;
  std::vector<double> penalty_sqrt;  // per channel
  std::size_t n_data = 0;

  [[nodiscard]] int n_channels() const { return static_cast<int>(states->front().channels.size()); }
  [[nodiscard]] int n_params() const { return n_shift + n_channels() * basis.n_coef(); }
  [[nodiscard]] int n_penalty_rows() const {
    return n_channels() * std::max(0, basis.n_coef() - 2);
  }

  /// Residuals (data first, then penalty rows) and Jacobian at theta.
  void evaluate(const Eigen::VectorXd& theta, Eigen::VectorXd& r, Eigen::MatrixXd* jac) const {
    const int np = n_params();
    const int nc = basis.n_coef();
    r.resize(static_cast<Eigen::Index>(n_data) + n_penalty_rows());
    if (jac) jac->setZero(r.size(), np);
    Eigen::Index row = 0;
    for (std::size_t s = 0; s < states->size(); ++s) {
      const double a = a_index[s] >= 0 ? theta[a_index[s]] : 0.0;
      const double bv = b_index[s] >= 0 ? theta[b_index[s]] : 0.0;
      const auto& st = (*states)[s];
      for (int ch = 0; ch < n_channels(); ++ch) {
        const LogCurve& c = st.channels[static_cast<std::size_t>(ch)];
        const int coef0 = n_shift + ch * nc;
        for (std::size_t p = 0; p < c.log10_x.size(); ++p, ++row) {
          int first = 0;
          double b[4], db[4];
          basis.eval(c.log10_x[p] + a, first, b, db);
          double model = 0.0, slope = 0.0;
          for (int k = 0; k < 4; ++k) {
            model += b[k] * theta[coef0 + first + k];
            slope += db[k] * theta[coef0 + first + k];
          }
          const double inv = 1.0 / c.log10_y_stderr[p];
          r[row] = (c.log10_y[p] - bv - model) * inv;
          if (jac) {
            if (a_index[s] >= 0) (*jac)(row, a_index[s]) = -slope * inv;
            if (b_index[s] >= 0) (*jac)(row, b_index[s]) = -inv;
            for (int k = 0; k < 4; ++k) (*jac)(row, coef0 + first + k) = -b[k] * inv;
          }
        }
      }
    }
    for (int ch = 0; ch < n_channels(); ++ch) {
      const int coef0 = n_shift + ch * nc;
      const double w = penalty_sqrt[static_cast<std::size_t>(ch)];
      for (int j = 1; j + 1 < nc; ++j, ++row) {
        r[row] = w * (theta[coef0 + j - 1] - 2.0 * theta[coef0 + j] + theta[coef0 + j + 1]);
        if (jac) {
          (*jac)(row, coef0 + j - 1) = w;
          (*jac)(row, coef0 + j) = -2.0 * w;
          (*jac)(row, coef0 + j + 1) = w;
        }
      }
    }
  }
};

std::vector<LogCurve> shifted_channel(const std::vector<StateData>& states, std::size_t ch,
                                      const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<LogCurve> out;
  for (std::size_t s = 0; s < states.size(); ++s) {
    LogCurve c = states[s].channels[ch];
    for (double& x : c.log10_x) x += a[s];
    for (double& y : c.log10_y) y -= b[s];
    out.push_back(std::move(c));
  }
  return out;
}

/// Weighted least squares y = c0 + c1 z; returns {c0, c1, var(c0)} (variance scaled by the
/// reduced chi^2 when n > 2).
struct Line {
  double c0 = 0.0, c1 = 0.0, var_c0 = 0.0;
  bool ok = false;
};
Line weighted_line(const std::vector<double>& z, const std::vector<double>& y,
                   const std::vector<double>& w) {
  Line l;
  const std::size_t n = z.size();
  if (n < 2) return l;
  double sw = 0, sz = 0, szz = 0, sy = 0, szy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sw += w[i];
    sz += w[i] * z[i];
    szz += w[i] * z[i] * z[i];
    sy += w[i] * y[i];
    szy += w[i] * z[i] * y[i];
  }
  const double det = sw * szz - sz * sz;
  if (!(det > 0.0)) return l;
  l.c0 = (szz * sy - sz * szy) / det;
  l.c1 = (sw * szy - sz * sy) / det;
  l.var_c0 = szz / det;
  if (n > 2) {
    double chi2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double r = y[i] - l.c0 - l.c1 * z[i];
      chi2 += w[i] * r * r;
    }
    l.var_c0 *= chi2 / static_cast<double>(n - 2);
  }
  l.ok = true;
  return l;
}

/// The weights l of weighted_line's intercept as a linear function of y: c0 = l^T y.
Eigen::VectorXd intercept_weights(const std::vector<double>& z, const std::vector<double>& w) {
  double sw = 0, sz = 0, szz = 0;
  for (std::size_t i = 0; i < z.size(); ++i) {
    sw += w[i];
    sz += w[i] * z[i];
    szz += w[i] * z[i] * z[i];
  }
  const double det = sw * szz - sz * sz;
  Eigen::VectorXd l(static_cast<Eigen::Index>(z.size()));
  for (std::size_t i = 0; i < z.size(); ++i)
    l[static_cast<Eigen::Index>(i)] = w[i] * (szz - sz * z[i]) / det;
  return l;
}

double shift_weight(double stderr_value) {
  const double s = std::max(stderr_value, 1e-4);  // the reference state has stderr 0
  return 1.0 / (s * s);
}

}  // namespace

Status MasterCurveOptions::validate() const {
  auto bad = [](const char* field, double v, const char* rule) {
    return make_error(ErrorCode::kInvalidArgument, "master curve options: {} = {} {}", field, v,
                      rule);
  };
  if (!horizontal && !vertical) {
    return make_error(ErrorCode::kInvalidArgument,
                      "master curve options: neither horizontal nor vertical shifts requested");
  }
  if (reference_temperature_C && !std::isfinite(*reference_temperature_C)) {
    return bad("reference_temperature_C", *reference_temperature_C, "must be finite");
  }
  if (!(std::isfinite(max_abs_log10_shift) && max_abs_log10_shift > 0.0)) {
    return bad("max_abs_log10_shift", max_abs_log10_shift, "must be > 0");
  }
  if (min_overlap_points < 2) {
    return bad("min_overlap_points", static_cast<double>(min_overlap_points), "must be >= 2");
  }
  if (!(std::isfinite(log10_uncertainty) && log10_uncertainty >= 0.0)) {
    return bad("log10_uncertainty", log10_uncertainty, "must be >= 0");
  }
  if (!(std::isfinite(knots_per_decade) && knots_per_decade > 0.0)) {
    return bad("knots_per_decade", knots_per_decade, "must be > 0");
  }
  if (!(std::isfinite(smoothing) && smoothing >= 0.0))
    return bad("smoothing", smoothing, "must be >= 0");
  if (max_iterations < 1) return bad("max_iterations", max_iterations, "must be >= 1");
  return Status::ok();
}

double WlfFit::log10_aT(double temperature_C) const {
  const double dt = temperature_C - T_ref_C;
  if (!valid || !(C2_K + dt > 0.0)) return kNaN;
  return -C1 * dt / (C2_K + dt);
}

double ArrheniusShiftFit::log10_aT(double temperature_C) const {
  if (!valid) return kNaN;
  return Ea_over_R_K / kLn10 *
         (1.0 / (temperature_C + kZeroCelsiusInKelvin) - 1.0 / (T_ref_C + kZeroCelsiusInKelvin));
}

namespace {

/// Shifts handed to a shift-factor law: log10 a_T of states at temperatures t_C, measured
/// relative to a state at t_anchor_C (whose own shift is exactly 0 and not listed), with their
/// full covariance. The laws are fitted by generalised least squares (chi^2 = r^T C^-1 r, r the
/// residuals): the shifts of one master curve are correlated - every one carries the anchor
/// state's noise, and neighbours share spline coefficients - so weighting them as independent
/// gives parameter standard errors several times too small (measured: WLF C1 off by ~7 of such
/// a stderr on 7 synthetic states).
struct LawData {
  std::vector<double> t_C;   ///< [degC]
  std::vector<double> y;     ///< log10 a_T relative to the anchor
  Eigen::MatrixXd cov;       ///< covariance of y
  double t_anchor_C = kNaN;  ///< [degC]
  double t_ref_C = kNaN;     ///< [degC], where the law's log10 a_T = 0
  bool full_covariance = false;
};

/// Shifts as the caller gives them: relative to T_ref, states at T_ref left out, independent.
LawData diagonal_law_data(std::span<const StateShift> shifts, double t_ref) {
  LawData d;
  d.t_anchor_C = d.t_ref_C = t_ref;
  std::vector<double> var;
  for (const auto& s : shifts) {
    if (!std::isfinite(s.temperature_C) || std::abs(s.temperature_C - t_ref) < 1e-9) continue;
    d.t_C.push_back(s.temperature_C);
    d.y.push_back(s.log10_aT);
    const double e = std::max(s.log10_aT_stderr, 1e-4);  // a state at T_ref has stderr 0
    var.push_back(e * e);
  }
  d.cov = Eigen::VectorXd::Map(var.data(), static_cast<Eigen::Index>(var.size())).asDiagonal();
  return d;
}

/// The whitening factor L of cov = L L^T (a small ridge when cov is singular to rounding).
bool whitening(const Eigen::MatrixXd& cov, Eigen::LLT<Eigen::MatrixXd>& llt, std::string& note) {
  llt.compute(cov);
  if (llt.info() == Eigen::Success) return true;
  Eigen::MatrixXd ridged = cov;
  ridged.diagonal().array() += 1e-8;  // stderr floor 1e-4 decades, as for independent shifts
  llt.compute(ridged);
  if (llt.info() == Eigen::Success) {
    note = "shift covariance singular: a 1e-4 decade floor added";
    return true;
  }
  return false;
}

/// The one Levenberg-Marquardt loop of this file, for the joint shift + spline fit (step 2) and
/// the WLF law (step 4): minimises |r(theta)|^2, r already whitened, with the damped normal
/// equations (J^T J + mu diag(J^T J) + eps) step = -J^T r, mu divided by 3 on an accepted step
/// and multiplied by 4 on a rejected one. Hand-written because lib/flow sits below lib/fit, the
/// only module that sees Ceres (ARCHITECTURE.md), and the problems are small and dense.
struct LmSettings {
  double initial_damping = 1e-4;      ///< mu at the start
  int max_iterations = 200;           ///< outer iterations, >= 1
  double relative_tolerance = 1e-12;  ///< converged when a step lowers the cost by less than
                                      ///< this times (1 + cost), or no step lowers it
  Eigen::Index capped_begin = 0;      ///< parameters [begin, begin + count) move at most max_step
  Eigen::Index capped_count = 0;      ///< per iteration (0: no cap)
  double max_step = 0.0;
};
struct LmOutcome {
  double cost = 0.0;  ///< |r|^2 at theta
  int iterations = 0;
  bool converged = false;
};
/// `residuals(theta, r, jac)` fills r (and the Jacobian dr/dtheta when jac is not null). On
/// return theta is the minimiser, r and jac are evaluated there.
template <typename Residuals>
LmOutcome levenberg_marquardt(const Residuals& residuals, const LmSettings& settings,
                              Eigen::VectorXd& theta, Eigen::VectorXd& r, Eigen::MatrixXd& jac) {
  const Eigen::Index np = theta.size();
  LmOutcome out;
  residuals(theta, r, &jac);
  double& cost = out.cost;
  cost = r.squaredNorm();
  double mu = settings.initial_damping;
  int& it = out.iterations;
  for (; it < settings.max_iterations; ++it) {
    const Eigen::MatrixXd h = jac.transpose() * jac;
    const Eigen::VectorXd g = jac.transpose() * r;
    bool accepted = false;
    double decrease = 0.0;
    while (mu < 1e12) {
      Eigen::MatrixXd aug = h;
      aug.diagonal() += mu * h.diagonal() +
                        Eigen::VectorXd::Constant(np, 1e-14 * (1.0 + h.diagonal().maxCoeff()));
      Eigen::VectorXd step = -aug.ldlt().solve(g);
      const double max_capped_step =
          settings.capped_count > 0
              ? step.segment(settings.capped_begin, settings.capped_count).cwiseAbs().maxCoeff()
              : 0.0;
      if (max_capped_step > settings.max_step) step *= settings.max_step / max_capped_step;
      const Eigen::VectorXd trial = theta + step;
      Eigen::VectorXd rt;
      residuals(trial, rt, nullptr);
      const double ct = rt.squaredNorm();
      if (std::isfinite(ct) && ct <= cost) {
        decrease = cost - ct;
        theta = trial;
        cost = ct;
        residuals(theta, r, &jac);
        mu = std::max(1e-12, mu / 3.0);
        accepted = true;
        break;
      }
      mu *= 4.0;
    }
    if (!accepted || decrease <= settings.relative_tolerance * (1.0 + cost)) {
      out.converged = true;
      break;
    }
  }
  return out;
}

/// Covariance scale of a GLS fit: max(1, chi^2/dof) - never below what the shift errors imply,
/// inflated when the law does not describe the shifts (as fit_eta0 does).
double covariance_scale(double chi2, std::size_t n, std::size_t n_params) {
  if (n <= n_params) return 1.0;
  return std::max(1.0, chi2 / static_cast<double>(n - n_params));
}

/// The WLF law of a master curve's shifts. Not lib/fit's Ceres WLF (fit_eta0's Eta0ModelKind::kWlf)
/// for three reasons: (1) layering: build_master_curve in lib/flow returns the laws with the
/// shifts, and lib/flow may not include lib/fit (fit ──> flow, ARCHITECTURE.md); (2) the data: the
/// joint fit's anchor-relative log10 a_T, correlated (shared anchor noise, shared spline), fitted
/// by generalised least squares with their full covariance (residuals whitened by its Cholesky
/// factor; model W(T) - W(T_anchor)), where fit_eta0 fits ln eta0 of independent plateaus with
/// per-point weights, a free ln eta_ref, bounds and an optional T0 prior; (3) the covariance:
/// (J^T J)^-1 of the whitened residuals times max(1, chi^2/dof) here, Ceres' covariance of the
/// weighted residuals with fit_eta0's scaling there. What the two shared, a hand-written solver,
/// is now the file's one levenberg_marquardt (also the joint fit's).
WlfFit fit_wlf(const LawData& d) {
  WlfFit fit;
  fit.T_ref_C = d.t_ref_C;
  const std::size_t n = d.t_C.size();
  if (n < 2) {
    fit.note = "WLF needs at least 2 states besides the reference";
    return fit;
  }
  Eigen::LLT<Eigen::MatrixXd> llt;
  std::string whiten_note;
  if (!whitening(d.cov, llt, whiten_note)) {
    fit.note = "WLF: the shift covariance is not positive definite";
    return fit;
  }
  // Parameters (C1, q) with C2 = c2_floor + exp(q) so that C2 + T - T_ref > 0 for every state
  // and the anchor (the WLF pole stays below the coldest state). Model of a shift relative to
  // the anchor: W(T) - W(T_anchor), W(T) = -C1 (T - T_ref) / (C2 + T - T_ref). Start: the
  // "universal" C1 = 8.86, C2 = 101.6 K, refined by Levenberg-Marquardt.
  const double da = d.t_anchor_C - d.t_ref_C;
  double min_dt = da;
  for (double t : d.t_C) min_dt = std::min(min_dt, t - d.t_ref_C);
  const double c2_floor = std::max(0.0, -min_dt);
  Eigen::VectorXd p(2);
  p << 8.86, std::log(std::max(1.0, 101.6 - c2_floor));
  const auto ni = static_cast<Eigen::Index>(n);
  auto residuals = [&](const Eigen::VectorXd& q, Eigen::VectorXd& r, Eigen::MatrixXd* j) {
    const double c2 = c2_floor + std::exp(q[1]);
    Eigen::VectorXd raw(ni);
    Eigen::MatrixXd jraw(ni, 2);
    const double wa = da / (c2 + da);
    for (Eigen::Index k = 0; k < ni; ++k) {
      const double dt = d.t_C[static_cast<std::size_t>(k)] - d.t_ref_C;
      const double w = dt / (c2 + dt);
      // r = y - f, f = -C1 (w - wa); dr/dC1 = w - wa, dr/dq = -C1 (dt/den^2 - da/dena^2) e^q
      raw[k] = d.y[static_cast<std::size_t>(k)] + q[0] * (w - wa);
      jraw(k, 0) = w - wa;
      jraw(k, 1) =
          -q[0] * (dt / ((c2 + dt) * (c2 + dt)) - da / ((c2 + da) * (c2 + da))) * std::exp(q[1]);
    }
    r = llt.matrixL().solve(raw);
    if (j) *j = llt.matrixL().solve(jraw);
  };
  Eigen::VectorXd r;
  Eigen::MatrixXd jac;
  // q moves at most 2 (a factor e^2 in C2 - c2_floor) per iteration.
  const LmOutcome lm = levenberg_marquardt(residuals,
                                           LmSettings{.initial_damping = 1e-3,
                                                      .max_iterations = 200,
                                                      .relative_tolerance = 1e-14,
                                                      .capped_begin = 1,
                                                      .capped_count = 1,
                                                      .max_step = 2.0},
                                           p, r, jac);
  const double cost = lm.cost;
  const Eigen::Matrix2d h = jac.transpose() * jac;
  Eigen::FullPivLU<Eigen::Matrix2d> lu(h);
  if (!lu.isInvertible()) {
    fit.note = "WLF constants not identified by these shifts (singular curvature)";
    return fit;
  }
  const Eigen::Matrix2d cov = lu.inverse() * covariance_scale(cost, n, 2);
  const double e = std::exp(p[1]);
  fit.C1 = p[0];
  fit.C2_K = c2_floor + e;
  fit.C1_stderr = std::sqrt(std::max(0.0, cov(0, 0)));
  fit.C2_K_stderr = e * std::sqrt(std::max(0.0, cov(1, 1)));
  double ss = 0.0;
  const double wa = da / (fit.C2_K + da);
  for (std::size_t i = 0; i < n; ++i) {
    const double dt = d.t_C[i] - d.t_ref_C;
    const double rr = d.y[i] + fit.C1 * (dt / (fit.C2_K + dt) - wa);
    ss += rr * rr;
  }
  fit.rms_residual = std::sqrt(ss / static_cast<double>(n));
  fit.valid = std::isfinite(fit.C1) && std::isfinite(fit.C2_K) && std::isfinite(fit.C1_stderr) &&
              std::isfinite(fit.C2_K_stderr);
  if (!fit.valid) {
    fit.note = "WLF fit produced non-finite values";
    fit.C1 = fit.C2_K = fit.C1_stderr = fit.C2_K_stderr = 0.0;
  } else if (n == 2) {
    fit.note = "no spare degrees of freedom: stderr from the shift stderr only";
  } else if (fit.C2_K_stderr > fit.C2_K) {
    fit.note = "C2 poorly determined (stderr > value): the shifts barely curve in T";
  }
  if (fit.valid && !whiten_note.empty()) fit.note += (fit.note.empty() ? "" : "; ") + whiten_note;
  return fit;
}

ArrheniusShiftFit fit_arrhenius(const LawData& d) {
  ArrheniusShiftFit fit;
  fit.T_ref_C = d.t_ref_C;
  const std::size_t n = d.t_C.size();
  if (n == 0) {
    fit.note = "Arrhenius needs at least 1 state besides the reference";
    return fit;
  }
  Eigen::LLT<Eigen::MatrixXd> llt;
  std::string whiten_note;
  if (!whitening(d.cov, llt, whiten_note)) {
    fit.note = "Arrhenius: the shift covariance is not positive definite";
    return fit;
  }
  // Linear in E_a/R: y = (E_a/R) g, g = (1/T - 1/T_anchor)/ln 10; GLS in closed form.
  const auto ni = static_cast<Eigen::Index>(n);
  Eigen::VectorXd g(ni), y(ni);
  const double inv_anchor = 1.0 / (d.t_anchor_C + kZeroCelsiusInKelvin);
  for (Eigen::Index k = 0; k < ni; ++k) {
    const auto i = static_cast<std::size_t>(k);
    g[k] = (1.0 / (d.t_C[i] + kZeroCelsiusInKelvin) - inv_anchor) / kLn10;
    y[k] = d.y[i];
  }
  const Eigen::VectorXd gw = llt.matrixL().solve(g), yw = llt.matrixL().solve(y);
  const double gg = gw.squaredNorm();
  if (!(gg > 0.0)) {
    fit.note = "Arrhenius needs a state at another temperature than the anchor";
    return fit;
  }
  fit.Ea_over_R_K = gw.dot(yw) / gg;
  const double chi2 = (yw - fit.Ea_over_R_K * gw).squaredNorm();
  fit.Ea_over_R_K_stderr = std::sqrt(covariance_scale(chi2, n, 1) / gg);
  fit.rms_residual = std::sqrt((y - fit.Ea_over_R_K * g).squaredNorm() / static_cast<double>(n));
  fit.valid = std::isfinite(fit.Ea_over_R_K) && std::isfinite(fit.Ea_over_R_K_stderr);
  if (n == 1) fit.note = "one state besides the reference: stderr from its shift stderr";
  if (!whiten_note.empty()) fit.note += (fit.note.empty() ? "" : "; ") + whiten_note;
  return fit;
}

}  // namespace

WlfFit fit_wlf_shifts(std::span<const StateShift> shifts, double t_ref) {
  return fit_wlf(diagonal_law_data(shifts, t_ref));
}

ArrheniusShiftFit fit_arrhenius_shifts(std::span<const StateShift> shifts, double t_ref) {
  return fit_arrhenius(diagonal_law_data(shifts, t_ref));
}

std::string MasterCurveResult::brief_report() const {
  std::string out = fmt::format(
      "master curve: {} states, T_ref = {:g} C, {} after {} iterations, "
      "reduced chi2 = {:.3g}\n",
      shifts.size(), reference_temperature_C, converged ? "converged" : "NOT converged", iterations,
      reduced_chi2);
  for (std::size_t ch = 0; ch < quality_after.size(); ++ch) {
    auto s = [](const CollapseQuality& q) {
      return q.S ? fmt::format("{:.3g}", *q.S) : "undefined";
    };
    out += fmt::format("  channel {}: S before = {}, after = {}\n", ch + 1, s(quality_before[ch]),
                       s(quality_after[ch]));
  }
  for (const auto& s : shifts) {
    out += fmt::format(
        "  {:>12} T = {:7.2f} C  log10 aT = {:+.4f} +- {:.4f}  log10 bT = {:+.4f} +- "
        "{:.4f}\n",
        s.label, s.temperature_C, s.log10_aT, s.log10_aT_stderr, s.log10_bT, s.log10_bT_stderr);
  }
  if (wlf.valid) {
    out += fmt::format("  WLF: C1 = {:.4g} +- {:.2g}, C2 = {:.4g} +- {:.2g} K\n", wlf.C1,
                       wlf.C1_stderr, wlf.C2_K, wlf.C2_K_stderr);
  }
  if (arrhenius.valid) {
    out += fmt::format("  Arrhenius: Ea/R = {:.4g} +- {:.2g} K\n", arrhenius.Ea_over_R_K,
                       arrhenius.Ea_over_R_K_stderr);
  }
  for (const auto& w : warnings) out += "  warning: " + w + "\n";
  return out;
}

namespace {

/// Every state's curves in log coordinates, with their uncertainties (given, or the noise
/// estimated from the data); result.log10_noise and warnings filled.
Expected<std::vector<StateData>> log_data(std::span<const ShiftState> states,
                                          const MasterCurveOptions& options,
                                          MasterCurveResult& result) {
  const std::size_t n = states.size();
  const bool two = !states.front().y2.empty();
  std::vector<StateData> data(n);
  for (std::size_t s = 0; s < n; ++s) {
    const ShiftState& st = states[s];
    if ((st.y2.empty() == two)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "master curve: state '{}' {} a second y channel but state '{}' {}",
                        st.label, two ? "lacks" : "has", states.front().label,
                        two ? "has one" : "does not");
    }
    if (two && st.y2.size() != st.x.size()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "master curve: state '{}': {} x values but {} y2 values", st.label,
                        st.x.size(), st.y2.size());
    }
    SHEARREV_ASSIGN_OR_RETURN(LogCurve c1,
                              make_log_curve(st.label, st.x, st.y, st.y_relative_stderr));
    if (c1.log10_x.size() < 2) {
      return make_error(ErrorCode::kInvalidArgument,
                        "master curve: state '{}' has {} distinct x values (need >= 2)", st.label,
                        c1.log10_x.size());
    }
    data[s].channels.push_back(std::move(c1));
    if (two) {
      SHEARREV_ASSIGN_OR_RETURN(LogCurve c2,
                                make_log_curve(st.label, st.x, st.y2, st.y2_relative_stderr));
      data[s].channels.push_back(std::move(c2));
    }
  }
  const std::size_t n_ch = data.front().channels.size();
  double noise = options.log10_uncertainty;
  for (std::size_t ch = 0; ch < n_ch; ++ch) {
    std::vector<LogCurve> curves;
    curves.reserve(data.size());
    for (auto& d : data) curves.push_back(d.channels[ch]);
    double est = options.log10_uncertainty;
    if (est == 0.0) {
      est = estimate_log10_noise(curves);
      if (!(est > 1e-6)) {
        est = 1e-3;
        result.warnings.push_back(fmt::format(
            "channel {}: noise not measurable from the data; using 1e-3 in log10", ch + 1));
      }
      noise = std::max(noise, est);
    }
    detail::fill_uncertainty(curves, options.log10_uncertainty, est);
    for (std::size_t s = 0; s < n; ++s) data[s].channels[ch] = std::move(curves[s]);
  }
  result.log10_noise = noise;
  return data;
}

/// The states in temperature order (when every state has one) and the anchor: the state nearest
/// the reference temperature, else options.reference_state.
struct Ordering {
  bool all_t = false;
  std::vector<std::size_t> order;
  std::size_t anchor = 0;
};

Expected<Ordering> order_states(std::span<const ShiftState> states,
                                const MasterCurveOptions& options) {
  const std::size_t n = states.size();
  Ordering o;
  o.all_t = std::all_of(states.begin(), states.end(),
                        [](const ShiftState& s) { return std::isfinite(s.temperature_C); });
  o.order.resize(n);
  std::iota(o.order.begin(), o.order.end(), std::size_t{0});
  if (o.all_t) {
    std::stable_sort(o.order.begin(), o.order.end(), [&](std::size_t a, std::size_t b) {
      return states[a].temperature_C < states[b].temperature_C;
    });
  }
  o.anchor = options.reference_state;
  if (options.reference_temperature_C) {
    if (!o.all_t) {
      for (const auto& s : states) {
        if (!std::isfinite(s.temperature_C)) {
          return make_error(ErrorCode::kInvalidArgument,
                            "master curve: state '{}' has no temperature but a reference "
                            "temperature was asked for",
                            s.label);
        }
      }
    }
    const double tr = *options.reference_temperature_C;
    o.anchor = 0;
    for (std::size_t s = 1; s < n; ++s) {
      if (std::abs(states[s].temperature_C - tr) < std::abs(states[o.anchor].temperature_C - tr))
        o.anchor = s;
    }
  } else if (o.anchor >= n) {
    return make_error(ErrorCode::kInvalidArgument,
                      "master curve options: reference_state = {} but there are {} states",
                      o.anchor, n);
  }
  return o;
}

/// Step 1: neighbouring states (in order) matched pairwise, the shifts chained and made
/// relative to the anchor.
Status pairwise_start(const std::vector<StateData>& data, std::span<const ShiftState> states,
                      const MasterCurveOptions& options, const Ordering& o, std::vector<double>& a,
                      std::vector<double>& b) {
  const std::size_t n = states.size();
  const std::vector<std::size_t>& order = o.order;
  std::vector<double> rel_a(n, 0.0), rel_b(n, 0.0);
  for (std::size_t k = 1; k < n; ++k) {
    const std::size_t lo = order[k - 1], hi = order[k];
    double da = 0.0;
    SHEARREV_ASSIGN_OR_RETURN(PairEval e, match_pair(data[lo], data[hi], states[lo].label,
                                                     states[hi].label, options, da));
    rel_a[k] = da;
    rel_b[k] = e.db;
  }
  double ca = 0.0, cb = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    ca += rel_a[k];
    cb += rel_b[k];
    a[order[k]] = ca;
    b[order[k]] = cb;
  }
  const double a0 = a[o.anchor], b0 = b[o.anchor];
  for (std::size_t s = 0; s < n; ++s) {
    a[s] -= a0;
    b[s] -= b0;
  }
  return Status::ok();
}

/// The joint problem of step 2: every free shift and a smoothing spline per channel over the
/// shifted range.
Expected<JointProblem> joint_problem(const std::vector<StateData>& data,
                                     const MasterCurveOptions& options, std::size_t anchor,
                                     const std::vector<double>& a) {
  const std::size_t n = data.size();
  const std::size_t n_ch = data.front().channels.size();
  JointProblem prob;
  prob.states = &data;
  prob.a_index.assign(n, -1);
  prob.b_index.assign(n, -1);
  for (std::size_t s = 0; s < n; ++s) {
    if (s == anchor) continue;
    if (options.horizontal) prob.a_index[s] = prob.n_shift++;
    if (options.vertical) prob.b_index[s] = prob.n_shift++;
  }
  double xmin = kInf, xmax = -kInf;
  std::size_t n_points_channel = 0;
  for (std::size_t s = 0; s < n; ++s) {
    xmin = std::min(xmin, data[s].x().front() + a[s]);
    xmax = std::max(xmax, data[s].x().back() + a[s]);
    n_points_channel += data[s].x().size();
  }
  prob.n_data = n_points_channel * n_ch;
  const double margin = 0.25 + 0.05 * (xmax - xmin);
  const double width = (xmax - xmin) + 2.0 * margin;
  int n_int = static_cast<int>(std::ceil(width * options.knots_per_decade));
  const int max_int = std::max(1, static_cast<int>(n_points_channel / 2) - 3);
  n_int = std::clamp(n_int, 1, max_int);
  prob.basis = SplineBasis{xmin - margin, width / n_int, n_int};
  for (std::size_t ch = 0; ch < n_ch; ++ch) {
    double sw = 0.0;
    for (const auto& d : data) {
      for (double dy : d.channels[ch].log10_y_stderr) sw += 1.0 / (dy * dy);
    }
    prob.penalty_sqrt.push_back(std::sqrt(options.smoothing * sw / prob.basis.n_coef()));
  }
  const int np = prob.n_params();
  const auto dof = static_cast<long>(prob.n_data) - np;
  if (dof <= 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "master curve: {} data points cannot determine {} shifts and {} spline "
                      "coefficients",
                      prob.n_data, prob.n_shift, np - prob.n_shift);
  }
  return prob;
}

/// Step 2's solution: the parameters, the residuals and Jacobian there.
struct JointSolution {
  Eigen::VectorXd theta, r;
  Eigen::MatrixXd jac;
};

/// Levenberg–Marquardt on the joint problem from the pairwise shifts (spline coefficients
/// first solved linearly); result.converged/iterations/reduced_chi2 filled.
JointSolution solve_joint(JointProblem& prob, const MasterCurveOptions& options,
                          const std::vector<double>& a, const std::vector<double>& b,
                          MasterCurveResult& result) {
  const std::size_t n = a.size();
  const int np = prob.n_params();
  const auto dof = static_cast<long>(prob.n_data) - np;
  JointSolution sol;
  Eigen::VectorXd& theta = sol.theta;
  Eigen::VectorXd& r = sol.r;
  Eigen::MatrixXd& jac = sol.jac;
  theta = Eigen::VectorXd::Zero(np);
  for (std::size_t s = 0; s < n; ++s) {
    if (prob.a_index[s] >= 0) theta[prob.a_index[s]] = a[s];
    if (prob.b_index[s] >= 0) theta[prob.b_index[s]] = b[s];
  }
  {  // spline coefficients for the starting shifts: a linear least-squares problem
    prob.evaluate(theta, r, &jac);
    const auto nc = np - prob.n_shift;
    const Eigen::MatrixXd jc = jac.rightCols(nc);
    Eigen::MatrixXd h = jc.transpose() * jc;
    h.diagonal().array() += 1e-12 * (1.0 + h.diagonal().maxCoeff());
    theta.tail(nc) += -h.ldlt().solve(jc.transpose() * r);
  }
  // Shifts move at most 0.25 decade per iteration.
  const LmOutcome lm = levenberg_marquardt([&](const Eigen::VectorXd& t, Eigen::VectorXd& res,
                                               Eigen::MatrixXd* j) { prob.evaluate(t, res, j); },
                                           LmSettings{.initial_damping = 1e-4,
                                                      .max_iterations = options.max_iterations,
                                                      .relative_tolerance = 1e-12,
                                                      .capped_begin = 0,
                                                      .capped_count = prob.n_shift,
                                                      .max_step = 0.25},
                                           theta, r, jac);
  result.converged = lm.converged;
  const int it = lm.iterations;
  result.iterations = it;
  if (!result.converged) {
    result.warnings.push_back(
        fmt::format("joint shift fit did not converge in {} iterations", options.max_iterations));
  }
  const double data_chi2 = r.head(static_cast<Eigen::Index>(prob.n_data)).squaredNorm();
  result.reduced_chi2 = data_chi2 / static_cast<double>(dof);
  return sol;
}

/// Step 3: shifts re-referenced to a reference temperature between states, through an
/// Arrhenius line of log10 aT in 1/T (and a straight line of log10 bT in T), with the
/// covariance of the horizontal shifts carried along.
void re_reference(std::span<const ShiftState> states, const MasterCurveOptions& options,
                  std::size_t anchor, std::vector<double>& a, std::vector<double>& b,
                  std::vector<double>& sa, std::vector<double>& sb, Eigen::MatrixXd& cov_a,
                  MasterCurveResult& result) {
  const std::size_t n = states.size();
  const auto ns = static_cast<Eigen::Index>(n);
  const double tr = *options.reference_temperature_C;
  std::vector<double> z, wa, wb, tb;
  for (std::size_t s = 0; s < n; ++s) {
    z.push_back(1.0 / (states[s].temperature_C + kZeroCelsiusInKelvin) -
                1.0 / (tr + kZeroCelsiusInKelvin));
    tb.push_back(states[s].temperature_C - tr);
    wa.push_back(shift_weight(sa[s]));
    wb.push_back(shift_weight(sb[s]));
  }
  const Line la = weighted_line(z, a, wa);
  const Line lb = weighted_line(tb, b, wb);
  if (options.horizontal && la.ok) {
    // a' = a - c0 1 with c0 = l^T a the line's intercept: cov' = M cov M^T, M = I - 1 l^T,
    // plus the part of var(c0) that is the line's misfit (beyond what cov implies) on all.
    Eigen::VectorXd l = intercept_weights(z, wa);
    const Eigen::MatrixXd m =
        Eigen::MatrixXd::Identity(ns, ns) - Eigen::VectorXd::Ones(ns) * l.transpose();
    const double misfit = std::max(0.0, la.var_c0 - l.dot(cov_a * l));
    cov_a = m * cov_a * m.transpose() + misfit * Eigen::MatrixXd::Ones(ns, ns);
    for (std::size_t s = 0; s < n; ++s) {
      a[s] -= la.c0;
      sa[s] = std::sqrt(
          std::max(0.0, cov_a(static_cast<Eigen::Index>(s), static_cast<Eigen::Index>(s))));
    }
  }
  if (options.vertical && lb.ok) {
    for (std::size_t s = 0; s < n; ++s) {
      b[s] -= lb.c0;
      sb[s] = std::sqrt(sb[s] * sb[s] + lb.var_c0);
    }
  }
  result.warnings.push_back(fmt::format(
      "T_ref = {:g} C is not a measured state: shifts re-referenced from state '{}' through an "
      "Arrhenius line of log10 aT in 1/T (and a straight line of log10 bT in T)",
      tr, states[anchor].label));
}

}  // namespace

// Log data -> order and anchor -> 1. pairwise start -> 2. joint refinement (shifts + spline,
// Levenberg–Marquardt) -> shift errors and covariance -> 3. re-referencing -> 4. shift laws.
Expected<MasterCurveResult> build_master_curve(std::span<const ShiftState> states,
                                               const MasterCurveOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  if (states.empty())
    return make_error(ErrorCode::kInvalidArgument, "master curve: no states given");
  const std::size_t n = states.size();
  MasterCurveResult result;
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<StateData> data, log_data(states, options, result));
  const std::size_t n_ch = data.front().channels.size();
  SHEARREV_ASSIGN_OR_RETURN(const Ordering ordering, order_states(states, options));
  const std::size_t anchor = ordering.anchor;
  result.anchor_state = anchor;
  result.reference_temperature_C = options.reference_temperature_C
                                       ? *options.reference_temperature_C
                                       : states[anchor].temperature_C;

  auto quality = [&](const std::vector<double>& a, const std::vector<double>& b,
                     std::vector<CollapseQuality>& out) -> Status {
    for (std::size_t ch = 0; ch < n_ch; ++ch) {
      const auto curves = shifted_channel(data, ch, a, b);
      SHEARREV_ASSIGN_OR_RETURN(CollapseQuality q, houdayer_hartmann_quality(curves));
      out.push_back(std::move(q));
    }
    return Status::ok();
  };
  std::vector<double> a(n, 0.0), b(n, 0.0), sa(n, 0.0), sb(n, 0.0);
  SHEARREV_RETURN_IF_ERROR(quality(a, b, result.quality_before));

  auto fill_shifts = [&] {
    result.shifts.clear();
    for (std::size_t s = 0; s < n; ++s) {
      result.shifts.push_back(StateShift{states[s].label, states[s].temperature_C, a[s], sa[s],
                                         b[s], sb[s], data[s].x().size()});
    }
  };
  if (n == 1) {
    result.warnings.emplace_back("a single state: nothing to shift");
    result.converged = true;
    fill_shifts();
    result.quality_after = result.quality_before;
    return result;
  }

  SHEARREV_RETURN_IF_ERROR(pairwise_start(data, states, options, ordering, a, b));
  SHEARREV_ASSIGN_OR_RETURN(JointProblem prob, joint_problem(data, options, anchor, a));
  const JointSolution sol = solve_joint(prob, options, a, b, result);
  const int np = prob.n_params();
  Eigen::MatrixXd h = sol.jac.transpose() * sol.jac;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(h);
  Eigen::MatrixXd cov;
  if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
    cov = ldlt.solve(Eigen::MatrixXd::Identity(np, np)) * result.reduced_chi2;
  }
  for (std::size_t s = 0; s < n; ++s) {
    for (int which = 0; which < 2; ++which) {
      const int idx = which == 0 ? prob.a_index[s] : prob.b_index[s];
      if (idx < 0) continue;
      const double var = cov.size() > 0 ? cov(idx, idx) : kInf;
      if (!(std::isfinite(var) && var >= 0.0 &&
            var < options.max_abs_log10_shift * options.max_abs_log10_shift)) {
        return make_error(ErrorCode::kNumerical,
                          "master curve: the {} shift of state '{}' is not identified by the data "
                          "(featureless curve or no overlap; variance {:g})",
                          which == 0 ? "horizontal" : "vertical", states[s].label, var);
      }
      (which == 0 ? a : b)[s] = sol.theta[idx];
      (which == 0 ? sa : sb)[s] = std::sqrt(var);
    }
  }

  // Full covariance of the horizontal shifts relative to the anchor (its row and column 0).
  const auto ns = static_cast<Eigen::Index>(n);
  Eigen::MatrixXd cov_a = Eigen::MatrixXd::Zero(ns, ns);
  if (options.horizontal) {
    for (std::size_t s = 0; s < n; ++s) {
      for (std::size_t t = 0; t < n; ++t) {
        if (prob.a_index[s] >= 0 && prob.a_index[t] >= 0)
          cov_a(static_cast<Eigen::Index>(s), static_cast<Eigen::Index>(t)) =
              cov(prob.a_index[s], prob.a_index[t]);
      }
    }
  }
  // The laws are fitted to these anchor-relative shifts (full rank), before any re-referencing.
  const bool all_t = ordering.all_t;
  LawData law;
  if (all_t && options.horizontal) {
    std::vector<Eigen::Index> keep;
    for (std::size_t s = 0; s < n; ++s) {
      if (s == anchor) continue;
      keep.push_back(static_cast<Eigen::Index>(s));
      law.t_C.push_back(states[s].temperature_C);
      law.y.push_back(a[s]);
    }
    law.cov = cov_a(keep, keep);
    law.t_anchor_C = states[anchor].temperature_C;
    law.t_ref_C = result.reference_temperature_C;
    law.full_covariance = true;
  }
  if (options.reference_temperature_C &&
      std::abs(states[anchor].temperature_C - *options.reference_temperature_C) > 1e-6) {
    re_reference(states, options, anchor, a, b, sa, sb, cov_a, result);
  }
  fill_shifts();
  if (options.horizontal) {
    result.log10_aT_covariance.assign(cov_a.data(), cov_a.data() + cov_a.size());
  }
  SHEARREV_RETURN_IF_ERROR(quality(a, b, result.quality_after));

  // --- 4. laws ---
  if (all_t && options.horizontal) {
    result.wlf = fit_wlf(law);
    result.arrhenius = fit_arrhenius(law);
  } else {
    result.wlf.note = result.arrhenius.note =
        options.horizontal ? "states without temperatures: no shift laws" : "no horizontal shifts";
  }
  return result;
}

}  // namespace shearrev::flow
