#include "fit/eta0_fit.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "fit/ceres_support.hpp"

namespace shearrev::fit {

namespace {
constexpr double kLn10 = 2.302585092994046;
constexpr double kC2K = flow::kZeroCelsiusInKelvin;

struct Observations {
  std::vector<double> t_c, t_k, ln_eta, sqrt_w;
  bool weighted = false;
};

struct VftResidual {
  double t_k, ln_eta, sw;
  template <typename T>
  bool operator()(const T* ln_a, const T* b, const T* t0, T* r) const {
    r[0] = sw * (ln_eta - (ln_a[0] + b[0] / (t_k - t0[0])));
    return true;
  }
};
struct WlfResidual {
  double dt, ln_eta, sw;  // dt = T - T_ref [K]
  template <typename T>
  bool operator()(const T* ln_ref, const T* c1, const T* c2, T* r) const {
    r[0] = sw * (ln_eta - (ln_ref[0] - kLn10 * c1[0] * dt / (c2[0] + dt)));
    return true;
  }
};
struct PriorResidual {  // (offset - value - mean) / sigma for T0 = offset - param (WLF) or param
                        // (VFT)
  double sign, offset, mean, sigma;
  template <typename T>
  bool operator()(const T* p, T* r) const {
    r[0] = (offset + sign * p[0] - mean) / sigma;
    return true;
  }
};
struct ChengResidual {
  double t_c, ln_eta, sw;
  template <typename T>
  bool operator()(const T* c, T* r) const {
    using std::log;
    r[0] = sw * (ln_eta - log(cheng_viscosity_Pa_s(c[0], t_c)));
    return true;
  }
};

/// Linear least squares ln eta = c0 + c1 u (weights w); returns SSE.
double line_fit(const std::vector<double>& u, const Observations& o, double& c0, double& c1) {
  double sw = 0, su = 0, suu = 0, sy = 0, suy = 0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    const double w = o.sqrt_w[i] * o.sqrt_w[i];
    sw += w;
    su += w * u[i];
    suu += w * u[i] * u[i];
    sy += w * o.ln_eta[i];
    suy += w * u[i] * o.ln_eta[i];
  }
  const double det = sw * suu - su * su;
  if (!(det > 0.0)) return std::numeric_limits<double>::infinity();
  c0 = (suu * sy - su * suy) / det;
  c1 = (sw * suy - su * sy) / det;
  double sse = 0.0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    const double r = o.sqrt_w[i] * (o.ln_eta[i] - c0 - c1 * u[i]);
    sse += r * r;
  }
  return sse;
}

/// Best VFT start (ln A, B) for T0 on a grid (or the fixed T0).
void vft_start(const Observations& o, std::optional<double> fixed_t0, double& ln_a, double& b,
               double& t0) {
  const double t_min = *std::min_element(o.t_k.begin(), o.t_k.end());
  double best = std::numeric_limits<double>::infinity();
  const int n_grid = fixed_t0 ? 1 : 200;
  for (int k = 0; k < n_grid; ++k) {
    const double trial = fixed_t0 ? *fixed_t0 : (t_min - 5.0) * k / (n_grid - 1.0);
    std::vector<double> u;
    for (double t : o.t_k) u.push_back(1.0 / (t - trial));
    double c0 = 0.0, c1 = 0.0;
    const double sse = line_fit(u, o, c0, c1);
    if (sse < best && c1 > 0.0) {
      best = sse;
      ln_a = c0;
      b = c1;
      t0 = trial;
    }
  }
  if (!std::isfinite(best)) {  // no positive B anywhere (viscosity rising with T): plain start
    ln_a = o.ln_eta.front();
    b = 1.0;
    t0 = fixed_t0 ? *fixed_t0 : 0.5 * t_min;
  }
}

