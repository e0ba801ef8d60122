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
// Physics-driven (--physics; physics.md section 4.1): flow curves (stress, rate, viscosity found
// by name) become eta_r = eta / eta0(T) against stress, eta0 a constant (--eta0) or the model of
// a `shearrev eta0` summary.json (--solvent); flagged points (below torque resolution, negative,
// not finite) are kept in master_curve.csv but left out of the collapse. The collapse S of the
// unshifted eta_r(sigma) says how well eta0(T) alone superposes the states; the free shifts of
// log eta_r vs log sigma are fitted as well (bT measures eta0_true/eta0_assumed; aT in stress
// tests stress- against rate-controlled onset). With --no-horizontal and no --vertical no
// shifts are fitted and shifts.csv holds zeros.
//
// Outputs (nothing is written when anything fails):
//   DIR/shifts.csv        temperature_C,log10_aT,log10_aT_stderr,log10_bT,log10_bT_stderr
//                         one row per state in input order; stderr 0 at the reference
//   DIR/master_curve.csv  the data, shifted; one row per point:
//                           free:    temperature_C,x,y,y2,x_reduced,y_reduced,y2_reduced
//                                    (y2 columns empty without --y2; units as in the file)
//                           physics: temperature_C,stress_Pa,eta_r,eta_r_stderr,
//                                    stress_reduced_Pa,eta_r_reduced,flags
//                                    (flags: FlowPointFlag bits, 0 = used; reduced columns
//                                    empty for flagged points)
//   DIR/shift_law_curve.csv temperature_C,log10_aT_wlf,log10_aT_arrhenius: the fitted laws on
//                         101 evenly spaced temperatures over the measured range (empty cell
//                         where a law is undefined or was not fitted)
//   DIR/summary.json      schema shearrev.mastercurve.v1: tref_C, convention, mode, channels,
//                         wlf {C1, C1_stderr, C2_K, C2_K_stderr, T_ref_C, rms_residual, note},
//                         arrhenius {Ea_over_R_K, Ea_over_R_K_stderr, ...}, collapse {metric,
//                         before, after[, physics]}, reference {anchor_state, method}, states,
//                         fit, warnings, provenance (inputs with sha256, options, version).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "apps/shearrev/flow_inputs.hpp"
#include "core/sha256.hpp"
#include "flow/collapse.hpp"
#include "flow/flow_table.hpp"
#include "flow/master_curve.hpp"
#include "io/readers.hpp"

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

json quality_json(const flow::CollapseQuality& q) {
  return {{"S", q.S ? json_number(*q.S) : json(nullptr)},
          {"n_points_compared", q.n_points_compared},
          {"n_curves_compared", q.n_curves_compared},
          {"note", q.note}};
}

/// States of the free mode: channels by name from every block.
struct FreeStates {
  std::vector<flow::ShiftState> states;
  std::vector<json> left_out;  ///< per state: [{block, channel, condition, n_points, points}]
  json inputs = json::array();
  std::vector<std::string> warnings;
};

