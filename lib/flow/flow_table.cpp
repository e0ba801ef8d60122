#include "flow/flow_table.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <regex>

namespace shearrev::flow {

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}
/// Unit text normalised: lower case, no spaces, dots, middle dots or brackets; micro as "u".
std::string norm_unit(const std::string& unit) {
  std::string u;
  for (std::size_t i = 0; i < unit.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(unit[i]);
    if (c == 0xC2 && i + 1 < unit.size() &&
        (static_cast<unsigned char>(unit[i + 1]) == 0xB5 ||
         static_cast<unsigned char>(unit[i + 1]) == 0xB7 ||
         static_cast<unsigned char>(unit[i + 1]) == 0xB0)) {
      const unsigned char d = static_cast<unsigned char>(unit[i + 1]);
      if (d == 0xB5) u += 'u';  // micro sign
      if (d == 0xB0) u += "deg";
      ++i;
      continue;
    }
    if (c == 0xCE && i + 1 < unit.size() && static_cast<unsigned char>(unit[i + 1]) == 0xBC) {
      u += 'u';  // Greek mu
      ++i;
      continue;
    }
    if (c == ' ' || c == '.' || c == '*' || c == '[' || c == ']' || c == '(' || c == ')') continue;
    u += static_cast<char>(std::tolower(c));
  }
  return u;
}

const Channel* find_by_words(const Block& b, std::initializer_list<const char*> words,
                             std::initializer_list<const char*> avoid = {}) {
  for (const char* w : words) {
    for (const auto& c : b.channels) {
      const std::string n = lower(c.name);
      if (n.find(w) == std::string::npos) continue;
      bool bad = false;
      for (const char* a : avoid) bad = bad || n.find(a) != std::string::npos;
      if (!bad) return &c;
    }
  }
  return nullptr;
}

std::optional<double> temperature_in_name(const std::string& name) {
  static const std::regex re(R"((-?[0-9]+(?:[.,][0-9]+)?)\s*(?:°|deg)?\s*C\b)");
  std::smatch m;
  if (!std::regex_search(name, m, re)) return std::nullopt;
  std::string v = m[1];
  std::replace(v.begin(), v.end(), ',', '.');
  return std::stod(v);
}
}  // namespace

std::optional<double> block_temperature_C(const Dataset& dataset, const Block& b,
                                          std::vector<std::string>& warnings) {
  const Channel* temp = find_by_words(b, {"temperature", "temp"});
  if (temp && !temp->samples.empty()) {
    const double offset = norm_unit(temp->unit) == "k" ? -kZeroCelsiusInKelvin : 0.0;
    double sum = 0.0;
    std::size_t m = 0;
    for (double v : temp->samples) {
      if (std::isfinite(v)) {
        sum += v + offset;
        ++m;
      }
    }
    if (m > 0) return sum / static_cast<double>(m);
  }
  if (auto t = b.properties.get_number("temperature_C")) return t;
  if (auto t = b.properties.get_number("temperature")) return t;
  if (auto t = temperature_in_name(b.name)) {
    warnings.push_back(fmt::format("{}: block '{}': temperature {} C taken from the block name",
                                   dataset.path, b.name, *t));
    return t;
  }
  return dataset.properties.get_number("temperature_C");
}

Expected<double> si_factor(const std::string& kind, const std::string& unit) {
  const std::string u = norm_unit(unit);
  if (kind == "stress") {
    if (u.empty() || u == "pa") return 1.0;
    if (u == "kpa") return 1e3;
    if (u == "mpa") return 1e-3;  // rheometer exports never mean megapascal here
  } else if (kind == "rate") {
    if (u.empty() || u == "1/s" || u == "s-1" || u == "s^-1" || u == "/s" || u == "1/sec")
      return 1.0;
  } else if (kind == "viscosity") {
    if (u.empty() || u == "pas" || u == "pa-s" || u == "pa·s") return 1.0;
    if (u == "mpas" || u == "mpa-s" || u == "cp") return 1e-3;
    if (u == "p") return 0.1;
  } else if (kind == "torque") {
    if (u.empty() || u == "nm" || u == "n-m") return 1.0;
    if (u == "mnm" || u == "mn-m") return 1e-3;
    if (u == "unm" || u == "un-m") return 1e-6;
    if (u == "gcm" || u == "g-cm") return 9.80665e-5;
  }
  return make_error(ErrorCode::kUnsupported,
                    "unit '{}' of a {} channel is not known (expected SI or a "
                    "common rheometer unit)",
                    unit, kind);
}

