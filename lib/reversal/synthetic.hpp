#pragma once
/// Synthetic raw ARES-style voltage traces of a shear-reversal test with exactly known truth.
///
/// The generator plays the triangle-strain protocol of Lin et al., PRL 115, 228304 (2015)
/// (docs/physics.md §3.1) on a model suspension whose relative viscosity after a reversal is the
/// two-component law of docs/physics.md §7.6:
///
///     eta_rev(gamma) = eta_H + eta_C * g(gamma),
///     g(gamma) = 1 - exp(-max(0, gamma - gamma_d) / gamma_c)        (gamma_d 0.2, gamma_c 0.7),
///
/// where gamma is the strain travelled since the motor velocity last changed sign (the apex of
/// the measured strain), or since the start of motion for the start-up leg. It then passes the
/// trace through a model of the instrument (docs/physics.md §2.3–2.4) and returns the two DAQ
/// voltage channels, named after the profile's columns, as a core Dataset.
///
/// Stress model (SI, t in s):
///   sigma(t) = eta0 * eta_H * gammadot_actual(t)                          hydrodynamic part
///            + s(t) * eta0 * eta_C * |gammadot_set| * g(gamma(t))          contact part
/// The hydrodynamic part follows the actual (motor-lagged) rate; the contact part follows the
/// microstructure: s(t) is the sign of the actual rate and |gammadot_set| the nominal rate
/// magnitude (replaced by |gammadot_actual| while the motor decelerates to rest at the end, so
/// the stress relaxes to zero continuously).
///
/// Instrument artefacts, in the order they are applied (each one an option below):
///  1. motor lag: the motor velocity changes over `motor_lag_s` at every switch of the nominal
///     square-wave rate (start, each reversal, stop), either as a linear ramp centred on the
///     nominal switch instant or as a first-order response with time constant `motor_lag_s`.
///     The strain is the exact integral of the actual velocity (no numerical integration).
///  2. transducer lag: first-order low-pass of the torque with the profile's
///     torque.time_constant_s (exact discretisation for an input linear between samples).
///  3. conversion to volts with the profile: M = sigma / stress_per_torque,
///     V_torque = M / gain_N_m_per_V; theta = strain / strain_per_angle,
///     V_strain = theta / gain_rad_per_V.
///  4. mains hum on the torque channel: A sin(2 pi f t + phase).
///  5. noise on both channels: Gaussian, white or AR(1)-correlated with the given stationary rms.
///  6. offsets on both channels and a linear torque drift (V/s, zero at t = 0).
///  7. ADC: 16-bit (option) quantisation over +-range (LSB = 2 range / 2^bits, codes
///     -2^(bits-1) .. 2^(bits-1)-1, round to nearest) with clipping at the code range.
///
/// Randomness: one std::mt19937_64 seeded with `seed` (its output sequence is fixed by the C++
/// standard) and a hand-written Box–Muller transform, because std::normal_distribution is
/// implementation-defined: the same seed gives bit-identical voltages with any standard library.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "calibration/profile.hpp"
#include "core/dataset.hpp"
#include "core/status.hpp"

namespace shearrev::reversal {

/// How the motor velocity follows a step of the nominal rate.
enum class MotorResponse {
  kStep,        ///< ideal motor: the velocity jumps
  kLinearRamp,  ///< linear ramp over motor_lag_s, centred on the nominal switch instant
  kFirstOrder,  ///< first-order lag with time constant motor_lag_s
};

/// "step", "linear", "first_order".
[[nodiscard]] std::string motor_response_name(MotorResponse response);

struct SyntheticReversalOptions {
  // --- protocol ---------------------------------------------------------------------------
  double rest_before_s = 1.0;       ///< quiescent baseline before motion [s], >= 0
  double rest_after_s = 1.0;        ///< quiescent baseline after motion [s], >= 0
  double strain_amplitude = 10.0;   ///< peak-to-peak strain A of the triangle (one leg) [-], > 0
  double shear_rate_1_per_s = 2.0;  ///< nominal rate magnitude |gammadot_set| [1/s], > 0
  int legs = 6;                     ///< legs of motion, 1..10000; legs - 1 reversals
  /// true: the strain oscillates between -A/2 and +A/2, so the start-up leg from rest covers
  /// A/2 (keeps the strain voltage inside the ADC range for profiles whose full scale is one
  /// leg); false: the strain runs between 0 and A and every leg, the first included, covers A.
  bool centred = true;
  double sample_rate_hz = 5000.0;  ///< DAQ sample rate [Hz], > 0

