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
// Outputs (nothing is written when anything fails):
//   DIR/onset.csv       temperature_C,sigma_star_Pa,sigma_star_Pa_stderr,onset_stress_Pa,
//                       onset_stress_Pa_stderr[,sigma0_Pa,sigma0_Pa_stderr,critical_load_N,
//                       critical_load_N_stderr]   one row per state; empty cell = not found /
//                       not finite (onset not inside the data, no --radius-m, no temperature)
//   DIR/fit_curve.csv   temperature_C,stress_Pa,eta_r,eta_r_stderr,eta_r_model,residual,flags
//                       every point of every state: data (eta_r_stderr with the eta0(T) stderr
//                       in quadrature: --solvent by the delta method from the model's
//                       covariance, --eta0 with --eta0-stderr), the fitted WC model at its stress,
//                       residual = ln eta_r - ln eta_r_model (empty for flagged points), flags =
//                       FlowPointFlag bits (0 = fitted)
//   DIR/model_curve.csv temperature_C,stress_Pa,eta_r_model: the fitted WC curve on 100
//                       log-spaced stresses over each state's data range (for the figure line)
//   DIR/summary.json    schema shearrev.onset.v1: per state the label, T, eta0 and its source,
//                       WC parameters {value, stderr, unit, fixed}, rms ln residual, Ceres
//                       summary (termination, iterations, costs, message), every start and
//                       whether they agree, the onset read from the data, the simulation match;
//                       warnings; provenance (inputs with sha256, options, version).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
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
#include "io/readers.hpp"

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

/// One state to fit: a relative-viscosity curve and where its eta0 came from.
struct OnsetState {
  flow::RelativeViscosityCurve curve;
  std::string eta0_source;
  std::string eta0_uncertainty_method = "none";  ///< how curve.eta0_relative_stderr was found
  nlohmann::json non_positive = nlohmann::json::array();  ///< points left out for a value <= 0
};

Expected<fit::SimulatedFlowCurve> load_sim(const std::string& path) {
  SHEARREV_ASSIGN_OR_RETURN(const Dataset data, io::read_any(path));
  if (data.blocks.empty()) {
    return make_error(ErrorCode::kParse, "{}: no table; expected columns stress_reduced,eta_r",
                      path);
  }
  const Block& b = data.blocks.front();
  fit::SimulatedFlowCurve sim;
  SHEARREV_ASSIGN_OR_RETURN(const Channel* s, require_channel(b, "stress_reduced", path));
  SHEARREV_ASSIGN_OR_RETURN(const Channel* e, require_channel(b, "eta_r", path));
  sim.stress_reduced = s->samples;
  sim.eta_r = e->samples;
  if (const Channel* se = b.find_channel("eta_r_stderr")) sim.eta_r_stderr = se->samples;
  if (const Channel* h = b.find_channel("eta_hydro")) sim.eta_hydro = h->samples;
  if (const Channel* c = b.find_channel("eta_contact")) sim.eta_contact = c->samples;
  if (auto st = sim.validate(); !st) return st.error().with_context(path);
  return sim;
}

/// The fitted WC eta_r at `stress` (NaN outside the model's domain). Without a volume fraction
/// the model is evaluated from the fitted ratios: phi_J / phi = f / x_m + (1 - f) / x_0.
double wc_model(double stress_Pa, const fit::WyartCatesFit& f, std::optional<double> phi) {
  if (!(stress_Pa > 0.0)) return flow::kNaN;
  if (phi) {
    auto v = flow::wc_relative_viscosity(stress_Pa, *phi, f.params);
    return v ? *v : flow::kNaN;
  }
  const double ratio = stress_Pa / f.params.sigma_star_Pa;
  const double friction = f.params.form == flow::FrictionFraction::kExponential
                              ? -std::expm1(-ratio)
                              : std::exp(-std::pow(1.0 / ratio, f.params.beta));
  const double jam_over_phi = friction / f.phi_over_phi_m + (1.0 - friction) / f.phi_over_phi_0;
  const double gap = 1.0 - 1.0 / jam_over_phi;
  if (!(gap > 0.0)) return flow::kNaN;
  return f.params.amplitude / (gap * gap);
}

json solver_json(const fit::SolverSummary& s) {
  return {{"termination", s.termination},
          {"converged", s.converged},
          {"iterations", s.iterations},
          {"initial_cost", json_number(s.initial_cost)},
          {"final_cost", json_number(s.final_cost)},
          {"message", s.message}};
}

