// shearrev eta0 FILE... --model arrhenius|vft|wlf|cheng [--tref C] [--T0 K | --T0-prior K]
//                [--plateau auto|offset|median|mean] [--strict]
//                [--temperatures T1,T2,... | --block-temperature NAME=T ...]
//                [--torque-resolution N_M] [--stress-per-torque PA_PER_N_M]
//                [--stress NAME] [--rate NAME] [--viscosity NAME] [--torque NAME]
//                [--temperature NAME] [--out DIR]
//
// Solvent viscosity eta0(T) from Newtonian flow curves measured at several temperatures
// (issue 4 section 2; lib/fit/eta0_fit.hpp). Every block of every file is a state; states within
// 0.5 K are merged. Points below the torque resolution, with a negative or zero stress,
// viscosity or rate, or not finite are flagged and left out (one warning per state and reason
// naming the counts and channels; --strict makes non-positive or non-finite points an error).
// The plateau of each state is, by default (--plateau auto, issue 12), chosen from the data as
// an expert would - the highest-rate range whose torque is a decade above the transducer's
// floor and where eta(gammadot) is flat within its noise - and eta0 is the weighted fit
// stress = eta0 rate + offset over it alone (the criterion: plateau_viscosity in
// lib/fit/eta0_fit.hpp). --plateau offset fits that line over every usable point; median and
// mean are the older alternatives. The model is fitted in ln eta0. summary.json
// states[].offset_Pa / torque_offset_N_m report the offsets found, plateau_rate_range_1_per_s
// the rates used, and `covariance` {names, matrix} the free parameters' covariance (used by
// onset / mastercurve --solvent to propagate the eta0(T) stderr).
//
// Outputs (only with --out; nothing is written when anything fails):
//   DIR/eta0.csv      temperature_C,eta0_Pa_s,eta0_Pa_s_stderr,n_points
//                     one row per state: [degC], plateau [Pa s], its stderr [Pa s], usable points
//   DIR/model_curve.csv temperature_C,eta0_model_Pa_s: the fitted model on 101 evenly spaced
//                     temperatures over the measured range (rows where it is undefined left out)
//   DIR/summary.json  schema shearrev.eta0.v1: model, parameters {name: {value, stderr, unit,
//                     fixed}} (Arrhenius: Ea_over_R_K [K], eta_ref_Pa_s [Pa s] at T_ref_C;
//                     VFT: A [Pa s], B_K, T0_K; WLF: eta_ref_Pa_s, C1, C2_K, T_ref_C; Cheng:
//                     glycerol_mass_fraction), T_ref_C, rms_ln_residual, states (label, T,
//                     plateau, points used and flagged, non_positive [{quantity, channel,
//                     condition, n_points, points}], plateau_rate_range_1_per_s [lo, hi],
//                     n_plateau_points, torque_floor_N_m, relative_noise, absolute_noise_Pa,
//                     plateau_selection, ln residual), solver, warnings, provenance (inputs
//                     with sha256, options, version).
// The summary.json is what `shearrev onset --solvent` and `shearrev mastercurve --physics
// --solvent` read.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "apps/shearrev/flow_inputs.hpp"
#include "fit/eta0_fit.hpp"
#include "flow/flow_curve.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

struct Eta0CommandOptions {
  std::vector<std::string> inputs;
  std::string model;
  std::optional<double> tref_C;
  std::optional<double> fixed_T0_K;
  std::optional<double> T0_prior_K;
  double T0_prior_sigma_K = 10.0;       ///< [K], > 0
  double torque_resolution_N_m = 1e-7;  ///< [N m], >= 0
  double stress_per_torque = 0.0;       ///< [Pa per N m], >= 0; 0 = unknown
  /// auto | offset | median | mean. Default auto (issue 12): on the RheoCompass oil file the
  /// offset fit over all 23 usable points at 75 C gave 10.88 +- 0.14 mPa s, 3 sd below the
  /// file's own 11.0-11.3 plateau over 10-100 1/s, because the offset-dominated low-rate points
  /// carried the largest weights; the selected plateau gives 11.31 +- 0.02 from 10-100 1/s.
  std::string plateau = "auto";
  bool strict = false;  ///< non-positive or non-finite points are an error, not left out
  BlockTemperatures temperatures;
  flow::FlowChannelNames channels;
  std::string out;
};

