// LabVIEW Measurement File (.lvm) reader, after NI's "Specification for the LabVIEW Measurement
// File" (LVM 1.0 and 2.0) and the behaviour of ladisk/lvm_read on real files.
//
// File layout: a file header (`LabVIEW Measurement`, then `tag<sep>value` lines such as
// Separator, Decimal_Separator (absent before LVM 2.0: '.'), X_Columns, Multi_Headings, Date,
// Time, Operator, Description) ending at `***End_of_Header***`; then segments, separated by blank
// lines. A segment may open with a segment header (Channels, Samples, Date, Time, Y_Unit_Label,
// X_Dimension, X0, Delta_X, Notes ...; per-channel values sit in the columns of their channel)
// ending at `***End_of_Header***`, then an optional `X_Value ...` column-heading row, then rows.
//
// Columns by X_Columns: No -> an empty first column, then one column per channel; One -> X, then
// the channels; Multi -> X, Y pairs. Anything after the channel columns is the `Comment` column:
// kept as text (block property `comment row <k>`, k = 0-based row of the segment), never parsed.
//
// Empty fields: a column may end early (its trailing fields empty or missing), which gives that
// channel fewer samples (LabVIEW writes this for channels with fewer samples, see Samples 0 in
// lvm_read's with_empty_fields.lvm). lvm_read turns such fields into NaN; we do not, because
// samples must be finite: a value after an empty field of the same column is an error naming the
// line and the column.
//
// Time base: X_Columns No -> TimeBase{X0, Delta_X} per channel (when Delta_X is given);
// One -> the X column is the explicit time channel "X_Value"; Multi -> "X_Value <k>" for channel k.
// Each segment becomes one Block named "segment <k>" (1-based).
#include <algorithm>
#include <cmath>
#include <optional>

#include "core/atomic_file.hpp"
#include "io/readers.hpp"
#include "io/text_common.hpp"

namespace shearrev::io {
namespace {
using detail::FieldSplitter;
using detail::LineReader;
using detail::NumberStatus;

constexpr std::string_view kEndOfHeader = "***End_of_Header***";
constexpr std::size_t kMaxCommentProperties = 1000;
constexpr std::size_t kMaxHeaderTags = 10000;

enum class XColumns { kNo, kOne, kMulti };

struct FileLayout {
  char separator = '\t';
  char decimal = '.';
  XColumns x_columns = XColumns::kOne;
};

std::string_view first_field(std::string_view line, char separator) {
  FieldSplitter splitter(line, separator);
  std::string_view field;
  splitter.next(field);
  return detail::trim(field);
}

/// Splits `tag<sep>value` (the value keeps inner separators, trailing separators are dropped).
void split_tag(std::string_view line, char separator, std::string_view& key,
               std::string_view& value) {
  std::size_t at = line.find(separator);
  if (at == std::string_view::npos && separator == '\t') at = line.find(',');
  if (at == std::string_view::npos) {
    key = detail::trim(line);
    value = {};
    return;
  }
  key = detail::trim(line.substr(0, at));
  value = line.substr(at + 1);
  while (!value.empty() &&
         (value.back() == separator || value.back() == ' ' || value.back() == '\t')) {
    value.remove_suffix(1);
  }
  value = detail::trim(value);
}

/// Per-channel values of a segment-header line: field 1 + k (No, One) or 1 + 2k (Multi).
struct SegmentHeader {
  std::size_t first_line = 0;
  std::optional<std::size_t> channels;
  std::vector<std::pair<std::string, std::vector<std::string>>> per_channel;  // tag -> values
  std::vector<std::size_t> per_channel_line;
  Properties properties;
};

bool is_per_channel_tag(std::string_view key) {
  return key == "Samples" || key == "Date" || key == "Time" || key == "Y_Unit_Label" ||
         key == "X_Dimension" || key == "X0" || key == "Delta_X";
}

std::string x_unit_for(std::string_view dimension) {
  if (dimension == "Time" || dimension.empty()) return "s";
  if (dimension == "Frequency") return "Hz";
  return std::string(dimension);
}

struct ColumnState {
  std::size_t count = 0;  // non-empty values so far (the column has no gaps)
  bool decode = false;
  std::vector<double> samples;
};

/// The file header: the `LabVIEW Measurement` line, then tags up to `***End_of_Header***`
/// (stored as dataset properties); gives the separator, decimal mark and X_Columns mode.
/// `lines` is left after the header.
Expected<FileLayout> read_file_header(LineReader& lines, std::string_view file_name,
                                      Dataset& dataset) {
  std::string_view line;
  bool found = false;
  while (lines.next(line)) {
    if (!detail::trim(line).empty()) {
      found = true;
      break;
    }
  }
  if (!found) {
    return make_error(ErrorCode::kParse,
                      "{}:1: empty file; expected an LVM file starting with 'LabVIEW Measurement'",
                      file_name);
  }
  constexpr std::string_view kMagic = "LabVIEW Measurement";
  if (detail::trim(line).substr(0, kMagic.size()) != kMagic) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: '{}'; expected 'LabVIEW Measurement' on the first "
                      "line of an LVM file",
                      file_name, lines.line_number(), detail::printable(detail::trim(line)));
  }
  const std::size_t header_start = lines.line_number();
  FileLayout layout;
  {
    const std::string_view after = detail::trim(line).substr(kMagic.size());
    if (!after.empty() && after.front() == ',') layout.separator = ',';
  }

