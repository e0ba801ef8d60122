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
// Speed: fields are views into the buffer, numbers go through std::from_chars, channels that
// are not requested are split but never converted, and the data rows of a large file are
// parsed in line-aligned chunks on all cores (ReadOptions::threads), each into its own slice
// of the column storage (sized from a row bound, its page faults taken on the chunks' threads),
// then closed up: bit-identical to a serial parse. The UTF-8 check counts the line ends in the
// same pass (the row bound costs no pass of its own); rows of plain numbers are read in one
// scan (LineReader::next_plain_row). A memory-mapped input gives its pages back behind the
// parse.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <functional>
#include <optional>
#include <thread>
#include <unordered_map>

#include "core/atomic_file.hpp"
#include "core/page_advice.hpp"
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

/// Where one chunk's rows go: column k's values at out[k][0 .. rows) (nullptr: not decoded).
/// The caller sizes the storage for `capacity` rows, a bound on the rows of the chunk.
struct RowSink {
  std::vector<double*> out;
  std::size_t capacity = 0;
  std::size_t rows = 0;
};

/// Unreachable while the row bound of parse_rows holds; an error rather than a write past the
/// storage if it ever did not.
Status row_bound_error(std::string_view file_name, std::size_t line) {
  return make_error(ErrorCode::kUnsupported,
                    "{}:{}: more data rows than the bound from the line count; expected at most "
                    "one row per line (please report this file)",
                    file_name, line);
}

/// Lets go of the pages of a memory-mapped input behind the parse (see TextHooks).
class ReleaseBehind {
 public:
  ReleaseBehind(const std::function<void(const char*, const char*)>& release, const char* begin)
      : release_(release), released_(begin) {}
  void at(const char* position) {
    if (release_ && position - released_ >= kStep) {
      release_(released_, position);
      released_ = position;
    }
  }

 private:
  static constexpr std::ptrdiff_t kStep = 8 << 20;
  const std::function<void(const char*, const char*)>& release_;
  const char* released_;
};

/// A decoded cell of the table or whitespace layout, or the error naming its line and column.
Status store_cell(std::string_view field, const detail::DelimitedLayout& layout,
                  std::string_view file_name, std::size_t line, std::size_t col, double& out) {
  const NumberStatus status = detail::parse_number(field, layout.decimal_comma, out);
  if (status == NumberStatus::kOk) return Status::ok();
  return make_error(ErrorCode::kParse, "{}:{}: column {} ('{}'): '{}' is {}; {}", file_name, line,
                    col + 1, layout.names[col], detail::printable(field), detail::describe(status),
                    layout.tried);
}

/// A row with the wrong number of fields: `separator_name` of the table layout, or empty for
/// whitespace columns (separated by blanks).
Status field_count_error(std::string_view file_name, std::size_t line, std::size_t fields,
                         const detail::DelimitedLayout& layout, std::string_view separator_name) {
  const std::size_t ncols = layout.names.size();
  if (separator_name.empty()) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: row has {} fields but line {} has {} columns; expected {} fields "
                      "separated by blanks; {}",
                      file_name, line, fields, layout.header_line, ncols, ncols, layout.tried);
  }
  return make_error(ErrorCode::kParse,
                    "{}:{}: row has {} fields but the header (line {}) has {} columns; "
                    "expected {} fields separated by '{}'; {}",
                    file_name, line, fields, layout.header_line, ncols, ncols, separator_name,
                    layout.tried);
}

