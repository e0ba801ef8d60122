#pragma once
/// The overdamped critical-load-model simulator (docs/physics.md §6, formulation A, LF_DEM-like).
///
/// Each velocity evaluation solves the 6N x 6N SPD resistance system
///   (R_drag + sum_pairs R_pair) V' = sum_pairs [-R_pair e_E] + F_contact + F_repulsion
/// for the NON-AFFINE velocities V' = (U - gammadot z e_x, Omega - Omega_inf) (units.hpp). R_pair
/// is the Jeffrey–Onishi leading-order lubrication block (pair_forces.hpp) while the reduced gap is
/// below the cutoff; for overlapping pairs the same block at h = 0 is the contact dashpot.
/// e_E = (0, 0, E_inf r, 0) drives each pair by the straining part of the imposed flow (the
/// rigid-rotation part is annihilated by R_pair at leading order, as LF_DEM's G functions assume).
///
/// Time stepping: Heun predictor–corrector; dt = disp_max / max(max |U'|, max sliding
/// velocity, |gammadot|), bounded by dt_max; tangential springs are integrated once per step
/// with the predictor velocities and never corrected (docs/physics.md §8.5).
///
/// Stress (at output times only, `measure`): every pair force F_i on i contributes the virial
/// (1/V) r (x) F_i (r = x_j - x_i). For the lubrication blocks this IS docs/physics.md's explicit
/// stresslet sum R_SU (U - U_inf) + R_SE : E_inf (Jeffrey's XG, YG, YH, XM, YM with LF_DEM's
/// prefactors) up to the lever arm |r|/(a_i + a_j) = 1 + h/(a_i + a_j) (squared for the E_inf
/// part): tests/sim/stresslet_test.cpp builds the explicit stresslets from the docs/physics.md
/// table and finds agreement to round-off for every family and size pair. The virial is kept
/// because it is the power conjugate of the forces integrated (the per-step power balance then
/// holds to round-off). `lubrication_stress = kStresslet` measures LF_DEM's explicit stresslet
/// instead (params.hpp). The one-body drag has no stresslet (docs/physics.md §6.3); the solvent
/// adds 2 eta0 E_inf. Two groupings (docs/physics.md §6.7): by force type (hydrodynamic = every
/// rate-proportional resistance: the lubrication of every pair, the dashpots of touching pairs
/// (their lubrication at h = 0) included, and the solvent; contact = the springs, normal and
/// tangential; repulsion) — how the read-off, the seed's DEM code and LF_DEM account them; the
/// dashpot part is also reported on its own (eta_contact_dashpot) — and by source (the
/// resistive response to contact and repulsive forces, found by solving with each right-hand
/// side separately, is counted with its source).
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "sim/box.hpp"
#include "sim/neighbor_list.hpp"
#include "sim/params.hpp"
#include "sim/resistance_system.hpp"

namespace shearrev::sim {

/// Tangential history of one touching pair.
struct ContactRecord {
  std::int32_t first = 0;        ///< particle index i (< second)
  std::int32_t second = 0;       ///< particle index j
  Vec3 tangential_displacement;  ///< xi_t [a], relative surface displacement of j w.r.t. i
};

/// Everything needed to continue a run exactly (bit for bit).
struct SimulationState {
  std::vector<Vec3> positions;          ///< centres [a], wrapped into the primary box
  std::vector<double> radii;            ///< [a]
  Vec3 box_size;                        ///< Lx, Ly, Lz [a]
  double strain = 0.0;                  ///< signed box strain (LE shift = strain Lz mod Lx)
  double time = 0.0;                    ///< [1/gammadot0]
  std::uint64_t steps = 0;              ///< time steps taken
  std::vector<ContactRecord> contacts;  ///< sorted by (first, second)
  // Neighbour-list bookkeeping, so that a restart rebuilds the same list at the same step.
  std::vector<Vec3> list_positions;          ///< positions at the last list rebuild [a]
  double list_strain = 0.0;                  ///< box strain at the last list rebuild
  std::vector<Vec3> nonaffine_displacement;  ///< per particle since the last rebuild [a]
  double strain_travel = 0.0;                ///< |strain| travelled since the last rebuild
  // Factor bookkeeping (CorrectorSolve::kPcgReuse), so that a restart rebuilds the same
  // preconditioner: R depends on the geometry only, so the positions and box strain at which
  // the held factor was computed reproduce it bit for bit. Empty: refactorise at once.
  std::vector<Vec3> factor_positions;  ///< positions the held factor was assembled at [a]
  double factor_strain = 0.0;          ///< box strain of that assembly
  int last_pcg_iterations = 0;         ///< iterations of the last PCG solve (0: fresh factor)
  /// Implicit tangential springs (TangentialSprings::kImplicit): the coefficient kt dt of that
  /// assembly [F/a x 1/gammadot0] and its sticking contacts (index pairs, sorted), which the
  /// factor's matrix also depends on.
  double factor_kt_dt = 0.0;
  std::vector<std::pair<std::int32_t, std::int32_t>> factor_sticking;
  double last_dt = 0.0;  ///< the last step [1/gammadot0]; the next step's dt guess follows it

