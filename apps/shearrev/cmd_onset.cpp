// shearrev onset FILE... [--eta0 PA_S | --solvent SUMMARY.json] [--phi X] [--model wc]
//                [--form exponential|stretched] [--beta B] [--fit-beta] [--fit-amplitude]
//                [--component inf|H|C] [--sim TABLE.csv [--radius-m A] [--fit-viscosity-factor]]
//                [--torque-resolution N_M] [--slope-threshold S] [--seed N] [--strict]
//                [--temperatures T1,T2,... | --block-temperature NAME=T ...] --out DIR
//
// Onset-stress fits per temperature state (issue 4 section 4):
//  - inputs: flow-curve files (every block a state, states within 0.5 K merged; points below
//    the torque resolution, negative or not finite are flagged and left out, never dropped
//    from the outputs, one warning per state and reason naming counts and channels; --strict
//    makes non-positive or non-finite points an error; summary.json states[].non_positive
//    lists them; --temperatures / --block-temperature give blocks their temperature), made
//    relative with eta_r = eta / eta0(T) from --eta0 (a constant) or
//    --solvent (the model of a `shearrev eta0` summary.json); and/or reversal results (the
//    rates.csv of `shearrev reversal`, or its output directory): there every row carries its
//    own eta0, eta_r is the chosen --component (eta_inf default, eta_H, eta_C) and the stress
//    is the steady stress eta_inf eta0 gammadot (lib/flow/rates_source.hpp);
//  - a Wyart-Cates fit (lib/fit/wyart_cates_fit.hpp; with --phi, phi_0 and phi_m are fitted,
//    without it the ratios phi/phi_0 and phi/phi_m), multi-start, Ceres summary;
//  - the onset stress read from the data where d ln eta_r / d ln sigma first exceeds
//    --slope-threshold (lib/fit/onset_stress.hpp), with a bootstrap stderr;
//  - with --sim, the stress scale sigma0 mapping the simulated reduced flow curve
//    (stress_reduced,eta_r[,eta_r_stderr]) onto the data, and F_CL = sigma0 a^2 with --radius-m.
//
// Outputs (nothing is written when anything fails): onset.csv, fit_curve.csv, model_curve.csv
// and summary.json (schema shearrev.onset.v1), their layout in lib/results/onset_fit.hpp.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "apps/shearrev/flow_inputs.hpp"
#include "core/check.hpp"
#include "core/sha256.hpp"
#include "fit/eta0_fit.hpp"
#include "fit/onset_stress.hpp"
#include "fit/simulation_match.hpp"
#include "fit/wyart_cates_fit.hpp"
#include "flow/rates_source.hpp"
#include "flow/wyart_cates_model.hpp"
#include "results/flow_options.hpp"
#include "results/onset_fit.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

struct OnsetCommandOptions {
  std::vector<std::string> inputs;
  std::optional<double> eta0_Pa_s;         ///< [Pa s], > 0
  std::optional<double> eta0_stderr_Pa_s;  ///< [Pa s], >= 0; with --eta0 only
  std::string solvent;
  std::optional<double> phi;  ///< volume fraction [-], in (0, 1)
  std::string model = "wc";
  std::string form = "exponential";
  double beta = 1.0;
  bool fit_beta = false;
  bool fit_amplitude = false;
  std::string component = "inf";
  std::string sim;
  std::optional<double> radius_m;  ///< particle radius [m], > 0
  bool fit_viscosity_factor = false;
  double torque_resolution_N_m = 1e-7;  ///< [N m], >= 0
  double slope_threshold = 0.1;         ///< d ln eta_r / d ln sigma
  std::uint64_t seed = 1;
  bool strict = false;  ///< non-positive or non-finite points are an error, not left out
  BlockTemperatures temperatures;
  flow::FlowChannelNames channels;
  std::string out;
};

