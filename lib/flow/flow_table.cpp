#include "flow/flow_table.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <regex>

#include "core/check.hpp"
#include "core/units.hpp"

namespace shearrev::flow {

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}
/// Degrees Celsius of a temperature sample written in `unit` (degC, C, K, or none = degC);
/// Error for any other unit.
Expected<double> celsius_offset(const std::string& unit) {
  if (unit.empty()) return 0.0;
  SHEARREV_ASSIGN_OR_RETURN(const UnitConversion conversion, parse_unit(unit));
  if (conversion.quantity == Quantity::kTemperatureCelsius) return conversion.offset;
  if (conversion.quantity == Quantity::kTemperatureKelvin) return -kZeroCelsiusInKelvin;
  return make_error(ErrorCode::kUnsupported, "unit '{}' measures {}; expected degC or K", unit,
                    quantity_name(conversion.quantity));
}

/// The channel named exactly (case-insensitive) like one of `words`, in the order of `words`;
/// else the first whose name contains one of them and none of `avoid`.
const Channel* find_by_words(const Block& b, std::initializer_list<const char*> words,
                             std::initializer_list<const char*> avoid = {}) {
  for (const char* w : words) {
    for (const auto& c : b.channels) {
      if (lower(c.name) == w) return &c;
    }
  }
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

/// A number followed by "C" or "°C" in a block name: "Frequency sweep (-40.0 °C)" -> -40,
/// "Viscosity Curve-75C" -> 75 (a '-' glued to a letter or digit is a separator, not a sign),
/// "LO80C" -> 80, "25,5 C" -> 25.5.
std::optional<double> temperature_in_name(const std::string& name) {
  static const std::regex re(R"((-?)([0-9]+(?:[.,][0-9]+)?)\s*(?:°|deg)?\s*C\b)");
  for (auto it = std::sregex_iterator(name.begin(), name.end(), re); it != std::sregex_iterator();
       ++it) {
    const std::smatch& m = *it;
    const auto at = static_cast<std::size_t>(m.position(0));
    // Digits glued to more digits before them were consumed by an earlier match attempt; a
    // match must start at a word start.
    if (m[1].length() == 0 && at > 0 && std::isdigit(static_cast<unsigned char>(name[at - 1]))) {
      continue;
    }
    std::string v = m[2];
    std::replace(v.begin(), v.end(), ',', '.');
    double t = std::stod(v);
    const bool sign_is_separator =
        m[1].length() > 0 && at > 0 && std::isalnum(static_cast<unsigned char>(name[at - 1]));
    if (m[1].length() > 0 && !sign_is_separator) t = -t;
    return t;
  }
  return std::nullopt;
}
}  // namespace

namespace {
/// Mean of the finite samples of a temperature channel [degC]; nullopt when there are none or
/// the unit is not a temperature unit.
std::optional<double> channel_mean_C(const Channel& temp) {
  const Expected<double> offset = celsius_offset(temp.unit);
  if (!offset) return std::nullopt;
  double sum = 0.0;
  std::size_t m = 0;
  for (double v : temp.samples) {
    if (std::isfinite(v)) {
      sum += v + *offset;
      ++m;
    }
  }
  if (m == 0) return std::nullopt;
  return sum / static_cast<double>(m);
}
}  // namespace

std::optional<double> block_temperature_C(const Dataset& dataset, const Block& b,
                                          std::vector<std::string>& warnings) {
  if (auto t = b.properties.get_number(kTemperatureOverrideProperty)) return t;
  if (const Channel* temp = find_by_words(b, {"temperature", "temp"}, {"1/"})) {
    if (auto t = channel_mean_C(*temp)) return t;
  }
  if (auto t = b.properties.get_number("temperature_C")) return t;
  if (auto t = b.properties.get_number("temperature")) return t;
  if (auto t = dataset.properties.get_number("temperature_C")) return t;
  if (auto t = temperature_in_name(b.name)) {
    warnings.push_back(fmt::format(
        "{}: block '{}': no temperature channel or metadata; temperature {} C taken from the "
        "block name",
        dataset.path, b.name, *t));
    return t;
  }
  return std::nullopt;
}

namespace {
Quantity quantity_of_kind(const std::string& kind) {
  if (kind == "stress") return Quantity::kStress;
  if (kind == "rate") return Quantity::kShearRate;
  if (kind == "viscosity") return Quantity::kViscosity;
  if (kind == "torque") return Quantity::kTorque;
  return Quantity::kNone;
}
}  // namespace

