#include "results/table.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>

#include "core/atomic_file.hpp"
#include "core/dataset.hpp"  // printable_name: cells may hold line ends

namespace shearrev::results {

namespace {

// A cell that holds no value: empty, or nan / null in any case.
bool is_no_value(std::string_view s) {
  if (s.empty()) return true;
  if (s.size() != 3 && s.size() != 4) return false;
  std::string lower(s);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return lower == "nan" || lower == "null";
}

// Blanks around an unquoted cell are not part of it ("1, 2" is two numbers).
std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Splits one CSV record starting at `pos`; advances `pos` past its line end. `line` counts
// physical lines (a quoted field may span several).
Expected<std::vector<std::string>> split_record(std::string_view bytes, std::size_t& pos,
                                                std::size_t& line, const std::string& path) {
  std::vector<std::string> cells;
  std::string cell;
  bool quoted = false;
  bool was_quoted = false;
  const std::size_t start_line = line;
  while (pos < bytes.size()) {
    const char c = bytes[pos++];
    if (quoted) {
      if (c == '"') {
        if (pos < bytes.size() && bytes[pos] == '"') {
          cell += '"';
          ++pos;
        } else {
          quoted = false;
        }
      } else {
        if (c == '\n') ++line;
        cell += c;
      }
      continue;
    }
    if (c == '"' && trim(cell).empty() && !was_quoted) {
      cell.clear();  // blanks before an opening quote are not part of the cell
      quoted = true;
      was_quoted = true;
    } else if (c == ',') {
      cells.push_back(was_quoted ? std::move(cell) : std::string(trim(cell)));
      cell.clear();
      was_quoted = false;
    } else if (c == '\n') {
      ++line;
      break;
    } else if (c != '\r') {
      cell += c;
    }
  }
  if (quoted) {
    return make_error(ErrorCode::kParse, "{}:{}: a quoted cell is never closed; expected '\"'",
                      path, start_line);
  }
  cells.push_back(was_quoted ? std::move(cell) : std::string(trim(cell)));
  return cells;
}

}  // namespace

std::optional<std::size_t> Table::column_index(std::string_view name) const {
  for (std::size_t k = 0; k < columns.size(); ++k) {
    if (columns[k] == name) return k;
  }
  return std::nullopt;
}

Expected<std::vector<std::string>> Table::text(std::string_view name) const {
  const auto k = column_index(name);
  if (!k) {
    std::string list;
    for (const auto& c : columns) list += (list.empty() ? "" : ", ") + printable_name(c);
    return make_error(ErrorCode::kNotFound, "{}: no column '{}'; the table has: {}", path,
                      printable_name(name), list);
  }
  std::vector<std::string> out;
  out.reserve(rows.size());
  for (const auto& row : rows) out.push_back(row[*k]);
  return out;
}

Expected<std::vector<double>> Table::numbers(std::string_view name) const {
  SHEARREV_ASSIGN_OR_RETURN(std::vector<std::string> cells, text(name));
  std::vector<double> out;
  out.reserve(cells.size());
  for (std::size_t r = 0; r < cells.size(); ++r) {
    const std::string& s = cells[r];
    if (is_no_value(s)) {
      out.push_back(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    double v = 0.0;
    const char* begin = s.data() + (s.front() == '+' ? 1 : 0);  // from_chars takes no '+'
    const auto [end, ec] = std::from_chars(begin, s.data() + s.size(), v);
    if (ec != std::errc() || end != s.data() + s.size()) {
      return make_error(ErrorCode::kParse, "{}:{}: column '{}' holds '{}'; expected a number", path,
                        row_lines[r], printable_name(name), printable_name(s));
    }
    out.push_back(v);
  }
  return out;
}

Expected<std::vector<std::size_t>> Table::counts(std::string_view name) const {
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<double> values, numbers(name));
  std::vector<std::size_t> out;
  out.reserve(values.size());
  for (std::size_t r = 0; r < values.size(); ++r) {
    const double v = values[r];
    // Whole, >= 0 and below 2^53, where doubles count exactly.
    if (!(std::isfinite(v) && v >= 0.0 && v == std::floor(v) && v < 9.007199254740992e15)) {
      return make_error(
          ErrorCode::kParse, "{}:{}: column '{}' holds '{}'; expected a whole number >= 0", path,
          row_lines[r], printable_name(name), printable_name(rows[r][*column_index(name)]));
    }
    out.push_back(static_cast<std::size_t>(v));
  }
  return out;
}

Expected<Table> parse_table(std::string_view bytes, const std::string& path) {
  Table table;
  table.path = path;
  std::size_t pos = 0, line = 1;
  if (bytes.substr(0, 3) == "\xEF\xBB\xBF") pos = 3;
  // Comment and blank lines before the header.
  while (pos < bytes.size() && (bytes[pos] == '#' || bytes[pos] == '\n' || bytes[pos] == '\r')) {
    const std::size_t end = bytes.find('\n', pos);
    pos = end == std::string_view::npos ? bytes.size() : end + 1;
    ++line;
  }
  if (pos >= bytes.size()) {
    return make_error(ErrorCode::kParse, "{}: empty table; expected a header line", path);
  }
  const std::size_t header_line = line;
  table.header_line = header_line;
  SHEARREV_ASSIGN_OR_RETURN(table.columns, split_record(bytes, pos, line, path));
  for (std::size_t k = 0; k < table.columns.size(); ++k) {
    if (table.columns[k].empty()) {
      return make_error(ErrorCode::kParse, "{}:{}: header column {} is empty; expected a name",
                        path, header_line, k + 1);
    }
  }
  while (pos < bytes.size()) {
    const std::size_t row_line = line;
    if (bytes[pos] == '\n' ||
        (bytes[pos] == '\r' && pos + 1 < bytes.size() && bytes[pos + 1] == '\n')) {
      pos = bytes.find('\n', pos) + 1;
      ++line;
      continue;
    }
    SHEARREV_ASSIGN_OR_RETURN(std::vector<std::string> cells, split_record(bytes, pos, line, path));
    if (cells.size() != table.columns.size()) {
      return make_error(ErrorCode::kParse, "{}:{}: {} cells; expected {} as in the header", path,
                        row_line, cells.size(), table.columns.size());
    }
    table.rows.push_back(std::move(cells));
    table.row_lines.push_back(row_line);
  }
  return table;
}

Expected<Table> read_table(const std::filesystem::path& path) {
  SHEARREV_ASSIGN_OR_RETURN(std::string bytes, read_file_bytes(path));
  return parse_table(bytes, path.string());
}

}  // namespace shearrev::results