/// The sigma = eta0 gammadot + offset fit of plateau_viscosity (header comment); false with
/// the reason in `why` when it cannot be made. Hand-written: a 2x2 weighted normal-equation
/// solve, smaller than any library call.
bool linear_with_offset(const flow::FlowCurve& curve, PlateauViscosity& out, std::string& why) {
  std::vector<double> rate, stress, se, torque_ratio;
  bool all_se = true;
  for (const auto& p : curve.points) {
    if (!p.usable()) continue;
    rate.push_back(p.shear_rate_1_per_s);
    stress.push_back(p.stress_Pa);
    const double s = p.viscosity_stderr_Pa_s * p.shear_rate_1_per_s;
    all_se = all_se && std::isfinite(s) && s > 0.0;
    se.push_back(s);
    if (std::isfinite(p.torque_N_m) && p.torque_N_m != 0.0) {
      torque_ratio.push_back(p.stress_Pa / p.torque_N_m);
    }
  }
  const std::size_t n = rate.size();
  if (n < 3) {
    why = fmt::format("{} usable points (the offset fit needs >= 3)", n);
    return false;
  }
  double eta0 = 0.0, offset = 0.0, v_eta = 0.0, v_off = 0.0;
  std::vector<double> scale = stress;  // relative weights: se(sigma_i) proportional to sigma_i
  const int passes = all_se ? 1 : 3;
  for (int pass = 0; pass < passes; ++pass) {
    double sw = 0, sx = 0, sxx = 0, sy = 0, sxy = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double e = all_se ? se[i] : scale[i];
      const double w = 1.0 / (e * e);
      sw += w;
      sx += w * rate[i];
      sxx += w * rate[i] * rate[i];
      sy += w * stress[i];
      sxy += w * rate[i] * stress[i];
    }
    const double det = sw * sxx - sx * sx;
    if (!(det > 1e-12 * sw * sxx)) {
      why = "the usable points do not span two distinct shear rates";
      return false;
    }
    eta0 = (sw * sxy - sx * sy) / det;
    offset = (sxx * sy - sx * sxy) / det;
    double chi2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double e = all_se ? se[i] : scale[i];
      const double r = (stress[i] - eta0 * rate[i] - offset) / e;
      chi2 += r * r;
    }
    const double red = chi2 / static_cast<double>(n - 2);
    if (all_se) {  // the points' own errors, never below what they imply
      v_eta = sw / det * std::max(1.0, red);
      v_off = sxx / det * std::max(1.0, red);
    } else {
      // Point errors unknown: the weights (relative errors) are a guess - the real noise mixes
      // relative and absolute torque noise - so the covariance is the heteroscedasticity-
      // consistent sandwich (X^T W X)^-1 X^T W diag(r^2/(1-h)^2) W X (X^T W X)^-1 (HC3,
      // MacKinnon & White 1985), honest whatever the weights; the chi^2-scaled (X^T W X)^-1 was
      // measured 1.8x too large here (pull sd 0.55 in the plateau Monte Carlo test).
      // Bread B = (X^T W X)^-1 with rows x_i = (rate_i, 1).
      const double b00 = sw / det, b11 = sxx / det, b01 = -sx / det;  // (eta0, offset) order
      double m00 = 0, m01 = 0, m11 = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const double e = scale[i];
        const double w = 1.0 / (e * e);
        const double x0 = rate[i], x1 = 1.0;
        const double h = w * (x0 * (b00 * x0 + b01 * x1) + x1 * (b01 * x0 + b11 * x1));
        const double r = stress[i] - eta0 * rate[i] - offset;
        const double u = w * r / std::max(1.0 - h, 1e-3);
        m00 += u * u * x0 * x0;
        m01 += u * u * x0 * x1;
        m11 += u * u * x1 * x1;
      }
      // B M B for the symmetric 2x2 case.
      const double c00 = b00 * m00 + b01 * m01, c01 = b00 * m01 + b01 * m11;
      const double c10 = b01 * m00 + b11 * m01, c11 = b01 * m01 + b11 * m11;
      v_eta = c00 * b00 + c01 * b01;
      v_off = c10 * b01 + c11 * b11;
    }
    // Next pass: relative errors of the model stress (not of the noisy measured one). A
    // two-part noise model (relative + absolute) fitted to the squared residuals was tried and
    // gave stderrs 1.7x too small (weights fitted to the same residuals); relative weights are
    // conservative instead (plateau Monte Carlo test).
    for (std::size_t i = 0; i < n; ++i) {
      const double m = eta0 * rate[i] + offset;
      scale[i] = m > 0.0 ? m : stress[i];
    }
  }
  if (!(std::isfinite(eta0) && eta0 > 0.0)) {
    why = fmt::format("the offset fit gives eta0 = {:.4g} Pa s (not > 0)", eta0);
    return false;
  }
  out.eta0_Pa_s = eta0;
  out.eta0_Pa_s_stderr = std::sqrt(std::max(0.0, v_eta));
  out.has_offset = true;
  out.offset_Pa = offset;
  out.offset_Pa_stderr = std::sqrt(std::max(0.0, v_off));
  if (!torque_ratio.empty()) {
    std::sort(torque_ratio.begin(), torque_ratio.end());
    const std::size_t m = torque_ratio.size();
    const double factor =
        m % 2 == 1 ? torque_ratio[m / 2] : 0.5 * (torque_ratio[m / 2 - 1] + torque_ratio[m / 2]);
    if (std::isfinite(factor) && factor > 0.0) out.torque_offset_N_m = offset / factor;
  }
  return true;
}

/// A weighted straight line sigma = eta gammadot + offset and its bread (X^T W X)^-1.
struct WeightedLine {
  double eta = 0.0, offset = 0.0;
  double b00 = 0.0, b01 = 0.0, b11 = 0.0;  ///< (eta, offset) order
  bool ok = false;
};

/// Hand-written 2x2 normal equations, as linear_with_offset.
WeightedLine weighted_line(std::span<const double> rate, std::span<const double> stress,
                           std::span<const double> weight) {
  double sw = 0, sx = 0, sxx = 0, sy = 0, sxy = 0;
  for (std::size_t i = 0; i < rate.size(); ++i) {
    const double w = weight[i];
    sw += w;
    sx += w * rate[i];
    sxx += w * rate[i] * rate[i];
    sy += w * stress[i];
    sxy += w * rate[i] * stress[i];
  }
  WeightedLine out;
  const double det = sw * sxx - sx * sx;
  if (!(det > 1e-12 * sw * sxx) || !std::isfinite(det)) return out;
  out.eta = (sw * sxy - sx * sy) / det;
  out.offset = (sxx * sy - sx * sxy) / det;
  out.b00 = sw / det;
  out.b01 = -sx / det;
  out.b11 = sxx / det;
  out.ok = std::isfinite(out.eta) && std::isfinite(out.offset);
  return out;
}

/// HC3 sandwich variances (eta, offset) of a weighted line (MacKinnon & White 1985; as in
/// linear_with_offset).
std::pair<double, double> hc3_variances(const WeightedLine& f, std::span<const double> rate,
                                        std::span<const double> stress,
                                        std::span<const double> weight) {
  double m00 = 0, m01 = 0, m11 = 0;
  for (std::size_t i = 0; i < rate.size(); ++i) {
    const double w = weight[i];
    const double x0 = rate[i];
    const double h = w * (x0 * (f.b00 * x0 + f.b01) + (f.b01 * x0 + f.b11));
    const double r = stress[i] - f.eta * rate[i] - f.offset;
    const double u = w * r / std::max(1.0 - h, 1e-3);
    m00 += u * u * x0 * x0;
    m01 += u * u * x0;
    m11 += u * u;
  }
  const double c00 = f.b00 * m00 + f.b01 * m01, c01 = f.b00 * m01 + f.b01 * m11;
  const double c10 = f.b01 * m00 + f.b11 * m01, c11 = f.b01 * m01 + f.b11 * m11;
  return {c00 * f.b00 + c01 * f.b01, c10 * f.b01 + c11 * f.b11};
}

/// The transducer noise as a fraction of its resolution (plateau_viscosity step 2).
constexpr double kNoiseOverResolution = 1.0 / 3.0;

