#pragma once
/// Atomic outputs: write to a temporary file beside the target, then rename over it, so a reader
/// never sees a half-written output and a failure leaves no partial file behind.
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

#include "core/status.hpp"

namespace shearrev {

/// Writes `content` to `path` atomically (temporary file in the same directory + rename).
Status write_file_atomic(const std::filesystem::path& path, std::string_view content);

/// Calls `writer(temporary_path)` and, if it succeeds, renames the temporary file to `path`.
/// On failure the temporary file is removed and the target is untouched. Use for writers that
/// need a file name (HDF5).
Status write_via_temporary(const std::filesystem::path& path,
                           const std::function<Status(const std::filesystem::path&)>& writer);

/// Checks, without creating anything, that `dir` could be created or written, before the work
/// whose results go there: not empty, not an existing non-directory, and its nearest existing
/// ancestor a writable directory. The one output-directory check of every command; the real
/// creation (ensure_writable_directory) happens after all work succeeded.
Status check_output_directory(const std::filesystem::path& dir);

/// Creates `dir` (and parents) and checks that a file can be created in it. The error names the
/// directory and the reason.
Status ensure_writable_directory(const std::filesystem::path& dir);

/// Reads a whole file into memory; errors name the file (missing, unreadable, a directory).
Expected<std::string> read_file_bytes(const std::filesystem::path& path);

}  // namespace shearrev
