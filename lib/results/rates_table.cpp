#include "results/rates_table.hpp"

#include <fmt/format.h>

#include <array>

#include "core/atomic_file.hpp"
#include "core/dataset.hpp"  // printable_name: cells may hold line ends
#include "results/format.hpp"
#include "results/table.hpp"

namespace shearrev::results {

std::string rates_csv(const std::vector<const ReversalRun*>& runs) {
  std::string out;
  for (std::string_view c : kRatesTableColumns) {
    out += out.empty() ? "" : ",";
    out += c;
  }
  out += '\n';
  for (const ReversalRun* run : runs) {
    const std::string name = csv_field(run->input_path);
    const std::string temperature =
        run->eta0.temperature_C ? csv_cell(*run->eta0.temperature_C) : std::string();
    // One row per rate present in the file (one row for the usual single-rate file).
    for (const auto& s : run->result.by_rate) {
      out +=
          fmt::format("{},{},{},{},{},{},{},{},{},{},{}\n", name, temperature,
                      csv_cell(run->eta0.eta0_Pa_s), csv_cell(s.shear_rate_1_per_s), s.n_reversals,
                      csv_cell(s.eta_inf), csv_cell(s.eta_inf_stderr), csv_cell(s.eta_H),
                      csv_cell(s.eta_H_stderr), csv_cell(s.eta_C), csv_cell(s.eta_C_stderr));
    }
  }
  return out;
}

bool looks_like_rates_table(std::string_view bytes) {
  if (bytes.substr(0, 3) == "\xEF\xBB\xBF") bytes.remove_prefix(3);
  const std::string_view first = bytes.substr(0, bytes.find('\n'));
  return first.substr(0, 6) == "input," && first.find("eta_inf") != std::string_view::npos &&
         first.find("shear_rate_1_per_s") != std::string_view::npos;
}

Expected<flow::ReversalRatesTable> parse_rates_table(std::string_view bytes,
                                                     std::string_view file_name) {
  const std::string file(file_name);
  SHEARREV_ASSIGN_OR_RETURN(const Table table, parse_table(bytes, file));
  std::array<std::size_t, kRatesTableColumns.size()> index{};
  for (std::size_t k = 0; k < kRatesTableColumns.size(); ++k) {
    const auto found = table.column_index(kRatesTableColumns[k]);
    if (!found) {
      std::string have;
      for (const auto& c : table.columns) have += (have.empty() ? "" : ", ") + printable_name(c);
      return make_error(ErrorCode::kNotFound,
                        "{}:{}: column '{}' not found; the header has: {} (expected the "
                        "rates.csv of `shearrev reversal`)",
                        file, table.header_line, kRatesTableColumns[k], have);
    }
    index[k] = *found;
  }
  // Every numeric column at once (empty cell = NaN); the first bad cell is the error.
  std::array<std::vector<double>, kRatesTableColumns.size()> v;
  for (std::size_t k = 1; k < kRatesTableColumns.size(); ++k) {
    if (k == 4) continue;  // n_reversals: a count
    SHEARREV_ASSIGN_OR_RETURN(v[k], table.numbers(kRatesTableColumns[k]));
  }
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<std::size_t> n_reversals,
                            table.counts(kRatesTableColumns[4]));
  flow::ReversalRatesTable out;
  out.path = file;
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    flow::ReversalRate row;
    row.line = table.row_lines[r];
    row.input = table.rows[r][index[0]];
    row.temperature_C = v[1][r];
    row.eta0_Pa_s = v[2][r];
    row.shear_rate_1_per_s = v[3][r];
    row.n_reversals = n_reversals[r];
    row.eta_inf = v[5][r];
    row.eta_inf_stderr = v[6][r];
    row.eta_H = v[7][r];
    row.eta_H_stderr = v[8][r];
    row.eta_C = v[9][r];
    row.eta_C_stderr = v[10][r];
    out.rows.push_back(std::move(row));
  }
  return out;
}

Expected<flow::ReversalRatesTable> read_rates_table(const std::filesystem::path& file) {
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(file));
  return parse_rates_table(bytes, file.string());
}

}  // namespace shearrev::results
