#pragma once
/// Internal helpers shared by the text readers and writers of lib/io (delimited text and LVM):
/// encoding detection and transcoding to UTF-8, line and field splitting, strict number parsing.
/// Not a public API: nothing outside lib/io includes this header.
///
/// Hand-written rather than taken from a library: none of the allowed Debian dependencies
/// transcodes Windows-1252 / UTF-16 or parses text in one allocation-free pass, and the readers'
/// speed requirement (10^7 rows in well under 2 s) rules out stream-based parsing.
#include <charconv>
#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace shearrev::io::detail {

enum class TextEncoding { kUtf8, kUtf8Bom, kUtf16Le, kUtf16Be, kWindows1252 };

/// "utf-8", "utf-8-bom", "utf-16le", "utf-16be", "windows-1252" (stored in Dataset.properties).
[[nodiscard]] std::string_view encoding_name(TextEncoding encoding);

/// True when `bytes` is well-formed UTF-8 (no overlongs, no surrogates, <= U+10FFFF).
[[nodiscard]] bool is_valid_utf8(std::string_view bytes);
/// is_valid_utf8, and the number of '\n' bytes of `bytes` in `newlines`, in one pass (the
/// delimited reader's line count then costs no second pass over a large file). `newlines` is
/// meaningful only when the result is true.
[[nodiscard]] bool is_valid_utf8_counting_newlines(std::string_view bytes, std::size_t& newlines);

/// Detects the encoding of `bytes` and returns the text as UTF-8 in `text`:
/// UTF-8 with BOM (BOM dropped), UTF-16LE/BE with BOM (transcoded; unpaired surrogates become
/// U+FFFD), valid UTF-8 (no copy: `text` views `bytes`), anything else is read as Windows-1252
/// (transcoded; 0xB5 -> µ, 0xB0 -> °). When transcoding, `storage` holds the text; `text` stays
/// valid while `bytes` and `storage` are alive and unchanged.
TextEncoding decode_to_utf8(std::string_view bytes, std::string& storage, std::string_view& text);

/// Appends Windows-1252 bytes as UTF-8 (the five undefined bytes map to the C1 code points,
/// as Windows does).
void append_cp1252_as_utf8(std::string_view bytes, std::string& out);

/// Splits text into lines without copying. Lines end at LF or CRLF (the CR is dropped); a file
/// with CR but no LF at all (classic Mac) is split at CR.
class LineReader {
 public:
  explicit LineReader(std::string_view text);
  /// A reader of a line-aligned piece of a larger text: lines end at `terminator` (the whole
  /// text's, see terminator()) and are numbered from `first_line_number`.
  LineReader(std::string_view text, char terminator, std::size_t first_line_number)
      : text_(text), line_number_(first_line_number - 1), terminator_(terminator) {}
  /// The next line without its terminator; false at the end of the text.
  bool next(std::string_view& line);
  /// Fast path for data rows: when the next line is exactly `count` plain finite numbers as
  /// FieldSplitter::next_plain_number takes them, separated by `separator` and ended by the
  /// terminator '\n' (CRLF too) or the end of the text, stores them in out[0, count), moves past
  /// the line (line_number() is then its number) and returns true. Otherwise returns false and
  /// moves nothing (out[] may have been written); next() then gives the line. One scan of the
  /// line instead of a search for its end and a second pass over its fields. Only for '\n'.
  bool next_plain_row(char separator, std::size_t count, double* out) {
    const char* const end = text_.data() + text_.size();
    const char* p = text_.data() + pos_;
    for (std::size_t k = 0; k < count; ++k) {
      if (p >= end) return false;
      double value = 0.0;
      const auto [ptr, ec] = std::from_chars(p, end, value);
      if (ec != std::errc() || !std::isfinite(value)) return false;
      out[k] = value;
      if (k + 1 < count) {
        if (ptr == end || *ptr != separator) return false;
        p = ptr + 1;
      } else {
        p = ptr;
      }
    }
    if (p < end && *p == '\r') ++p;  // a CR before the LF, or at the end of the text
    if (p < end && *p != '\n') return false;
    pos_ = static_cast<std::size_t>(p - text_.data()) + (p < end ? 1 : 0);
    ++line_number_;
    return true;
  }
  /// 1-based number of the line last returned by next() (0 before the first call).
  [[nodiscard]] std::size_t line_number() const { return line_number_; }
  /// The text not yet returned.
  [[nodiscard]] std::string_view rest() const { return text_.substr(pos_); }
  [[nodiscard]] bool at_end() const { return pos_ >= text_.size(); }
  /// The byte that ends a line ('\n', or '\r' in a file without any '\n').
  [[nodiscard]] char terminator() const { return terminator_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_number_ = 0;
  char terminator_ = '\n';
};

/// Iterates the fields of one line split at `separator`. A field that starts with a double
/// quote runs to its closing quote (separators inside are kept); the returned view is the text
/// between the quotes with doubled quotes left as they are (use unquote() to unescape). Never
/// allocates.
class FieldSplitter {
 public:
  FieldSplitter(std::string_view line, char separator) : line_(line), separator_(separator) {}
  /// The next field; false when the line has no more fields. An empty line has one empty field.
  bool next(std::string_view& field);
  /// The text from the start of the next field to the end of the line (for trailing comments).
  [[nodiscard]] std::string_view rest() const {
    return done_ ? std::string_view() : line_.substr(pos_);
  }
  /// Fast path for data rows: when the next field is a plain finite number (no spaces, quotes,
  /// '+' or decimal comma) followed directly by the separator or the end of the line, stores it
  /// in `out`, moves past it and returns true. Otherwise returns false and changes nothing, and
  /// the caller takes the field with next() and parse_number() (which explain any error).
  bool next_plain_number(double& out) {
    if (done_) return false;
    const char* first = line_.data() + pos_;
    const char* last = line_.data() + line_.size();
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(first, last, value);
    if (ec != std::errc() || !std::isfinite(value)) return false;
    if (ptr == last) {
      done_ = true;
    } else if (*ptr == separator_) {
      pos_ = static_cast<std::size_t>(ptr - line_.data()) + 1;
    } else {
      return false;
    }
    out = value;
    return true;
  }
  /// True when the last field has been returned.
  [[nodiscard]] bool done() const { return done_; }

