#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <optional>

#include "io/readers.hpp"
#include "io/text_common.hpp"

namespace shearrev::io {
namespace fs = std::filesystem;

std::string_view format_name(Format format) {
  switch (format) {
    case Format::kDelimited:
      return "csv";
    case Format::kLvm:
      return "lvm";
    case Format::kTdms:
      return "tdms";
    case Format::kHdf5:
      return "hdf5";
    case Format::kTrios:
      return "trios";
    case Format::kRheoCompass:
      return "rheocompass";
    case Format::kRepTate:
      return "reptate";
  }
  return "unknown";
}

namespace {
std::string lower_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool starts_with_nocase(std::string_view text, std::string_view prefix) {
  return text.size() >= prefix.size() && detail::iequals(text.substr(0, prefix.size()), prefix);
}

/// `key=value;key=value` (at least one '=', every non-empty ';' piece a key=value pair with a
/// key that is a plain identifier).
bool is_parameter_line(std::string_view line) {
  line = detail::trim(line);
  if (line.empty() || line.find('=') == std::string_view::npos) return false;
  // One `key=value` with commas or tabs and no ';' is a delimited header (a wide X,Y table
  // whose first dataset is named `T=97`), not RepTate's parameter line.
  if (line.find(';') == std::string_view::npos &&
      line.find_first_of(",\t") != std::string_view::npos) {
    return false;
  }
  std::size_t pairs = 0;
  std::size_t start = 0;
  while (start <= line.size()) {
    std::size_t end = line.find(';', start);
    if (end == std::string_view::npos) end = line.size();
    const std::string_view piece = detail::trim(line.substr(start, end - start));
    start = end + 1;
    if (piece.empty()) continue;
    const std::size_t eq = piece.find('=');
    if (eq == std::string_view::npos || eq == 0) return false;
    for (const char c : detail::trim(piece.substr(0, eq))) {
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
    }
    ++pairs;
  }
  return pairs > 0;
}

/// Instrument exports recognised from their (decoded) first lines; nullopt = none of them.
std::optional<Format> sniff_text_format(std::string_view head_bytes) {
  std::string storage;
  std::string_view text;
  detail::decode_to_utf8(head_bytes, storage, text);
  detail::LineReader lines(text);
  std::string_view line;
  bool first = true;
  bool test = false;
  bool interval = false;
  while (lines.next(line)) {
    const std::string_view t = detail::trim(line);
    if (first && !detail::is_blank(line, '\t')) {
      first = false;
      if (t.size() >= 2 && t.front() == '[' && t.back() == ']') return Format::kTrios;
      if (is_parameter_line(t)) return Format::kRepTate;
    }
    test = test || starts_with_nocase(t, "Test:");
    interval = interval || starts_with_nocase(t, "Interval data:");
    if (test && interval) return Format::kRheoCompass;
  }
  return std::nullopt;
}
}  // namespace

Expected<Format> detect_format(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec))
    return make_error(ErrorCode::kNotFound, "{}: no such file", path.string());
  if (fs::is_directory(path, ec)) {
    return make_error(ErrorCode::kIo, "{}: is a directory, expected a data file", path.string());
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(ErrorCode::kIo, "{}: cannot open for reading", path.string());
  std::string head(16384, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  const std::string_view bytes(head);
  if (bytes.size() >= 4 && bytes.substr(0, 4) == "TDSm") return Format::kTdms;
  if (bytes.size() >= 8 && bytes.substr(0, 8) == std::string_view("\x89HDF\r\n\x1a\n", 8)) {
    return Format::kHdf5;
  }
  if (bytes.substr(0, 64).find("LabVIEW Measurement") != std::string_view::npos) {
    return Format::kLvm;
  }
  const std::string ext = lower_extension(path);
  if (ext != ".lvm" && ext != ".tdms" && ext != ".h5" && ext != ".hdf5") {
    if (const auto sniffed = sniff_text_format(bytes)) return *sniffed;
  }
  if (ext == ".lvm") return Format::kLvm;
  if (ext == ".tdms") return Format::kTdms;
  if (ext == ".h5" || ext == ".hdf5") return Format::kHdf5;
  return Format::kDelimited;
}

namespace {
/// An instrument export's error says which layout was tried, as the delimited reader's do.
Expected<Dataset> with_layout(Expected<Dataset> result, std::string_view layout) {
  if (result) return result;
  Error error = result.error();
  error.message += fmt::format("; layouts tried: {}", layout);
  return error;
}
}  // namespace

Expected<Dataset> read_any(const fs::path& path, const ReadOptions& options) {
  SHEARREV_ASSIGN_OR_RETURN(const Format format, detect_format(path));
  switch (format) {
    case Format::kDelimited:
      return read_delimited(path, options);
    case Format::kLvm:
      return read_lvm(path, options);
    case Format::kTdms:
      return read_tdms(path, options);
    case Format::kHdf5:
      return read_hdf5(path, options);
    case Format::kTrios:
      return with_layout(read_trios(path, options),
                         "TRIOS LIMS export (its first line is a [Section] header)");
    case Format::kRheoCompass:
      return with_layout(read_rheocompass(path, options),
                         "RheoCompass export (it has 'Test:' and 'Interval data:' lines)");
    case Format::kRepTate:
      return with_layout(read_reptate(path, options),
                         "RepTate text (its first line is key=value;... parameters)");
  }
  return make_error(ErrorCode::kUnsupported, "{}: unknown format", path.string());
}

Status write_any(const Dataset& dataset, const fs::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".csv" || ext == ".txt" || ext == ".tsv") {
    DelimitedWriteOptions options;
    if (ext == ".tsv") options.separator = '\t';
    return write_delimited(dataset, path, options);
  }
  if (ext == ".lvm") return write_lvm(dataset, path);
  if (ext == ".tdms") return write_tdms(dataset, path);
  if (ext == ".h5" || ext == ".hdf5") return write_hdf5(dataset, path);
  return make_error(ErrorCode::kInvalidArgument,
                    "{}: unknown output extension '{}'; expected .csv, .tsv, .txt, .lvm, .tdms, "
                    ".h5 or .hdf5",
                    path.string(), ext);
}

}  // namespace shearrev::io
