#pragma once
/// What the summary.json files of `shearrev eta0`, `mastercurve` and `onset` share (their own
/// layouts are in results/eta0_fit.hpp, master_curve.hpp and onset_fit.hpp): the points a
/// log-log fit leaves out, the provenance block, and (internal to lib/results) the fitted
/// parameters {name: {value, stderr, unit, fixed}} and the solver summary.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/status.hpp"
#include "fit/fit_result.hpp"
#include "flow/flow_curve.hpp"

namespace shearrev::results {

/// One entry of states[].non_positive (eta0, onset) or states[].left_out (mastercurve): the
/// points of a state left out of a log-log fit for one quantity.
/// JSON: {[block,] [quantity,] channel, condition, n_points, points}.
struct LeftOutPoints {
  std::string block;     ///< mastercurve: the block or state; "" = the key is not written
  std::string quantity;  ///< "stress", "viscosity", ...; "" = not written (mastercurve, free)
  std::optional<std::string> channel;  ///< the channel's name; null when unknown
  std::string condition;               ///< "<= 0", "not finite", "<= 0 or not finite"
  std::vector<std::size_t> points;     ///< indices into the state's points
};

/// The points of a flagged curve a log-log fit leaves out for a non-positive or non-finite
/// value: one entry per quantity that has any (stress, viscosity, shear rate <= 0; any not
/// finite), in that order; empty when none.
[[nodiscard]] std::vector<LeftOutPoints> non_positive_points(const flow::FlowCurve& flagged);

/// summary.json "provenance" of the flow commands: {tool, tool_version, inputs, options}.
struct FlowProvenance {
  std::string tool = "shearrev";
  std::string tool_version;  ///< the writing binary's version
  /// [{path, sha256, kind, format, n_states | n_rows}] as the command read its inputs
  nlohmann::json inputs = nlohmann::json::array();
  nlohmann::json options = nlohmann::json::object();  ///< the command's effective options
  /// The (path, sha256) of every input, for display.
  [[nodiscard]] std::vector<std::pair<std::string, std::string>> input_files() const;
};
/// Its JSON, for the files and for display.
[[nodiscard]] nlohmann::json flow_provenance_json(const FlowProvenance& p);
/// The provenance of a result made now: this binary's version, `inputs`, `options`.
[[nodiscard]] FlowProvenance flow_provenance(nlohmann::json inputs, nlohmann::json options);

namespace detail {

/// A parameter name as the file spells it (`shearrev eta0` names VFT's "A_Pa_s" "A").
using NameMap = std::function<std::string(const std::string&)>;

[[nodiscard]] nlohmann::json left_out_json(const std::vector<LeftOutPoints>& points);
[[nodiscard]] Status read_left_out(const nlohmann::json& j, const std::string& where,
                                   std::vector<LeftOutPoints>& out);
/// {name: {value, stderr (null when unknown), unit, fixed}}.
[[nodiscard]] nlohmann::json parameters_json(const std::vector<fit::FittedParameter>& params,
                                             const NameMap& to_file = {});
/// The inverse; `from_file` maps a file name back to the library's.
[[nodiscard]] Status read_parameters(const nlohmann::json& j, const std::string& where,
                                     std::vector<fit::FittedParameter>& out,
                                     const NameMap& from_file = {});
/// {termination, converged, iterations, final_cost} and, unless `brief`, initial_cost and
/// message.
[[nodiscard]] nlohmann::json solver_json(const fit::SolverSummary& s, bool brief);
[[nodiscard]] Status read_solver(const nlohmann::json& j, const std::string& where,
                                 fit::SolverSummary& s);
[[nodiscard]] nlohmann::json provenance_json(const FlowProvenance& p);
/// j["provenance"], when present, into `p`; `file` names the file in errors.
[[nodiscard]] Status read_provenance(const nlohmann::json& j, const std::string& file,
                                     std::optional<FlowProvenance>& p);
/// Creates `dir` when missing and writes each (file name, content) atomically, in order.
[[nodiscard]] Status write_files(const std::filesystem::path& dir,
                                 const std::vector<std::pair<std::string, std::string>>& files);
/// Calls `each(element, "<prefix><key>[i]")` for every element of j[key] (none when absent); an
/// Error when j[key] is not an array. `prefix` is "file: " or "file: path.", for the messages.
template <class Each>
[[nodiscard]] Status read_array(const nlohmann::json& j, const char* key, const std::string& prefix,
                                Each each) {
  const auto it = j.find(key);
  if (it == j.end()) return Status::ok();
  if (!it->is_array()) {
    return make_error(ErrorCode::kParse, "{}{}: not an array", prefix, key);
  }
  for (std::size_t i = 0; i < it->size(); ++i) {
    SHEARREV_RETURN_IF_ERROR(each((*it)[i], prefix + key + "[" + std::to_string(i) + "]"));
  }
  return Status::ok();
}
/// Reads and parses a JSON file; `what` names the expected content in errors.
[[nodiscard]] Expected<nlohmann::json> read_json_file(const std::string& file, const char* what);
/// Error unless j is an object whose "schema" (when present) is `schema`.
[[nodiscard]] Status check_schema(const nlohmann::json& j, const std::string& file,
                                  const char* schema, bool required);

}  // namespace detail
}  // namespace shearrev::results