std::string plateau_method(fit::PlateauOptions::Estimator e) {
  switch (e) {
    case fit::PlateauOptions::Estimator::kMedian:
      return "median of the usable points";
    case fit::PlateauOptions::Estimator::kWeightedMean:
      return "inverse-variance weighted mean of ln eta of the usable points";
    case fit::PlateauOptions::Estimator::kLinearWithOffset:
      return "weighted linear fit stress = eta0 rate + offset over the usable points (robust "
             "to a constant torque offset); the median where it cannot be made";
    case fit::PlateauOptions::Estimator::kSelectedPlateau:
      return "the Newtonian plateau chosen from the data: the highest-rate points whose torque "
             "is >= 10 x the torque floor max(resolution, |fitted offset|) and whose "
             "viscosity is flat within 3 sd of its noise ((eps stress)^2 + (floor/3)^2, eps "
             "from the highest-torque points); then stress = eta0 rate + offset fitted over "
             "them alone, weights 1/sd^2, HC3 stderr (lib/fit/eta0_fit.hpp); the offset fit "
             "over every usable point where fewer than 3 points qualify";
  }
  return "?";
}

/// The parameter name of the JSON contract (VFT's prefactor is "A" there).
std::string contract_name(fit::Eta0ModelKind model, const std::string& name) {
  return (model == fit::Eta0ModelKind::kVft && name == "A_Pa_s") ? "A" : name;
}

/// The fitted eta0(T) on 101 evenly spaced temperatures over the measured range, for the
/// report's figure line; a temperature where the model is undefined (VFT at or below T0, WLF
/// below its pole) gets no row.
std::string model_curve_csv(const fit::Eta0Fit& fit,
                            const std::vector<fit::PlateauViscosity>& plateaus) {
  std::string csv = "temperature_C,eta0_model_Pa_s\n";
  if (plateaus.empty()) return csv;
  double lo = plateaus.front().temperature_C, hi = lo;
  for (const auto& p : plateaus) {
    lo = std::min(lo, p.temperature_C);
    hi = std::max(hi, p.temperature_C);
  }
  constexpr int kRows = 101;
  for (int k = 0; k < kRows; ++k) {
    const double t = lo + (hi - lo) * k / (kRows - 1.0);
    const auto eta0 = fit.eta0_at(t);
    if (!eta0 || !std::isfinite(*eta0)) continue;
    csv += fmt::format("{},{}\n", csv_number(t), csv_number(*eta0));
  }
  return csv;
}