  std::size_t x_columns_line = 0;
  std::string x_columns_value = "One";
  bool header_closed = false;
  while (lines.next(line)) {
    if (first_field(line, layout.separator) == kEndOfHeader) {
      header_closed = true;
      break;
    }
    if (detail::trim(line).empty()) continue;
    std::string_view key;
    std::string_view value;
    split_tag(line, layout.separator, key, value);
    if (key.empty()) continue;
    std::string joined(value);
    // A quoted value (Description) may continue over several lines.
    if (!joined.empty() && joined.front() == '"' &&
        std::count(joined.begin(), joined.end(), '"') % 2 == 1) {
      while (lines.next(line)) {
        joined += ' ';
        joined += detail::trim(line);
        if (std::count(line.begin(), line.end(), '"') % 2 == 1) break;
      }
    }
    if (key == "Separator") {
      if (detail::iequals(value, "Tab")) {
        layout.separator = '\t';
      } else if (detail::iequals(value, "Comma")) {
        layout.separator = ',';
      } else {
        return make_error(ErrorCode::kParse, "{}:{}: Separator '{}'; expected Tab or Comma",
                          file_name, lines.line_number(), detail::printable(value));
      }
    } else if (key == "Decimal_Separator") {
      // With Separator Comma the line reads "Decimal_Separator,," : take the first character.
      const std::size_t at = line.find(layout.separator);
      const std::string_view rest =
          at == std::string_view::npos ? std::string_view() : line.substr(at + 1);
      const std::string_view trimmed = detail::trim(rest);
      const char c = trimmed.empty() ? '.' : trimmed.front();
      if (c != '.' && c != ',') {
        return make_error(ErrorCode::kParse, "{}:{}: Decimal_Separator '{}'; expected '.' or ','",
                          file_name, lines.line_number(), detail::printable(trimmed));
      }
      layout.decimal = c;
      joined = std::string(1, c);
    } else if (key == "X_Columns") {
      x_columns_line = lines.line_number();
      x_columns_value = std::string(value);
    }
    if (dataset.properties.size() < kMaxHeaderTags) {
      dataset.properties.set(std::string(key), std::move(joined));
    }
  }
  if (!header_closed) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: truncated LVM header: the file header that starts at line {} has no "
                      "'{}' line; expected the header to end with it",
                      file_name, lines.line_number(), header_start, kEndOfHeader);
  }
  if (x_columns_value == "No") {
    layout.x_columns = XColumns::kNo;
  } else if (x_columns_value == "One") {
    layout.x_columns = XColumns::kOne;
  } else if (x_columns_value == "Multi") {
    layout.x_columns = XColumns::kMulti;
  } else {
    return make_error(ErrorCode::kParse, "{}:{}: X_Columns '{}'; expected No, One or Multi",
                      file_name, x_columns_line, detail::printable(x_columns_value));
  }
  return layout;
}

