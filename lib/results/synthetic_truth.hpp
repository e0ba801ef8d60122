#pragma once
/// The truth file of `shearrev synth reversal` (a contract: keys keep their names), schema
/// shearrev.synth.reversal.truth.v1: generator, data_file, seed, profile {name, path, gains,
/// time constant}, eta0_Pa_s, temperature_C, shear_rate_1_per_s, the material eta_H / eta_C /
/// eta_inf, recovery {model, gamma_d, gamma_c}, window_readoff {hydrodynamic_window_strain,
/// steady_fraction, eta_H, eta_inf, eta_C}, material_window {...}, reversals[] (index, time_s,
/// velocity_zero_time_s, shear_rate_1_per_s, eta_*_window), motion_start_s, motion_end_s,
/// samples, torque_lsb_V, stress_lsb_Pa, stress_noise_Pa, strain_noise, clipped_samples,
/// warnings, options (every SyntheticReversalOptions field by its C++ name).
/// Written by the CLI and by the Python module's synth_reversal() from this one place.
#include <nlohmann/json.hpp>
#include <string>

#include "core/status.hpp"
#include "reversal/synthetic.hpp"

namespace shearrev::results {

inline constexpr const char* kSyntheticTruthSchema = "shearrev.synth.reversal.truth.v1";

/// Calls v(name, field) for every SyntheticReversalOptions field (the truth file's `options`
/// keys). `Self` is SyntheticReversalOptions, const or not. The one list behind both
/// synthetic_options_json and synthetic_options_from_json.
template <typename Self, typename Visitor>
void visit_synthetic_options(Self& o, Visitor&& v) {
  v("rest_before_s", o.rest_before_s);
  v("rest_after_s", o.rest_after_s);
  v("strain_amplitude", o.strain_amplitude);
  v("shear_rate_1_per_s", o.shear_rate_1_per_s);
  v("legs", o.legs);
  v("centred", o.centred);
  v("sample_rate_hz", o.sample_rate_hz);
  v("eta0_Pa_s", o.eta0_Pa_s);
  v("eta_H", o.eta_H);
  v("eta_C", o.eta_C);
  v("recovery_delay_strain", o.recovery_delay_strain);
  v("recovery_strain", o.recovery_strain);
  v("temperature_C", o.temperature_C);
  v("motor_response", o.motor_response);
  v("motor_lag_s", o.motor_lag_s);
  v("transducer_lag", o.transducer_lag);
  v("torque_offset_V", o.torque_offset_V);
  v("strain_offset_V", o.strain_offset_V);
  v("torque_drift_V_per_s", o.torque_drift_V_per_s);
  v("mains_hum_V", o.mains_hum_V);
  v("mains_frequency_hz", o.mains_frequency_hz);
  v("mains_phase_rad", o.mains_phase_rad);
  v("torque_noise_V", o.torque_noise_V);
  v("strain_noise_V", o.strain_noise_V);
  v("noise_ar1", o.noise_ar1);
  v("quantise", o.quantise);
  v("adc_bits", o.adc_bits);
  v("adc_range_V", o.adc_range_V);
  v("seed", o.seed);
}

/// Parses "step" / "linear" / "first_order" (reversal::motor_response_name); an error naming
/// the value and the choices otherwise.
[[nodiscard]] Expected<reversal::MotorResponse> parse_motor_response(const std::string& name);

/// The truth file's `options` object.
[[nodiscard]] nlohmann::json synthetic_options_json(const reversal::SyntheticReversalOptions& o);
/// The inverse: options from an object of (some of) those keys, the others at their defaults.
/// Error naming the key for an unknown key or a value of the wrong type. Not validated here.
[[nodiscard]] Expected<reversal::SyntheticReversalOptions> synthetic_options_from_json(
    const nlohmann::json& options);

/// The whole truth file; `data_file` is the data file's name as the truth records it.
[[nodiscard]] nlohmann::json synthetic_truth_json(const reversal::SyntheticTruth& truth,
                                                  const std::string& data_file);

}  // namespace shearrev::results
