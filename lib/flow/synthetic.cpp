#include "flow/synthetic.hpp"

#include <fmt/format.h>

#include <cmath>
#include <random>

namespace shearrev::flow {

namespace {
Status require(bool ok, const char* what, double value, const char* rule) {
  if (ok) return Status::ok();
  return make_error(ErrorCode::kInvalidArgument, "synthetic options: {} = {} {}", what, value,
                    rule);
}
std::vector<double> log_spaced(double lo, double hi, std::size_t n) {
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = n == 1 ? 0.0 : static_cast<double>(i) / static_cast<double>(n - 1);
    v[i] = lo * std::pow(hi / lo, t);
  }
  return v;
}
}  // namespace

Status SyntheticWcOptions::validate() const {
  SHEARREV_RETURN_IF_ERROR(model.validate());
  SHEARREV_RETURN_IF_ERROR(require(std::isfinite(volume_fraction) && volume_fraction > 0.0,
                                   "volume_fraction", volume_fraction, "must be > 0"));
  SHEARREV_RETURN_IF_ERROR(
      require(std::isfinite(eta0_Pa_s) && eta0_Pa_s > 0.0, "eta0_Pa_s", eta0_Pa_s, "must be > 0"));
  SHEARREV_RETURN_IF_ERROR(require(std::isfinite(min_stress_Pa) && min_stress_Pa > 0.0,
                                   "min_stress_Pa", min_stress_Pa, "must be > 0"));
  SHEARREV_RETURN_IF_ERROR(require(std::isfinite(max_stress_Pa) && max_stress_Pa > min_stress_Pa,
                                   "max_stress_Pa", max_stress_Pa, "must be > min_stress_Pa"));
  SHEARREV_RETURN_IF_ERROR(
      require(n_points >= 2, "n_points", static_cast<double>(n_points), "must be >= 2"));
  SHEARREV_RETURN_IF_ERROR(require(std::isfinite(relative_noise) && relative_noise >= 0.0,
                                   "relative_noise", relative_noise, "must be >= 0"));
  return require(std::isfinite(stress_per_torque_Pa_per_N_m) && stress_per_torque_Pa_per_N_m >= 0.0,
                 "stress_per_torque_Pa_per_N_m", stress_per_torque_Pa_per_N_m, "must be >= 0");
}

Expected<FlowCurve> synthetic_wc_flow_curve(const SyntheticWcOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  FlowCurve curve;
  curve.label = fmt::format("phi={:.3f}", options.volume_fraction);
  curve.temperature_C = options.temperature_C;
  for (double sigma : log_spaced(options.min_stress_Pa, options.max_stress_Pa, options.n_points)) {
    SHEARREV_ASSIGN_OR_RETURN(const double eta_r,
                              wc_relative_viscosity(sigma, options.volume_fraction, options.model));
    const double eta_true = eta_r * options.eta0_Pa_s;
    FlowPoint p;
    p.stress_Pa = sigma;
    p.viscosity_Pa_s = eta_true * std::exp(options.relative_noise * normal(rng));
    p.viscosity_stderr_Pa_s = options.relative_noise * eta_true;
    p.shear_rate_1_per_s = sigma / p.viscosity_Pa_s;
    p.temperature_C = options.temperature_C;
    if (options.stress_per_torque_Pa_per_N_m > 0.0) {
      p.torque_N_m = sigma / options.stress_per_torque_Pa_per_N_m;
    }
    curve.points.push_back(p);
  }
  return curve;
}

Status SyntheticSweepOptions::validate() const {
  if (temperatures_C.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "synthetic sweep: no temperatures given");
  }
  if (!eta0) return make_error(ErrorCode::kInvalidArgument, "synthetic sweep: no eta0(T) given");
  if (!eta0_error_factors.empty() && eta0_error_factors.size() != temperatures_C.size()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "synthetic sweep: {} eta0 error factors for {} temperatures",
                      eta0_error_factors.size(), temperatures_C.size());
  }
  for (double c : eta0_error_factors) {
    SHEARREV_RETURN_IF_ERROR(
        require(std::isfinite(c) && c > 0.0, "eta0_error_factors[]", c, "must be > 0"));
  }
  return require(std::isfinite(onset_exponent), "onset_exponent", onset_exponent, "must be finite");
}