int run_onset(const OnsetCommandOptions& o) {
  if (o.model != "wc") {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--model '{}' unknown; expected wc (Wyart-Cates)", o.model));
  }
  fit::WyartCatesFitOptions wc_options{
      .beta = o.beta, .fit_beta = o.fit_beta, .fit_amplitude = o.fit_amplitude};
  if (o.form == "exponential") {
    wc_options.form = flow::FrictionFraction::kExponential;
  } else if (o.form == "stretched") {
    wc_options.form = flow::FrictionFraction::kStretched;
  } else {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--form '{}' unknown; expected exponential or stretched",
                                   o.form));
  }
  if (o.fit_beta && wc_options.form != flow::FrictionFraction::kStretched) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--fit-beta needs --form stretched (beta only enters there)"));
  }
  if (auto s = wc_options.validate(); !s) return report_error(s.error());
  if (o.phi && !(std::isfinite(*o.phi) && *o.phi > 0.0 && *o.phi < 1.0)) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--phi {}: a volume fraction must be in (0, 1)", *o.phi));
  }
  if (o.eta0_Pa_s && !(std::isfinite(*o.eta0_Pa_s) && *o.eta0_Pa_s > 0.0)) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--eta0 {}; expected a solvent viscosity > 0 Pa s",
                                   *o.eta0_Pa_s));
  }
  if (o.eta0_stderr_Pa_s && !(std::isfinite(*o.eta0_stderr_Pa_s) && *o.eta0_stderr_Pa_s >= 0.0)) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--eta0-stderr {}; expected a standard error >= 0 Pa s",
                                   *o.eta0_stderr_Pa_s));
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

  std::optional<fit::Eta0Fit> solvent;
  if (!o.solvent.empty()) {
    auto s = load_solvent_model(o.solvent);
    if (!s) return report_error(s.error());
    solvent = std::move(*s);
  }
  std::optional<fit::SimulatedFlowCurve> sim;
  json sim_provenance = nullptr;
  if (!o.sim.empty()) {
    auto s = load_sim(o.sim);
    if (!s) return report_error(s.error());
    sim = std::move(*s);
    auto hash = sha256_file(o.sim);
    if (!hash) return report_error(hash.error());
    sim_provenance = {{"path", o.sim}, {"sha256", *hash}};
  }

  flow::FlowChannelNames names = o.channels;
  names.require_temperature = !o.eta0_Pa_s.has_value();
  auto inputs = read_flow_inputs(o.inputs, names, o.temperatures);
  if (!inputs) return report_error(inputs.error());
  std::vector<std::string> warnings = inputs->warnings;
  if (!inputs->curves.empty() && !o.eta0_Pa_s && !solvent) {
    return report_error(make_error(
        ErrorCode::kInvalidArgument,
        "onset: {} holds flow curves in Pa s; give the solvent viscosity: --eta0 PA_S or "
        "--solvent SUMMARY.json",
        inputs->curves.front().label));
  }
  if (!inputs->rates.empty() && (o.eta0_Pa_s || solvent)) {
    warnings.push_back(fmt::format(
        "{}: reversal results carry their own eta0 per row; --eta0/--solvent not applied to them",
        inputs->rates.front().path));
  }

  std::vector<OnsetState> states;
  for (const auto& c : flow::merge_same_temperature(inputs->curves, 0.5)) {
    auto flagged = flow::flag_points(c, flag_options);
    if (!flagged) return report_error(flagged.error());
    if (o.strict) {
      if (auto s = strict_check(*flagged); !s) return report_error(s.error());
    }
    for (const auto& w : flagged->summary.warnings) warnings.push_back(w);
    double eta0 = o.eta0_Pa_s.value_or(0.0);
    std::string source = fmt::format("--eta0 {} Pa s", eta0);
    const auto resolved_t = flagged->curve.resolved_temperature_C();
    const Eta0Uncertainty uncertainty =
        eta0_uncertainty(solvent ? &*solvent : nullptr, o.eta0_Pa_s, o.eta0_stderr_Pa_s,
                         resolved_t ? *resolved_t : flow::kNaN, warnings);
    if (solvent) {
      const auto& t = resolved_t;
      if (!t) return report_error(t.error());
      auto e = solvent->eta0_at(*t);
      if (!e) return report_error(e.error().with_context(o.solvent));
      eta0 = *e;
      source = fmt::format("{} model of {} at {} C", fit::eta0_model_name(solvent->model),
                           o.solvent, *t);
    }
    auto rel = flow::relative_viscosity(flagged->curve, eta0, uncertainty.relative_stderr);
    if (!rel) return report_error(rel.error());
    states.push_back(
        {std::move(*rel), source, uncertainty.method, non_positive_json(flagged->curve)});
  }
  for (const auto& table : inputs->rates) {
    auto curves = flow::reversal_relative_curves(table, *component, 0.5);
    if (!curves) return report_error(curves.error());
    for (auto& c : *curves) {
      const std::size_t flagged = c.size() - c.usable_count();
      if (flagged > 0 && o.strict) {
        return report_error(make_error(
            ErrorCode::kInvalidArgument,
            "{}: {} of {} rows with a non-positive or non-finite value; --strict makes this an "
            "error (without it they are left out with a warning)",
            c.label, flagged, c.size()));
      }
      if (flagged > 0) {
        warnings.push_back(
            fmt::format("{}: {} of {} rows with a non-positive or non-finite "
                        "value flagged",
                        c.label, flagged, c.size()));
      }
      states.push_back({std::move(c), fmt::format("eta0 per row of {}", table.path)});
    }
  }

  std::string onset_csv =
      "temperature_C,sigma_star_Pa,sigma_star_Pa_stderr,onset_stress_Pa,onset_stress_Pa_stderr";
  if (sim) onset_csv += ",sigma0_Pa,sigma0_Pa_stderr,critical_load_N,critical_load_N_stderr";
  onset_csv += "\n";
  std::string fit_csv = "temperature_C,stress_Pa,eta_r,eta_r_stderr,eta_r_model,residual,flags\n";
  std::string model_csv = "temperature_C,stress_Pa,eta_r_model\n";
  json per_state = json::array();
  std::string report;
  for (const auto& st : states) {
    const auto& rel = st.curve;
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
    const fit::FittedParameter* ss = fit::find_parameter(wcfit->parameters, "sigma_star_Pa");
    SHEARREV_CHECK(ss != nullptr, "Wyart-Cates fit without sigma_star_Pa");
    onset_csv += fmt::format("{},{},{},{},{}", csv_number(rel.temperature_C), csv_number(ss->value),
                             ss->has_stderr ? csv_number(ss->stderr_value) : "",
                             onset->found ? csv_number(onset->onset_stress_Pa) : "",
                             onset->found ? csv_number(onset->onset_stress_Pa_stderr) : "");
    // Data and model, point by point; then the smooth model line.
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t i = 0; i < rel.size(); ++i) {
      const double sigma = rel.stress_Pa[i];
      const double model = wc_model(sigma, *wcfit, o.phi);
      const bool used = rel.usable(i);
      const double residual =
          used ? std::log(rel.relative_viscosity[i]) - std::log(model) : flow::kNaN;
      fit_csv +=
          fmt::format("{},{},{},{},{},{},{}\n", csv_number(rel.temperature_C), csv_number(sigma),
                      csv_number(rel.relative_viscosity[i]), csv_number(rel.stderr_with_eta0(i)),
                      csv_number(model), csv_number(residual), rel.flags[i]);
      if (used) {
        lo = std::min(lo, sigma);
        hi = std::max(hi, sigma);
      }
    }
    constexpr int kModelPoints = 100;
    for (int k = 0; k < kModelPoints && lo < hi; ++k) {
      const double sigma = lo * std::pow(hi / lo, static_cast<double>(k) / (kModelPoints - 1));
      model_csv += fmt::format("{},{},{}\n", csv_number(rel.temperature_C), csv_number(sigma),
                               csv_number(wc_model(sigma, *wcfit, o.phi)));
    }
    json starts = json::array();
    for (const auto& s : wcfit->starts) {
      starts.push_back({{"sigma_star_start_Pa", json_number(s.sigma_star_start_Pa)},
                        {"sigma_star_Pa", json_number(s.sigma_star_Pa)},
                        {"cost", json_number(s.cost)},
                        {"converged", s.converged}});
    }
    json state = {
        {"label", rel.label},
        {"temperature_C", json_number(rel.temperature_C)},
        {"eta0_Pa_s", json_number(rel.eta0_Pa_s)},
        {"eta0_source", st.eta0_source},
        {"eta0_relative_stderr", json_number(rel.eta0_relative_stderr)},
        {"eta0_uncertainty",
         {{"method", st.eta0_uncertainty_method},
          {"relative_stderr", json_number(rel.eta0_relative_stderr)},
          {"propagated_into",
           "fit_curve.csv eta_r_stderr, in quadrature with the point's own stderr (the eta0 "
           "part alone where that is unknown); not into the fit weights nor the Wyart-Cates "
           "parameter stderrs (a common factor of a state)"}}},
        {"n_points", rel.size()},
        {"n_usable", rel.usable_count()},
        {"non_positive", st.non_positive},
        {"wyart_cates",
         {{"form", std::string(flow::friction_fraction_name(wcfit->params.form))},
          {"volume_fraction", o.phi ? json(*o.phi) : json(nullptr)},
          {"parameters", parameters_json(wcfit->parameters)},
          {"rms_ln_residual", json_number(wcfit->rms_ln_residual)},
          {"n_points", wcfit->n_points},
          {"n_flagged", wcfit->n_flagged},
          {"solver", solver_json(wcfit->solver)},
          {"starts", starts},
          {"starts_disagree", wcfit->starts_disagree},
          {"warnings", wcfit->warnings}}},
        {"onset",
         {{"method",
           fmt::format("first upward crossing of d ln eta_r / d ln sigma = {}", o.slope_threshold)},
          {"found", onset->found},
          {"onset_stress_Pa", onset->found ? json_number(onset->onset_stress_Pa) : json(nullptr)},
          {"onset_stress_Pa_stderr",
           onset->found ? json_number(onset->onset_stress_Pa_stderr) : json(nullptr)},
          {"minimum_viscosity_stress_Pa", json_number(onset->minimum_viscosity_stress_Pa)},
          {"bootstrap_found_fraction", json_number(onset->bootstrap_found_fraction)},
          {"note", onset->note}}}};
    if (sim) {
      auto m = fit::match_simulation(rel, *sim, sim_options);
      if (!m) return report_error(m.error().with_context(rel.label));
      for (const auto& w : m->warnings) warnings.push_back(rel.label + ": " + w);
      onset_csv += fmt::format(
          ",{},{},{},{}", csv_number(m->sigma0_Pa),
          m->has_stderr ? csv_number(m->sigma0_Pa_stderr) : "",
          m->has_critical_load ? csv_number(m->critical_load_N) : "",
          m->has_critical_load && m->has_stderr ? csv_number(m->critical_load_N_stderr) : "");
      state["simulation"] = {
          {"sigma0_Pa", json_number(m->sigma0_Pa)},
          {"sigma0_Pa_stderr", m->has_stderr ? json_number(m->sigma0_Pa_stderr) : json(nullptr)},
          {"viscosity_factor", json_number(m->viscosity_factor)},
          {"viscosity_factor_stderr", json_number(m->viscosity_factor_stderr)},
          {"critical_load_N",
           m->has_critical_load ? json_number(m->critical_load_N) : json(nullptr)},
          {"critical_load_N_stderr", m->has_critical_load && m->has_stderr
                                         ? json_number(m->critical_load_N_stderr)
                                         : json(nullptr)},
          {"n_points_used", m->n_points_used},
          {"n_points_outside", m->n_points_outside},
          {"rms_ln_residual", json_number(m->rms_ln_residual)},
          {"solver", solver_json(m->solver)},
          {"warnings", m->warnings}};
    }
    onset_csv += "\n";
    report += fmt::format("{}: {}", rel.label, wcfit->brief_report());
    if (onset->found) {
      report += fmt::format("  onset from the data: {:.4g} +- {:.2g} Pa\n", onset->onset_stress_Pa,
                            onset->onset_stress_Pa_stderr);
    }
    per_state.push_back(std::move(state));
  }
  if (states.empty()) {
    return report_error(
        make_error(ErrorCode::kNotFound, "onset: no state to fit in {} inputs", o.inputs.size()));
  }
  const json options = {
      {"eta0_Pa_s", o.eta0_Pa_s ? json(*o.eta0_Pa_s) : json(nullptr)},
      {"eta0_stderr_Pa_s", o.eta0_stderr_Pa_s ? json(*o.eta0_stderr_Pa_s) : json(nullptr)},
      {"solvent", o.solvent.empty() ? json(nullptr) : json(o.solvent)},
      {"phi", o.phi ? json(*o.phi) : json(nullptr)},
      {"model", o.model},
      {"form", o.form},
      {"beta", o.beta},
      {"fit_beta", o.fit_beta},
      {"fit_amplitude", o.fit_amplitude},
      {"n_starts", wc_options.n_starts},
      {"component", std::string(flow::reversal_component_name(*component))},
      {"sim", sim_provenance},
      {"radius_m", o.radius_m ? json(*o.radius_m) : json(nullptr)},
      {"fit_viscosity_factor", o.fit_viscosity_factor},
      {"torque_resolution_N_m", o.torque_resolution_N_m},
      {"slope_threshold", o.slope_threshold},
      {"bootstrap_replicas", onset_options.n_bootstrap},
      {"seed", o.seed},
      {"strict", o.strict},
      {"temperatures", o.temperatures.in_block_order},
      {"block_temperatures", o.temperatures.by_name},
      {"merge_tolerance_K", 0.5}};
  json summary = {{"schema", "shearrev.onset.v1"},
                  {"states", per_state},
                  {"warnings", warnings},
                  {"provenance", provenance_json(inputs->provenance, options)}};
  for (const auto& w : warnings) report_warning(w);
  fmt::print("{}", report);
  if (auto s = write_outputs(o.out, {{"onset.csv", onset_csv},
                                     {"fit_curve.csv", fit_csv},
                                     {"model_curve.csv", model_csv},
                                     {"summary.json", summary.dump(2) + "\n"}});
      !s) {
    return report_error(s.error());
  }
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
