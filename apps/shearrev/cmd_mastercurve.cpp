// shearrev mastercurve FILE... --x NAME --y NAME [--y2 NAME] [--vertical] [--no-horizontal]
//                      --tref C --out DIR
// Free-shifting master curve of the states in the inputs (every block of every file is a state;
// states within 0.5 K are merged): log10 aT (x_reduced = aT x) and optionally log10 bT
// (y_reduced = y / bT), with standard errors, the Houdayer-Hartmann collapse metric S before
// and after, and WLF and Arrhenius fits of the shifts (lib/flow/master_curve.hpp).
// Writes DIR/shifts.csv (temperature_C,log10_aT,log10_aT_stderr,log10_bT,log10_bT_stderr) and
// DIR/summary.json. Everything is computed before anything is written.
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
  double tref_C = 0.0;
  std::string out;
};

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json quality_json(const flow::CollapseQuality& q) {
  return {{"S", q.S ? number(*q.S) : json(nullptr)},
          {"n_points_compared", q.n_points_compared},
          {"note", q.note}};
}

int run_mastercurve(const MasterCurveCommandOptions& o) {
  std::vector<flow::ShiftState> states;
  json inputs = json::array();
  for (const auto& path : o.inputs) {
    auto data = io::read_any(path);
    if (!data) return report_error(data.error());
    std::vector<std::string> warnings;
    for (const auto& b : data->blocks) {
      auto cx = require_channel(b, o.x, path);
      if (!cx) return report_error(cx.error());
      auto cy = require_channel(b, o.y, path);
      if (!cy) return report_error(cy.error());
      const Channel* cy2 = nullptr;
      if (!o.y2.empty()) {
        auto c = require_channel(b, o.y2, path);
        if (!c) return report_error(c.error());
        cy2 = *c;
      }
      auto t = flow::block_temperature_C(*data, b, warnings);
      if (!t) {
        report_warning(fmt::format("{}: block '{}' has no temperature; skipped", path, b.name));
        continue;
      }
      flow::ShiftState s;
      s.label = b.name;
      s.temperature_C = *t;
      // Merge with a state at the same temperature (within 0.5 K).
      flow::ShiftState* into = nullptr;
      for (auto& existing : states) {
        if (std::abs(existing.temperature_C - *t) <= 0.5) into = &existing;
      }
      if (!into) {
        states.push_back(s);
        into = &states.back();
      } else {
        into->label += " + " + b.name;
      }
      into->x.insert(into->x.end(), (*cx)->samples.begin(), (*cx)->samples.end());
      into->y.insert(into->y.end(), (*cy)->samples.begin(), (*cy)->samples.end());
      if (cy2) into->y2.insert(into->y2.end(), cy2->samples.begin(), cy2->samples.end());
    }
    for (const auto& w : warnings) report_warning(w);
    auto hash = sha256_file(path);
    inputs.push_back({{"path", path}, {"sha256", hash ? *hash : ""}});
  }
  if (states.empty()) {
    return report_error(make_error(ErrorCode::kNotFound,
                                   "mastercurve: no state with a temperature in {} files",
                                   o.inputs.size()));
  }
  const flow::MasterCurveOptions options{
      .horizontal = !o.no_horizontal, .vertical = o.vertical, .reference_temperature_C = o.tref_C};
  auto result = flow::build_master_curve(states, options);
  if (!result) return report_error(result.error());
  for (const auto& w : result->warnings) report_warning(w);
  std::string csv = "temperature_C,log10_aT,log10_aT_stderr,log10_bT,log10_bT_stderr\n";
  json shifts = json::array();
  for (const auto& s : result->shifts) {
    csv += fmt::format("{:.10g},{:.10g},{:.10g},{:.10g},{:.10g}\n", s.temperature_C, s.log10_aT,
                       s.log10_aT_stderr, s.log10_bT, s.log10_bT_stderr);
    shifts.push_back(
        {{"label", s.label}, {"temperature_C", number(s.temperature_C)}, {"n_points", s.n_points}});
  }
  json before = json::array(), after = json::array();
  for (const auto& q : result->quality_before) before.push_back(quality_json(q));
  for (const auto& q : result->quality_after) after.push_back(quality_json(q));
  const auto& w = result->wlf;
  const auto& a = result->arrhenius;
  json summary = {
      {"schema", "shearrev.mastercurve.v1"},
      {"tool_version", kVersion},
      {"inputs", inputs},
      {"tref_C", o.tref_C},
      {"convention", "x_reduced = aT * x, y_reduced = y / bT, log10"},
      {"channels", {{"x", o.x}, {"y", o.y}, {"y2", o.y2.empty() ? json(nullptr) : json(o.y2)}}},
      {"wlf", w.valid ? json{{"C1", w.C1},
                             {"C1_stderr", w.C1_stderr},
                             {"C2_K", w.C2_K},
                             {"C2_K_stderr", w.C2_K_stderr},
                             {"note", w.note}}
                      : json{{"C1", nullptr},
                             {"C1_stderr", nullptr},
                             {"C2_K", nullptr},
                             {"C2_K_stderr", nullptr},
                             {"note", w.note}}},
      {"arrhenius",
       a.valid ? json{{"Ea_over_R_K", a.Ea_over_R_K},
                      {"Ea_over_R_K_stderr", a.Ea_over_R_K_stderr},
                      {"note", a.note}}
               : json{{"Ea_over_R_K", nullptr}, {"Ea_over_R_K_stderr", nullptr}, {"note", a.note}}},
      {"collapse", {{"metric", "Houdayer-Hartmann S"}, {"before", before}, {"after", after}}},
      {"states", shifts},
      {"fit",
       {{"reduced_chi2", number(result->reduced_chi2)},
        {"iterations", result->iterations},
        {"converged", result->converged},
        {"log10_noise", number(result->log10_noise)}}},
      {"options",
       {{"vertical", o.vertical},
        {"horizontal", !o.no_horizontal},
        {"max_abs_log10_shift", options.max_abs_log10_shift},
        {"min_overlap_points", options.min_overlap_points},
        {"knots_per_decade", options.knots_per_decade}}},
      {"warnings", result->warnings}};
  fmt::print("{}", result->brief_report());
  if (auto s = ensure_writable_directory(o.out); !s) return report_error(s.error());
  if (auto s = write_file_atomic(fs::path(o.out) / "shifts.csv", csv); !s)
    return report_error(s.error());
  if (auto s = write_file_atomic(fs::path(o.out) / "summary.json", summary.dump(2) + "\n"); !s) {
    return report_error(s.error());
  }
  return 0;
}
}  // namespace

Command setup_mastercurve(CLI::App& app) {
  auto options = std::make_shared<MasterCurveCommandOptions>();
  CLI::App* sub =
      app.add_subcommand("mastercurve", "Shift states onto one master curve (log10 aT, bT)");
  sub->add_option("inputs", options->inputs, "Files; every block is a state")->required();
  sub->add_option("--x", options->x, "x channel name")->required();
  sub->add_option("--y", options->y, "y channel name")->required();
  sub->add_option("--y2", options->y2, "Second y channel fitted with the same shifts");
  sub->add_flag("--vertical", options->vertical, "Also fit vertical shifts log10 bT");
  sub->add_flag("--no-horizontal", options->no_horizontal, "No horizontal shifts (vertical only)");
  sub->add_option("--tref", options->tref_C, "Reference temperature [degC]")->required();
  sub->add_option("--out", options->out, "Output directory (shifts.csv, summary.json)")->required();
  return {sub, [options] { return run_mastercurve(*options); }};
}

}  // namespace shearrev::app
