#include "io/delimited_layout.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <optional>

#include "core/units.hpp"

namespace shearrev::io::detail {
namespace {

constexpr std::size_t kProbeRows = 5;
constexpr std::array<char, 3> kSeparators = {'\t', ';', ','};

std::string separator_label(char separator) {
  return separator == '\t' ? "tab" : fmt::format("'{}'", separator);
}

std::size_t count_outside_quotes(std::string_view line, char separator) {
  std::size_t count = 0;
  bool quoted = false;
  for (const char c : line) {
    if (c == '"') {
      quoted = !quoted;
    } else if (c == separator && !quoted) {
      ++count;
    }
  }
  return count;
}

bool is_comment_or_blank(std::string_view line) {
  const std::string_view t = trim(line);
  return t.empty() || t.front() == '#';
}

bool is_number(std::string_view cell, bool decimal_comma) {
  double ignored = 0.0;
  return parse_number(cell, decimal_comma, ignored) == NumberStatus::kOk;
}

/// The table rule of the existing reader: the first candidate found the same number of times
/// (a trailing separator tolerated) in the header and every probe row; else the first candidate
/// the header holds at all; else tab (one column, so a decimal comma reads as such).
char detect_separator(std::string_view header, const std::vector<std::string_view>& rows,
                      bool& consistent) {
  consistent = false;
  for (const char candidate : kSeparators) {
    const std::size_t in_header = count_outside_quotes(header, candidate);
    if (in_header == 0) continue;
    const bool same = std::all_of(rows.begin(), rows.end(), [&](std::string_view row) {
      const std::size_t n = count_outside_quotes(row, candidate);
      return n == in_header || n + 1 == in_header || n == in_header + 1;
    });
    if (same) {
      consistent = true;
      return candidate;
    }
  }
  for (const char candidate : kSeparators) {
    if (count_outside_quotes(header, candidate) > 0) return candidate;
  }
  return '\t';
}

std::string strip_unit_brackets(std::string_view cell) {
  cell = trim(cell);
  if (cell.size() >= 2 && ((cell.front() == '[' && cell.back() == ']') ||
                           (cell.front() == '(' && cell.back() == ')'))) {
    cell = trim(cell.substr(1, cell.size() - 2));
  }
  return std::string(cell);
}

std::vector<std::string> cells_without_trailing_empty(std::string_view line, char separator) {
  std::vector<std::string> cells = split_fields(line, separator);
  while (cells.size() > 1 && cells.back().empty()) cells.pop_back();
  return cells;
}

/// `X,Y,X,Y,...` (names X and Y, optionally with a unit): the number of pairs, else 0.
std::size_t xy_pairs(const std::vector<std::string>& cells, std::vector<WidePair>* pairs) {
  if (cells.size() < 2 || cells.size() % 2 != 0) return 0;
  std::vector<WidePair> found;
  for (std::size_t k = 0; k + 1 < cells.size(); k += 2) {
    WidePair p;
    split_name_unit(cells[k], p.x_name, p.x_unit);
    split_name_unit(cells[k + 1], p.y_name, p.y_unit);
    if (!iequals(p.x_name, "x") || !iequals(p.y_name, "y")) return 0;
    found.push_back(std::move(p));
  }
  if (pairs != nullptr) *pairs = std::move(found);
  return cells.size() / 2;
}

/// A first row of names each followed by an empty cell (`97C,,100.6C,,`; the last empty cell
/// may be missing): the names, else empty. At least two names.
std::vector<std::string> names_each_followed_by_empty(std::string_view line, char separator) {
  const std::vector<std::string> cells = split_fields(line, separator);
  if (cells.size() < 3) return {};
  std::vector<std::string> names;
  for (std::size_t k = 0; k < cells.size(); ++k) {
    if (k % 2 == 0) {
      if (cells[k].empty()) {
        if (k + 1 == cells.size()) break;  // a trailing separator after the last empty cell
        return {};
      }
      names.push_back(cells[k]);
    } else if (!cells[k].empty()) {
      return {};
    }
  }
  return names.size() >= 2 ? names : std::vector<std::string>{};
}

/// Tries the wide X,Y-pair layout with `separator`; true when it fits (layout filled).
bool try_wide(const LineReader& at_header, std::string_view header,
              const std::vector<std::string_view>& probe, char separator, DelimitedLayout& layout) {
  const bool decimal_comma = separator != ',';
  const std::vector<std::string> header_cells = cells_without_trailing_empty(header, separator);
  std::vector<WidePair> pairs;
  LineReader data = at_header;
  std::string_view line;
  data.next(line);  // the header
  const std::size_t header_line = data.line_number();
  std::size_t last_header_line = header_line;
  bool named = true;
  if (xy_pairs(header_cells, &pairs) > 0) {
    named = false;  // the first row is X,Y itself: pairs without names
  } else if (!probe.empty() &&
             xy_pairs(cells_without_trailing_empty(probe.front(), separator), &pairs) > 0) {
    // skip to the X,Y row
    while (data.next(line) && is_comment_or_blank(line)) {
    }
    last_header_line = data.line_number();
  } else {
    const std::vector<std::string> names = names_each_followed_by_empty(header, separator);
    if (names.empty() || probe.empty()) return false;
    // Rows of numbers under it, at most two per name.
    // Rows of numbers under it, at most two per name, starting with a whole X,Y pair (so that
    // columns aligned with repeated separators, `a<TAB><TAB>b` over `1<TAB><TAB>2`, are not
    // taken for pairs).
    const std::vector<std::string> row = cells_without_trailing_empty(probe.front(), separator);
    if (row.size() < 2 || row.size() > 2 * names.size()) return false;
    const bool numbers = std::all_of(row.begin(), row.end(), [&](const std::string& c) {
      return c.empty() || is_number(c, decimal_comma);
    });
    if (!numbers || !is_number(row[0], decimal_comma) || !is_number(row[1], decimal_comma)) {
      return false;
    }
    pairs.resize(names.size());
  }
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const std::size_t cell = 2 * k;
    if (named && cell < header_cells.size() && !header_cells[cell].empty()) {
      pairs[k].block_name = header_cells[cell];
    } else {
      pairs[k].block_name = fmt::format("dataset {}", k + 1);
    }
  }
  std::vector<std::string> block_names;
  for (const auto& p : pairs) block_names.push_back(p.block_name);
  make_unique_names(block_names);
  for (std::size_t k = 0; k < pairs.size(); ++k) pairs[k].block_name = block_names[k];
  layout.kind = DelimitedLayoutKind::kWidePairs;
  layout.separator = separator;
  layout.decimal_comma = decimal_comma;
  layout.header_line = header_line;
  layout.last_header_line = last_header_line;
  layout.pairs = std::move(pairs);
  layout.data = data;
  return true;
}

bool all_numbers(const std::vector<std::string_view>& cells) {
  return std::all_of(cells.begin(), cells.end(),
                     [](std::string_view c) { return is_number(c, true); });
}

/// True when splitting `line` at single tabs gives an empty field before the last one.
bool has_inner_empty_tab_field(std::string_view line) {
  std::vector<std::string> cells = split_fields(line, '\t');
  while (!cells.empty() && cells.back().empty()) cells.pop_back();
  return std::any_of(cells.begin(), cells.end(), [](const std::string& c) { return c.empty(); });
}

/// Names for whitespace columns (header comment of the .hpp); fills layout.names/units and
/// names_source.
void whitespace_names(std::string_view header, bool headerless, std::size_t columns,
                      const std::vector<CommentLine>& comments, DelimitedLayout& layout) {
  std::vector<std::string> raw;
  if (!headerless) {
    for (const auto token : split_blank_runs(header)) raw.emplace_back(token);
    layout.names_source = fmt::format("the header row (line {})", layout.header_line);
  } else {
    std::vector<const CommentLine*> numbered(columns + 1, nullptr);
    std::size_t count = 0;
    bool exact = true;
    for (const auto& c : comments) {
      if (c.number == 0) continue;
      if (c.number > columns || numbered[c.number] != nullptr) {
        exact = false;
        continue;
      }
      numbered[c.number] = &c;
      ++count;
    }
    if (exact && count == columns) {
      for (std::size_t k = 1; k <= columns; ++k) {
        raw.push_back(numbered[k]->text);
        layout.numbered_names_used.push_back(k);
      }
      layout.names_source = fmt::format("'#N: name' comment lines (lines {}-{})", numbered[1]->line,
                                        numbered[columns]->line);
    } else {
      for (auto it = comments.rbegin(); it != comments.rend(); ++it) {
        if (it->number != 0) continue;
        const auto words = split_blank_runs(it->text);
        if (words.size() == columns && !all_numbers(words)) {
          for (const auto w : words) raw.emplace_back(w);
          layout.names_source = fmt::format("the comment line {}", it->line);
          break;
        }
      }
    }
    if (raw.empty()) {
      for (std::size_t k = 1; k <= columns; ++k) raw.push_back(fmt::format("column_{}", k));
      layout.names_source = "none in the file: column_1 ... column_n";
    }
  }
  layout.names.resize(raw.size());
  layout.units.resize(raw.size());
  for (std::size_t k = 0; k < raw.size(); ++k) {
    split_name_unit(raw[k], layout.names[k], layout.units[k]);
    // "Viscosity(contact)" (LF_DEM) is a name; only a bracket holding a unit is a unit.
    if (!layout.units[k].empty() && !parse_unit(layout.units[k])) {
      layout.names[k] = std::string(trim(raw[k]));
      layout.units[k].clear();
    }
  }
  make_unique_names(layout.names);
}

/// Tries the whitespace layout; `why_not` says why it does not fit.
bool try_whitespace(const LineReader& at_header, std::string_view header,
                    const std::vector<std::string_view>& probe,
                    const std::vector<CommentLine>& comments, DelimitedLayout& layout,
                    std::string& why_not) {
  const bool has_comma = count_outside_quotes(header, ',') > 0;
  const bool has_semicolon = count_outside_quotes(header, ';') > 0;
  const bool has_tab = count_outside_quotes(header, '\t') > 0;
  if (has_comma || has_semicolon) {
    why_not = fmt::format("the header holds '{}'", has_comma ? ',' : ';');
    return false;
  }
  const std::vector<std::string_view> head_tokens = split_blank_runs(header);
  // The first row after the header sets the column count (a later ragged row is then an
  // error of that row, naming its line).
  const std::size_t columns =
      probe.empty() ? head_tokens.size() : split_blank_runs(probe.front()).size();
  const bool headerless = all_numbers(head_tokens);
  if (columns < 2) {
    why_not = "fewer than 2 fields per row";
    return false;
  }
  if (head_tokens.size() != columns) {
    why_not = fmt::format("the header has {} fields, the rows {}", head_tokens.size(), columns);
    return false;
  }
  if (probe.empty() && !headerless) {
    why_not = "no rows after the header";
    return false;
  }
  if (has_tab) {
    // Tab-separated text is a tab table unless single tabs leave empty fields that runs of
    // blanks do not (columns aligned with several tabs, or tabs and spaces mixed).
    bool empty_fields = has_inner_empty_tab_field(header);
    for (const auto row : probe) empty_fields = empty_fields || has_inner_empty_tab_field(row);
    if (!empty_fields) {
      why_not = "single tabs separate the fields";
      return false;
    }
  }
  LineReader data = at_header;
  std::string_view line;
  data.next(line);
  layout.kind = DelimitedLayoutKind::kWhitespace;
  layout.separator = ' ';
  layout.decimal_comma = true;
  layout.headerless = headerless;
  layout.header_line = data.line_number();
  layout.last_header_line = headerless ? layout.header_line - 1 : layout.header_line;
  whitespace_names(header, headerless, columns, comments, layout);
  layout.data = headerless ? at_header : data;
  return true;
}

/// The table layout (the existing rules).
void table_layout(const LineReader& at_header, std::string_view header,
                  const std::vector<std::string_view>& probe, char separator,
                  DelimitedLayout& layout) {
  layout.kind = DelimitedLayoutKind::kTable;
  layout.separator = separator;
  layout.decimal_comma = separator != ',';
  LineReader lines = at_header;
  std::string_view line;
  lines.next(line);
  layout.header_line = lines.line_number();
  layout.last_header_line = layout.header_line;
  std::vector<std::string> cells = split_fields(header, separator);
  if (cells.size() > 1 && cells.back().empty()) cells.pop_back();  // trailing separator
  const std::size_t ncols = cells.size();
  layout.names.assign(ncols, std::string());
  layout.units.assign(ncols, std::string());
  layout.headerless = std::all_of(cells.begin(), cells.end(), [&](const std::string& c) {
    return is_number(c, layout.decimal_comma);
  });
  if (layout.headerless) {
    layout.data = at_header;  // the first row is data
    layout.last_header_line = layout.header_line - 1;
  } else {
    for (std::size_t k = 0; k < ncols; ++k) {
      split_name_unit(cells[k], layout.names[k], layout.units[k]);
    }
    LineReader save = lines;
    std::string_view row;
    bool units_row = false;
    while (lines.next(row)) {
      if (is_comment_or_blank(row)) continue;
      const std::vector<std::string> unit_cells = split_fields(row, separator);
      units_row = std::any_of(unit_cells.begin(), unit_cells.end(),
                              [](const std::string& c) { return !c.empty(); }) &&
                  std::all_of(unit_cells.begin(), unit_cells.end(), [&](const std::string& c) {
                    double ignored = 0.0;
                    return c.empty() || parse_number(c, layout.decimal_comma, ignored) ==
                                            NumberStatus::kNotANumber;
                  });
      if (units_row) {
        for (std::size_t k = 0; k < ncols && k < unit_cells.size(); ++k) {
          std::string unit = strip_unit_brackets(unit_cells[k]);
          if (layout.units[k].empty()) layout.units[k] = std::move(unit);
        }
        layout.last_header_line = lines.line_number();
      }
      break;
    }
    if (!units_row) lines = save;
    layout.data = lines;
  }
  make_unique_names(layout.names);
  (void)probe;
}

}  // namespace

