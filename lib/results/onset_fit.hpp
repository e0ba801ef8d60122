#pragma once
/// The outputs of `shearrev onset` (a contract: the report and lab scripts read them; keys and
/// columns keep their names), written and read back here only:
///   DIR/onset.csv       temperature_C,sigma_star_Pa,sigma_star_Pa_stderr,onset_stress_Pa,
///                       onset_stress_Pa_stderr[,sigma0_Pa,sigma0_Pa_stderr,critical_load_N,
///                       critical_load_N_stderr]: one row per state; empty cell = not found /
///                       not finite (onset not inside the data, no radius, no temperature)
///   DIR/fit_curve.csv   temperature_C,stress_Pa,eta_r,eta_r_stderr,eta_r_model,residual,flags:
///                       every point of every state (eta_r_stderr with the eta0(T) stderr in
///                       quadrature), the fitted Wyart-Cates model at its stress, residual =
///                       ln eta_r - ln eta_r_model (empty for flagged points), flags =
///                       FlowPointFlag bits (0 = fitted)
///   DIR/model_curve.csv temperature_C,stress_Pa,eta_r_model: the fitted curve on 100
///                       log-spaced stresses over each state's fitted range
///   DIR/summary.json    schema shearrev.onset.v1: states[] {label, temperature_C, eta0_Pa_s,
///                       eta0_source, eta0_relative_stderr, eta0_uncertainty {method,
///                       relative_stderr, propagated_into}, n_points, n_usable, non_positive,
///                       wyart_cates {form, volume_fraction, parameters, rms_ln_residual,
///                       n_points, n_flagged, solver, starts[], starts_disagree, warnings},
///                       onset {method, found, onset_stress_Pa, onset_stress_Pa_stderr,
///                       minimum_viscosity_stress_Pa, bootstrap_found_fraction, note},
///                       simulation {sigma0_Pa, ..., solver, warnings} with a simulated curve},
///                       warnings, provenance
/// Stresses in Pa, viscosities relative (eta / eta0). Numbers that are not finite are written
/// as null and read back as NaN.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "fit/onset_stress.hpp"
#include "fit/simulation_match.hpp"
#include "fit/wyart_cates_fit.hpp"
#include "flow/flow_curve.hpp"
#include "results/flow_fields.hpp"

namespace shearrev::results {

inline constexpr const char* kOnsetSchema = "shearrev.onset.v1";

/// One temperature state: its eta_r(sigma), the Wyart-Cates fit, the onset read from the data
/// and (with a simulated curve) the stress scale.
struct OnsetState {
  std::string label;
  double temperature_C = 0.0;         ///< [degC]
  double eta0_Pa_s = 0.0;             ///< the solvent viscosity eta_r was made with [Pa s]
  std::string eta0_source;            ///< where it came from, in words
  double eta0_relative_stderr = 0.0;  ///< delta eta0 / eta0 [-]
  std::string eta0_uncertainty_method = "none";
  std::size_t n_points = 0, n_usable = 0;
  std::vector<LeftOutPoints> non_positive;
  fit::WyartCatesFit wyart_cates;         ///< form, parameters, residual, solver, starts, warnings
  std::optional<double> volume_fraction;  ///< phi [-] when given
  std::string onset_method;               ///< how the onset was read (onset_method_text)
  fit::OnsetStress onset;
  std::optional<fit::SimulationMatch> simulation;

  /// The state's curve-derived fields (label, T, eta0 and its stderr, point counts).
  void set_curve(const flow::RelativeViscosityCurve& curve);
};

/// "first upward crossing of d ln eta_r / d ln sigma = <threshold>".
[[nodiscard]] std::string onset_method_text(double slope_threshold);

struct OnsetSummary {
  std::vector<OnsetState> states;
  std::vector<std::string> warnings;
  std::optional<FlowProvenance> provenance;
};

/// What the CSV files are made of besides the summary: each state's eta_r(sigma), in order.
struct OnsetRun {
  OnsetSummary summary;
  std::vector<flow::RelativeViscosityCurve> curves;
};

[[nodiscard]] nlohmann::json onset_state_json(const OnsetState& s);
[[nodiscard]] nlohmann::json onset_summary_json(const OnsetSummary& s);
[[nodiscard]] std::string onset_csv(const OnsetSummary& s);
[[nodiscard]] std::string onset_fit_curve_csv(const OnsetRun& run);
[[nodiscard]] std::string onset_model_curve_csv(const OnsetRun& run);
/// The four files into `dir` (created when missing), each atomically.
[[nodiscard]] Status write_onset(const std::filesystem::path& dir, const OnsetRun& run);

/// The summary from its JSON; `file` names it in errors (a missing key keeps its default, a
/// key of the wrong type is a one-line error naming the file and the key).
[[nodiscard]] Expected<OnsetSummary> parse_onset_summary(const nlohmann::json& j,
                                                         const std::string& file);
/// DIR/summary.json (schema shearrev.onset.v1).
[[nodiscard]] Expected<OnsetSummary> read_onset(const std::filesystem::path& dir);

}  // namespace shearrev::results
