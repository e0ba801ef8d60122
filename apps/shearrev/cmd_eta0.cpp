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
// Outputs (only with --out; nothing is written when anything fails): eta0.csv, model_curve.csv
// and summary.json (schema shearrev.eta0.v1), their layout in lib/results/eta0_fit.hpp.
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
#include "results/eta0_fit.hpp"
#include "results/flow_options.hpp"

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
  results::Eta0Summary summary{.plateau = o.plateau, .warnings = inputs->warnings};
  std::vector<std::string>& warnings = summary.warnings;
  std::vector<fit::PlateauViscosity> plateaus;
  for (const auto& c : flow::merge_same_temperature(inputs->curves, 0.5)) {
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
    summary.states.push_back({.plateau = *plateau,
                              .flags = flagged->summary,
                              .non_positive = results::non_positive_points(flagged->curve)});
  }
  auto fit = fit::fit_eta0(plateaus, fit_options);
  if (!fit) return report_error(fit.error());
  for (const auto& w : fit->warnings) warnings.push_back(w);
  for (const auto& p : fit->parameters) {
    if (!std::isfinite(p.value) || (p.has_stderr && !std::isfinite(p.stderr_value))) {
      warnings.push_back(fmt::format("parameter {} is not finite; written as null", p.name));
    }
  }
  const results::Eta0RunOptions options{.model = std::string(fit::eta0_model_name(fit->model)),
                                        .tref_C = o.tref_C,
                                        .torque_resolution_N_m = o.torque_resolution_N_m,
                                        .stress_per_torque_Pa_per_N_m = o.stress_per_torque,
                                        .T0_fixed_K = o.fixed_T0_K,
                                        .T0_prior_K = o.T0_prior_K,
                                        .T0_prior_sigma_K = o.T0_prior_sigma_K,
                                        .merge_tolerance_K = 0.5,
                                        .plateau = o.plateau,
                                        .plateau_method = plateau_method(*estimator),
                                        .strict = o.strict,
                                        .temperatures = o.temperatures.in_block_order,
                                        .block_temperatures = o.temperatures.by_name};
  summary.fit = std::move(*fit);
  summary.provenance = results::flow_provenance(inputs->provenance, results::options_json(options));
  for (const auto& w : warnings) report_warning(w);
  fmt::print("{}", summary.fit.brief_report());
  if (o.out.empty()) return 0;
  if (auto s = results::write_eta0(o.out, summary); !s) return report_error(s.error());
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
