#include <algorithm>
#include <cctype>
#include <fstream>

#include "io/readers.hpp"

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
  char head[64] = {};
  in.read(head, sizeof head);
  const std::string_view bytes(head, static_cast<std::size_t>(in.gcount()));
  if (bytes.size() >= 4 && bytes.substr(0, 4) == "TDSm") return Format::kTdms;
  if (bytes.size() >= 8 && bytes.substr(0, 8) == std::string_view("\x89HDF\r\n\x1a\n", 8)) {
    return Format::kHdf5;
  }
  if (bytes.find("LabVIEW Measurement") != std::string_view::npos) return Format::kLvm;
  const std::string ext = lower_extension(path);
  if (ext == ".lvm") return Format::kLvm;
  if (ext == ".tdms") return Format::kTdms;
  if (ext == ".h5" || ext == ".hdf5") return Format::kHdf5;
  return Format::kDelimited;
}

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