std::string_view layout_name(DelimitedLayoutKind kind) {
  switch (kind) {
    case DelimitedLayoutKind::kTable:
      return "table";
    case DelimitedLayoutKind::kWidePairs:
      return "wide X,Y pairs";
    case DelimitedLayoutKind::kWhitespace:
      return "whitespace columns";
  }
  return "?";
}

std::vector<std::string_view> split_blank_runs(std::string_view line) {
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

void split_name_unit(std::string_view text, std::string& name, std::string& unit) {
  text = trim(text);
  name.assign(text);
  unit.clear();
  if (text.size() < 3) return;
  const char close = text.back();
  const char open = close == ']' ? '[' : (close == ')' ? '(' : '\0');
  if (open == '\0') return;
  const std::size_t at = text.rfind(open);
  if (at == std::string_view::npos || at == 0) return;
  name.assign(trim(text.substr(0, at)));
  unit.assign(trim(text.substr(at + 1, text.size() - at - 2)));
  if (name.empty()) {
    name.assign(text);
    unit.clear();
  }
}

bool temperature_from_name(std::string_view name, double& temperature_C) {
  std::string_view t = trim(name);
  bool prefixed = false;
  if (t.size() > 1 && (t.front() == 'T' || t.front() == 't')) {
    const std::string_view rest = trim(t.substr(1));
    if (!rest.empty() && rest.front() == '=') {
      t = trim(rest.substr(1));
      prefixed = true;
    }
  }
  // The number: digits, one '.' or ',', an optional leading sign.
  std::size_t end = 0;
  if (end < t.size() && (t[end] == '-' || t[end] == '+')) ++end;
  const std::size_t digits_from = end;
  bool separator_seen = false;
  while (end < t.size() && (std::isdigit(static_cast<unsigned char>(t[end])) ||
                            ((t[end] == '.' || t[end] == ',') && !separator_seen))) {
    separator_seen = separator_seen || t[end] == '.' || t[end] == ',';
    ++end;
  }
  if (end == digits_from) return false;
  double value = 0.0;
  if (parse_number(t.substr(0, end), true, value) != NumberStatus::kOk) return false;
  std::string_view unit = trim(t.substr(end));
  bool kelvin = false;
  if (unit.empty()) {
    if (!prefixed) return false;  // a bare number ("0.68") is not a temperature
  } else if (unit == "C" || unit == "\u00b0C" || unit == "\u00b0 C" || iequals(unit, "degC") ||
             iequals(unit, "deg C")) {
  } else if (unit == "K") {
    kelvin = true;
  } else {
    return false;
  }
  temperature_C = kelvin ? value - 273.15 : value;
  return true;
}

DelimitedLayout detect_delimited_layout(const LineReader& at_header,
                                        const std::vector<CommentLine>& comments) {
  DelimitedLayout layout;
  LineReader lines = at_header;
  std::string_view header;
  lines.next(header);
  std::vector<std::string_view> probe;
  {
    LineReader look = lines;
    std::string_view row;
    while (probe.size() < kProbeRows && look.next(row)) {
      if (!is_comment_or_blank(row)) probe.push_back(row);
    }
  }
  std::vector<std::string> tried;
  // 1. wide X,Y pairs
  for (const char separator : {',', ';', '\t'}) {
    if (try_wide(at_header, header, probe, separator, layout)) {
      layout.tried = fmt::format(
          "layouts tried: {} with {} separator (chosen: {} pairs, "
          "header line {})",
          layout_name(layout.kind), separator_label(separator), layout.pairs.size(),
          layout.header_line);
      return layout;
    }
  }
  tried.push_back(
      "wide X,Y pairs (no 'X,Y' row, no first row of names each followed by an empty cell)");
  // 2. a table with one consistent separator
  bool consistent = false;
  const char separator = detect_separator(header, probe, consistent);
  std::string why_not_whitespace;
  if (consistent) {
    // 3. unless tabs leave empty fields that runs of blanks do not
    if (separator == '\t' &&
        try_whitespace(at_header, header, probe, comments, layout, why_not_whitespace)) {
      tried.push_back("tab-separated table (single tabs leave empty fields)");
    } else {
      table_layout(at_header, header, probe, separator, layout);
      tried.push_back(fmt::format("table with {} separator (chosen: {} columns, header line {})",
                                  separator_label(separator), layout.names.size(),
                                  layout.header_line));
      if (separator == '\t') {
        tried.push_back(fmt::format("whitespace columns ({})", why_not_whitespace));
      }
      layout.tried = "layouts tried: " + fmt::format("{}", fmt::join(tried, "; "));
      return layout;
    }
  } else if (!try_whitespace(at_header, header, probe, comments, layout, why_not_whitespace)) {
    // 4. the table rules with whatever separator they found
    table_layout(at_header, header, probe, separator, layout);
    tried.push_back(fmt::format(
        "whitespace columns ({}); table with {} separator (no separator occurs the same "
        "number of times in the header and the first rows; chosen: {} columns, header line {})",
        why_not_whitespace, separator_label(separator), layout.names.size(), layout.header_line));
    layout.tried = "layouts tried: " + fmt::format("{}", fmt::join(tried, "; "));
    return layout;
  }
  if (!consistent) tried.push_back("table (no separator occurs the same number of times)");
  tried.push_back(fmt::format("whitespace columns (chosen: {} columns, names from {})",
                              layout.names.size(), layout.names_source));
  layout.tried = "layouts tried: " + fmt::format("{}", fmt::join(tried, "; "));
  return layout;
}

}  // namespace shearrev::io::detail
