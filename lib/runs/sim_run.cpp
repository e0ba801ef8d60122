// One simulation run into a directory (see sim_run.hpp); shared by `simulate` and `sweep`.
#include "runs/sim_run.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/version.hpp"
#include "io/readers.hpp"
#include "results/sim_checkpoint.hpp"
#include "results/simulation_run.hpp"
#include "reversal/analysis.hpp"
#include "reversal/simulated_trace.hpp"
#include "sim/units.hpp"

namespace shearrev::runs {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
// --- outputs -----------------------------------------------------------------------------
Dataset virtual_daq_dataset(const sim::RunResult& r, const sim::SiUnits& si) {
  const double t_unit = si.time_unit_s();
  const double s_unit = si.stress_unit_pa();
  std::vector<double> t, strain, stress, hydro, contact, repulsion, hydro_src, contact_src,
      repulsion_src;
  for (const auto& row : r.samples) {
    const auto& s = row.stress;
    t.push_back(s.time * t_unit);
    strain.push_back(s.strain);
    stress.push_back(s.total.xz * s_unit);
    hydro.push_back(s.by_type.hydrodynamic.xz * s_unit);
    contact.push_back(s.by_type.contact.xz * s_unit);
    repulsion.push_back(s.by_type.repulsion.xz * s_unit);
    hydro_src.push_back(s.by_source.hydrodynamic.xz * s_unit);
    contact_src.push_back(s.by_source.contact.xz * s_unit);
    repulsion_src.push_back(s.by_source.repulsion.xz * s_unit);
  }
  Dataset d;
  d.format = "csv";
  d.properties.set("source", "shearrev simulate (virtual DAQ)");
  d.properties.set("eta0_Pa_s", fmt::format("{}", si.solvent_viscosity_pa_s));
  d.properties.set("radius_m", fmt::format("{}", si.radius_m));
  d.properties.set("critical_load_N", fmt::format("{}", si.force_n));
  Block b;
  b.name = "virtual_daq";
  b.channels.push_back(make_channel("time_s", std::move(t), "s"));
  auto add = [&](const char* name, std::vector<double> v, const char* unit) {
    Channel ch = make_channel(name, std::move(v), unit);
    ch.time_channel = "time_s";
    b.channels.push_back(std::move(ch));
  };
  add("strain", std::move(strain), "");
  add("stress_Pa", std::move(stress), "Pa");
  add("stress_hydro_Pa", std::move(hydro), "Pa");
  add("stress_contact_Pa", std::move(contact), "Pa");
  add("stress_repulsion_Pa", std::move(repulsion), "Pa");
  add("stress_hydro_source_Pa", std::move(hydro_src), "Pa");
  add("stress_contact_source_Pa", std::move(contact_src), "Pa");
  add("stress_repulsion_source_Pa", std::move(repulsion_src), "Pa");
  d.blocks.push_back(std::move(b));
  return d;
}

std::string samples_csv(const sim::RunResult& r) {
  std::string out =
      "segment,leg,segment_strain,strain,time,shear_rate,eta_r,eta_hydro,eta_contact,"
      "eta_repulsion,eta_hydro_source,eta_contact_source,eta_repulsion_source,stress_reduced,"
      "n1,n2,particle_pressure,contact_number,frictional_contact_number,max_overlap,"
      "mean_overlap,power_input,dissipation,elastic_power,eta_contact_dashpot\n";
  for (const auto& row : r.samples) {
    const auto& s = row.stress;
    out += fmt::format(
        "{},{},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},"
        "{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.6g},{:.6g},{:.6g},{:.6g},{:.10g},{:.10g},"
        "{:.10g},{:.10g}\n",
        row.segment, row.leg, row.segment_strain, s.strain, s.time, s.shear_rate, s.eta_r,
        s.eta_hydro, s.eta_contact, s.eta_repulsion, s.eta_hydro_source, s.eta_contact_source,
        s.eta_repulsion_source, s.stress_reduced, s.n1, s.n2, s.particle_pressure, s.contact_number,
        s.frictional_contact_number, s.max_overlap, s.mean_overlap, s.power_input, s.dissipation,
        s.elastic_power, s.eta_contact_dashpot);
  }
  return out;
}

std::string flowcurve_csv(const sim::RunResult& r) {
  std::string out =
      "shear_rate_reduced,stress_reduced,eta_r,eta_r_stderr,eta_hydro,eta_contact,"
      "eta_repulsion,eta_hydro_stderr,eta_contact_stderr,eta_contact_dashpot\n";
  for (const auto& s : r.steady) {
    out += fmt::format(
        "{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g}\n",
        s.shear_rate, s.stress_reduced, s.eta_r, s.eta_r_stderr, s.eta_hydro, s.eta_contact,
        s.eta_repulsion, s.eta_hydro_stderr, s.eta_contact_stderr, s.eta_contact_dashpot);
  }
  return out;
}

}  // namespace

