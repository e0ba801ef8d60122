#pragma once
/// Instrument profiles: the TOML files in calibration/ that turn DAQ voltages into torque and
/// motor angle, then into shear stress [Pa] and strain [-]. Plain, validated data; the TOML
/// parsing and writing is in profile_toml.cpp.
///
/// Schema (a contract; extra optional keys welcome):
///   [instrument] name, valid_from (TOML date), version (optional int)
///   [geometry]   kind = "cone_plate" | "parallel_plate", radius_m, cone_angle_rad | gap_m
///   [channels.torque] column, gain_N_m_per_V, offset_V (number | "auto"), time_constant_s
///   [channels.strain] column, gain_rad_per_V, offset_V (number | "auto")
///   direct form: [channels.stress] column (Pa)  and  [channels.strain] column (strain), no gains
///   [solvent] (optional) model = "constant" | "arrhenius" | "vft" | "cheng", and its parameters
///   [channels.time] (optional) column: an explicit time channel [s]
/// The full schema with every rule is documented in profile_toml.hpp.
#include <optional>
#include <string>
#include <string_view>

#include "core/status.hpp"

namespace shearrev::calibration {

enum class GeometryKind { kConePlate, kParallelPlate };

struct Geometry {
  GeometryKind kind = GeometryKind::kConePlate;
  double radius_m = 0.0125;     ///< cone or plate radius R [m], > 0
  double cone_angle_rad = 0.1;  ///< cone angle alpha [rad], 0 < alpha < 0.3 (cone-plate only)
  double gap_m = 0.0;           ///< plate gap h [m], > 0 (parallel-plate only)

  /// Shear stress per torque [Pa per N m]: 3/(2 pi R^3) for a cone, 2/(pi R^3) at the rim of a
  /// parallel plate.
  [[nodiscard]] double stress_per_torque() const;
  /// Strain per motor angle [1/rad]: 1/alpha for a cone, R/h at the rim of a parallel plate.
  [[nodiscard]] double strain_per_angle() const;
  [[nodiscard]] Status validate() const;
};

/// An offset that is either a number [V] or "auto" (mean of the quiescent baseline before
/// motion starts).
struct Offset {
  bool automatic = true;
  double volts = 0.0;  ///< used when !automatic [V]
};

struct TorqueChannel {
  std::string column;           ///< channel name in the data file
  double gain_N_m_per_V = 0.0;  ///< torque per volt [N m / V], > 0
  Offset offset;
  double time_constant_s = 0.0;  ///< transducer low-pass time constant [s], >= 0
  /// The profile states time_constant_s (0 included); without it the read-off warns that the
  /// transducer lag is neither corrected nor masked.
  bool time_constant_given = false;
};

struct StrainChannel {
  std::string column;
  double gain_rad_per_V = 0.0;  ///< motor angle per volt [rad / V], > 0
  Offset offset;
};

/// Direct form: the file already holds stress [Pa] and strain [-]. The stress is used as is
/// unless the profile gives `offset_Pa` (a number, or "auto" = mean of the baseline before
/// motion, which also enables drift removal between the two baselines).
struct DirectChannels {
  std::string stress_column;
  std::string strain_column;
  bool stress_offset_given = false;  ///< the profile has [channels.stress] offset_Pa
  Offset stress_offset{.automatic = false, .volts = 0.0};  ///< in Pa here (not V), when given
  /// First-order lag of the recorded stress [s], >= 0 ([channels.stress] time_constant_s;
  /// time_constant_given as for the torque channel).
  double time_constant_s = 0.0;
  bool time_constant_given = false;
};

/// Solvent viscosity eta0(T) model parameters, as optionally given in a profile's [solvent].
struct SolventSpec {
  std::string model;                    ///< "constant", "arrhenius", "vft", "cheng"
  double eta0_Pa_s = 0.0;               ///< constant: eta0 [Pa s]
  double eta_ref_Pa_s = 0.0;            ///< arrhenius: eta at T_ref [Pa s]
  double T_ref_C = 20.0;                ///< arrhenius: reference temperature [degC]
  double Ea_over_R_K = 0.0;             ///< arrhenius: activation temperature E_a/R [K]
  double A_Pa_s = 0.0;                  ///< vft: prefactor [Pa s]
  double B_K = 0.0;                     ///< vft: B [K]
  double T0_K = 0.0;                    ///< vft: T0 [K]
  double glycerol_mass_fraction = 0.0;  ///< cheng: glycerol mass fraction C_m in [0, 1]

  /// Checks the model name and the parameters it uses (implemented in solvent.cpp).
  [[nodiscard]] Status validate() const;
};

struct InstrumentProfile {
  std::string name;
  std::string valid_from;    ///< ISO date, yyyy-mm-dd
  int version = 1;           ///< >= 1; `shearrev calibrate` writes version + 1
  std::string description;   ///< optional free text ([instrument] description)
  std::string source_path;   ///< the TOML file it was read from
  std::string derived_from;  ///< for profiles written by `shearrev calibrate`: where it came from
  Geometry geometry;
  bool has_geometry = true;        ///< false for a direct-form profile without [geometry]
  bool direct = false;             ///< true: stress/strain columns, no gains
  TorqueChannel torque;            ///< when !direct
  StrainChannel strain;            ///< when !direct
  DirectChannels direct_channels;  ///< when direct
  std::string time_column;         ///< optional explicit time channel name ("" = from the file)
  std::optional<SolventSpec> solvent;

  /// Checks every rule of the schema (the same rules parse_profile applies, without line
  /// numbers); the error names the key, the value and what was expected.
  [[nodiscard]] Status validate() const;
};

/// "cone_plate" / "parallel_plate".
[[nodiscard]] const char* geometry_kind_name(GeometryKind kind);

/// True when `text` is an ISO calendar date yyyy-mm-dd (month 1-12, day valid for the month).
[[nodiscard]] bool is_iso_date(std::string_view text);

}  // namespace shearrev::calibration