int run_onset(const OnsetCommandOptions& o) {
  if (o.model != "wc") {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--model '{}' unknown; expected wc (Wyart-Cates)", o.model));
  }
  auto form = flow::parse_friction_fraction(o.form);
  if (!form) return report_error(form.error().with_context("--form"));
  const fit::WyartCatesFitOptions wc_options{
      .form = *form, .beta = o.beta, .fit_beta = o.fit_beta, .fit_amplitude = o.fit_amplitude};
  if (o.fit_beta && wc_options.form != flow::FrictionFraction::kStretched) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--fit-beta needs --form stretched (beta only enters there)"));
  }
  if (auto s = wc_options.validate(); !s) return report_error(s.error());
  if (o.phi && !(std::isfinite(*o.phi) && *o.phi > 0.0 && *o.phi < 1.0)) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--phi {}: a volume fraction must be in (0, 1)", *o.phi));
  }
  if (auto s = check_eta0_options(o.eta0_Pa_s, o.eta0_stderr_Pa_s); !s) {
    return report_error(s.error());
  }
  if (o.radius_m && !(std::isfinite(*o.radius_m) && *o.radius_m > 0.0)) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--radius-m {}; expected a particle radius > 0 m", *o.radius_m));
  }
  auto component = flow::parse_reversal_component(o.component);
  if (!component) return report_error(component.error().with_context("--component"));
  const fit::OnsetStressOptions onset_options{.slope_threshold = o.slope_threshold, .seed = o.seed};
  if (auto s = onset_options.validate(); !s) return report_error(s.error());
  const flow::FlagOptions flag_options{.torque_resolution_N_m = o.torque_resolution_N_m};
  if (auto s = flag_options.validate(); !s) return report_error(s.error());
  const fit::SimulationMatchOptions sim_options{.fit_viscosity_factor = o.fit_viscosity_factor,
                                                .radius_m = o.radius_m.value_or(0.0)};
  if (auto s = sim_options.validate(); !s) return report_error(s.error());
  if (auto s = check_output_directory(o.out); !s) return report_error(s.error());

  auto solvent = read_solvent_option(o.solvent);
  if (!solvent) return report_error(solvent.error());
  std::optional<fit::SimulatedFlowCurve> sim;
  json sim_provenance = nullptr;
  if (!o.sim.empty()) {
    auto s = read_simulated_flow_curve(o.sim);
    if (!s) return report_error(s.error());
    sim = std::move(*s);
    auto hash = sha256_file(o.sim);
    if (!hash) return report_error(hash.error());
    sim_provenance = results::file_reference_json(o.sim, *hash);
  }

  flow::FlowChannelNames names = o.channels;
  names.require_temperature = !o.eta0_Pa_s.has_value();
  auto inputs = read_flow_inputs(o.inputs, names, o.temperatures);
  if (!inputs) return report_error(inputs.error());
  std::vector<std::string> warnings = inputs->warnings;
  if (!inputs->curves.empty() && !o.eta0_Pa_s && !*solvent) {
    return report_error(make_error(
        ErrorCode::kInvalidArgument,
        "onset: {} holds flow curves in Pa s; give the solvent viscosity: --eta0 PA_S or "
        "--solvent SUMMARY.json",
        inputs->curves.front().label));
  }
  if (!inputs->rates.empty() && (o.eta0_Pa_s || *solvent)) {
    warnings.push_back(fmt::format(
        "{}: reversal results carry their own eta0 per row; --eta0/--solvent not applied to them",
        inputs->rates.front().path));
  }

  // Every state's curve with where its eta0 came from, before any fit.
  results::OnsetRun run;
  std::vector<results::OnsetState>& states = run.summary.states;
  const SolventViscosity eta0{o.eta0_Pa_s, o.eta0_stderr_Pa_s, *solvent ? &**solvent : nullptr,
                              o.solvent};
  auto relative = relative_states(*inputs, *component, flag_options, o.strict, eta0, warnings);
  if (!relative) return report_error(relative.error());
  for (auto& rel : *relative) {
    states.push_back({.eta0_source = rel.eta0_source,
                      .eta0_uncertainty_method = rel.uncertainty.method,
                      .non_positive = std::move(rel.non_positive)});
    run.curves.push_back(std::move(rel.curve));
  }

  std::string report;
  for (std::size_t k = 0; k < states.size(); ++k) {
    results::OnsetState& st = states[k];
    const flow::RelativeViscosityCurve& rel = run.curves[k];
    st.set_curve(rel);
    if (rel.usable_count() == 0) {
      return report_error(make_error(ErrorCode::kInvalidArgument,
                                     "{}: all {} points flagged (see the warnings); nothing to "
                                     "fit",
                                     rel.label, rel.size()));
    }
    const std::vector<fit::WcCurve> wc = {{rel, o.phi}};
    auto wcfit = fit::fit_wyart_cates(wc, wc_options);
    if (!wcfit) return report_error(wcfit.error().with_context(rel.label));
    for (const auto& w : wcfit->warnings) warnings.push_back(rel.label + ": " + w);
    if (wcfit->starts_disagree) {
      warnings.push_back(rel.label +
                         ": the Wyart-Cates starts disagree (several sigma* fit about equally "
                         "well); see summary.json starts");
    }
    auto onset = fit::onset_stress(rel, onset_options);
    if (!onset) return report_error(onset.error().with_context(rel.label));
    if (!onset->found) {
      warnings.push_back(fmt::format("{}: no onset inside the data{}", rel.label,
                                     onset->note.empty() ? "" : " (" + onset->note + ")"));
    } else if (!onset->note.empty()) {
      warnings.push_back(rel.label + ": " + onset->note);
    }
    SHEARREV_CHECK(fit::find_parameter(wcfit->parameters, "sigma_star_Pa") != nullptr,
                   "Wyart-Cates fit without sigma_star_Pa");
    if (sim) {
      auto m = fit::match_simulation(rel, *sim, sim_options);
      if (!m) return report_error(m.error().with_context(rel.label));
      for (const auto& w : m->warnings) warnings.push_back(rel.label + ": " + w);
      st.simulation = std::move(*m);
    }
    report += fmt::format("{}: {}", rel.label, wcfit->brief_report());
    if (onset->found) {
      report += fmt::format("  onset from the data: {:.4g} +- {:.2g} Pa\n", onset->onset_stress_Pa,
                            onset->onset_stress_Pa_stderr);
    }
    st.wyart_cates = std::move(*wcfit);
    st.volume_fraction = o.phi;
    st.onset = *onset;
    st.onset_method = results::onset_method_text(o.slope_threshold);
  }
  if (states.empty()) {
    return report_error(
        make_error(ErrorCode::kNotFound, "onset: no state to fit in {} inputs", o.inputs.size()));
  }
  const results::OnsetRunOptions run_options{
      .eta0_Pa_s = o.eta0_Pa_s,
      .eta0_stderr_Pa_s = o.eta0_stderr_Pa_s,
      .solvent = o.solvent.empty() ? std::nullopt : std::optional<std::string>(o.solvent),
      .phi = o.phi,
      .model = o.model,
      .form = o.form,
      .beta = o.beta,
      .fit_beta = o.fit_beta,
      .fit_amplitude = o.fit_amplitude,
      .n_starts = wc_options.n_starts,
      .component = std::string(flow::reversal_component_name(*component)),
      .sim = sim_provenance,
      .radius_m = o.radius_m,
      .fit_viscosity_factor = o.fit_viscosity_factor,
      .torque_resolution_N_m = o.torque_resolution_N_m,
      .slope_threshold = o.slope_threshold,
      .bootstrap_replicas = onset_options.n_bootstrap,
      .seed = o.seed,
      .strict = o.strict,
      .temperatures = o.temperatures.in_block_order,
      .block_temperatures = o.temperatures.by_name,
      .merge_tolerance_K = 0.5};
  run.summary.warnings = std::move(warnings);
  run.summary.provenance =
      results::flow_provenance(inputs->provenance, results::options_json(run_options));
  for (const auto& w : run.summary.warnings) report_warning(w);
  fmt::print("{}", report);
  if (auto s = results::write_onset(o.out, run); !s) return report_error(s.error());
  fmt::print("wrote {}\n", (fs::path(o.out) / "summary.json").string());
  return 0;
}
}  // namespace

