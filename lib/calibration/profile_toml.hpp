#pragma once
/// Reading and writing instrument profiles as TOML (toml++ is used only here, in
/// profile_toml.cpp).
///
/// Schema (a contract the tests and users rely on):
///   [instrument]  name (string), valid_from (TOML date, or a string "yyyy-mm-dd"),
///                 version (optional integer >= 1, default 1), derived_from (optional string),
///                 description (optional string)
///   [geometry]    kind = "cone_plate" | "parallel_plate"; radius_m (> 0);
///                 cone_angle_rad (cone, 0 < alpha < 0.3) or gap_m (plate, > 0).
///                 Required in the voltage form, optional in the direct form.
///   Voltage form:
///   [channels.torque] column (string), gain_N_m_per_V (> 0), offset_V (number [V] or "auto",
///                 default "auto"), time_constant_s (>= 0 [s], the transducer's first-order
///                 lag, corrected by the read-off; when absent it counts as 0 and the read-off
///                 warns that no lag correction or mask is applied)
///   [channels.strain] column, gain_rad_per_V (> 0), offset_V (number or "auto", default "auto")
///   Direct form (files that already hold stress [Pa] and strain [-]):
///   [channels.stress] column, offset_Pa (optional: number [Pa] or "auto"; default none),
///                 time_constant_s (optional, as for the torque channel)
///   [channels.strain] column (no gain, no offset)
///   [channels.time] column (optional explicit time channel [s])
///   [solvent]     model = "constant" (eta0_Pa_s) | "arrhenius" (eta_ref_Pa_s, T_ref_C,
///                 Ea_over_R_K) | "vft" (A_Pa_s, B_K, T0_K) | "cheng" (glycerol_mass_fraction)
/// Integers are accepted wherever a number is expected. Every key not listed is an error (to
/// catch typos such as "gain_Nm_per_V"). Errors are one line: `file:line:column: key = value;
/// expected ...` (the line is left out when toml++ has no source position).
#include <filesystem>
#include <string>
#include <string_view>

#include "calibration/profile.hpp"
#include "core/status.hpp"

namespace shearrev::calibration {

/// Parses profile text; `file_name` is used in error messages and stored as source_path.
/// Never throws.
[[nodiscard]] Expected<InstrumentProfile> parse_profile(std::string_view toml_text,
                                                        std::string_view file_name);

/// The text of calibration/direct_stress_strain.toml (stress [Pa] and strain columns used as
/// they are, no transducer lag): the profile a simulated trace is calibrated with, built in so
/// that the simulator, `compare` and the Python module need no file (a test keeps the two equal).
[[nodiscard]] std::string_view direct_stress_strain_profile_toml();
/// That profile, parsed (source_path "direct_stress_strain.toml (built in)").
[[nodiscard]] Expected<InstrumentProfile> direct_stress_strain_profile();

/// Reads and parses a profile file.
[[nodiscard]] Expected<InstrumentProfile> load_profile(const std::filesystem::path& path);

/// The TOML text of a profile (keys in schema order, numbers in shortest round-trip form, so
/// parse_profile(format_profile(p)) reproduces p exactly). The profile must validate.
[[nodiscard]] Expected<std::string> format_profile(const InstrumentProfile& profile);

/// Validates and writes `profile` atomically (core/atomic_file.hpp).
Status save_profile(const InstrumentProfile& profile, const std::filesystem::path& path);

}  // namespace shearrev::calibration
