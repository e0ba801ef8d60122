// shearrev compare EXP_DIR SIM_DIR --out DIR [--radius-m A] [--critical-load-N F]
//                  [--match-tolerance FACTOR]
//
// The same shear-reversal read-off on an experiment and a simulation, side by side.
//   EXP_DIR  a `shearrev reversal` output: EXP_DIR/rates.csv and, per row, EXP_DIR/<stem>/
//            summary.json (schema shearrev.reversal.v1) and eta_rev.csv.
//   SIM_DIR  one `shearrev simulate` output (summary.json + virtual_daq.csv), or a
//            `shearrev sweep` output (sweep.json; every ok/skipped run under runs/).
// Each simulated run's virtual_daq.csv is read by io::read_any and read off exactly as the
// simulator reads its own trace (lib/reversal/simulated_trace: the built-in direct profile,
// then the read-off), with the experiment's ReversalOptions for everything that defines the
// windows (summary.json provenance.options: windows, fractions, grid, leg detection). What
// belongs to the instrument is the simulation's: its eta0 and rate, no transducer-lag mask, no
// offset removal, the read-off's default local-rate widths.
//
// Stress scale: sigma = sigma0 sigma_reduced with sigma0 = F_CL / a^2 when --critical-load-N is
// given (a = --radius-m, else the simulation's virtual_daq radius_m), else fitted by
// lib/fit/simulation_match (the experiment's eta_inf against its stress eta_inf eta0 gammadot,
// onto the simulated eta_inf against stress_reduced; needs >= 3 simulated rates).
// Matching: each experimental rate is paired with the simulated run nearest in reduced stress
// (ln distance), if within a factor --match-tolerance (default 1.5); others are reported as
// unmatched in the warnings.
//
// Writes, only after everything succeeded, each atomically:
//   DIR/comparison.json  schema shearrev.comparison.v1 (see the brief in the README section)
//   DIR/comparison.csv   one row per matched rate
//   DIR/eta_rev_experiment.csv, DIR/eta_rev_simulation.csv  strain,rate_sign,eta_rev,
//            eta_rev_stderr (relative viscosity) for every matched rate, one after another,
//            with a fifth column shear_rate_1_per_s naming the (experimental) rate of the row.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "apps/shearrev/reversal_pipeline.hpp"
#include "core/atomic_file.hpp"
#include "core/version.hpp"
#include "fit/simulation_match.hpp"
#include "flow/flow_curve.hpp"
#include "io/readers.hpp"
#include "results/comparison.hpp"
#include "results/eta_rev_curve.hpp"
#include "results/rates_table.hpp"
#include "results/reversal_run.hpp"
#include "results/simulation_run.hpp"
#include "results/sweep.hpp"
#include "reversal/analysis.hpp"
#include "reversal/simulated_trace.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

struct CompareCommandOptions {
  std::string exp_dir;
  std::string sim_dir;
  std::string out;
  std::optional<double> radius_m;         ///< particle radius a [m]
  std::optional<double> critical_load_N;  ///< F_CL [N]
  double match_tolerance = 1.5;           ///< max ratio of reduced stresses for a match, > 1
};

using Side = results::ReadoffPoint;

/// The input stems listed in rates.csv, in order (a file with several rates has one row per
/// rate, so a stem may repeat).
Expected<std::vector<std::string>> rates_stems(const fs::path& rates) {
  SHEARREV_ASSIGN_OR_RETURN(const flow::ReversalRatesTable table, results::read_rates_table(rates));
  std::vector<std::string> stems;
  for (const auto& row : table.rows) stems.push_back(fs::path(row.input).stem().string());
  if (stems.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "{}: no input rows", rates.string());
  }
  return stems;
}

struct Experiment {
  std::vector<Side> points;
  std::vector<std::string> inputs;
  reversal::ReversalOptions options;
  json options_json;
  double eta0_Pa_s = 0.0;
};

