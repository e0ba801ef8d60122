#pragma once
/// What the flow-curve commands (`eta0`, `mastercurve`, `onset`) share beyond the library: their
/// command-line options for block temperatures and the solvent viscosity. Reading the inputs,
/// the free mode's channel states, making a state relative and the eta0 uncertainty are
/// lib/results/flow_inputs.hpp's (named here for the commands); the files' layouts are
/// lib/results'.
///
/// Output contract shared by the three commands: the output directory is checked before any
/// work (its nearest existing ancestor must be a writable directory), every output is computed
/// in memory first, then each file is written atomically; on any error nothing is written.
/// No output contains NaN: CSV cells are empty and JSON values null where a number is not
/// finite, with a warning.
#include <CLI/CLI.hpp>
#include <optional>
#include <string>

#include "core/atomic_file.hpp"  // check_output_directory
#include "core/status.hpp"
#include "fit/eta0_fit.hpp"
#include "results/flow_inputs.hpp"

namespace shearrev::app {

using results::assign_block_temperatures;
using results::BlockTemperatures;
using results::ChannelStates;
using results::Eta0Uncertainty;
using results::FlowInputs;
using results::read_channel_states;
using results::read_flow_inputs;
using results::read_simulated_flow_curve;
using results::relative_state;
using results::relative_states;
using results::RelativeState;
using results::SolventViscosity;
using results::strict_check;

/// Adds --temperatures and --block-temperature to a flow command.
void add_block_temperature_options(CLI::App* sub, BlockTemperatures& temperatures);

/// --eta0 (> 0 Pa s) and --eta0-stderr (>= 0 Pa s), when given; the Error names the option.
[[nodiscard]] Status check_eta0_options(std::optional<double> eta0_Pa_s,
                                        std::optional<double> eta0_stderr_Pa_s);
/// --solvent: the eta0(T) model of that `eta0` summary.json (results::read_solvent_model), or
/// none when `path` is empty.
[[nodiscard]] Expected<std::optional<fit::Eta0Fit>> read_solvent_option(const std::string& path);

}  // namespace shearrev::app
