#include "results/comparison_sides.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <system_error>

#include "core/version.hpp"
#include "fit/simulation_match.hpp"
#include "flow/flow_curve.hpp"
#include "io/readers.hpp"
#include "results/eta_rev_curve.hpp"
#include "results/rates_table.hpp"
#include "results/reversal_run.hpp"
#include "results/simulation_run.hpp"
#include "results/sweep.hpp"
#include "reversal/simulated_trace.hpp"

namespace shearrev::results {
namespace fs = std::filesystem;

namespace {

// The input stems listed in rates.csv, in order (a file with several rates has one row per
// rate, so a stem may repeat).
Expected<std::vector<std::string>> rates_stems(const fs::path& rates) {
  SHEARREV_ASSIGN_OR_RETURN(const flow::ReversalRatesTable table, read_rates_table(rates));
  std::vector<std::string> stems;
  for (const auto& row : table.rows) stems.push_back(fs::path(row.input).stem().string());
  if (stems.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "{}: no input rows", rates.string());
  }
  return stems;
}

// One simulated run read off with the experiment's windows; `radius_m` is its virtual DAQ's.
Expected<ReadoffPoint> analyse_run(const fs::path& run_dir,
                                   const reversal::ReversalOptions& windows, double& radius_m) {
  const fs::path daq = run_dir / "virtual_daq.csv";
  std::error_code ec;
  if (!fs::exists(daq, ec)) {
    return make_error(ErrorCode::kNotFound,
                      "{}: virtual_daq.csv missing (not a `shearrev simulate` output)",
                      run_dir.string());
  }
  SHEARREV_ASSIGN_OR_RETURN(const SimulationSummary s,
                            read_simulation_summary(run_dir / "summary.json"));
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
  // The simulated side is read as the simulator reads its own trace, with the experiment's
  // windows, so both sides of the comparison mean the same eta_H, eta_inf and eta_C.
  SHEARREV_ASSIGN_OR_RETURN(const Dataset trace, io::read_any(daq, ReadOptions{}));
  if (trace.blocks.empty()) {
    return make_error(ErrorCode::kParse, "{}: no data block", daq.string());
  }
  reversal::ReversalOptions options = windows;
  options.threads = 1;
  SHEARREV_ASSIGN_OR_RETURN(
      const reversal::ReversalResult result,
      reversal::read_off_simulated_trace(trace.blocks.front(), daq.string(), options, eta0,
                                         rate_reduced * rate_unit));
  const auto& sm = result.summary;
  ReadoffPoint p = ReadoffPoint::of(sm, run_dir.string(), rate_reduced * rate_unit);
  p.stress_reduced = sm.eta_inf * rate_reduced / (6.0 * std::numbers::pi);
  p.curve = result.curves;
  if (!(std::isfinite(p.stress_reduced) && p.stress_reduced > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "{}: the read-off gave no usable eta_inf",
                      daq.string());
  }
  return p;
}

// sigma0 fitted by lib/fit/simulation_match: the experiment's eta_inf against its stress onto
// the simulated eta_inf against stress_reduced (strictly increasing in stress).
Expected<StressScale> fitted_scale(const ExperimentSide& e, const SimulationSide& sim,
                                   double radius_m, const fs::path& sim_dir,
                                   std::vector<std::string>& warnings) {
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
  auto m = fit::match_simulation(curve, sc, {.radius_m = radius_m});
  if (!m) {
    return make_error(m.error().code,
                      "{}: cannot fit the stress scale ({}); give the critical load "
                      "(critical_load_N, `compare --critical-load-N`)",
                      sim_dir.string(), m.error().message);
  }
  for (const auto& w : m->warnings) warnings.push_back("sigma0 fit: " + w);
  return StressScale{.sigma0_Pa = m->sigma0_Pa,
                     .sigma0_Pa_stderr = m->sigma0_Pa_stderr,
                     .critical_load_N = m->has_critical_load
                                            ? m->critical_load_N
                                            : std::numeric_limits<double>::quiet_NaN(),
                     .radius_m = radius_m,
                     .source = "fitted"};
}

}  // namespace

Status CompareOptions::validate() const {
  if (!(match_tolerance > 1.0)) {
    return make_error(ErrorCode::kInvalidArgument, "match_tolerance {}; expected > 1",
                      match_tolerance);
  }
  if (radius_m && !(*radius_m > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "radius_m {} m; expected > 0", *radius_m);
  }
  if (critical_load_N && !(*critical_load_N > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "critical_load_N {} N; expected > 0",
                      *critical_load_N);
  }
  return Status::ok();
}