  // --- sample -----------------------------------------------------------------------------
  double eta0_Pa_s = 0.98;             ///< solvent viscosity eta0 [Pa s], > 0
  double eta_H = 20.0;                 ///< hydrodynamic relative viscosity [-], > 0
  double eta_C = 30.0;                 ///< contact relative viscosity at full recovery [-], >= 0
  double recovery_delay_strain = 0.2;  ///< gamma_d: strain before contacts rebuild [-], >= 0
  double recovery_strain = 0.7;        ///< gamma_c: strain scale of contact recovery [-], > 0
  double temperature_C = 20.0;         ///< written as the `temperature_C` property [degC]

  // --- instrument artefacts ---------------------------------------------------------------
  MotorResponse motor_response = MotorResponse::kLinearRamp;
  /// Ramp duration (kLinearRamp) or time constant (kFirstOrder) [s], >= 0; ARES-G2 velocity
  /// step 5 ms (docs/physics.md §2.2). At most 5 % of the shortest leg's duration.
  double motor_lag_s = 0.005;
  bool transducer_lag = true;         ///< apply the profile's torque time constant
  double torque_offset_V = 0.0125;    ///< torque channel offset [V]
  double strain_offset_V = -0.0371;   ///< strain channel offset [V]
  double torque_drift_V_per_s = 0.0;  ///< linear torque drift [V/s], zero at t = 0
  double mains_hum_V = 0.0;           ///< hum amplitude on the torque channel [V], >= 0
  double mains_frequency_hz = 50.0;   ///< hum frequency [Hz], > 0
  double mains_phase_rad = 0.0;       ///< hum phase at t = 0 [rad]
  double torque_noise_V = 0.0;        ///< torque noise rms [V], >= 0
  double strain_noise_V = 0.0;        ///< strain noise rms [V], >= 0
  /// AR(1) coefficient of the noise between consecutive samples, 0 <= phi < 1 (0 = white). The
  /// stationary rms stays torque_noise_V / strain_noise_V; the correlation time is
  /// -1/(fs ln phi).
  double noise_ar1 = 0.0;
  bool quantise = true;       ///< apply ADC quantisation and clipping
  int adc_bits = 16;          ///< ADC resolution [bits], 2..32
  double adc_range_V = 10.0;  ///< ADC input range +-adc_range_V [V], > 0

  std::uint64_t seed = 1;  ///< RNG seed, recorded in the truth and the properties

  [[nodiscard]] Status validate() const;

  /// Duration of the start-up leg [s]: (A/2 or A) / rate.
  [[nodiscard]] double first_leg_s() const;
  /// Duration of every later leg [s]: A / rate.
  [[nodiscard]] double leg_s() const;
};

/// The exactly known answer for a synthetic trace.
///
/// Three kinds of value. The *parameters* (eta_H, eta_C, eta_inf) describe the material law.
/// The *window* values are what an ideal, noise-free read-off (docs/physics.md §3.3, issue §4) of
/// this very trace gives: the time average of eta_rev = sign * sigma / (|gammadot_set| eta0)
/// over the samples with gamma in the window and |gammadot_actual| >= 95 % of nominal, with the
/// motor lag included but without the transducer lag (the read-off masks 5 time constants) and
/// without noise. Like the read-off, gamma is measured from the strain where the straight-line
/// asymptotes of the two legs meet (the nominal apex), which lies rate * lag / 4 (linear ramp)
/// beyond the rounded apex where the material's own gamma starts; the steady window is the last
/// 10 % of the leg strain between those line apexes (exactly A). eta_H_window differs from eta_H
/// when gamma_d < 0.2 (contacts already rebuild inside the hydrodynamic window) or when a
/// first-order motor lag leaves the rate short of nominal in the window; compare nominal-mode
/// estimates (--rate-normalisation nominal --no-lag-correction) with the window values. The
/// *material* values are the law's own strain averages, the truth for the default read-off.
struct SyntheticTruth {
  SyntheticReversalOptions options;  ///< every option used, including the seed
  std::string profile_name;          ///< profile the voltages were made with
  std::string profile_source;        ///< its file, when it came from one
  double stress_per_torque_Pa_per_N_m = 0.0;
  double strain_per_angle_1_per_rad = 0.0;
  double torque_gain_N_m_per_V = 0.0;
  double strain_gain_rad_per_V = 0.0;
  double torque_time_constant_s = 0.0;  ///< transducer lag applied [s] (0 when off)

