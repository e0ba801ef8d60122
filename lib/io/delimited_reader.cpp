// Delimited text reader (CSV, semicolon, tab, wide X,Y pairs, whitespace-separated columns).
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
// Two more layouts (issue 12; detection in delimited_layout.hpp, which says exactly when each
// is taken): wide X,Y pairs (one block per pair, named by the first row's cell; a name such as
// `97C`, `97 °C` or `T=97` gives the block property `temperature_C`; dataset property
// `layout`), and whitespace-separated columns (runs of spaces/tabs, names from the header,
// `#N: name` lines or a `#` names line, else `column_1` ...). Errors after the layout is chosen
// end with "layouts tried: ..." naming each layout considered and why.
//
// Time column: the first column named time / t / elapsed time / step time / ... (see
// text_common.hpp time_column_unit) whose unit is a time unit: `time [s]`, `time (ms)`, a units
// row, or a name suffix `time_s`, `t_ms`, `elapsed_min` (no unit: seconds). It becomes the explicit
// time channel of the others; else `sample_rate_hz` (or `dt_s`) metadata gives a uniform time base.
//
// Speed: one pass over the buffer; fields are views into it, numbers go through
// std::from_chars, channel vectors are reserved from a row-count bound, and channels that are
// not requested are split but never converted.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <optional>
#include <unordered_map>

#include "core/atomic_file.hpp"
#include "core/units.hpp"
#include "io/delimited_layout.hpp"
#include "io/mapped_file.hpp"
#include "io/readers.hpp"
#include "io/text_common.hpp"

namespace shearrev::io {
namespace {
using detail::FieldSplitter;
using detail::LineReader;
using detail::NumberStatus;

constexpr std::size_t kMaxMetadataEntries = 10000;

struct MetadataLine {
  std::size_t line = 0;
  std::string value;
};

bool skip_data_line(std::string_view line, char separator) {
  if (line.empty()) return true;
  const char first = line.front();
  if (first == '#') return true;
  if ((first == ' ' || first == '\t' || first == separator) && detail::is_blank(line, separator)) {
    return true;
  }
  if ((first == ' ' || first == '\t') && detail::trim(line).front() == '#') return true;
  return false;
}

/// Decoded columns of the table and whitespace layouts.
struct ColumnData {
  std::vector<char> decode;
  std::vector<std::vector<double>> samples;
  std::size_t rows = 0;
};

/// Reserves from a bound on the rows: at most one per remaining line, and a row of n numbers
/// takes at least 2n bytes, so the reservation never exceeds ~4x the input.
void reserve_rows(const LineReader& lines, ColumnData& data) {
  const std::string_view rest = lines.rest();
  const std::size_t ncols = data.decode.size();
  const auto newlines = static_cast<std::size_t>(std::count(rest.begin(), rest.end(), '\n'));
  const std::size_t bound = std::min(newlines + 1, rest.size() / (2 * ncols) + 1);
  for (std::size_t k = 0; k < ncols; ++k) {
    if (data.decode[k] != 0) data.samples[k].reserve(bound);
  }
}

/// Rows of the table layout: fields at the separator, a trailing separator accepted.
Status parse_table_rows(LineReader& lines, const detail::DelimitedLayout& layout,
                        std::string_view file_name, ColumnData& data) {
  const char separator = layout.separator;
  const std::size_t ncols = layout.names.size();
  const std::string_view separator_name =
      separator == '\t' ? "tab" : std::string_view(&separator, 1);
  std::string_view line;
  while (lines.next(line)) {
    if (skip_data_line(line, separator)) continue;
    FieldSplitter splitter(line, separator);
    std::string_view field;
    std::size_t col = 0;
    while (true) {
      if (col < ncols && data.decode[col] != 0) {
        double value = 0.0;
        if (splitter.next_plain_number(value)) {
          data.samples[col].push_back(value);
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
                          "expected {} fields separated by '{}'; {}",
                          file_name, lines.line_number(), fields, layout.header_line, ncols, ncols,
                          separator_name, layout.tried);
      }
      if (data.decode[col] != 0) {
        double value = 0.0;
        const NumberStatus status = detail::parse_number(field, layout.decimal_comma, value);
        if (status != NumberStatus::kOk) {
          return make_error(ErrorCode::kParse, "{}:{}: column {} ('{}'): '{}' is {}; {}", file_name,
                            lines.line_number(), col + 1, layout.names[col],
                            detail::printable(field), detail::describe(status), layout.tried);
        }
        data.samples[col].push_back(value);
      }
      ++col;
    }
    if (col < ncols) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: row has {} fields but the header (line {}) has {} columns; "
                        "expected {} fields separated by '{}'; {}",
                        file_name, lines.line_number(), col, layout.header_line, ncols, ncols,
                        separator_name, layout.tried);
    }
    ++data.rows;
  }
  return Status::ok();
}