  [[nodiscard]] std::size_t size() const { return positions.size(); }
};

/// How the overlaps of a random packing relaxed.
struct PackingDiagnostics {
  bool relaxed = false;      ///< the largest overlap went below kPackingOverlap abar
  double max_overlap = 0.0;  ///< largest overlap / abar left [-]
  int sweeps = 0;            ///< relaxation sweeps run
};
inline constexpr double kPackingOverlap = 1.0e-3;
inline constexpr int kPackingSweeps = 5000;

/// Random bidisperse packing at the requested volume fraction (radii 1 and size_ratio, the large
/// species carrying `large_volume_share` of phi), cubic box, overlaps relaxed by steepest descent
/// of a soft harmonic repulsion until the largest overlap is below kPackingOverlap abar (at most
/// kPackingSweeps sweeps). Below phi = 0.6 a packing that does not relax is an Error; from 0.6
/// on it is returned with `diagnostics->relaxed` false (the contact springs push the overlaps
/// apart in the first steps), and run_protocol / `shearrev simulate` warn with its largest
/// overlap. Deterministic for a seed.
[[nodiscard]] Expected<SimulationState> make_random_packing(
    const SimulationParams& params, PackingDiagnostics* diagnostics = nullptr);

/// Symmetric 3x3 tensor (reduced stress F/a^2).
struct SymTensor {
  double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;
  SymTensor& operator+=(const SymTensor& o) {
    xx += o.xx, yy += o.yy, zz += o.zz, xy += o.xy, xz += o.xz, yz += o.yz;
    return *this;
  }
  [[nodiscard]] double trace() const { return xx + yy + zz; }
};
inline SymTensor operator+(SymTensor a, const SymTensor& b) { return a += b; }
inline SymTensor operator*(double f, SymTensor a) {
  a.xx *= f, a.yy *= f, a.zz *= f, a.xy *= f, a.xz *= f, a.yz *= f;
  return a;
}

/// Stress parts in one grouping.
struct StressSplit {
  SymTensor hydrodynamic;  ///< lubrication (+ solvent for by-type; all resistive for by-source)
  SymTensor contact;
  SymTensor repulsion;
  [[nodiscard]] SymTensor total() const { return hydrodynamic + contact + repulsion; }
};

/// One measurement at an output time.
struct StressSample {
  double strain = 0.0;      ///< signed box strain
  double time = 0.0;        ///< [1/gammadot0]
  double shear_rate = 0.0;  ///< imposed gammadot [gammadot0], signed
  StressSplit by_type;      ///< hydrodynamic includes the solvent term
  StressSplit by_source;    ///< hydrodynamic includes the solvent term
  SymTensor total;
  // Viscosities eta_r = sigma_xz/(eta0 gammadot) (signs normalised by the rate):
  double eta_r = 0.0;
  double eta_hydro = 0.0, eta_contact = 0.0, eta_repulsion = 0.0;  ///< by force type
  double eta_hydro_source = 0.0, eta_contact_source = 0.0, eta_repulsion_source = 0.0;
  /// The part of eta_contact (by type) carried by the dashpots of touching pairs, i.e. their
  /// lubrication resistance at h = 0 (the rest is the springs). Counting it as hydrodynamic
  /// instead (LF_DEM keeps the lubrication of touching pairs in its lubrication stress) gives
  /// the grouping eta_hydro + eta_contact_dashpot vs eta_contact - eta_contact_dashpot.
  double eta_contact_dashpot = 0.0;
  double stress_reduced = 0.0;     ///< sigma_xz a^2/F (signed)
  double n1 = 0.0;                 ///< sigma_xx - sigma_zz [F/a^2]
  double n2 = 0.0;                 ///< sigma_zz - sigma_yy [F/a^2]
  double particle_pressure = 0.0;  ///< -tr(sigma_particles)/3 [F/a^2]
  double contact_number = 0.0;     ///< touching pairs per particle x 2
  double frictional_contact_number = 0.0;
  double max_overlap = 0.0;   ///< largest overlap / abar
  double mean_overlap = 0.0;  ///< mean overlap / abar over touching pairs
  // Power balance (reduced units F a gammadot0): power_input = V sigma_particles : E_inf
  // equals dissipation + elastic_power up to the torque-arm term of tangential springs.
  double power_input = 0.0;
  double dissipation = 0.0;    ///< V'.R_drag.V' + sum_pairs w.R_pair.w
  double elastic_power = 0.0;  ///< rate of change of spring + repulsion energy
};

/// Live diagnostics of a run.
struct SimulationDiagnostics {
  std::uint64_t steps = 0;
  std::uint64_t list_rebuilds = 0;
  std::uint64_t factorizations = 0;
  std::uint64_t pcg_solves = 0;      ///< solves done by (P)CG (kPcg, kPcgReuse, kCgJacobi)
  std::uint64_t pcg_iterations = 0;  ///< their total CG iterations
  std::uint64_t pcg_fallbacks = 0;   ///< PCG solves that did not converge and refactorised
  double max_overlap = 0.0;          ///< largest overlap/abar seen at any step end
  double min_dt = 0.0;               ///< smallest step taken [strain]
  double max_dt = 0.0;               ///< largest step taken [strain]
  // Accumulated process CPU seconds per phase of a step (forces = tangential spring update
  // and friction caps; stress = the output-time stress evaluation):
  double seconds_neighbors = 0.0, seconds_assembly = 0.0, seconds_factorize = 0.0,
         seconds_solve = 0.0, seconds_forces = 0.0, seconds_stress = 0.0;
};

class Simulation {
 public:
  /// Validates the params and the state (sizes, finite values) and builds the neighbour list.
  [[nodiscard]] static Expected<Simulation> create(const SimulationParams& params,
                                                   SimulationState state);

