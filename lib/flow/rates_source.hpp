#pragma once
/// Results of the shear-reversal pipeline as flow-curve sources (issue 4 section 2).
///
/// `shearrev reversal ... --out DIR` writes DIR/rates.csv with one row per analysed input and
/// rate; results/rates_table.hpp writes and reads it (parse_rates_table gives the table below).
/// `eta_*` are relative viscosities [-] (eta / eta0); `temperature_C` [degC] may be NaN. Each
/// row is one steady state sheared at `shear_rate_1_per_s` before
/// its reversals, so the stress that set the microstructure is the steady stress
///
///   sigma = eta_inf * eta0 * gammadot   [Pa]
///
/// and every component (eta_inf, eta_H = hydrodynamic, eta_C = contact) becomes a curve of its
/// own against that stress and rate. Rows are grouped into temperature states (within
/// `tolerance_K`; rows with no temperature form one state of their own), points sorted by rate.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "flow/flow_curve.hpp"

namespace shearrev::flow {

enum class ReversalComponent {
  kSteady,        ///< eta_inf: the steady relative viscosity before the reversal
  kHydrodynamic,  ///< eta_H: right after the reversal (contacts broken)
  kContact,       ///< eta_C = eta_inf - eta_H
};
/// "inf", "H", "C".
[[nodiscard]] std::string_view reversal_component_name(ReversalComponent component);
/// "inf" | "H" | "C" (case-insensitive; "steady", "hydro", "contact" also accepted).
[[nodiscard]] Expected<ReversalComponent> parse_reversal_component(std::string_view name);

/// One row of rates.csv. Non-finite (empty) cells are NaN.
struct ReversalRate {
  std::string input;                 ///< the analysed file, as written by the reversal command
  std::size_t line = 0;              ///< line number in rates.csv (1 = header)
  double temperature_C = kNaN;       ///< [degC]; NaN when the row has none
  double eta0_Pa_s = kNaN;           ///< solvent viscosity used by the analysis [Pa s]
  double shear_rate_1_per_s = kNaN;  ///< steady shear rate before the reversals [1/s]
  std::size_t n_reversals = 0;
  double eta_inf = kNaN, eta_inf_stderr = kNaN;  ///< [-]
  double eta_H = kNaN, eta_H_stderr = kNaN;      ///< [-]
  double eta_C = kNaN, eta_C_stderr = kNaN;      ///< [-]

  /// The relative viscosity [-] and its stderr [-] of `component`.
  [[nodiscard]] double value(ReversalComponent component) const;
  [[nodiscard]] double stderr_of(ReversalComponent component) const;
  /// The steady stress eta_inf * eta0 * gammadot [Pa] (NaN when a factor is not finite).
  [[nodiscard]] double steady_stress_Pa() const;
};

struct ReversalRatesTable {
  std::string path;  ///< the file it came from (for messages)
  std::vector<ReversalRate> rows;
};

/// One flow curve per temperature state for `component`: stress = steady stress [Pa], shear rate
/// [1/s], viscosity = eta_component * eta0 [Pa s] (stderr likewise), torque unknown. Flags are
/// left to flag_points (a row with a non-finite or non-positive value is flagged there).
/// Labels: "<file> 25 C eta_inf". Error when the table has no rows.
[[nodiscard]] Expected<std::vector<FlowCurve>> reversal_flow_curves(const ReversalRatesTable& table,
                                                                    ReversalComponent component,
                                                                    double tolerance_K = 0.5);

/// The same states directly as relative-viscosity curves eta_r = eta_component against the
/// steady stress, with each row's own eta0 (a state whose rows used different eta0 is fine:
/// eta_r needs no common eta0). Points with a non-finite or non-positive stress or eta_r are
/// flagged kFlagNotFinite / kFlagNonPositiveViscosity / kFlagNonPositiveStress, never dropped.
/// `eta0_Pa_s` of each curve is the mean of its rows' eta0. Error when the table has no rows.
[[nodiscard]] Expected<std::vector<RelativeViscosityCurve>> reversal_relative_curves(
    const ReversalRatesTable& table, ReversalComponent component, double tolerance_K = 0.5);

}  // namespace shearrev::flow
