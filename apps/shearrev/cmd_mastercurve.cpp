// shearrev mastercurve FILE... --x NAME --y NAME [--y2 NAME] [--vertical] [--no-horizontal]
//                      [--strict] [--drop-nonpositive] --tref C --out DIR
// shearrev mastercurve FILE... --physics (--eta0 PA_S | --solvent SUMMARY.json) [--vertical]
//                      [--no-horizontal] [--torque-resolution N_M] [--strict] --tref C --out DIR
// Both take --temperatures T1,T2,... (in block order over every input) or --block-temperature
// NAME=T (repeatable) for blocks whose names and metadata carry no temperature (a wide X,Y
// table of digitised curves); --x/--y name the channels of such a table `X` and `Y`.
//
// Points with a non-positive or non-finite x, y or y2 (free) or stress, rate or viscosity
// (physics) cannot enter a log-log fit: by default they are left out with one warning per
// state naming how many and which channel, and listed in summary.json states[].left_out
// [{block, channel, condition, n_points, points}]; --strict makes them an error.
// --drop-nonpositive (the old opt-in for leaving them out) is still accepted; it is the
// default now.
//
// Free shifting (default; lib/flow/master_curve.hpp): every block of every file is a state
// (TRIOS steps, RheoCompass tests), its temperature from its temperature channel, metadata or
// name (lib/flow/flow_table.hpp); states within 0.5 K are merged. The x and y (and y2) channels,
// chosen by name, are shifted in log-log: horizontal log10 aT (default) and/or vertical log10 bT
// (--vertical), with standard errors from the joint fit's covariance, the Houdayer-Hartmann
// collapse metric S before and after, and WLF and Arrhenius fits of log10 aT.
//
// Convention (Ferry): x_reduced = aT x, y_reduced = y / bT, logarithms base 10, aT = bT = 1 at
// the reference. A reference temperature between measured states is allowed: the fit is anchored
// at the nearest state, and the anchor's own shift at T_ref comes from a weighted straight line
// of log10 aT against 1/T (Arrhenius form) through all states (log10 bT: a line in T), then is
// subtracted from every shift (summary.json "reference" says which state and how).
//
// Physics-driven (--physics; docs/physics.md section 4.1): flow curves (stress, rate, viscosity
// found by name) become eta_r = eta / eta0(T) against stress, eta0 a constant (--eta0) or the model
// of a `shearrev eta0` summary.json (--solvent); flagged points (below torque resolution, negative,
// not finite) are kept in master_curve.csv but left out of the collapse. The collapse S of the
// unshifted eta_r(sigma) says how well eta0(T) alone superposes the states; the free shifts of
// log eta_r vs log sigma are fitted as well (bT measures eta0_true/eta0_assumed; aT in stress
// tests stress- against rate-controlled onset). With --no-horizontal and no --vertical no
// shifts are fitted and shifts.csv holds zeros.
//
// Outputs (nothing is written when anything fails): shifts.csv, master_curve.csv,
// shift_law_curve.csv and summary.json (schema shearrev.mastercurve.v1), their layout in
// lib/results/master_curve.hpp.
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
#include "flow/collapse.hpp"
#include "flow/flow_table.hpp"
#include "flow/master_curve.hpp"
#include "results/flow_options.hpp"
#include "results/master_curve.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

struct MasterCurveCommandOptions {
  std::vector<std::string> inputs;
  std::string x, y, y2;
  bool vertical = false;
  bool no_horizontal = false;
  bool drop_nonpositive =
      false;            ///< accepted for old scripts; leaving such points out is the default
  bool strict = false;  ///< non-positive or non-finite points are an error
  BlockTemperatures temperatures;
  bool physics = false;
  std::optional<double> eta0_Pa_s;         ///< [Pa s], > 0
  std::optional<double> eta0_stderr_Pa_s;  ///< [Pa s], >= 0; with --eta0 only
  std::string solvent;                     ///< eta0 summary.json
  double torque_resolution_N_m = 1e-7;     ///< [N m], >= 0
  flow::FlowChannelNames channels;
  double tref_C = 0.0;  ///< [degC]
  std::string out;
};

