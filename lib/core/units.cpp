#include "core/units.hpp"

#include <array>
#include <cctype>
#include <cmath>
#include <numbers>
#include <string>
#include <unordered_map>

namespace shearrev {
namespace {

struct UnitEntry {
  std::string_view spelling;  ///< normalised spelling (see normalise())
  std::string_view si_unit;
  double factor;
  Quantity quantity;
};

/// Standard gravity [m/s^2] (3rd CGPM, 1901): 1 gf cm = 9.80665e-3 N * 1e-2 m.
constexpr double kGramForceCentimetre = 9.80665e-5;

// The one table. Spellings are normalised (no brackets, spaces, '.', '*' or middle dots;
// micro = 'u'; degree sign = "deg").
constexpr std::array kUnits = {
    // dimensionless
    UnitEntry{"1", "1", 1.0, Quantity::kDimensionless},
    UnitEntry{"%", "1", 0.01, Quantity::kDimensionless},
    // time
    UnitEntry{"s", "s", 1.0, Quantity::kTime},
    UnitEntry{"sec", "s", 1.0, Quantity::kTime},
    UnitEntry{"ms", "s", 1e-3, Quantity::kTime},
    UnitEntry{"us", "s", 1e-6, Quantity::kTime},
    UnitEntry{"min", "s", 60.0, Quantity::kTime},
    UnitEntry{"h", "s", 3600.0, Quantity::kTime},
    // length
    UnitEntry{"m", "m", 1.0, Quantity::kLength},
    UnitEntry{"cm", "m", 1e-2, Quantity::kLength},
    UnitEntry{"mm", "m", 1e-3, Quantity::kLength},
    UnitEntry{"um", "m", 1e-6, Quantity::kLength},
    UnitEntry{"nm", "m", 1e-9, Quantity::kLength},
    // angle
    UnitEntry{"rad", "rad", 1.0, Quantity::kAngle},
    UnitEntry{"mrad", "rad", 1e-3, Quantity::kAngle},
    UnitEntry{"urad", "rad", 1e-6, Quantity::kAngle},
    UnitEntry{"deg", "rad", std::numbers::pi / 180.0, Quantity::kAngle},
    // shear rate
    UnitEntry{"1/s", "1/s", 1.0, Quantity::kShearRate},
    UnitEntry{"/s", "1/s", 1.0, Quantity::kShearRate},
    UnitEntry{"s-1", "1/s", 1.0, Quantity::kShearRate},
    UnitEntry{"s^-1", "1/s", 1.0, Quantity::kShearRate},
    UnitEntry{"1/sec", "1/s", 1.0, Quantity::kShearRate},
    // frequencies
    UnitEntry{"rad/s", "rad/s", 1.0, Quantity::kAngularFrequency},
    UnitEntry{"Hz", "Hz", 1.0, Quantity::kFrequency},
    // stress and moduli
    UnitEntry{"Pa", "Pa", 1.0, Quantity::kStress},
    UnitEntry{"mPa", "Pa", 1e-3, Quantity::kStress},
    UnitEntry{"kPa", "Pa", 1e3, Quantity::kStress},
    UnitEntry{"MPa", "Pa", 1e6, Quantity::kStress},
    UnitEntry{"GPa", "Pa", 1e9, Quantity::kStress},
    UnitEntry{"dyn/cm2", "Pa", 0.1, Quantity::kStress},
    UnitEntry{"dyn/cm^2", "Pa", 0.1, Quantity::kStress},
    // viscosity
    UnitEntry{"Pas", "Pa s", 1.0, Quantity::kViscosity},
    UnitEntry{"mPas", "Pa s", 1e-3, Quantity::kViscosity},
    UnitEntry{"kPas", "Pa s", 1e3, Quantity::kViscosity},
    UnitEntry{"cP", "Pa s", 1e-3, Quantity::kViscosity},
    UnitEntry{"P", "Pa s", 0.1, Quantity::kViscosity},
    // torque
    UnitEntry{"Nm", "N m", 1.0, Quantity::kTorque},
    UnitEntry{"mNm", "N m", 1e-3, Quantity::kTorque},
    UnitEntry{"uNm", "N m", 1e-6, Quantity::kTorque},
    UnitEntry{"nNm", "N m", 1e-9, Quantity::kTorque},
    UnitEntry{"gcm", "N m", kGramForceCentimetre, Quantity::kTorque},
    UnitEntry{"gfcm", "N m", kGramForceCentimetre, Quantity::kTorque},
    // force
    UnitEntry{"N", "N", 1.0, Quantity::kForce},
    UnitEntry{"mN", "N", 1e-3, Quantity::kForce},
    // temperature
    UnitEntry{"degC", "degC", 1.0, Quantity::kTemperatureCelsius},
    UnitEntry{"C", "degC", 1.0, Quantity::kTemperatureCelsius},
    UnitEntry{"K", "K", 1.0, Quantity::kTemperatureKelvin},
    // compliance, strain constants
    UnitEntry{"1/Pa", "1/Pa", 1.0, Quantity::kCompliance},
    UnitEntry{"1/kPa", "1/Pa", 1e-3, Quantity::kCompliance},
    UnitEntry{"1/MPa", "1/Pa", 1e-6, Quantity::kCompliance},
    UnitEntry{"1/rad", "1/rad", 1.0, Quantity::kInverseAngle},
};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

/// Drops brackets, spaces and product separators; unifies micro signs and the degree sign.
std::string normalise(std::string_view unit) {
  unit = trim(unit);
  while (unit.size() >= 2 && ((unit.front() == '[' && unit.back() == ']') ||
                              (unit.front() == '(' && unit.back() == ')'))) {
    unit = trim(unit.substr(1, unit.size() - 2));
  }
  std::string out;
  out.reserve(unit.size());
  for (std::size_t i = 0; i < unit.size(); ++i) {
    const auto c = static_cast<unsigned char>(unit[i]);
    const auto next = i + 1 < unit.size() ? static_cast<unsigned char>(unit[i + 1]) : 0u;
    const auto next2 = i + 2 < unit.size() ? static_cast<unsigned char>(unit[i + 2]) : 0u;
    if (c == ' ' || c == '\t' || c == '.' || c == '*') continue;
    // A hyphen between two letters is a product separator too (TA and RepTate write "Pa-s",
    // "N-m"); "s-1" and a lone "-" are left alone.
    if (c == '-' && i > 0 && std::isalpha(static_cast<unsigned char>(unit[i - 1])) &&
        std::isalpha(static_cast<unsigned char>(next))) {
      continue;
    }
    if (c == 0xC2 && next == 0xB7) {  // U+00B7 middle dot
      ++i;
      continue;
    }
    if (c == 0xE2 && next == 0x8B && next2 == 0x85) {  // U+22C5 dot operator
      i += 2;
      continue;
    }
    if ((c == 0xC2 && next == 0xB5) || (c == 0xCE && next == 0xBC)) {  // micro sign, Greek mu
      out += 'u';
      ++i;
      continue;
    }
    if (c == 0xC2 && (next == 0xB0 || next == 0xBA)) {  // degree sign (and the look-alike º)
      out += "deg";
      ++i;
      continue;
    }
    if (c == 0xE2 && next == 0x81 && next2 == 0xBB) {  // U+207B superscript minus
      out += '-';
      i += 2;
      continue;
    }
    if (c == 0xC2 && next == 0xB9) {  // superscript one
      out += '1';
      ++i;
      continue;
    }
    if (c == 0xC2 && next == 0xB2) {  // superscript two
      out += '2';
      ++i;
      continue;
    }
    out += static_cast<char>(c);
  }
  return out;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

struct Lookup {
  std::unordered_map<std::string, const UnitEntry*> exact;
  /// Lower-case spellings that map to exactly one conversion (nullptr = ambiguous).
  std::unordered_map<std::string, const UnitEntry*> folded;
};

const Lookup& lookup() {
  static const Lookup table = [] {
    Lookup t;
    for (const UnitEntry& e : kUnits) t.exact.emplace(std::string(e.spelling), &e);
    for (const UnitEntry& e : kUnits) {
      const std::string key = lower(e.spelling);
      auto [it, inserted] = t.folded.emplace(key, &e);
      if (!inserted && it->second != nullptr &&
          (it->second->factor != e.factor || it->second->si_unit != e.si_unit)) {
        it->second = nullptr;  // "mpa": millipascal or megapascal
      }
    }
    return t;
  }();
  return table;
}

/// The unit as it may appear in a one-line message: control bytes replaced, at most 40 bytes.
std::string printable(std::string_view unit) {
  std::string out;
  for (const char c : unit.substr(0, 40)) {
    out += static_cast<unsigned char>(c) < 0x20 ? '?' : c;
  }
  if (unit.size() > 40) out += "...";
  return out;
}

}  // namespace

std::string_view quantity_name(Quantity quantity) {
  switch (quantity) {
    case Quantity::kNone:
      return "no unit";
    case Quantity::kDimensionless:
      return "dimensionless";
    case Quantity::kTime:
      return "time";
    case Quantity::kLength:
      return "length";
    case Quantity::kAngle:
      return "angle";
    case Quantity::kShearRate:
      return "shear rate";
    case Quantity::kAngularFrequency:
      return "angular frequency";
    case Quantity::kFrequency:
      return "frequency";
    case Quantity::kStress:
      return "stress";
    case Quantity::kViscosity:
      return "viscosity";
    case Quantity::kTorque:
      return "torque";
    case Quantity::kForce:
      return "force";
    case Quantity::kTemperatureCelsius:
      return "temperature (degC)";
    case Quantity::kTemperatureKelvin:
      return "temperature (K)";
    case Quantity::kCompliance:
      return "compliance";
    case Quantity::kInverseAngle:
      return "inverse angle";
  }
  return "unknown";
}

Expected<UnitConversion> parse_unit(std::string_view unit) {
  const std::string key = normalise(unit);
  if (key.empty()) return UnitConversion{.si_unit = "", .quantity = Quantity::kNone};
  const Lookup& t = lookup();
  const UnitEntry* entry = nullptr;
  if (auto it = t.exact.find(key); it != t.exact.end()) {
    entry = it->second;
  } else if (auto f = t.folded.find(lower(key)); f != t.folded.end()) {
    entry = f->second;  // nullptr when ambiguous
  }
  if (entry == nullptr) {
    return make_error(ErrorCode::kUnsupported,
                      "unknown unit '{}'; expected a unit such as Pa, mPa s, N m, g cm, 1/s, "
                      "rad/s, degC, %",
                      printable(unit));
  }
  return UnitConversion{.si_unit = std::string(entry->si_unit),
                        .factor = entry->factor,
                        .offset = 0.0,
                        .quantity = entry->quantity};
}

bool convert_channel_to_si(Channel& channel) {
  if (trim(channel.unit).empty()) return false;
  const Expected<UnitConversion> conversion = parse_unit(channel.unit);
  if (!conversion || conversion->si_unit == channel.unit) return false;
  if (conversion->factor != 1.0 || conversion->offset != 0.0) {
    for (double& v : channel.samples) v = conversion->to_si(v);
  }
  channel.properties.set("original_unit", channel.unit);
  channel.unit = conversion->si_unit;
  return true;
}

}  // namespace shearrev