namespace {

/// Removes temporary files an interrupted earlier write left in `dir` (core/atomic_file's
/// "<name>.tmp<16 hex digits>"; a second Ctrl-C or kill -9 during a write leaves one).
void remove_temporaries(const fs::path& dir) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const auto at = name.rfind(".tmp");
    if (at == std::string::npos || name.size() != at + 4 + 16) continue;
    if (name.find_first_not_of("0123456789abcdef", at + 4) != std::string::npos) continue;
    fs::remove(entry.path(), ec);
  }
}

/// The lines `simulate` prints after a reversal run: the read-off beside the direct parts.
std::vector<std::string> readoff_report_lines(const results::SimReadoff& s,
                                              const sim::ReversalDirect& direct) {
  const auto& d = direct.by_type;
  const auto& ds = direct.by_source;
  const auto& dd = direct.by_type_dashpots_as_contact;
  std::vector<std::string> lines;
  lines.push_back(
      fmt::format("reversal read-off (lib/reversal on virtual_daq.csv): eta_H = {:.4g} +- {:.2g}, "
                  "eta_inf = {:.4g} +- {:.2g}, eta_C = {:.4g} +- {:.2g}",
                  s.eta_H, s.eta_H_stderr, s.eta_inf, s.eta_inf_stderr, s.eta_C, s.eta_C_stderr));
  lines.push_back(fmt::format(
      "direct split by force type (hydrodynamic = all lubrication, touching pairs' dashpots "
      "included; contact = springs): hydro after = {:.4g} +- {:.2g}, contact before = "
      "{:.4g} +- {:.2g}, eta_r before = {:.4g} +- {:.2g} (hydro before {:.4g}, contact "
      "after {:.4g}; dashpots before {:.4g}, after {:.4g})",
      d.hydro_after, d.hydro_after_stderr, d.contact_before, d.contact_before_stderr,
      d.total_before, d.total_before_stderr, d.hydro_before, d.contact_after,
      d.contact_dashpot_before, d.contact_dashpot_after));
  lines.push_back(
      fmt::format("direct split by type, dashpots as contact: hydro after = {:.4g}, contact "
                  "before = {:.4g}",
                  dd.hydro_after, dd.contact_before));
  lines.push_back(
      fmt::format("direct split by source: hydro after = {:.4g}, contact before = {:.4g} "
                  "(hydro before {:.4g}, contact after {:.4g})",
                  ds.hydro_after, ds.contact_before, ds.hydro_before, ds.contact_after));
  lines.push_back(fmt::format(
      "read-off / direct (by type): eta_H / hydro after = {:.3f}, eta_C / contact before = "
      "{:.3f}, eta_inf / eta_r before = {:.3f}",
      s.eta_H / d.hydro_after, s.eta_C / d.contact_before, s.eta_inf / d.total_before));
  return lines;
}

std::string differences_text(const std::vector<std::string>& differences) {
  std::string out;
  for (std::size_t k = 0; k < differences.size() && k < 8; ++k) {
    out += (k == 0 ? "" : "; ") + differences[k];
  }
  if (differences.size() > 8) out += fmt::format("; and {} more", differences.size() - 8);
  return out;
}

