// Delimited text reader (CSV, semicolon, tab).
//
// Layout accepted, top to bottom:
//   `# key: value` metadata lines (also `# key = value`; other `#` lines are comments),
//   a header row of channel names, `name [unit]` or `name (unit)`,
//   optionally a units row (every non-empty cell non-numeric; `[s]`, `(s)` or `s`),
//   data rows. Blank lines and `#` lines between data rows are skipped.
// Units are converted to SI on reading (core/units.hpp): a channel whose unit parses gets the SI
// unit and keeps the unit as written in `original_unit`; other units stay as written.
// A header row whose every cell is a number means there is no header: the columns are named
// "column 1", "column 2", ... and that row is data.
//
// The separator is detected from the header and the first data rows: the first of tab, ';'
// and ',' that occurs the same nonzero number of times in all of them (a decimal comma file
// therefore resolves to ';' or tab). With ';' or tab as separator a decimal comma is accepted
// in every number. A trailing separator after the last column is accepted.
//
// Speed: one pass over the buffer; fields are views into it, numbers go through
// std::from_chars, channel vectors are reserved from a row-count bound, and channels that are
// not requested are split but never converted.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <optional>
#include <unordered_map>

#include "core/atomic_file.hpp"
#include "core/units.hpp"
#include "io/mapped_file.hpp"
#include "io/readers.hpp"
#include "io/text_common.hpp"