  /// One Heun step at imposed shear rate `shear_rate` [gammadot0] (signed), never beyond
  /// `max_strain_step` of strain (to land exactly on output strains). When `sample` is not null
  /// the stress at the state BEFORE the step is measured from the predictor solve (no extra
  /// factorisation). Errors: step collapse below dt_min, non-SPD matrix, non-finite velocity.
  Status step(double shear_rate, double max_strain_step, StressSample* sample = nullptr);

  /// Stress at the current state without moving.
  [[nodiscard]] Expected<StressSample> measure(double shear_rate);

  /// Non-affine velocities (6N: U'x U'y U'z W'x W'y W'z per particle) at the current state.
  [[nodiscard]] Expected<std::vector<double>> velocities(double shear_rate);

  /// Current state (positions, contacts, list bookkeeping).
  [[nodiscard]] SimulationState state() const;
  [[nodiscard]] const SimulationParams& params() const { return params_; }
  [[nodiscard]] const SimulationDiagnostics& diagnostics() const { return diag_; }
  [[nodiscard]] const LeesEdwardsBox& box() const { return box_; }
  [[nodiscard]] std::span<const Vec3> positions() const { return pos_; }
  [[nodiscard]] std::span<const double> radii() const { return radii_; }
  [[nodiscard]] const PairList& pairs() const { return pairs_; }
  [[nodiscard]] const ResistanceSystem& resistance() const { return resistance_; }
  /// Effective normal stiffness at a rate (kn, or kn |gammadot| with rate scaling) [F/a].
  [[nodiscard]] double normal_stiffness(double shear_rate) const;
  /// Sets kn (SimulationParams::normal_stiffness, same units; > 0): the automatic stiffness of
  /// the protocols (overlap_target). The held factor stays valid (the matrix does not hold kn
  /// unless the dashpot is LF_DEM's or the springs implicit, where the next PCG catches up).
  void set_normal_stiffness(double kn) { params_.normal_stiffness = kn; }
  /// Replaces the counters (a run continued from a checkpoint carries on the earlier ones; the
  /// list built by create() is part of them already).
  void restore_diagnostics(const SimulationDiagnostics& diagnostics) { diag_ = diagnostics; }
  /// Largest step allowed by the contact relaxation (damping/kn) [1/gammadot0].
  [[nodiscard]] double contact_relaxation_time(double shear_rate) const;

