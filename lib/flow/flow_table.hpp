#pragma once
/// Flow curves from the Dataset model (any file lib/io reads): one FlowCurve per block, channels
/// found by name (case-insensitive: "shear stress"/"stress", "shear rate"/"rate", "viscosity",
/// "torque", "temperature") or named explicitly, units converted to SI.
///
/// Channels are found by exact (case-insensitive) name first, then by a name containing the
/// word. Units are interpreted with core/units.hpp: channels the readers already converted to
/// SI get factor 1, channels still in a raw unit ("mPa·s", "g.cm") are converted here.
///
/// A state's temperature (issue 4 section 1): the block property `temperature_override_C` when
/// set (the flow commands' --temperatures / --block-temperature put it there: the user's word
/// beats the file's), else the mean of its temperature channel (degC or K), else the metadata
/// (block property `temperature_C` or `temperature`, then the dataset property
/// `temperature_C`), else a number followed by "C" or "°C" in the block name, with a warning
/// ("Curve-75C" is 75: a '-' glued to a word is a separator; "(-40.0 °C)" is -40); blocks
/// without one are skipped with a warning naming them (an Error only when none remain and a
/// temperature is required).
///
/// A block with a viscosity and a shear rate but no stress channel (digitised eta(gammadot)
/// curves) gets stress = viscosity x rate, with a warning.
#include <optional>
#include <string>
#include <vector>

#include "core/dataset.hpp"
#include "core/status.hpp"
#include "flow/flow_curve.hpp"

namespace shearrev::flow {

struct FlowChannelNames {
  std::string stress;  ///< "" = find by name
  std::string shear_rate;
  std::string viscosity;    ///< optional channel; "" = find, else sigma/gammadot
  std::string torque;       ///< optional
  std::string temperature;  ///< optional
  bool require_temperature = true;
};

struct FlowTable {
  std::vector<FlowCurve> curves;
  std::vector<std::string> warnings;
};

/// Errors name the file, block and channel: a named channel not in the block (listing those
/// that are), a unit that cannot be converted, no block with stress and rate.
[[nodiscard]] Expected<FlowTable> flow_curves_from_dataset(const Dataset& dataset,
                                                           const FlowChannelNames& names = {});

/// The block property that overrides every other source of a block's temperature [degC].
inline constexpr const char* kTemperatureOverrideProperty = "temperature_override_C";

/// The temperature [degC] of `block` by the rules above (override, temperature channel mean,
/// block property, dataset property, number + C in the block name with a warning); nullopt
/// when none.
[[nodiscard]] std::optional<double> block_temperature_C(const Dataset& dataset, const Block& block,
                                                        std::vector<std::string>& warnings);

/// Factor to SI for a unit of `kind` ("stress" Pa, "rate" 1/s, "viscosity" Pa s, "torque" N m)
/// from core/units.hpp ("" and SI spellings give 1); Error for an unknown unit or a unit of
/// another quantity. Temperatures are handled separately (degC kept, K converted).
[[nodiscard]] Expected<double> si_factor(const std::string& kind, const std::string& unit);

}  // namespace shearrev::flow
