#pragma once
/// The simulator's state files as Datasets (the app writes them to HDF5 through lib/io):
///
///   initial.h5   schema "shearrev.sim_state.v1": one SimulationState (blocks particles,
///                contacts, factor_sticking; exact doubles in properties, see below)
///   restart.h5   the same state (so `simulate --restart` reads it as a starting configuration)
///                plus, under property checkpoint = "shearrev.sim_checkpoint.v1", where the run
///                stands (properties checkpoint_*), its samples so far (block "samples"), its
///                finished steady summaries (block "steady"), its initial configuration (blocks
///                initial_particles, initial_contacts, initial_factor_sticking; properties
///                initial_*) and the canonical configuration it belongs to (property
///                checkpoint_config, JSON). checkpoint_complete = 1 at the end of a run.
///
/// Scalars are properties written in the shortest form that reads back to the same double
/// ({fmt} "{}"), integers in decimal; channels are float64, so a checkpoint read back continues
/// the run bit for bit (sim::run_protocol with `resume`). Every field of sim::StressSample,
/// sim::SteadyStateResult and sim::SimulationDiagnostics goes through one field list each
/// (sim_checkpoint.cpp), guarded by a size check so a new field cannot be left out.
#include <string>
#include <vector>

#include "core/dataset.hpp"
#include "core/status.hpp"
#include "sim/protocol.hpp"

namespace shearrev::results {

inline constexpr const char* kSimStateSchema = "shearrev.sim_state.v1";
inline constexpr const char* kSimCheckpointSchema = "shearrev.sim_checkpoint.v1";

/// A simulation state as a Dataset (initial.h5).
[[nodiscard]] Dataset state_to_dataset(const sim::SimulationState& state);
/// The state of a Dataset written by state_to_dataset or checkpoint_to_dataset; `file` names
/// the source in errors.
[[nodiscard]] Expected<sim::SimulationState> state_from_dataset(const Dataset& dataset,
                                                                const std::string& file);

/// One restart.h5 of a run that can be continued.
struct SimCheckpoint {
  sim::ProtocolCheckpoint progress;  ///< where the run stands
  sim::SimulationState initial;      ///< the configuration it started from (initial.h5)
  /// The canonical configuration of the run (the app's canonical_config, JSON text): a run is
  /// continued only from a checkpoint of the same configuration.
  std::string config_json;
  /// Warnings the app added before the protocol started (e.g. a packing that did not relax).
  std::vector<std::string> preamble_warnings;
};

[[nodiscard]] Dataset checkpoint_to_dataset(const SimCheckpoint& checkpoint);

/// True when `dataset` is a checkpoint (property checkpoint = kSimCheckpointSchema), not only a
/// state (a restart.h5 written before checkpoints existed).
[[nodiscard]] bool is_checkpoint(const Dataset& dataset);

/// The checkpoint of `dataset`; every missing, non-numeric or inconsistent part is an error
/// naming `file` and the part (a truncated or corrupted file never reads as a fresh start).
[[nodiscard]] Expected<SimCheckpoint> checkpoint_from_dataset(const Dataset& dataset,
                                                              const std::string& file);

}  // namespace shearrev::results