namespace shearrev::io {
namespace {
using detail::FieldSplitter;
using detail::LineReader;
using detail::NumberStatus;

constexpr std::size_t kMaxMetadataEntries = 10000;
constexpr std::size_t kSeparatorProbeRows = 5;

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

char detect_separator(std::string_view header, const std::vector<std::string_view>& rows) {
  constexpr std::array<char, 3> kCandidates = {'\t', ';', ','};
  for (const char candidate : kCandidates) {
    const std::size_t in_header = count_outside_quotes(header, candidate);
    if (in_header == 0) continue;
    const bool consistent = std::all_of(rows.begin(), rows.end(), [&](std::string_view row) {
      const std::size_t n = count_outside_quotes(row, candidate);
      // A trailing separator on either side is tolerated.
      return n == in_header || n + 1 == in_header || n == in_header + 1;
    });
    if (consistent) return candidate;
  }
  for (const char candidate : kCandidates) {
    if (count_outside_quotes(header, candidate) > 0) return candidate;
  }
  // One column: tab, so that a decimal comma in the data is read as such.
  return '\t';
}

/// "stress [Pa]" -> ("stress", "Pa"); "stress (Pa)" -> ("stress", "Pa"); "stress" -> ("stress",
/// "").
void split_name_unit(std::string_view text, std::string& name, std::string& unit) {
  text = detail::trim(text);
  name.assign(text);
  unit.clear();
  if (text.size() < 3) return;
  const char close = text.back();
  const char open = close == ']' ? '[' : (close == ')' ? '(' : '\0');
  if (open == '\0') return;
  const std::size_t at = text.rfind(open);
  if (at == std::string_view::npos || at == 0) return;
  name.assign(detail::trim(text.substr(0, at)));
  unit.assign(detail::trim(text.substr(at + 1, text.size() - at - 2)));
  if (name.empty()) {
    name.assign(text);
    unit.clear();
  }
}

std::string strip_unit_brackets(std::string_view cell) {
  cell = detail::trim(cell);
  if (cell.size() >= 2 && ((cell.front() == '[' && cell.back() == ']') ||
                           (cell.front() == '(' && cell.back() == ')'))) {
    cell = detail::trim(cell.substr(1, cell.size() - 2));
  }
  return std::string(cell);
}

bool is_comment_or_blank(std::string_view line) {
  const std::string_view t = detail::trim(line);
  return t.empty() || t.front() == '#';
}

/// Seconds per unit of a time column, or nullopt when the unit is not a time unit.
std::optional<double> time_unit_scale(std::string_view unit) {
  if (unit.empty() || unit == "s" || unit == "sec") return 1.0;
  if (unit == "ms") return 1e-3;
  if (unit == "min") return 60.0;
  if (unit == "h") return 3600.0;
  return std::nullopt;
}

bool is_time_name(std::string_view name) {
  return detail::iequals(name, "time") || detail::iequals(name, "t") ||
         detail::iequals(name, "time_s") || detail::iequals(name, "time_ms");
}

struct MetadataLine {
  std::size_t line = 0;
  std::string value;
};

}  // namespace

Expected<Dataset> parse_delimited(std::string_view bytes, std::string_view file_name,
                                  const ReadOptions& options) {
  std::string storage;
  std::string_view text;
  const detail::TextEncoding encoding = detail::decode_to_utf8(bytes, storage, text);

  Dataset dataset;
  dataset.format = "csv";
  dataset.path = std::string(file_name);
  dataset.properties.set("encoding", std::string(detail::encoding_name(encoding)));
  Block block;
  block.name = detail::file_stem(file_name);

  // --- metadata lines and the header row -------------------------------------------------
  LineReader lines(text);
  std::string_view line;
  std::unordered_map<std::string, std::size_t> metadata_line_of;
  bool have_header = false;
  LineReader before_header = lines;
  while (true) {
    before_header = lines;
    if (!lines.next(line)) break;
    const std::string_view t = detail::trim(line);
    if (t.empty()) continue;
    if (t.front() != '#') {
      have_header = true;
      break;
    }
    std::string_view body = detail::trim(t.substr(1));
    std::size_t colon = body.find(':');
    if (colon == std::string_view::npos) colon = body.find('=');
    if (colon == std::string_view::npos || colon == 0) continue;  // a plain comment
    const std::string key(detail::trim(body.substr(0, colon)));
    if (key.empty()) continue;
    if (block.properties.size() >= kMaxMetadataEntries && !block.properties.contains(key)) {
      return make_error(ErrorCode::kUnsupported,
                        "{}:{}: more than {} metadata lines; expected at most {} '# key: value' "
                        "lines before the header",
                        file_name, lines.line_number(), kMaxMetadataEntries, kMaxMetadataEntries);
    }
    metadata_line_of[key] = lines.line_number();
    block.properties.set(key, std::string(detail::trim(body.substr(colon + 1))));
  }
  if (!have_header) {
    if (block.properties.empty()) {
      return make_error(ErrorCode::kParse,
                        "{}:1: empty file; expected a header row of channel names and rows of "
                        "numbers",
                        file_name);
    }
    return make_error(ErrorCode::kParse,
                      "{}:{}: the file ends after its metadata; expected a header row of channel "
                      "names and rows of numbers",
                      file_name, lines.line_number());
  }
  const std::size_t header_line = lines.line_number();
  const std::string_view header = line;

  // --- separator -------------------------------------------------------------------------
  std::vector<std::string_view> probe;
  {
    LineReader look = lines;
    std::string_view row;
    while (probe.size() < kSeparatorProbeRows && look.next(row)) {
      if (!is_comment_or_blank(row)) probe.push_back(row);
    }
  }
  const char separator = detect_separator(header, probe);
  const bool decimal_comma = separator != ',';
  dataset.properties.set("separator", separator == '\t' ? "tab" : std::string(1, separator));
  dataset.properties.set("decimal_comma_accepted", decimal_comma ? "yes" : "no");

  // --- header, units row -----------------------------------------------------------------
  std::vector<std::string> cells = detail::split_fields(header, separator);
  if (cells.size() > 1 && cells.back().empty()) cells.pop_back();  // trailing separator
  const std::size_t ncols = cells.size();
  std::vector<std::string> names(ncols);
  std::vector<std::string> units(ncols);
  const bool headerless = std::all_of(cells.begin(), cells.end(), [&](const std::string& c) {
    double ignored = 0.0;
    return detail::parse_number(c, decimal_comma, ignored) == NumberStatus::kOk;
  });
  std::size_t last_header_line = header_line;
  if (headerless) {
    lines = before_header;  // the first row is data
    last_header_line = header_line - 1;
  } else {
    for (std::size_t k = 0; k < ncols; ++k) split_name_unit(cells[k], names[k], units[k]);
    LineReader save = lines;
    std::string_view row;
    bool units_row = false;
    while (lines.next(row)) {
      if (is_comment_or_blank(row)) continue;
      const std::vector<std::string> unit_cells = detail::split_fields(row, separator);
      units_row = std::any_of(unit_cells.begin(), unit_cells.end(),
                              [](const std::string& c) { return !c.empty(); }) &&
                  std::all_of(unit_cells.begin(), unit_cells.end(), [&](const std::string& c) {
                    double ignored = 0.0;
                    return c.empty() || detail::parse_number(c, decimal_comma, ignored) ==
                                            NumberStatus::kNotANumber;
                  });
      if (units_row) {
        for (std::size_t k = 0; k < ncols && k < unit_cells.size(); ++k) {
          std::string unit = strip_unit_brackets(unit_cells[k]);
          if (units[k].empty()) units[k] = std::move(unit);
        }
        last_header_line = lines.line_number();
      }
      break;
    }
    if (!units_row) lines = save;
  }
  detail::make_unique_names(names);

  // --- which columns to decode -----------------------------------------------------------
  std::optional<std::size_t> time_column;
  double time_scale = 1.0;
  for (std::size_t k = 0; k < ncols && !time_column; ++k) {
    if (!is_time_name(names[k])) continue;
    std::string_view unit = units[k];
    if (unit.empty() && detail::iequals(names[k], "time_ms")) unit = "ms";
    if (const auto scale = time_unit_scale(unit)) {
      time_column = k;
      time_scale = *scale;
    }
  }
  std::vector<char> decode(ncols, 0);
  bool any_decoded = false;
  for (std::size_t k = 0; k < ncols; ++k) {
    decode[k] = options.wants(names[k]) ? 1 : 0;
    if (decode[k] != 0 && (!time_column || k != *time_column)) any_decoded = true;
  }
  if (time_column && any_decoded && !options.metadata_only) decode[*time_column] = 1;

  // Reserve from a bound on the rows: at most one per remaining line, and a row of n numbers
  // takes at least 2n bytes, so the reservation never exceeds ~4x the input.
  std::vector<std::vector<double>> samples(ncols);
  {
    const std::string_view rest = lines.rest();
    const auto newlines = static_cast<std::size_t>(std::count(rest.begin(), rest.end(), '\n'));
    const std::size_t bound = std::min(newlines + 1, rest.size() / (2 * ncols) + 1);
    for (std::size_t k = 0; k < ncols; ++k) {
      if (decode[k] != 0) samples[k].reserve(bound);
    }
  }

  // --- data rows -------------------------------------------------------------------------
  const std::string_view separator_name =
      separator == '\t' ? "tab" : std::string_view(&separator, 1);
  std::size_t rows = 0;
  while (lines.next(line)) {
    if (line.empty()) continue;
    const char first = line.front();
    if (first == '#') continue;
    if ((first == ' ' || first == '\t' || first == separator) &&
        detail::is_blank(line, separator)) {
      continue;
    }
    if (first == ' ' && detail::trim(line).front() == '#') continue;
    FieldSplitter splitter(line, separator);
    std::string_view field;
    std::size_t col = 0;
    while (true) {
      if (col < ncols && decode[col] != 0) {
        double value = 0.0;
        if (splitter.next_plain_number(value)) {
          samples[col].push_back(value);
          ++col;
          continue;
        }
      }
      if (!splitter.next(field)) break;
      if (col >= ncols) {
        if (col == ncols && splitter.done() && detail::trim(field).empty()) break;  // trailing ','
        std::size_t fields = col + 1;
        while (splitter.next(field)) ++fields;
        return make_error(ErrorCode::kParse,
                          "{}:{}: row has {} fields but the header (line {}) has {} columns; "
                          "expected {} fields separated by '{}'",
                          file_name, lines.line_number(), fields, header_line, ncols, ncols,
                          separator_name);
      }
      if (decode[col] != 0) {
        double value = 0.0;
        const NumberStatus status = detail::parse_number(field, decimal_comma, value);
        if (status != NumberStatus::kOk) {
          return make_error(ErrorCode::kParse, "{}:{}: column {} ('{}'): '{}' is {}", file_name,
                            lines.line_number(), col + 1, names[col], detail::printable(field),
                            detail::describe(status));
        }
        samples[col].push_back(value);
      }
      ++col;
    }
    if (col < ncols) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: row has {} fields but the header (line {}) has {} columns; "
                        "expected {} fields separated by '{}'",
                        file_name, lines.line_number(), col, header_line, ncols, ncols,
                        separator_name);
    }
    ++rows;
  }
  if (rows == 0) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: header only: no data rows after the header (line {}); expected rows "
                      "of numbers",
                      file_name, std::max(lines.line_number(), last_header_line + 1), header_line);
  }

  // --- channels and time base ------------------------------------------------------------
  block.channels.resize(ncols);
  for (std::size_t k = 0; k < ncols; ++k) {
    Channel& channel = block.channels[k];
    channel.name = names[k];
    channel.unit = units[k];
    channel.count = rows;
    channel.decoded = decode[k] != 0;
    if (channel.decoded) {
      channel.samples = std::move(samples[k]);
      // The reservation is a bound on the rows; give back only a large excess (blank or
      // comment lines), since shrinking copies the whole vector.
      if (channel.samples.capacity() > channel.samples.size() + channel.samples.size() / 4 + 64) {
        channel.samples.shrink_to_fit();
      }
    }
    // Units to SI on reading (the time column is converted below, with its own rules); units
    // that do not parse (raw DAQ volts, odd status units) stay as written.
    if (!time_column || k != *time_column) convert_channel_to_si(channel);
  }
  if (time_column) {
    Channel& time = block.channels[*time_column];
    time.properties.set("original_unit", time.unit);
    if (time_scale != 1.0) {
      for (double& t : time.samples) t *= time_scale;
    }
    time.unit = "s";
    for (std::size_t k = 0; k < ncols; ++k) {
      if (k != *time_column) block.channels[k].time_channel = time.name;
    }
  } else {
    auto metadata_number = [&](const char* key, bool positive) -> Expected<std::optional<double>> {
      if (!block.properties.contains(key)) return std::optional<double>();
      const std::optional<double> value = block.properties.get_number(key);
      if (!value || (positive && !(*value > 0.0))) {
        return make_error(ErrorCode::kParse, "{}:{}: metadata '{}' is '{}'; expected a {}number",
                          file_name, metadata_line_of[key], key,
                          detail::printable(*block.properties.get(key)),
                          positive ? "positive " : "finite ");
      }
      return value;
    };
    SHEARREV_ASSIGN_OR_RETURN(const std::optional<double> dt, metadata_number("dt_s", true));
    SHEARREV_ASSIGN_OR_RETURN(const std::optional<double> rate,
                              metadata_number("sample_rate_hz", true));
    SHEARREV_ASSIGN_OR_RETURN(const std::optional<double> t0, metadata_number("t0_s", false));
    if (dt || rate) {
      const TimeBase base{.t0_s = t0.value_or(0.0), .dt_s = dt ? *dt : 1.0 / *rate};
      if (!std::isfinite(base.dt_s)) {
        return make_error(ErrorCode::kParse,
                          "{}:{}: metadata 'sample_rate_hz' is too small to give a finite "
                          "sampling interval; expected a positive rate in Hz",
                          file_name, metadata_line_of["sample_rate_hz"]);
      }
      for (Channel& channel : block.channels) channel.time_base = base;
    }
  }
  dataset.blocks.push_back(std::move(block));
  return dataset;
}

Expected<Dataset> read_delimited(const std::filesystem::path& path, const ReadOptions& options) {
  MappedFile mapped;
  if (mapped.map_if_large(path)) return parse_delimited(mapped.bytes(), path.string(), options);
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(path));
  return parse_delimited(bytes, path.string(), options);
}

}  // namespace shearrev::io
