// shearrev synth reversal [options] --profile P.toml --out FILE --truth TRUTH.json
//
// Writes a synthetic raw ARES-style voltage trace of a triangle-strain shear-reversal test
// (lib/reversal/synthetic.hpp: two-component suspension model, motor and transducer lag,
// offsets, drift, mains hum, white or AR(1) noise, ADC quantisation and clipping) in the format
// of FILE's extension (.csv/.tsv/.txt, .lvm, .tdms, .h5/.hdf5), and its exact truth as JSON.
//
// --profile is required (no default path): the command must not depend on the working
// directory, and the gains, geometry, column names and transducer time constant of the trace
// must be the ones the analysis will be given. Both outputs are written atomically, and the data
// file only appears once the truth has been written too.
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>

#include "apps/shearrev/command.hpp"
#include "calibration/profile_toml.hpp"
#include "core/atomic_file.hpp"
#include "core/version.hpp"
#include "io/readers.hpp"
#include "reversal/synthetic.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

struct SynthCliOptions {
  reversal::SyntheticReversalOptions synth;
  std::string profile;
  std::string out;
  std::string truth;
  std::string motor = "linear";
  double noise_V = 0.0;          ///< both channels, unless overridden below
  double torque_noise_V = -1.0;  ///< < 0: same as noise_V
  double strain_noise_V = -1.0;  ///< < 0: same as noise_V
  bool full_first_leg = false;
  bool no_transducer_lag = false;
  bool no_adc = false;
};

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json options_json(const reversal::SyntheticReversalOptions& o) {
  return json{{"rest_before_s", o.rest_before_s},
              {"rest_after_s", o.rest_after_s},
              {"strain_amplitude", o.strain_amplitude},
              {"shear_rate_1_per_s", o.shear_rate_1_per_s},
              {"legs", o.legs},
              {"centred", o.centred},
              {"sample_rate_hz", o.sample_rate_hz},
              {"eta0_Pa_s", o.eta0_Pa_s},
              {"eta_H", o.eta_H},
              {"eta_C", o.eta_C},
              {"recovery_delay_strain", o.recovery_delay_strain},
              {"recovery_strain", o.recovery_strain},
              {"temperature_C", o.temperature_C},
              {"motor_response", reversal::motor_response_name(o.motor_response)},
              {"motor_lag_s", o.motor_lag_s},
              {"transducer_lag", o.transducer_lag},
              {"torque_offset_V", o.torque_offset_V},
              {"strain_offset_V", o.strain_offset_V},
              {"torque_drift_V_per_s", o.torque_drift_V_per_s},
              {"mains_hum_V", o.mains_hum_V},
              {"mains_frequency_hz", o.mains_frequency_hz},
              {"mains_phase_rad", o.mains_phase_rad},
              {"torque_noise_V", o.torque_noise_V},
              {"strain_noise_V", o.strain_noise_V},
              {"noise_ar1", o.noise_ar1},
              {"quantise", o.quantise},
              {"adc_bits", o.adc_bits},
              {"adc_range_V", o.adc_range_V},
              {"seed", o.seed}};
}

json truth_json(const reversal::SyntheticTruth& t, const std::string& data_file) {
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
      {"schema", "shearrev.synth.reversal.truth.v1"},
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
      {"options", options_json(t.options)}};
}

