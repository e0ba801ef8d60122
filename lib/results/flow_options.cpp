#include "results/flow_options.hpp"

#include <fmt/format.h>

#include <limits>
#include <string_view>
#include <type_traits>

#include "core/dataset.hpp"  // printable_name

namespace shearrev::results {
namespace {

using nlohmann::json;

template <class T>
json value_json(const T& v) {
  if constexpr (IsOptional<T>::value) {
    return v ? json(*v) : json(nullptr);
  } else {
    return json(v);
  }
}

template <class Options>
json write(const Options& o) {
  json j = json::object();
  Options::visit(o, [&j](std::string_view key, const auto& field) {
    j[std::string(key)] = value_json(field);
  });
  return j;
}

// One value into `out`; "" when it fits, else what was expected.
template <class T>
std::string read_value(const json& v, T& out) {
  if constexpr (IsOptional<T>::value) {
    if (v.is_null()) {
      out.reset();
      return "";
    }
    typename T::value_type inner{};
    std::string why = read_value(v, inner);
    if (why.empty()) out = std::move(inner);
    return why.empty() ? why : why + " or null";
  } else if constexpr (std::is_same_v<T, json>) {
    out = v;
    return "";
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!v.is_boolean()) return "true or false";
    out = v.get<bool>();
    return "";
  } else if constexpr (std::is_same_v<T, double>) {
    if (v.is_null()) {
      out = std::numeric_limits<double>::quiet_NaN();  // how a non-finite value is written
      return "";
    }
    if (!v.is_number()) return "a number";
    out = v.get<double>();
    return "";
  } else if constexpr (std::is_integral_v<T>) {
    if (!v.is_number_unsigned() || v.get<std::uint64_t>() > std::numeric_limits<T>::max()) {
      return "a whole number >= 0 that fits";
    }
    out = static_cast<T>(v.get<std::uint64_t>());
    return "";
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string()) return "a string";
    out = v.get<std::string>();
    return "";
  } else {
    static_assert(std::is_same_v<T, std::vector<double>> ||
                  std::is_same_v<T, std::vector<std::string>>);
    if (!v.is_array()) return "an array";
    T values;
    for (const json& e : v) {
      typename T::value_type x{};
      if (!read_value(e, x).empty()) {
        return std::is_same_v<T, std::vector<double>> ? "an array of numbers"
                                                      : "an array of strings";
      }
      values.push_back(std::move(x));
    }
    out = std::move(values);
    return "";
  }
}

}  // namespace

json file_reference_json(const std::string& path, const std::string& sha256) {
  return {{"path", path}, {"sha256", sha256}};
}

json options_json(const Eta0RunOptions& o) { return write(o); }
json options_json(const MasterCurveRunOptions& o) { return write(o); }
json options_json(const OnsetRunOptions& o) { return write(o); }

template <class Options>
Expected<Options> read_options(const json& j, const std::string& where) {
  if (!j.is_object()) {
    return make_error(ErrorCode::kParse, "{}: provenance.options is {}; expected an object", where,
                      j.type_name());
  }
  Options o;
  std::string error;
  Options::visit(o, [&](std::string_view key, auto& field) {
    if (!error.empty()) return;
    const auto it = j.find(std::string(key));
    if (it == j.end()) return;
    const std::string expected = read_value(*it, field);
    if (!expected.empty()) {
      error = fmt::format("{}: provenance.options.{}: {}; expected {}", where, key,
                          printable_name(it->dump().substr(0, 60)), expected);
    }
  });
  if (!error.empty()) return make_error(ErrorCode::kParse, "{}", error);
  return o;
}

template Expected<Eta0RunOptions> read_options<Eta0RunOptions>(const json&, const std::string&);
template Expected<MasterCurveRunOptions> read_options<MasterCurveRunOptions>(const json&,
                                                                             const std::string&);
template Expected<OnsetRunOptions> read_options<OnsetRunOptions>(const json&, const std::string&);

}  // namespace shearrev::results
