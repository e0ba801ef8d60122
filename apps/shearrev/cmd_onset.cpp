// shearrev onset FILE... [--eta0 PA_S | --solvent SUMMARY.json] [--phi X] [--model wc]
//                [--sim TABLE.csv --radius-m A] [--torque-resolution N_M] --out DIR
// Onset-stress fits per temperature state: eta_r = eta / eta0(T) (eta0 constant, or the model of
// a `shearrev eta0` summary.json), a Wyart-Cates fit (lib/fit/wyart_cates_fit.hpp; with no --phi
// the ratios phi/phi_0 and phi/phi_m are fitted), the onset stress read from the data
// (lib/fit/onset_stress.hpp) and, with --sim, the stress scale sigma0 matching a simulated flow
// curve (lib/fit/simulation_match.hpp). Writes DIR/onset.csv and DIR/summary.json.
#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "core/atomic_file.hpp"
#include "core/sha256.hpp"
#include "core/version.hpp"
#include "fit/eta0_fit.hpp"
#include "fit/onset_stress.hpp"
#include "fit/simulation_match.hpp"
#include "fit/wyart_cates_fit.hpp"
#include "flow/flow_table.hpp"
#include "io/readers.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

struct OnsetCommandOptions {
  std::vector<std::string> inputs;
  std::optional<double> eta0_Pa_s;
  std::string solvent;
  std::optional<double> phi;
  std::string model = "wc";
  std::string sim;
  double radius_m = 0.0;
  double torque_resolution_N_m = 1e-7;
  std::string out;
};

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
std::string cell(double v) { return std::isfinite(v) ? fmt::format("{:.10g}", v) : std::string(); }

Expected<fit::Eta0Fit> load_solvent(const std::string& path) {
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(path));
  const json j = json::parse(bytes, nullptr, false);
  if (j.is_discarded() || !j.contains("model") || !j.contains("parameters")) {
    return make_error(ErrorCode::kParse,
                      "{}: not a shearrev eta0 summary.json (needs 'model' and "
                      "'parameters')",
                      path);
  }
  SHEARREV_ASSIGN_OR_RETURN(const auto kind, fit::parse_eta0_model(j["model"].get<std::string>()));
  fit::Eta0Fit model;
  model.model = kind;
  for (const auto& [name, p] : j["parameters"].items()) {
    if (!p.contains("value") || !p["value"].is_number()) {
      return make_error(ErrorCode::kParse, "{}: parameter '{}' has no numeric value", path, name);
    }
    model.parameters.push_back(
        fit::FittedParameter{name, p["value"].get<double>(), 0.0, false, false, ""});
    if (name == "T_ref_C") model.reference_temperature_C = p["value"].get<double>();
  }
  return model;
}