Expected<Experiment> load_experiment(const fs::path& dir) {
  const fs::path rates = dir / "rates.csv";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return make_error(ErrorCode::kNotFound, "{}: not a directory", dir.string());
  }
  if (!fs::exists(rates, ec)) {
    return make_error(ErrorCode::kNotFound,
                      "{}: not a `shearrev reversal` result: rates.csv missing", dir.string());
  }
  SHEARREV_ASSIGN_OR_RETURN(auto stems, rates_stems(rates));
  // A file with reversals at several rates has one rates.csv row per rate.
  stems.erase(std::unique(stems.begin(), stems.end()), stems.end());
  Experiment e;
  for (const auto& stem : stems) {
    const fs::path summary_path = dir / stem / "summary.json";
    if (!fs::exists(summary_path, ec)) {
      return make_error(ErrorCode::kNotFound,
                        "{}: missing (the reversal summary of '{}', listed "
                        "in rates.csv)",
                        summary_path.string(), stem);
    }
    SHEARREV_ASSIGN_OR_RETURN(const results::ReversalSummaryFile s,
                              results::read_reversal_summary(summary_path.string()));
    const fs::path curve_path = dir / stem / "eta_rev.csv";
    if (!fs::exists(curve_path, ec)) {
      return make_error(ErrorCode::kNotFound, "{}: eta_rev.csv missing", curve_path.string());
    }
    SHEARREV_ASSIGN_OR_RETURN(const std::vector<reversal::ReversalCurve> curve,
                              results::read_eta_rev_curve(curve_path));
    // One point per rate (summary.by_rate; the summary itself for a file from before by_rate).
    for (const reversal::ReversalSummary& sm : s.by_rate) {
      Side p = Side::of(sm, (dir / stem).string(), sm.shear_rate_1_per_s);
      p.stress_Pa = p.eta_inf * s.eta0_Pa_s * p.rate_1_per_s;
      if (!(std::isfinite(p.stress_Pa) && p.stress_Pa > 0.0)) {
        return make_error(ErrorCode::kInvalidArgument,
                          "{}: no usable read-off (eta_inf, eta0_Pa_s and shear_rate_1_per_s must "
                          "be > 0)",
                          summary_path.string());
      }
      p.curve = curve;
      if (e.points.empty()) {
        e.eta0_Pa_s = s.eta0_Pa_s;
        if (s.options_json) {
          e.options_json = *s.options_json;
          SHEARREV_ASSIGN_OR_RETURN(e.options, results::reversal_options_from_json(e.options_json));
        }
      }
      e.points.push_back(std::move(p));
    }
    e.inputs.insert(e.inputs.end(), s.inputs.begin(), s.inputs.end());
  }
  return e;
}

struct Simulation {
  std::vector<Side> points;
  std::vector<std::string> runs;
  double radius_m = 0.0;
};