/// What every segment of one file shares, and the state carried from segment to segment.
struct SegmentContext {
  std::string_view file_name;
  const ReadOptions& options;
  bool decimal_comma = false;
  char sep = '\t';
  XColumns mode = XColumns::kOne;
  std::size_t stride = 1;          ///< fields per channel in the segment-header lines
  std::size_t channel_budget = 0;  ///< bounds memory on hostile inputs
  std::size_t previous_channels = 0;
  std::vector<std::string> previous_names;
};

/// A segment header, when `line` is a tag rather than a heading or a data row: read up to its
/// `***End_of_Header***` (then `line` is the line after it). False when there is none.
Expected<bool> read_segment_header(LineReader& lines, std::string_view& line,
                                   const SegmentContext& c, SegmentHeader& header) {
  header.first_line = lines.line_number();
  std::string_view f0 = first_field(line, c.sep);
  double probe = 0.0;
  const bool is_data_start =
      f0 == "X_Value" || f0.empty() ||
      detail::parse_number(f0, c.decimal_comma, probe) != NumberStatus::kNotANumber;
  if (is_data_start) return false;
  bool closed = false;
  do {
    if (first_field(line, c.sep) == kEndOfHeader) {
      closed = true;
      break;
    }
    if (detail::is_blank(line, c.sep)) continue;
    std::string_view key;
    std::string_view value;
    split_tag(line, c.sep, key, value);
    if (key == "Channels") {
      double n = 0.0;
      const std::string_view count_text = first_field(value, c.sep);
      if (detail::parse_number(count_text, false, n) != NumberStatus::kOk || n < 0 ||
          n != std::floor(n)) {
        return make_error(ErrorCode::kParse,
                          "{}:{}: Channels '{}'; expected a whole number of channels", c.file_name,
                          lines.line_number(), detail::printable(count_text));
      }
      if (n > static_cast<double>(c.channel_budget)) {
        return make_error(ErrorCode::kCorrupt,
                          "{}:{}: Channels {} is more than this file can hold; expected at "
                          "most {}",
                          c.file_name, lines.line_number(), n, c.channel_budget);
      }
      header.channels = static_cast<std::size_t>(n);
    } else if (is_per_channel_tag(key)) {
      std::vector<std::string> values;
      FieldSplitter splitter(line, c.sep);
      std::string_view field;
      splitter.next(field);  // the tag
      while (splitter.next(field)) values.emplace_back(detail::trim(field));
      header.per_channel.emplace_back(std::string(key), std::move(values));
      header.per_channel_line.push_back(lines.line_number());
    } else if (!key.empty() && header.properties.size() < kMaxHeaderTags) {
      header.properties.set(std::string(key), std::string(value));
    }
  } while (lines.next(line));
  if (!closed) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: truncated LVM segment header: the header that starts at line {} "
                      "has no '{}' line; expected the header to end with it",
                      c.file_name, lines.line_number(), header.first_line, kEndOfHeader);
  }
  if (!lines.next(line)) line = {};
  return true;
}

/// The columns of one segment: how many channels, their names and which to decode.
struct SegmentColumns {
  std::size_t nch = 0;  ///< channels (Y columns)
  std::size_t nx = 0;   ///< X columns (0, 1 or nch)
  std::size_t ncols = 0;
  std::vector<std::string> heading;
  std::size_t heading_line = 0;
  bool comment_allowed = false;
  std::vector<std::string> names;  ///< X columns first ("X_Value" / "X_Value <k>"), then Y
  std::vector<ColumnState> columns;

  /// Index in the row -> channel slot (X slots first, then Y), or none.
  [[nodiscard]] std::optional<std::size_t> slot_of(XColumns mode, std::size_t col) const {
    if (mode == XColumns::kMulti) return col % 2 == 0 ? col / 2 : nch + col / 2;
    if (col == 0) return mode == XColumns::kOne ? std::optional<std::size_t>(0) : std::nullopt;
    return nx + col - 1;
  }
};

