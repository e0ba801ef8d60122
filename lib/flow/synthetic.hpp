#pragma once
/// Seeded synthetic flow curves with known truth, for tests and benchmarks (physics.md section
/// 7.6): Wyart-Cates suspensions (one curve, several volume fractions, temperature sweeps
/// through a chosen eta0(T), with the assumed eta0 perturbed by factors c_T), and Newtonian
/// solvents with instrument torque noise.
///
/// Noise is log-normal on the viscosity (stress is the controlled variable, as on a
/// stress-controlled sweep): eta = eta_true exp(relative_noise z), z ~ N(0, 1); the point's
/// viscosity_stderr is relative_noise * eta_true. Randomness: std::mt19937_64 seeded from the
/// options and std::normal_distribution (deterministic for a given standard library).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "core/status.hpp"
#include "flow/flow_curve.hpp"
#include "flow/wyart_cates_model.hpp"

namespace shearrev::flow {

struct SyntheticWcOptions {
  WyartCatesParams model;         ///< the truth
  double volume_fraction = 0.50;  ///< phi [-], > 0; phi >= phi_J somewhere is an Error
  double eta0_Pa_s = 1.0;         ///< solvent viscosity [Pa s], > 0
  double temperature_C = 20.0;    ///< [degC]
  double min_stress_Pa = 0.1;     ///< lowest stress [Pa], > 0
  double max_stress_Pa = 1000.0;  ///< highest stress [Pa], > min_stress_Pa
  std::size_t n_points = 30;      ///< log-spaced stresses, >= 2
  double relative_noise = 0.02;   ///< sd of ln eta [-], >= 0
  /// Geometry factor [Pa per N m] to fill the torque column; 0 leaves torque unknown.
  double stress_per_torque_Pa_per_N_m = 2.445e5;
  std::uint64_t seed = 1;

  [[nodiscard]] Status validate() const;
};
/// One noisy WC flow curve (label "phi=0.50").
[[nodiscard]] Expected<FlowCurve> synthetic_wc_flow_curve(const SyntheticWcOptions& options);

/// eta0(T) [Pa s] of T [degC] for generators (a plain function: truth has no errors).
using TrueEta0 = std::function<double(double temperature_C)>;

struct SyntheticSweepOptions {
  SyntheticWcOptions curve;            ///< per-curve settings (its eta0 and T are replaced)
  std::vector<double> temperatures_C;  ///< one state per temperature, >= 1
  TrueEta0 eta0;                       ///< the true eta0(T); required
  /// c_T per state (empty = all 1): the eta0 an analysis *assumes* is c_T * eta0_true, so
  /// eta / eta0_assumed = eta_r / c_T and the vertical shift that undoes it is b_T = 1/c_T
  /// (y_reduced = y / b_T, see master_curve.hpp).
  std::vector<double> eta0_error_factors;
  /// Onset rate exponent: sigma*(T) = sigma*_ref (eta0(T)/eta0(T_ref))^k with T_ref the first
  /// temperature. 0 = stress-controlled onset (Lin et al.), 1 = fixed onset rate.
  double onset_exponent = 0.0;

  [[nodiscard]] Status validate() const;
};

struct SyntheticSweep {
  std::vector<FlowCurve> curves;          ///< one per temperature (label "25 C")
  std::vector<double> true_eta0_Pa_s;     ///< eta0_true(T) per state
  std::vector<double> assumed_eta0_Pa_s;  ///< c_T * eta0_true(T) per state
};
/// Each state gets seed + state index.
[[nodiscard]] Expected<SyntheticSweep> synthetic_wc_sweep(const SyntheticSweepOptions& options);

struct SyntheticNewtonianOptions {
  double eta0_Pa_s = 1.0;           ///< [Pa s], > 0
  double temperature_C = 20.0;      ///< [degC]
  double min_rate_1_per_s = 1e-3;   ///< [1/s], > 0
  double max_rate_1_per_s = 100.0;  ///< [1/s], > min
  std::size_t n_points = 21;        ///< log-spaced rates, >= 1
  double relative_noise = 0.005;    ///< relative stress noise [-], >= 0
  /// Absolute torque noise [N m], >= 0: dominates at low rates (sub-resolution points).
  double torque_noise_N_m = 1e-8;
  /// Constant torque offset [N m] added to every point (an unzeroed transducer), finite.
  double torque_offset_N_m = 0.0;
  /// Reading step of the transducer [N m], >= 0: every measured torque is rounded to a
  /// multiple of it (a resolution-limited reading); 0 = not rounded.
  double torque_step_N_m = 0.0;
  double stress_per_torque_Pa_per_N_m = 2.445e5;  ///< geometry factor [Pa per N m], > 0
  std::uint64_t seed = 1;

  [[nodiscard]] Status validate() const;
};
/// A Newtonian flow curve as a rheometer measures it: stress from a noisy torque, viscosity =
/// stress / rate (low-rate points can be far off or even negative: flag_points catches them).
[[nodiscard]] Expected<FlowCurve> synthetic_newtonian_curve(
    const SyntheticNewtonianOptions& options);

}  // namespace shearrev::flow
