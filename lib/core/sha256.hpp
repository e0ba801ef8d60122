#pragma once
/// SHA-256 of a file or a byte string, as lowercase hex, for provenance records.
///
/// Hand-written (FIPS 180-4) because none of the project's Debian dependencies offers a hash,
/// and pulling in OpenSSL for 100 lines of well-specified code is not worth a new dependency.
/// Tested against the FIPS example vectors.
#include <filesystem>
#include <string>
#include <string_view>

#include "core/status.hpp"

namespace shearrev {
[[nodiscard]] std::string sha256_hex(std::string_view bytes);
[[nodiscard]] Expected<std::string> sha256_file(const std::filesystem::path& path);
}  // namespace shearrev