/// The heading row (if any), the channel count (segment header, else heading, else previous
/// segment, else first row), the names (heading, else previous segment, else "channel <k>")
/// and the columns to decode. `line` is the first data row, not consumed.
Expected<SegmentColumns> segment_columns(LineReader& lines, std::string_view& line,
                                         const SegmentHeader& header, bool& have_rows,
                                         SegmentContext& c, std::size_t segment) {
  const XColumns mode = c.mode;
  SegmentColumns s;
  if (first_field(line, c.sep) == "X_Value") {
    s.heading = detail::split_fields(line, c.sep);
    s.heading_line = lines.line_number();
    if (!lines.next(line)) line = {};
  }
  have_rows = !detail::is_blank(line, c.sep);
  const std::vector<std::string>& heading = s.heading;
  const bool heading_has_comment = !heading.empty() && heading.back() == "Comment";
  std::size_t nch = 0;
  if (header.channels) {
    nch = *header.channels;
  } else if (!heading.empty()) {
    const std::size_t fields = heading.size() - (heading_has_comment ? 1 : 0);
    nch = mode == XColumns::kMulti ? fields / 2 : (fields > 0 ? fields - 1 : 0);
  } else if (c.previous_channels > 0) {
    nch = c.previous_channels;
  } else if (have_rows) {
    std::size_t fields = 0;
    FieldSplitter splitter(line, c.sep);
    std::string_view field;
    while (splitter.next(field)) ++fields;
    nch = mode == XColumns::kMulti ? fields / 2 : (fields > 0 ? fields - 1 : 0);
  }
  if (nch > c.channel_budget) {
    return make_error(ErrorCode::kCorrupt,
                      "{}:{}: segment {} has {} channels, more than this file can hold",
                      c.file_name, header.first_line, segment, nch);
  }
  c.channel_budget -= nch;
  s.nch = nch;
  const std::size_t nx = mode == XColumns::kOne ? 1 : (mode == XColumns::kMulti ? nch : 0);
  s.nx = nx;
  std::vector<std::string>& names = s.names;
  names.reserve(nx + nch);
  for (std::size_t k = 0; k < nx; ++k) {
    names.push_back(mode == XColumns::kOne ? std::string("X_Value")
                                           : "X_Value " + std::to_string(k + 1));
  }
  for (std::size_t k = 0; k < nch; ++k) {
    const std::size_t col = mode == XColumns::kMulti ? 2 * k + 1 : k + 1;
    if (col < heading.size()) {
      names.push_back(heading[col]);
    } else if (heading.empty() && k < c.previous_names.size()) {
      names.push_back(c.previous_names[k]);
    } else {
      names.push_back("channel " + std::to_string(k + 1));
    }
  }
  detail::make_unique_names(names);
  c.previous_channels = nch;
  c.previous_names.assign(names.begin() + static_cast<std::ptrdiff_t>(nx), names.end());

  s.ncols = mode == XColumns::kMulti ? 2 * nch : nch + 1;
  s.columns.resize(nx + nch);
  for (std::size_t k = 0; k < nch; ++k) {
    s.columns[nx + k].decode = c.options.wants(names[nx + k]);
  }
  for (std::size_t k = 0; k < nx; ++k) {
    bool needed = c.options.wants(names[k]);
    if (mode == XColumns::kOne) {
      for (std::size_t j = 0; j < nch; ++j) needed = needed || s.columns[nx + j].decode;
    } else {
      needed = needed || s.columns[nx + k].decode;
    }
    s.columns[k].decode = needed && !c.options.metadata_only;
  }
  s.comment_allowed = heading.empty() || heading_has_comment || heading.size() > s.ncols;
  if (have_rows) {
    const std::size_t estimate =
        std::min<std::size_t>(lines.rest().size() / (line.size() + 1) + 2, 1U << 26);
    for (auto& column : s.columns) {
      if (column.decode) column.samples.reserve(estimate);
    }
  }
  return s;
}