Expected<Side> analyse_run(const fs::path& run_dir, const reversal::ReversalOptions& exp_options,
                           double& radius_m) {
  const fs::path daq = run_dir / "virtual_daq.csv";
  std::error_code ec;
  if (!fs::exists(daq, ec)) {
    return make_error(ErrorCode::kNotFound,
                      "{}: virtual_daq.csv missing (not a `shearrev simulate` output)",
                      run_dir.string());
  }
  SHEARREV_ASSIGN_OR_RETURN(const results::SimulationSummary s,
                            results::read_simulation_summary(run_dir / "summary.json"));
  const double eta0 = s.virtual_daq.eta0_Pa_s;
  const double rate_unit = s.virtual_daq.rate_unit_per_s;
  const double rate_reduced = s.shear_rate_reduced();
  radius_m = s.virtual_daq.radius_m;
  if (!(eta0 > 0.0 && rate_unit > 0.0 && rate_reduced > 0.0 && radius_m > 0.0)) {
    return make_error(ErrorCode::kParse,
                      "{}: virtual_daq (eta0_Pa_s, rate_unit_per_s, radius_m) and "
                      "provenance.options.shear_rate must be > 0",
                      (run_dir / "summary.json").string());
  }
  // The simulated side is read as the simulator reads its own trace (lib/reversal's
  // simulated_trace), with the experiment's windows, so both sides of the comparison mean the
  // same eta_H, eta_inf and eta_C.
  SHEARREV_ASSIGN_OR_RETURN(const Dataset trace, io::read_any(daq, ReadOptions{}));
  if (trace.blocks.empty()) {
    return make_error(ErrorCode::kParse, "{}: no data block", daq.string());
  }
  reversal::ReversalOptions windows = exp_options;
  windows.threads = 1;
  SHEARREV_ASSIGN_OR_RETURN(
      const reversal::ReversalResult result,
      reversal::read_off_simulated_trace(trace.blocks.front(), daq.string(), windows, eta0,
                                         rate_reduced * rate_unit));
  const auto& sm = result.summary;
  Side p = Side::of(sm, run_dir.string(), rate_reduced * rate_unit);
  p.stress_reduced = sm.eta_inf * rate_reduced / (6.0 * std::numbers::pi);
  p.curve = result.curves;
  if (!(std::isfinite(p.stress_reduced) && p.stress_reduced > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "{}: the read-off gave no usable eta_inf",
                      daq.string());
  }
  return p;
}

Expected<Simulation> load_simulation(const fs::path& dir,
                                     const reversal::ReversalOptions& exp_options) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return make_error(ErrorCode::kNotFound, "{}: not a directory", dir.string());
  }
  std::vector<fs::path> run_dirs;
  if (fs::exists(dir / "sweep.json", ec)) {
    SHEARREV_ASSIGN_OR_RETURN(const results::SweepSummary sweep, results::read_sweep(dir));
    for (const results::SweepRunRecord& r : sweep.runs) {
      if (r.finished()) run_dirs.push_back(dir / r.dir);
    }
    if (run_dirs.empty()) {
      return make_error(ErrorCode::kInvalidArgument, "{}: the sweep has no finished run",
                        (dir / "sweep.json").string());
    }
  } else {
    run_dirs.push_back(dir);
  }
  Simulation sim;
  for (const auto& rd : run_dirs) {
    double radius = 0.0;
    SHEARREV_ASSIGN_OR_RETURN(Side p, analyse_run(rd, exp_options, radius));
    sim.radius_m = radius;
    sim.runs.push_back(rd.string());
    sim.points.push_back(std::move(p));
  }
  return sim;
}

