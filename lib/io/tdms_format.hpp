#pragma once
/// Internal constants and helpers shared by the TDMS reader and writer (not a public header).
///
/// The binary layout is NI's "TDMS File Format Internal Structure" (ni.com, document 5696);
/// the DAQmx raw data index, the DAQmx scaler type codes and the handling of a final chunk that
/// the segment size cuts short follow adamreeve/npTDMS, the most widely used independent
/// reader, because NI's document does not describe them (or describes them wrongly: it gives
/// 0x00001369 for the digital line scaler, real files carry 0x0000126A).
///
/// Hand-written because Debian ships no TDMS library (NI's own libtdms is not packaged).
#include <fmt/format.h>

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>

namespace shearrev::io::tdms_detail {

/// Channel property naming a channel's explicit time channel in the same group (written by
/// write_tdms, read by parse_tdms into Channel::time_channel; not an NI property).
inline constexpr std::string_view kTimeChannelProperty = "shearrev_time_channel";

// --- lead-in -------------------------------------------------------------------------------
inline constexpr std::size_t kLeadInSize = 28;  ///< tag, ToC, version, two u64 offsets
inline constexpr std::string_view kSegmentTag = "TDSm";
inline constexpr std::uint32_t kVersion = 4713;  ///< TDMS 2.0
/// Next-segment offset written by a writer that crashed before closing the segment.
inline constexpr std::uint64_t kUnknownSegmentLength = ~std::uint64_t{0};

// ToC mask bits. The mask itself is always little-endian; kTocBigEndian switches everything
// after it (version, offsets, metadata, raw data) to big-endian.
inline constexpr std::uint32_t kTocMetaData = 1u << 1;
inline constexpr std::uint32_t kTocNewObjList = 1u << 2;
inline constexpr std::uint32_t kTocRawData = 1u << 3;
inline constexpr std::uint32_t kTocInterleavedData = 1u << 5;
inline constexpr std::uint32_t kTocBigEndian = 1u << 6;
inline constexpr std::uint32_t kTocDAQmxRawData = 1u << 7;

// --- raw data index headers ------------------------------------------------------------------
inline constexpr std::uint32_t kIndexSameAsPrevious = 0x00000000;
inline constexpr std::uint32_t kIndexNoData = 0xFFFFFFFF;
inline constexpr std::uint32_t kIndexDaqmxFormatChanging = 0x00001269;
inline constexpr std::uint32_t kIndexDaqmxDigitalLine = 0x0000126A;
inline constexpr std::uint32_t kIndexLengthNumeric = 20;  ///< length field + type + dim + count
inline constexpr std::uint32_t kIndexLengthString = 28;   ///< ... + total size in bytes

// --- tdsDataType codes -------------------------------------------------------------------------
enum TdsType : std::uint32_t {
  kTdsVoid = 0,
  kTdsI8 = 1,
  kTdsI16 = 2,
  kTdsI32 = 3,
  kTdsI64 = 4,
  kTdsU8 = 5,
  kTdsU16 = 6,
  kTdsU32 = 7,
  kTdsU64 = 8,
  kTdsF32 = 9,
  kTdsF64 = 10,
  kTdsExtended = 11,
  kTdsF32Unit = 0x19,
  kTdsF64Unit = 0x1A,
  kTdsExtendedUnit = 0x1B,
  kTdsString = 0x20,
  kTdsBool = 0x21,
  kTdsTimeStamp = 0x44,
  kTdsFixedPoint = 0x4F,
  kTdsComplexF32 = 0x08000C,
  kTdsComplexF64 = 0x10000D,
  kTdsDaqmxRaw = 0xFFFFFFFF,
};

/// Size in bytes of one raw value of `type`; 0 for types without a fixed size (string, DAQmx)
/// and for types whose size this code does not know (extended, fixed point, void, unknown).
[[nodiscard]] constexpr std::size_t tds_type_size(std::uint32_t type) {
  switch (type) {
    case kTdsI8:
    case kTdsU8:
    case kTdsBool:
      return 1;
    case kTdsI16:
    case kTdsU16:
      return 2;
    case kTdsI32:
    case kTdsU32:
    case kTdsF32:
    case kTdsF32Unit:
      return 4;
    case kTdsI64:
    case kTdsU64:
    case kTdsF64:
    case kTdsF64Unit:
    case kTdsComplexF32:
      return 8;
    case kTdsTimeStamp:
    case kTdsComplexF64:
      return 16;
    default:
      return 0;
  }
}

/// Short name of a type for properties and error messages ("f64", "i16", "string" ...).
[[nodiscard]] inline std::string tds_type_name(std::uint32_t type) {
  switch (type) {
    case kTdsVoid:
      return "void";
    case kTdsI8:
      return "i8";
    case kTdsI16:
      return "i16";
    case kTdsI32:
      return "i32";
    case kTdsI64:
      return "i64";
    case kTdsU8:
      return "u8";
    case kTdsU16:
      return "u16";
    case kTdsU32:
      return "u32";
    case kTdsU64:
      return "u64";
    case kTdsF32:
      return "f32";
    case kTdsF64:
      return "f64";
    case kTdsExtended:
      return "extended float (f128)";
    case kTdsF32Unit:
      return "f32 with unit";
    case kTdsF64Unit:
      return "f64 with unit";
    case kTdsExtendedUnit:
      return "extended float with unit";
    case kTdsString:
      return "string";
    case kTdsBool:
      return "bool";
    case kTdsTimeStamp:
      return "timestamp";
    case kTdsFixedPoint:
      return "fixed point";
    case kTdsComplexF32:
      return "complex64";
    case kTdsComplexF64:
      return "complex128";
    case kTdsDaqmxRaw:
      return "daqmx";
    default:
      return fmt::format("unknown type 0x{:08X}", type);
  }
}

// --- DAQmx scaler data types (their own enumeration, not tdsDataType; from npTDMS) -----------
/// tdsDataType equivalent of a DAQmx scaler type code; nullopt when unknown.
[[nodiscard]] constexpr std::optional<std::uint32_t> daqmx_scaler_type(std::uint32_t code) {
  switch (code) {
    case 0:
      return kTdsU8;
    case 1:
      return kTdsI8;
    case 2:
      return kTdsU16;
    case 3:
      return kTdsI16;
    case 4:
      return kTdsU32;
    case 5:
      return kTdsI32;
    case 6:
      return kTdsU64;
    case 7:
      return kTdsI64;
    case 8:
      return kTdsF32;
    case 9:
      return kTdsF64;
    case 0xFFFFFFFF:
      return kTdsTimeStamp;
    default:
      return std::nullopt;
  }
}
inline constexpr std::size_t kDaqmxFormatScalerBytes = 20;   ///< 5 x u32
inline constexpr std::size_t kDaqmxDigitalScalerBytes = 17;  ///< 4 x u32 + u8 sample format

// --- byte order --------------------------------------------------------------------------------
template <typename T>
[[nodiscard]] inline T load(const unsigned char* p, bool big_endian) {
  using U = std::conditional_t<
      sizeof(T) == 1, std::uint8_t,
      std::conditional_t<sizeof(T) == 2, std::uint16_t,
                         std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;
  static_assert(sizeof(T) == sizeof(U));
  U u;
  std::memcpy(&u, p, sizeof u);
  const bool swap = big_endian != (std::endian::native == std::endian::big);
  if constexpr (sizeof(U) > 1) {
    if (swap) {
      if constexpr (sizeof(U) == 2) u = __builtin_bswap16(u);
      if constexpr (sizeof(U) == 4) u = __builtin_bswap32(u);
      if constexpr (sizeof(U) == 8) u = __builtin_bswap64(u);
    }
  } else {
    (void)swap;
  }
  return std::bit_cast<T>(u);
}

template <typename T>
inline void store(unsigned char* p, T value, bool big_endian) {
  using U = std::conditional_t<
      sizeof(T) == 1, std::uint8_t,
      std::conditional_t<sizeof(T) == 2, std::uint16_t,
                         std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;
  U u = std::bit_cast<U>(value);
  const bool swap = big_endian != (std::endian::native == std::endian::big);
  if constexpr (sizeof(U) > 1) {
    if (swap) {
      if constexpr (sizeof(U) == 2) u = __builtin_bswap16(u);
      if constexpr (sizeof(U) == 4) u = __builtin_bswap32(u);
      if constexpr (sizeof(U) == 8) u = __builtin_bswap64(u);
    }
  } else {
    (void)swap;
  }
  std::memcpy(p, &u, sizeof u);
}

// --- timestamps ----------------------------------------------------------------------------------
/// tdsTypeTimeStamp: whole seconds since 1904-01-01 00:00:00 UTC (leap seconds ignored) and
/// an unsigned count of 2^-64 s. In a little-endian file the fractions come first, in a
/// big-endian file the seconds.
struct Timestamp {
  std::int64_t seconds = 0;
  std::uint64_t fractions = 0;
};

[[nodiscard]] inline Timestamp load_timestamp(const unsigned char* p, bool big_endian) {
  if (big_endian) return {load<std::int64_t>(p, true), load<std::uint64_t>(p + 8, true)};
  return {load<std::int64_t>(p + 8, false), load<std::uint64_t>(p, false)};
}

inline void store_timestamp(unsigned char* p, Timestamp t, bool big_endian) {
  if (big_endian) {
    store<std::int64_t>(p, t.seconds, true);
    store<std::uint64_t>(p + 8, t.fractions, true);
  } else {
    store<std::uint64_t>(p, t.fractions, false);
    store<std::int64_t>(p + 8, t.seconds, false);
  }
}

namespace detail {
__extension__ typedef unsigned __int128 Uint128;
// Days from 1970-01-01 to y-m-d in the proleptic Gregorian calendar, and back (H. Hinnant,
// "chrono-Compatible Low-Level Date Algorithms").
constexpr std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}
struct Civil {
  std::int64_t year;
  unsigned month;
  unsigned day;
};
constexpr Civil civil_from_days(std::int64_t z) {
  z += 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const auto doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const std::int64_t y = static_cast<std::int64_t>(yoe) + era * 400;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  const unsigned d = doy - (153 * mp + 2) / 5 + 1;
  const unsigned m = mp < 10 ? mp + 3 : mp - 9;
  return {y + (m <= 2), m, d};
}
inline constexpr std::int64_t kDays1904To1970 = -days_from_civil(1904, 1, 1);  // 24107
}  // namespace detail