int run_mastercurve(const MasterCurveCommandOptions& o) {
  if (!o.physics && (o.x.empty() || o.y.empty())) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "mastercurve: --x and --y are required (or --physics)"));
  }
  if (o.physics && (!o.x.empty() || !o.y.empty() || !o.y2.empty())) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "mastercurve --physics uses stress and eta_r; --x, --y and "
                                   "--y2 apply to free shifting only"));
  }
  if (o.physics && !o.eta0_Pa_s && o.solvent.empty()) {
    return report_error(
        make_error(ErrorCode::kInvalidArgument,
                   "mastercurve --physics: give the solvent viscosity: --eta0 PA_S or --solvent "
                   "SUMMARY.json"));
  }
  if (auto s = check_eta0_options(o.eta0_Pa_s, o.eta0_stderr_Pa_s); !s) {
    return report_error(s.error());
  }
  const bool fit_shifts = o.vertical || !o.no_horizontal;
  if (!o.physics && !fit_shifts) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "mastercurve: --no-horizontal without --vertical fits no "
                                   "shift at all"));
  }
  flow::MasterCurveOptions options{
      .horizontal = !o.no_horizontal, .vertical = o.vertical, .reference_temperature_C = o.tref_C};
  if (fit_shifts) {
    if (auto s = options.validate(); !s) return report_error(s.error());
  }
  const flow::FlagOptions flag_options{.torque_resolution_N_m = o.torque_resolution_N_m};
  if (auto s = flag_options.validate(); !s) return report_error(s.error());
  if (auto s = check_output_directory(o.out); !s) return report_error(s.error());

  results::MasterCurveRun run;
  results::MasterCurveSummary& summary = run.summary;
  std::vector<std::string>& warnings = summary.warnings;
  std::vector<std::vector<results::LeftOutPoints>> left_out;  // per state
  std::vector<results::StateEta0> eta0s;                      // physics mode, per state
  json inputs;
  if (!o.physics) {
    auto free = read_channel_states(o.inputs, {o.x, o.y, o.y2}, o.strict, o.temperatures);
    if (!free) return report_error(free.error());
    run.states = std::move(free->states);
    left_out = std::move(free->left_out);
    inputs = std::move(free->inputs);
    warnings = std::move(free->warnings);
  } else {
    auto model = read_solvent_option(o.solvent);
    if (!model) return report_error(model.error());
    const SolventViscosity solvent{o.eta0_Pa_s, o.eta0_stderr_Pa_s, *model ? &**model : nullptr,
                                   o.solvent};
    auto read = read_flow_inputs(o.inputs, o.channels, o.temperatures);
    if (!read) return report_error(read.error());
    if (!read->rates.empty()) {
      return report_error(make_error(ErrorCode::kInvalidArgument,
                                     "{}: reversal rates.csv inputs are not supported by "
                                     "mastercurve --physics; use flow-curve files",
                                     read->rates.front().path));
    }
    inputs = read->provenance;
    warnings = read->warnings;
    for (const auto& c : flow::merge_same_temperature(read->curves, 0.5)) {
      auto rel = relative_state(c, flag_options, o.strict, solvent, true, warnings);
      if (!rel) return report_error(rel.error());
      for (auto& entry : rel->non_positive) entry.block = c.label;
      left_out.push_back(std::move(rel->non_positive));
      eta0s.push_back(
          {rel->curve.eta0_Pa_s, rel->curve.eta0_relative_stderr, rel->uncertainty.method});
      flow::ShiftState s = flow::shift_state(rel->curve);
      s.temperature_C = rel->temperature_C;
      if (s.x.size() < 2) {
        return report_error(make_error(ErrorCode::kInvalidArgument,
                                       "{}: {} usable points of {} after flagging; a master "
                                       "curve needs at least 2 per state",
                                       c.label, s.x.size(), c.points.size()));
      }
      run.states.push_back(std::move(s));
      run.relative.push_back(std::move(rel->curve));
    }
  }
  const auto& states = run.states;
  if (states.size() < 2) {
    return report_error(make_error(
        ErrorCode::kInvalidArgument,
        "mastercurve: {} state(s) found ({}); a master curve needs at least 2 temperatures",
        states.size(), states.empty() ? std::string("none") : states.front().label));
  }
  for (const auto& s : states) {
    if (s.x.size() < 2) {
      return report_error(make_error(ErrorCode::kInvalidArgument,
                                     "{}: {} usable points; a master curve needs at least 2 per "
                                     "state",
                                     s.label, s.x.size()));
    }
  }

  std::optional<flow::MasterCurveResult> result;
  if (fit_shifts) {
    auto r = flow::build_master_curve(states, options);
    if (!r) return report_error(r.error());
    result = std::move(*r);
    std::vector<std::string> so_far = std::move(warnings);
    summary = results::MasterCurveSummary::of(*result, o.tref_C);
    so_far.insert(so_far.end(), summary.warnings.begin(), summary.warnings.end());
    warnings = std::move(so_far);
  } else {  // the physics-driven curve alone: no shifts (zeros), no laws
    summary.wlf.note = summary.arrhenius.note = "no shifts fitted";
    for (const auto& s : states) {
      summary.states.push_back(
          {.shift = {.label = s.label, .temperature_C = s.temperature_C, .n_points = s.x.size()}});
    }
  }
  if (o.physics) {
    auto p = flow::collapse_relative_viscosity(run.relative);
    if (!p) return report_error(p.error());
    summary.physics_quality = p->quality;
    summary.physics_log10_noise = p->log10_noise;
    for (const auto& w : p->warnings) warnings.push_back(w);
  }
  summary.physics = o.physics;
  summary.tref_C = summary.wlf.T_ref_C = summary.arrhenius.T_ref_C = o.tref_C;
  summary.x = o.x, summary.y = o.y, summary.y2 = o.y2;
  for (std::size_t k = 0; k < summary.states.size(); ++k) {
    results::MasterCurveState& st = summary.states[k];
    const flow::StateShift& x = st.shift;
    if (!std::isfinite(x.log10_aT) || !std::isfinite(x.log10_aT_stderr) ||
        !std::isfinite(x.log10_bT) || !std::isfinite(x.log10_bT_stderr)) {
      warnings.push_back(
          fmt::format("{}: a shift or its stderr is not finite; left empty", x.label));
    }
    if (k < left_out.size()) st.left_out = left_out[k];
    if (k < eta0s.size()) st.eta0 = eta0s[k];
  }
  const results::MasterCurveRunOptions run_options{
      .mode = o.physics ? "physics" : "free",
      .x = o.x,
      .y = o.y,
      .y2 = o.y2.empty() ? std::nullopt : std::optional<std::string>(o.y2),
      .vertical = o.vertical,
      .horizontal = !o.no_horizontal,
      .drop_nonpositive = o.drop_nonpositive,
      .strict = o.strict,
      .nonpositive_points = o.strict ? "error" : "left out (listed in states[].left_out)",
      .temperatures = o.temperatures.in_block_order,
      .block_temperatures = o.temperatures.by_name,
      .tref_C = o.tref_C,
      .eta0_Pa_s = o.eta0_Pa_s,
      .eta0_stderr_Pa_s = o.eta0_stderr_Pa_s,
      .solvent = o.solvent.empty() ? std::nullopt : std::optional<std::string>(o.solvent),
      .torque_resolution_N_m = o.torque_resolution_N_m,
      .max_abs_log10_shift = options.max_abs_log10_shift,
      .min_overlap_points = options.min_overlap_points,
      .knots_per_decade = options.knots_per_decade,
      .smoothing = options.smoothing,
      .merge_tolerance_K = 0.5};
  summary.provenance = results::flow_provenance(inputs, results::options_json(run_options));
  for (const auto& w : warnings) report_warning(w);
  if (result) fmt::print("{}", result->brief_report());
  if (const auto& q = summary.physics_quality) {
    fmt::print("physics-driven collapse S = {}\n",
               q->S ? fmt::format("{:.4g}", *q->S) : "undefined (" + q->note + ")");
  }
  if (auto s = results::write_master_curve(o.out, run); !s) return report_error(s.error());
  fmt::print("wrote {}\n", (fs::path(o.out) / "summary.json").string());
  return 0;
}
}  // namespace