/// The kSelectedPlateau estimate (header comment of plateau_viscosity); false with the reason
/// in `why` when there are too few candidates.
bool selected_plateau(const flow::FlowCurve& curve, const PlateauOptions& options,
                      PlateauViscosity& out, std::string& why) {
  struct P {
    double rate, stress, torque;
  };
  std::vector<P> pts;
  std::vector<double> ratios;
  for (const auto& p : curve.points) {
    if (!p.usable()) continue;
    pts.push_back({p.shear_rate_1_per_s, p.stress_Pa, p.torque_N_m});
    if (std::isfinite(p.torque_N_m) && p.torque_N_m != 0.0 && p.stress_Pa / p.torque_N_m > 0.0) {
      ratios.push_back(p.stress_Pa / p.torque_N_m);
    }
  }
  std::sort(pts.begin(), pts.end(), [](const P& a, const P& b) { return a.rate < b.rate; });
  // Stress per torque k: the median of the file's own ratios, else the given geometry factor.
  double k = options.stress_per_torque_Pa_per_N_m;
  if (!ratios.empty()) {
    std::sort(ratios.begin(), ratios.end());
    const std::size_t m = ratios.size();
    k = m % 2 == 1 ? ratios[m / 2] : 0.5 * (ratios[m / 2 - 1] + ratios[m / 2]);
  }
  // 1. the torque floor, from the offset fit over every usable point
  double offset_all = 0.0;
  {
    PlateauViscosity all;
    std::string ignored;
    if (linear_with_offset(curve, all, ignored)) offset_all = all.offset_Pa;
  }
  double stress_floor = std::abs(offset_all);
  if (k > 0.0) {
    out.torque_floor_N_m = std::max(options.torque_resolution_N_m, std::abs(offset_all) / k);
    stress_floor = out.torque_floor_N_m * k;
  }
  std::vector<std::size_t> candidates;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (pts[i].stress > 0.0 && pts[i].stress >= options.min_torque_factor * stress_floor) {
      candidates.push_back(i);
    }
  }
  const std::size_t nc = candidates.size();
  if (nc < options.seed_points) {
    why = fmt::format(
        "{} usable points have a torque >= {:g} x the torque floor {:.3g} N m (the plateau "
        "needs >= {})",
        nc, options.min_torque_factor, out.torque_floor_N_m, options.seed_points);
    return false;
  }
  // 2. the noise model
  {
    const std::size_t n_top = std::max(options.seed_points, (nc + 1) / 2);
    double mean = 0.0;
    for (std::size_t j = nc - n_top; j < nc; ++j) {
      mean += pts[candidates[j]].stress / pts[candidates[j]].rate / static_cast<double>(n_top);
    }
    double ss = 0.0;
    for (std::size_t j = nc - n_top; j < nc; ++j) {
      const double e = pts[candidates[j]].stress / pts[candidates[j]].rate / mean - 1.0;
      ss += e * e;
    }
    out.relative_noise =
        std::max(options.min_relative_noise, std::sqrt(ss / static_cast<double>(n_top - 1)));
  }
  const double eps = out.relative_noise;
  out.absolute_noise_Pa = kNoiseOverResolution * stress_floor;
  const double s_abs = out.absolute_noise_Pa;
  auto variance = [&](double model_stress) {
    return eps * eps * model_stress * model_stress + s_abs * s_abs;
  };
  // A weighted fit over candidates [first, nc), weights from the model stress (two passes
  // from the measured one).
  std::vector<double> rate, stress, weight;
  auto fit_from = [&](std::size_t first, int passes) {
    rate.clear();
    stress.clear();
    for (std::size_t j = first; j < nc; ++j) {
      rate.push_back(pts[candidates[j]].rate);
      stress.push_back(pts[candidates[j]].stress);
    }
    weight.assign(rate.size(), 0.0);
    for (std::size_t i = 0; i < rate.size(); ++i) weight[i] = 1.0 / variance(stress[i]);
    WeightedLine f = weighted_line(rate, stress, weight);
    for (int pass = 1; pass < passes && f.ok; ++pass) {
      for (std::size_t i = 0; i < rate.size(); ++i) {
        const double m = f.eta * rate[i] + f.offset;
        weight[i] = 1.0 / variance(m > 0.0 ? m : stress[i]);
      }
      f = weighted_line(rate, stress, weight);
    }
    return f;
  };
  // 3. grow the plateau downwards from the highest rates while it stays flat
  std::size_t first = nc - options.seed_points;
  std::string end_reason;
  while (first > 0) {
    const WeightedLine f = fit_from(first, 2);
    if (!f.ok) break;
    const P& next = pts[candidates[first - 1]];
    const double predicted = f.eta * next.rate + f.offset;
    const double var_fit = next.rate * next.rate * f.b00 + 2.0 * next.rate * f.b01 + f.b11;
    const double z = (next.stress - predicted) / std::sqrt(variance(predicted) + var_fit);
    if (!(std::abs(z) <= options.flatness_z)) {
      end_reason = fmt::format(
          "the plateau ends above {:.4g} 1/s, where eta = {:.4g} Pa s is {:.1f} noise sd off "
          "the fit through the points above it (limit {:g})",
          next.rate, next.stress / next.rate, z, options.flatness_z);
      break;
    }
    --first;
  }
  if (end_reason.empty()) {
    if (candidates[first] > 0) {
      const P& below = pts[candidates[first] - 1];
      end_reason = fmt::format(
          "the plateau ends above {:.4g} 1/s, whose torque is below {:g} x the torque floor",
          below.rate, options.min_torque_factor);
    } else {
      end_reason = "the plateau reaches the lowest usable rate";
    }
  }
  // 4. the fit over the plateau
  const WeightedLine f = fit_from(first, 3);
  if (!f.ok) {
    why = "the plateau points do not span two distinct shear rates";
    return false;
  }
  if (!(f.eta > 0.0)) {
    why = fmt::format("the plateau fit gives eta0 = {:.4g} Pa s (not > 0)", f.eta);
    return false;
  }
  const auto [v_eta, v_off] = hc3_variances(f, rate, stress, weight);
  out.eta0_Pa_s = f.eta;
  out.eta0_Pa_s_stderr = std::sqrt(std::max(0.0, v_eta));
  out.has_offset = true;
  out.offset_Pa = f.offset;
  out.offset_Pa_stderr = std::sqrt(std::max(0.0, v_off));
  if (k > 0.0) out.torque_offset_N_m = f.offset / k;
  out.n_plateau_points = rate.size();
  out.plateau_rate_min_1_per_s = rate.front();
  out.plateau_rate_max_1_per_s = rate.back();
  out.plateau_selection = fmt::format(
      "{} of {} usable points, {:.4g}-{:.4g} 1/s: torque >= {:g} x the floor{}, flat within "
      "{:g} sd of a noise of {:.2g} % + {:.3g} Pa; {}",
      rate.size(), pts.size(), rate.front(), rate.back(), options.min_torque_factor,
      std::isfinite(out.torque_floor_N_m) ? fmt::format(" {:.3g} N m", out.torque_floor_N_m)
                                          : std::string(" (stress offset)"),
      options.flatness_z, 100.0 * eps, s_abs, end_reason);
  return true;
}

}  // namespace

