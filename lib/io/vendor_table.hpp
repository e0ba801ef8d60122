#pragma once
/// Internal helper shared by the instrument-export readers of lib/io (TRIOS, RheoCompass,
/// RepTate): collects the rows of one table of named columns into a Block. Not a public API.
///
/// Column kinds: a column whose unit parses (core/units.hpp) is numeric; otherwise the data
/// decide: a column whose first non-empty value is a number is numeric (empty cells become NaN; a
/// later non-number is an Error naming file, line, column and value); any other column is a text
/// column (status words, hex status bits, dates). Text columns are not channels: the block gets
/// `text_columns` (their names) and `text:<name>` (their distinct values, at most kMaxTextValues of
/// them) properties.
///
/// Units: every numeric channel whose unit parses (core/units.hpp) is converted to SI, the
/// unit as written kept in `original_unit`; other units are left as written.
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/dataset.hpp"
#include "core/status.hpp"

namespace shearrev::io::detail {

class VendorTable {
 public:
  static constexpr std::size_t kMaxTextValues = 20;

  /// `names` and `units` (same length, or units empty) of the columns; `header_line` is the
  /// 1-based line of the names, for errors.
  VendorTable(std::string_view file_name, std::vector<std::string> names,
              std::vector<std::string> units, std::size_t header_line);

  /// Adds a row of `fields` (one per column; more is an Error unless the extra fields are
  /// blank; fewer is an Error unless `allow_short`, which fills the missing trailing columns
  /// with NaN and counts the row in short_rows()). `line` is the 1-based line number. Accepts a
  /// decimal comma when `decimal_comma` is set.
  Status add_row(const std::vector<std::string_view>& fields, std::size_t line,
                 bool decimal_comma = false, bool allow_short = false);

  [[nodiscard]] std::size_t rows() const { return rows_; }
  [[nodiscard]] std::size_t columns() const { return names_.size(); }
  /// Rows that held fewer fields than there are columns (allow_short), and the most trailing
  /// columns any of them lacked.
  [[nodiscard]] std::size_t short_rows() const { return short_rows_; }
  [[nodiscard]] std::size_t most_missing_columns() const { return most_missing_; }

  /// Moves the numeric columns into `block.channels` (converted to SI), honouring `options`
  /// (channels subset, metadata_only: the others keep name, unit and count), and the text
  /// columns into `block.properties`.
  ///
  /// Time channel: the first of `time_candidates` (case-insensitive) that is a numeric column in
  /// seconds after conversion becomes every other channel's `time_channel` and the block's
  /// `time_channel` property; it is decoded whenever another channel is.
  void finish(Block& block, const ReadOptions& options,
              std::span<const std::string_view> time_candidates = {});

 private:
  enum class Kind { kUndecided, kNumber, kText };
  std::string file_;
  std::vector<std::string> names_;
  std::vector<std::string> units_;
  std::size_t header_line_ = 0;
  std::vector<Kind> kinds_;
  std::vector<std::vector<double>> values_;
  std::vector<std::vector<std::string>> text_;  ///< distinct values of text columns
  std::size_t rows_ = 0;
  std::size_t short_rows_ = 0;
  std::size_t most_missing_ = 0;
};

/// Most key/value properties one dataset or block may carry (Properties is a small linear map;
/// the bound keeps a hostile file from making reading quadratic).
inline constexpr std::size_t kMaxVendorProperties = 10000;

/// `properties.set(key, value)`, or an Error naming the file and line when the bound is reached.
Status set_property(Properties& properties, std::string key, std::string value,
                    std::string_view file_name, std::size_t line);

/// Splits a line at `separator` into views (no quoting; fields not trimmed).
[[nodiscard]] std::vector<std::string_view> split_views(std::string_view line, char separator);

}  // namespace shearrev::io::detail
