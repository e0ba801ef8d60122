#pragma once
/// The outputs of `shearrev eta0` (a contract: `onset --solvent`, `mastercurve --physics
/// --solvent`, the report and lab scripts read them; keys and columns keep their names), written
/// and read back here only, one key list per struct driving both:
///   DIR/eta0.csv         temperature_C,eta0_Pa_s,eta0_Pa_s_stderr,n_points: one row per state,
///                        [degC], the plateau [Pa s], its stderr [Pa s], usable points
///   DIR/model_curve.csv  temperature_C,eta0_model_Pa_s: the fitted model on 101 evenly spaced
///                        temperatures over the measured range (no row where it is undefined)
///   DIR/summary.json     schema shearrev.eta0.v1: model, parameters {name: {value, stderr, unit,
///                        fixed}} (Arrhenius: Ea_over_R_K [K], eta_ref_Pa_s [Pa s] at T_ref_C;
///                        VFT: A [Pa s], B_K, T0_K; WLF: eta_ref_Pa_s, C1, C2_K, T_ref_C; Cheng:
///                        glycerol_mass_fraction), T_ref_C [degC] (null for VFT, Cheng),
///                        rms_ln_residual, covariance {names, matrix} of the free parameters (or
///                        null), plateau, n_temperatures, states[] (label, temperature_C,
///                        eta0_Pa_s, eta0_Pa_s_stderr, n_points, n_flagged, flags {counts},
///                        non_positive, plateau, plateau_rate_range_1_per_s [lo, hi],
///                        n_plateau_points, torque_floor_N_m, relative_noise, absolute_noise_Pa,
///                        plateau_selection, offset_Pa, offset_Pa_stderr, torque_offset_N_m,
///                        ln_residual), solver {termination, converged, iterations, final_cost},
///                        warnings, provenance
/// Numbers that are not finite are written as null and read back as NaN.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "fit/eta0_fit.hpp"
#include "flow/flow_curve.hpp"
#include "results/flow_fields.hpp"

namespace shearrev::results {

inline constexpr const char* kEta0Schema = "shearrev.eta0.v1";

/// One temperature state of the fit.
struct Eta0State {
  fit::PlateauViscosity plateau;
  /// How its points were flagged (null for plateaus given as numbers, e.g. from Python).
  std::optional<flow::FlagSummary> flags;
  /// The points left out for a non-positive or non-finite value (null as `flags`).
  std::optional<std::vector<LeftOutPoints>> non_positive;
};

/// Everything summary.json holds. `fit.ln_residuals[i]` is states[i]'s ln residual.
struct Eta0Summary {
  fit::Eta0Fit fit;
  std::vector<Eta0State> states;
  std::string plateau;  ///< the --plateau asked for ("" = null: plateaus given as numbers)
  std::vector<std::string> warnings;
  std::optional<FlowProvenance> provenance;  ///< absent in Python's to_dict()
};

/// The contract name of a parameter (VFT's prefactor "A_Pa_s" is "A" in the files).
[[nodiscard]] std::string eta0_contract_name(fit::Eta0ModelKind model, const std::string& name);

[[nodiscard]] nlohmann::json eta0_summary_json(const Eta0Summary& s);
[[nodiscard]] std::string eta0_csv(const Eta0Summary& s);
[[nodiscard]] std::string eta0_model_curve_csv(const Eta0Summary& s);
/// The three files into `dir` (created when missing), each atomically.
[[nodiscard]] Status write_eta0(const std::filesystem::path& dir, const Eta0Summary& s);

/// The summary from its JSON; `file` names it in errors. "model" and "parameters" are
/// required (a file without "schema" is accepted: hand-written solvent models); other keys
/// missing keep their defaults; a key of the wrong type is a one-line error naming the file
/// and the key.
[[nodiscard]] Expected<Eta0Summary> parse_eta0_summary(const nlohmann::json& j,
                                                       const std::string& file);
/// DIR/summary.json, or `path` itself when it is a file.
[[nodiscard]] Expected<Eta0Summary> read_eta0(const std::filesystem::path& path);

/// The eta0(T) model of a `shearrev eta0` summary.json, checked to have every parameter its
/// model needs (the error names the file, the parameter and the model).
[[nodiscard]] Expected<fit::Eta0Fit> read_solvent_model(const std::filesystem::path& file);

}  // namespace shearrev::results
