#pragma once
/// Every file format shearrev reads or writes, behind one interface. Nothing outside lib/io knows
/// a file format: later stages see only the Dataset model of core/dataset.hpp.
///
/// Each reader validates every length and offset against the size of its input before
/// allocating, and reports a truncated or corrupt file as an Error naming the file, the byte
/// offset or line, and what was expected. `parse_*` take the bytes already in memory (for the
/// fuzzers and for tests); `read_*` take a path.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <utility>

#include "core/dataset.hpp"
#include "core/status.hpp"

namespace shearrev::io {

enum class Format { kDelimited, kLvm, kTdms, kHdf5, kTrios, kRheoCompass, kRepTate };

/// "csv", "lvm", "tdms", "hdf5", "trios", "rheocompass", "reptate": the `format` string of a
/// Dataset.
[[nodiscard]] std::string_view format_name(Format format);

/// Detects the format from the content first (TDMS "TDSm", HDF5 signature, LVM "LabVIEW
/// Measurement"; in the first 16 KiB decoded to UTF-8: TRIOS when the first non-blank line is a
/// `[Section]` header, RheoCompass when lines start with "Test:" and "Interval data:", RepTate
/// when the first line is `key=value;key=value...`), else from the extension, else delimited
/// text.
[[nodiscard]] Expected<Format> detect_format(const std::filesystem::path& path);

/// Reads any supported file.
[[nodiscard]] Expected<Dataset> read_any(const std::filesystem::path& path,
                                         const ReadOptions& options = {});

// --- delimited text (delimited_reader.cpp) -------------------------------------------------
/// CSV / semicolon / tab text with optional `# key: value` metadata lines, a header of channel
/// names (`name [unit]`, or a separate units row), decimal comma, UTF-8 (with or without BOM),
/// UTF-16LE with BOM, Windows-1252, CRLF or LF. One block named after the file stem. A time
/// column (time/t/elapsed time/..., its unit from `[s]`, `(s)`, a units row or a suffix such as
/// `time_s` or `t_ms`; io/text_common.hpp time_column_unit) becomes the explicit time channel of
/// the others; else `sample_rate_hz` (or `dt_s`) metadata gives a uniform time base.
/// Also wide X,Y-pair tables (one block per pair; dataset property `layout`) and
/// whitespace-separated columns; the rules and their order: io/delimited_layout.hpp. An error
/// after the layout is chosen ends with "layouts tried: ..." (each layout and why).
[[nodiscard]] Expected<Dataset> parse_delimited(std::string_view bytes, std::string_view file_name,
                                                const ReadOptions& options = {});
/// How parse_delimited may work on a large buffer: `threads` for the data rows (0: every
/// hardware thread; the samples are the same bit for bit for every value), and `release`,
/// called with byte ranges of `bytes` the parse has finished with (read_delimited gives the
/// pages of its memory mapping back to the system there).
struct TextHooks {
  unsigned threads = 1;
  /// Smallest chunk of data rows given to a thread [bytes] (tests make it small to cut files
  /// of a few lines at every place).
  std::size_t min_chunk_bytes = 4u << 20;
  std::function<void(const char* begin, const char* end)> release;
};
[[nodiscard]] Expected<Dataset> parse_delimited(std::string_view bytes, std::string_view file_name,
                                                const ReadOptions& options, const TextHooks& hooks);
[[nodiscard]] Expected<Dataset> read_delimited(const std::filesystem::path& path,
                                               const ReadOptions& options = {});

// --- instrument exports (trios_reader.cpp, rheocompass_reader.cpp, reptate_reader.cpp) -----
// Common rules (vendor_table.hpp): one Block per step / test / file; a column is numeric when
// its first non-empty value is a number (empty cells are NaN, a later non-number is an Error
// naming file, line and column); other columns are text columns, listed in the block property
// `text_columns` with their distinct values in `text:<name>`. Every numeric channel whose unit
// parses (core/units.hpp) is converted to SI on reading: `unit` is the SI unit and
// `properties["original_unit"]` the unit as written; units that do not parse stay as written.
// ReadOptions as for every reader (channels subset, metadata_only).

/// TA TRIOS "Export to LIMS" text: `[Section]` headers (file-level sections -> dataset
/// properties `<Section>/<key>`), one Block per `[Step]` named by its `Step name` (the step's
/// other key/value lines -> block properties), a `Variables` row and a `Units` row, tab-separated
/// data rows whose first cell is a label. A step with fewer rows than its `Number of points`
/// is an Error (truncated file).
[[nodiscard]] Expected<Dataset> parse_trios(std::string_view bytes, std::string_view file_name,
                                            const ReadOptions& options = {});
[[nodiscard]] Expected<Dataset> read_trios(const std::filesystem::path& path,
                                           const ReadOptions& options = {});

/// Anton Paar RheoCompass text export (Windows-1252, UTF-8 or UTF-16LE with BOM): one Block per
/// `Test:` (a test without a name becomes "test <k>" with the block property `name_generated`),
/// `Result:` / `Interval and data points:` lines -> block properties, an `Interval data:` row of
/// column names, optional sub-header rows (-> channel property `subheader`), a bracketed units
/// row and data rows; rows of only tabs or blanks before the first data row are skipped. Fewer
/// rows than announced is an Error (truncated file).
[[nodiscard]] Expected<Dataset> parse_rheocompass(std::string_view bytes,
                                                  std::string_view file_name,
                                                  const ReadOptions& options = {});
[[nodiscard]] Expected<Dataset> read_rheocompass(const std::filesystem::path& path,
                                                 const ReadOptions& options = {});

/// RepTate-style text: a first line of `key=value;key=value;...` parameters (-> block
/// properties; `T=` or `temp=` also gives `temperature_C`), a line of column names, an optional
/// units row (tab-separated cell by cell, so a blank unit keeps its place), whitespace-separated
/// or fixed-width numeric columns; rows with fewer values than names give NaN in the missing
/// trailing columns (block properties `short_rows`, `missing_trailing_columns`). One Block
/// named after the file stem.
[[nodiscard]] Expected<Dataset> parse_reptate(std::string_view bytes, std::string_view file_name,
                                              const ReadOptions& options = {});
[[nodiscard]] Expected<Dataset> read_reptate(const std::filesystem::path& path,
                                             const ReadOptions& options = {});

// --- LabVIEW measurement files (lvm_reader.cpp) ---------------------------------------------
[[nodiscard]] Expected<Dataset> parse_lvm(std::string_view bytes, std::string_view file_name,
                                          const ReadOptions& options = {});
[[nodiscard]] Expected<Dataset> read_lvm(const std::filesystem::path& path,
                                         const ReadOptions& options = {});

// --- NI TDMS (tdms_reader.cpp, tdms_writer.cpp) ---------------------------------------------
[[nodiscard]] Expected<Dataset> parse_tdms(std::string_view bytes, std::string_view file_name,
                                           const ReadOptions& options = {});
[[nodiscard]] Expected<Dataset> read_tdms(const std::filesystem::path& path,
                                          const ReadOptions& options = {});

struct TdmsWriteOptions {
  bool big_endian = false;          ///< set kTocBigEndian and write numbers big-endian
  bool interleaved = false;         ///< interleaved raw data instead of contiguous
  std::size_t segment_samples = 0;  ///< samples per channel per segment; 0 = one segment
};
/// Writes blocks as TDMS groups, channels as f64 channels with wf_increment/wf_start_offset
/// (from a uniform time base or an evenly spaced time channel) and `shearrev_time_channel`
/// naming an explicit time channel (tdms_writer.cpp).
Status write_tdms(const Dataset& dataset, const std::filesystem::path& path,
                  const TdmsWriteOptions& options = {});

// --- HDF5, our own layout (hdf5_io.cpp) -----------------------------------------------------
/// Layout "shearrev.dataset.v1" (full text at the top of hdf5_io.cpp and in ARCHITECTURE.md):
/// root attributes `shearrev_layout` = "shearrev.dataset.v1", `format_of_origin` and
/// `prop:<key>`; one group per block `/blocks/000`, `/blocks/001`, ... (zero-padded index) with
/// attributes `name` and `prop:<key>`; in it one 1-D float64 dataset per channel `c000`, `c001`,
/// ... with attributes `name`, `unit`, optional `t0_s` + `dt_s` [s], optional `time_channel`,
/// and `prop:<key>`. All strings are UTF-8. read_hdf5 rejects any other layout with an error
/// naming the file and the HDF5 object path; it accepts any integer or float dataset type
/// (converted to double) and chunked/compressed storage. write_hdf5 writes float64 by default,
/// contiguous and uncompressed (the fastest), atomically; every channel must be decoded.
[[nodiscard]] Expected<Dataset> read_hdf5(const std::filesystem::path& path,
                                          const ReadOptions& options = {});
/// How write_hdf5 stores samples (the layout stays "shearrev.dataset.v1": readers accept every
/// choice here).
struct Hdf5WriteOptions {
  /// Channels (by name) stored as IEEE float32: for samples whose resolution is far coarser
  /// than float32's 2^-24 relative spacing (the caller decides; HDF5 rounds to nearest).
  std::vector<std::string> float32_channels;
  /// Channels stored as unsigned 8-bit integers (flags): their samples must be whole numbers in
  /// 0..255, else write_hdf5 refuses.
  std::vector<std::string> uint8_channels;
  /// Samples of uint8 channels given as bytes, by channel name: such a channel is declared in
  /// the Dataset with empty `samples`, `decoded` true and `count` equal to the span's size, and
  /// is written from these bytes (no float64 copy of a 10^7-sample flag channel: 80 MB of fresh
  /// memory). Each name must also be in `uint8_channels`; the bytes must outlive write_hdf5.
  /// The file is the same as from the bytes as doubles.
  std::vector<std::pair<std::string, std::span<const std::uint8_t>>> uint8_samples;
  /// 0: contiguous, no filter. 1..9: chunked (65536 samples) with HDF5's shuffle and deflate at
  /// this level.
  int deflate_level = 0;
};
Status write_hdf5(const Dataset& dataset, const std::filesystem::path& path,
                  const Hdf5WriteOptions& options = {});

// --- writers for text (delimited_writer.cpp) -------------------------------------------------
struct DelimitedWriteOptions {
  char separator = ',';
  bool write_time_column = true;  ///< add a `time [s]` column from the channels' time base
  int significant_digits = 10;
};
/// Writes one block (the first; error if the dataset has several and `block_index` is not
/// given) as delimited text with `# key: value` properties and `name [unit]` headers.
Status write_delimited(const Dataset& dataset, const std::filesystem::path& path,
                       const DelimitedWriteOptions& options = {}, std::size_t block_index = 0);
/// Writes an LVM file (one segment per block): X_Columns No with X0/Delta_X per channel when
/// every channel has a uniform time base (its own, or an evenly spaced time channel's), else
/// X_Columns One with the shared time channel as the X column.
Status write_lvm(const Dataset& dataset, const std::filesystem::path& path);

/// Chooses the writer from the extension: .csv/.txt/.tsv delimited, .lvm, .tdms, .h5/.hdf5.
Status write_any(const Dataset& dataset, const std::filesystem::path& path);

}  // namespace shearrev::io