Expected<fit::SimulatedFlowCurve> load_sim(const std::string& path) {
  SHEARREV_ASSIGN_OR_RETURN(const Dataset data, io::read_any(path));
  if (data.blocks.empty()) return make_error(ErrorCode::kParse, "{}: no table", path);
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

int run_onset(const OnsetCommandOptions& o) {
  if (o.model != "wc") {
    return report_error(
        make_error(ErrorCode::kInvalidArgument, "--model '{}' unknown; expected wc", o.model));
  }
  if (!o.eta0_Pa_s && o.solvent.empty()) {
    return report_error(
        make_error(ErrorCode::kInvalidArgument,
                   "onset: give the solvent viscosity: --eta0 PA_S or --solvent SUMMARY.json"));
  }
  std::optional<fit::Eta0Fit> solvent;
  if (!o.solvent.empty()) {
    auto s = load_solvent(o.solvent);
    if (!s) return report_error(s.error());
    solvent = *s;
  }
  std::optional<fit::SimulatedFlowCurve> sim;
  if (!o.sim.empty()) {
    auto s = load_sim(o.sim);
    if (!s) return report_error(s.error());
    sim = *s;
  }
  std::vector<flow::FlowCurve> curves;
  json inputs = json::array();
  for (const auto& path : o.inputs) {
    auto data = io::read_any(path);
    if (!data) return report_error(data.error());
    auto table =
        flow::flow_curves_from_dataset(*data, {.require_temperature = !o.eta0_Pa_s.has_value()});
    if (!table) return report_error(table.error());
    for (const auto& w : table->warnings) report_warning(w);
    for (auto& c : table->curves) curves.push_back(std::move(c));
    auto hash = sha256_file(path);
    inputs.push_back({{"path", path}, {"sha256", hash ? *hash : ""}});
  }
  const auto states = flow::merge_same_temperature(curves, 0.5);
  std::string csv =
      "temperature_C,sigma_star_Pa,sigma_star_Pa_stderr,onset_stress_Pa,onset_stress_Pa_stderr";
  if (sim) csv += ",sigma0_Pa,sigma0_Pa_stderr,critical_load_N,critical_load_N_stderr";
  csv += "\n";
  json per_state = json::array();
  for (const auto& c : states) {
    auto flagged = flow::flag_points(c, {.torque_resolution_N_m = o.torque_resolution_N_m});
    if (!flagged) return report_error(flagged.error());
    for (const auto& w : flagged->summary.warnings) report_warning(w);
    double eta0 = o.eta0_Pa_s.value_or(0.0);
    if (solvent) {
      auto t = flagged->curve.resolved_temperature_C();
      if (!t) return report_error(t.error());
      auto e = solvent->eta0_at(*t);
      if (!e) return report_error(e.error().with_context(o.solvent));
      eta0 = *e;
    }
    auto rel = flow::relative_viscosity(flagged->curve, eta0);
    if (!rel) return report_error(rel.error());
    const std::vector<fit::WcCurve> wc = {{*rel, o.phi}};
    auto fit = fit::fit_wyart_cates(wc);
    if (!fit) return report_error(fit.error().with_context(c.label));
    for (const auto& w : fit->warnings) report_warning(c.label + ": " + w);
    auto onset = fit::onset_stress(*rel);
    if (!onset) return report_error(onset.error());
    if (!onset->note.empty()) report_warning(c.label + ": " + onset->note);
    const auto* ss = fit::find_parameter(fit->parameters, "sigma_star_Pa");
    csv += fmt::format("{},{},{},{},{}", cell(rel->temperature_C), cell(ss->value),
                       cell(ss->stderr_value), onset->found ? cell(onset->onset_stress_Pa) : "",
                       onset->found ? cell(onset->onset_stress_Pa_stderr) : "");
    json params = json::object();
    for (const auto& p : fit->parameters) {
      params[p.name] = {{"value", number(p.value)},
                        {"stderr", p.has_stderr ? number(p.stderr_value) : json(nullptr)},
                        {"unit", p.unit},
                        {"fixed", p.fixed}};
    }
    json state = {
        {"label", c.label},
        {"temperature_C", number(rel->temperature_C)},
        {"eta0_Pa_s", eta0},
        {"wyart_cates",
         {{"form", std::string(flow::friction_fraction_name(fit->params.form))},
          {"parameters", params},
          {"rms_ln_residual", number(fit->rms_ln_residual)},
          {"termination", fit->solver.termination},
          {"iterations", fit->solver.iterations},
          {"final_cost", number(fit->solver.final_cost)},
          {"starts_disagree", fit->starts_disagree},
          {"warnings", fit->warnings}}},
        {"onset",
         {{"found", onset->found},
          {"onset_stress_Pa", onset->found ? number(onset->onset_stress_Pa) : json(nullptr)},
          {"onset_stress_Pa_stderr",
           onset->found ? number(onset->onset_stress_Pa_stderr) : json(nullptr)},
          {"note", onset->note}}}};
    if (sim) {
      auto m = fit::match_simulation(*rel, *sim, {.radius_m = o.radius_m});
      if (!m) return report_error(m.error().with_context(c.label));
      for (const auto& w : m->warnings) report_warning(c.label + ": " + w);
      csv += fmt::format(",{},{},{},{}", cell(m->sigma0_Pa), cell(m->sigma0_Pa_stderr),
                         m->has_critical_load ? cell(m->critical_load_N) : "",
                         m->has_critical_load ? cell(m->critical_load_N_stderr) : "");
      state["simulation"] = {
          {"sigma0_Pa", number(m->sigma0_Pa)},
          {"sigma0_Pa_stderr", number(m->sigma0_Pa_stderr)},
          {"critical_load_N", m->has_critical_load ? number(m->critical_load_N) : json(nullptr)},
          {"n_points_used", m->n_points_used},
          {"warnings", m->warnings}};
    }
    csv += "\n";
    fmt::print("{}: {}", c.label, fit->brief_report());
    per_state.push_back(std::move(state));
  }
  json summary = {{"schema", "shearrev.onset.v1"},
                  {"tool_version", kVersion},
                  {"inputs", inputs},
                  {"states", per_state},
                  {"options",
                   {{"eta0_Pa_s", o.eta0_Pa_s ? json(*o.eta0_Pa_s) : json(nullptr)},
                    {"solvent", o.solvent},
                    {"phi", o.phi ? json(*o.phi) : json(nullptr)},
                    {"model", o.model},
                    {"sim", o.sim},
                    {"radius_m", o.radius_m},
                    {"torque_resolution_N_m", o.torque_resolution_N_m}}}};
  if (auto s = ensure_writable_directory(o.out); !s) return report_error(s.error());
  if (auto s = write_file_atomic(fs::path(o.out) / "onset.csv", csv); !s)
    return report_error(s.error());
  if (auto s = write_file_atomic(fs::path(o.out) / "summary.json", summary.dump(2) + "\n"); !s) {
    return report_error(s.error());
  }
  return 0;
}
}  // namespace

Command setup_onset(CLI::App& app) {
  auto options = std::make_shared<OnsetCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "onset", "Onset-stress fits (Wyart-Cates, data, simulator) per temperature");
  sub->add_option("inputs", options->inputs, "Flow-curve files")->required();
  auto* eta0 = sub->add_option("--eta0", options->eta0_Pa_s, "Solvent viscosity [Pa s]");
  auto* solvent = sub->add_option("--solvent", options->solvent,
                                  "eta0(T) model: a `shearrev eta0` summary.json");
  eta0->excludes(solvent);
  sub->add_option("--phi", options->phi,
                  "Volume fraction (else phi/phi_0 and phi/phi_m are fitted)");
  sub->add_option("--model", options->model, "wc (Wyart-Cates)");
  auto* simopt = sub->add_option("--sim", options->sim,
                                 "Simulated flow curve (stress_reduced,eta_r,eta_r_stderr)");
  sub->add_option("--radius-m", options->radius_m, "Particle radius [m] for F_CL = sigma0 a^2")
      ->needs(simopt);
  sub->add_option("--torque-resolution", options->torque_resolution_N_m,
                  "Flag |torque| below this [N m]");
  sub->add_option("--out", options->out, "Output directory (onset.csv, summary.json)")->required();
  return {sub, [options] { return run_onset(*options); }};
}

}  // namespace shearrev::app
