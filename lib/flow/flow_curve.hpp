#pragma once
/// Steady flow curves: stress, rate, viscosity per point, with a status that says why a point is
/// left out of fits. Flagged points stay in the curve (and in every report); they are never
/// silently dropped.
///
/// Relative viscosity eta_r = eta / eta0(T) (physics.md section 4.1): the input curve carries
/// viscosities in Pa s; `relative_viscosity` divides by the solvent viscosity at the curve's
/// temperature and keeps the flags.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace shearrev::flow {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// 0 degC in kelvin; models use kelvin inside, temperatures cross interfaces in degC.
inline constexpr double kZeroCelsiusInKelvin = 273.15;

/// Why a point is excluded from fits (bit set; 0 = usable).
enum FlowPointFlag : std::uint32_t {
  kFlagBelowTorqueResolution = 1u << 0,  ///< |torque| below the instrument resolution
  kFlagNonPositiveStress = 1u << 1,      ///< stress <= 0 (negative or zero)
  kFlagNonPositiveViscosity = 1u << 2,   ///< viscosity <= 0
  kFlagNonPositiveShearRate = 1u << 3,   ///< shear rate <= 0
  kFlagNotFinite = 1u << 4,              ///< a NaN or infinite stress, rate or viscosity
  kFlagUserExcluded = 1u << 5,           ///< excluded by the user (FlagOptions::excluded_points)
};

/// "below torque resolution, negative stress" for a flag set; "ok" for 0.
[[nodiscard]] std::string describe_flags(std::uint32_t flags);

struct FlowPoint {
  double stress_Pa = kNaN;              ///< shear stress sigma [Pa]
  double shear_rate_1_per_s = kNaN;     ///< shear rate gammadot [1/s]
  double viscosity_Pa_s = kNaN;         ///< viscosity eta = sigma / gammadot [Pa s]
  double viscosity_stderr_Pa_s = kNaN;  ///< standard error of eta [Pa s]; NaN when unknown
  double temperature_C = kNaN;          ///< point temperature [degC]; NaN when unknown
  double torque_N_m = kNaN;             ///< measured torque [N m]; NaN when unknown
  std::uint32_t flags = 0;              ///< FlowPointFlag bits; 0 = usable in fits

  [[nodiscard]] bool usable() const { return flags == 0; }
};

struct FlowCurve {
  std::string label;            ///< state name (file, block, "25 C" ...)
  double temperature_C = kNaN;  ///< state temperature [degC]; NaN when unknown
  std::vector<FlowPoint> points;
  /// The file's channels the stress, rate and viscosity came from (for messages); "" when
  /// unknown or (viscosity, stress) computed from the others.
  std::string stress_channel, shear_rate_channel, viscosity_channel;

  [[nodiscard]] std::size_t usable_count() const;
  /// The state temperature: `temperature_C` when finite, else the mean of the finite point
  /// temperatures; Error naming the label when neither exists.
  [[nodiscard]] Expected<double> resolved_temperature_C() const;
};

/// Builds a curve from columns. `viscosity_Pa_s` may be empty (then eta = sigma / gammadot);
/// `torque_N_m` may be empty. Lengths must agree (Error naming the column otherwise).
/// No flags are set here: call flag_points.
[[nodiscard]] Expected<FlowCurve> make_flow_curve(std::string label, double temperature_C,
                                                  std::span<const double> stress_Pa,
                                                  std::span<const double> shear_rate_1_per_s,
                                                  std::span<const double> viscosity_Pa_s = {},
                                                  std::span<const double> torque_N_m = {});

struct FlagOptions {
  /// Smallest trustworthy |torque| [N m], >= 0; 0 disables the check. Default: the ARES-G2
  /// steady low-torque limit 0.1 uN m (physics.md section 7.2).
  double torque_resolution_N_m = 1e-7;
  /// Geometry stress factor [Pa per N m], >= 0, used to check points whose torque is unknown
  /// (torque = stress / factor); 0 = unknown, such points are then not checked. The 25 mm cone
  /// is 2.445e5 Pa per N m (0.2445 Pa per uN m).
  double stress_per_torque_Pa_per_N_m = 0.0;
  /// Indices of points the user excludes (flagged kFlagUserExcluded). Must be < the curve size.
  std::vector<std::size_t> excluded_points;

  [[nodiscard]] Status validate() const;
};

