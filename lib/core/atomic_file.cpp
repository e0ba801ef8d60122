#include "core/atomic_file.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <system_error>

namespace shearrev {
namespace fs = std::filesystem;

namespace {
fs::path temporary_beside(const fs::path& path) {
  static thread_local std::mt19937_64 rng(std::random_device{}() ^
                                          static_cast<unsigned long>(::getpid()));
  char suffix[32];
  std::snprintf(suffix, sizeof suffix, ".tmp%016llx", static_cast<unsigned long long>(rng()));
  fs::path tmp = path;
  tmp += suffix;
  return tmp;
}
}  // namespace

Status write_via_temporary(const fs::path& path,
                           const std::function<Status(const fs::path&)>& writer) {
  const fs::path tmp = temporary_beside(path);
  Status status = writer(tmp);
  std::error_code ec;
  if (!status) {
    fs::remove(tmp, ec);
    return status;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    return make_error(ErrorCode::kIo, "{}: cannot write output: {}", path.string(), ec.message());
  }
  return Status::ok();
}

Status write_file_atomic(const fs::path& path, std::string_view content) {
  return write_via_temporary(path, [&](const fs::path& tmp) -> Status {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (f == nullptr) {
      return make_error(ErrorCode::kIo, "{}: cannot create output: {}", path.string(),
                        std::strerror(errno));
    }
    const bool written = std::fwrite(content.data(), 1, content.size(), f) == content.size();
    const bool flushed = std::fflush(f) == 0;
    const bool closed = std::fclose(f) == 0;
    if (!written || !flushed || !closed) {
      return make_error(ErrorCode::kIo, "{}: write failed: {}", path.string(),
                        std::strerror(errno));
    }
    return Status::ok();
  });
}

Status check_output_directory(const fs::path& dir) {
  if (dir.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "--out is empty; expected a directory");
  }
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    return make_error(ErrorCode::kIo, "{}: cannot write output: it exists and is not a directory",
                      dir.string());
  }
  fs::path probe = dir;
  while (!fs::exists(probe, ec)) {
    if (!probe.has_parent_path() || probe.parent_path() == probe) {
      probe = ".";
      break;
    }
    probe = probe.parent_path();
  }
  if (!fs::is_directory(probe, ec)) {
    return make_error(ErrorCode::kIo,
                      "{}: cannot write output: '{}' exists and is not a "
                      "directory",
                      dir.string(), probe.string());
  }
  if (::access(probe.c_str(), W_OK | X_OK) != 0) {
    return make_error(ErrorCode::kIo, "{}: cannot write output: directory '{}' is not writable",
                      dir.string(), probe.string());
  }
  return Status::ok();
}

Status ensure_writable_directory(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    return make_error(ErrorCode::kIo, "{}: output path exists and is not a directory",
                      dir.string());
  }
  fs::create_directories(dir, ec);
  if (ec) {
    return make_error(ErrorCode::kIo, "{}: cannot create output directory: {}", dir.string(),
                      ec.message());
  }
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    return make_error(ErrorCode::kIo, "{}: output directory is not writable: {}", dir.string(),
                      std::strerror(errno));
  }
  return Status::ok();
}

Expected<std::string> read_file_bytes(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    return make_error(ErrorCode::kNotFound, "{}: no such file", path.string());
  }
  if (fs::is_directory(path, ec)) {
    return make_error(ErrorCode::kIo, "{}: is a directory, expected a file", path.string());
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return make_error(ErrorCode::kIo, "{}: cannot open: {}", path.string(), std::strerror(errno));
  }
  std::string bytes;
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  if (size < 0) return make_error(ErrorCode::kIo, "{}: cannot determine size", path.string());
  bytes.resize(static_cast<std::size_t>(size));
  in.seekg(0);
  in.read(bytes.data(), size);
  if (!in && !in.eof()) {
    return make_error(ErrorCode::kIo, "{}: read failed", path.string());
  }
  return bytes;
}

}  // namespace shearrev