Expected<FlowTable> flow_curves_from_dataset(const Dataset& dataset,
                                             const FlowChannelNames& names) {
  FlowTable table;
  auto pick = [&](const Block& b, const std::string& given,
                  std::initializer_list<const char*> words,
                  std::initializer_list<const char*> avoid) -> Expected<const Channel*> {
    if (!given.empty()) {
      const Channel* c = b.find_channel(given);
      if (!c) {
        return make_error(ErrorCode::kNotFound,
                          "{}: block '{}': channel '{}' not found; the block has: {}", dataset.path,
                          b.name, given, b.channel_list());
      }
      return c;
    }
    return find_by_words(b, words, avoid);
  };
  bool any_with_columns = false;
  for (const auto& b : dataset.blocks) {
    SHEARREV_ASSIGN_OR_RETURN(const Channel* stress,
                              pick(b, names.stress, {"shear stress", "stress"}, {"rate"}));
    SHEARREV_ASSIGN_OR_RETURN(const Channel* rate,
                              pick(b, names.shear_rate, {"shear rate", "rate"}, {}));
    if (!stress || !rate) {
      table.warnings.push_back(fmt::format(
          "{}: block '{}' has no stress and shear-rate channels; skipped", dataset.path, b.name));
      continue;
    }
    any_with_columns = true;
    SHEARREV_ASSIGN_OR_RETURN(const Channel* visc,
                              pick(b, names.viscosity, {"viscosity"}, {"complex"}));
    SHEARREV_ASSIGN_OR_RETURN(const Channel* torque, pick(b, names.torque, {"torque"}, {}));
    SHEARREV_ASSIGN_OR_RETURN(const Channel* temp,
                              pick(b, names.temperature, {"temperature", "temp"}, {}));
    auto factor = [&](const char* kind, const Channel* c) -> Expected<double> {
      auto f = si_factor(kind, c->unit);
      if (!f)
        return f.error().with_context(
            fmt::format("{}: block '{}': channel '{}'", dataset.path, b.name, c->name));
      return f;
    };
    SHEARREV_ASSIGN_OR_RETURN(const double fs, factor("stress", stress));
    SHEARREV_ASSIGN_OR_RETURN(const double fr, factor("rate", rate));
    double fv = 1.0, ft = 1.0;
    if (visc) {
      SHEARREV_ASSIGN_OR_RETURN(fv, factor("viscosity", visc));
    }
    if (torque) {
      SHEARREV_ASSIGN_OR_RETURN(ft, factor("torque", torque));
    }
    const std::size_t n = stress->samples.size();
    if (rate->samples.size() != n || (visc && visc->samples.size() != n) ||
        (torque && torque->samples.size() != n)) {
      return make_error(ErrorCode::kParse, "{}: block '{}': flow channels have different lengths",
                        dataset.path, b.name);
    }
    FlowCurve curve;
    curve.label = b.name.empty() ? dataset.path : b.name;
    for (std::size_t i = 0; i < n; ++i) {
      FlowPoint p;
      p.stress_Pa = stress->samples[i] * fs;
      p.shear_rate_1_per_s = rate->samples[i] * fr;
      p.viscosity_Pa_s = visc ? visc->samples[i] * fv : p.stress_Pa / p.shear_rate_1_per_s;
      if (torque) p.torque_N_m = torque->samples[i] * ft;
      curve.points.push_back(p);
    }
    std::optional<double> t;
    if (temp && temp->samples.size() == n && n > 0) {
      const double offset = norm_unit(temp->unit) == "k" ? -kZeroCelsiusInKelvin : 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        if (std::isfinite(temp->samples[i]))
          curve.points[i].temperature_C = temp->samples[i] + offset;
      }
    }
    {
      double sum = 0.0;
      std::size_t m = 0;
      for (const auto& p : curve.points) {
        if (std::isfinite(p.temperature_C)) {
          sum += p.temperature_C;
          ++m;
        }
      }
      t = m > 0 ? std::optional<double>(sum / static_cast<double>(m))
                : block_temperature_C(dataset, b, table.warnings);
    }
    if (!t && names.require_temperature) {
      table.warnings.push_back(
          fmt::format("{}: block '{}' has no temperature; skipped", dataset.path, b.name));
      continue;
    }
    curve.temperature_C = t ? *t : kNaN;
    table.curves.push_back(std::move(curve));
  }
  if (!any_with_columns) {
    return make_error(ErrorCode::kNotFound,
                      "{}: no block has stress and shear-rate channels (first block has: {})",
                      dataset.path,
                      dataset.blocks.empty() ? "" : dataset.blocks.front().channel_list());
  }
  if (table.curves.empty()) {
    return make_error(ErrorCode::kNotFound,
                      "{}: no state with a temperature (give one in the metadata, "
                      "e.g. '# temperature_C: 25')",
                      dataset.path);
  }
  return table;
}

}  // namespace shearrev::flow