int run_synth_reversal(SynthCliOptions cli) {
  reversal::SyntheticReversalOptions& o = cli.synth;
  o.torque_noise_V = cli.torque_noise_V >= 0.0 ? cli.torque_noise_V : cli.noise_V;
  o.strain_noise_V = cli.strain_noise_V >= 0.0 ? cli.strain_noise_V : cli.noise_V;
  o.centred = !cli.full_first_leg;
  o.transducer_lag = !cli.no_transducer_lag;
  o.quantise = !cli.no_adc;
  if (cli.motor == "step") {
    o.motor_response = reversal::MotorResponse::kStep;
  } else if (cli.motor == "first_order") {
    o.motor_response = reversal::MotorResponse::kFirstOrder;
  } else {
    o.motor_response = reversal::MotorResponse::kLinearRamp;
  }

  const fs::path out = cli.out;
  const fs::path truth_path = cli.truth;
  std::error_code ec;
  if (fs::exists(out, ec) && fs::exists(truth_path, ec) && fs::equivalent(out, truth_path, ec)) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--out and --truth name the same file '{}'", out.string()));
  }
  std::string ext = out.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  if (ext != ".csv" && ext != ".tsv" && ext != ".txt" && ext != ".lvm" && ext != ".tdms" &&
      ext != ".h5" && ext != ".hdf5") {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "{}: unknown output extension '{}'; expected .csv, .tsv, .txt, "
                                   ".lvm, .tdms, .h5 or .hdf5",
                                   out.string(), ext));
  }
  auto profile = calibration::load_profile(cli.profile);
  if (!profile) return report_error(profile.error());
  auto trace = reversal::synthesize_reversal(o, *profile);
  if (!trace) return report_error(trace.error());
  for (const std::string& w : trace->truth.warnings) report_warning(w);

  for (const fs::path& p : {out, truth_path}) {
    const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    const Status writable = ensure_writable_directory(dir);
    if (!writable) return report_error(writable.error());
  }
  trace->dataset.path = out.string();

  // The data goes to a hidden sibling with the same extension (write_any picks the format from
  // it), and is renamed into place only after the truth is written.
  const fs::path staged_with_ext =
      out.parent_path() /
      fmt::format(".{}.synth{}{}", out.stem().string(), ::getpid(), out.extension().string());
  const Status data_written = io::write_any(trace->dataset, staged_with_ext);
  if (!data_written) {
    fs::remove(staged_with_ext, ec);
    // Name the file the user asked for, not the staging file.
    Error error = data_written.error();
    const std::string staged_name = staged_with_ext.string();
    for (auto at = error.message.find(staged_name); at != std::string::npos;
         at = error.message.find(staged_name)) {
      error.message.replace(at, staged_name.size(), out.string());
    }
    return report_error(error);
  }
  const std::string truth_text = truth_json(trace->truth, out.filename().string()).dump(2) + "\n";
  const Status truth_written = write_file_atomic(truth_path, truth_text);
  if (!truth_written) {
    fs::remove(staged_with_ext, ec);
    return report_error(truth_written.error());
  }
  fs::rename(staged_with_ext, out, ec);
  if (ec) {
    fs::remove(staged_with_ext, ec);
    return report_error(
        make_error(ErrorCode::kIo, "{}: cannot write output: {}", out.string(), ec.message()));
  }
  const auto& t = trace->truth;
  fmt::print("wrote {} ({} samples per channel, {} reversals) and {}\n", out.string(), t.samples,
             t.reversal_times_s.size(), truth_path.string());
  fmt::print(
      "truth: eta_H = {:.6g}, eta_inf = {:.6g}, eta_C = {:.6g} (material window: eta_H = "
      "{:.6g}, eta_C = {:.6g}; nominal-rate window read-off: eta_H = {:.6g}, eta_C = {:.6g}), "
      "eta0 = {:.6g} Pa s, rate = {:.6g} 1/s, seed {}\n",
      t.eta_H, t.eta_inf, t.eta_C, t.eta_H_material, t.eta_C_material, t.eta_H_window,
      t.eta_C_window, t.eta0_Pa_s, t.shear_rate_1_per_s, t.options.seed);
  return 0;
}

}  // namespace

