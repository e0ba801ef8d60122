#pragma once
/// SHA-256 of a file or a byte string, as lowercase hex, for provenance records.
///
/// Hand-written (FIPS 180-4) because none of the project's Debian dependencies offers a hash,
/// and pulling in OpenSSL for 100 lines of well-specified code is not worth a new dependency.
/// Tested against the FIPS example vectors. On x86-64 CPUs with the SHA extensions the rounds
/// run on them (~6x faster; chosen at run time, the same digest).
#include <filesystem>
#include <string>
#include <string_view>

#include "core/status.hpp"

namespace shearrev {
[[nodiscard]] std::string sha256_hex(std::string_view bytes);
[[nodiscard]] Expected<std::string> sha256_file(const std::filesystem::path& path);
/// True when this CPU's SHA extensions compute the digests.
[[nodiscard]] bool sha256_accelerated();
namespace detail {
/// The portable rounds only (to test the accelerated ones against).
[[nodiscard]] std::string sha256_hex_portable(std::string_view bytes);
}  // namespace detail
}  // namespace shearrev