/// The rows of one segment, up to a blank line or the end (`line` holds the first); comments
/// go into the block's properties. Returns the number of rows.
Expected<std::size_t> read_segment_rows(LineReader& lines, std::string_view& line,
                                        const SegmentContext& c, SegmentColumns& s, Block& block) {
  const std::size_t ncols = s.ncols;
  std::size_t rows = 0;
  std::size_t comments = 0;
  bool comments_truncated = false;
  bool row_pending = true;
  while (row_pending || lines.next(line)) {
    row_pending = false;
    if (detail::is_blank(line, c.sep)) break;
    FieldSplitter splitter(line, c.sep);
    std::string_view field;
    std::size_t col = 0;
    while (col < ncols) {
      if (!splitter.next(field)) break;
      const std::optional<std::size_t> slot = s.slot_of(c.mode, col);
      if (slot) {
        ColumnState& column = s.columns[*slot];
        const std::string_view value = detail::trim(field);
        if (!value.empty()) {
          if (column.count != rows) {
            return make_error(ErrorCode::kParse,
                              "{}:{}: column {} ('{}'): a value after the column ended (it is "
                              "empty from its sample {} on); expected a column to end with "
                              "empty trailing fields, not to have gaps",
                              c.file_name, lines.line_number(), col + 1, s.names[*slot],
                              column.count);
          }
          if (column.decode) {
            double number = 0.0;
            const NumberStatus status = detail::parse_number(value, c.decimal_comma, number);
            if (status != NumberStatus::kOk) {
              return make_error(ErrorCode::kParse, "{}:{}: column {} ('{}'): '{}' is {}",
                                c.file_name, lines.line_number(), col + 1, s.names[*slot],
                                detail::printable(value), detail::describe(status));
            }
            column.samples.push_back(number);
          }
          ++column.count;
        }
      }
      ++col;
    }
    if (col == ncols) {
      const std::string_view comment = detail::trim(splitter.rest());
      if (!comment.empty()) {
        if (!s.comment_allowed) {
          return make_error(ErrorCode::kParse,
                            "{}:{}: row has more than {} fields and the heading (line {}) has "
                            "no Comment column; expected {} fields",
                            c.file_name, lines.line_number(), ncols, s.heading_line, ncols);
        }
        if (comments < kMaxCommentProperties) {
          block.properties.set("comment row " + std::to_string(rows), std::string(comment));
        } else {
          comments_truncated = true;
        }
        ++comments;
      }
    }
    ++rows;
  }
  if (comments > 0) block.properties.set("comment_rows", std::to_string(comments));
  if (comments_truncated) {
    block.properties.set("comments_truncated",
                         fmt::format("only the first {} comments are kept", kMaxCommentProperties));
  }
  return rows;
}

/// The block's channels: samples, units and per-channel header values; the time base from
/// X0/Delta_X (X_Columns No) or the X column as explicit time channel.
Status make_segment_channels(const SegmentContext& c, const SegmentHeader& header,
                             SegmentColumns& s, Block& block) {
  const XColumns mode = c.mode;
  const std::size_t nx = s.nx, nch = s.nch;
  auto per_channel = [&](std::string_view tag,
                         std::size_t k) -> std::pair<std::string, std::size_t> {
    for (std::size_t t = 0; t < header.per_channel.size(); ++t) {
      if (header.per_channel[t].first != tag) continue;
      const auto& values = header.per_channel[t].second;
      const std::size_t at = c.stride * k;  // values[0] is field 1
      return {at < values.size() ? values[at] : std::string(), header.per_channel_line[t]};
    }
    return {std::string(), 0};
  };
  auto header_number = [&](std::string_view tag, std::size_t k) -> Expected<std::optional<double>> {
    const auto [value, at_line] = per_channel(tag, k);
    if (value.empty()) return std::optional<double>();
    double number = 0.0;
    const NumberStatus status = detail::parse_number(value, c.decimal_comma, number);
    if (status != NumberStatus::kOk) {
      return make_error(ErrorCode::kParse, "{}:{}: {} of channel {} ('{}'): '{}' is {}",
                        c.file_name, at_line, tag, k + 1, s.names[nx + k], detail::printable(value),
                        detail::describe(status));
    }
    return std::optional<double>(number);
  };
  block.channels.resize(nx + nch);
  for (std::size_t k = 0; k < nx + nch; ++k) {
    Channel& channel = block.channels[k];
    ColumnState& column = s.columns[k];
    channel.name = s.names[k];
    channel.count = column.count;
    channel.decoded = column.decode;
    if (column.decode) {
      channel.samples = std::move(column.samples);
      if (channel.samples.capacity() > channel.samples.size() + channel.samples.size() / 4 + 64) {
        channel.samples.shrink_to_fit();
      }
    }
  }
  for (std::size_t k = 0; k < nch; ++k) {
    Channel& channel = block.channels[nx + k];
    channel.unit = per_channel("Y_Unit_Label", k).first;
    for (const auto& [tag, values] : header.per_channel) {
      if (tag == "Y_Unit_Label") continue;
      const std::string value = per_channel(tag, k).first;
      if (!value.empty()) channel.properties.set(tag, value);
    }
    const std::string dimension = per_channel("X_Dimension", k).first;
    if (mode == XColumns::kNo) {
      SHEARREV_ASSIGN_OR_RETURN(const std::optional<double> x0, header_number("X0", k));
      SHEARREV_ASSIGN_OR_RETURN(const std::optional<double> dx, header_number("Delta_X", k));
      if (dx) {
        if (!(*dx > 0.0)) {
          return make_error(ErrorCode::kParse,
                            "{}:{}: Delta_X of channel {} ('{}') is {}; expected a positive "
                            "sampling interval",
                            c.file_name, per_channel("Delta_X", k).second, k + 1, channel.name,
                            *dx);
        }
        channel.time_base = TimeBase{.t0_s = x0.value_or(0.0), .dt_s = *dx};
      }
    } else {
      Channel& x = block.channels[mode == XColumns::kOne ? 0 : k];
      channel.time_channel = x.name;
      if (mode == XColumns::kMulti || k == 0) {
        x.unit = x_unit_for(dimension);
        if (!dimension.empty()) x.properties.set("X_Dimension", dimension);
      }
    }
  }
  if (mode == XColumns::kOne && nch == 0) block.channels[0].unit = "s";
  return Status::ok();
}

}  // namespace