Command setup_synth(CLI::App& app) {
  CLI::App* sub = app.add_subcommand("synth", "Generate synthetic raw data with exact truth");
  sub->require_subcommand(1);
  auto cli = std::make_shared<SynthCliOptions>();
  reversal::SyntheticReversalOptions& o = cli->synth;
  CLI::App* rev = sub->add_subcommand(
      "reversal",
      "Raw ARES-style torque/strain voltages of a triangle-strain reversal test on a model "
      "suspension eta_rev(gamma) = eta_H + eta_C (1 - exp(-max(0, gamma - gamma_d)/gamma_c)), "
      "through a model of the instrument (motor and transducer lag, offsets, drift, hum, noise, "
      "16-bit ADC). Writes FILE in the format of its extension and the exact truth as JSON.");
  rev->add_option("--profile", cli->profile,
                  "Instrument profile (TOML): gains, geometry, column names, time constant; "
                  "required, e.g. calibration/ares_g2_cone25mm_0.1rad.toml")
      ->required();
  rev->add_option("--out", cli->out, "Data file to write (.csv .tsv .txt .lvm .tdms .h5 .hdf5)")
      ->required();
  rev->add_option("--truth", cli->truth, "Truth JSON to write")->required();
  // protocol
  rev->add_option("--rate", o.shear_rate_1_per_s, "Nominal shear rate magnitude [1/s]")
      ->capture_default_str();
  rev->add_option("--legs", o.legs, "Legs of motion (legs - 1 reversals)")->capture_default_str();
  rev->add_option("--amplitude", o.strain_amplitude, "Peak-to-peak strain of the triangle [-]")
      ->capture_default_str();
  rev->add_flag("--full-first-leg", cli->full_first_leg,
                "Strain between 0 and A (start-up leg A) instead of centred on 0 (start-up A/2)");
  rev->add_option("--rest-before", o.rest_before_s, "Rest before motion [s]")
      ->capture_default_str();
  rev->add_option("--rest-after", o.rest_after_s, "Rest after motion [s]")->capture_default_str();
  rev->add_option("--sample-rate", o.sample_rate_hz, "Sample rate [Hz]")->capture_default_str();
  // sample
  rev->add_option("--eta0", o.eta0_Pa_s, "Solvent viscosity [Pa s]")->capture_default_str();
  rev->add_option("--eta-h", o.eta_H, "Hydrodynamic relative viscosity [-]")->capture_default_str();
  rev->add_option("--eta-c", o.eta_C, "Contact relative viscosity [-]")->capture_default_str();
  rev->add_option("--recovery-delay", o.recovery_delay_strain,
                  "gamma_d: strain before contacts rebuild [-]")
      ->capture_default_str();
  rev->add_option("--recovery-strain", o.recovery_strain,
                  "gamma_c: strain scale of contact recovery [-]")
      ->capture_default_str();
  rev->add_option("--temperature", o.temperature_C,
                  "Sample temperature written as temperature_C metadata [degC]")
      ->capture_default_str();
  // instrument
  rev->add_option("--motor", cli->motor, "Motor velocity response: step, linear or first_order")
      ->check(CLI::IsMember({"step", "linear", "first_order"}))
      ->capture_default_str();
  rev->add_option("--motor-lag", o.motor_lag_s,
                  "Motor ramp duration (linear) or time constant (first_order) [s]")
      ->capture_default_str();
  rev->add_flag("--no-transducer-lag", cli->no_transducer_lag,
                "Do not low-pass the torque with the profile's time constant");
  rev->add_option("--torque-offset-V", o.torque_offset_V, "Torque channel offset [V]")
      ->capture_default_str();
  rev->add_option("--strain-offset-V", o.strain_offset_V, "Strain channel offset [V]")
      ->capture_default_str();
  rev->add_option("--drift-V-per-s", o.torque_drift_V_per_s, "Linear torque drift [V/s]")
      ->capture_default_str();
  rev->add_option("--hum-V", o.mains_hum_V, "Mains hum amplitude on the torque channel [V]")
      ->capture_default_str();
  rev->add_option("--hum-hz", o.mains_frequency_hz, "Mains frequency [Hz]")->capture_default_str();
  rev->add_option("--noise-V", cli->noise_V, "Gaussian noise rms on both channels [V]")
      ->capture_default_str();
  rev->add_option("--torque-noise-V", cli->torque_noise_V,
                  "Torque noise rms [V] (default: --noise-V)");
  rev->add_option("--strain-noise-V", cli->strain_noise_V,
                  "Strain noise rms [V] (default: --noise-V)");
  rev->add_option("--noise-ar1", o.noise_ar1,
                  "AR(1) sample-to-sample correlation of the noise, 0 <= phi < 1")
      ->capture_default_str();
  rev->add_option("--adc-bits", o.adc_bits, "ADC resolution [bits]")->capture_default_str();
  rev->add_option("--adc-range-V", o.adc_range_V, "ADC range +-V [V]")->capture_default_str();
  rev->add_flag("--no-adc", cli->no_adc, "No quantisation or clipping");
  rev->add_option("--seed", o.seed, "RNG seed")->capture_default_str();
  return {sub, [cli] { return run_synth_reversal(*cli); }};
}

}  // namespace shearrev::app