std::string_view plateau_estimator_name(PlateauOptions::Estimator estimator) {
  switch (estimator) {
    case PlateauOptions::Estimator::kMedian:
      return "median";
    case PlateauOptions::Estimator::kWeightedMean:
      return "mean";
    case PlateauOptions::Estimator::kLinearWithOffset:
      return "offset";
    case PlateauOptions::Estimator::kSelectedPlateau:
      return "auto";
  }
  return "?";
}

Expected<PlateauOptions::Estimator> parse_plateau_estimator(std::string_view name) {
  for (auto e : {PlateauOptions::Estimator::kMedian, PlateauOptions::Estimator::kWeightedMean,
                 PlateauOptions::Estimator::kLinearWithOffset,
                 PlateauOptions::Estimator::kSelectedPlateau}) {
    if (name == plateau_estimator_name(e)) return e;
  }
  return make_error(ErrorCode::kInvalidArgument,
                    "plateau estimator '{}' unknown; expected auto, median, mean or offset", name);
}

Status PlateauOptions::validate() const {
  if (min_points < 1) {
    return make_error(ErrorCode::kInvalidArgument, "plateau options: min_points = 0 must be >= 1");
  }
  if (!(std::isfinite(torque_resolution_N_m) && torque_resolution_N_m >= 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "plateau options: torque_resolution_N_m = {} must be finite and >= 0",
                      torque_resolution_N_m);
  }
  if (!(std::isfinite(stress_per_torque_Pa_per_N_m) && stress_per_torque_Pa_per_N_m >= 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "plateau options: stress_per_torque_Pa_per_N_m = {} must be finite and >= 0",
                      stress_per_torque_Pa_per_N_m);
  }
  if (!(std::isfinite(min_torque_factor) && min_torque_factor >= 1.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "plateau options: min_torque_factor = {} must be >= 1", min_torque_factor);
  }
  if (!(std::isfinite(flatness_z) && flatness_z > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "plateau options: flatness_z = {} must be > 0",
                      flatness_z);
  }
  if (!(std::isfinite(min_relative_noise) && min_relative_noise > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "plateau options: min_relative_noise = {} must be > 0", min_relative_noise);
  }
  if (seed_points < 3) {
    return make_error(ErrorCode::kInvalidArgument, "plateau options: seed_points = {} must be >= 3",
                      seed_points);
  }
  return Status::ok();
}

Expected<PlateauViscosity> plateau_viscosity(const flow::FlowCurve& curve,
                                             const PlateauOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  SHEARREV_ASSIGN_OR_RETURN(const double t, curve.resolved_temperature_C());
  std::vector<double> ln_eta, ln_se;
  for (const auto& p : curve.points) {
    if (!p.usable()) continue;
    ln_eta.push_back(std::log(p.viscosity_Pa_s));
    ln_se.push_back(p.viscosity_stderr_Pa_s / p.viscosity_Pa_s);
  }
  PlateauViscosity out;
  out.label = curve.label;
  out.temperature_C = t;
  out.n_points = ln_eta.size();
  out.n_flagged = curve.points.size() - ln_eta.size();
  if (ln_eta.size() < options.min_points || ln_eta.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "flow curve '{}': {} usable points of {} (need {}) for a plateau viscosity",
                      curve.label, ln_eta.size(), curve.points.size(),
                      std::max<std::size_t>(1, options.min_points));
  }
  const std::size_t n = ln_eta.size();
  out.estimator = options.estimator;
  // Every estimator but the selected plateau uses every usable point.
  out.n_plateau_points = n;
  for (const auto& p : curve.points) {
    if (!p.usable()) continue;
    out.plateau_rate_min_1_per_s =
        std::isfinite(out.plateau_rate_min_1_per_s)
            ? std::min(out.plateau_rate_min_1_per_s, p.shear_rate_1_per_s)
            : p.shear_rate_1_per_s;
    out.plateau_rate_max_1_per_s =
        std::isfinite(out.plateau_rate_max_1_per_s)
            ? std::max(out.plateau_rate_max_1_per_s, p.shear_rate_1_per_s)
            : p.shear_rate_1_per_s;
  }
  if (options.estimator == PlateauOptions::Estimator::kSelectedPlateau) {
    std::string why;
    PlateauViscosity selected = out;
    if (selected_plateau(curve, options, selected, why)) return selected;
    out.estimator = PlateauOptions::Estimator::kLinearWithOffset;
    out.warnings.push_back(
        fmt::format("flow curve '{}': {}; the offset fit over every usable point is used instead",
                    curve.label, why));
  }
  if (out.estimator == PlateauOptions::Estimator::kLinearWithOffset) {
    std::string why;
    if (linear_with_offset(curve, out, why)) return out;
    out.estimator = PlateauOptions::Estimator::kMedian;
    out.warnings.push_back(
        fmt::format("flow curve '{}': {}; the median plateau is used instead of the offset fit",
                    curve.label, why));
  }
  if (out.estimator == PlateauOptions::Estimator::kWeightedMean) {
    double sw = 0.0, swy = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!(std::isfinite(ln_se[i]) && ln_se[i] > 0.0)) {
        return make_error(ErrorCode::kInvalidArgument,
                          "flow curve '{}': point {} has no viscosity stderr (needed by the "
                          "weighted-mean plateau; use the median)",
                          curve.label, i);
      }
      const double w = 1.0 / (ln_se[i] * ln_se[i]);
      sw += w;
      swy += w * ln_eta[i];
    }
    const double m = swy / sw;
    out.eta0_Pa_s = std::exp(m);
    out.eta0_Pa_s_stderr = out.eta0_Pa_s / std::sqrt(sw);
    return out;
  }
  std::vector<double> s = ln_eta;
  std::sort(s.begin(), s.end());
  const double med = n % 2 == 1 ? s[n / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]);
  out.eta0_Pa_s = std::exp(med);
  if (n == 1) {
    out.eta0_Pa_s_stderr = std::isfinite(ln_se[0]) ? ln_se[0] * out.eta0_Pa_s : 0.0;
  } else if (n == 2) {
    out.eta0_Pa_s_stderr = 0.5 * (s[1] - s[0]) * out.eta0_Pa_s;
  } else {
    std::vector<double> dev;
    for (double v : s) dev.push_back(std::abs(v - med));
    std::sort(dev.begin(), dev.end());
    const double mad = n % 2 == 1 ? dev[n / 2] : 0.5 * (dev[n / 2 - 1] + dev[n / 2]);
    out.eta0_Pa_s_stderr =
        1.2533 * 1.4826 * mad / std::sqrt(static_cast<double>(n)) * out.eta0_Pa_s;
  }
  return out;
}