// File header -> segments (each: optional segment header, optional heading, rows, channels).
Expected<Dataset> parse_lvm(std::string_view bytes, std::string_view file_name,
                            const ReadOptions& options) {
  std::string storage;
  std::string_view text;
  const detail::TextEncoding encoding = detail::decode_to_utf8(bytes, storage, text);
  Dataset dataset;
  dataset.format = "lvm";
  dataset.path = std::string(file_name);
  LineReader lines(text);
  SHEARREV_ASSIGN_OR_RETURN(const FileLayout layout, read_file_header(lines, file_name, dataset));
  dataset.properties.set("encoding", std::string(detail::encoding_name(encoding)));
  SegmentContext c{.file_name = file_name,
                   .options = options,
                   .decimal_comma = layout.decimal == ',',
                   .sep = layout.separator,
                   .mode = layout.x_columns,
                   .stride = layout.x_columns == XColumns::kMulti ? std::size_t{2} : std::size_t{1},
                   .channel_budget = text.size() + 16,
                   .previous_channels = 0,
                   .previous_names = {}};
  std::size_t total_rows = 0;
  std::string_view line;
  while (lines.next(line)) {
    if (detail::is_blank(line, c.sep)) continue;
    SegmentHeader header;
    SHEARREV_ASSIGN_OR_RETURN(const bool have_header, read_segment_header(lines, line, c, header));
    bool have_rows = false;
    SHEARREV_ASSIGN_OR_RETURN(
        SegmentColumns columns,
        segment_columns(lines, line, header, have_rows, c, dataset.blocks.size() + 1));
    Block block;
    block.name = "segment " + std::to_string(dataset.blocks.size() + 1);
    block.properties = std::move(header.properties);
    std::size_t rows = 0;
    if (have_rows) {
      SHEARREV_ASSIGN_OR_RETURN(rows, read_segment_rows(lines, line, c, columns, block));
    }
    total_rows += rows;
    SHEARREV_RETURN_IF_ERROR(make_segment_channels(c, header, columns, block));
    if (have_header || !columns.heading.empty() || rows > 0) {
      dataset.blocks.push_back(std::move(block));
    }
  }
  if (total_rows == 0) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: header only: no data rows in the file; expected rows of numbers "
                      "after the header",
                      file_name, std::max<std::size_t>(lines.line_number(), 1));
  }
  return dataset;
}

Expected<Dataset> read_lvm(const std::filesystem::path& path, const ReadOptions& options) {
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(path));
  return parse_lvm(bytes, path.string(), options);
}

}  // namespace shearrev::io