 private:
  std::string_view line_;
  std::size_t pos_ = 0;
  char separator_;
  bool done_ = false;
};

/// How many bytes of `text` equal `byte`. Eight bytes per step (an exact SWAR count): 3x
/// std::count, which GCC 12 does not vectorise for char; the line count of a 240 MB file is
/// on the reader's critical path.
[[nodiscard]] std::size_t count_byte(std::string_view text, char byte);

/// Splits a whole line into owned, trimmed and unquoted fields (for headers, not data rows).
[[nodiscard]] std::vector<std::string> split_fields(std::string_view line, char separator);

/// Removes spaces and tabs at both ends.
[[nodiscard]] std::string_view trim(std::string_view text);

/// True when the line holds nothing but spaces, tabs and `separator`s.
[[nodiscard]] bool is_blank(std::string_view line, char separator);

[[nodiscard]] bool iequals(std::string_view a, std::string_view b);

/// A field as it may appear inside a one-line error message: control bytes replaced by '?',
/// cut to 40 characters.
[[nodiscard]] std::string printable(std::string_view field);

enum class NumberStatus {
  kOk,
  kEmpty,       ///< nothing but spaces
  kNotANumber,  ///< not a decimal number (text, two decimal separators, hex ...)
  kNotFinite,   ///< "nan", "inf", "infinity"
  kOverflow,    ///< a finite decimal number whose magnitude exceeds the double range (1e999)
};

/// Parses a whole field (surrounding spaces allowed) as a finite decimal double. Accepts a
/// leading '+', and a decimal comma when `decimal_comma` is true (a '.' is accepted too).
/// Values too small for a double become (signed) zero, as strtod does. Allocation-free.
[[nodiscard]] NumberStatus parse_number(std::string_view field, bool decimal_comma, double& out);

/// "expected a finite decimal number" style explanation of a failed parse, for error messages.
[[nodiscard]] std::string_view describe(NumberStatus status);

/// Appends `value` as text: the shortest representation that reads back exactly when
/// `significant_digits` >= 17, else `significant_digits` significant digits ("%g" style).
void append_number(std::string& out, double value, int significant_digits);

/// A time column of delimited text and its unit, as the delimited reader recognises it (and
/// the delimited writer keeps recognisable): a time name (time, t, elapsed time, step time,
/// run time, interval time, relative time, timestamp, zeit; case-insensitive) with a time unit
/// from the header or units row (`time [s]`, `time (ms)`; no unit = seconds), or a time name
/// with a unit suffix (`time_s`, `t_ms`, `elapsed_min`, `time_us`, `time_h`), the suffix giving
/// the unit unless the header gives one (`time_s [s]`). nullopt for any other column.
struct TimeColumnUnit {
  double seconds_per_unit = 1.0;
  std::string unit_as_written;
};
[[nodiscard]] std::optional<TimeColumnUnit> time_column_unit(std::string_view name,
                                                             std::string_view unit);

/// File stem of a path-like name, used as block name ("data" when empty).
[[nodiscard]] std::string file_stem(std::string_view file_name);

/// Makes every name unique by appending " (2)", " (3)" ... to later duplicates; empty names
/// become "column <k>" (1-based).
void make_unique_names(std::vector<std::string>& names);

}  // namespace shearrev::io::detail