Expected<ExperimentSide> load_experiment(const fs::path& dir) {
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
  ExperimentSide e;
  for (const auto& stem : stems) {
    const fs::path summary_path = dir / stem / "summary.json";
    if (!fs::exists(summary_path, ec)) {
      return make_error(ErrorCode::kNotFound,
                        "{}: missing (the reversal summary of '{}', listed in rates.csv)",
                        summary_path.string(), stem);
    }
    SHEARREV_ASSIGN_OR_RETURN(const ReversalSummaryFile s,
                              read_reversal_summary(summary_path.string()));
    const fs::path curve_path = dir / stem / "eta_rev.csv";
    if (!fs::exists(curve_path, ec)) {
      return make_error(ErrorCode::kNotFound, "{}: eta_rev.csv missing", curve_path.string());
    }
    SHEARREV_ASSIGN_OR_RETURN(const std::vector<reversal::ReversalCurve> curve,
                              read_eta_rev_curve(curve_path));
    // One point per rate (summary.by_rate; the summary itself for a file from before by_rate).
    for (const reversal::ReversalSummary& sm : s.by_rate) {
      ReadoffPoint p = ReadoffPoint::of(sm, (dir / stem).string(), sm.shear_rate_1_per_s);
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
          SHEARREV_ASSIGN_OR_RETURN(e.options, reversal_options_from_json(e.options_json));
        }
      }
      e.points.push_back(std::move(p));
    }
    e.inputs.insert(e.inputs.end(), s.inputs.begin(), s.inputs.end());
  }
  return e;
}

Expected<SimulationSide> load_simulation(const fs::path& dir,
                                         const reversal::ReversalOptions& windows) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return make_error(ErrorCode::kNotFound, "{}: not a directory", dir.string());
  }
  std::vector<fs::path> run_dirs;
  if (fs::exists(dir / "sweep.json", ec)) {
    SHEARREV_ASSIGN_OR_RETURN(const SweepSummary sweep, read_sweep(dir));
    for (const SweepRunRecord& r : sweep.runs) {
      if (r.finished()) run_dirs.push_back(dir / r.dir);
    }
    if (run_dirs.empty()) {
      return make_error(ErrorCode::kInvalidArgument, "{}: the sweep has no finished run",
                        (dir / "sweep.json").string());
    }
  } else {
    run_dirs.push_back(dir);
  }
  SimulationSide sim;
  for (const auto& rd : run_dirs) {
    double radius = 0.0;
    SHEARREV_ASSIGN_OR_RETURN(ReadoffPoint p, analyse_run(rd, windows, radius));
    sim.radius_m = radius;
    sim.runs.push_back(rd.string());
    sim.points.push_back(std::move(p));
  }
  std::sort(sim.points.begin(), sim.points.end(),
            [](const auto& a, const auto& b) { return a.stress_reduced < b.stress_reduced; });
  return sim;
}

Expected<Comparison> compare(const fs::path& exp_dir, const fs::path& sim_dir,
                             const CompareOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  SHEARREV_ASSIGN_OR_RETURN(const ExperimentSide e, load_experiment(exp_dir));
  SHEARREV_ASSIGN_OR_RETURN(const SimulationSide sim, load_simulation(sim_dir, e.options));
  const double radius = options.radius_m ? *options.radius_m : sim.radius_m;
  Comparison comparison;
  if (options.critical_load_N) {
    comparison.stress_scale = {.sigma0_Pa = *options.critical_load_N / (radius * radius),
                               .critical_load_N = *options.critical_load_N,
                               .radius_m = radius,
                               .source = "given"};
  } else {
    SHEARREV_ASSIGN_OR_RETURN(comparison.stress_scale,
                              fitted_scale(e, sim, radius, sim_dir, comparison.warnings));
  }
  const double sigma0 = comparison.stress_scale.sigma0_Pa;
  Pairing pairing = pair_by_reduced_stress(e.points, sim.points, sigma0, options.match_tolerance);
  comparison.rates = std::move(pairing.rates);
  comparison.warnings.insert(comparison.warnings.end(), pairing.warnings.begin(),
                             pairing.warnings.end());
  if (comparison.rates.empty()) {
    return make_error(
        ErrorCode::kInvalidArgument,
        "no experimental rate lies within a factor {} of a simulated one in reduced stress "
        "(sigma0 = {:.4g} Pa); nothing to compare",
        options.match_tolerance, sigma0);
  }
  comparison.experiment_path = exp_dir.string();
  comparison.experiment_inputs = e.inputs;
  comparison.simulation_path = sim_dir.string();
  comparison.simulation_runs = sim.runs;
  comparison.match_tolerance = options.match_tolerance;
  comparison.reversal_options = e.options_json;
  comparison.tool_version = kVersion;
  return comparison;
}

}  // namespace shearrev::results
