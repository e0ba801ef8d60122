#pragma once
/// The read-off of a simulated trace (the simulator's virtual DAQ: exact stress [Pa] and strain
/// at the output samples, log-spaced after each reversal): the one place that says how such a
/// trace is read, used by `simulate`/`sweep` (the simulator's own read-off) and by `compare`
/// (the simulated side of a comparison), so both sides of a comparison are read alike.
#include <string>

#include "core/dataset.hpp"
#include "core/status.hpp"
#include "reversal/analysis.hpp"

namespace shearrev::reversal {

/// The options for a simulated trace: the windows and rules of `windows` (hydrodynamic window,
/// steady fraction, masks, grid, groups: what eta_H, eta_inf and eta_C mean; an experiment's
/// options in a comparison, the defaults otherwise), with what belongs to the instrument
/// replaced:
///  - eta0_Pa_s and the nominal rate [1/s] are the simulation's;
///  - no transducer lag to mask (lag_mask_time_constants = 0; the profile's time constant is 0);
///  - no stress offset removal (a simulation has no instrument offset, and an offset model fitted
///    to its fluctuating steady legs would only add their noise to eta_H);
///  - errors across reversals from their spread alone (AcrossReversalErrors::kSpread: the
///    trace has no instrument noise, so the per-reversal noise model does not apply);
///  - the local-rate fit's widths are the read-off's defaults, not an instrument's: the trace's
///    sampling is the simulator's (the widening rule finds the width its sparse regular outputs
///    need; fixed widths of 2.5 and 5 output spacings gave the same eta_H at N = 60 and moved
///    eta_inf by 3e-5), so `shearrev reversal --no-offset-removal` of virtual_daq.csv with the
///    direct profile and `--across-reversal-errors spread` gives the same result.
[[nodiscard]] ReversalOptions simulated_trace_options(const ReversalOptions& windows,
                                                      double eta0_Pa_s,
                                                      double nominal_rate_1_per_s);

/// Calibrates `block` (columns time_s, stress_Pa, strain) with the built-in direct profile
/// (calibration::direct_stress_strain_profile: motion window and strain zero exactly as
/// `shearrev reversal` does) and reads it off with simulated_trace_options. `source` names the
/// trace in errors.
[[nodiscard]] Expected<ReversalResult> read_off_simulated_trace(const Block& block,
                                                                const std::string& source,
                                                                const ReversalOptions& windows,
                                                                double eta0_Pa_s,
                                                                double nominal_rate_1_per_s);

}  // namespace shearrev::reversal