Expected<FreeStates> read_free_states(const MasterCurveCommandOptions& o) {
  FreeStates out;
  std::vector<Dataset> datasets;
  for (const auto& path : o.inputs) {
    SHEARREV_ASSIGN_OR_RETURN(Dataset data, io::read_any(path));
    datasets.push_back(std::move(data));
  }
  {
    std::vector<Dataset*> pointers;
    for (auto& d : datasets) pointers.push_back(&d);
    SHEARREV_RETURN_IF_ERROR(assign_block_temperatures(pointers, o.temperatures));
  }
  for (std::size_t file = 0; file < o.inputs.size(); ++file) {
    const std::string& path = o.inputs[file];
    const Dataset& data = datasets[file];
    std::size_t used_blocks = 0;
    std::optional<Error> first_missing;
    for (const auto& b : data.blocks) {
      std::vector<const Channel*> cs;
      bool missing = false;
      for (const std::string* name : {&o.x, &o.y, &o.y2}) {
        if (name->empty()) {
          cs.push_back(nullptr);
          continue;
        }
        auto c = require_channel(b, *name, path);
        if (!c) {
          if (!first_missing) first_missing = c.error();
          missing = true;
          break;
        }
        cs.push_back(*c);
      }
      if (missing) {
        out.warnings.push_back(
            fmt::format("{}: block '{}' lacks a chosen channel; skipped", path, b.name));
        continue;
      }
      const auto t = flow::block_temperature_C(data, b, out.warnings);
      if (!t) {
        out.warnings.push_back(
            fmt::format("{}: block '{}' has no temperature; skipped", path, b.name));
        continue;
      }
      ++used_blocks;
      const Channel& cx = *cs[0];
      const Channel& cy = *cs[1];
      const Channel* cy2 = cs[2];
      if (cy.samples.size() != cx.samples.size() ||
          (cy2 && cy2->samples.size() != cx.samples.size())) {
        return make_error(ErrorCode::kParse,
                          "{}: block '{}': channels '{}' ({} samples) and '{}' ({}) differ in "
                          "length",
                          path, b.name, cx.name, cx.samples.size(), cy.name, cy.samples.size());
      }
      flow::ShiftState s;
      s.label = fmt::format("{}: {}", path, b.name);
      s.temperature_C = *t;
      std::size_t dropped = 0;
      const Channel* chans[3] = {&cx, &cy, cy2};
      std::vector<std::size_t> bad[3];  // per channel: the points with a value <= 0 or NaN
      for (std::size_t i = 0; i < cx.samples.size(); ++i) {
        const double vals[3] = {cx.samples[i], cy.samples[i], cy2 ? cy2->samples[i] : 1.0};
        bool ok = true;
        for (int k = 0; k < 3; ++k) {
          if (chans[k] == nullptr || (std::isfinite(vals[k]) && vals[k] > 0.0)) continue;
          if (o.strict) {
            return make_error(ErrorCode::kInvalidArgument,
                              "{}: block '{}': channel '{}' sample {} is {}; a log-log master "
                              "curve needs finite values > 0 (--strict makes such points an "
                              "error; without it they are left out with a warning)",
                              path, b.name, chans[k]->name, i, vals[k]);
          }
          bad[k].push_back(i);
          ok = false;
        }
        if (!ok) {
          ++dropped;
          continue;
        }
        s.x.push_back(vals[0]);
        s.y.push_back(vals[1]);
        if (cy2) s.y2.push_back(vals[2]);
      }
      json left = json::array();
      if (dropped > 0) {
        std::vector<std::string> parts;
        for (int k = 0; k < 3; ++k) {
          if (bad[k].empty()) continue;
          parts.push_back(fmt::format("'{}' at {}", chans[k]->name, bad[k].size()));
          left.push_back({{"block", b.name},
                          {"channel", chans[k]->name},
                          {"condition", "<= 0 or not finite"},
                          {"n_points", bad[k].size()},
                          {"points", bad[k]}});
        }
        out.warnings.push_back(fmt::format(
            "{}: block '{}': {} of {} points left out of the log-log fit, a value <= 0 or not "
            "finite: {} (--strict makes this an error)",
            path, b.name, dropped, cx.samples.size(), fmt::join(parts, ", ")));
      }
      flow::ShiftState* into = nullptr;
      std::size_t into_index = 0;
      for (std::size_t k = 0; k < out.states.size(); ++k) {
        if (std::abs(out.states[k].temperature_C - *t) <= 0.5) {
          into = &out.states[k];
          into_index = k;
        }
      }
      if (into == nullptr) {
        out.states.push_back(std::move(s));
        out.left_out.push_back(std::move(left));
      } else {
        for (auto& entry : left) out.left_out[into_index].push_back(std::move(entry));
        into->label += " + " + s.label;
        into->x.insert(into->x.end(), s.x.begin(), s.x.end());
        into->y.insert(into->y.end(), s.y.begin(), s.y.end());
        into->y2.insert(into->y2.end(), s.y2.begin(), s.y2.end());
      }
    }
    if (used_blocks == 0) {
      if (first_missing) return *first_missing;
      return make_error(ErrorCode::kNotFound,
                        "{}: no block with a temperature (from a temperature channel, the "
                        "metadata, or the block name); expected at least one state",
                        path);
    }
    SHEARREV_ASSIGN_OR_RETURN(const std::string hash, sha256_file(path));
    out.inputs.push_back({{"path", path}, {"sha256", hash}, {"format", data.format}});
  }
  return out;
}

/// The fitted WLF and Arrhenius laws of log10 aT on 101 evenly spaced temperatures over the
/// measured range, for the report's figure lines; an empty cell where a law is undefined
/// (not fitted, or at/below the WLF pole). No rows when the states have no temperature range.
std::string shift_law_csv(const std::vector<flow::ShiftState>& states, const flow::WlfFit& wlf,
                          const flow::ArrheniusShiftFit& arrhenius) {
  std::string csv = "temperature_C,log10_aT_wlf,log10_aT_arrhenius\n";
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& s : states) {
    if (!std::isfinite(s.temperature_C)) continue;
    lo = std::min(lo, s.temperature_C);
    hi = std::max(hi, s.temperature_C);
  }
  if (!(lo <= hi)) return csv;
  constexpr int kRows = 101;
  for (int k = 0; k < kRows; ++k) {
    const double t = lo + (hi - lo) * k / (kRows - 1.0);
    csv += fmt::format("{},{},{}\n", csv_number(t), csv_number(wlf.log10_aT(t)),
                       csv_number(arrhenius.log10_aT(t)));
  }
  return csv;
}