std::string_view eta0_model_name(Eta0ModelKind model) {
  switch (model) {
    case Eta0ModelKind::kArrhenius:
      return "arrhenius";
    case Eta0ModelKind::kVft:
      return "vft";
    case Eta0ModelKind::kWlf:
      return "wlf";
    case Eta0ModelKind::kCheng:
      return "cheng";
  }
  return "?";
}

Expected<Eta0ModelKind> parse_eta0_model(std::string_view name) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (auto m : {Eta0ModelKind::kArrhenius, Eta0ModelKind::kVft, Eta0ModelKind::kWlf,
                 Eta0ModelKind::kCheng}) {
    if (lower == eta0_model_name(m)) return m;
  }
  return make_error(ErrorCode::kInvalidArgument,
                    "eta0 model '{}' unknown; expected arrhenius, vft, wlf or cheng", name);
}

Status Eta0FitOptions::validate() const {
  if (reference_temperature_C &&
      !(std::isfinite(*reference_temperature_C) && *reference_temperature_C > -kC2K)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "eta0 fit options: reference_temperature_C = {} must be above absolute zero",
                      *reference_temperature_C);
  }
  if (fixed_T0_K && !(std::isfinite(*fixed_T0_K) && *fixed_T0_K >= 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "eta0 fit options: fixed_T0_K = {} must be >= 0",
                      *fixed_T0_K);
  }
  if (T0_prior_K && !std::isfinite(*T0_prior_K)) {
    return make_error(ErrorCode::kInvalidArgument, "eta0 fit options: T0_prior_K must be finite");
  }
  if (!(std::isfinite(T0_prior_sigma_K) && T0_prior_sigma_K > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "eta0 fit options: T0_prior_sigma_K = {} must be > 0", T0_prior_sigma_K);
  }
  if (max_iterations < 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "eta0 fit options: max_iterations = {} must be >= 1", max_iterations);
  }
  return Status::ok();
}

Expected<double> Eta0Fit::eta0_at(double temperature_C) const {
  auto value = [&](const char* name) {
    const FittedParameter* p = find_parameter(parameters, name);
    return p ? p->value : 0.0;
  };
  const double t_k = temperature_C + kC2K;
  if (!(std::isfinite(temperature_C) && t_k > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "eta0 model: temperature {} C is not valid",
                      temperature_C);
  }
  switch (model) {
    case Eta0ModelKind::kArrhenius:
      return value("eta_ref_Pa_s") *
             std::exp(value("Ea_over_R_K") * (1.0 / t_k - 1.0 / (reference_temperature_C + kC2K)));
    case Eta0ModelKind::kVft: {
      if (t_k <= value("T0_K")) {
        return make_error(ErrorCode::kInvalidArgument, "VFT: T = {} K is at or below T0 = {} K",
                          t_k, value("T0_K"));
      }
      return value("A_Pa_s") * std::exp(value("B_K") / (t_k - value("T0_K")));
    }
    case Eta0ModelKind::kWlf: {
      const double dt = temperature_C - reference_temperature_C;
      if (value("C2_K") + dt <= 0.0) {
        return make_error(ErrorCode::kInvalidArgument, "WLF: T = {} C is below the pole",
                          temperature_C);
      }
      return value("eta_ref_Pa_s") * std::exp(-kLn10 * value("C1") * dt / (value("C2_K") + dt));
    }
    case Eta0ModelKind::kCheng:
      if (temperature_C < 0.0 || temperature_C > 100.0) {
        return make_error(ErrorCode::kInvalidArgument, "Cheng: T = {} C outside 0-100 C",
                          temperature_C);
      }
      return cheng_viscosity_Pa_s(value("glycerol_mass_fraction"), temperature_C);
  }
  return make_error(ErrorCode::kInvalidArgument, "eta0 model: unknown model");
}