/// Rows of the table layout: fields at the separator, a trailing separator accepted.
Status parse_table_rows(LineReader& lines, const detail::DelimitedLayout& layout,
                        std::string_view file_name, RowSink& sink, ReleaseBehind& behind) {
  const char separator = layout.separator;
  const std::size_t ncols = layout.names.size();
  const std::string_view separator_name =
      separator == '\t' ? "tab" : std::string_view(&separator, 1);
  double* const* out = sink.out.data();
  // Rows of nothing but plain numbers in every column (what a DAQ writes), when every column
  // is decoded: LineReader::next_plain_row, which gives what the general path below would.
  constexpr std::size_t kMaxPlainColumns = 16;
  std::array<double, kMaxPlainColumns> plain{};
  const bool plain_rows =
      lines.terminator() == '\n' && ncols <= kMaxPlainColumns &&
      std::all_of(sink.out.begin(), sink.out.end(), [](const double* c) { return c != nullptr; });
  std::string_view line;
  while (true) {
    if (plain_rows && sink.rows < sink.capacity) {
      const char* start = lines.rest().data();
      if (lines.next_plain_row(separator, ncols, plain.data())) {
        if ((sink.rows & 0xFFFF) == 0) behind.at(start);
        for (std::size_t col = 0; col < ncols; ++col) out[col][sink.rows] = plain[col];
        ++sink.rows;
        continue;
      }
    }
    if (!lines.next(line)) break;
    if (skip_data_line(line, separator)) continue;
    if ((sink.rows & 0xFFFF) == 0) behind.at(line.data());
    if (sink.rows >= sink.capacity) return row_bound_error(file_name, lines.line_number());
    const std::size_t row = sink.rows;
    FieldSplitter splitter(line, separator);
    std::string_view field;
    std::size_t col = 0;
    while (true) {
      if (col < ncols && out[col] != nullptr) {
        double value = 0.0;
        if (splitter.next_plain_number(value)) {
          out[col][row] = value;
          ++col;
          continue;
        }
      }
      if (!splitter.next(field)) break;
      if (col >= ncols) {
        if (col == ncols && splitter.done() && detail::trim(field).empty()) break;  // trailing ','
        std::size_t fields = col + 1;
        while (splitter.next(field)) ++fields;
        return field_count_error(file_name, lines.line_number(), fields, layout, separator_name);
      }
      if (out[col] != nullptr) {
        SHEARREV_RETURN_IF_ERROR(
            store_cell(field, layout, file_name, lines.line_number(), col, out[col][row]));
      }
      ++col;
    }
    if (col < ncols) {
      return field_count_error(file_name, lines.line_number(), col, layout, separator_name);
    }
    ++sink.rows;
  }
  return Status::ok();
}

/// Rows of the whitespace layout: fields at runs of spaces and tabs.
Status parse_whitespace_rows(LineReader& lines, const detail::DelimitedLayout& layout,
                             std::string_view file_name, RowSink& sink, ReleaseBehind& behind) {
  const std::size_t ncols = layout.names.size();
  double* const* out = sink.out.data();
  std::string_view line;
  while (lines.next(line)) {
    if (skip_data_line(line, '\t')) continue;
    if ((sink.rows & 0xFFFF) == 0) behind.at(line.data());
    if (sink.rows >= sink.capacity) return row_bound_error(file_name, lines.line_number());
    const std::size_t row = sink.rows;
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
        return field_count_error(file_name, lines.line_number(), fields, layout, {});
      }
      if (out[col] != nullptr) {
        SHEARREV_RETURN_IF_ERROR(
            store_cell(field, layout, file_name, lines.line_number(), col, out[col][row]));
      }
      ++col;
    }
    if (col < ncols) {
      return field_count_error(file_name, lines.line_number(), col, layout, {});
    }
    ++sink.rows;
  }
  return Status::ok();
}

/// Runs `work(k)` for every k < n, on up to n threads (the calling one included).
template <typename Work>
void run_parallel(std::size_t n, const Work& work) {
  std::vector<std::thread> pool;
  pool.reserve(n > 0 ? n - 1 : 0);
  for (std::size_t k = 1; k < n; ++k) pool.emplace_back([&work, k] { work(k); });
  if (n > 0) work(0);
  for (std::thread& thread : pool) thread.join();
}

bool has_bom(std::string_view bytes) {
  return (bytes.size() >= 3 && bytes.substr(0, 3) == "\xEF\xBB\xBF") ||
         (bytes.size() >= 2 &&
          (bytes.substr(0, 2) == "\xFF\xFE" || bytes.substr(0, 2) == "\xFE\xFF"));
}

/// The '\n' bytes of a buffer counted piece by piece during its UTF-8 check, so that the line
/// counts of the data rows' chunks take no second pass over the file: piece j starts at
/// starts[j] (ascending, starts[0] = 0) with before[j] '\n' bytes in front of it.
struct NewlineIndex {
  std::string_view bytes;
  std::vector<std::size_t> starts;
  std::vector<std::size_t> before;