/// What flag_points found, for reports.
struct FlagSummary {
  std::size_t n_points = 0;
  std::size_t n_usable = 0;
  std::size_t n_below_torque_resolution = 0;
  std::size_t n_non_positive_stress = 0;
  std::size_t n_non_positive_viscosity = 0;
  std::size_t n_non_positive_shear_rate = 0;
  std::size_t n_not_finite = 0;
  std::size_t n_user_excluded = 0;
  /// Points with any non-positive stress, viscosity or shear rate, or a non-finite value (the
  /// points a log-log fit cannot take).
  std::size_t n_non_positive_or_not_finite = 0;
  /// One line per reason present: below the torque resolution ("flow curve '25 C': 3 of 17
  /// points below torque resolution 1e-07 N m"), excluded by the user, and one line for all
  /// non-positive or non-finite values naming each quantity and its channel ("... 2 of 25
  /// points left out: stress <= 0 in 2 ('Shear Stress'), viscosity <= 0 in 2 ('Viscosity')").
  std::vector<std::string> warnings;
};

struct FlaggedCurve {
  FlowCurve curve;  ///< a copy of the input with every point's flags recomputed
  FlagSummary summary;
};

/// Recomputes every point's flags (user exclusions from the options; flags already set on the
/// input are replaced). The input is not modified. Error for invalid options or an excluded
/// index beyond the curve.
[[nodiscard]] Expected<FlaggedCurve> flag_points(const FlowCurve& curve,
                                                 const FlagOptions& options = {});

/// Curves whose temperatures agree within `tolerance_K` (e.g. two files measured at 25 degC)
/// are merged into one state, points concatenated in input order; the merged temperature is
/// the mean, the label "a + b". Curves without a temperature are kept as they are.
[[nodiscard]] std::vector<FlowCurve> merge_same_temperature(std::span<const FlowCurve> curves,
                                                            double tolerance_K = 0.5);

/// A relative-viscosity curve eta_r(sigma) = eta / eta0(T). Points keep the flags of the
/// flow curve; all vectors have one entry per point.
struct RelativeViscosityCurve {
  std::string label;
  double temperature_C = kNaN;             ///< [degC]
  double eta0_Pa_s = kNaN;                 ///< solvent viscosity used [Pa s], > 0
  double eta0_relative_stderr = 0.0;       ///< delta eta0 / eta0 (a common factor, section 4.3)
  std::vector<double> stress_Pa;           ///< [Pa]
  std::vector<double> relative_viscosity;  ///< eta_r [-]
  std::vector<double> relative_viscosity_stderr;  ///< per-point stderr of eta_r [-]; NaN unknown
  std::vector<std::uint32_t> flags;               ///< FlowPointFlag bits per point

  [[nodiscard]] std::size_t size() const { return stress_Pa.size(); }
  [[nodiscard]] bool usable(std::size_t i) const { return flags[i] == 0; }
  [[nodiscard]] std::size_t usable_count() const;
  /// The stderr of eta_r at point i with the eta0 uncertainty in quadrature,
  /// eta_r sqrt((se_i / eta_r)^2 + eta0_relative_stderr^2) [-]; the eta0 part alone when the
  /// point's own error is unknown; NaN when both are unknown (eta0_relative_stderr = 0).
  [[nodiscard]] double stderr_with_eta0(std::size_t i) const;
};

/// eta_r = eta / eta0_Pa_s for every point. Error when eta0 is not finite and > 0.
/// `eta0_relative_stderr` (>= 0) is carried along, not folded into point errors.
[[nodiscard]] Expected<RelativeViscosityCurve> relative_viscosity(
    const FlowCurve& curve, double eta0_Pa_s, double eta0_relative_stderr = 0.0);

/// eta0 from a model at the curve's temperature (e.g. a lambda that calls
/// calibration::solvent_viscosity); the model's Error is passed on with the curve's label.
using Eta0Model = std::function<Expected<double>(double temperature_C)>;
[[nodiscard]] Expected<RelativeViscosityCurve> relative_viscosity(const FlowCurve& curve,
                                                                  const Eta0Model& eta0_model);

/// A RelativeViscosityCurve built directly from eta_r values (simulations, synthetic data);
/// points with eta_r <= 0 or non-finite values are flagged. `stderr` may be empty.
[[nodiscard]] Expected<RelativeViscosityCurve> make_relative_viscosity_curve(
    std::string label, double temperature_C, std::span<const double> stress_Pa,
    std::span<const double> relative_viscosity, std::span<const double> stderr_values = {});

}  // namespace shearrev::flow
