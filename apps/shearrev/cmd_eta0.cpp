// shearrev eta0 FILE... --model arrhenius|vft|wlf|cheng [--tref C] [--T0 K | --T0-prior K]
//                [--torque-resolution N_M] [--out DIR]
// Solvent viscosity eta0(T) from Newtonian flow curves measured at several temperatures: one
// plateau viscosity per temperature (median of the points above the torque resolution), then the
// model fitted in ln eta0 (lib/fit/eta0_fit.hpp). Writes DIR/eta0.csv (temperature_C, eta0_Pa_s,
// eta0_Pa_s_stderr, n_points) and DIR/summary.json (model, parameters {name: {value, stderr,
// unit}}, rms_ln_residual, provenance). Everything is computed before anything is written.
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
#include "flow/flow_table.hpp"
#include "io/readers.hpp"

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
  double T0_prior_sigma_K = 10.0;
  double torque_resolution_N_m = 1e-7;
  double stress_per_torque = 0.0;
  std::string out;
};

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

int run_eta0(const Eta0CommandOptions& o) {
  auto model = fit::parse_eta0_model(o.model);
  if (!model) return report_error(model.error());
  std::vector<flow::FlowCurve> curves;
  json inputs = json::array();
  for (const auto& path : o.inputs) {
    auto data = io::read_any(path);
    if (!data) return report_error(data.error());
    auto table = flow::flow_curves_from_dataset(*data);
    if (!table) return report_error(table.error());
    for (const auto& w : table->warnings) report_warning(w);
    for (auto& c : table->curves) curves.push_back(std::move(c));
    auto hash = sha256_file(path);
    inputs.push_back({{"path", path}, {"sha256", hash ? *hash : ""}});
  }
  const auto merged = flow::merge_same_temperature(curves, 0.5);
  std::vector<fit::PlateauViscosity> plateaus;
  const flow::FlagOptions flag_options{.torque_resolution_N_m = o.torque_resolution_N_m,
                                       .stress_per_torque_Pa_per_N_m = o.stress_per_torque};
  for (const auto& c : merged) {
    auto flagged = flow::flag_points(c, flag_options);
    if (!flagged) return report_error(flagged.error());
    for (const auto& w : flagged->summary.warnings) report_warning(w);
    auto plateau = fit::plateau_viscosity(flagged->curve);
    if (!plateau) return report_error(plateau.error());
    plateaus.push_back(*plateau);
  }
  fit::Eta0FitOptions fit_options{.model = *model,
                                  .reference_temperature_C = o.tref_C,
                                  .fixed_T0_K = o.fixed_T0_K,
                                  .T0_prior_K = o.T0_prior_K,
                                  .T0_prior_sigma_K = o.T0_prior_sigma_K};
  auto fit = fit::fit_eta0(plateaus, fit_options);
  if (!fit) return report_error(fit.error());
  for (const auto& w : fit->warnings) report_warning(w);

  std::string csv = "temperature_C,eta0_Pa_s,eta0_Pa_s_stderr,n_points\n";
  for (const auto& p : plateaus) {
    csv += fmt::format("{:.10g},{:.10g},{:.10g},{}\n", p.temperature_C, p.eta0_Pa_s,
                       p.eta0_Pa_s_stderr, p.n_points);
  }
  json params = json::object();
  for (const auto& p : fit->parameters) {
    params[p.name] = {{"value", number(p.value)},
                      {"stderr", p.has_stderr ? number(p.stderr_value) : json(nullptr)},
                      {"unit", p.unit},
                      {"fixed", p.fixed}};
  }
  json summary = {{"schema", "shearrev.eta0.v1"},
                  {"tool_version", kVersion},
                  {"inputs", inputs},
                  {"model", std::string(fit::eta0_model_name(fit->model))},
                  {"parameters", params},
                  {"rms_ln_residual", number(fit->rms_ln_residual)},
                  {"n_temperatures", fit->n_temperatures},
                  {"solver",
                   {{"termination", fit->solver.termination},
                    {"iterations", fit->solver.iterations},
                    {"final_cost", number(fit->solver.final_cost)}}},
                  {"warnings", fit->warnings},
                  {"options",
                   {{"torque_resolution_N_m", o.torque_resolution_N_m},
                    {"T0_fixed_K", o.fixed_T0_K ? json(*o.fixed_T0_K) : json(nullptr)},
                    {"T0_prior_K", o.T0_prior_K ? json(*o.T0_prior_K) : json(nullptr)},
                    {"T0_prior_sigma_K", o.T0_prior_sigma_K}}}};
  fmt::print("{}", fit->brief_report());
  if (o.out.empty()) return 0;
  if (auto s = ensure_writable_directory(o.out); !s) return report_error(s.error());
  if (auto s = write_file_atomic(fs::path(o.out) / "eta0.csv", csv); !s)
    return report_error(s.error());
  if (auto s = write_file_atomic(fs::path(o.out) / "summary.json", summary.dump(2) + "\n"); !s) {
    return report_error(s.error());
  }
  return 0;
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
  sub->add_option("--stress-per-torque", options->stress_per_torque,
                  "Geometry factor [Pa per N m] to check points without a torque column");
  sub->add_option("--out", options->out, "Output directory (eta0.csv, summary.json)");
  return {sub, [options] { return run_eta0(*options); }};
}

}  // namespace shearrev::app
