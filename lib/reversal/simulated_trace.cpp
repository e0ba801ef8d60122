#include "reversal/simulated_trace.hpp"

#include "calibration/calibrate.hpp"
#include "calibration/profile_toml.hpp"

namespace shearrev::reversal {

ReversalOptions simulated_trace_options(const ReversalOptions& windows, double eta0_Pa_s,
                                        double nominal_rate_1_per_s) {
  ReversalOptions o = windows;
  const ReversalOptions defaults;
  o.eta0_Pa_s = eta0_Pa_s;
  o.nominal_rate_1_per_s = nominal_rate_1_per_s;
  o.lag_mask_time_constants = 0.0;
  o.remove_stress_offset = false;
  o.across_reversal_errors = AcrossReversalErrors::kSpread;
  o.rate_window_s = defaults.rate_window_s;
  o.rate_noise_target = defaults.rate_noise_target;
  o.max_rate_window_s = defaults.max_rate_window_s;
  return o;
}

Expected<ReversalResult> read_off_simulated_trace(const Block& block, const std::string& source,
                                                  const ReversalOptions& windows, double eta0_Pa_s,
                                                  double nominal_rate_1_per_s) {
  SHEARREV_ASSIGN_OR_RETURN(const calibration::InstrumentProfile profile,
                            calibration::direct_stress_strain_profile());
  SHEARREV_ASSIGN_OR_RETURN(const calibration::CalibratedTrace trace,
                            calibration::calibrate_block(block, profile, source));
  auto result =
      analyze_reversals(trace, simulated_trace_options(windows, eta0_Pa_s, nominal_rate_1_per_s));
  if (!result) return result.error().with_context(source);
  return result;
}

}  // namespace shearrev::reversal