  /// Whether it counts the lines of `text`, a part of the buffer split at `terminator`.
  [[nodiscard]] bool covers(std::string_view text, char terminator) const {
    return !starts.empty() && terminator == '\n' && text.data() >= bytes.data() &&
           text.data() + text.size() <= bytes.data() + bytes.size();
  }
  /// The '\n' bytes in bytes[0, position): the pieces before, and a count of the rest of one.
  [[nodiscard]] std::size_t before_position(std::size_t position) const {
    const auto after = std::upper_bound(starts.begin(), starts.end(), position);
    const auto j = static_cast<std::size_t>(after - starts.begin()) - 1;
    return before[j] + detail::count_byte(bytes.substr(starts[j], position - starts[j]), '\n');
  }
  /// The '\n' bytes in `text` (covers(text, '\n') must hold).
  [[nodiscard]] std::size_t in(std::string_view text) const {
    const auto begin = static_cast<std::size_t>(text.data() - bytes.data());
    return before_position(begin + text.size()) - before_position(begin);
  }
};

/// is_valid_utf8 of the whole buffer, on up to hooks.threads threads: pieces start at a byte that
/// is not a continuation byte (10xxxxxx), so no multi-byte sequence is cut and the pieces are
/// valid exactly when the whole is. The same pass counts each piece's '\n' bytes into `index`
/// (left empty when the buffer is not valid).
bool valid_utf8_parallel(std::string_view bytes, const TextHooks& hooks, NewlineIndex& index) {
  const std::size_t n = std::min<std::size_t>(hooks.threads, bytes.size() / hooks.min_chunk_bytes);
  std::vector<std::size_t> cut{0};
  for (std::size_t k = 1; k < n; ++k) {
    std::size_t at = std::max(cut.back(), bytes.size() / n * k);
    while (at < bytes.size() && (static_cast<unsigned char>(bytes[at]) & 0xC0) == 0x80) ++at;
    cut.push_back(at);
  }
  cut.push_back(bytes.size());
  struct Piece {
    std::size_t start = 0;
    std::size_t newlines = 0;
  };
  std::vector<std::vector<Piece>> pieces(n);
  std::vector<char> valid(n, 0);
  run_parallel(n, [&](std::size_t k) {
    constexpr std::size_t kPiece = 8u << 20;
    bool ok = true;
    std::size_t at = cut[k];
    while (ok && at < cut[k + 1]) {
      std::size_t end = std::min(cut[k + 1], at + kPiece);
      while (end < cut[k + 1] && (static_cast<unsigned char>(bytes[end]) & 0xC0) == 0x80) ++end;
      Piece piece{.start = at};
      ok = detail::is_valid_utf8_counting_newlines(bytes.substr(at, end - at), piece.newlines);
      pieces[k].push_back(piece);
      if (hooks.release) hooks.release(bytes.data() + at, bytes.data() + end);
      at = end;
    }
    valid[k] = ok ? 1 : 0;
  });
  if (!std::all_of(valid.begin(), valid.end(), [](char v) { return v != 0; })) return false;
  index.bytes = bytes;
  std::size_t before = 0;
  for (const std::vector<Piece>& part : pieces) {
    for (const Piece& piece : part) {
      index.starts.push_back(piece.start);
      index.before.push_back(before);
      before += piece.newlines;
    }
  }
  return true;
}

/// One line-aligned piece of the data rows.
struct Chunk {
  std::string_view text;
  std::size_t first_line = 0;  ///< 1-based number of its first line in the file
  std::size_t capacity = 0;    ///< bound on its rows
  std::size_t offset = 0;      ///< where its rows start in the column storage
  RowSink sink;
  Status status;
};

/// Splits the data rows at line ends into at most `threads` chunks of about `min_bytes` or more.
std::vector<Chunk> split_chunks(const LineReader& lines, unsigned threads, std::size_t min_bytes) {
  const std::string_view rest = lines.rest();
  const char terminator = lines.terminator();
  const std::size_t wanted = std::clamp<std::size_t>(
      rest.size() / std::max<std::size_t>(min_bytes, 1), 1, std::max(1u, threads));
  std::vector<Chunk> chunks;
  std::size_t begin = 0;
  for (std::size_t k = 1; k <= wanted && begin < rest.size(); ++k) {
    std::size_t end = rest.size();
    if (k < wanted) {
      const std::size_t guess = std::max(begin, rest.size() / wanted * k);
      const std::size_t hit = rest.find(terminator, guess);
      end = hit == std::string_view::npos ? rest.size() : hit + 1;
    }
    Chunk chunk;
    chunk.text = rest.substr(begin, end - begin);
    chunks.push_back(std::move(chunk));
    begin = end;
  }
  if (chunks.empty()) chunks.emplace_back();  // no data rows at all
  return chunks;
}

