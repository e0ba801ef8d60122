#pragma once
/// flowcurve.csv of `shearrev sweep` (a contract: the report, `onset --sim` and lab scripts read
/// it): the swept keys, one column each in the sweep's order, then kSweepFlowCurveColumns, one
/// row per steady result of every successful run (reduced units, lib/sim/units.hpp). The column
/// list is the one place the names live; lib/runs' sweep gather writes it, the report reads it
/// here.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/status.hpp"
#include "sim/protocol.hpp"

namespace shearrev::results {

inline constexpr const char* kSweepFlowCurveFile = "flowcurve.csv";

/// The columns after the swept keys, each with the steady field behind it, in file order.
using SteadyField = double sim::SteadyStateResult::*;
inline constexpr std::pair<const char*, SteadyField> kSweepFlowCurveColumns[] = {
    {"shear_rate_reduced", &sim::SteadyStateResult::shear_rate},
    {"stress_reduced", &sim::SteadyStateResult::stress_reduced},
    {"eta_r", &sim::SteadyStateResult::eta_r},
    {"eta_r_stderr", &sim::SteadyStateResult::eta_r_stderr},
    {"eta_hydro", &sim::SteadyStateResult::eta_hydro},
    {"eta_contact", &sim::SteadyStateResult::eta_contact},
    {"eta_repulsion", &sim::SteadyStateResult::eta_repulsion},
    {"contact_number", &sim::SteadyStateResult::contact_number},
    {"frictional_contact_number", &sim::SteadyStateResult::frictional_contact_number},
    {"eta_hydro_stderr", &sim::SteadyStateResult::eta_hydro_stderr},
    {"eta_contact_stderr", &sim::SteadyStateResult::eta_contact_stderr},
    {"eta_contact_dashpot", &sim::SteadyStateResult::eta_contact_dashpot},
    {"max_overlap", &sim::SteadyStateResult::max_overlap}};
/// The first columns every flowcurve.csv has; the later ones came with later versions (a file
/// without them reads NaN there).
inline constexpr std::size_t kSweepFlowCurveRequiredColumns = 7;

/// One row of flowcurve.csv.
struct SweepFlowCurveRow {
  /// The swept keys before the steady columns, (name, cell as written), in column order.
  std::vector<std::pair<std::string, std::string>> keys;
  sim::SteadyStateResult steady;  ///< the fields of kSweepFlowCurveColumns
};

/// DIR/flowcurve.csv. Errors name the file, the line and the column.
[[nodiscard]] Expected<std::vector<SweepFlowCurveRow>> read_sweep_flow_curve(
    const std::filesystem::path& dir);

/// The curve a row belongs to: "key=value,..." of its swept keys other than the shear rate
/// ("" when the rate is the only key).
[[nodiscard]] std::string sweep_curve_name(const SweepFlowCurveRow& row);

}  // namespace shearrev::results
