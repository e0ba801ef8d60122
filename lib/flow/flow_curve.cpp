#include "flow/flow_curve.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace shearrev::flow {

std::string describe_flags(std::uint32_t flags) {
  if (flags == 0) return "ok";
  static constexpr std::pair<std::uint32_t, const char*> kNames[] = {
      {kFlagBelowTorqueResolution, "below torque resolution"},
      {kFlagNonPositiveStress, "non-positive stress"},
      {kFlagNonPositiveViscosity, "non-positive viscosity"},
      {kFlagNonPositiveShearRate, "non-positive shear rate"},
      {kFlagNotFinite, "not finite"},
      {kFlagUserExcluded, "excluded by the user"},
  };
  std::string out;
  for (const auto& [bit, name] : kNames) {
    if ((flags & bit) == 0) continue;
    if (!out.empty()) out += ", ";
    out += name;
  }
  return out;
}

std::size_t FlowCurve::usable_count() const {
  return static_cast<std::size_t>(
      std::count_if(points.begin(), points.end(), [](const FlowPoint& p) { return p.usable(); }));
}

Expected<double> FlowCurve::resolved_temperature_C() const {
  if (std::isfinite(temperature_C)) return temperature_C;
  double sum = 0.0;
  std::size_t n = 0;
  for (const auto& p : points) {
    if (std::isfinite(p.temperature_C)) {
      sum += p.temperature_C;
      ++n;
    }
  }
  if (n == 0) {
    return make_error(ErrorCode::kNotFound,
                      "flow curve '{}': no temperature (neither the state's nor any point's)",
                      label);
  }
  return sum / static_cast<double>(n);
}

Expected<FlowCurve> make_flow_curve(std::string label, double temperature_C,
                                    std::span<const double> stress_Pa,
                                    std::span<const double> shear_rate_1_per_s,
                                    std::span<const double> viscosity_Pa_s,
                                    std::span<const double> torque_N_m) {
  const std::size_t n = stress_Pa.size();
  auto check_len = [&](std::span<const double> column, const char* name) -> Status {
    if (!column.empty() && column.size() != n) {
      return make_error(ErrorCode::kInvalidArgument,
                        "flow curve '{}': column {} has {} values, stress has {}", label, name,
                        column.size(), n);
    }
    return Status::ok();
  };
  if (shear_rate_1_per_s.size() != n) {
    return make_error(ErrorCode::kInvalidArgument,
                      "flow curve '{}': column shear rate has {} values, stress has {}", label,
                      shear_rate_1_per_s.size(), n);
  }
  SHEARREV_RETURN_IF_ERROR(check_len(viscosity_Pa_s, "viscosity"));
  SHEARREV_RETURN_IF_ERROR(check_len(torque_N_m, "torque"));
  FlowCurve curve;
  curve.label = std::move(label);
  curve.temperature_C = temperature_C;
  curve.points.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    FlowPoint& p = curve.points[i];
    p.stress_Pa = stress_Pa[i];
    p.shear_rate_1_per_s = shear_rate_1_per_s[i];
    p.viscosity_Pa_s =
        viscosity_Pa_s.empty() ? stress_Pa[i] / shear_rate_1_per_s[i] : viscosity_Pa_s[i];
    if (!torque_N_m.empty()) p.torque_N_m = torque_N_m[i];
  }
  return curve;
}

Status FlagOptions::validate() const {
  if (!(std::isfinite(torque_resolution_N_m) && torque_resolution_N_m >= 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "flag options: torque_resolution_N_m = {} must be finite and >= 0",
                      torque_resolution_N_m);
  }
  if (!(std::isfinite(stress_per_torque_Pa_per_N_m) && stress_per_torque_Pa_per_N_m >= 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "flag options: stress_per_torque_Pa_per_N_m = {} must be finite and >= 0",
                      stress_per_torque_Pa_per_N_m);
  }
  return Status::ok();
}

