#pragma once
/// One simulation run from a resolved SimulationConfig into a directory: the work of
/// `shearrev simulate`, called in-process by every run of `shearrev sweep`. Never prints:
/// progress goes to a callback, and the lines `simulate` shows come back in the result.
///
/// Files written into `out` (each atomically, after the run succeeded):
///   summary.json     schema "shearrev.simulation.v1" (steady results, reversal read-off and
///                    direct split, run figures, virtual DAQ description, provenance)
///   samples.csv      every output sample
///   virtual_daq.csv  time_s, strain, stress_Pa (+ direct split) in SI
///   flowcurve.csv    protocol "sweep" only: shear_rate_reduced,stress_reduced,eta_r,
///                    eta_r_stderr,eta_hydro,eta_contact,eta_repulsion
///   initial.h5, restart.h5  configurations from which `--restart` continues exactly
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/shearrev/sim_config.hpp"
#include "core/dataset.hpp"
#include "core/status.hpp"
#include "sim/protocol.hpp"

namespace shearrev::app {

/// The direct-form profile of calibration/direct_stress_strain.toml (stress [Pa] and strain
/// columns as they are, no transducer lag), so the simulator's read-off calibrates its trace
/// exactly as `shearrev reversal --profile calibration/direct_stress_strain.toml` does.
inline constexpr const char* kDirectProfileToml = R"(
[instrument]
name = "direct stress and strain"
valid_from = 2015-01-01
version = 1
[channels.stress]
column = "stress_Pa"
time_constant_s = 0.0
[channels.strain]
column = "strain"
[channels.time]
column = "time_s"
)";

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
};

/// Runs `config` and writes its files into `out` (created if needed). Inputs (a restart file)
/// are read and checked before `out` is touched. An empty `out` writes nothing (the Python
/// module's simulate(), which keeps everything in memory).
[[nodiscard]] Expected<SimRunOutput> run_simulation(const SimulationConfig& config,
                                                    const SimRunProvenance& provenance,
                                                    const std::filesystem::path& out,
                                                    const sim::ProgressCallback& progress = {});

/// Simulation state <-> Dataset (the initial.h5 / restart.h5 layout, schema
/// "shearrev.sim_state.v1").
[[nodiscard]] Dataset state_to_dataset(const sim::SimulationState& state);
[[nodiscard]] Expected<sim::SimulationState> state_from_dataset(const Dataset& dataset,
                                                                const std::string& file);

}  // namespace shearrev::app
