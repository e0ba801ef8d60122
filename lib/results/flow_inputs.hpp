#pragma once
/// The inputs of the flow-curve results (`shearrev eta0`, `mastercurve`, `onset`, and the Python
/// module's eta0_fit, master_curve and onset_fit): FILE... read into flow curves (any format
/// lib/io reads, plus the rates.csv of `shearrev reversal` or a reversal output directory
/// holding one) with their provenance, block temperatures given by the user, the free mode's
/// channel states, a state made relative with eta0(T) and the eta0 uncertainty, and the
/// simulated flow curve of `onset --sim`. Errors name the file and the place; warnings are
/// returned, never printed. The messages name the command-line options the values come from
/// (--temperatures, --block-temperature, --strict), as users meet them there.
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/dataset.hpp"
#include "core/status.hpp"
#include "fit/eta0_fit.hpp"
#include "fit/simulation_match.hpp"
#include "flow/flow_curve.hpp"
#include "flow/flow_table.hpp"
#include "flow/master_curve.hpp"
#include "flow/rates_source.hpp"
#include "results/flow_fields.hpp"

namespace shearrev::results {

/// Everything read from the command's inputs.
struct FlowInputs {
  std::vector<flow::FlowCurve> curves;                  ///< every state of every flow-curve file
  std::vector<flow::ReversalRatesTable> rates;          ///< every reversal rates.csv
  nlohmann::json provenance = nlohmann::json::array();  ///< [{path, sha256, kind, n_states}]
  std::vector<std::string> warnings;
};

/// Temperatures the user gives to blocks (`--temperatures T1,T2,...` in block order over every
/// flow-curve input, `--block-temperature NAME=T`, repeatable), for files whose blocks carry
/// none (a wide X,Y table named `0.68,,0.70,,`) or carry a wrong one. They replace whatever
/// the file says (flow::kTemperatureOverrideProperty) [degC].
struct BlockTemperatures {
  std::vector<double> in_block_order;  ///< one per block of every input, in order; empty = none
  std::vector<std::string> by_name;    ///< "NAME=T" (NAME a block name, exact)
  [[nodiscard]] bool empty() const { return in_block_order.empty() && by_name.empty(); }
};

/// Sets the override property on the blocks of `datasets` (in order). Errors: a count that is
/// not the number of blocks (listing them), NAME=T that is not of that form, a NAME that no
/// block has (listing the blocks), a temperature that is not finite or below absolute zero.
[[nodiscard]] Status assign_block_temperatures(std::vector<Dataset*>& datasets,
                                               const BlockTemperatures& temperatures);

/// Reads every input: a directory means DIR/rates.csv; a file whose first line is a rates.csv
/// header is a reversal result; anything else goes through io::read_any, the block
/// temperatures, and flow::flow_curves_from_dataset with `names`. Errors name the file and the
/// place.
[[nodiscard]] Expected<FlowInputs> read_flow_inputs(const std::vector<std::string>& paths,
                                                    const flow::FlowChannelNames& names,
                                                    const BlockTemperatures& temperatures = {});

/// `mastercurve`'s free states: channels `names` (x, y and an optional y2; "" = none) of every
/// block of every input, the block temperatures (`--temperatures`), same-temperature blocks
/// merged (flow::merge_same_temperature of ShiftStates). Points with a value <= 0 or not
/// finite are left out with a warning per block naming the counts and channels, or (`strict`)
/// an Error naming the first. A block without a chosen channel or a temperature is skipped with
/// a warning; a file without any usable block is an Error.
struct ChannelStates {
  std::vector<flow::ShiftState> states;
  std::vector<std::vector<LeftOutPoints>> left_out;  ///< per state
  nlohmann::json inputs = nlohmann::json::array();   ///< [{path, sha256, format}]
  std::vector<std::string> warnings;
};
[[nodiscard]] Expected<ChannelStates> read_channel_states(const std::vector<std::string>& paths,
                                                          const std::array<std::string, 3>& names,
                                                          bool strict,
                                                          const BlockTemperatures& temperatures);

/// --strict: an Error naming the state, the counts and channels when the flagged curve has
/// non-positive or non-finite points (without --strict they are left out with a warning).
[[nodiscard]] Status strict_check(const flow::FlaggedCurve& flagged);

/// Where the eta0 uncertainty of eta_r = eta / eta0 comes from, for summary.json.
struct Eta0Uncertainty {
  double relative_stderr = 0.0;  ///< delta eta0 / eta0 [-], >= 0
  std::string method;            ///< how it was obtained ("none" when not known)
};

/// The solvent viscosity of `onset` and `mastercurve --physics`: a constant (--eta0,
/// --eta0-stderr) or the model of an `eta0` summary.json (--solvent).
struct SolventViscosity {
  std::optional<double> eta0_Pa_s;         ///< [Pa s]
  std::optional<double> eta0_stderr_Pa_s;  ///< [Pa s]
  const fit::Eta0Fit* model = nullptr;     ///< --solvent's, when given
  std::string model_path;                  ///< its file
};

/// `onset --sim`: a simulated flow curve, columns stress_reduced, eta_r and optionally
/// eta_r_stderr, eta_hydro, eta_contact of the first table of any file lib/io reads.
[[nodiscard]] Expected<fit::SimulatedFlowCurve> read_simulated_flow_curve(const std::string& path);

/// One flow-curve state made relative: flagged, eta_r = eta / eta0(T).
struct RelativeState {
  flow::RelativeViscosityCurve curve;
  std::vector<LeftOutPoints> non_positive;  ///< the points left out, for summary.json
  Eta0Uncertainty uncertainty;
  std::string eta0_source;     ///< "--eta0 X Pa s" or "<model> model of FILE at T C"
  double temperature_C = 0.0;  ///< the state's [degC] (NaN when unknown and not needed)
};
/// Flags `state`'s points (`strict`: non-positive or non-finite points are an Error; else their
/// warnings are added), finds eta0 at its temperature (needed with a model, or when
/// `require_temperature`) and its relative stderr, and divides.
[[nodiscard]] Expected<RelativeState> relative_state(const flow::FlowCurve& state,
                                                     const flow::FlagOptions& flag_options,
                                                     bool strict, const SolventViscosity& solvent,
                                                     bool require_temperature,
                                                     std::vector<std::string>& warnings);
/// `onset`'s states: every flow-curve state of `inputs` (within 0.5 K merged) made relative
/// (relative_state; a temperature is needed only with a model), then the states of every
/// reversal rates table (flow::reversal_relative_curves of `component`; each row's own eta0;
/// rows with a non-positive or non-finite value flagged with a warning, or with `strict` an
/// Error).
[[nodiscard]] Expected<std::vector<RelativeState>> relative_states(
    const FlowInputs& inputs, flow::ReversalComponent component,
    const flow::FlagOptions& flag_options, bool strict, const SolventViscosity& solvent,
    std::vector<std::string>& warnings);
/// The relative eta0 stderr at `temperature_C`: from the solvent model (delta method with its
/// covariance, else its stderrs without correlations) or from --eta0-stderr / --eta0; method
/// "none" (0) when neither gives one (a warning is added then).
[[nodiscard]] Eta0Uncertainty eta0_uncertainty(const fit::Eta0Fit* solvent,
                                               std::optional<double> eta0_Pa_s,
                                               std::optional<double> eta0_stderr_Pa_s,
                                               double temperature_C,
                                               std::vector<std::string>& warnings);

}  // namespace shearrev::results