/// Rows of the whitespace layout: fields at runs of spaces and tabs.
Status parse_whitespace_rows(LineReader& lines, const detail::DelimitedLayout& layout,
                             std::string_view file_name, ColumnData& data) {
  const std::size_t ncols = layout.names.size();
  std::string_view line;
  while (lines.next(line)) {
    if (skip_data_line(line, '\t')) continue;
    std::size_t col = 0;
    std::size_t k = 0;
    while (k < line.size()) {
      while (k < line.size() && (line[k] == ' ' || line[k] == '\t')) ++k;
      if (k >= line.size()) break;
      const std::size_t start = k;
      while (k < line.size() && line[k] != ' ' && line[k] != '\t') ++k;
      const std::string_view field = line.substr(start, k - start);
      if (col >= ncols) {
        const std::size_t fields = col + detail::split_blank_runs(line.substr(start)).size();
        return make_error(ErrorCode::kParse,
                          "{}:{}: row has {} fields but line {} has {} columns; expected {} "
                          "fields separated by blanks; {}",
                          file_name, lines.line_number(), fields, layout.header_line, ncols, ncols,
                          layout.tried);
      }
      if (data.decode[col] != 0) {
        double value = 0.0;
        const NumberStatus status = detail::parse_number(field, layout.decimal_comma, value);
        if (status != NumberStatus::kOk) {
          return make_error(ErrorCode::kParse, "{}:{}: column {} ('{}'): '{}' is {}; {}", file_name,
                            lines.line_number(), col + 1, layout.names[col],
                            detail::printable(field), detail::describe(status), layout.tried);
        }
        data.samples[col].push_back(value);
      }
      ++col;
    }
    if (col < ncols) {
      return make_error(ErrorCode::kParse,
                        "{}:{}: row has {} fields but line {} has {} columns; expected {} fields "
                        "separated by blanks; {}",
                        file_name, lines.line_number(), col, layout.header_line, ncols, ncols,
                        layout.tried);
    }
    ++data.rows;
  }
  return Status::ok();
}

