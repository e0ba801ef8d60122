#pragma once
/// Units as labs write them, and their conversion to SI.
///
/// One table (units.cpp) maps every accepted spelling to its SI unit, a factor and an offset:
/// value_SI = factor * value + offset. Spellings are matched after normalisation: surrounding
/// brackets "[Pa]" / "(Pa)" and spaces removed, the product separators '·' (U+00B7), '.', '*',
/// ' ' and a '-' between two letters dropped ("mPa·s" = "mPa.s" = "mPa s" = "mPa-s" = "mPas"),
/// the micro signs 'µ' (U+00B5), 'μ'
/// (U+03BC) and 'u' made equal, '°' (U+00B0) read as "deg". Matching is case-sensitive first
/// ("mPa" is millipascal, "MPa" megapascal); a spelling found in no case is then looked up
/// case-insensitively among the spellings whose lower-case forms are unambiguous ("pa.s" works,
/// "mpa" does not).
///
/// Conventions (issue 4 section 1): temperatures in degrees Celsius stay in degC (factor 1,
/// si_unit "degC"), kelvin stays K; models convert to kelvin inside. "%" becomes a fraction
/// (si_unit "1", factor 0.01). Gram-force centimetre "g·cm" / "gf·cm" is 9.80665e-5 N m (the
/// standard gravity of CGPM 1901). Volts are deliberately absent: raw DAQ channels keep their
/// unit and calibration converts them.
#include <string>
#include <string_view>

#include "core/dataset.hpp"
#include "core/status.hpp"

namespace shearrev {

/// The physical quantity a unit measures; lets consumers check a channel's unit fits its role.
enum class Quantity {
  kNone,                ///< no unit given ("")
  kDimensionless,       ///< "1", "%", "-"
  kTime,                ///< s
  kLength,              ///< m
  kAngle,               ///< rad
  kShearRate,           ///< 1/s
  kAngularFrequency,    ///< rad/s
  kFrequency,           ///< Hz (kept apart from rad/s: the factor 2 pi is not a unit choice)
  kStress,              ///< Pa (also moduli)
  kViscosity,           ///< Pa s
  kTorque,              ///< N m
  kForce,               ///< N
  kTemperatureCelsius,  ///< degC
  kTemperatureKelvin,   ///< K
  kCompliance,          ///< 1/Pa
  kInverseAngle,        ///< 1/rad (strain constants)
};

/// "stress", "viscosity", ... for messages.
[[nodiscard]] std::string_view quantity_name(Quantity quantity);

struct UnitConversion {
  std::string si_unit;  ///< SI spelling: "Pa", "Pa s", "N m", "1/s", "rad/s", "degC", "1", ...
  double factor = 1.0;  ///< value_SI = factor * value + offset
  double offset = 0.0;  ///< additive part (0 for every unit in the table today)
  Quantity quantity = Quantity::kNone;

  [[nodiscard]] double to_si(double value) const { return factor * value + offset; }
};

/// The SI conversion of `unit` as written. Error kUnsupported "unknown unit 'X'" when the
/// spelling is not in the table.
[[nodiscard]] Expected<UnitConversion> parse_unit(std::string_view unit);

/// Converts `channel` to SI in place when its unit parses and is not already spelled as SI:
/// samples scaled, `unit` = SI unit, `properties["original_unit"]` = the unit as written.
/// A unit that does not parse (e.g. "V", "0xB4453") or an empty unit leaves the channel
/// untouched. Returns true when the channel was changed.
bool convert_channel_to_si(Channel& channel);

}  // namespace shearrev
