#pragma once
/// The plan of `shearrev sweep`: a simulate config (data/sim/README.md) plus a [sweep] table
/// listing values per [simulation] key,
///     [sweep]
///     phi = [0.50, 0.51]
///     shear_rate = [0.1, 1.0]
/// expanded into the full grid (the first key varies slowest, values in the order written).
/// Each run is the config with its key values set (as `simulate --set key=value` would), named
/// "k1=v1,k2=v2,..." (its directory runs/<name>): keys in byte-wise alphabetical order (the
/// grid's order too), values as labels: integers in decimal, reals in the shortest form that reads
/// back exactly
/// ({fmt} "{}": 0.5, 1, 1e-05), true/false, strings verbatim ([A-Za-z0-9._+-] only), arrays as
/// their elements joined by '_'. Each run's restart key is options_sha256 of its canonical
/// resolved configuration (sim_config.hpp).
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "results/sweep.hpp"
#include "runs/sim_config.hpp"

namespace shearrev::runs {

/// One swept key: its values as the sweep file gives them and as directory labels.
struct SweepKey {
  std::string key;
  std::vector<std::string> labels;     ///< one per value, unique
  std::vector<nlohmann::json> values;  ///< TOML's types kept as JSON values
};

/// One run of the grid.
struct PlannedRun {
  std::size_t index = 0;               ///< in grid order
  std::string name;                    ///< k1=v1,k2=v2,...
  std::string group;                   ///< the part of name without the rate keys
  std::vector<std::size_t> choice;     ///< value index per key
  nlohmann::json values;               ///< key -> value
  std::vector<std::string> overrides;  ///< key=label (summary.json provenance)
  std::optional<SimulationConfig> config;
  std::string config_error;  ///< non-empty (and no config): the run fails with it
  std::string hash;          ///< options_sha256(*config): the restart key
  int rank = 0;              ///< the process that runs it (assign_ranks)
};

struct SweepPlan {
  std::string path;           ///< the sweep file
  std::string config_sha256;  ///< its SHA-256 ("" if unreadable)
  std::vector<SweepKey> keys;
  std::vector<PlannedRun> runs;  ///< in grid order
};

/// True for the keys whose values make the points of one flow curve (shear_rate, shear_rates):
/// runs differing only in them share a group.
[[nodiscard]] bool is_rate_key(const std::string& key);

/// Parses the sweep file and expands the grid. An error (naming file, line, column and key) when
/// the file does not parse, has no or an empty [sweep] table, names a key the [simulation] table
/// does not have, lists no or a repeated value, or a value cannot name a directory; a run whose
/// own configuration is invalid is kept with config_error set.
[[nodiscard]] Expected<SweepPlan> make_sweep_plan(const std::string& path);

/// Deals the runs round-robin over `ranks` processes (run i to rank i mod ranks, recorded in
/// PlannedRun::rank) and returns the indices of those of `rank`, in grid order.
std::vector<std::size_t> assign_ranks(SweepPlan& plan, int ranks, int rank);

/// `record` (a run's outcome: status, error, times, rank, resumed) with what the plan says:
/// name, dir, values, options hash and seed.
[[nodiscard]] results::SweepRunRecord full_record(const PlannedRun& run,
                                                  results::SweepRunRecord record);

}  // namespace shearrev::runs
