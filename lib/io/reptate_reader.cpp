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
/// whitespace-separated.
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
  const std::size_t parameter_line = lines.line_number();
  {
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
      SHEARREV_RETURN_IF_ERROR(detail::set_property(block.properties, key, std::string(value),
                                                    file_name, parameter_line));
      if (detail::iequals(key, "T") || detail::iequals(key, "temp")) {
        const auto t_c = temperature_value(value);
        if (!t_c) {
          return make_error(ErrorCode::kParse,
                            "{}:{}: parameter '{}' is '{}'; expected a temperature in degC",
                            file_name, parameter_line, key, detail::printable(value));
        }
        block.properties.set("temperature_C", fmt::format("{}", *t_c));
      }
    }
  }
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
  std::vector<std::string> units;
  detail::LineReader look = lines;
  std::string_view next;
  while (look.next(next) && skip_line(next)) {
  }
  if (!skip_line(next)) {
    std::vector<std::string> cells = split_header(next);
    const bool any_number = std::any_of(cells.begin(), cells.end(), [](const std::string& c) {
      double v = 0.0;
      return detail::parse_number(c, false, v) == detail::NumberStatus::kOk;
    });
    if (!any_number) {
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
    }
  }
  detail::VendorTable table(file_name, std::move(names), std::move(units), header_line);
  while (lines.next(line)) {
    if (skip_line(line)) continue;
    SHEARREV_RETURN_IF_ERROR(table.add_row(split_whitespace(line), lines.line_number()));
  }
  if (table.rows() == 0) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: no data rows after the header (line {}); expected rows of numbers",
                      file_name, lines.line_number() + 1, header_line);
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
