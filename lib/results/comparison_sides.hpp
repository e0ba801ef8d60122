#pragma once
/// What `shearrev compare` does between reading its options and writing comparison.json (the
/// files are results/comparison.hpp's): the experiment side read from a `shearrev reversal`
/// output, the simulated side read off from one `simulate` run or every finished run of a
/// `sweep`, the stress scale sigma0 (given as F_CL / a^2 or fitted) and the pairing of rates.
///
/// Each simulated run's virtual_daq.csv is read by io::read_any and read off exactly as the
/// simulator reads its own trace (lib/reversal/simulated_trace: the built-in direct profile,
/// then the read-off), with the experiment's ReversalOptions for everything that defines the
/// windows (its summary.json provenance.options: windows, fractions, grid, leg detection). What
/// belongs to the instrument is the simulation's: its eta0 and rate, no transducer-lag mask, no
/// offset removal, the read-off's default local-rate widths.
///
/// Stress scale: sigma = sigma0 sigma_reduced with sigma0 = F_CL / a^2 when the critical load is
/// given (a = the given radius, else the simulation's virtual_daq radius_m), else fitted by
/// lib/fit/simulation_match (the experiment's eta_inf against its stress eta_inf eta0 gammadot,
/// onto the simulated eta_inf against stress_reduced; needs >= 3 simulated rates). Matching:
/// each experimental rate is paired with the simulated run nearest in reduced stress (ln
/// distance) if within a factor match_tolerance; others are unmatched, in the warnings.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "results/comparison.hpp"
#include "reversal/analysis.hpp"

namespace shearrev::results {

/// The options of one comparison.
struct CompareOptions {
  std::optional<double> radius_m;         ///< particle radius a [m], > 0; default: virtual_daq's
  std::optional<double> critical_load_N;  ///< F_CL [N], > 0: sigma0 = F_CL / a^2, not fitted
  double match_tolerance = 1.5;           ///< max ratio of reduced stresses for a match, > 1
  /// Error naming the field, its value and the rule.
  [[nodiscard]] Status validate() const;
};

/// The experiment: one point per input and rate of a `shearrev reversal` directory.
struct ExperimentSide {
  std::vector<ReadoffPoint> points;   ///< stress_Pa = eta_inf eta0 rate, with the eta_rev curve
  std::vector<std::string> inputs;    ///< the reversal's input files
  reversal::ReversalOptions options;  ///< the first summary's provenance options
  nlohmann::json options_json;        ///< the same as written (null when the file has none)
  double eta0_Pa_s = 0.0;             ///< the first summary's [Pa s]
};
/// DIR/rates.csv and, per listed input stem, DIR/<stem>/summary.json and eta_rev.csv. Errors
/// name the missing or bad file.
[[nodiscard]] Expected<ExperimentSide> load_experiment(const std::filesystem::path& dir);

/// The simulation: one point per finished run, with stress_reduced, sorted by it.
struct SimulationSide {
  std::vector<ReadoffPoint> points;
  std::vector<std::string> runs;  ///< the run directories, in the order read
  double radius_m = 0.0;          ///< the last run's virtual_daq radius a [m]
};
/// DIR a `simulate` output (summary.json + virtual_daq.csv) or a `sweep` output (sweep.json,
/// every finished run), each run read off with `windows` (threads set to 1).
[[nodiscard]] Expected<SimulationSide> load_simulation(const std::filesystem::path& dir,
                                                       const reversal::ReversalOptions& windows);

/// The whole comparison of `exp_dir` against `sim_dir` (tool_version is this binary's). An
/// Error when the options are invalid, a side cannot be read, sigma0 cannot be fitted, or no
/// rate matches.
[[nodiscard]] Expected<Comparison> compare(const std::filesystem::path& exp_dir,
                                           const std::filesystem::path& sim_dir,
                                           const CompareOptions& options);

}  // namespace shearrev::results