 private:
  explicit Simulation(const SimulationParams& params);
  /// Rebuilds the pair list from `reference` positions at box strain `reference_strain`, and
  /// carries the tangential history of `history` (sorted) over to the new list.
  void rebuild_list(std::span<const Vec3> reference, double reference_strain,
                    const std::vector<ContactRecord>& history);
  [[nodiscard]] std::vector<ContactRecord> contact_history() const;
  /// Assembles R and the right-hand side at positions `x` and box strain `strain`, factorises,
  /// and solves for V' (into vel). When parts != nullptr, also stores the RHS split (E, contact,
  /// repulsion) for by-source stresses.
  /// `guess`: kCgJacobi's warm start (empty or wrong size: zero).
  /// `kt_dt` > 0: implicit tangential springs with that kt dt (TangentialSprings::kImplicit);
  /// `forced_sticking`: the sticking set to use instead of deciding it from the springs (the
  /// rebuild of a saved factor). The assembly's set and kt dt are kept for compute_stress.
  /// `cap_history`: the assembly first applies the friction caps at x to the tangential
  /// history (cap_tangential's work, done in the same pair walk).
  Status solve_velocities(std::span<const Vec3> x, double strain, double shear_rate,
                          std::span<double> vel, std::vector<double>* rhs_parts,
                          bool reuse_factor = false, std::span<const double> guess = {},
                          double kt_dt = 0.0,
                          const std::vector<std::uint8_t>* forced_sticking = nullptr,
                          bool cap_history = false);
  /// The step the implicit springs are solved for [1/gammadot0]: min(disp_max, dt_max)/rate
  /// halved k times, k the most that keeps it >= 1.25 x the last step (see simulation.cpp).
  [[nodiscard]] double step_guess(double rate) const;
  [[nodiscard]] Status check_finite(std::span<const double> vel, double strain) const;
  /// The resistance assembly: one walk over the pairs (pair_loop.hpp) with the friction law
  /// `law`; `cap_history`: first apply the friction caps at `x` to the tangential history
  /// (the corrector's assembly, at the predicted positions).
  template <class Friction, bool kRepulsion>
  void assemble(const Friction& law, std::span<const Vec3> x, double shear_rate, double kn,
                double* rhs, double* rhs_parts, double kt_dt,
                const std::vector<std::uint8_t>* forced_sticking, bool cap_history);
  void dispatch_assemble(std::span<const Vec3> x, double shear_rate, double* rhs, double* rhs_parts,
                         double kt_dt, const std::vector<std::uint8_t>* forced_sticking,
                         bool cap_history);
  /// The touching pairs' tangential slip velocities at x with velocities vel (kept for
  /// advance_tangential); returns the largest (the step bound).
  [[nodiscard]] double contact_kinematics(std::span<const Vec3> x, double shear_rate,
                                          std::span<const double> vel);
  /// xi_t += dt v_t for the pairs contact_kinematics found touching; the others' reset.
  void advance_tangential(double dt);
  /// The friction caps at positions x (apply_friction_law on every touching pair; the history
  /// of the others reset).
  template <class Friction>
  void cap_tangential(const Friction& law, std::span<const Vec3> x, double kn);
  [[nodiscard]] StressSample compute_stress(double shear_rate, std::span<const double> vel,
                                            const std::vector<double>& rhs_parts);

  SimulationParams params_;
  LeesEdwardsBox box_;
  int n_ = 0;
  double time_ = 0.0;
  std::uint64_t steps_ = 0;
  std::vector<Vec3> pos_;
  std::vector<double> radii_;
  std::vector<Vec3> list_pos_;
  double list_strain_ = 0.0;
  std::vector<Vec3> nonaffine_;
  double strain_travel_ = 0.0;
  CellList cells_;
  PairList pairs_;
  NeighborCriterion criterion_;
  std::vector<Vec3> xi_t_;  ///< tangential displacement per listed pair [a]
  // contact_kinematics: per listed pair, its tangential slip velocity and whether it touches.
  std::vector<Vec3> slip_;
  std::vector<std::uint8_t> touching_;
  ResistanceSystem resistance_;
  // Step buffers (sized once).
  std::vector<double> v0_, v1_, rhs_parts_, rhs_copy_;
  int last_pcg_iterations_ = 0;   ///< of the last PCG solve; 0 after a fresh factorisation
  std::vector<Vec3> factor_pos_;  ///< positions of the held factor's assembly (kPcgReuse)
  double factor_strain_ = 0.0;
  std::vector<Vec3> pos1_;
  // Implicit tangential springs: the last assembly's sticking flags (per listed pair) and kt dt;
  // the held factor's (kPcgReuse); the last step [time].
  std::vector<std::uint8_t> sticking_;
  double assembled_kt_dt_ = 0.0;
  std::vector<std::uint8_t> factor_sticking_;
  double factor_kt_dt_ = 0.0;
  double last_dt_ = 0.0;
  SimulationDiagnostics diag_;
};

}  // namespace shearrev::sim