Expected<FlaggedCurve> flag_points(const FlowCurve& curve, const FlagOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  FlaggedCurve out{curve, {}};
  FlagSummary& s = out.summary;
  s.n_points = curve.points.size();
  for (auto& p : out.curve.points) p.flags = 0;
  for (std::size_t index : options.excluded_points) {
    if (index >= s.n_points) {
      return make_error(ErrorCode::kInvalidArgument,
                        "flow curve '{}': excluded point {} is beyond the curve ({} points)",
                        curve.label, index, s.n_points);
    }
    out.curve.points[index].flags |= kFlagUserExcluded;
  }
  for (auto& p : out.curve.points) {
    if (!std::isfinite(p.stress_Pa) || !std::isfinite(p.shear_rate_1_per_s) ||
        !std::isfinite(p.viscosity_Pa_s)) {
      p.flags |= kFlagNotFinite;
    }
    if (p.stress_Pa <= 0.0) p.flags |= kFlagNonPositiveStress;
    if (p.viscosity_Pa_s <= 0.0) p.flags |= kFlagNonPositiveViscosity;
    if (p.shear_rate_1_per_s <= 0.0) p.flags |= kFlagNonPositiveShearRate;
    if (options.torque_resolution_N_m > 0.0) {
      double torque = p.torque_N_m;
      if (!std::isfinite(torque) && options.stress_per_torque_Pa_per_N_m > 0.0 &&
          std::isfinite(p.stress_Pa)) {
        torque = p.stress_Pa / options.stress_per_torque_Pa_per_N_m;
      }
      if (std::isfinite(torque) && std::abs(torque) < options.torque_resolution_N_m) {
        p.flags |= kFlagBelowTorqueResolution;
      }
    }
    if (p.flags == 0) ++s.n_usable;
    if (p.flags & kFlagBelowTorqueResolution) ++s.n_below_torque_resolution;
    if (p.flags & kFlagNonPositiveStress) ++s.n_non_positive_stress;
    if (p.flags & kFlagNonPositiveViscosity) ++s.n_non_positive_viscosity;
    if (p.flags & kFlagNonPositiveShearRate) ++s.n_non_positive_shear_rate;
    if (p.flags & kFlagNotFinite) ++s.n_not_finite;
    if (p.flags & kFlagUserExcluded) ++s.n_user_excluded;
    if (p.flags & (kFlagNonPositiveStress | kFlagNonPositiveViscosity | kFlagNonPositiveShearRate |
                   kFlagNotFinite)) {
      ++s.n_non_positive_or_not_finite;
    }
  }
  auto warn = [&](std::size_t count, const std::string& what) {
    if (count > 0) {
      s.warnings.push_back(
          fmt::format("flow curve '{}': {} of {} points {}", curve.label, count, s.n_points, what));
    }
  };
  warn(s.n_below_torque_resolution,
       fmt::format("below torque resolution {:g} N m", options.torque_resolution_N_m));
  if (s.n_non_positive_or_not_finite > 0) {
    std::vector<std::string> parts;
    auto part = [&](std::size_t count, const char* what, const std::string& channel) {
      if (count == 0) return;
      parts.push_back(channel.empty() ? fmt::format("{} in {}", what, count)
                                      : fmt::format("{} in {} ('{}')", what, count, channel));
    };
    part(s.n_non_positive_stress, "stress <= 0", curve.stress_channel);
    part(s.n_non_positive_viscosity, "viscosity <= 0", curve.viscosity_channel);
    part(s.n_non_positive_shear_rate, "shear rate <= 0", curve.shear_rate_channel);
    part(s.n_not_finite, "a non-finite value", "");
    warn(s.n_non_positive_or_not_finite,
         fmt::format("left out (a log-log fit needs values > 0): {}", fmt::join(parts, ", ")));
  }
  warn(s.n_user_excluded, "excluded by the user");
  return out;
}

std::vector<FlowCurve> merge_same_temperature(std::span<const FlowCurve> curves,
                                              double tolerance_K) {
  std::vector<FlowCurve> merged;
  std::vector<std::size_t> members;  // how many curves went into merged[k]
  for (const auto& c : curves) {
    auto t = c.resolved_temperature_C();
    bool done = false;
    if (t) {
      for (std::size_t k = 0; k < merged.size(); ++k) {
        auto tk = merged[k].resolved_temperature_C();
        if (tk && std::abs(*tk - *t) <= tolerance_K) {
          const double n = static_cast<double>(members[k]);
          merged[k].temperature_C = (*tk * n + *t) / (n + 1.0);
          merged[k].label += " + " + c.label;
          merged[k].points.insert(merged[k].points.end(), c.points.begin(), c.points.end());
          ++members[k];
          done = true;
          break;
        }
      }
    }
    if (!done) {
      merged.push_back(c);
      if (t) merged.back().temperature_C = *t;
      members.push_back(1);
    }
  }
  return merged;
}

