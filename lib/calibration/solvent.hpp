#pragma once
/// Solvent viscosity eta0(T): the denominator of every relative viscosity, and where it comes
/// from (an option, a profile's [solvent] model at a temperature, or an error that says exactly
/// what to pass).
///
/// Models (T in degC at the interface; kelvin inside, T_K = T_C + 273.15):
///   constant   eta0 = eta0_Pa_s
///   arrhenius  eta0 = eta_ref exp(Ea/R (1/T_K - 1/T_ref_K))
///   vft        eta0 = A exp(B / (T_K - T0_K)),  T_K > T0_K
///   cheng      glycerol-water by glycerol mass fraction C_m, Cheng, Ind. Eng. Chem. Res. 47,
///              3285 (2008), in the form of docs/physics.md section 4.2 (valid 0-100 degC).
#include <optional>
#include <string>
#include <string_view>

#include "calibration/profile.hpp"
#include "core/dataset.hpp"
#include "core/status.hpp"

namespace shearrev::calibration {

/// eta0 [Pa s] of `spec` at `temperature_C` [degC]. Errors: an invalid spec, T at or below
/// absolute zero, T <= T0 for VFT, T outside 0-100 degC for Cheng.
[[nodiscard]] Expected<double> solvent_viscosity(const SolventSpec& spec, double temperature_C);

/// Cheng (2008) glycerol-water viscosity [Pa s] at glycerol mass fraction `mass_fraction` in
/// [0, 1] and `temperature_C` in [0, 100] degC.
[[nodiscard]] Expected<double> cheng_viscosity(double mass_fraction, double temperature_C);

/// Inverts Cheng's formula: the glycerol mass fraction whose viscosity at `temperature_C` is
/// `eta0_Pa_s` (handy to characterise a lab's mixture from one measurement). Error when eta0 lies
/// outside [water, glycerol] at that temperature. Accurate to 1e-10 in C_m.
[[nodiscard]] Expected<double> cheng_mass_fraction(double eta0_Pa_s, double temperature_C);

/// The eta0 an analysis uses, and where it came from.
struct Eta0Choice {
  double eta0_Pa_s = 0.0;               ///< solvent viscosity [Pa s], > 0
  std::optional<double> temperature_C;  ///< sample temperature [degC], when known
  std::string source;  ///< "--eta0", "cheng at 20.0 C from file metadata", "constant (profile)"...
};

/// Chooses eta0. Priority: `eta0_option` (--eta0); else the profile's [solvent] model at the
/// temperature from `temperature_option` (--temperature), else from the file metadata key
/// `temperature_C` in `file_properties` (a constant model needs no temperature); else an error
/// naming `file_name` that says exactly what to pass.
[[nodiscard]] Expected<Eta0Choice> resolve_eta0(std::optional<double> eta0_option,
                                                std::optional<double> temperature_option,
                                                const Properties& file_properties,
                                                const std::optional<SolventSpec>& solvent,
                                                std::string_view file_name);

}  // namespace shearrev::calibration
