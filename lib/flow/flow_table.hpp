#pragma once
/// Flow curves from the Dataset model (any file lib/io reads): one FlowCurve per block, channels
/// found by name (case-insensitive: "shear stress"/"stress", "shear rate"/"rate", "viscosity",
/// "torque", "temperature") or named explicitly, units converted to SI.
///
/// A state's temperature: the mean of its temperature channel, else the block property
/// `temperature_C` (or `temperature`), else a number followed by "C" or "°C" in the block name
/// (with a warning), else the dataset property `temperature_C`; blocks without one are skipped
/// with a warning naming them (an Error only when none remain and a temperature is required).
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

/// The temperature [degC] of `block` by the rules above (temperature channel mean, block
/// property, number + C in the block name with a warning, dataset property); nullopt when none.
[[nodiscard]] std::optional<double> block_temperature_C(const Dataset& dataset, const Block& block,
                                                        std::vector<std::string>& warnings);

/// Factor to SI for a unit of `kind` ("stress" Pa, "rate" 1/s, "viscosity" Pa s, "torque" N m);
/// Error for an unknown unit. Temperatures are handled separately (degC kept, K converted).
[[nodiscard]] Expected<double> si_factor(const std::string& kind, const std::string& unit);

}  // namespace shearrev::flow