Expected<SyntheticSweep> synthetic_wc_sweep(const SyntheticSweepOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  SyntheticSweep sweep;
  const double eta0_ref = options.eta0(options.temperatures_C.front());
  for (std::size_t i = 0; i < options.temperatures_C.size(); ++i) {
    const double t = options.temperatures_C[i];
    SyntheticWcOptions c = options.curve;
    c.temperature_C = t;
    c.eta0_Pa_s = options.eta0(t);
    c.seed = options.curve.seed + i;
    c.model.sigma_star_Pa *= std::pow(c.eta0_Pa_s / eta0_ref, options.onset_exponent);
    SHEARREV_ASSIGN_OR_RETURN(FlowCurve curve, synthetic_wc_flow_curve(c));
    curve.label = fmt::format("{:g} C", t);
    const double factor = options.eta0_error_factors.empty() ? 1.0 : options.eta0_error_factors[i];
    sweep.curves.push_back(std::move(curve));
    sweep.true_eta0_Pa_s.push_back(c.eta0_Pa_s);
    sweep.assumed_eta0_Pa_s.push_back(factor * c.eta0_Pa_s);
  }
  return sweep;
}

Status SyntheticNewtonianOptions::validate() const {
  SHEARREV_RETURN_IF_ERROR(
      require(std::isfinite(eta0_Pa_s) && eta0_Pa_s > 0.0, "eta0_Pa_s", eta0_Pa_s, "must be > 0"));
  SHEARREV_RETURN_IF_ERROR(require(std::isfinite(min_rate_1_per_s) && min_rate_1_per_s > 0.0,
                                   "min_rate_1_per_s", min_rate_1_per_s, "must be > 0"));
  SHEARREV_RETURN_IF_ERROR(
      require(std::isfinite(max_rate_1_per_s) && max_rate_1_per_s > min_rate_1_per_s,
              "max_rate_1_per_s", max_rate_1_per_s, "must be > min_rate_1_per_s"));
  SHEARREV_RETURN_IF_ERROR(
      require(n_points >= 1, "n_points", static_cast<double>(n_points), "must be >= 1"));
  SHEARREV_RETURN_IF_ERROR(require(std::isfinite(relative_noise) && relative_noise >= 0.0,
                                   "relative_noise", relative_noise, "must be >= 0"));
  SHEARREV_RETURN_IF_ERROR(require(std::isfinite(torque_noise_N_m) && torque_noise_N_m >= 0.0,
                                   "torque_noise_N_m", torque_noise_N_m, "must be >= 0"));
  SHEARREV_RETURN_IF_ERROR(require(std::isfinite(torque_offset_N_m), "torque_offset_N_m",
                                   torque_offset_N_m, "must be finite"));
  SHEARREV_RETURN_IF_ERROR(require(std::isfinite(torque_step_N_m) && torque_step_N_m >= 0.0,
                                   "torque_step_N_m", torque_step_N_m, "must be >= 0"));
  return require(std::isfinite(stress_per_torque_Pa_per_N_m) && stress_per_torque_Pa_per_N_m > 0.0,
                 "stress_per_torque_Pa_per_N_m", stress_per_torque_Pa_per_N_m, "must be > 0");
}

Expected<FlowCurve> synthetic_newtonian_curve(const SyntheticNewtonianOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  FlowCurve curve;
  curve.label = fmt::format("{:g} C", options.temperature_C);
  curve.temperature_C = options.temperature_C;
  for (double rate :
       log_spaced(options.min_rate_1_per_s, options.max_rate_1_per_s, options.n_points)) {
    const double torque_true = options.eta0_Pa_s * rate / options.stress_per_torque_Pa_per_N_m;
    double torque = torque_true * (1.0 + options.relative_noise * normal(rng)) +
                    options.torque_noise_N_m * normal(rng) + options.torque_offset_N_m;
    if (options.torque_step_N_m > 0.0) {
      torque = std::round(torque / options.torque_step_N_m) * options.torque_step_N_m;
    }
    FlowPoint p;
    p.shear_rate_1_per_s = rate;
    p.torque_N_m = torque;
    p.stress_Pa = torque * options.stress_per_torque_Pa_per_N_m;
    p.viscosity_Pa_s = p.stress_Pa / rate;
    p.temperature_C = options.temperature_C;
    curve.points.push_back(p);
  }
  return curve;
}

}  // namespace shearrev::flow
