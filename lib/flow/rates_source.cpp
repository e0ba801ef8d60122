#include "flow/rates_source.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <numeric>
#include <optional>

namespace shearrev::flow {
namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

/// Row indices grouped by temperature (within tolerance of the group's first row), groups in
/// order of first appearance; rows without a temperature form the last group.
std::vector<std::vector<std::size_t>> temperature_groups(const ReversalRatesTable& table,
                                                         double tolerance_K) {
  std::vector<std::vector<std::size_t>> groups;
  std::vector<double> group_t;
  std::vector<std::size_t> no_temperature;
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const double t = table.rows[i].temperature_C;
    if (!std::isfinite(t)) {
      no_temperature.push_back(i);
      continue;
    }
    bool placed = false;
    for (std::size_t g = 0; g < groups.size() && !placed; ++g) {
      if (std::abs(group_t[g] - t) <= tolerance_K) {
        groups[g].push_back(i);
        placed = true;
      }
    }
    if (!placed) {
      groups.push_back({i});
      group_t.push_back(t);
    }
  }
  if (!no_temperature.empty()) groups.push_back(std::move(no_temperature));
  for (auto& g : groups) {
    std::stable_sort(g.begin(), g.end(), [&](std::size_t a, std::size_t b) {
      return table.rows[a].shear_rate_1_per_s < table.rows[b].shear_rate_1_per_s;
    });
  }
  return groups;
}

double mean_temperature(const ReversalRatesTable& table, const std::vector<std::size_t>& group) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t i : group) {
    if (std::isfinite(table.rows[i].temperature_C)) {
      sum += table.rows[i].temperature_C;
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : kNaN;
}

std::string state_label(const ReversalRatesTable& table, double temperature_C,
                        ReversalComponent component) {
  const std::string t =
      std::isfinite(temperature_C) ? fmt::format("{:g} C", temperature_C) : "no temperature";
  return fmt::format("{} {} eta_{}", table.path, t, reversal_component_name(component));
}

}  // namespace

std::string_view reversal_component_name(ReversalComponent component) {
  switch (component) {
    case ReversalComponent::kSteady:
      return "inf";
    case ReversalComponent::kHydrodynamic:
      return "H";
    case ReversalComponent::kContact:
      return "C";
  }
  return "inf";
}

Expected<ReversalComponent> parse_reversal_component(std::string_view name) {
  const std::string n = lower(name);
  if (n == "inf" || n == "steady" || n == "eta_inf") return ReversalComponent::kSteady;
  if (n == "h" || n == "hydro" || n == "hydrodynamic" || n == "eta_h") {
    return ReversalComponent::kHydrodynamic;
  }
  if (n == "c" || n == "contact" || n == "eta_c") return ReversalComponent::kContact;
  return make_error(ErrorCode::kInvalidArgument,
                    "reversal component '{}' unknown; expected inf, H or C", name);
}

double ReversalRate::value(ReversalComponent component) const {
  switch (component) {
    case ReversalComponent::kSteady:
      return eta_inf;
    case ReversalComponent::kHydrodynamic:
      return eta_H;
    case ReversalComponent::kContact:
      return eta_C;
  }
  return kNaN;
}

double ReversalRate::stderr_of(ReversalComponent component) const {
  switch (component) {
    case ReversalComponent::kSteady:
      return eta_inf_stderr;
    case ReversalComponent::kHydrodynamic:
      return eta_H_stderr;
    case ReversalComponent::kContact:
      return eta_C_stderr;
  }
  return kNaN;
}

double ReversalRate::steady_stress_Pa() const { return eta_inf * eta0_Pa_s * shear_rate_1_per_s; }

Expected<std::vector<FlowCurve>> reversal_flow_curves(const ReversalRatesTable& table,
                                                      ReversalComponent component,
                                                      double tolerance_K) {
  if (table.rows.empty()) {
    return make_error(ErrorCode::kNotFound,
                      "{}: no rows after the header; expected one row per "
                      "analysed input",
                      table.path);
  }
  std::vector<FlowCurve> curves;
  for (const auto& group : temperature_groups(table, tolerance_K)) {
    FlowCurve curve;
    curve.temperature_C = mean_temperature(table, group);
    curve.label = state_label(table, curve.temperature_C, component);
    for (std::size_t i : group) {
      const ReversalRate& row = table.rows[i];
      FlowPoint p;
      p.stress_Pa = row.steady_stress_Pa();
      p.shear_rate_1_per_s = row.shear_rate_1_per_s;
      p.viscosity_Pa_s = row.value(component) * row.eta0_Pa_s;
      p.viscosity_stderr_Pa_s = row.stderr_of(component) * row.eta0_Pa_s;
      p.temperature_C = row.temperature_C;
      curve.points.push_back(p);
    }
    curves.push_back(std::move(curve));
  }
  return curves;
}

Expected<std::vector<RelativeViscosityCurve>> reversal_relative_curves(
    const ReversalRatesTable& table, ReversalComponent component, double tolerance_K) {
  if (table.rows.empty()) {
    return make_error(ErrorCode::kNotFound,
                      "{}: no rows after the header; expected one row per "
                      "analysed input",
                      table.path);
  }
  std::vector<RelativeViscosityCurve> curves;
  for (const auto& group : temperature_groups(table, tolerance_K)) {
    RelativeViscosityCurve curve;
    curve.temperature_C = mean_temperature(table, group);
    curve.label = state_label(table, curve.temperature_C, component);
    double eta0_sum = 0.0;
    std::size_t eta0_n = 0;
    for (std::size_t i : group) {
      const ReversalRate& row = table.rows[i];
      const double sigma = row.steady_stress_Pa();
      const double eta_r = row.value(component);
      std::uint32_t flags = 0;
      if (!std::isfinite(sigma) || !std::isfinite(eta_r)) flags |= kFlagNotFinite;
      if (sigma <= 0.0) flags |= kFlagNonPositiveStress;
      if (eta_r <= 0.0) flags |= kFlagNonPositiveViscosity;
      if (row.shear_rate_1_per_s <= 0.0) flags |= kFlagNonPositiveShearRate;
      curve.stress_Pa.push_back(sigma);
      curve.relative_viscosity.push_back(eta_r);
      curve.relative_viscosity_stderr.push_back(row.stderr_of(component));
      curve.flags.push_back(flags);
      if (std::isfinite(row.eta0_Pa_s) && row.eta0_Pa_s > 0.0) {
        eta0_sum += row.eta0_Pa_s;
        ++eta0_n;
      }
    }
    curve.eta0_Pa_s = eta0_n > 0 ? eta0_sum / static_cast<double>(eta0_n) : kNaN;
    curves.push_back(std::move(curve));
  }
  return curves;
}

}  // namespace shearrev::flow
