#pragma once
/// Reading the small result tables that shearrev commands write (rates.csv, eta_rev.csv,
/// comparison.csv, shifts.csv ...): comma-separated, one header line of column names, optional
/// `#` comment lines before the header, RFC 4180 quoting (a quoted cell may hold commas, doubled
/// quotes and line ends), blanks around an unquoted cell trimmed, empty cell = no value. The one
/// reader of every CSV result file (the typed readers in lib/results build on it).
///
/// Hand-written rather than through io::read_delimited because these tables mix text columns
/// (input paths, labels) with numbers, and a reader must name the table, the line and the
/// column of a bad cell exactly; the grammar is the one our own writers emit.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"

namespace shearrev::results {

struct Table {
  std::string path;                            ///< the file it came from (for errors)
  std::vector<std::string> columns;            ///< header names, in order
  std::size_t header_line = 1;                 ///< 1-based line number of the header
  std::vector<std::vector<std::string>> rows;  ///< cells as text; every row has columns.size()
  std::vector<std::size_t> row_lines;          ///< 1-based line number of each row

  [[nodiscard]] std::optional<std::size_t> column_index(std::string_view name) const;
  [[nodiscard]] bool has_column(std::string_view name) const {
    return column_index(name).has_value();
  }
  /// The column as numbers (an empty cell, nan or null in any case = NaN; a leading '+' is
  /// allowed). Errors name the file, the line and the column
  /// (missing column: lists the columns there are).
  [[nodiscard]] Expected<std::vector<double>> numbers(std::string_view name) const;
  /// The column as counts: whole numbers >= 0 (an empty cell is an error). Errors as numbers().
  [[nodiscard]] Expected<std::vector<std::size_t>> counts(std::string_view name) const;
  /// The column as text. Error when the column is absent.
  [[nodiscard]] Expected<std::vector<std::string>> text(std::string_view name) const;
};

/// Parses `bytes` (the content of `path`, used in errors).
[[nodiscard]] Expected<Table> parse_table(std::string_view bytes, const std::string& path);
/// Reads and parses a table file; errors name the file.
[[nodiscard]] Expected<Table> read_table(const std::filesystem::path& path);

}  // namespace shearrev::results
