// The truth file of `shearrev synth reversal` (see synthetic_truth.hpp).
#include "results/synthetic_truth.hpp"

#include <cmath>
#include <cstdint>
#include <string_view>

#include "core/version.hpp"

namespace shearrev::results {
using nlohmann::json;

namespace {

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json option_value(double v) { return v; }
json option_value(int v) { return v; }
json option_value(bool v) { return v; }
json option_value(std::uint64_t v) { return v; }
json option_value(reversal::MotorResponse v) { return reversal::motor_response_name(v); }

Status wrong_type(std::string_view key, const json& v, std::string_view expected) {
  return make_error(ErrorCode::kInvalidArgument, "synthetic option {} = {}; expected {}", key,
                    v.dump(), expected);
}
Status read_option(std::string_view key, const json& v, double& out) {
  if (!v.is_number()) return wrong_type(key, v, "a number");
  out = v.get<double>();
  return Status::ok();
}
Status read_option(std::string_view key, const json& v, int& out) {
  if (!v.is_number_integer()) return wrong_type(key, v, "an integer");
  out = v.get<int>();
  return Status::ok();
}
Status read_option(std::string_view key, const json& v, bool& out) {
  if (!v.is_boolean()) return wrong_type(key, v, "true or false");
  out = v.get<bool>();
  return Status::ok();
}
Status read_option(std::string_view key, const json& v, std::uint64_t& out) {
  if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<long long>() >= 0)) {
    return wrong_type(key, v, "a non-negative integer");
  }
  out = v.get<std::uint64_t>();
  return Status::ok();
}
Status read_option(std::string_view key, const json& v, reversal::MotorResponse& out) {
  if (!v.is_string()) return wrong_type(key, v, "\"step\", \"linear\" or \"first_order\"");
  auto parsed = parse_motor_response(v.get<std::string>());
  if (!parsed) return parsed.error();
  out = *parsed;
  return Status::ok();
}

}  // namespace

Expected<reversal::MotorResponse> parse_motor_response(const std::string& name) {
  for (auto r : {reversal::MotorResponse::kStep, reversal::MotorResponse::kLinearRamp,
                 reversal::MotorResponse::kFirstOrder}) {
    if (name == reversal::motor_response_name(r)) return r;
  }
  return make_error(ErrorCode::kInvalidArgument,
                    "motor_response '{}' unknown; expected step, linear or first_order", name);
}

json synthetic_options_json(const reversal::SyntheticReversalOptions& o) {
  json j = json::object();
  visit_synthetic_options(
      o, [&j](const char* name, const auto& field) { j[name] = option_value(field); });
  return j;
}

Expected<reversal::SyntheticReversalOptions> synthetic_options_from_json(const json& options) {
  reversal::SyntheticReversalOptions o;
  if (!options.is_object()) {
    return make_error(ErrorCode::kInvalidArgument, "synthetic options are {}; expected an object",
                      options.type_name());
  }
  for (const auto& item : options.items()) {
    // Named copies, not structured bindings: clang 14 (the fuzz preset) cannot capture those.
    const std::string& key = item.key();
    const nlohmann::json& value = item.value();
    bool known = false;
    Status status = Status::ok();
    visit_synthetic_options(o, [&](const char* name, auto& field) {
      if (key != name) return;
      known = true;
      status = read_option(name, value, field);
    });
    if (!status) return status.error();
    if (!known) {
      std::string names;
      visit_synthetic_options(o, [&names](const char* name, const auto&) {
        names += names.empty() ? name : std::string(", ") + name;
      });
      return make_error(ErrorCode::kInvalidArgument,
                        "synthetic option '{}' unknown; expected one of: {}", key, names);
    }
  }
  return o;
}

json synthetic_truth_json(const reversal::SyntheticTruth& t, const std::string& data_file) {
  json reversals = json::array();
  for (std::size_t k = 0; k < t.reversal_times_s.size(); ++k) {
    reversals.push_back({{"index", k + 1},
                         {"time_s", t.reversal_times_s[k]},
                         {"velocity_zero_time_s", t.velocity_zero_times_s[k]},
                         {"shear_rate_1_per_s", t.reversal_shear_rates_1_per_s[k]},
                         {"eta_H_window", t.eta_H_window_per_reversal[k]},
                         {"eta_inf_window", t.eta_inf_window_per_reversal[k]},
                         {"eta_C_window", t.eta_C_window_per_reversal[k]}});
  }
  return json{
      {"schema", kSyntheticTruthSchema},
      {"generator", {{"program", "shearrev synth reversal"}, {"version", kVersion}}},
      {"data_file", data_file},
      {"seed", t.options.seed},
      {"profile",
       {{"name", t.profile_name},
        {"path", t.profile_source},
        {"stress_per_torque_Pa_per_N_m", t.stress_per_torque_Pa_per_N_m},
        {"strain_per_angle_1_per_rad", t.strain_per_angle_1_per_rad},
        {"torque_gain_N_m_per_V", t.torque_gain_N_m_per_V},
        {"strain_gain_rad_per_V", t.strain_gain_rad_per_V},
        {"torque_time_constant_s", t.torque_time_constant_s}}},
      {"eta0_Pa_s", t.eta0_Pa_s},
      {"temperature_C", t.options.temperature_C},
      {"shear_rate_1_per_s", t.shear_rate_1_per_s},
      {"eta_H", t.eta_H},
      {"eta_C", t.eta_C},
      {"eta_inf", t.eta_inf},
      {"recovery",
       {{"model", "g = 1 - exp(-max(0, gamma - gamma_d) / gamma_c)"},
        {"gamma_d", t.options.recovery_delay_strain},
        {"gamma_c", t.options.recovery_strain}}},
      {"window_readoff",
       {{"hydrodynamic_window_strain", {t.hydrodynamic_window_lo, t.hydrodynamic_window_hi}},
        {"steady_fraction", t.steady_window_fraction},
        {"eta_H", number_or_null(t.eta_H_window)},
        {"eta_inf", number_or_null(t.eta_inf_window)},
        {"eta_C", number_or_null(t.eta_C_window)}}},
      {"material_window",
       {{"description",
         "the material law averaged uniformly over strain since the velocity zero: the truth "
         "for the default (measured-rate, lag-corrected) read-off"},
        {"hydrodynamic_window_strain", {t.hydrodynamic_window_lo, t.hydrodynamic_window_hi}},
        {"steady_fraction", t.steady_window_fraction},
        {"eta_H", t.eta_H_material},
        {"eta_inf", t.eta_inf_material},
        {"eta_C", t.eta_C_material}}},
      {"reversals", reversals},
      {"motion_start_s", t.motion_start_s},
      {"motion_end_s", t.motion_end_s},
      {"samples", t.samples},
      {"torque_lsb_V", t.torque_lsb_V},
      {"stress_lsb_Pa", t.stress_lsb_Pa},
      {"stress_noise_Pa", t.stress_noise_Pa},
      {"strain_noise", t.strain_noise},
      {"clipped_samples", t.clipped_samples},
      {"warnings", t.warnings},
      {"options", synthetic_options_json(t.options)}};
}

}  // namespace shearrev::results