int run_compare(const CompareCommandOptions& o) {
  if (!(o.match_tolerance > 1.0) || (o.radius_m && !(*o.radius_m > 0.0)) ||
      (o.critical_load_N && !(*o.critical_load_N > 0.0))) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--match-tolerance must be > 1, --radius-m and "
                                   "--critical-load-N > 0"));
  }
  const fs::path out(o.out);
  if (Status s = check_output_directory(out); !s) return report_error(s.error());
  auto experiment = load_experiment(o.exp_dir);
  if (!experiment) return report_error(experiment.error());
  auto simulation = load_simulation(o.sim_dir, experiment->options);
  if (!simulation) return report_error(simulation.error());
  Experiment& e = *experiment;
  Simulation& sim = *simulation;
  std::sort(sim.points.begin(), sim.points.end(),
            [](const Side& a, const Side& b) { return a.stress_reduced < b.stress_reduced; });
  const double radius = o.radius_m ? *o.radius_m : sim.radius_m;
  results::Comparison comparison;
  results::StressScale& scale = comparison.stress_scale;
  scale.radius_m = radius;
  if (o.critical_load_N) {
    scale.sigma0_Pa = *o.critical_load_N / (radius * radius);
    scale.critical_load_N = *o.critical_load_N;
    scale.source = "given";
  } else {
    flow::RelativeViscosityCurve curve;
    curve.label = "experiment";
    curve.eta0_Pa_s = e.eta0_Pa_s;
    for (const auto& p : e.points) {
      curve.stress_Pa.push_back(p.stress_Pa);
      curve.relative_viscosity.push_back(p.eta_inf);
      curve.relative_viscosity_stderr.push_back(p.eta_inf_stderr);
      curve.flags.push_back(0);
    }
    fit::SimulatedFlowCurve sc;
    for (const auto& p : sim.points) {
      if (!sc.stress_reduced.empty() && !(p.stress_reduced > sc.stress_reduced.back())) continue;
      sc.stress_reduced.push_back(p.stress_reduced);
      sc.eta_r.push_back(p.eta_inf);
      sc.eta_r_stderr.push_back(std::isfinite(p.eta_inf_stderr) ? p.eta_inf_stderr : 0.0);
    }
    auto m = fit::match_simulation(curve, sc, {.radius_m = radius});
    if (!m) {
      return report_error(make_error(m.error().code,
                                     "{}: cannot fit the stress scale ({}); give --critical-load-N",
                                     o.sim_dir, m.error().message));
    }
    scale.sigma0_Pa = m->sigma0_Pa;
    scale.sigma0_Pa_stderr = m->sigma0_Pa_stderr;
    scale.critical_load_N =
        m->has_critical_load ? m->critical_load_N : std::numeric_limits<double>::quiet_NaN();
    scale.source = "fitted";
    for (const auto& w : m->warnings) comparison.warnings.push_back("sigma0 fit: " + w);
  }
  const double sigma0 = scale.sigma0_Pa;
  results::Pairing pairing =
      results::pair_by_reduced_stress(e.points, sim.points, sigma0, o.match_tolerance);
  comparison.rates = std::move(pairing.rates);
  comparison.warnings.insert(comparison.warnings.end(), pairing.warnings.begin(),
                             pairing.warnings.end());
  if (comparison.rates.empty()) {
    return report_error(make_error(
        ErrorCode::kInvalidArgument,
        "no experimental rate lies within a factor {} of a simulated one in reduced stress "
        "(sigma0 = {:.4g} Pa); nothing to compare",
        o.match_tolerance, sigma0));
  }
  comparison.experiment_path = o.exp_dir;
  comparison.experiment_inputs = e.inputs;
  comparison.simulation_path = o.sim_dir;
  comparison.simulation_runs = sim.runs;
  comparison.match_tolerance = o.match_tolerance;
  comparison.reversal_options = e.options_json;
  comparison.tool_version = kVersion;
  if (Status s = ensure_writable_directory(out); !s) return report_error(s.error());
  if (Status s = results::write_comparison(out, comparison); !s) return report_error(s.error());
  for (const auto& w : comparison.warnings) report_warning(w);
  fmt::print("compare: {} rates matched, sigma0 = {:.4g} Pa ({}) -> {}\n", comparison.rates.size(),
             sigma0, scale.source, (out / "comparison.json").string());
  return 0;
}

}  // namespace

Command setup_compare(CLI::App& app) {
  auto options = std::make_shared<CompareCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "compare", "Compare an experiment's reversal read-off with a simulation's (same read-off)");
  sub->add_option("exp_dir", options->exp_dir, "A `shearrev reversal` output directory")
      ->required();
  sub->add_option("sim_dir", options->sim_dir, "A `shearrev simulate` or `shearrev sweep` output")
      ->required();
  sub->add_option("--out", options->out, "Output directory")->required();
  sub->add_option("--radius-m", options->radius_m,
                  "Particle radius a [m] (default: the simulation's virtual_daq radius_m)");
  sub->add_option("--critical-load-N", options->critical_load_N,
                  "F_CL [N]: sigma0 = F_CL/a^2 instead of fitting sigma0");
  sub->add_option("--match-tolerance", options->match_tolerance,
                  "Pair rates whose reduced stresses differ by at most this factor (default 1.5)");
  return {sub, [options] { return run_compare(*options); }};
}

}  // namespace shearrev::app
