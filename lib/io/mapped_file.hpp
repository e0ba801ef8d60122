#pragma once
/// A read-only private mapping of a whole file, for readers of large files: a 200 MB file then
/// costs no allocation and no copy before parsing. (A file truncated by another process while it
/// is mapped would raise SIGBUS; like other mmap-based readers we accept that race.) Small,
/// empty or unmappable files are left to read_file_bytes, which also gives the usual
/// not-found / directory messages.
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string_view>

#include "core/page_advice.hpp"

namespace shearrev::io {

class MappedFile {
 public:
  MappedFile() = default;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  ~MappedFile() {
    if (data_ != nullptr) ::munmap(data_, size_);
  }
  /// Maps `path` when it is a regular file of at least `min_bytes`; false otherwise (the caller
  /// then reads the file into memory).
  bool map_if_large(const std::filesystem::path& path, std::uintmax_t min_bytes = 1u << 20) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) return false;
    const std::uintmax_t size = std::filesystem::file_size(path, ec);
    if (ec || size < min_bytes) return false;
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return false;
    struct stat st {};
    bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0;
    if (ok) {
      size_ = static_cast<std::size_t>(st.st_size);
      void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
      ok = p != MAP_FAILED;
      if (ok) data_ = p;
    }
    ::close(fd);
    return ok;
  }
  [[nodiscard]] std::string_view bytes() const { return {static_cast<const char*>(data_), size_}; }
  /// Gives the whole pages inside [begin, end) of the mapping back to the system (they leave
  /// the process's resident set; the page cache keeps them, and reading them again faults them
  /// back in). For a parse that has finished with a part of the file.
  void release(const char* begin, const char* end) const {
    const auto* base = static_cast<const char*>(data_);
    if (data_ == nullptr || begin < base || end > base + size_ || begin >= end) return;
    const auto page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
    const std::uintptr_t first = (reinterpret_cast<std::uintptr_t>(begin) + page - 1) / page * page;
    const std::uintptr_t last = reinterpret_cast<std::uintptr_t>(end) / page * page;
    if (last > first) {
      ::madvise(reinterpret_cast<void*>(first), last - first, MADV_DONTNEED);  // NOLINT
    }
  }

 private:
  void* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace shearrev::io