Expected<double> Eta0Fit::eta0_relative_stderr_at(double temperature_C) const {
  SHEARREV_ASSIGN_OR_RETURN(const double eta0, eta0_at(temperature_C));
  auto value = [&](const std::string& name) {
    const FittedParameter* p = find_parameter(parameters, name);
    return p ? p->value : 0.0;
  };
  const double t_k = temperature_C + kC2K;
  // d ln eta0 / d p for a free parameter `name` (models as in the header comment).
  auto gradient = [&](const std::string& name) -> double {
    switch (model) {
      case Eta0ModelKind::kArrhenius:
        if (name == "Ea_over_R_K") return 1.0 / t_k - 1.0 / (reference_temperature_C + kC2K);
        if (name == "eta_ref_Pa_s") return 1.0 / value(name);
        return 0.0;
      case Eta0ModelKind::kVft: {
        const double d = t_k - value("T0_K");
        if (name == "A_Pa_s") return 1.0 / value(name);
        if (name == "B_K") return 1.0 / d;
        if (name == "T0_K") return value("B_K") / (d * d);
        return 0.0;
      }
      case Eta0ModelKind::kWlf: {
        const double dt = temperature_C - reference_temperature_C;
        const double d = value("C2_K") + dt;
        if (name == "eta_ref_Pa_s") return 1.0 / value(name);
        if (name == "C1") return -kLn10 * dt / d;
        if (name == "C2_K") return kLn10 * value("C1") * dt / (d * d);
        return 0.0;
      }
      case Eta0ModelKind::kCheng: {
        if (name != "glycerol_mass_fraction") return 0.0;
        const double c = value(name), h = 1e-6;
        return (std::log(cheng_viscosity_Pa_s(std::min(1.0, c + h), temperature_C)) -
                std::log(cheng_viscosity_Pa_s(std::max(0.0, c - h), temperature_C))) /
               (std::min(1.0, c + h) - std::max(0.0, c - h));
      }
    }
    return 0.0;
  };
  double var = 0.0;
  const std::size_t k = covariance_names.size();
  if (k > 0 && covariance.size() == k * k) {
    for (std::size_t i = 0; i < k; ++i) {
      for (std::size_t j = 0; j < k; ++j) {
        var +=
            gradient(covariance_names[i]) * covariance[i * k + j] * gradient(covariance_names[j]);
      }
    }
  } else {
    bool any = false;
    for (const auto& p : parameters) {
      if (p.fixed || !p.has_stderr) continue;
      any = true;
      const double g = gradient(p.name);
      var += g * g * p.stderr_value * p.stderr_value;
    }
    if (!any) {
      return make_error(ErrorCode::kInvalidArgument,
                        "eta0 model ({}): no parameter has a standard error; the eta0 "
                        "uncertainty at {} C cannot be propagated",
                        eta0_model_name(model), temperature_C);
    }
  }
  if (!(std::isfinite(var) && var >= 0.0 && eta0 > 0.0)) {
    return make_error(ErrorCode::kNumerical,
                      "eta0 model ({}): the propagated variance at {} C is {} (not a variance)",
                      eta0_model_name(model), temperature_C, var);
  }
  return std::sqrt(var);
}

std::string Eta0Fit::brief_report() const {
  std::string out =
      fmt::format("eta0(T) {} fit to {} temperatures: rms ln residual {:.3g} ({})\n",
                  eta0_model_name(model), n_temperatures, rms_ln_residual, solver.termination);
  for (const auto& p : parameters) {
    out += fmt::format("  {} = {:.6g}{}{} {}\n", p.name, p.value, p.fixed ? " (fixed)" : "",
                       p.has_stderr ? fmt::format(" +- {:.3g}", p.stderr_value) : "", p.unit);
  }
  for (const auto& w : warnings) out += "  warning: " + w + "\n";
  return out;
}

