#pragma once
/// Layout detection for delimited text (internal to lib/io; used by delimited_reader.cpp).
///
/// Kept apart from the per-row number parsing on purpose: detection looks at the header and the
/// first rows only and decides where the names, units and data are; the row parsers of
/// delimited_reader.cpp then convert the data rows (issue 16 rewrites them for speed without
/// touching this file).
///
/// Layouts, in the order they are tried:
///  1. wide X,Y pairs (WebPlotDigitizer and similar digitisers): the second row is `X,Y,X,Y,...`
///     (case-insensitive, optionally `X [unit]`), or the first row holds names each followed by
///     an empty cell (`97C,,100.6C,,`) over rows of numbers. One block per pair, named by the
///     first row's cell ("dataset <k>" when there is none); ragged ends and trailing separators
///     are accepted. Separators ',', ';' and tab (decimal comma with ';' and tab).
///  2. a table with one separator (the existing rules, unchanged): the first of tab, ';' and ','
///     that occurs the same number of times in the header and the first rows (a trailing
///     separator tolerated); a header of names (`name [unit]`, `name (unit)`), an optional units
///     row, or no header when every header cell is a number ("column 1", ...).
///  3. whitespace-separated columns (numpy savetxt, gnuplot data, LF_DEM data_*.dat): used when
///     the header holds none of ',' ';' tab, or holds only tabs and splitting at runs of blanks
///     gives the same number (>= 2) of fields in the header and the first rows where splitting
///     at single tabs gives empty fields. Runs of spaces and tabs are one separator, a trailing
///     one is ignored. Names: a non-numeric first row; else `#N: name` comment lines (LF_DEM)
///     when they number exactly 1..n; else the last plain `#` comment line before the data with
///     n words (numpy's `header=`); else `column_1` ... `column_n`.
///  4. otherwise the table rules with whatever separator they found (one column when none):
///     the row parser then reports the first row that does not fit.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "io/text_common.hpp"

namespace shearrev::io::detail {

enum class DelimitedLayoutKind { kTable, kWidePairs, kWhitespace };

/// "table", "wide X,Y pairs", "whitespace columns".
[[nodiscard]] std::string_view layout_name(DelimitedLayoutKind kind);

/// A `#` line before the header that is not `key: value` metadata (text after '#', trimmed),
/// or, with `number` > 0, a `#N: name` line.
struct CommentLine {
  std::size_t line = 0;
  std::string text;
  std::size_t number = 0;  ///< N of a `#N: name` line; 0 for a plain comment
};

/// One X,Y pair of the wide layout.
struct WidePair {
  std::string block_name;
  std::string x_name = "X", y_name = "Y";
  std::string x_unit, y_unit;
};

struct DelimitedLayout {
  DelimitedLayoutKind kind = DelimitedLayoutKind::kTable;
  char separator = '\t';             ///< table / wide pairs: the separator; whitespace: ' '
  bool decimal_comma = true;         ///< a decimal comma is accepted in numbers
  bool headerless = false;           ///< table / whitespace: the first row is data
  std::size_t header_line = 0;       ///< 1-based line of the names row (the first row)
  std::size_t last_header_line = 0;  ///< last line before the data rows
  std::vector<std::string> names;    ///< table / whitespace: one per column (unique)
  std::vector<std::string> units;    ///< as written, one per column
  std::string names_source;          ///< whitespace: where the names came from
  /// Whitespace: the `#N:` lines used as column names (their metadata keys are dropped).
  std::vector<std::size_t> numbered_names_used;
  std::vector<WidePair> pairs;          ///< wide pairs
  LineReader data{std::string_view()};  ///< next() returns the first candidate data row
  /// "layouts tried: ..." for error messages: each layout considered and why it was or was not
  /// taken.
  std::string tried;
};

/// Detects the layout. `at_header` is positioned so that next() returns the header line (the
/// first line that is neither blank nor a `#` line); `comments` are the `#` lines before it.
[[nodiscard]] DelimitedLayout detect_delimited_layout(const LineReader& at_header,
                                                      const std::vector<CommentLine>& comments);

/// Splits at runs of spaces and tabs (leading and trailing blanks ignored).
[[nodiscard]] std::vector<std::string_view> split_blank_runs(std::string_view line);

/// "stress [Pa]" -> ("stress", "Pa"); "stress (Pa)" -> ("stress", "Pa"); "stress" -> ("stress",
/// "").
void split_name_unit(std::string_view text, std::string& name, std::string& unit);

/// A temperature [degC] spelled by a whole block name of the wide layout: `97C`, `97 °C`,
/// `97 degC`, `T=97`, `T = 97 C`, `350 K`; false (and `temperature_C` unchanged) when the name
/// is anything else ("0.68", "Default Dataset", "Dataset 1").
[[nodiscard]] bool temperature_from_name(std::string_view name, double& temperature_C);

}  // namespace shearrev::io::detail
