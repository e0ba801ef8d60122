// RepTate-style text reader (the layout of RepTate's .tts / .osc / .shear data files).
//
// Layout:
//   Mw=13.5;T=160;chem=PS;                      parameter line: key=value pairs split at ';'
//   w        G'       G''                       column names (tab- or whitespace-separated)
//   rad/s    Pa       Pa                        optional units row (no cell is a number)
//   1.0e-01  2.3e+02  4.5e+03                   data rows, whitespace-separated
// Blank lines and lines starting with '#' are skipped. One Block named after the file stem; the
// parameters become block properties and `T` / `temp` (case-insensitive; a number, optionally
// followed by "C" or "°C": RepTate temperatures are in degC) also gives `temperature_C`, so the
// state's temperature comes from the parameter line, never from the file name. Units are
// converted to SI (vendor_table.hpp).
//
// As RepTate's own exports write them (e.g. its PI_LINEAR .osc files): a tab-separated names
// row of 14 columns over data rows of only 11 values, a tab-separated units row in Latin-1
// (`°C`) with one unit blank (a lone space between two tabs), values right-aligned in
// fixed-width fields. So:
//  * a tab-separated units row is read cell by cell (a blank cell is a blank unit) when it
//    has as many cells as the names row;
//  * rows with fewer values than names fill the missing trailing columns with NaN; the block
//    properties `short_rows` (how many rows) and `missing_trailing_columns` (the most columns
//    any row lacked) say so. The first data row sets how many values a row holds: a later row
//    with fewer is an error (a truncated row), except on a fixed-width grid;
//  * fixed-width rows: when every value of the first data rows ends (right-aligned) or starts
//    (left-aligned) on a grid of one field width (>= 4), values are assigned to columns by
//    position, so a blank field inside a row is NaN rather than shifting the values after it; other
//    rows are split at runs of blanks.
#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "io/readers.hpp"
#include "io/text_common.hpp"
#include "io/vendor_table.hpp"

