#pragma once
/// One simulation run from a resolved SimulationConfig into a directory: the work of
/// `shearrev simulate`, called in-process by every run of `shearrev sweep`. Never prints:
/// progress goes to a callback, and the lines `simulate` shows come back in the result.
///
/// Files written into `out` (each atomically, after the run succeeded):
///   summary.json     schema "shearrev.simulation.v1" (steady results, reversal read-off and
///                    direct split, run figures, virtual DAQ description, provenance;
///                    written and read by lib/results/simulation_run.hpp)
///   samples.csv      every output sample
///   virtual_daq.csv  time_s, strain, stress_Pa (+ direct split) in SI
///   flowcurve.csv    protocol "sweep" only: shear_rate_reduced,stress_reduced,eta_r,
///                    eta_r_stderr,eta_hydro,eta_contact,eta_repulsion
///   initial.h5       the starting configuration (schema "shearrev.sim_state.v1")
///   restart.h5       the checkpoint (lib/results/sim_checkpoint.hpp): the configuration now,
///                    from which `--restart` continues exactly, plus the run's progress and
///                    samples, from which the same command continues an interrupted run
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/dataset.hpp"
#include "core/status.hpp"
#include "runs/sim_config.hpp"
#include "sim/protocol.hpp"

namespace shearrev::runs {

/// Where a run's configuration came from (summary.json provenance).
struct SimRunProvenance {
  std::string config_path;             ///< the TOML file
  std::string config_sha256;           ///< its sha256 ("" if unknown)
  std::vector<std::string> overrides;  ///< `key=value` assignments applied on top of it
};

struct SimRunOutput {
  sim::RunResult result;
  nlohmann::json summary;                 ///< as written to summary.json
  Dataset virtual_daq;                    ///< as written to virtual_daq.csv (SI channels)
  std::vector<std::string> warnings;      ///< the simulator's, plus a failed read-off
  std::vector<std::string> report_lines;  ///< read-off vs direct split (reversal runs)
  /// `out` already held this configuration's finished run: nothing was run or written.
  bool already_finished = false;
  /// The checkpoint the run continued from ("" = started from zero).
  std::string resumed_from;
};

/// How run_simulation treats what `out` already holds, and how it is stopped.
struct SimRunControl {
  /// Start over: ignore a checkpoint or a finished run in `out` (the files are replaced).
  bool fresh = false;
  /// A checkpoint in `out` of another configuration: false = an error naming the keys that
  /// differ; true = discarded, the run starts from zero (`sweep`, whose runs are keyed by their
  /// configuration's hash anyway).
  bool discard_mismatched_checkpoint = false;
  /// Polled between steps: true writes a checkpoint and stops the run with an
  /// ErrorCode::kCancelled error (the signal handlers of `simulate` and `sweep`).
  std::function<bool()> stop_requested;
};

/// Runs `config` and writes its files into `out` (created if needed). Inputs (a restart file)
/// are read and checked before `out` is touched. An empty `out` writes nothing (the Python
/// module's simulate(), which keeps everything in memory).
///
/// Checkpoints: restart.h5 in `out` is written atomically every config.checkpoint_interval_s of
/// wall time, when `control.stop_requested` fires, and at the end (complete). Without
/// `control.fresh`, a run whose `out` holds a checkpoint of the same configuration continues
/// from it (or from `config.restart` when that file is an unfinished checkpoint) and ends with
/// the uninterrupted run's numbers; `out` holding a finished run of the same configuration
/// (summary.json) is left alone (SimRunOutput::already_finished); of another configuration,
/// an error naming the differing keys. An unreadable checkpoint is an error, never a silent
/// fresh start. Files are written in the order restart.h5 (complete), samples.csv,
/// flowcurve.csv, virtual_daq.csv, initial.h5, summary.json: summary.json marks a finished run.
[[nodiscard]] Expected<SimRunOutput> run_simulation(const SimulationConfig& config,
                                                    const SimRunProvenance& provenance,
                                                    const std::filesystem::path& out,
                                                    const sim::ProgressCallback& progress = {},
                                                    const SimRunControl& control = {});

}  // namespace shearrev::runs