Command setup_mastercurve(CLI::App& app) {
  auto options = std::make_shared<MasterCurveCommandOptions>();
  CLI::App* sub =
      app.add_subcommand("mastercurve", "Shift states onto one master curve (log10 aT, bT)");
  sub->add_option("inputs", options->inputs, "Files; every block is a state")->required();
  sub->add_option("--x", options->x, "x channel name (free shifting; `X` for a wide X,Y table)");
  sub->add_option("--y", options->y, "y channel name (free shifting; `Y` for a wide X,Y table)");
  sub->add_option("--y2", options->y2, "Second y channel fitted with the same shifts");
  sub->add_flag("--vertical", options->vertical, "Also fit vertical shifts log10 bT");
  sub->add_flag("--no-horizontal", options->no_horizontal, "No horizontal shifts");
  sub->add_flag("--drop-nonpositive", options->drop_nonpositive,
                "Leave out points with x or y <= 0 (with a warning); the default now, accepted "
                "for old scripts");
  sub->add_flag("--strict", options->strict,
                "Points with a value <= 0 or not finite are an error (default: left out, with "
                "one warning per state naming the count and channel)");
  add_block_temperature_options(sub, options->temperatures);
  sub->add_flag("--physics", options->physics,
                "Physics-driven master curve eta_r = eta/eta0(T) vs stress");
  auto* eta0 = sub->add_option("--eta0", options->eta0_Pa_s, "--physics: eta0 [Pa s]");
  auto* solvent = sub->add_option("--solvent", options->solvent,
                                  "--physics: eta0(T) model, a `shearrev eta0` summary.json");
  eta0->excludes(solvent);
  sub->add_option("--eta0-stderr", options->eta0_stderr_Pa_s,
                  "--physics: standard error of --eta0 [Pa s], propagated into eta_r_stderr")
      ->needs(eta0);
  sub->add_option("--torque-resolution", options->torque_resolution_N_m,
                  "--physics: flag |torque| below this [N m] (default 1e-7)");
  sub->add_option("--stress", options->channels.stress, "--physics: stress channel");
  sub->add_option("--rate", options->channels.shear_rate, "--physics: shear-rate channel");
  sub->add_option("--viscosity", options->channels.viscosity, "--physics: viscosity channel");
  sub->add_option("--tref", options->tref_C, "Reference temperature [degC]")->required();
  sub->add_option("--out", options->out,
                  "Output directory (shifts.csv, master_curve.csv, summary.json)")
      ->required();
  return {sub, [options] { return run_mastercurve(*options); }};
}

}  // namespace shearrev::app