Expected<Eta0Fit> fit_eta0(std::span<const PlateauViscosity> plateaus,
                           const Eta0FitOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  Observations o;
  bool all_se = true;
  for (const auto& p : plateaus) {
    if (!(std::isfinite(p.eta0_Pa_s) && p.eta0_Pa_s > 0.0)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "eta0 fit: state '{}' has eta0 = {} Pa s: non-positive viscosities cannot "
                        "enter a fit in ln eta0",
                        p.label, p.eta0_Pa_s);
    }
    if (!(std::isfinite(p.temperature_C) && p.temperature_C > -kC2K)) {
      return make_error(ErrorCode::kInvalidArgument, "eta0 fit: state '{}' has temperature {} C",
                        p.label, p.temperature_C);
    }
    o.t_c.push_back(p.temperature_C);
    o.t_k.push_back(p.temperature_C + kC2K);
    o.ln_eta.push_back(std::log(p.eta0_Pa_s));
    all_se = all_se && std::isfinite(p.eta0_Pa_s_stderr) && p.eta0_Pa_s_stderr > 0.0;
  }
  const std::size_t n = o.t_c.size();
  for (const auto& p : plateaus) {
    o.sqrt_w.push_back(all_se ? p.eta0_Pa_s / p.eta0_Pa_s_stderr : 1.0);
  }
  o.weighted = all_se;
  Eta0Fit fit;
  fit.model = options.model;
  fit.n_temperatures = n;
  if (!all_se && n > 0) fit.warnings.push_back("not every plateau has a stderr: equal weights");
  const bool three_param =
      options.model == Eta0ModelKind::kVft || options.model == Eta0ModelKind::kWlf;
  const std::size_t n_free =
      options.model == Eta0ModelKind::kCheng ? 1 : (three_param && !options.fixed_T0_K ? 3 : 2);
  const std::size_t n_prior = three_param && options.T0_prior_K && !options.fixed_T0_K ? 1 : 0;
  if (n < std::max<std::size_t>(2, n_free - n_prior)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "eta0 fit ({}): {} temperatures given, need at least {}{}",
                      eta0_model_name(options.model), n, std::max<std::size_t>(2, n_free - n_prior),
                      three_param ? " (or fix T0 / give a T0 prior)" : "");
  }
  {
    double lo = o.t_c.front(), hi = o.t_c.front();
    for (double t : o.t_c) {
      lo = std::min(lo, t);
      hi = std::max(hi, t);
    }
    if (hi - lo < 1e-6) {
      return make_error(ErrorCode::kInvalidArgument,
                        "eta0 fit: all {} plateaus are at {} C; a temperature law needs different "
                        "temperatures",
                        n, lo);
    }
  }
  double mean_t = 0.0;
  for (double t : o.t_c) mean_t += t / static_cast<double>(n);
  fit.reference_temperature_C = options.reference_temperature_C.value_or(mean_t);
  const double tr_k = fit.reference_temperature_C + kC2K;
  const double t_min_k = *std::min_element(o.t_k.begin(), o.t_k.end());

  // Covariance scale: max(1, chi2/dof) with stderr-weights, chi2/dof without; dof = 0 -> 1.
  auto scale_for = [&](double chi2, std::size_t n_params, bool& has_stderr) {
    const std::size_t dof = n + n_prior > n_params ? n + n_prior - n_params : 0;
    has_stderr = true;
    if (dof == 0) {
      if (!all_se) has_stderr = false;
      fit.warnings.push_back("no spare degrees of freedom: stderr from the plateau errors only");
      return 1.0;
    }
    const double red = chi2 / static_cast<double>(dof);
    return all_se ? std::max(1.0, red) : red;
  };
  auto push = [&](std::string name, double value, double var, bool has, bool fixed,
                  std::string unit) {
    FittedParameter p{std::move(name), value, 0.0, has && !fixed, fixed, std::move(unit)};
    if (p.has_stderr) p.stderr_value = std::sqrt(std::max(0.0, var));
    fit.parameters.push_back(std::move(p));
  };

  std::vector<double> model_ln(n);
  if (options.model == Eta0ModelKind::kArrhenius) {
    std::vector<double> u;
    for (double t : o.t_k) u.push_back(1.0 / t - 1.0 / tr_k);
    double c0 = 0.0, c1 = 0.0;
    const double chi2 = line_fit(u, o, c0, c1);
    double sw = 0, su = 0, suu = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double w = o.sqrt_w[i] * o.sqrt_w[i];
      sw += w;
      su += w * u[i];
      suu += w * u[i] * u[i];
    }
    const double det = sw * suu - su * su;
    bool has = false;
    const double scale = scale_for(chi2, 2, has);
    push("Ea_over_R_K", c1, sw / det * scale, has, false, "K");
    push("eta_ref_Pa_s", std::exp(c0), std::exp(2.0 * c0) * suu / det * scale, has, false, "Pa s");
    push("T_ref_C", fit.reference_temperature_C, 0.0, false, true, "C");
    if (has) {  // (Ea/R, eta_ref) from (c1, c0): eta_ref = exp(c0)
      const double er = std::exp(c0);
      fit.covariance_names = {"Ea_over_R_K", "eta_ref_Pa_s"};
      fit.covariance = {sw / det * scale, -su / det * scale * er, -su / det * scale * er,
                        suu / det * scale * er * er};
    }
    fit.solver = SolverSummary{"linear least squares", true, 1, 0.0, 0.5 * chi2, "closed form"};
    for (std::size_t i = 0; i < n; ++i) model_ln[i] = c0 + c1 * u[i];
  } else {
    ceres::Problem problem;
    ceres::Solver::Options solver_options = detail::quiet_solver_options(options.max_iterations);
    std::vector<const double*> blocks;
    std::vector<int> sizes;
    double p0 = 0.0, p1 = 0.0, p2 = 0.0;  // VFT: lnA, B, T0; WLF: ln eta_ref, C1, C2; Cheng: C_m
    if (options.model == Eta0ModelKind::kCheng) {
      for (double t : o.t_c) {
        if (t < 0.0 || t > 100.0) {
          return make_error(ErrorCode::kInvalidArgument,
                            "eta0 fit (cheng): temperature {} C outside Cheng's 0-100 C", t);
        }
      }
      double best = std::numeric_limits<double>::infinity();
      for (int k = 0; k <= 200; ++k) {
        const double c = k / 200.0;
        double sse = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
          const double r =
              o.sqrt_w[i] * (o.ln_eta[i] - std::log(cheng_viscosity_Pa_s(c, o.t_c[i])));
          sse += r * r;
        }
        if (sse < best) {
          best = sse;
          p0 = c;
        }
      }
      for (std::size_t i = 0; i < n; ++i) {
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ChengResidual, 1, 1>(
                                     new ChengResidual{o.t_c[i], o.ln_eta[i], o.sqrt_w[i]}),
                                 nullptr, &p0);
      }
      problem.SetParameterLowerBound(&p0, 0, 0.0);
      problem.SetParameterUpperBound(&p0, 0, 1.0);
      blocks = {&p0};
      sizes = {1};
    } else {
      double ln_a = 0.0, b = 0.0, t0 = 0.0;
      vft_start(o, options.fixed_T0_K, ln_a, b, t0);
      if (options.T0_prior_K && !options.fixed_T0_K) {
        t0 = std::clamp(*options.T0_prior_K, 0.0, t_min_k - 2.0);
        std::vector<double> u;
        for (double t : o.t_k) u.push_back(1.0 / (t - t0));
        line_fit(u, o, ln_a, b);
      }
      if (options.fixed_T0_K && *options.fixed_T0_K >= t_min_k) {
        return make_error(ErrorCode::kInvalidArgument,
                          "eta0 fit: fixed T0 = {} K is not below the coldest state ({} K)",
                          *options.fixed_T0_K, t_min_k);
      }
      if (options.model == Eta0ModelKind::kVft) {
        p0 = ln_a;
        p1 = b;
        p2 = t0;
        for (std::size_t i = 0; i < n; ++i) {
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<VftResidual, 1, 1, 1, 1>(
                                       new VftResidual{o.t_k[i], o.ln_eta[i], o.sqrt_w[i]}),
                                   nullptr, &p0, &p1, &p2);
        }
        if (!options.fixed_T0_K) {
          problem.SetParameterLowerBound(&p2, 0, 0.0);
          problem.SetParameterUpperBound(&p2, 0, t_min_k - 1.0);
          if (options.T0_prior_K) {
            problem.AddResidualBlock(
                new ceres::AutoDiffCostFunction<PriorResidual, 1, 1>(
                    new PriorResidual{1.0, 0.0, *options.T0_prior_K, options.T0_prior_sigma_K}),
                nullptr, &p2);
          }
        }
      } else {  // WLF = VFT with C2 = T_ref - T0, C1 = B / (ln10 C2), ln eta_ref = ln A + B/C2
        p2 = tr_k - t0;
        p1 = b / (kLn10 * p2);
        p0 = ln_a + b / p2;
        for (std::size_t i = 0; i < n; ++i) {
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<WlfResidual, 1, 1, 1, 1>(
                                       new WlfResidual{o.t_k[i] - tr_k, o.ln_eta[i], o.sqrt_w[i]}),
                                   nullptr, &p0, &p1, &p2);
        }
        if (!options.fixed_T0_K) {
          problem.SetParameterLowerBound(&p2, 0, tr_k - t_min_k + 1.0);
          problem.SetParameterUpperBound(&p2, 0, tr_k);
          if (options.T0_prior_K) {
            problem.AddResidualBlock(
                new ceres::AutoDiffCostFunction<PriorResidual, 1, 1>(
                    new PriorResidual{-1.0, tr_k, *options.T0_prior_K, options.T0_prior_sigma_K}),
                nullptr, &p2);
          }
        }
      }
      if (options.fixed_T0_K) problem.SetParameterBlockConstant(&p2);
      blocks = {&p0, &p1};
      sizes = {1, 1};
      if (!options.fixed_T0_K) {
        blocks.push_back(&p2);
        sizes.push_back(1);
      }
    }
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    fit.solver = detail::summarize(summary);
    std::vector<double> cov;
    const bool cov_ok = detail::covariance(problem, blocks, sizes, cov);
    bool has = false;
    const double scale = scale_for(2.0 * summary.final_cost, blocks.size(), has);
    has = has && cov_ok;
    if (!cov_ok) fit.warnings.push_back("covariance not available (rank-deficient Jacobian)");
    const std::size_t k = blocks.size();
    auto var = [&](std::size_t i, std::size_t j) { return cov_ok ? cov[i * k + j] * scale : 0.0; };
    // Covariance in the reported parameters: the first block is ln(prefactor) for VFT and WLF,
    // so its row and column are multiplied by the prefactor (Jacobian diag(exp(p0), 1, 1)).
    auto keep_covariance = [&](std::vector<std::string> names, double first_factor) {
      if (!has) return;
      fit.covariance_names = std::move(names);
      fit.covariance.assign(k * k, 0.0);
      for (std::size_t i = 0; i < k; ++i) {
        for (std::size_t j = 0; j < k; ++j) {
          fit.covariance[i * k + j] =
              var(i, j) * (i == 0 ? first_factor : 1.0) * (j == 0 ? first_factor : 1.0);
        }
      }
    };
    if (options.model == Eta0ModelKind::kCheng) {
      push("glycerol_mass_fraction", p0, var(0, 0), has, false, "");
      keep_covariance({"glycerol_mass_fraction"}, 1.0);
      for (std::size_t i = 0; i < n; ++i)
        model_ln[i] = std::log(cheng_viscosity_Pa_s(p0, o.t_c[i]));
    } else if (options.model == Eta0ModelKind::kVft) {
      push("A_Pa_s", std::exp(p0), std::exp(2.0 * p0) * var(0, 0), has, false, "Pa s");
      push("B_K", p1, var(1, 1), has, false, "K");
      push("T0_K", p2, options.fixed_T0_K ? 0.0 : var(2, 2), has, options.fixed_T0_K.has_value(),
           "K");
      keep_covariance(k == 3 ? std::vector<std::string>{"A_Pa_s", "B_K", "T0_K"}
                             : std::vector<std::string>{"A_Pa_s", "B_K"},
                      std::exp(p0));
      for (std::size_t i = 0; i < n; ++i) model_ln[i] = p0 + p1 / (o.t_k[i] - p2);
    } else {
      push("eta_ref_Pa_s", std::exp(p0), std::exp(2.0 * p0) * var(0, 0), has, false, "Pa s");
      push("C1", p1, var(1, 1), has, false, "");
      push("C2_K", p2, options.fixed_T0_K ? 0.0 : var(2, 2), has, options.fixed_T0_K.has_value(),
           "K");
      push("T_ref_C", fit.reference_temperature_C, 0.0, false, true, "C");
      keep_covariance(k == 3 ? std::vector<std::string>{"eta_ref_Pa_s", "C1", "C2_K"}
                             : std::vector<std::string>{"eta_ref_Pa_s", "C1"},
                      std::exp(p0));
      for (std::size_t i = 0; i < n; ++i) {
        const double dt = o.t_k[i] - tr_k;
        model_ln[i] = p0 - kLn10 * p1 * dt / (p2 + dt);
      }
    }
    if (three_param && !options.fixed_T0_K) {
      const FittedParameter* t0p = fit.parameters.back().name == "T_ref_C"
                                       ? &fit.parameters[fit.parameters.size() - 2]
                                       : &fit.parameters.back();
      if (!t0p->has_stderr || t0p->stderr_value > 0.2 * std::abs(t0p->value) || n < 4) {
        fit.warnings.push_back(fmt::format(
            "{}: T0/C2 poorly determined over {:.0f} K ({} temperatures); fix T0 or give a prior",
            eta0_model_name(options.model), *std::max_element(o.t_k.begin(), o.t_k.end()) - t_min_k,
            n));
      }
    }
  }
  double ss = 0.0;
  fit.ln_residuals.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    fit.ln_residuals[i] = o.ln_eta[i] - model_ln[i];
    ss += fit.ln_residuals[i] * fit.ln_residuals[i];
  }
  fit.rms_ln_residual = std::sqrt(ss / static_cast<double>(n));
  for (const auto& p : fit.parameters) {
    if (!std::isfinite(p.value) || !std::isfinite(p.stderr_value)) {
      return make_error(ErrorCode::kNumerical, "eta0 fit ({}): parameter {} is not finite",
                        eta0_model_name(options.model), p.name);
    }
  }
  return fit;
}

}  // namespace shearrev::fit