Command setup_onset(CLI::App& app) {
  auto options = std::make_shared<OnsetCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "onset", "Onset-stress fits (Wyart-Cates, data, simulator) per temperature");
  sub->add_option("inputs", options->inputs,
                  "Flow-curve files, reversal rates.csv files or reversal output directories")
      ->required();
  auto* eta0 = sub->add_option("--eta0", options->eta0_Pa_s, "Solvent viscosity [Pa s]");
  auto* solvent = sub->add_option("--solvent", options->solvent,
                                  "eta0(T) model: a `shearrev eta0` summary.json");
  eta0->excludes(solvent);
  sub->add_option("--eta0-stderr", options->eta0_stderr_Pa_s,
                  "Standard error of --eta0 [Pa s], propagated into eta_r_stderr")
      ->needs(eta0);
  sub->add_option("--phi", options->phi,
                  "Volume fraction (else phi/phi_0 and phi/phi_m are fitted)");
  sub->add_option("--model", options->model, "wc (Wyart-Cates)");
  sub->add_option("--form", options->form, "WC friction fraction: exponential | stretched");
  sub->add_option("--beta", options->beta, "Stretched exponent (start value with --fit-beta)");
  sub->add_flag("--fit-beta", options->fit_beta, "Fit beta (--form stretched)");
  sub->add_flag("--fit-amplitude", options->fit_amplitude, "Fit the amplitude A (else A = 1)");
  sub->add_option("--component", options->component,
                  "Reversal inputs: fit eta_inf (inf, default), eta_H (H) or eta_C (C)");
  auto* simopt = sub->add_option("--sim", options->sim,
                                 "Simulated flow curve (stress_reduced,eta_r[,eta_r_stderr])");
  sub->add_option("--radius-m", options->radius_m, "Particle radius [m] for F_CL = sigma0 a^2")
      ->needs(simopt);
  sub->add_flag("--fit-viscosity-factor", options->fit_viscosity_factor,
                "--sim: also fit a factor c, eta_r,exp = c eta_r,sim")
      ->needs(simopt);
  sub->add_option("--torque-resolution", options->torque_resolution_N_m,
                  "Flag |torque| below this [N m] (default 1e-7)");
  sub->add_option("--slope-threshold", options->slope_threshold,
                  "Onset from the data: d ln eta_r / d ln sigma threshold (default 0.1)");
  sub->add_option("--seed", options->seed, "Bootstrap seed (default 1)");
  sub->add_flag("--strict", options->strict,
                "Non-positive or non-finite points are an error (default: left out, with a "
                "warning)");
  add_block_temperature_options(sub, options->temperatures);
  sub->add_option("--stress", options->channels.stress, "Stress channel (default: by name)");
  sub->add_option("--rate", options->channels.shear_rate, "Shear-rate channel (default: by name)");
  sub->add_option("--viscosity", options->channels.viscosity, "Viscosity channel");
  sub->add_option("--out", options->out,
                  "Output directory (onset.csv, fit_curve.csv, model_curve.csv, summary.json)")
      ->required();
  return {sub, [options] { return run_onset(*options); }};
}

}  // namespace shearrev::app
