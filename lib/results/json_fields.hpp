#pragma once
/// Internal to lib/results: a struct's JSON keys as one list `keys(s, f)` of `f(path, field)`
/// calls (dotted paths into nested objects) drives both the writer and the reader, so the two
/// cannot drift. Numbers go through json_number (null when not finite) and read back null as
/// NaN; a missing key keeps the field's default (files of earlier versions lack newer keys); a
/// present key of the wrong type is a one-line error naming `where` and the path. Whole-number
/// fields are counts (>= 0, and must fit the field).
#include <fmt/format.h>

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "core/dataset.hpp"
#include "core/status.hpp"
#include "results/format.hpp"

namespace shearrev::results::detail {

using nlohmann::json;

// The writer: each field at its dotted path, numbers through json_number.
struct Writer {
  json& root;
  template <class T>
  void operator()(std::string_view path, const T& value) const {
    json* at = &root;
    std::size_t start = 0;
    for (std::size_t dot = path.find('.'); dot != std::string_view::npos;
         start = dot + 1, dot = path.find('.', start)) {
      at = &(*at)[std::string(path.substr(start, dot - start))];
    }
    json& slot = (*at)[std::string(path.substr(start))];
    if constexpr (std::is_same_v<T, double>) {
      slot = json_number(value);
    } else {
      slot = value;
    }
  }
};

// The reader: a missing key keeps the field's default (files of earlier v1 versions lack the
// newer keys); a present key of the wrong type is the first error.
struct Reader {
  const json& root;
  std::string where;  // "file: object"
  std::string error;
  template <class T>
  void operator()(std::string_view path, T& value) {
    if (!error.empty()) return;
    const json* at = &root;
    std::size_t start = 0;
    while (true) {
      const std::size_t dot = path.find('.', start);
      const std::string key(path.substr(start, dot == std::string_view::npos ? dot : dot - start));
      if (!at->is_object()) return;
      const auto it = at->find(key);
      if (it == at->end()) return;
      at = &*it;
      if (dot == std::string_view::npos) break;
      start = dot + 1;
    }
    const json& v = *at;
    const auto wrong = [&](const char* expected) {
      error = fmt::format("{}.{}: {}; expected {}", where, path,
                          printable_name(v.dump().substr(0, 60)), expected);
    };
    if constexpr (std::is_same_v<T, double>) {
      if (v.is_null()) {
        value = std::numeric_limits<double>::quiet_NaN();
      } else if (v.is_number()) {
        value = v.get<double>();
      } else {
        wrong("a number or null");
      }
    } else if constexpr (std::is_same_v<T, bool>) {
      if (v.is_boolean()) {
        value = v.get<bool>();
      } else {
        wrong("true or false");
      }
    } else if constexpr (std::is_integral_v<T>) {
      // Every whole-number field here is a count.
      const bool count =
          v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0);
      if (count && v.get<std::uint64_t>() <= std::numeric_limits<T>::max()) {
        value = static_cast<T>(v.get<std::uint64_t>());
      } else {
        wrong("a whole number >= 0 that fits");
      }
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (v.is_string()) {
        value = v.get<std::string>();
      } else {
        wrong("a string");
      }
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      value.clear();
      if (!v.is_array()) {
        wrong("an array of strings");
        return;
      }
      for (const json& e : v) {
        if (!e.is_string()) {
          wrong("an array of strings");
          return;
        }
        value.push_back(e.get<std::string>());
      }
    } else {
      static_assert(std::is_same_v<T, json>);
      value = v;
    }
  }
};

template <class S, class Keys>
inline json write_object(const S& s, Keys keys) {
  json j = json::object();
  keys(s, Writer{j});
  return j;
}

template <class S, class Keys>
inline Status read_object(const json& j, const std::string& where, S& s, Keys keys) {
  if (!j.is_object()) {
    return make_error(ErrorCode::kParse, "{}: {}; expected an object", where,
                      printable_name(j.dump().substr(0, 60)));
  }
  Reader r{j, where, {}};
  keys(s, r);
  if (!r.error.empty()) return make_error(ErrorCode::kParse, "{}", r.error);
  return Status::ok();
}

}  // namespace shearrev::results::detail