  double eta0_Pa_s = 0.0;           ///< solvent viscosity [Pa s]
  double shear_rate_1_per_s = 0.0;  ///< nominal rate magnitude [1/s]
  double eta_H = 0.0;               ///< material eta_H [-]
  double eta_C = 0.0;               ///< material eta_C [-]
  double eta_inf = 0.0;             ///< eta_H + eta_C g(A): eta_rev at the end of a leg [-]

  double hydrodynamic_window_lo = 0.01;  ///< window used for eta_H_window [-]
  double hydrodynamic_window_hi = 0.2;
  double steady_window_fraction = 0.1;  ///< eta_inf_window: last 10 % of each leg's strain
  double eta_H_window = 0.0;            ///< ideal read-off of eta_H (mean over reversals) [-]
  double eta_inf_window = 0.0;          ///< ideal read-off of eta_inf (mean over reversals) [-]
  double eta_C_window = 0.0;            ///< eta_inf_window - eta_H_window [-]
  std::vector<double> eta_H_window_per_reversal;    ///< [-], one per reversal
  std::vector<double> eta_inf_window_per_reversal;  ///< [-]
  std::vector<double> eta_C_window_per_reversal;    ///< [-]
  /// What the measured-rate read-off (the default) estimates: the noise-free material law
  /// eta_H + eta_C g(gamma) averaged uniformly over strain in the material's own strain (from
  /// the velocity zero), over the hydrodynamic window [lo, hi] and over the last
  /// steady_window_fraction of the leg strain A [-]. Independent of the instrument model.
  double eta_H_material = 0.0;
  double eta_inf_material = 0.0;
  double eta_C_material = 0.0;  ///< eta_inf_material - eta_H_material

  double motion_start_s = 0.0;  ///< start of motion: rest line meets the first leg line [s]
  double motion_end_s = 0.0;    ///< stop: last leg line meets the final rest line [s]
  /// Reversal instants as the straight-line fits of the strain on both sides of each apex
  /// define them [s]: the nominal switch time, plus motor_lag_s for a first-order motor.
  std::vector<double> reversal_times_s;
  /// Instants at which the motor velocity changes sign [s] (the strain apexes; gamma's origin).
  std::vector<double> velocity_zero_times_s;
  /// Signed nominal rate of the leg that follows each reversal [1/s].
  std::vector<double> reversal_shear_rates_1_per_s;

  double torque_lsb_V = 0.0;          ///< ADC step [V] (0 when not quantised)
  double stress_lsb_Pa = 0.0;         ///< the same step in stress [Pa]
  double stress_noise_Pa = 0.0;       ///< torque noise rms expressed in stress [Pa]
  double strain_noise = 0.0;          ///< strain noise rms expressed in strain [-]
  std::size_t samples = 0;            ///< samples per channel
  std::size_t clipped_samples = 0;    ///< samples (both channels) clipped by the ADC
  std::vector<std::string> warnings;  ///< e.g. clipping
};

struct SyntheticTrace {
  /// One block "synthetic_reversal" with the torque and strain channels [V] on a uniform time
  /// base starting at 0, and properties sample_rate_hz, temperature_C and synth_* parameters.
  Dataset dataset;
  SyntheticTruth truth;
};

/// Generates the trace. Errors: invalid options, or a profile that is not in the voltage form
/// (direct stress/strain profiles have no gains) or has a non-positive gain.
[[nodiscard]] Expected<SyntheticTrace> synthesize_reversal(
    const SyntheticReversalOptions& options, const calibration::InstrumentProfile& profile);

/// The material law eta_H + eta_C g(gamma) [-] at `strain_since_reversal` [-].
[[nodiscard]] double model_relative_viscosity(const SyntheticReversalOptions& options,
                                              double strain_since_reversal);

/// Exact mean of eta_H + eta_C g(gamma) over gamma uniform in [lo, hi] [-] (analytic integral;
/// ignores motor lag). Precondition 0 <= lo < hi.
[[nodiscard]] double model_window_mean(const SyntheticReversalOptions& options, double lo,
                                       double hi);

/// The ideal read-off of reversal `reversal_index` (0-based) over the strain window [lo, hi]
/// since that reversal, as defined for SyntheticTruth's window values (motor lag included,
/// samples with |rate| < 95 % of nominal excluded, time-averaged on a fine grid). Use it to
/// get the truth for a window an analysis chose itself (e.g. its window_start_strain).
/// Error when the options are invalid, the index is out of range or no time satisfies it.
[[nodiscard]] Expected<double> ideal_window_readoff(const SyntheticReversalOptions& options,
                                                    std::size_t reversal_index, double lo,
                                                    double hi);

}  // namespace shearrev::reversal