namespace shearrev::io {
namespace {
using detail::trim;

std::vector<std::string_view> split_whitespace(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t k = 0;
  while (k < line.size()) {
    while (k < line.size() && (line[k] == ' ' || line[k] == '\t')) ++k;
    if (k >= line.size()) break;
    const std::size_t start = k;
    while (k < line.size() && line[k] != ' ' && line[k] != '\t') ++k;
    out.push_back(line.substr(start, k - start));
  }
  return out;
}

/// Names or units: tab-separated when the line has tabs (names may then hold spaces), else
/// whitespace-separated. Empty tab-separated cells are dropped.
std::vector<std::string> split_header(std::string_view line) {
  std::vector<std::string> out;
  if (line.find('\t') != std::string_view::npos) {
    for (const auto f : detail::split_views(line, '\t')) {
      if (!trim(f).empty()) out.emplace_back(trim(f));
    }
  } else {
    for (const auto f : split_whitespace(line)) out.emplace_back(f);
  }
  return out;
}

/// The cells of a tab-separated line, blank cells kept, trailing blank cells dropped.
std::vector<std::string> tab_cells(std::string_view line) {
  std::vector<std::string> out;
  for (const auto f : detail::split_views(line, '\t')) out.emplace_back(trim(f));
  while (!out.empty() && out.back().empty()) out.pop_back();
  return out;
}

/// Fixed-width rows (see the header comment): the field width and alignment found in the first
/// data rows, or width 0 when the rows are not on one grid.
struct FixedWidth {
  std::size_t width = 0;
  bool right_aligned = true;
};

/// Start and one-past-end offsets of the blank-separated tokens of `line`.
std::vector<std::pair<std::size_t, std::size_t>> token_spans(std::string_view line) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  std::size_t k = 0;
  while (k < line.size()) {
    while (k < line.size() && line[k] == ' ') ++k;
    if (k >= line.size()) break;
    const std::size_t start = k;
    while (k < line.size() && line[k] != ' ') ++k;
    out.emplace_back(start, k);
  }
  return out;
}

bool on_grid(const std::vector<std::pair<std::size_t, std::size_t>>& spans, const FixedWidth& f) {
  std::size_t previous_column = 0;
  for (std::size_t i = 0; i < spans.size(); ++i) {
    const std::size_t edge = f.right_aligned ? spans[i].second : spans[i].first;
    if (edge % f.width != 0) return false;
    std::size_t column = edge / f.width - (f.right_aligned ? 1 : 0);
    // A token wider than its field would spill into the previous one.
    if (spans[i].second - spans[i].first > f.width) return false;
    if (i > 0 && column <= previous_column) return false;
    previous_column = column;
  }
  return true;
}

FixedWidth detect_fixed_width(const std::vector<std::string_view>& rows) {
  std::vector<std::vector<std::pair<std::size_t, std::size_t>>> spans;
  std::size_t widest = 0;
  for (const auto row : rows) {
    if (row.find('\t') != std::string_view::npos) return {};
    spans.push_back(token_spans(row));
    if (spans.back().size() > spans[widest].size()) widest = spans.size() - 1;
  }
  if (spans.empty() || spans[widest].size() < 2) return {};
  for (const bool right : {true, false}) {
    const auto& first = spans[widest];
    FixedWidth f{.width = right ? first[0].second : first[1].first, .right_aligned = right};
    // Fields of 4 or more characters: "1 2" (one blank between one-digit values) is not a
    // grid but plain blank-separated text.
    if (f.width < 4) continue;
    if (std::all_of(spans.begin(), spans.end(), [&](const auto& s) { return on_grid(s, f); })) {
      return f;
    }
  }
  return {};
}

/// The fields of a data row: by position on the fixed-width grid when the row fits it (blank
/// fields are empty), else split at runs of blanks.
std::vector<std::string_view> split_row(std::string_view line, const FixedWidth& f) {
  if (f.width == 0) return split_whitespace(line);
  const auto spans = token_spans(line);
  if (!on_grid(spans, f)) return split_whitespace(line);
  std::vector<std::string_view> out;
  for (const auto& [start, end] : spans) {
    const std::size_t edge = f.right_aligned ? end : start;
    const std::size_t column = edge / f.width - (f.right_aligned ? 1 : 0);
    out.resize(column, std::string_view());
    out.push_back(line.substr(start, end - start));
  }
  return out;
}

bool skip_line(std::string_view line) {
  const std::string_view t = trim(line);
  return t.empty() || t.front() == '#';
}

std::optional<double> temperature_value(std::string_view value) {
  value = trim(value);
  for (const std::string_view suffix : {"\u00b0C", "degC", "C"}) {
    if (value.size() > suffix.size() && value.substr(value.size() - suffix.size()) == suffix) {
      value = trim(value.substr(0, value.size() - suffix.size()));
      break;
    }
  }
  double t = 0.0;
  if (detail::parse_number(value, false, t) != detail::NumberStatus::kOk) return std::nullopt;
  return t;
}

// Step 1 of parse_reptate: the first line's 'key=value;...' parameters into `properties` (T or
// temp, a temperature in degC, also as temperature_C).
Status read_parameter_line(std::string_view line, std::string_view file_name,
                           std::size_t parameter_line, Properties& properties) {
  std::size_t start = 0;
  const std::string_view t = trim(line);
  while (start <= t.size()) {
    std::size_t end = t.find(';', start);
    if (end == std::string_view::npos) end = t.size();
    const std::string_view piece = trim(t.substr(start, end - start));
    start = end + 1;
    if (piece.empty()) continue;
    const std::size_t eq = piece.find('=');
    if (eq == std::string_view::npos || eq == 0) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: parameter '{}' is not key=value; expected a first line such as "
                        "'Mw=13.5;T=160;'",
                        file_name, parameter_line, detail::printable(piece));
    }
    const std::string key(trim(piece.substr(0, eq)));
    const std::string_view value = trim(piece.substr(eq + 1));
    SHEARREV_RETURN_IF_ERROR(
        detail::set_property(properties, key, std::string(value), file_name, parameter_line));
    if (detail::iequals(key, "T") || detail::iequals(key, "temp")) {
      const auto t_c = temperature_value(value);
      if (!t_c) {
        return make_error(ErrorCode::kParse,
                          "{}:{}: parameter '{}' is '{}'; expected a temperature in degC",
                          file_name, parameter_line, key, detail::printable(value));
      }
      properties.set("temperature_C", fmt::format("{}", *t_c));
    }
  }
  return Status::ok();
}

// Step 2: the optional units row under the column names (a row without numbers; '[unit]' and
// '(unit)' unwrapped). When there is one, `lines` moves past it; none: no units.
Expected<std::vector<std::string>> read_units_row(detail::LineReader& lines,
                                                  std::string_view names_line,
                                                  const std::vector<std::string>& names,
                                                  std::size_t header_line,
                                                  std::string_view file_name) {
  std::vector<std::string> units;
  detail::LineReader look = lines;
  std::string_view next;
  while (look.next(next) && skip_line(next)) {
  }
  if (skip_line(next)) return units;
  std::vector<std::string> cells = split_header(next);
  const bool any_number = std::any_of(cells.begin(), cells.end(), [](const std::string& c) {
    double v = 0.0;
    return detail::parse_number(c, false, v) == detail::NumberStatus::kOk;
  });
  if (any_number) return units;
  // Tab-separated names and units with as many cells: the units cell by cell, so that a
  // blank unit keeps its place.
  if (next.find('\t') != std::string_view::npos &&
      names_line.find('\t') != std::string_view::npos) {
    std::vector<std::string> positional = tab_cells(next);
    if (tab_cells(names_line).size() == names.size() && positional.size() <= names.size()) {
      cells = std::move(positional);
    }
  }
  for (auto& c : cells) {
    std::string_view u = trim(c);
    if (u.size() >= 2 &&
        ((u.front() == '[' && u.back() == ']') || (u.front() == '(' && u.back() == ')'))) {
      u = trim(u.substr(1, u.size() - 2));
    }
    units.emplace_back(u);
  }
  if (units.size() > names.size()) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: units row has {} cells but the header (line {}) has {} columns",
                      file_name, look.line_number(), units.size(), header_line, names.size());
  }
  lines = look;
  return units;
}