std::size_t RelativeViscosityCurve::usable_count() const {
  return static_cast<std::size_t>(std::count(flags.begin(), flags.end(), 0u));
}

double RelativeViscosityCurve::stderr_with_eta0(std::size_t i) const {
  const double eta = relative_viscosity[i];
  const double point = relative_viscosity_stderr[i] / eta;
  const bool has_point = std::isfinite(point) && point >= 0.0;
  if (!has_point && !(eta0_relative_stderr > 0.0)) return kNaN;
  const double p2 = has_point ? point * point : 0.0;
  return std::abs(eta) * std::sqrt(p2 + eta0_relative_stderr * eta0_relative_stderr);
}

Expected<RelativeViscosityCurve> relative_viscosity(const FlowCurve& curve, double eta0_Pa_s,
                                                    double eta0_relative_stderr) {
  if (!(std::isfinite(eta0_Pa_s) && eta0_Pa_s > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "flow curve '{}': solvent viscosity eta0 = {} Pa s must be finite and > 0",
                      curve.label, eta0_Pa_s);
  }
  if (!(std::isfinite(eta0_relative_stderr) && eta0_relative_stderr >= 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "flow curve '{}': eta0 relative stderr = {} must be finite and >= 0",
                      curve.label, eta0_relative_stderr);
  }
  RelativeViscosityCurve out;
  out.label = curve.label;
  auto t = curve.resolved_temperature_C();
  out.temperature_C = t ? *t : kNaN;
  out.eta0_Pa_s = eta0_Pa_s;
  out.eta0_relative_stderr = eta0_relative_stderr;
  const std::size_t n = curve.points.size();
  out.stress_Pa.reserve(n);
  out.relative_viscosity.reserve(n);
  out.relative_viscosity_stderr.reserve(n);
  out.flags.reserve(n);
  for (const auto& p : curve.points) {
    out.stress_Pa.push_back(p.stress_Pa);
    out.relative_viscosity.push_back(p.viscosity_Pa_s / eta0_Pa_s);
    out.relative_viscosity_stderr.push_back(p.viscosity_stderr_Pa_s / eta0_Pa_s);
    out.flags.push_back(p.flags);
  }
  return out;
}

Expected<RelativeViscosityCurve> relative_viscosity(const FlowCurve& curve,
                                                    const Eta0Model& eta0_model) {
  SHEARREV_ASSIGN_OR_RETURN(const double t, curve.resolved_temperature_C());
  auto eta0 = eta0_model(t);
  if (!eta0) return eta0.error().with_context(fmt::format("flow curve '{}'", curve.label));
  return relative_viscosity(curve, *eta0);
}

Expected<RelativeViscosityCurve> make_relative_viscosity_curve(
    std::string label, double temperature_C, std::span<const double> stress_Pa,
    std::span<const double> relative_viscosity, std::span<const double> stderr_values) {
  if (relative_viscosity.size() != stress_Pa.size() ||
      (!stderr_values.empty() && stderr_values.size() != stress_Pa.size())) {
    return make_error(ErrorCode::kInvalidArgument,
                      "relative viscosity curve '{}': {} stresses, {} eta_r, {} stderr values "
                      "(lengths must agree)",
                      label, stress_Pa.size(), relative_viscosity.size(), stderr_values.size());
  }
  RelativeViscosityCurve out;
  out.label = std::move(label);
  out.temperature_C = temperature_C;
  out.eta0_Pa_s = 1.0;
  out.stress_Pa.assign(stress_Pa.begin(), stress_Pa.end());
  out.relative_viscosity.assign(relative_viscosity.begin(), relative_viscosity.end());
  if (stderr_values.empty()) {
    out.relative_viscosity_stderr.assign(stress_Pa.size(), kNaN);
  } else {
    out.relative_viscosity_stderr.assign(stderr_values.begin(), stderr_values.end());
  }
  out.flags.assign(stress_Pa.size(), 0u);
  for (std::size_t i = 0; i < stress_Pa.size(); ++i) {
    if (!std::isfinite(stress_Pa[i]) || !std::isfinite(relative_viscosity[i])) {
      out.flags[i] |= kFlagNotFinite;
    }
    if (stress_Pa[i] <= 0.0) out.flags[i] |= kFlagNonPositiveStress;
    if (relative_viscosity[i] <= 0.0) out.flags[i] |= kFlagNonPositiveViscosity;
  }
  return out;
}

}  // namespace shearrev::flow