/// Rows of the wide X,Y-pair layout into one block per pair (see delimited_layout.hpp).
Status parse_wide_rows(LineReader& lines, const detail::DelimitedLayout& layout,
                       std::string_view file_name, const ReadOptions& options,
                       const Properties& metadata, Dataset& dataset) {
  const std::size_t npairs = layout.pairs.size();
  const char separator = layout.separator;
  std::vector<std::vector<double>> x(npairs), y(npairs);
  std::vector<std::size_t> count(npairs, 0);
  std::vector<char> decode_x(npairs, 0), decode_y(npairs, 0);
  for (std::size_t k = 0; k < npairs; ++k) {
    decode_x[k] = !options.metadata_only && options.wants(layout.pairs[k].x_name) ? 1 : 0;
    decode_y[k] = !options.metadata_only && options.wants(layout.pairs[k].y_name) ? 1 : 0;
  }
  std::vector<std::string_view> cells(2 * npairs);
  std::size_t rows = 0;
  std::string_view line;
  while (lines.next(line)) {
    if (skip_data_line(line, separator)) continue;
    std::fill(cells.begin(), cells.end(), std::string_view());
    FieldSplitter splitter(line, separator);
    std::string_view field;
    std::size_t index = 0;
    while (splitter.next(field)) {
      if (index < cells.size()) {
        cells[index] = detail::trim(field);
      } else if (!detail::trim(field).empty()) {
        std::size_t fields = index + 1;
        while (splitter.next(field)) ++fields;
        return make_error(
            ErrorCode::kParse,
            "{}:{}: row has {} fields but the file has {} X,Y pairs (line {}); "
            "expected at most {} fields separated by '{}'; {}",
            file_name, lines.line_number(), fields, npairs, layout.last_header_line, cells.size(),
            separator == '\t' ? std::string("tab") : std::string(1, separator), layout.tried);
      }
      ++index;
    }
    for (std::size_t k = 0; k < npairs; ++k) {
      const std::string_view xs = cells[2 * k], ys = cells[2 * k + 1];
      if (xs.empty() && ys.empty()) continue;  // this pair has ended (a ragged end)
      const detail::WidePair& pair = layout.pairs[k];
      if (xs.empty() || ys.empty()) {
        return make_error(ErrorCode::kParse,
                          "{}:{}: pair {} ('{}'): {} is '{}' but {} is '{}'; expected both values "
                          "of the pair or neither; {}",
                          file_name, lines.line_number(), k + 1, detail::printable(pair.block_name),
                          pair.x_name, detail::printable(xs), pair.y_name, detail::printable(ys),
                          layout.tried);
      }
      for (int c = 0; c < 2; ++c) {
        const std::string_view text = c == 0 ? xs : ys;
        const bool decode = (c == 0 ? decode_x[k] : decode_y[k]) != 0;
        if (!decode && options.metadata_only) continue;
        double value = 0.0;
        const NumberStatus status = detail::parse_number(text, layout.decimal_comma, value);
        if (status != NumberStatus::kOk) {
          return make_error(ErrorCode::kParse, "{}:{}: column {} ('{}' {}): '{}' is {}; {}",
                            file_name, lines.line_number(), 2 * k + c + 1,
                            detail::printable(pair.block_name), c == 0 ? pair.x_name : pair.y_name,
                            detail::printable(text), detail::describe(status), layout.tried);
        }
        if (decode) (c == 0 ? x[k] : y[k]).push_back(value);
      }
      ++count[k];
    }
    ++rows;
  }
  if (rows == 0 || std::all_of(count.begin(), count.end(), [](std::size_t n) { return n == 0; })) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: header only: no data rows after the X,Y header (line {}); expected "
                      "rows of X,Y values; {}",
                      file_name, std::max(lines.line_number(), layout.last_header_line + 1),
                      layout.last_header_line, layout.tried);
  }
  dataset.properties.set("layout", std::string(detail::layout_name(layout.kind)));
  for (std::size_t k = 0; k < npairs; ++k) {
    const detail::WidePair& pair = layout.pairs[k];
    Block block;
    block.name = pair.block_name;
    block.properties = metadata;
    block.properties.set("pair_index", std::to_string(k + 1));
    double t = 0.0;
    if (!metadata.contains("temperature_C") && detail::temperature_from_name(pair.block_name, t)) {
      block.properties.set("temperature_C", fmt::format("{}", t));
      block.properties.set("temperature_source", "the block name (first row of the file)");
    }
    for (int c = 0; c < 2; ++c) {
      Channel channel;
      channel.name = c == 0 ? pair.x_name : pair.y_name;
      channel.unit = c == 0 ? pair.x_unit : pair.y_unit;
      channel.count = count[k];
      channel.decoded = (c == 0 ? decode_x[k] : decode_y[k]) != 0;
      if (channel.decoded) channel.samples = std::move(c == 0 ? x[k] : y[k]);
      convert_channel_to_si(channel);
      block.channels.push_back(std::move(channel));
    }
    dataset.blocks.push_back(std::move(block));
  }
  return Status::ok();
}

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
  std::vector<detail::CommentLine> comments;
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
    if (colon == std::string_view::npos || colon == 0) {  // a plain comment
      if (!body.empty()) comments.push_back({lines.line_number(), std::string(body), 0});
      continue;
    }
    const std::string key(detail::trim(body.substr(0, colon)));
    if (key.empty()) continue;
    if (block.properties.size() >= kMaxMetadataEntries && !block.properties.contains(key)) {
      return make_error(ErrorCode::kUnsupported,
                        "{}:{}: more than {} metadata lines; expected at most {} '# key: value' "
                        "lines before the header",
                        file_name, lines.line_number(), kMaxMetadataEntries, kMaxMetadataEntries);
    }
    const std::string value(detail::trim(body.substr(colon + 1)));
    // `#N: name` (LF_DEM's column list): kept as metadata unless the whitespace layout takes
    // it as a column name.
    if (std::all_of(key.begin(), key.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
        key.size() <= 6 && body[colon] == ':') {
      comments.push_back({lines.line_number(), value, static_cast<std::size_t>(std::stoul(key))});
    }
    metadata_line_of[key] = lines.line_number();
    block.properties.set(key, value);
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

  // --- layout ----------------------------------------------------------------------------
  detail::DelimitedLayout layout = detail::detect_delimited_layout(before_header, comments);
  if (layout.kind == detail::DelimitedLayoutKind::kWidePairs) {
    dataset.properties.set("separator",
                           layout.separator == '\t' ? "tab" : std::string(1, layout.separator));
    dataset.properties.set("decimal_comma_accepted", layout.decimal_comma ? "yes" : "no");
    lines = layout.data;
    SHEARREV_RETURN_IF_ERROR(
        parse_wide_rows(lines, layout, file_name, options, block.properties, dataset));
    return dataset;
  }
  const bool whitespace = layout.kind == detail::DelimitedLayoutKind::kWhitespace;
  if (whitespace) {
    dataset.properties.set("separator", "blanks");
    dataset.properties.set("decimal_comma_accepted", "yes");
    dataset.properties.set("layout", std::string(detail::layout_name(layout.kind)));
    dataset.properties.set("column_names", layout.names_source);
    if (!layout.numbered_names_used.empty()) {  // `#N: name` lines are names, not metadata
      Properties kept;
      for (const auto& [key, value] : block.properties.entries()) {
        const bool used =
            std::any_of(layout.numbered_names_used.begin(), layout.numbered_names_used.end(),
                        [&key = key](std::size_t n) { return key == std::to_string(n); });
        if (!used) kept.set(key, value);
      }
      block.properties = std::move(kept);
    }
  } else {
    dataset.properties.set("separator",
                           layout.separator == '\t' ? "tab" : std::string(1, layout.separator));
    dataset.properties.set("decimal_comma_accepted", layout.decimal_comma ? "yes" : "no");
  }
  lines = layout.data;
  const std::size_t ncols = layout.names.size();
  const std::vector<std::string>& names = layout.names;
  const std::vector<std::string>& units = layout.units;

  // --- which columns to decode -----------------------------------------------------------
  std::optional<std::size_t> time_column;
  detail::TimeColumnUnit time_unit;
  for (std::size_t k = 0; k < ncols && !time_column; ++k) {
    if (const auto t = detail::time_column_unit(names[k], units[k])) {
      time_column = k;
      time_unit = *t;
    }
  }
  ColumnData data;
  data.decode.assign(ncols, 0);
  data.samples.resize(ncols);
  bool any_decoded = false;
  for (std::size_t k = 0; k < ncols; ++k) {
    data.decode[k] = options.wants(names[k]) ? 1 : 0;
    if (data.decode[k] != 0 && (!time_column || k != *time_column)) any_decoded = true;
  }
  if (time_column && any_decoded && !options.metadata_only) data.decode[*time_column] = 1;
  reserve_rows(lines, data);

  // --- data rows -------------------------------------------------------------------------
  SHEARREV_RETURN_IF_ERROR(whitespace ? parse_whitespace_rows(lines, layout, file_name, data)
                                      : parse_table_rows(lines, layout, file_name, data));
  const std::size_t rows = data.rows;
  if (rows == 0) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: header only: no data rows after the header (line {}); expected rows "
                      "of numbers; {}",
                      file_name, std::max(lines.line_number(), layout.last_header_line + 1),
                      layout.header_line, layout.tried);
  }

  // --- channels and time base ------------------------------------------------------------
  block.channels.resize(ncols);
  for (std::size_t k = 0; k < ncols; ++k) {
    Channel& channel = block.channels[k];
    channel.name = names[k];
    channel.unit = units[k];
    channel.count = rows;
    channel.decoded = data.decode[k] != 0;
    if (channel.decoded) {
      channel.samples = std::move(data.samples[k]);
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
    time.properties.set("original_unit", time_unit.unit_as_written);
    if (time_unit.seconds_per_unit != 1.0) {
      for (double& t : time.samples) t *= time_unit.seconds_per_unit;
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
