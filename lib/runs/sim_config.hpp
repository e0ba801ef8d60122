#pragma once
/// The TOML options file of `shearrev simulate` (and of every run of `shearrev sweep`): tables
/// [simulation], [virtual_daq] and [restart], every key documented in data/sim/README.md with
/// its default. Parsing names the file, line, column and key in every error and rejects keys
/// nobody reads.
#include <toml++/toml.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "sim/protocol.hpp"
#include "sim/simulation.hpp"
#include "sim/units.hpp"

namespace shearrev::runs {

/// Everything a config file sets.
struct SimulationConfig {
  sim::SimulationParams params;
  sim::ProtocolParams protocol;
  /// SI scales of the virtual DAQ trace: a [m], eta0 [Pa s], F_CL [N].
  sim::SiUnits si{.radius_m = 0.7e-6, .solvent_viscosity_pa_s = 1.78, .force_n = 0.5e-12};
  std::string restart;  ///< restart.h5 to continue from ("" = fresh random packing)
  /// [simulation] checkpoint_interval_s: wall time between checkpoints (restart.h5) [s]; 0 = only
  /// at the end and on a signal. Not part of the canonical configuration (results do not
  /// depend on it).
  double checkpoint_interval_s = 600.0;
  nlohmann::json effective;  ///< every [simulation] key with its effective value (provenance)
};

/// Applies `--set key=value` (key `section.name`, or `name` meaning `simulation.name`; value in
/// TOML syntax, e.g. phi=0.55, friction="none", shear_rates=[0.1,1]).
[[nodiscard]] Status apply_override(toml::table& root, const std::string& text);

/// Parses the TOML file `path`; a syntax error names file, line and column (`path:L:C: why`).
[[nodiscard]] Expected<toml::table> parse_toml_file(const std::string& path);

/// Reads and checks `path`, after applying `overrides` (each `key=value`, see apply_override).
[[nodiscard]] Expected<SimulationConfig> load_config(const std::string& path,
                                                     const std::vector<std::string>& overrides);

/// The same from an already parsed document; `path` names the file in errors.
[[nodiscard]] Expected<SimulationConfig> config_from_table(const toml::table& root,
                                                           const std::string& path);

/// The canonical resolved configuration (every [simulation] key with its effective value, the
/// [virtual_daq] scales and the restart input) as JSON with sorted keys: equal configurations
/// give equal text, whatever the file's layout, comments or key order.
[[nodiscard]] nlohmann::json canonical_config(const SimulationConfig& config);

/// The keys in which two canonical configurations differ, each as
/// "section.key: <value in a> vs <value in b>", sorted; the "restart" input is not compared
/// (a continued run's state comes from its checkpoint, not from that file).
[[nodiscard]] std::vector<std::string> config_differences(const nlohmann::json& a,
                                                          const nlohmann::json& b);

/// sha256 (hex) of canonical_config(config).dump().
[[nodiscard]] std::string options_sha256(const SimulationConfig& config);

}  // namespace shearrev::runs