/// ISO 8601 UTC with microseconds, e.g. "2024-01-23T17:12:08.552882Z" (fractions truncated).
[[nodiscard]] inline std::string timestamp_to_iso8601(Timestamp t) {
  std::int64_t days = t.seconds / 86400;
  std::int64_t second_of_day = t.seconds % 86400;
  if (second_of_day < 0) {
    second_of_day += 86400;
    days -= 1;
  }
  const detail::Civil c = detail::civil_from_days(days - detail::kDays1904To1970);
  const auto micro = static_cast<std::uint64_t>((detail::Uint128{t.fractions} * 1000000u) >> 64);
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:06}Z", c.year, c.month, c.day,
                     second_of_day / 3600, (second_of_day / 60) % 60, second_of_day % 60, micro);
}

/// Parses "YYYY-MM-DDTHH:MM:SS[.fraction]Z" (what timestamp_to_iso8601 writes); nullopt for
/// anything else.
[[nodiscard]] inline std::optional<Timestamp> timestamp_from_iso8601(std::string_view s) {
  auto digits = [&](std::size_t pos, std::size_t n, unsigned& out) {
    if (pos + n > s.size()) return false;
    out = 0;
    for (std::size_t i = pos; i < pos + n; ++i) {
      if (s[i] < '0' || s[i] > '9') return false;
      out = out * 10 + static_cast<unsigned>(s[i] - '0');
    }
    return true;
  };
  unsigned y = 0, mo = 0, d = 0, h = 0, mi = 0, sec = 0;
  if (s.size() < 20 || !digits(0, 4, y) || s[4] != '-' || !digits(5, 2, mo) || s[7] != '-' ||
      !digits(8, 2, d) || s[10] != 'T' || !digits(11, 2, h) || s[13] != ':' || !digits(14, 2, mi) ||
      s[16] != ':' || !digits(17, 2, sec)) {
    return std::nullopt;
  }
  if (mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || sec > 60) return std::nullopt;
  std::size_t pos = 19;
  detail::Uint128 numerator = 0;
  detail::Uint128 denominator = 1;
  if (pos < s.size() && s[pos] == '.') {
    ++pos;
    const std::size_t begin = pos;
    while (pos < s.size() && s[pos] >= '0' && s[pos] <= '9') {
      if (pos - begin < 18) {
        numerator = numerator * 10 + static_cast<unsigned>(s[pos] - '0');
        denominator *= 10;
      }
      ++pos;
    }
    if (pos == begin) return std::nullopt;
  }
  if (pos + 1 != s.size() || s[pos] != 'Z') return std::nullopt;
  Timestamp t;
  t.seconds = (detail::days_from_civil(y, mo, d) + detail::kDays1904To1970) * 86400 +
              static_cast<std::int64_t>(h) * 3600 + static_cast<std::int64_t>(mi) * 60 + sec;
  // fraction * 2^64, rounded to nearest; numerator < denominator <= 10^18 < 2^60.
  t.fractions = static_cast<std::uint64_t>(((numerator << 64) + denominator / 2) / denominator);
  return t;
}

