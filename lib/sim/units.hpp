#pragma once
/// Reduced units of the critical-load-model simulator (the one place they are defined).
///
/// The simulator works in the units of LF_DEM (Seto et al. PRL 111, 218301 (2013); Mari et al.
/// J. Rheol. 58, 1693 (2014)); docs/physics.md §6.1:
///
/// | quantity   | unit                                   | symbol |
/// |------------|----------------------------------------|--------|
/// | length     | a, the radius of the SMALL particle    | a      |
/// | force      | F: the critical load F_CL for the CLM, or the repulsion amplitude F_0 | F |
/// | rate       | gammadot0 = F / (6 pi eta0 a^2)        | γ̇0     |
/// | time       | 1/gammadot0 = 6 pi eta0 a^2 / F        |        |
/// | velocity   | a gammadot0                            |        |
/// | stress     | F / a^2                                |        |
/// | resistance | 6 pi eta0 a^k (k = 1 force/velocity, 2 force/rotation, 3 torque/rotation) |
/// | viscosity  | reported as eta_r = sigma_xz / (eta0 gammadot), dimensionless |
///
/// In these units the one-body Stokes drag of a sphere of radius a_i is simply a_i (force per
/// velocity) and a_i^3 * 4/3 (torque per rotation rate), and
///     eta_r = 6 pi sigma_xz / gammadot,        sigma a^2 / F = eta_r (gammadot/gammadot0)/(6 pi).
/// Contact stiffness kn is in F/a (or, with rate scaling, in 6 pi eta0 a gammadot, see
/// SimulationParams::stiffness_scaling). Conversion to SI: SiUnits below.
///
/// Geometry convention (LF_DEM's): flow along x, velocity gradient along z, vorticity along y:
/// u_inf = gammadot * z * e_x, Omega_inf = (0, gammadot/2, 0), E_inf,xz = E_inf,zx = gammadot/2.
/// N1 = sigma_xx - sigma_zz, N2 = sigma_zz - sigma_yy.
#include <numbers>

namespace shearrev::sim {

/// SI values of the three scales, for converting simulation output to laboratory units.
struct SiUnits {
  double radius_m = 1.0e-6;             ///< a, radius of the small particle [m], > 0
  double solvent_viscosity_pa_s = 1.0;  ///< eta0 [Pa s], > 0
  double force_n = 1.0e-11;             ///< F (F_CL or F_0) [N], > 0

  /// gammadot0 = F / (6 pi eta0 a^2) [1/s].
  [[nodiscard]] double rate_unit_per_s() const {
    return force_n / (6.0 * std::numbers::pi * solvent_viscosity_pa_s * radius_m * radius_m);
  }
  /// 1/gammadot0 [s].
  [[nodiscard]] double time_unit_s() const { return 1.0 / rate_unit_per_s(); }
  /// F / a^2 [Pa].
  [[nodiscard]] double stress_unit_pa() const { return force_n / (radius_m * radius_m); }
};

/// 6 pi: eta_r = kSixPi * sigma_xz / gammadot in reduced units.
inline constexpr double kSixPi = 6.0 * std::numbers::pi;

}  // namespace shearrev::sim