/// What `out` and the restart input say about where the run starts.
struct StartingPoint {
  std::optional<results::SimCheckpoint> checkpoint;  ///< continue from it
  std::string checkpoint_path;
  bool finished = false;          ///< `out` holds this configuration's finished run
  bool replace_finished = false;  ///< `out` holds another configuration's run, to be replaced
  /// The --restart file as read, when the run starts from its state (read once).
  std::optional<Dataset> restart_dataset;
};

/// The checkpoint in `ds`, read from `path`.
Expected<results::SimCheckpoint> checkpoint_of(const Dataset& ds, const fs::path& path) {
  if (!results::is_checkpoint(ds)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: not a checkpoint of a run (a plain simulation state); move it away or "
                      "use --fresh to start over",
                      path.string());
  }
  auto c = results::checkpoint_from_dataset(ds, path.string());
  if (!c) {
    return make_error(c.error().code, "{}; move it away or use --fresh to start over",
                      c.error().message);
  }
  return c;
}

Expected<results::SimCheckpoint> read_checkpoint(const fs::path& path) {
  auto ds = io::read_hdf5(path);
  if (!ds) {
    return make_error(ErrorCode::kCorrupt,
                      "{}: cannot continue from this checkpoint ({}); move it away or use "
                      "--fresh to start over",
                      path.string(), ds.error().message);
  }
  return checkpoint_of(*ds, path);
}

Expected<StartingPoint> find_starting_point(const SimulationConfig& c, const json& config,
                                            const fs::path& out, const SimRunControl& control) {
  StartingPoint start;
  if (control.fresh) return start;
  auto check_config = [&](const results::SimCheckpoint& cp,
                          const fs::path& path) -> Expected<bool> {
    const json theirs = json::parse(cp.config_json, nullptr, false);
    const std::vector<std::string> diff = config_differences(theirs, config);
    if (diff.empty()) return true;
    if (control.discard_mismatched_checkpoint) return false;
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: the checkpoint belongs to another configuration ({}; checkpoint vs "
                      "now): run that configuration again, or use --fresh or another --out",
                      path.string(), differences_text(diff));
  };
  // An unfinished checkpoint given as --restart continues that run.
  if (!c.restart.empty()) {
    SHEARREV_ASSIGN_OR_RETURN(Dataset ds, io::read_hdf5(c.restart));
    if (results::is_checkpoint(ds)) {
      SHEARREV_ASSIGN_OR_RETURN(results::SimCheckpoint cp, checkpoint_of(ds, c.restart));
      if (!cp.progress.complete) {
        SHEARREV_ASSIGN_OR_RETURN(const bool same, check_config(cp, c.restart));
        if (same) {
          start.checkpoint = std::move(cp);
          start.checkpoint_path = c.restart;
          return start;
        }
      }
    }
    start.restart_dataset = std::move(ds);  // the run starts from its state
  }
  if (out.empty()) return start;
  std::error_code ec;
  const fs::path restart = out / "restart.h5";
  const bool has_summary = fs::exists(out / "summary.json", ec);
  const bool has_restart = fs::exists(restart, ec);
  if (has_summary) {
    if (!has_restart) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: holds a finished run (summary.json) whose configuration cannot be "
                        "checked (no restart.h5): use --fresh to replace it, or another --out",
                        out.string());
    }
    SHEARREV_ASSIGN_OR_RETURN(results::SimCheckpoint cp, read_checkpoint(restart));
    SHEARREV_ASSIGN_OR_RETURN(const bool same, check_config(cp, restart));
    start.finished = same;
    start.replace_finished = !same;  // a sweep's stale run of another configuration
    return start;
  }
  if (!has_restart) return start;
  SHEARREV_ASSIGN_OR_RETURN(results::SimCheckpoint cp, read_checkpoint(restart));
  SHEARREV_ASSIGN_OR_RETURN(const bool same, check_config(cp, restart));
  if (same) {
    start.checkpoint = std::move(cp);
    start.checkpoint_path = restart.string();
  }
  return start;
}

}  // namespace

