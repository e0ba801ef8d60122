#include "results/rates_table.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>

#include "core/atomic_file.hpp"
#include "core/dataset.hpp"  // printable_name: cells may hold line ends
#include "results/format.hpp"
#include "results/table.hpp"

namespace shearrev::results {
namespace {

/// A cell as a double: "" (and "nan", "null" in any case) = NaN, else a full decimal number.
Expected<double> parse_cell(const std::string& cell, std::string_view file, std::size_t line,
                            std::string_view column) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (cell.empty()) return kNaN;
  std::string lower = cell;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "nan" || lower == "null") return kNaN;
  double v = 0.0;
  const char* begin = cell.data();
  const char* end = cell.data() + cell.size();
  if (*begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, v);
  if (ec != std::errc() || ptr != end) {
    return make_error(ErrorCode::kParse, "{}:{}: column '{}': '{}' is not a number", file, line,
                      column, printable_name(cell));
  }
  return v;
}

}  // namespace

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
  auto parsed = parse_table(bytes, file);
  if (!parsed) {
    if (parsed.error().message.find("empty table") != std::string::npos) {
      return make_error(ErrorCode::kParse, "{}: empty; expected a rates.csv header line ({}, ...)",
                        file, kRatesTableColumns[0]);
    }
    return parsed.error();
  }
  const Table& table = *parsed;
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
  flow::ReversalRatesTable out;
  out.path = file;
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    const std::vector<std::string>& cells = table.rows[r];
    const std::size_t line = table.row_lines[r];
    flow::ReversalRate row;
    row.line = line;
    row.input = cells[index[0]];
    std::array<double, kRatesTableColumns.size()> v{};
    for (std::size_t k = 1; k < kRatesTableColumns.size(); ++k) {
      SHEARREV_ASSIGN_OR_RETURN(v[k],
                                parse_cell(cells[index[k]], file, line, kRatesTableColumns[k]));
    }
    row.temperature_C = v[1];
    row.eta0_Pa_s = v[2];
    row.shear_rate_1_per_s = v[3];
    if (!(std::isfinite(v[4]) && v[4] >= 0.0 && v[4] == std::floor(v[4]))) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: column 'n_reversals': '{}' is not a count; expected an integer "
                        ">= 0",
                        file, line, printable_name(cells[index[4]]));
    }
    row.n_reversals = static_cast<std::size_t>(v[4]);
    row.eta_inf = v[5];
    row.eta_inf_stderr = v[6];
    row.eta_H = v[7];
    row.eta_H_stderr = v[8];
    row.eta_C = v[9];
    row.eta_C_stderr = v[10];
    out.rows.push_back(std::move(row));
  }
  return out;
}

Expected<flow::ReversalRatesTable> read_rates_table(const std::filesystem::path& file) {
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(file));
  return parse_rates_table(bytes, file.string());
}

}  // namespace shearrev::results