int run_eta0(const Eta0CommandOptions& o) {
  auto model = fit::parse_eta0_model(o.model);
  if (!model) return report_error(model.error().with_context("--model"));
  auto estimator = fit::parse_plateau_estimator(o.plateau);
  if (!estimator) return report_error(estimator.error().with_context("--plateau"));
  const fit::PlateauOptions plateau_options{.estimator = *estimator,
                                            .torque_resolution_N_m = o.torque_resolution_N_m,
                                            .stress_per_torque_Pa_per_N_m = o.stress_per_torque};
  if (auto s = plateau_options.validate(); !s) return report_error(s.error());
  const flow::FlagOptions flag_options{.torque_resolution_N_m = o.torque_resolution_N_m,
                                       .stress_per_torque_Pa_per_N_m = o.stress_per_torque};
  if (auto s = flag_options.validate(); !s) return report_error(s.error());
  const fit::Eta0FitOptions fit_options{.model = *model,
                                        .reference_temperature_C = o.tref_C,
                                        .fixed_T0_K = o.fixed_T0_K,
                                        .T0_prior_K = o.T0_prior_K,
                                        .T0_prior_sigma_K = o.T0_prior_sigma_K};
  if (auto s = fit_options.validate(); !s) return report_error(s.error());
  if (!o.out.empty()) {
    if (auto s = check_output_directory(o.out); !s) return report_error(s.error());
  }

  auto inputs = read_flow_inputs(o.inputs, o.channels, o.temperatures);
  if (!inputs) return report_error(inputs.error());
  if (!inputs->rates.empty()) {
    return report_error(make_error(
        ErrorCode::kInvalidArgument,
        "{}: a reversal rates.csv holds suspension results; eta0 fits Newtonian solvent flow "
        "curves",
        inputs->rates.front().path));
  }
  std::vector<std::string> warnings = inputs->warnings;
  const auto states = flow::merge_same_temperature(inputs->curves, 0.5);
  std::vector<fit::PlateauViscosity> plateaus;
  json flag_summary = json::array();
  json non_positive = json::array();
  for (const auto& c : states) {
    auto flagged = flow::flag_points(c, flag_options);
    if (!flagged) return report_error(flagged.error());
    if (o.strict) {
      if (auto s = strict_check(*flagged); !s) return report_error(s.error());
    }
    for (const auto& w : flagged->summary.warnings) warnings.push_back(w);
    auto plateau = fit::plateau_viscosity(flagged->curve, plateau_options);
    if (!plateau && flagged->summary.n_usable > 0) return report_error(plateau.error());
    if (!plateau) {
      return report_error(plateau.error().with_context(
          fmt::format("every point flagged ({} below torque resolution {:g} N m, {} with "
                      "stress <= 0, {} with viscosity <= 0, {} not finite)",
                      flagged->summary.n_below_torque_resolution, o.torque_resolution_N_m,
                      flagged->summary.n_non_positive_stress,
                      flagged->summary.n_non_positive_viscosity, flagged->summary.n_not_finite)));
    }
    for (const auto& w : plateau->warnings) warnings.push_back(w);
    plateaus.push_back(*plateau);
    const auto& s = flagged->summary;
    flag_summary.push_back({{"n_points", s.n_points},
                            {"n_usable", s.n_usable},
                            {"n_below_torque_resolution", s.n_below_torque_resolution},
                            {"n_non_positive_stress", s.n_non_positive_stress},
                            {"n_non_positive_viscosity", s.n_non_positive_viscosity},
                            {"n_non_positive_shear_rate", s.n_non_positive_shear_rate},
                            {"n_not_finite", s.n_not_finite}});
    non_positive.push_back(non_positive_json(flagged->curve));
  }
  auto fit = fit::fit_eta0(plateaus, fit_options);
  if (!fit) return report_error(fit.error());
  for (const auto& w : fit->warnings) warnings.push_back(w);

  std::string csv = "temperature_C,eta0_Pa_s,eta0_Pa_s_stderr,n_points\n";
  json state_json = json::array();
  for (std::size_t i = 0; i < plateaus.size(); ++i) {
    const auto& p = plateaus[i];
    csv += fmt::format("{},{},{},{}\n", csv_number(p.temperature_C), csv_number(p.eta0_Pa_s),
                       csv_number(p.eta0_Pa_s_stderr), p.n_points);
    state_json.push_back(
        {{"label", p.label},
         {"temperature_C", json_number(p.temperature_C)},
         {"eta0_Pa_s", json_number(p.eta0_Pa_s)},
         {"eta0_Pa_s_stderr", json_number(p.eta0_Pa_s_stderr)},
         {"n_points", p.n_points},
         {"n_flagged", p.n_flagged},
         {"flags", flag_summary[i]},
         {"non_positive", non_positive[i]},
         {"plateau", std::string(fit::plateau_estimator_name(p.estimator))},
         {"plateau_rate_range_1_per_s",
          {json_number(p.plateau_rate_min_1_per_s), json_number(p.plateau_rate_max_1_per_s)}},
         {"n_plateau_points", p.n_plateau_points},
         {"torque_floor_N_m", json_number(p.torque_floor_N_m)},
         {"relative_noise", json_number(p.relative_noise)},
         {"absolute_noise_Pa", json_number(p.absolute_noise_Pa)},
         {"plateau_selection",
          p.plateau_selection.empty() ? json(nullptr) : json(p.plateau_selection)},
         {"offset_Pa", p.has_offset ? json_number(p.offset_Pa) : json(nullptr)},
         {"offset_Pa_stderr", p.has_offset ? json_number(p.offset_Pa_stderr) : json(nullptr)},
         {"torque_offset_N_m", p.has_offset ? json_number(p.torque_offset_N_m) : json(nullptr)},
         {"ln_residual",
          i < fit->ln_residuals.size() ? json_number(fit->ln_residuals[i]) : json(nullptr)}});
  }
  json params = json::object();
  for (const auto& p : fit->parameters) {
    if (!std::isfinite(p.value) || (p.has_stderr && !std::isfinite(p.stderr_value))) {
      warnings.push_back(fmt::format("parameter {} is not finite; written as null", p.name));
    }
    params[contract_name(fit->model, p.name)] = {
        {"value", json_number(p.value)},
        {"stderr", p.has_stderr ? json_number(p.stderr_value) : json(nullptr)},
        {"unit", p.unit},
        {"fixed", p.fixed}};
  }
  const bool has_tref =
      fit->model == fit::Eta0ModelKind::kArrhenius || fit->model == fit::Eta0ModelKind::kWlf;
  const json options = {{"model", std::string(fit::eta0_model_name(fit->model))},
                        {"tref_C", o.tref_C ? json(*o.tref_C) : json(nullptr)},
                        {"torque_resolution_N_m", o.torque_resolution_N_m},
                        {"stress_per_torque_Pa_per_N_m", o.stress_per_torque},
                        {"T0_fixed_K", o.fixed_T0_K ? json(*o.fixed_T0_K) : json(nullptr)},
                        {"T0_prior_K", o.T0_prior_K ? json(*o.T0_prior_K) : json(nullptr)},
                        {"T0_prior_sigma_K", o.T0_prior_sigma_K},
                        {"merge_tolerance_K", 0.5},
                        {"plateau", o.plateau},
                        {"plateau_method", plateau_method(*estimator)},
                        {"strict", o.strict},
                        {"temperatures", o.temperatures.in_block_order},
                        {"block_temperatures", o.temperatures.by_name}};
  // The covariance of the free parameters (contract names), for the delta-method eta0(T)
  // stderr that `onset --solvent` and `mastercurve --physics --solvent` propagate.
  json covariance = nullptr;
  if (!fit->covariance_names.empty()) {
    const std::size_t k = fit->covariance_names.size();
    json names = json::array(), matrix = json::array();
    for (const auto& name : fit->covariance_names) names.push_back(contract_name(fit->model, name));
    for (std::size_t i = 0; i < k; ++i) {
      json row = json::array();
      for (std::size_t j = 0; j < k; ++j) row.push_back(json_number(fit->covariance[i * k + j]));
      matrix.push_back(row);
    }
    covariance = {{"names", names}, {"matrix", matrix}};
  }
  json summary = {{"schema", "shearrev.eta0.v1"},
                  {"model", std::string(fit::eta0_model_name(fit->model))},
                  {"parameters", params},
                  {"T_ref_C", has_tref ? json_number(fit->reference_temperature_C) : json(nullptr)},
                  {"rms_ln_residual", json_number(fit->rms_ln_residual)},
                  {"covariance", covariance},
                  {"plateau", o.plateau},
                  {"n_temperatures", fit->n_temperatures},
                  {"states", state_json},
                  {"solver",
                   {{"termination", fit->solver.termination},
                    {"converged", fit->solver.converged},
                    {"iterations", fit->solver.iterations},
                    {"final_cost", json_number(fit->solver.final_cost)}}},
                  {"warnings", warnings},
                  {"provenance", provenance_json(inputs->provenance, options)}};
  for (const auto& w : warnings) report_warning(w);
  fmt::print("{}", fit->brief_report());
  if (o.out.empty()) return 0;
  if (auto s = write_outputs(o.out, {{"eta0.csv", csv},
                                     {"model_curve.csv", model_curve_csv(*fit, plateaus)},
                                     {"summary.json", summary.dump(2) + "\n"}});
      !s) {
    return report_error(s.error());
  }
  fmt::print("wrote {}\n", (fs::path(o.out) / "summary.json").string());
  return 0;
}