Expected<SimRunOutput> run_simulation(const SimulationConfig& c, const SimRunProvenance& prov,
                                      const fs::path& out, const sim::ProgressCallback& progress,
                                      const SimRunControl& control) {
  const json config = canonical_config(c);
  SHEARREV_ASSIGN_OR_RETURN(StartingPoint start, find_starting_point(c, config, out, control));
  if (start.finished) {
    SimRunOutput output;
    output.already_finished = true;
    return output;
  }
  results::SimCheckpoint checkpoint;  // what every checkpoint of this run holds besides progress
  checkpoint.config_json = config.dump();
  std::optional<sim::SimulationState> initial;
  std::string restart_input = c.restart;  // provenance: the run's own starting file
  if (start.checkpoint) {
    checkpoint.initial = start.checkpoint->initial;
    checkpoint.preamble_warnings = start.checkpoint->preamble_warnings;
    const json theirs = json::parse(start.checkpoint->config_json, nullptr, false);
    if (theirs.is_object() && theirs.contains("restart") && theirs["restart"].is_string()) {
      restart_input = theirs["restart"].get<std::string>();
    }
  } else if (!c.restart.empty()) {
    if (!start.restart_dataset) {  // --fresh skipped find_starting_point's read
      SHEARREV_ASSIGN_OR_RETURN(start.restart_dataset, io::read_hdf5(c.restart));
    }
    SHEARREV_ASSIGN_OR_RETURN(sim::SimulationState st,
                              results::state_from_dataset(*start.restart_dataset, c.restart));
    initial = std::move(st);
  } else {
    sim::PackingDiagnostics packing{.relaxed = true};
    SHEARREV_ASSIGN_OR_RETURN(sim::SimulationState st,
                              sim::make_random_packing(c.params, &packing));
    initial = std::move(st);
    // The packing was made here, not in run_protocol: its warning is added here.
    if (!packing.relaxed) {
      checkpoint.preamble_warnings.push_back(sim::packing_warning(c.params, packing));
    }
  }
  if (initial) checkpoint.initial = *initial;
  const Dataset initial_dataset = results::state_to_dataset(checkpoint.initial);
  if (!out.empty()) {
    SHEARREV_RETURN_IF_ERROR(ensure_writable_directory(out));
    remove_temporaries(out);
    if (control.fresh || start.replace_finished) {  // what is there is being replaced
      std::error_code ec;
      fs::remove(out / "summary.json", ec);
      if (!fs::exists(c.restart, ec) || !fs::equivalent(c.restart, out / "restart.h5", ec)) {
        fs::remove(out / "restart.h5", ec);
      }
    }
  }

  sim::RunControl run_control;
  run_control.progress = progress;
  run_control.stop_requested = control.stop_requested;
  auto last_checkpoint = std::chrono::steady_clock::now();
  if (!out.empty()) {
    const double interval = c.checkpoint_interval_s;
    if (interval > 0.0) {
      run_control.checkpoint_due = [&last_checkpoint, interval] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint)
                   .count() >= interval;
      };
    }
    run_control.checkpoint = [&](const sim::ProtocolCheckpoint& p) -> Status {
      checkpoint.progress = p;
      const Dataset ds = results::checkpoint_to_dataset(checkpoint);
      checkpoint.progress = {};
      Status s = write_via_temporary(out / "restart.h5",
                                     [&](const fs::path& tmp) { return io::write_hdf5(ds, tmp); });
      last_checkpoint = std::chrono::steady_clock::now();
      return s;
    };
  }
  SHEARREV_ASSIGN_OR_RETURN(
      sim::RunResult r,
      sim::run_protocol(c.params, c.protocol, std::move(initial), run_control,
                        start.checkpoint ? &start.checkpoint->progress : nullptr));
  r.warnings.insert(r.warnings.begin(), checkpoint.preamble_warnings.begin(),
                    checkpoint.preamble_warnings.end());
  SimRunOutput output;
  output.warnings = r.warnings;

  const Dataset daq = virtual_daq_dataset(r, c.si);
  results::SimulationSummary summary;
  summary.steady = r.steady;
  if (r.reversal.has_value()) {
    summary.direct = *r.reversal;
    // The read-off every simulated trace gets (lib/reversal/simulated_trace), with the default
    // windows: the same result as `shearrev reversal` of virtual_daq.csv.
    auto ro = reversal::read_off_simulated_trace(
        daq.blocks.front(), "virtual_daq.csv", reversal::ReversalOptions{},
        c.si.solvent_viscosity_pa_s, c.protocol.shear_rate * c.si.rate_unit_per_s());
    if (ro) {
      summary.readoff = results::SimReadoff::of(*ro);
      output.report_lines = readoff_report_lines(*summary.readoff, *r.reversal);
    } else {
      summary.readoff_error = ro.error().message;
      output.warnings.push_back("reversal read-off failed: " + ro.error().message);
    }
  }
  summary.run = results::SimRunStats{.wall_s = r.wall_seconds,
                                     .cpu_s = r.cpu_seconds,
                                     .diagnostics = r.diagnostics,
                                     .strain = r.strain_travelled,
                                     .n_particles = c.params.n_particles,
                                     .threads = c.params.threads,
                                     .kn = r.normal_stiffness,
                                     .checkpoint_interval_s = c.checkpoint_interval_s,
                                     .checkpoints = r.checkpoints,
                                     .checkpoint_s = r.checkpoint_seconds,
                                     .resumed = r.resumed,
                                     .resumed_from_fraction = r.resumed_from_fraction};
  summary.virtual_daq = results::VirtualDaqRecord{.path = "virtual_daq.csv",
                                                  .eta0_Pa_s = c.si.solvent_viscosity_pa_s,
                                                  .radius_m = c.si.radius_m,
                                                  .critical_load_N = c.si.force_n,
                                                  .rate_unit_per_s = c.si.rate_unit_per_s(),
                                                  .stress_unit_Pa = c.si.stress_unit_pa()};
  summary.warnings = r.warnings;
  summary.provenance = results::SimProvenance{
      .tool = std::string("shearrev ") + kVersion,
      .config = prov.config_path,
      .config_sha256 = prov.config_sha256,
      .overrides = prov.overrides,
      .restart = restart_input,
      .resumed_from = start.checkpoint_path,
      .seed = c.params.seed,
      .options = c.effective,
      .ordering_used = std::string(
          sim::to_string(sim::effective_ordering(c.params.ordering, c.params.n_particles))),
      .units = "lib/sim/units.hpp: length a, force F_CL, rate F_CL/(6 pi eta0 a^2)"};
  output.summary = results::simulation_summary_json(summary);

  output.virtual_daq = daq;
  if (out.empty()) {  // in memory only
    output.result = std::move(r);
    return output;
  }
  // restart.h5 (the complete checkpoint) is written; summary.json goes last, so a directory
  // with summary.json holds every output.
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(out / "samples.csv", samples_csv(r)));
  if (c.protocol.protocol == sim::Protocol::kSweep) {
    SHEARREV_RETURN_IF_ERROR(write_file_atomic(out / "flowcurve.csv", flowcurve_csv(r)));
  }
  io::DelimitedWriteOptions dw;
  dw.write_time_column = false;
  // 17 digits: the file holds the trace the simulator's own read-off used, bit for bit. At 12
  // digits the read-off of the file moved eta_H by 2.2 % at N = 60 (rounding the leg ends'
  // strains, e.g. 2.4999999999995546 to 2.5, moves samples across the reversal instants).
  dw.significant_digits = 17;
  SHEARREV_RETURN_IF_ERROR(write_via_temporary(out / "virtual_daq.csv", [&](const fs::path& tmp) {
    return io::write_delimited(daq, tmp, dw);
  }));
  SHEARREV_RETURN_IF_ERROR(write_via_temporary(out / "initial.h5", [&](const fs::path& tmp) {
    return io::write_hdf5(initial_dataset, tmp);
  }));
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(out / "summary.json", output.summary.dump(2) + "\n"));
  output.resumed_from = start.checkpoint_path;
  output.result = std::move(r);
  return output;
}

}  // namespace shearrev::runs