/// The data rows of the table or whitespace layout into `data`, in line-aligned chunks parsed on
/// up to `threads` threads. Each chunk is parsed exactly as a serial pass would parse it (the
/// parse of a row depends on that row alone), into its own slice of the column storage; the
/// slices are then closed up in file order. So the samples are the serial parse's bit for bit,
/// and an error is the first one in file order, with its true line number.
Status parse_rows(const LineReader& lines, const detail::DelimitedLayout& layout, bool whitespace,
                  std::string_view file_name, const TextHooks& hooks, const NewlineIndex& index,
                  ColumnData& data) {
  const std::size_t ncols = data.decode.size();
  std::vector<Chunk> chunks = split_chunks(lines, hooks.threads, hooks.min_chunk_bytes);
  const char terminator = lines.terminator();
  // Line counts (for the line numbers) and row bounds: at most one row per line, and a row of
  // n columns takes at least n bytes (n - 1 separators and a non-blank character, or n fields
  // between blanks) plus its line end, so the storage is at most 8 bytes per decoded column and
  // input byte, and in practice the line count.
  std::vector<std::size_t> newlines(chunks.size(), 0);
  run_parallel(chunks.size(), [&](std::size_t k) {
    const std::string_view text = chunks[k].text;
    if (index.covers(text, terminator)) {
      newlines[k] = index.in(text);  // counted by the UTF-8 check's pass
    } else {
      // Counted a piece at a time, each let go of once counted (the parse faults it back in
      // from the page cache): the whole file is never resident at once beside the channels.
      constexpr std::size_t kPiece = 8u << 20;
      for (std::size_t at = 0; at < text.size(); at += kPiece) {
        const std::string_view piece = text.substr(at, kPiece);
        newlines[k] += detail::count_byte(piece, terminator);
        if (hooks.release) hooks.release(piece.data(), piece.data() + piece.size());
      }
    }
    const std::size_t line_count =
        newlines[k] + (!text.empty() && text.back() != terminator ? 1 : 0);
    chunks[k].capacity = std::min(line_count, text.size() / ncols + 1);
  });
  std::size_t capacity = 0;
  std::size_t line = lines.line_number() + 1;
  for (std::size_t k = 0; k < chunks.size(); ++k) {
    chunks[k].first_line = line;
    chunks[k].offset = capacity;
    line += newlines[k];
    capacity += chunks[k].capacity;
  }
  for (std::size_t c = 0; c < ncols; ++c) {
    if (data.decode[c] == 0) continue;
    data.samples[c].reserve(capacity);
    advise_huge_pages(data.samples[c].data(), capacity * sizeof(double));
  }
  // The storage's first-touch page faults (the kernel zeroing fresh pages: ~0.5 GB/s on a
  // virtual machine) taken on every chunk's thread, each for its own slice, rather than all by
  // resize() on this one.
  if (chunks.size() > 1) {
    run_parallel(chunks.size(), [&](std::size_t k) {
      for (std::size_t c = 0; c < ncols; ++c) {
        if (data.decode[c] == 0) continue;
        populate_for_writing(data.samples[c].data() + chunks[k].offset,
                             chunks[k].capacity * sizeof(double));
      }
    });
  }
  for (std::size_t c = 0; c < ncols; ++c) {
    if (data.decode[c] != 0) data.samples[c].resize(capacity);
  }
  run_parallel(chunks.size(), [&](std::size_t k) {
    Chunk& chunk = chunks[k];
    chunk.sink.capacity = chunk.capacity;
    chunk.sink.out.assign(ncols, nullptr);
    for (std::size_t c = 0; c < ncols; ++c) {
      if (data.decode[c] != 0) chunk.sink.out[c] = data.samples[c].data() + chunk.offset;
    }
    LineReader reader(chunk.text, terminator, chunk.first_line);
    ReleaseBehind behind(hooks.release, chunk.text.data());
    chunk.status = whitespace ? parse_whitespace_rows(reader, layout, file_name, chunk.sink, behind)
                              : parse_table_rows(reader, layout, file_name, chunk.sink, behind);
  });
  std::size_t rows = 0;
  for (Chunk& chunk : chunks) {
    SHEARREV_RETURN_IF_ERROR(chunk.status);
    for (std::size_t c = 0; c < ncols; ++c) {
      if (data.decode[c] == 0 || rows == chunk.offset) continue;
      double* base = data.samples[c].data();
      std::memmove(base + rows, base + chunk.offset, chunk.sink.rows * sizeof(double));
    }
    rows += chunk.sink.rows;
  }
  for (std::size_t c = 0; c < ncols; ++c) {
    if (data.decode[c] != 0) data.samples[c].resize(rows);
  }
  data.rows = rows;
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

namespace {

/// The text as UTF-8 (see parse_delimited's encoding rules). A large file without a BOM is
/// checked on all cores first, each piece let go of once checked (the parse reads it again a
/// chunk at a time and lets go behind itself); a file that is not valid UTF-8 (or has a BOM)
/// takes the serial detection and transcoding, and then the parse reads `storage`, so
/// hooks.release is cleared.
detail::TextEncoding decode_text(std::string_view bytes, TextHooks& hooks, std::string& storage,
                                 std::string_view& text, NewlineIndex& newlines) {
  const bool valid_utf8 = hooks.threads > 1 && bytes.size() >= 2 * hooks.min_chunk_bytes &&
                          !has_bom(bytes) && valid_utf8_parallel(bytes, hooks, newlines);
  const detail::TextEncoding encoding =
      valid_utf8 ? detail::TextEncoding::kUtf8 : detail::decode_to_utf8(bytes, storage, text);
  if (valid_utf8) {
    text = bytes;
  } else if (hooks.release && text.data() == bytes.data()) {
    hooks.release(text.data(), text.data() + text.size());  // the check read every page
  }
  if (text.data() != bytes.data()) hooks.release = nullptr;
  return encoding;
}

/// What precedes the header row: `# key: value` metadata, comments (and `#N: name` lines).
struct Preamble {
  Properties properties;
  std::unordered_map<std::string, std::size_t> metadata_line_of;
  std::vector<detail::CommentLine> comments;
  LineReader header;  ///< positioned before the header row
};

Expected<Preamble> read_preamble(std::string_view text, std::string_view file_name) {
  LineReader lines(text);
  Preamble p{.properties = {}, .metadata_line_of = {}, .comments = {}, .header = lines};
  std::string_view line;
  while (true) {
    p.header = lines;
    if (!lines.next(line)) break;
    const std::string_view t = detail::trim(line);
    if (t.empty()) continue;
    if (t.front() != '#') return p;
    std::string_view body = detail::trim(t.substr(1));
    std::size_t colon = body.find(':');
    if (colon == std::string_view::npos) colon = body.find('=');
    if (colon == std::string_view::npos || colon == 0) {  // a plain comment
      if (!body.empty()) p.comments.push_back({lines.line_number(), std::string(body), 0});
      continue;
    }
    const std::string key(detail::trim(body.substr(0, colon)));
    if (key.empty()) continue;
    if (p.properties.size() >= kMaxMetadataEntries && !p.properties.contains(key)) {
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
      p.comments.push_back({lines.line_number(), value, static_cast<std::size_t>(std::stoul(key))});
    }
    p.metadata_line_of[key] = lines.line_number();
    p.properties.set(key, value);
  }
  if (p.properties.empty()) {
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

/// The dataset properties that say which layout was read; for whitespace columns named by
/// `#N: name` lines, those lines leave the block's metadata.
void record_layout(const detail::DelimitedLayout& layout, Dataset& dataset, Block& block) {
  if (layout.kind != detail::DelimitedLayoutKind::kWhitespace) {
    dataset.properties.set("separator",
                           layout.separator == '\t' ? "tab" : std::string(1, layout.separator));
    dataset.properties.set("decimal_comma_accepted", layout.decimal_comma ? "yes" : "no");
    return;
  }
  dataset.properties.set("separator", "blanks");
  dataset.properties.set("decimal_comma_accepted", "yes");
  dataset.properties.set("layout", std::string(detail::layout_name(layout.kind)));
  dataset.properties.set("column_names", layout.names_source);
  if (layout.numbered_names_used.empty()) return;
  Properties kept;
  for (const auto& [key, value] : block.properties.entries()) {
    const bool used =
        std::any_of(layout.numbered_names_used.begin(), layout.numbered_names_used.end(),
                    [&key = key](std::size_t n) { return key == std::to_string(n); });
    if (!used) kept.set(key, value);
  }
  block.properties = std::move(kept);
}

/// The first column that is a time column (text_common.hpp time_column_unit), if any.
struct TimeColumn {
  std::size_t index = 0;
  detail::TimeColumnUnit unit;
};
std::optional<TimeColumn> find_time_column(const detail::DelimitedLayout& layout) {
  for (std::size_t k = 0; k < layout.names.size(); ++k) {
    if (const auto t = detail::time_column_unit(layout.names[k], layout.units[k])) {
      return TimeColumn{k, *t};
    }
  }
  return std::nullopt;
}

/// Which columns to convert: the requested ones, and the time column of any of them.
ColumnData columns_to_decode(const detail::DelimitedLayout& layout, const ReadOptions& options,
                             const std::optional<TimeColumn>& time) {
  const std::size_t ncols = layout.names.size();
  ColumnData data;
  data.decode.assign(ncols, 0);
  data.samples.resize(ncols);
  bool any_decoded = false;
  for (std::size_t k = 0; k < ncols; ++k) {
    data.decode[k] = options.wants(layout.names[k]) ? 1 : 0;
    if (data.decode[k] != 0 && (!time || k != time->index)) any_decoded = true;
  }
  if (time && any_decoded && !options.metadata_only) data.decode[time->index] = 1;
  return data;
}

/// The block's channels from the decoded columns, units converted to SI (the time column by
/// its own rules: seconds, its unit as written kept).
void make_channels(const detail::DelimitedLayout& layout, const std::optional<TimeColumn>& time,
                   ColumnData& data, Block& block) {
  const std::size_t ncols = layout.names.size();
  block.channels.resize(ncols);
  for (std::size_t k = 0; k < ncols; ++k) {
    Channel& channel = block.channels[k];
    channel.name = layout.names[k];
    channel.unit = layout.units[k];
    channel.count = data.rows;
    channel.decoded = data.decode[k] != 0;
    if (channel.decoded) {
      channel.samples = std::move(data.samples[k]);
      // The reservation is a bound on the rows; give back only a large excess (blank or
      // comment lines), since shrinking copies the whole vector.
      if (channel.samples.capacity() > channel.samples.size() + channel.samples.size() / 4 + 64) {
        channel.samples.shrink_to_fit();
      }
    }
    // Units that do not parse (raw DAQ volts, odd status units) stay as written.
    if (!time || k != time->index) convert_channel_to_si(channel);
  }
  if (!time) return;
  Channel& t = block.channels[time->index];
  t.properties.set("original_unit", time->unit.unit_as_written);
  if (time->unit.seconds_per_unit != 1.0) {
    for (double& v : t.samples) v *= time->unit.seconds_per_unit;
  }
  t.unit = "s";
  for (std::size_t k = 0; k < ncols; ++k) {
    if (k != time->index) block.channels[k].time_channel = t.name;
  }
}

/// Without a time column: the uniform time base from `dt_s` or `sample_rate_hz` (and `t0_s`)
/// metadata, when given; errors name the metadata line.
Status apply_metadata_time_base(const Preamble& preamble, std::string_view file_name,
                                Block& block) {
  auto line_of = [&](const char* key) {
    const auto it = preamble.metadata_line_of.find(key);
    return it == preamble.metadata_line_of.end() ? std::size_t{0} : it->second;
  };
  auto metadata_number = [&](const char* key, bool positive) -> Expected<std::optional<double>> {
    if (!block.properties.contains(key)) return std::optional<double>();
    const std::optional<double> value = block.properties.get_number(key);
    if (!value || (positive && !(*value > 0.0))) {
      return make_error(ErrorCode::kParse, "{}:{}: metadata '{}' is '{}'; expected a {}number",
                        file_name, line_of(key), key, detail::printable(*block.properties.get(key)),
                        positive ? "positive " : "finite ");
    }
    return value;
  };
  SHEARREV_ASSIGN_OR_RETURN(const std::optional<double> dt, metadata_number("dt_s", true));
  SHEARREV_ASSIGN_OR_RETURN(const std::optional<double> rate,
                            metadata_number("sample_rate_hz", true));
  SHEARREV_ASSIGN_OR_RETURN(const std::optional<double> t0, metadata_number("t0_s", false));
  if (!dt && !rate) return Status::ok();
  const TimeBase base{.t0_s = t0.value_or(0.0), .dt_s = dt ? *dt : 1.0 / *rate};
  if (!std::isfinite(base.dt_s)) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: metadata 'sample_rate_hz' is too small to give a finite "
                      "sampling interval; expected a positive rate in Hz",
                      file_name, line_of("sample_rate_hz"));
  }
  for (Channel& channel : block.channels) channel.time_base = base;
  return Status::ok();
}

}  // namespace

// Encoding -> preamble (metadata, header position) -> layout -> rows -> channels -> time.
Expected<Dataset> parse_delimited(std::string_view bytes, std::string_view file_name,
                                  const ReadOptions& options, const TextHooks& hooks_in) {
  TextHooks hooks = hooks_in;
  if (hooks.threads == 0) hooks.threads = std::max(1u, std::thread::hardware_concurrency());
  std::string storage;
  std::string_view text;
  NewlineIndex newlines;
  const detail::TextEncoding encoding = decode_text(bytes, hooks, storage, text, newlines);
  Dataset dataset;
  dataset.format = "csv";
  dataset.path = std::string(file_name);
  dataset.properties.set("encoding", std::string(detail::encoding_name(encoding)));
  SHEARREV_ASSIGN_OR_RETURN(Preamble preamble, read_preamble(text, file_name));
  Block block;
  block.name = detail::file_stem(file_name);
  block.properties = preamble.properties;

  const detail::DelimitedLayout layout =
      detail::detect_delimited_layout(preamble.header, preamble.comments);
  LineReader lines = layout.data;
  if (layout.kind == detail::DelimitedLayoutKind::kWidePairs) {
    record_layout(layout, dataset, block);
    SHEARREV_RETURN_IF_ERROR(
        parse_wide_rows(lines, layout, file_name, options, block.properties, dataset));
    return dataset;
  }
  record_layout(layout, dataset, block);

  const std::optional<TimeColumn> time = find_time_column(layout);
  ColumnData data = columns_to_decode(layout, options, time);
  const bool whitespace = layout.kind == detail::DelimitedLayoutKind::kWhitespace;
  SHEARREV_RETURN_IF_ERROR(parse_rows(lines, layout, whitespace, file_name, hooks, newlines, data));
  if (data.rows == 0) {
    return make_error(ErrorCode::kParse,
                      "{}:{}: header only: no data rows after the header (line {}); expected rows "
                      "of numbers; {}",
                      file_name, std::max(lines.line_number(), layout.last_header_line + 1),
                      layout.header_line, layout.tried);
  }
  make_channels(layout, time, data, block);
  if (!time) SHEARREV_RETURN_IF_ERROR(apply_metadata_time_base(preamble, file_name, block));
  dataset.blocks.push_back(std::move(block));
  return dataset;
}

Expected<Dataset> parse_delimited(std::string_view bytes, std::string_view file_name,
                                  const ReadOptions& options) {
  return parse_delimited(bytes, file_name, options, TextHooks{.threads = options.threads});
}

Expected<Dataset> read_delimited(const std::filesystem::path& path, const ReadOptions& options) {
  MappedFile mapped;
  if (mapped.map_if_large(path)) {
    // The pages behind the parse are given back as it goes, so a 240 MB file costs its decoded
    // channels and a few chunks of text in memory, not the file's size on top of them.
    const TextHooks hooks{
        .threads = options.threads,
        .release = [&mapped](const char* begin, const char* end) { mapped.release(begin, end); }};
    return parse_delimited(mapped.bytes(), path.string(), options, hooks);
  }
  SHEARREV_ASSIGN_OR_RETURN(const std::string bytes, read_file_bytes(path));
  return parse_delimited(bytes, path.string(), options);
}

}  // namespace shearrev::io