void add_channel_options(CLI::App* sub, flow::FlowChannelNames& names) {
  sub->add_option("--stress", names.stress, "Stress channel (default: found by name)");
  sub->add_option("--rate", names.shear_rate, "Shear-rate channel (default: found by name)");
  sub->add_option("--viscosity", names.viscosity, "Viscosity channel (default: found, else s/r)");
  sub->add_option("--torque", names.torque, "Torque channel (default: found by name)");
  sub->add_option("--temperature", names.temperature, "Temperature channel (default: found)");
}
}  // namespace

Command setup_eta0(CLI::App& app) {
  auto options = std::make_shared<Eta0CommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "eta0", "Fit eta0(T) of a Newtonian solvent measured at several temperatures");
  sub->add_option("inputs", options->inputs, "Flow-curve files (one or more states each)")
      ->required();
  sub->add_option("--model", options->model, "arrhenius | vft | wlf | cheng")->required();
  sub->add_option("--tref", options->tref_C,
                  "Reference temperature [degC] (Arrhenius, WLF; default: mean)");
  auto* t0 = sub->add_option("--T0", options->fixed_T0_K, "VFT/WLF: fix T0 [K]");
  auto* prior =
      sub->add_option("--T0-prior", options->T0_prior_K, "VFT/WLF: Gaussian prior on T0 [K]");
  t0->excludes(prior);
  sub->add_option("--T0-prior-sigma", options->T0_prior_sigma_K,
                  "Prior standard deviation [K] (default 10)");
  sub->add_option("--torque-resolution", options->torque_resolution_N_m,
                  "Points below this |torque| [N m] are flagged (default 1e-7)");
  sub->add_option("--plateau", options->plateau,
                  "Plateau per state: auto (the Newtonian plateau chosen from the data, then "
                  "stress = eta0 rate + offset over it) | offset (that fit over every usable "
                  "point) | median | mean")
      ->capture_default_str();
  sub->add_flag("--strict", options->strict,
                "Non-positive or non-finite points are an error (default: left out, with a "
                "warning)");
  add_block_temperature_options(sub, options->temperatures);
  sub->add_option("--stress-per-torque", options->stress_per_torque,
                  "Geometry factor [Pa per N m] to check points without a torque column");
  add_channel_options(sub, options->channels);
  sub->add_option("--out", options->out, "Output directory (eta0.csv, summary.json)");
  return {sub, [options] { return run_eta0(*options); }};
}

}  // namespace shearrev::app
