#pragma once
/// Internal to lib/results: a CSV result file's columns as one list `columns(row, f)` of
/// `f(name, field)` calls drives its header, its writer and its typed reader, so the three
/// cannot drift (as json_fields.hpp does for JSON). Cells are written by the one number formatter
/// (csv_cell: `%.10g`, empty when not finite; whole numbers as they are; text quoted when it
/// must be) and read by the one table reader (results/table.hpp: an empty cell reads as NaN;
/// errors name the file, the line and the column).
#include <fmt/format.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

#include "core/status.hpp"
#include "results/format.hpp"
#include "results/table.hpp"

namespace shearrev::results::detail {

/// The header line (with its line end) of the columns `columns` lists for a `Row`.
template <class Row, class Columns>
[[nodiscard]] std::string csv_header(Columns columns) {
  Row probe{};
  std::string header;
  columns(probe, [&header](std::string_view name, const auto&) {
    if (!header.empty()) header += ',';
    header += name;
  });
  return header + "\n";
}

/// Appends the cells of `row` (without the line end): numbers through csv_cell, counts and
/// flags as whole numbers, text quoted when it must be.
template <class Row, class Columns>
void append_csv_cells(std::string& csv, const Row& row, Columns columns, bool first = true) {
  columns(row, [&csv, &first](std::string_view, const auto& value) {
    if (!first) csv += ',';
    first = false;
    using T = std::decay_t<decltype(value)>;
    if constexpr (std::is_same_v<T, double>) {
      csv += csv_cell(value);
    } else if constexpr (std::is_integral_v<T>) {
      csv += fmt::format("{}", value);
    } else {
      static_assert(std::is_same_v<T, std::string>);
      csv += csv_field(value);
    }
  });
}

/// One line of `row` with its line end.
template <class Row, class Columns>
void append_csv_row(std::string& csv, const Row& row, Columns columns) {
  append_csv_cells(csv, row, columns);
  csv += '\n';
}

/// One column of a table, parsed for the type of its field (no column: monostate).
using ParsedColumn = std::variant<std::monostate, std::vector<double>, std::vector<std::size_t>,
                                  std::vector<std::string>>;

/// The column `name` of `table` parsed as `T`s (numbers: an empty cell is NaN; whole numbers:
/// counts >= 0 that fit T; text as it is).
template <class T>
[[nodiscard]] Expected<ParsedColumn> parse_column(const Table& table, std::string_view name) {
  if constexpr (std::is_same_v<T, double>) {
    SHEARREV_ASSIGN_OR_RETURN(std::vector<double> v, table.numbers(name));
    return ParsedColumn(std::move(v));
  } else if constexpr (std::is_integral_v<T>) {
    SHEARREV_ASSIGN_OR_RETURN(std::vector<std::size_t> v, table.counts(name));
    for (std::size_t r = 0; r < v.size(); ++r) {
      if (v[r] > static_cast<std::size_t>(std::numeric_limits<T>::max())) {
        return make_error(ErrorCode::kParse, "{}:{}: column '{}' holds {}; expected at most {}",
                          table.path, table.row_lines[r], name, v[r],
                          std::numeric_limits<T>::max());
      }
    }
    return ParsedColumn(std::move(v));
  } else {
    SHEARREV_ASSIGN_OR_RETURN(std::vector<std::string> v, table.text(name));
    return ParsedColumn(std::move(v));
  }
}

/// Whether a column the list names must be in the table (kRequired: its absence is the reader's
/// error, listing the columns there are) or may be absent (kOptional: the fields keep their
/// defaults; for columns a writer adds only in some runs).
enum class Presence { kRequired, kOptional };

/// Every row of `table` as `Row`s, the columns `columns` lists read by name (parse_column). The
/// first bad cell is the Error.
template <class Row, class Columns>
[[nodiscard]] Status read_csv_rows(const Table& table, Columns columns, std::vector<Row>& rows,
                                   Presence presence = Presence::kRequired) {
  std::vector<ParsedColumn> parsed;
  Status status = Status::ok();
  Row probe{};
  columns(probe, [&](std::string_view name, const auto& field) {
    if (!status) return;
    if (presence == Presence::kOptional && !table.has_column(name)) {
      parsed.emplace_back();
      return;
    }
    auto column = parse_column<std::decay_t<decltype(field)>>(table, name);
    if (!column) {
      status = column.error();
      return;
    }
    parsed.push_back(std::move(*column));
  });
  SHEARREV_RETURN_IF_ERROR(status);
  rows.assign(table.rows.size(), Row{});
  for (std::size_t r = 0; r < rows.size(); ++r) {
    std::size_t k = 0;
    columns(rows[r], [&](std::string_view, auto& field) {
      const ParsedColumn& c = parsed[k++];
      using T = std::decay_t<decltype(field)>;
      if constexpr (std::is_same_v<T, double>) {
        if (const auto* v = std::get_if<std::vector<double>>(&c)) field = (*v)[r];
      } else if constexpr (std::is_integral_v<T>) {
        if (const auto* v = std::get_if<std::vector<std::size_t>>(&c)) {
          field = static_cast<T>((*v)[r]);
        }
      } else {
        if (const auto* v = std::get_if<std::vector<std::string>>(&c)) field = (*v)[r];
      }
    });
  }
  return Status::ok();
}

/// `file` of `dir` read as `Row`s (read_table, then read_csv_rows).
template <class Row, class Columns>
[[nodiscard]] Expected<std::vector<Row>> read_csv_file(const std::filesystem::path& file,
                                                       Columns columns) {
  SHEARREV_ASSIGN_OR_RETURN(const Table table, read_table(file));
  std::vector<Row> rows;
  SHEARREV_RETURN_IF_ERROR(read_csv_rows(table, columns, rows));
  return rows;
}

}  // namespace shearrev::results::detail
