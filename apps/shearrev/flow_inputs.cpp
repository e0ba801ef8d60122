#include "apps/shearrev/flow_inputs.hpp"

#include <cmath>

#include "results/eta0_fit.hpp"

namespace shearrev::app {

void add_block_temperature_options(CLI::App* sub, BlockTemperatures& temperatures) {
  sub->add_option("--temperatures", temperatures.in_block_order,
                  "Temperatures [degC] of the blocks, in block order over every input "
                  "(comma-separated); they replace the files' own")
      ->delimiter(',');
  sub->add_option("--block-temperature", temperatures.by_name,
                  "NAME=T: temperature T [degC] of the block NAME (repeatable); replaces the "
                  "file's own");
}

Status check_eta0_options(std::optional<double> eta0_Pa_s, std::optional<double> eta0_stderr_Pa_s) {
  if (eta0_Pa_s && !(std::isfinite(*eta0_Pa_s) && *eta0_Pa_s > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--eta0 {}; expected a solvent viscosity > 0 Pa s", *eta0_Pa_s);
  }
  if (eta0_stderr_Pa_s && !(std::isfinite(*eta0_stderr_Pa_s) && *eta0_stderr_Pa_s >= 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--eta0-stderr {}; expected a standard error >= 0 Pa s", *eta0_stderr_Pa_s);
  }
  return Status::ok();
}

Expected<std::optional<fit::Eta0Fit>> read_solvent_option(const std::string& path) {
  if (path.empty()) return std::optional<fit::Eta0Fit>();
  SHEARREV_ASSIGN_OR_RETURN(fit::Eta0Fit model, results::read_solvent_model(path));
  return std::optional<fit::Eta0Fit>(std::move(model));
}

}  // namespace shearrev::app
