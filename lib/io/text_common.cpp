#include "io/text_common.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <unordered_map>

namespace shearrev::io::detail {

std::string_view encoding_name(TextEncoding encoding) {
  switch (encoding) {
    case TextEncoding::kUtf8:
      return "utf-8";
    case TextEncoding::kUtf8Bom:
      return "utf-8-bom";
    case TextEncoding::kUtf16Le:
      return "utf-16le";
    case TextEncoding::kUtf16Be:
      return "utf-16be";
    case TextEncoding::kWindows1252:
      return "windows-1252";
  }
  return "unknown";
}

namespace {
// How many of the eight bytes of `word` equal the byte repeated in `pattern` (an exact SWAR
// count).
std::size_t matching_bytes(std::uint64_t word, std::uint64_t pattern) {
  constexpr std::uint64_t kLow7 = 0x7F7F7F7F7F7F7F7FULL;
  const std::uint64_t t = word ^ pattern;  // zero bytes where the byte is
  // High bit of each byte set exactly where t's byte is zero (no carries between bytes).
  const std::uint64_t zero = ~(((t & kLow7) + kLow7) | t | kLow7);
  return static_cast<std::size_t>(((zero >> 7) * 0x0101010101010101ULL) >> 56);
}
constexpr std::uint64_t kEveryByte = 0x0101010101010101ULL;

// is_valid_utf8, and with kCount the number of '\n' bytes in `bytes` (a '\n' is never part of
// a multi-byte sequence), counted in the same pass.
template <bool kCount>
bool check_utf8(std::string_view bytes, std::size_t& newlines) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const auto* end = p + bytes.size();
  while (p < end) {
    // ASCII fast path, 8 bytes at a time: most numeric text never leaves it.
    while (end - p >= 8) {
      std::uint64_t chunk = 0;
      std::memcpy(&chunk, p, 8);
      if ((chunk & 0x8080808080808080ULL) != 0) break;
      if constexpr (kCount) newlines += matching_bytes(chunk, kEveryByte * '\n');
      p += 8;
    }
    if (p >= end) break;
    const unsigned char c = *p;
    if (c < 0x80) {
      if constexpr (kCount) newlines += c == '\n' ? 1 : 0;
      ++p;
      continue;
    }
    int extra = 0;
    std::uint32_t cp = 0;
    if (c >= 0xC2 && c <= 0xDF) {
      extra = 1;
      cp = c & 0x1Fu;
    } else if (c >= 0xE0 && c <= 0xEF) {
      extra = 2;
      cp = c & 0x0Fu;
    } else if (c >= 0xF0 && c <= 0xF4) {
      extra = 3;
      cp = c & 0x07u;
    } else {
      return false;
    }
    if (end - p <= extra) return false;
    for (int k = 1; k <= extra; ++k) {
      if ((p[k] & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (p[k] & 0x3Fu);
    }
    if ((extra == 2 && cp < 0x800) || (extra == 3 && (cp < 0x10000 || cp > 0x10FFFF))) {
      return false;
    }
    if (cp >= 0xD800 && cp <= 0xDFFF) return false;
    p += extra + 1;
  }
  return true;
}
}  // namespace

bool is_valid_utf8(std::string_view bytes) {
  std::size_t unused = 0;
  return check_utf8<false>(bytes, unused);
}

bool is_valid_utf8_counting_newlines(std::string_view bytes, std::size_t& newlines) {
  newlines = 0;
  return check_utf8<true>(bytes, newlines);
}

namespace {
void append_code_point(std::string& out, std::uint32_t cp) {
  if (cp < 0x80) {
    out.push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out.push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out.push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out.push_back(static_cast<char>(0xF0 | (cp >> 18)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

// Windows-1252 0x80..0x9F (the rest of the upper half equals Latin-1). Undefined bytes keep
// their C1 code point.
constexpr std::array<std::uint16_t, 32> kCp1252High = {
    0x20AC, 0x0081, 0x201A, 0x0192, 0x201E, 0x2026, 0x2020, 0x2021, 0x02C6, 0x2030, 0x0160,
    0x2039, 0x0152, 0x008D, 0x017D, 0x008F, 0x0090, 0x2018, 0x2019, 0x201C, 0x201D, 0x2022,
    0x2013, 0x2014, 0x02DC, 0x2122, 0x0161, 0x203A, 0x0153, 0x009D, 0x017E, 0x0178};

void append_utf16_as_utf8(std::string_view bytes, bool little_endian, std::string& out) {
  const std::size_t units = bytes.size() / 2;
  out.reserve(out.size() + units + units / 4);
  auto unit_at = [&](std::size_t k) -> std::uint32_t {
    const auto lo = static_cast<unsigned char>(bytes[2 * k + (little_endian ? 0 : 1)]);
    const auto hi = static_cast<unsigned char>(bytes[2 * k + (little_endian ? 1 : 0)]);
    return static_cast<std::uint32_t>(lo) | (static_cast<std::uint32_t>(hi) << 8);
  };
  for (std::size_t k = 0; k < units; ++k) {
    const std::uint32_t u = unit_at(k);
    if (u >= 0xD800 && u <= 0xDBFF && k + 1 < units) {
      const std::uint32_t v = unit_at(k + 1);
      if (v >= 0xDC00 && v <= 0xDFFF) {
        append_code_point(out, 0x10000 + ((u - 0xD800) << 10) + (v - 0xDC00));
        ++k;
        continue;
      }
    }
    append_code_point(out, (u >= 0xD800 && u <= 0xDFFF) ? 0xFFFD : u);
  }
  if (bytes.size() % 2 != 0) append_code_point(out, 0xFFFD);  // a dangling odd byte
}
}  // namespace

void append_cp1252_as_utf8(std::string_view bytes, std::string& out) {
  out.reserve(out.size() + bytes.size() + bytes.size() / 8);
  for (const char ch : bytes) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x80) {
      out.push_back(ch);
    } else if (c < 0xA0) {
      append_code_point(out, kCp1252High[c - 0x80]);
    } else {
      append_code_point(out, c);
    }
  }
}

TextEncoding decode_to_utf8(std::string_view bytes, std::string& storage, std::string_view& text) {
  storage.clear();
  if (bytes.size() >= 3 && bytes.substr(0, 3) == "\xEF\xBB\xBF") {
    const std::string_view body = bytes.substr(3);
    if (is_valid_utf8(body)) {
      text = body;
      return TextEncoding::kUtf8Bom;
    }
    append_cp1252_as_utf8(body, storage);  // a BOM followed by broken UTF-8: best effort
    text = storage;
    return TextEncoding::kUtf8Bom;
  }
  if (bytes.size() >= 2 && bytes.substr(0, 2) == "\xFF\xFE") {
    append_utf16_as_utf8(bytes.substr(2), true, storage);
    text = storage;
    return TextEncoding::kUtf16Le;
  }
  if (bytes.size() >= 2 && bytes.substr(0, 2) == "\xFE\xFF") {
    append_utf16_as_utf8(bytes.substr(2), false, storage);
    text = storage;
    return TextEncoding::kUtf16Be;
  }
  if (is_valid_utf8(bytes)) {
    text = bytes;
    return TextEncoding::kUtf8;
  }
  append_cp1252_as_utf8(bytes, storage);
  text = storage;
  return TextEncoding::kWindows1252;
}

std::size_t count_byte(std::string_view text, char byte) {
  const std::uint64_t pattern = kEveryByte * static_cast<unsigned char>(byte);
  std::size_t n = 0;
  std::size_t k = 0;
  for (; k + 8 <= text.size(); k += 8) {
    std::uint64_t word = 0;
    std::memcpy(&word, text.data() + k, 8);
    n += matching_bytes(word, pattern);
  }
  for (; k < text.size(); ++k) n += text[k] == byte ? 1 : 0;
  return n;
}

LineReader::LineReader(std::string_view text) : text_(text) {
  if (text_.find('\n') == std::string_view::npos && text_.find('\r') != std::string_view::npos) {
    terminator_ = '\r';
  }
}

bool LineReader::next(std::string_view& line) {
  if (pos_ >= text_.size()) return false;
  const char* begin = text_.data() + pos_;
  const std::size_t left = text_.size() - pos_;
  const void* hit = std::memchr(begin, terminator_, left);
  std::size_t length =
      hit == nullptr ? left : static_cast<std::size_t>(static_cast<const char*>(hit) - begin);
  pos_ += hit == nullptr ? length : length + 1;
  if (terminator_ == '\n' && length > 0 && begin[length - 1] == '\r') --length;
  line = std::string_view(begin, length);
  ++line_number_;
  return true;
}

bool FieldSplitter::next(std::string_view& field) {
  if (done_) return false;
  const std::size_t n = line_.size();
  std::size_t start = pos_;
  // Leading spaces before a quote are allowed ( "a", "b").
  std::size_t q = start;
  while (q < n && line_[q] == ' ' && separator_ != ' ') ++q;
  if (q < n && line_[q] == '"') {
    std::size_t k = q + 1;
    while (k < n) {
      if (line_[k] == '"') {
        if (k + 1 < n && line_[k + 1] == '"') {
          k += 2;
          continue;
        }
        break;
      }
      ++k;
    }
    field = line_.substr(q + 1, (k < n ? k : n) - (q + 1));
    const std::size_t sep = k < n ? line_.find(separator_, k) : std::string_view::npos;
    if (sep == std::string_view::npos) {
      done_ = true;
    } else {
      pos_ = sep + 1;
    }
    return true;
  }
  const void* hit = start < n ? std::memchr(line_.data() + start, separator_, n - start) : nullptr;
  if (hit == nullptr) {
    field = line_.substr(start);
    done_ = true;
  } else {
    const auto sep = static_cast<std::size_t>(static_cast<const char*>(hit) - line_.data());
    field = line_.substr(start, sep - start);
    pos_ = sep + 1;
  }
  return true;
}

std::string_view trim(std::string_view text) {
  std::size_t b = 0;
  std::size_t e = text.size();
  while (b < e && (text[b] == ' ' || text[b] == '\t')) ++b;
  while (e > b && (text[e - 1] == ' ' || text[e - 1] == '\t')) --e;
  return text.substr(b, e - b);
}

std::vector<std::string> split_fields(std::string_view line, char separator) {
  std::vector<std::string> out;
  FieldSplitter splitter(line, separator);
  std::string_view field;
  while (splitter.next(field)) {
    std::string value;
    value.reserve(field.size());
    for (std::size_t k = 0; k < field.size(); ++k) {
      value.push_back(field[k]);
      if (field[k] == '"' && k + 1 < field.size() && field[k + 1] == '"') ++k;
    }
    out.emplace_back(trim(value));
  }
  return out;
}

bool is_blank(std::string_view line, char separator) {
  return std::all_of(line.begin(), line.end(),
                     [separator](char c) { return c == ' ' || c == '\t' || c == separator; });
}

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

std::string printable(std::string_view field) {
  constexpr std::size_t kMax = 40;
  std::string out;
  for (const char c : field.substr(0, kMax)) {
    out.push_back(static_cast<unsigned char>(c) < 0x20 || c == 0x7F ? '?' : c);
  }
  if (field.size() > kMax) out += "...";
  return out;
}

namespace {
// Decides whether an out-of-range decimal literal was too large (overflow) or too small
// (underflow): compares the position of its first significant digit plus its exponent with 0.
bool literal_overflows(std::string_view text) {
  std::size_t k = 0;
  if (k < text.size() && (text[k] == '-' || text[k] == '+')) ++k;
  long magnitude = 0;  // decimal exponent of the first significant digit, plus one
  bool seen_digit = false;
  bool after_point = false;
  long zeros_after_point = 0;
  long integer_digits = 0;
  for (; k < text.size(); ++k) {
    const char c = text[k];
    if (c == '.') {
      after_point = true;
    } else if (c >= '0' && c <= '9') {
      if (!after_point) {
        if (c != '0' || seen_digit) {
          seen_digit = true;
          ++integer_digits;
        }
      } else if (!seen_digit) {
        if (c == '0') {
          ++zeros_after_point;
        } else {
          seen_digit = true;
        }
      }
    } else {
      break;
    }
  }
  magnitude = integer_digits > 0 ? integer_digits : -zeros_after_point;
  long exponent = 0;
  if (k < text.size() && (text[k] == 'e' || text[k] == 'E')) {
    ++k;
    bool negative = false;
    if (k < text.size() && (text[k] == '-' || text[k] == '+')) negative = text[k++] == '-';
    for (; k < text.size() && text[k] >= '0' && text[k] <= '9'; ++k) {
      exponent = std::min<long>(exponent * 10 + (text[k] - '0'), 1'000'000'000L);
    }
    if (negative) exponent = -exponent;
  }
  return magnitude + exponent > 0;
}

NumberStatus parse_plain(std::string_view text, double& out) {
  const char* first = text.data();
  const char* last = first + text.size();
  if (first < last && *first == '+') {
    ++first;
    if (first == last || *first == '-' || *first == '+') return NumberStatus::kNotANumber;
  }
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(first, last, value, std::chars_format::general);
  if (ec == std::errc::invalid_argument) return NumberStatus::kNotANumber;
  if (ptr != last) return NumberStatus::kNotANumber;
  if (ec == std::errc::result_out_of_range) {
    if (literal_overflows(std::string_view(first, static_cast<std::size_t>(last - first)))) {
      return NumberStatus::kOverflow;
    }
    out = *first == '-' ? -0.0 : 0.0;
    return NumberStatus::kOk;
  }
  if (!std::isfinite(value)) return NumberStatus::kNotFinite;
  out = value;
  return NumberStatus::kOk;
}
}  // namespace

NumberStatus parse_number(std::string_view field, bool decimal_comma, double& out) {
  // Spaces are rare in numeric fields; test the ends before calling trim().
  if (!field.empty() && (field.front() == ' ' || field.back() == ' ' || field.front() == '\t' ||
                         field.back() == '\t')) {
    field = trim(field);
  }
  if (field.empty()) return NumberStatus::kEmpty;
  const NumberStatus status = parse_plain(field, out);
  if (status != NumberStatus::kNotANumber || !decimal_comma) return status;
  // Decimal comma: copy into a stack buffer with ',' -> '.' (one comma, no point allowed).
  constexpr std::size_t kMaxLength = 64;
  if (field.size() > kMaxLength) return NumberStatus::kNotANumber;
  const std::size_t comma = field.find(',');
  if (comma == std::string_view::npos || field.find(',', comma + 1) != std::string_view::npos ||
      field.find('.') != std::string_view::npos) {
    return NumberStatus::kNotANumber;
  }
  std::array<char, kMaxLength> buffer{};
  std::memcpy(buffer.data(), field.data(), field.size());
  buffer[comma] = '.';
  return parse_plain(std::string_view(buffer.data(), field.size()), out);
}

std::string_view describe(NumberStatus status) {
  switch (status) {
    case NumberStatus::kOk:
      return "a number";
    case NumberStatus::kEmpty:
      return "an empty field; expected a number";
    case NumberStatus::kNotANumber:
      return "not a number; expected a decimal number";
    case NumberStatus::kNotFinite:
      return "not a finite number; expected a finite decimal number (samples must be finite)";
    case NumberStatus::kOverflow:
      return "out of the double range; expected a finite decimal number";
  }
  return "invalid";
}

void append_number(std::string& out, double value, int significant_digits) {
  std::array<char, 64> buffer{};
  const auto result =
      significant_digits >= 17
          ? std::to_chars(buffer.data(), buffer.data() + buffer.size(), value)
          : std::to_chars(buffer.data(), buffer.data() + buffer.size(), value,
                          std::chars_format::general, std::max(significant_digits, 1));
  out.append(buffer.data(), static_cast<std::size_t>(result.ptr - buffer.data()));
}

namespace {
/// Seconds per unit of a time column, or nullopt when the unit is not a time unit.
std::optional<double> time_unit_scale(std::string_view unit) {
  if (unit.empty() || unit == "s" || unit == "sec") return 1.0;
  if (unit == "ms") return 1e-3;
  if (unit == "us" || unit == "\u00b5s") return 1e-6;
  if (unit == "min") return 60.0;
  if (unit == "h") return 3600.0;
  return std::nullopt;
}

bool is_time_word(std::string_view name) {
  static constexpr std::string_view kWords[] = {
      "time",      "t",         "elapsed time", "elapsed_time",  "elapsed",
      "step time", "step_time", "run time",     "run_time",      "interval time",
      "zeit",      "timestamp", "time stamp",   "relative time", "relative_time"};
  return std::any_of(std::begin(kWords), std::end(kWords),
                     [&](std::string_view w) { return iequals(name, w); });
}
}  // namespace

std::optional<TimeColumnUnit> time_column_unit(std::string_view name, std::string_view unit) {
  if (is_time_word(name)) {
    if (const auto scale = time_unit_scale(unit)) return TimeColumnUnit{*scale, std::string(unit)};
    return std::nullopt;
  }
  const std::size_t at = name.rfind('_');
  if (at == std::string_view::npos || at == 0 || at + 1 >= name.size()) return std::nullopt;
  const std::string_view suffix = name.substr(at + 1);
  if (!is_time_word(name.substr(0, at)) || !time_unit_scale(suffix)) return std::nullopt;
  const std::string_view given = unit.empty() ? suffix : unit;
  if (const auto scale = time_unit_scale(given)) return TimeColumnUnit{*scale, std::string(given)};
  return std::nullopt;
}

std::string file_stem(std::string_view file_name) {
  std::string stem = std::filesystem::path(std::string(file_name)).stem().string();
  return stem.empty() ? std::string("data") : stem;
}

void make_unique_names(std::vector<std::string>& names) {
  std::unordered_map<std::string, int> seen;
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (names[k].empty()) names[k] = "column " + std::to_string(k + 1);
    seen.emplace(names[k], 0);
  }
  std::unordered_map<std::string, int> used;
  std::unordered_map<std::string, int> next_suffix;
  for (auto& name : names) {
    if (used[name]++ == 0) continue;
    int& n = next_suffix.try_emplace(name, 2).first->second;
    for (;; ++n) {
      std::string candidate = name + " (" + std::to_string(n) + ")";
      if (seen.find(candidate) == seen.end()) {
        seen.emplace(candidate, 0);
        used[candidate] = 1;
        name = std::move(candidate);
        break;
      }
    }
  }
}

}  // namespace shearrev::io::detail
