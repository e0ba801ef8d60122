#pragma once
/// `shearrev compare`: an experiment's reversal read-off against a simulation's, the pairing of
/// their rates and the files it writes (a contract: keys and columns keep their names):
///   DIR/comparison.json  schema shearrev.comparison.v1: tool_version, experiment {path, inputs},
///       simulation {path, runs}, stress_scale {sigma0_Pa, sigma0_Pa_stderr, critical_load_N,
///       radius_m, source}, rates[] {shear_rate_1_per_s, stress_Pa, stress_reduced, experiment,
///       simulation, simulation_run, simulation_stress_reduced, difference; each side and the
///       difference with eta_H, eta_inf, eta_C and their _stderr}, warnings, provenance
///   DIR/comparison.csv   one row per matched rate (comparison_csv_header())
///   DIR/eta_rev_experiment.csv, DIR/eta_rev_simulation.csv  results/eta_rev_curve.hpp's
///       matched curves, the (experimental) rate of each row in shear_rate_1_per_s
/// Viscosities are relative (eta / eta0); differences are simulation - experiment with the two
/// standard errors added in quadrature (the two sides are independent measurements).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "reversal/analysis.hpp"

namespace shearrev::results {

inline constexpr const char* kComparisonSchema = "shearrev.comparison.v1";

/// One side of a comparison at one rate: the read-off of an experiment's input at one rate, or
/// of one simulated run.
struct ReadoffPoint {
  std::string path;             ///< the input's result directory, or the run directory
  double rate_1_per_s = 0.0;    ///< the shear rate [1/s] (a simulation's in its SI units)
  double stress_Pa = 0.0;       ///< experiment: eta_inf eta0 rate [Pa]
  double stress_reduced = 0.0;  ///< simulation: eta_inf (rate / gammadot0) / (6 pi) [F_CL / a^2]
  double eta_H = 0.0, eta_H_stderr = 0.0;
  double eta_inf = 0.0, eta_inf_stderr = 0.0;
  double eta_C = 0.0, eta_C_stderr = 0.0;
  std::vector<reversal::ReversalCurve> curve;  ///< eta_rev(gamma) of this side
  /// The read-off values of `summary` (stresses and curve are the caller's).
  [[nodiscard]] static ReadoffPoint of(const reversal::ReversalSummary& summary, std::string path,
                                       double rate_1_per_s);
};

/// A value of the difference: simulation - experiment, errors in quadrature.
struct Difference {
  double eta_H = 0.0, eta_H_stderr = 0.0;
  double eta_inf = 0.0, eta_inf_stderr = 0.0;
  double eta_C = 0.0, eta_C_stderr = 0.0;
  [[nodiscard]] static Difference of(const ReadoffPoint& simulation,
                                     const ReadoffPoint& experiment);
};

struct MatchedRate {
  ReadoffPoint experiment;
  ReadoffPoint simulation;
  double stress_reduced = 0.0;  ///< the experiment's stress / sigma0
  Difference difference;
};

struct Pairing {
  std::vector<MatchedRate> rates;     ///< in the experiment's order
  std::vector<std::string> warnings;  ///< unmatched points of either side
};

/// Pairs each experimental point (stress_Pa) with the simulated point (stress_reduced) nearest
/// in ln(reduced stress) at sigma0_Pa [Pa] if within a factor `tolerance` (> 1); a simulated
/// point may serve several experimental ones. Unmatched points of either side are warnings.
[[nodiscard]] Pairing pair_by_reduced_stress(std::span<const ReadoffPoint> experiment,
                                             std::span<const ReadoffPoint> simulation,
                                             double sigma0_Pa, double tolerance);

/// comparison.json "stress_scale".
struct StressScale {
  double sigma0_Pa = 0.0;         ///< [Pa]
  double sigma0_Pa_stderr = 0.0;  ///< [Pa] (0 when given)
  double critical_load_N = 0.0;   ///< F_CL [N] (NaN when fitted without a radius)
  double radius_m = 0.0;          ///< a [m]
  std::string source;             ///< "given" or "fitted"
};

/// Everything `compare` writes.
struct Comparison {
  std::string experiment_path;
  std::vector<std::string> experiment_inputs;
  std::string simulation_path;
  std::vector<std::string> simulation_runs;
  StressScale stress_scale;
  std::vector<MatchedRate> rates;
  std::vector<std::string> warnings;
  double match_tolerance = 1.5;  ///< provenance.match.tolerance_factor
  nlohmann::json reversal_options = nlohmann::json::object();  ///< the experiment's options
  std::string tool_version;
};

[[nodiscard]] nlohmann::json comparison_json(const Comparison& c);
/// Its "provenance" with the tool version inside, for display.
[[nodiscard]] nlohmann::json comparison_provenance_json(const Comparison& c);
/// The header line of comparison.csv (with its line end).
[[nodiscard]] std::string comparison_csv_header();
[[nodiscard]] std::string comparison_csv(const Comparison& c);
/// The four files into `dir` (which must exist), each atomically.
[[nodiscard]] Status write_comparison(const std::filesystem::path& dir, const Comparison& c);
/// comparison.json of `dir` read back (the sides without their curves: the matched-curve files
/// are read by read_matched_curves; comparison.csv holds nothing the JSON does not). Errors
/// are one line naming the file and the key.
[[nodiscard]] Expected<Comparison> read_comparison(const std::filesystem::path& dir);
[[nodiscard]] Expected<Comparison> parse_comparison(const nlohmann::json& j,
                                                    const std::string& file);

}  // namespace shearrev::results