// --- object paths --------------------------------------------------------------------------------
/// "/'name'" with every ' doubled.
[[nodiscard]] inline std::string quote_path_element(std::string_view name) {
  std::string out = "/'";
  for (char c : name) {
    out += c;
    if (c == '\'') out += '\'';
  }
  out += '\'';
  return out;
}

/// A parsed object path: "/" (file), "/'group'" or "/'group'/'channel'".
struct ObjectPath {
  int depth = 0;  ///< 0 file, 1 group, 2 channel
  std::string group;
  std::string channel;
};

/// nullopt when `path` is not one of the three forms.
[[nodiscard]] inline std::optional<ObjectPath> parse_object_path(std::string_view path) {
  ObjectPath out;
  if (path == "/") return out;
  std::size_t pos = 0;
  while (pos < path.size()) {
    if (out.depth == 2 || path.size() - pos < 3 || path[pos] != '/' || path[pos + 1] != '\'') {
      return std::nullopt;
    }
    pos += 2;
    std::string name;
    bool closed = false;
    while (pos < path.size()) {
      if (path[pos] == '\'') {
        if (pos + 1 < path.size() && path[pos + 1] == '\'') {
          name += '\'';
          pos += 2;
          continue;
        }
        ++pos;
        closed = true;
        break;
      }
      name += path[pos++];
    }
    if (!closed) return std::nullopt;
    (out.depth == 0 ? out.group : out.channel) = std::move(name);
    ++out.depth;
  }
  return out.depth == 0 ? std::nullopt : std::optional<ObjectPath>(std::move(out));
}

}  // namespace shearrev::io::tdms_detail