Expected<double> si_factor(const std::string& kind, const std::string& unit) {
  const Quantity wanted = quantity_of_kind(kind);
  SHEARREV_CHECK(wanted != Quantity::kNone, "si_factor: unknown channel kind");
  const Expected<UnitConversion> conversion = parse_unit(unit);
  if (!conversion) {
    return make_error(ErrorCode::kUnsupported, "{} of a {} channel", conversion.error().message,
                      kind);
  }
  if (conversion->quantity == Quantity::kNone) return 1.0;  // no unit: taken as SI
  if (conversion->quantity != wanted) {
    return make_error(ErrorCode::kUnsupported, "unit '{}' measures {}; expected a {} unit", unit,
                      quantity_name(conversion->quantity), quantity_name(wanted));
  }
  return conversion->factor;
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
    SHEARREV_ASSIGN_OR_RETURN(const Channel* visc,
                              pick(b, names.viscosity, {"viscosity"}, {"complex"}));
    if (!stress && rate && visc) {
      table.warnings.push_back(
          fmt::format("{}: block '{}': no stress channel; stress = '{}' x '{}'", dataset.path,
                      b.name, visc->name, rate->name));
    } else if (!stress || !rate) {
      table.warnings.push_back(fmt::format(
          "{}: block '{}' has no stress and shear-rate channels; skipped", dataset.path, b.name));
      continue;
    }
    any_with_columns = true;
    SHEARREV_ASSIGN_OR_RETURN(const Channel* torque, pick(b, names.torque, {"torque"}, {}));
    SHEARREV_ASSIGN_OR_RETURN(const Channel* temp,
                              pick(b, names.temperature, {"temperature", "temp"}, {"1/"}));
    auto factor = [&](const char* kind, const Channel* c) -> Expected<double> {
      auto f = si_factor(kind, c->unit);
      if (!f)
        return f.error().with_context(
            fmt::format("{}: block '{}': channel '{}'", dataset.path, b.name, c->name));
      return f;
    };
    double fs = 1.0, fv = 1.0, ft = 1.0;
    if (stress) {
      SHEARREV_ASSIGN_OR_RETURN(fs, factor("stress", stress));
    }
    SHEARREV_ASSIGN_OR_RETURN(const double fr, factor("rate", rate));
    if (visc) {
      SHEARREV_ASSIGN_OR_RETURN(fv, factor("viscosity", visc));
    }
    if (torque) {
      SHEARREV_ASSIGN_OR_RETURN(ft, factor("torque", torque));
    }
    const std::size_t n = rate->samples.size();
    if ((stress && stress->samples.size() != n) || (visc && visc->samples.size() != n) ||
        (torque && torque->samples.size() != n)) {
      return make_error(ErrorCode::kParse, "{}: block '{}': flow channels have different lengths",
                        dataset.path, b.name);
    }
    FlowCurve curve;
    curve.label = b.name.empty() ? dataset.path : b.name;
    curve.stress_channel = stress ? stress->name : std::string();
    curve.shear_rate_channel = rate->name;
    curve.viscosity_channel = visc ? visc->name : std::string();
    for (std::size_t i = 0; i < n; ++i) {
      FlowPoint p;
      p.shear_rate_1_per_s = rate->samples[i] * fr;
      p.stress_Pa = stress ? stress->samples[i] * fs : visc->samples[i] * fv * p.shear_rate_1_per_s;
      p.viscosity_Pa_s = visc ? visc->samples[i] * fv : p.stress_Pa / p.shear_rate_1_per_s;
      if (torque) p.torque_N_m = torque->samples[i] * ft;
      curve.points.push_back(p);
    }
    std::optional<double> t;
    if (temp && temp->samples.size() == n && n > 0) {
      const Expected<double> offset = celsius_offset(temp->unit);
      if (!offset) {
        return offset.error().with_context(fmt::format("{}: block '{}': temperature channel '{}'",
                                                       dataset.path, b.name, temp->name));
      }
      for (std::size_t i = 0; i < n; ++i) {
        if (std::isfinite(temp->samples[i])) {
          curve.points[i].temperature_C = temp->samples[i] + *offset;
        }
      }
    }
    if (auto given = b.properties.get_number(kTemperatureOverrideProperty)) {
      t = given;
    } else {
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
      table.warnings.push_back(fmt::format(
          "{}: block '{}' has no temperature (no temperature channel, no 'temperature_C' "
          "metadata, no number followed by C in its name); skipped",
          dataset.path, b.name));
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