// Step 3: the fixed-width grid of the first data rows (up to 20), if they sit on one.
FixedWidth probe_fixed_width(const detail::LineReader& lines) {
  constexpr std::size_t kProbeRows = 20;
  std::vector<std::string_view> probe;
  detail::LineReader ahead = lines;
  std::string_view row;
  while (probe.size() < kProbeRows && ahead.next(row)) {
    if (!skip_line(row)) probe.push_back(row);
  }
  return detect_fixed_width(probe);
}

// Step 4: the data rows into `table`. Short rows: the first data row sets how many values a row
// holds (RepTate writes 11 values under 14 names in every row); a later row with fewer is an
// error (truncated), except on a fixed-width grid, where a blank field is a missing value.
Status read_data_rows(detail::LineReader& lines, const FixedWidth& fixed, std::size_t header_line,
                      std::string_view file_name, detail::VendorTable& table) {
  std::string_view line;
  std::size_t first_count = 0;
  std::size_t first_line = 0;
  while (lines.next(line)) {
    if (skip_line(line)) continue;
    const std::vector<std::string_view> fields = split_row(line, fixed);
    if (first_line == 0) {
      first_count = fields.size();
      first_line = lines.line_number();
    }
    const bool allow_short = fixed.width > 0 || fields.size() >= first_count;
    if (!allow_short && first_count < table.columns()) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: row has {} values but the first data row (line {}) has {}; "
                        "expected {} values (columns {}-{} of the header, line {}, are missing "
                        "in every row)",
                        file_name, lines.line_number(), fields.size(), first_line, first_count,
                        first_count, first_count + 1, table.columns(), header_line);
    }
    SHEARREV_RETURN_IF_ERROR(table.add_row(fields, lines.line_number(), false, allow_short));
  }
  if (table.rows() == 0) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: no data rows after the header (line {}); expected rows of numbers",
                      file_name, lines.line_number() + 1, header_line);
  }
  return Status::ok();
}

}  // namespace

Expected<Dataset> parse_reptate(std::string_view bytes, std::string_view file_name,
                                const ReadOptions& options) {
  std::string storage;
  std::string_view text;
  const detail::TextEncoding encoding = detail::decode_to_utf8(bytes, storage, text);
  Dataset dataset;
  dataset.format = "reptate";
  dataset.path = std::string(file_name);
  dataset.properties.set("encoding", std::string(detail::encoding_name(encoding)));
  Block block;
  block.name = detail::file_stem(file_name);

  detail::LineReader lines(text);
  std::string_view line;
  while (lines.next(line) && skip_line(line)) {
  }
  if (skip_line(line)) {
    return make_error(ErrorCode::kParse,
                      "{}:1: empty file; expected a 'key=value;...' parameter line, column names "
                      "and data rows",
                      file_name);
  }
  SHEARREV_RETURN_IF_ERROR(
      read_parameter_line(line, file_name, lines.line_number(), block.properties));
  while (lines.next(line) && skip_line(line)) {
  }
  if (skip_line(line)) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: the file ends after its parameter line; expected a line of column "
                      "names and data rows",
                      file_name, lines.line_number());
  }
  const std::size_t header_line = lines.line_number();
  std::vector<std::string> names = split_header(line);
  SHEARREV_ASSIGN_OR_RETURN(std::vector<std::string> units,
                            read_units_row(lines, line, names, header_line, file_name));
  detail::VendorTable table(file_name, std::move(names), std::move(units), header_line);
  const FixedWidth fixed = probe_fixed_width(lines);
  SHEARREV_RETURN_IF_ERROR(read_data_rows(lines, fixed, header_line, file_name, table));
  if (fixed.width > 0) {
    block.properties.set("fixed_width", fmt::format("{} characters, {}-aligned", fixed.width,
                                                    fixed.right_aligned ? "right" : "left"));
  }
  if (table.short_rows() > 0) {
    block.properties.set("short_rows", std::to_string(table.short_rows()));
    block.properties.set("missing_trailing_columns", std::to_string(table.most_missing_columns()));
  }
  table.finish(block, options);
  dataset.blocks.push_back(std::move(block));
  return dataset;
}

Expected<Dataset> read_reptate(const std::filesystem::path& path, const ReadOptions& options) {
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(path));
  return parse_reptate(bytes, path.string(), options);
}

}  // namespace shearrev::io
