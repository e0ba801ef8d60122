#pragma once
/// What the flow-curve commands (`eta0`, `mastercurve`, `onset`) share: reading FILE... into
/// flow curves (any format lib/io reads, plus the rates.csv of `shearrev reversal` or a reversal
/// output directory holding one), provenance JSON, the solvent model of an `eta0` summary.json,
/// and writing a set of outputs only after everything has been computed.
///
/// Output contract shared by the three commands: the output directory is checked before any
/// work (its nearest existing ancestor must be a writable directory), every output is computed
/// in memory first, then each file is written atomically; on any error nothing is written.
/// No output contains NaN: CSV cells are empty and JSON values null where a number is not
/// finite, with a warning.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/status.hpp"
#include "fit/eta0_fit.hpp"
#include "flow/flow_curve.hpp"
#include "flow/flow_table.hpp"
#include "flow/rates_source.hpp"

namespace shearrev::app {

/// A number for JSON, or null when it is not finite.
[[nodiscard]] nlohmann::json json_number(double v);
/// A number for CSV with 10 significant digits, or "" when it is not finite.
[[nodiscard]] std::string csv_number(double v);
/// A CSV field, quoted when it holds a comma, quote or newline.
[[nodiscard]] std::string csv_text(const std::string& s);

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

/// Adds --temperatures and --block-temperature to a flow command.
void add_block_temperature_options(CLI::App* sub, BlockTemperatures& temperatures);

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

/// The points of a flagged curve a log-log fit leaves out for a non-positive or non-finite
/// value, for summary.json: [{quantity, channel, condition, n_points, points: [indices]}]
/// (one entry per quantity that has any; empty array when none).
[[nodiscard]] nlohmann::json non_positive_json(const flow::FlowCurve& flagged);

/// --strict: an Error naming the state, the counts and channels when the flagged curve has
/// non-positive or non-finite points (without --strict they are left out with a warning).
[[nodiscard]] Status strict_check(const flow::FlaggedCurve& flagged);

/// The shared provenance block: tool_version, inputs (with sha256), the effective options.
[[nodiscard]] nlohmann::json provenance_json(const nlohmann::json& inputs,
                                             const nlohmann::json& options);

/// Fails (without creating anything) when `dir` could not be created or written.
[[nodiscard]] Status check_output_directory(const std::filesystem::path& dir);

/// Creates `dir` and writes each (file name, content) atomically, in order.
[[nodiscard]] Status write_outputs(const std::filesystem::path& dir,
                                   const std::vector<std::pair<std::string, std::string>>& files);

/// The eta0(T) model of a `shearrev eta0` summary.json (schema shearrev.eta0.v1): model,
/// parameters (VFT's "A" is the library's "A_Pa_s"), T_ref_C and, when present, the covariance
/// {names, matrix} of the free parameters. Errors name the file and key.
[[nodiscard]] Expected<fit::Eta0Fit> load_solvent_model(const std::filesystem::path& path);

/// Where the eta0 uncertainty of eta_r = eta / eta0 comes from, for summary.json.
struct Eta0Uncertainty {
  double relative_stderr = 0.0;  ///< delta eta0 / eta0 [-], >= 0
  std::string method;            ///< how it was obtained ("none" when not known)
};
/// The relative eta0 stderr at `temperature_C`: from the solvent model (delta method with its
/// covariance, else its stderrs without correlations) or from --eta0-stderr / --eta0; method
/// "none" (0) when neither gives one (a warning is added then).
[[nodiscard]] Eta0Uncertainty eta0_uncertainty(const fit::Eta0Fit* solvent,
                                               std::optional<double> eta0_Pa_s,
                                               std::optional<double> eta0_stderr_Pa_s,
                                               double temperature_C,
                                               std::vector<std::string>& warnings);

/// Parameters as JSON {name: {value, stderr, unit, fixed}} (stderr null when unknown).
[[nodiscard]] nlohmann::json parameters_json(const std::vector<fit::FittedParameter>& params);

}  // namespace shearrev::app