/// The model eta0 [Pa s] at temperature T [degC].
using Eta0At = std::function<Expected<double>(double)>;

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

  std::vector<std::string> warnings;
  std::vector<flow::ShiftState> states;
  std::vector<json> left_out;                          // per state, for summary.json
  std::vector<flow::RelativeViscosityCurve> relative;  // physics mode, one per state
  std::vector<std::string> eta0_methods;               // physics mode: eta0 stderr source
  json inputs;
  if (!o.physics) {
    auto free = read_free_states(o);
    if (!free) return report_error(free.error());
    states = std::move(free->states);
    left_out = std::move(free->left_out);
    inputs = std::move(free->inputs);
    warnings = std::move(free->warnings);
  } else {
    Eta0At eta0_at = [&](double) -> Expected<double> { return *o.eta0_Pa_s; };
    std::optional<fit::Eta0Fit> solvent;
    if (!o.solvent.empty()) {
      auto s = load_solvent_model(o.solvent);
      if (!s) return report_error(s.error());
      solvent = std::move(*s);
      eta0_at = [&](double t) -> Expected<double> {
        auto e = solvent->eta0_at(t);
        if (!e) return e.error().with_context(o.solvent);
        return e;
      };
    }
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
      auto flagged = flow::flag_points(c, flag_options);
      if (!flagged) return report_error(flagged.error());
      if (o.strict) {
        if (auto s = strict_check(*flagged); !s) return report_error(s.error());
      }
      for (const auto& w : flagged->summary.warnings) warnings.push_back(w);
      json left = non_positive_json(flagged->curve);
      for (auto& entry : left) entry["block"] = c.label;
      left_out.push_back(std::move(left));
      auto t = flagged->curve.resolved_temperature_C();
      if (!t) return report_error(t.error());
      auto eta0 = eta0_at(*t);
      if (!eta0) return report_error(eta0.error().with_context(c.label));
      const Eta0Uncertainty uncertainty = eta0_uncertainty(
          solvent ? &*solvent : nullptr, o.eta0_Pa_s, o.eta0_stderr_Pa_s, *t, warnings);
      auto rel = flow::relative_viscosity(flagged->curve, *eta0, uncertainty.relative_stderr);
      if (!rel) return report_error(rel.error());
      eta0_methods.push_back(uncertainty.method);
      flow::ShiftState s;
      s.label = rel->label;
      s.temperature_C = *t;
      for (std::size_t i = 0; i < rel->size(); ++i) {
        if (!rel->usable(i)) continue;
        s.x.push_back(rel->stress_Pa[i]);
        s.y.push_back(rel->relative_viscosity[i]);
        const double se = rel->relative_viscosity_stderr[i] / rel->relative_viscosity[i];
        s.y_relative_stderr.push_back(std::isfinite(se) && se > 0.0 ? se : flow::kNaN);
      }
      if (s.x.size() < 2) {
        return report_error(make_error(ErrorCode::kInvalidArgument,
                                       "{}: {} usable points of {} after flagging; a master "
                                       "curve needs at least 2 per state",
                                       c.label, s.x.size(), c.points.size()));
      }
      states.push_back(std::move(s));
      relative.push_back(std::move(*rel));
    }
  }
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
    for (const auto& w : result->warnings) warnings.push_back(w);
  }
  std::optional<flow::PhysicsCollapse> physics;
  if (o.physics) {
    auto p = flow::collapse_relative_viscosity(relative);
    if (!p) return report_error(p.error());
    physics = std::move(*p);
    for (const auto& w : physics->warnings) warnings.push_back(w);
  }

  // Shifts per state (zeros when none were fitted: the physics-driven curve applies none).
  std::vector<flow::StateShift> shifts;
  if (result) {
    shifts = result->shifts;
  } else {
    for (const auto& s : states) {
      shifts.push_back(flow::StateShift{
          .label = s.label, .temperature_C = s.temperature_C, .n_points = s.x.size()});
    }
  }
  std::string shifts_csv = "temperature_C,log10_aT,log10_aT_stderr,log10_bT,log10_bT_stderr\n";
  json state_json = json::array();
  for (const auto& s : shifts) {
    if (!std::isfinite(s.log10_aT) || !std::isfinite(s.log10_aT_stderr) ||
        !std::isfinite(s.log10_bT) || !std::isfinite(s.log10_bT_stderr)) {
      warnings.push_back(
          fmt::format("{}: a shift or its stderr is not finite; left empty", s.label));
    }
    shifts_csv += fmt::format("{},{},{},{},{}\n", csv_number(s.temperature_C),
                              csv_number(s.log10_aT), csv_number(s.log10_aT_stderr),
                              csv_number(s.log10_bT), csv_number(s.log10_bT_stderr));
    json eta0_part = nullptr;
    const std::size_t k_state = state_json.size();
    if (k_state < relative.size()) {
      eta0_part = {{"eta0_Pa_s", json_number(relative[k_state].eta0_Pa_s)},
                   {"relative_stderr", json_number(relative[k_state].eta0_relative_stderr)},
                   {"method", eta0_methods[k_state]},
                   {"propagated_into",
                    "master_curve.csv eta_r_stderr, in quadrature with the point's own stderr "
                    "(the eta0 part alone where that is unknown); not into the shift fit"}};
    }
    state_json.push_back(
        {{"label", s.label},
         {"left_out", k_state < left_out.size() ? left_out[k_state] : json::array()},
         {"eta0_uncertainty", eta0_part},
         {"temperature_C", json_number(s.temperature_C)},
         {"log10_aT", json_number(s.log10_aT)},
         {"log10_aT_stderr", json_number(s.log10_aT_stderr)},
         {"log10_bT", json_number(s.log10_bT)},
         {"log10_bT_stderr", json_number(s.log10_bT_stderr)},
         {"n_points", s.n_points}});
  }

  std::string curve_csv;
  if (!o.physics) {
    curve_csv = "temperature_C,x,y,y2,x_reduced,y_reduced,y2_reduced\n";
    for (std::size_t k = 0; k < states.size(); ++k) {
      const auto& s = states[k];
      const double a = std::pow(10.0, shifts[k].log10_aT);
      const double b = std::pow(10.0, shifts[k].log10_bT);
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        const bool has2 = i < s.y2.size();
        curve_csv +=
            fmt::format("{},{},{},{},{},{},{}\n", csv_number(s.temperature_C), csv_number(s.x[i]),
                        csv_number(s.y[i]), has2 ? csv_number(s.y2[i]) : "", csv_number(a * s.x[i]),
                        csv_number(s.y[i] / b), has2 ? csv_number(s.y2[i] / b) : "");
      }
    }
  } else {
    curve_csv =
        "temperature_C,stress_Pa,eta_r,eta_r_stderr,stress_reduced_Pa,eta_r_reduced,flags\n";
    for (std::size_t k = 0; k < relative.size(); ++k) {
      const auto& r = relative[k];
      const double a = std::pow(10.0, shifts[k].log10_aT);
      const double b = std::pow(10.0, shifts[k].log10_bT);
      for (std::size_t i = 0; i < r.size(); ++i) {
        const bool used = r.usable(i);
        curve_csv += fmt::format("{},{},{},{},{},{},{}\n", csv_number(states[k].temperature_C),
                                 csv_number(r.stress_Pa[i]), csv_number(r.relative_viscosity[i]),
                                 csv_number(r.stderr_with_eta0(i)),
                                 used ? csv_number(a * r.stress_Pa[i]) : "",
                                 used ? csv_number(r.relative_viscosity[i] / b) : "", r.flags[i]);
      }
    }
  }

  const flow::WlfFit wlf = result ? result->wlf : flow::WlfFit{.note = "no shifts fitted"};
  const flow::ArrheniusShiftFit arr =
      result ? result->arrhenius : flow::ArrheniusShiftFit{.note = "no shifts fitted"};
  auto valid_or_null = [](bool valid, double v) { return valid ? json_number(v) : json(nullptr); };
  json collapse = {{"metric", "Houdayer-Hartmann reduced chi^2 S (~1: collapse within noise)"}};
  json before = json::array(), after = json::array();
  if (result) {
    for (const auto& q : result->quality_before) before.push_back(quality_json(q));
    for (const auto& q : result->quality_after) after.push_back(quality_json(q));
  }
  collapse["before"] = before;
  collapse["after"] = after;
  if (physics) {
    collapse["physics"] = quality_json(physics->quality);
    collapse["physics"]["log10_noise"] = json_number(physics->log10_noise);
  }
  std::string reference_method = "no shifts fitted";
  if (result) {
    const auto& anchor = result->shifts[result->anchor_state];
    reference_method =
        anchor.temperature_C == o.tref_C
            ? fmt::format("T_ref {} C is the measured state '{}'", o.tref_C, anchor.label)
            : fmt::format(
                  "T_ref {} C is not a measured state (it lies between states, or the nearest "
                  "state's mean temperature differs): fit anchored at the nearest state '{}' "
                  "({:.4g} C), its shift at T_ref from a weighted line of log10 aT vs 1/T "
                  "(log10 bT vs T) through all states, subtracted from every shift",
                  o.tref_C, anchor.label, anchor.temperature_C);
  }
  const json options_json = {
      {"mode", o.physics ? "physics" : "free"},
      {"x", o.x},
      {"y", o.y},
      {"y2", o.y2.empty() ? json(nullptr) : json(o.y2)},
      {"vertical", o.vertical},
      {"horizontal", !o.no_horizontal},
      {"drop_nonpositive", o.drop_nonpositive},
      {"strict", o.strict},
      {"nonpositive_points", o.strict ? "error" : "left out (listed in states[].left_out)"},
      {"temperatures", o.temperatures.in_block_order},
      {"block_temperatures", o.temperatures.by_name},
      {"tref_C", o.tref_C},
      {"eta0_Pa_s", o.eta0_Pa_s ? json(*o.eta0_Pa_s) : json(nullptr)},
      {"eta0_stderr_Pa_s", o.eta0_stderr_Pa_s ? json(*o.eta0_stderr_Pa_s) : json(nullptr)},
      {"solvent", o.solvent.empty() ? json(nullptr) : json(o.solvent)},
      {"torque_resolution_N_m", o.torque_resolution_N_m},
      {"max_abs_log10_shift", options.max_abs_log10_shift},
      {"min_overlap_points", options.min_overlap_points},
      {"knots_per_decade", options.knots_per_decade},
      {"smoothing", options.smoothing},
      {"merge_tolerance_K", 0.5}};
  json summary = {
      {"schema", "shearrev.mastercurve.v1"},
      {"mode", o.physics ? "physics" : "free"},
      {"tref_C", o.tref_C},
      {"convention", "x_reduced = aT * x, y_reduced = y / bT; log10; aT = bT = 1 at T_ref"},
      {"channels",
       o.physics ? json{{"x", "stress [Pa]"}, {"y", "eta_r = eta / eta0(T) [-]"}}
                 : json{{"x", o.x}, {"y", o.y}, {"y2", o.y2.empty() ? json(nullptr) : json(o.y2)}}},
      {"wlf",
       {{"C1", valid_or_null(wlf.valid, wlf.C1)},
        {"C1_stderr", valid_or_null(wlf.valid, wlf.C1_stderr)},
        {"C2_K", valid_or_null(wlf.valid, wlf.C2_K)},
        {"C2_K_stderr", valid_or_null(wlf.valid, wlf.C2_K_stderr)},
        {"T_ref_C", o.tref_C},
        {"rms_residual", valid_or_null(wlf.valid, wlf.rms_residual)},
        {"note", wlf.note}}},
      {"arrhenius",
       {{"Ea_over_R_K", valid_or_null(arr.valid, arr.Ea_over_R_K)},
        {"Ea_over_R_K_stderr", valid_or_null(arr.valid, arr.Ea_over_R_K_stderr)},
        {"T_ref_C", o.tref_C},
        {"rms_residual", valid_or_null(arr.valid, arr.rms_residual)},
        {"note", arr.note}}},
      {"collapse", collapse},
      {"reference",
       {{"anchor_state", result ? json(result->anchor_state) : json(nullptr)},
        {"method", reference_method}}},
      {"states", state_json},
      {"fit", result ? json{{"reduced_chi2", json_number(result->reduced_chi2)},
                            {"iterations", result->iterations},
                            {"converged", result->converged},
                            {"log10_noise", json_number(result->log10_noise)}}
                     : json(nullptr)},
      {"warnings", warnings},
      {"provenance", provenance_json(inputs, options_json)}};
  for (const auto& w : warnings) report_warning(w);
  if (result) fmt::print("{}", result->brief_report());
  if (physics) {
    fmt::print("physics-driven collapse S = {}\n",
               physics->quality.S ? fmt::format("{:.4g}", *physics->quality.S)
                                  : "undefined (" + physics->quality.note + ")");
  }
  if (auto s = write_outputs(o.out, {{"shifts.csv", shifts_csv},
                                     {"master_curve.csv", curve_csv},
                                     {"shift_law_curve.csv", shift_law_csv(states, wlf, arr)},
                                     {"summary.json", summary.dump(2) + "\n"}});
      !s) {
    return report_error(s.error());
  }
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
