#include "results/sweep_flow_curve.hpp"

#include <limits>

#include "results/table.hpp"

namespace shearrev::results {

Expected<std::vector<SweepFlowCurveRow>> read_sweep_flow_curve(const std::filesystem::path& dir) {
  SHEARREV_ASSIGN_OR_RETURN(const Table table, read_table(dir / kSweepFlowCurveFile));
  std::vector<SweepFlowCurveRow> rows(table.rows.size());
  std::size_t k = 0;
  for (const auto& [column, field] : kSweepFlowCurveColumns) {
    const bool required = k++ < kSweepFlowCurveRequiredColumns;
    if (!required && !table.has_column(column)) {
      for (auto& r : rows) r.steady.*field = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    SHEARREV_ASSIGN_OR_RETURN(const std::vector<double> values, table.numbers(column));
    for (std::size_t r = 0; r < rows.size(); ++r) rows[r].steady.*field = values[r];
  }
  // The swept keys: every column before the first steady one.
  const std::string first = kSweepFlowCurveColumns[0].first;
  for (std::size_t c = 0; c < table.columns.size() && table.columns[c] != first; ++c) {
    for (std::size_t r = 0; r < rows.size(); ++r) {
      rows[r].keys.emplace_back(table.columns[c], table.rows[r][c]);
    }
  }
  return rows;
}

std::string sweep_curve_name(const SweepFlowCurveRow& row) {
  std::string name;
  for (const auto& [key, value] : row.keys) {
    if (key == "shear_rate" || key == "shear_rates") continue;  // the rate axis
    if (!name.empty()) name += ',';
    name.append(key).append("=").append(value);
  }
  return name;
}

}  // namespace shearrev::results
