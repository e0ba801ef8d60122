#pragma once
/// The summary.json of `shearrev simulate` (one run; also every run of a sweep under runs/):
/// schema "shearrev.simulation.v1", written and read back here only. Its keys are a contract
/// (lab scripts, `compare`, `sweep`, `report`); each struct below has one key list that drives
/// both the writer and the reader, so the two cannot drift.
///
/// Layout (relative viscosities are eta / eta0; rates in units of gammadot0 = F_CL / (6 pi eta0
/// a^2) and stresses in F_CL / a^2, lib/sim/units.hpp, unless a key names an SI unit):
///   steady[]      one per measured rate (sim::SteadyStateResult; the by-source parts nested
///                 under "by_source")
///   reversal      reversal protocol only: "direct" (sim::ReversalDirect: by type, hydrodynamic
///                 = all lubrication with the contact dashpots; "by_source",
///                 "by_type_all_lubrication", "by_type_dashpots_as_contact", "reversals") and
///                 "readoff" (lib/reversal on virtual_daq.csv, or null with "readoff_error")
///   run           cost and numerics of the run (wall and thread-CPU seconds, steps, kn at the
///                 end, list rebuilds, factorisations, strain steps, largest overlap, PCG,
///                 cpu_seconds per phase, checkpoints, resumption)
///   virtual_daq   the SI scales of virtual_daq.csv (eta0 [Pa s], radius [m], F_CL [N], the rate
///                 and stress units [1/s], [Pa])
///   warnings[]    the simulator's, a failed read-off's
///   provenance    tool, config (+ sha256, overrides), restart, resumed_from, seed, options (the
///                 effective configuration, sim_config's keys), ordering_used, units
/// Numbers that are not finite are written as null and read back as NaN.
#include <cstdint>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "reversal/analysis.hpp"
#include "sim/protocol.hpp"

namespace shearrev::results {

inline constexpr const char* kSimulationSchema = "shearrev.simulation.v1";

/// summary.json "reversal.readoff": the read-off of the run's own virtual DAQ trace.
struct SimReadoff {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double eta_H = kNaN, eta_H_stderr = kNaN;      ///< relative viscosity
  double eta_inf = kNaN, eta_inf_stderr = kNaN;  ///< relative viscosity
  double eta_C = kNaN, eta_C_stderr = kNaN;      ///< relative viscosity
  std::size_t n_reversals = 0;
  std::vector<std::string> warnings;
  [[nodiscard]] static SimReadoff of(const reversal::ReversalResult& r);
};

/// summary.json "run": what the run cost and how its numerics went.
struct SimRunStats {
  double wall_s = 0.0;                     ///< [s]
  double cpu_s = 0.0;                      ///< CPU seconds of the run's thread [s]
  sim::SimulationDiagnostics diagnostics;  ///< steps, rebuilds, PCG, strain steps, CPU per phase
  double strain = 0.0;                     ///< strain travelled [-]
  int n_particles = 0;
  int threads = 1;
  double kn = 0.0;  ///< normal stiffness at the end (overlap_target adjusts it) [F_CL / a]
  double checkpoint_interval_s = 0.0;  ///< [s]
  int checkpoints = 0;                 ///< written by this attempt
  double checkpoint_s = 0.0;           ///< wall time spent writing them [s]
  bool resumed = false;                ///< continued from a checkpoint
  double resumed_from_fraction = 0.0;  ///< of the planned strain done when it was continued
};

/// summary.json "virtual_daq": the SI scales of virtual_daq.csv.
struct VirtualDaqRecord {
  std::string path = "virtual_daq.csv";
  double eta0_Pa_s = 0.0;        ///< solvent viscosity [Pa s]
  double radius_m = 0.0;         ///< particle radius a [m]
  double critical_load_N = 0.0;  ///< F_CL [N]
  double rate_unit_per_s = 0.0;  ///< gammadot0 [1/s]
  double stress_unit_Pa = 0.0;   ///< F_CL / a^2 [Pa]
};

/// summary.json "provenance".
struct SimProvenance {
  std::string tool;  ///< "shearrev <version>"
  std::string config;
  std::string config_sha256;
  std::vector<std::string> overrides;  ///< `key=value`
  std::string restart;                 ///< the run's starting state file ("" = a new packing)
  std::string resumed_from;            ///< the checkpoint continued from ("" = none)
  std::uint64_t seed = 0;
  nlohmann::json options = nlohmann::json::object();  ///< the effective configuration
  std::string ordering_used;
  std::string units;
};

/// One simulate run's summary.json.
struct SimulationSummary {
  std::vector<sim::SteadyStateResult> steady;
  /// Reversal protocol only, in the current layout: summaries written before issue 13 (no
  /// by_type_dashpots_as_contact) had the dashpots in the top grouping's contact part and the
  /// all-lubrication split under by_type_all_lubrication; they are read into the same fields.
  std::optional<sim::ReversalDirect> direct;
  /// False when the file has no all-lubrication grouping at all (the oldest layout): then
  /// direct->by_type and by_type_all_lubrication are not known.
  bool all_lubrication_known = true;
  std::optional<SimReadoff> readoff;  ///< with `direct`: the read-off, unless it failed
  std::string readoff_error;          ///< ... then why
  SimRunStats run;
  VirtualDaqRecord virtual_daq;
  std::vector<std::string> warnings;
  SimProvenance provenance;

  /// The protocol's shear rate [gammadot0] (provenance.options.shear_rate, or
  /// options.protocol.shear_rate); NaN when absent.
  [[nodiscard]] double shear_rate_reduced() const;
};

/// The run's provenance for display: summary.json "provenance" with its "virtual_daq" inside.
[[nodiscard]] nlohmann::json simulation_provenance_json(const SimulationSummary& s);

[[nodiscard]] nlohmann::json simulation_summary_json(const SimulationSummary& s);
/// The summary from its JSON; `file` names it in errors. Keys a v1 file of an earlier version
/// lacks keep their defaults; a key of the wrong type is an error naming it.
[[nodiscard]] Expected<SimulationSummary> parse_simulation_summary(const nlohmann::json& j,
                                                                   const std::string& file);
/// Reads and parses `file` (schema shearrev.simulation.v1).
[[nodiscard]] Expected<SimulationSummary> read_simulation_summary(
    const std::filesystem::path& file);

}  // namespace shearrev::results
