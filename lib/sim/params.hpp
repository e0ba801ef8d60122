#pragma once
/// Parameters of the critical-load-model simulator (docs/physics.md §6, formulation A: overdamped
/// resistance form as in LF_DEM). Every quantity is in the reduced units of units.hpp.
/// Defaults are LF_DEM's (docs/physics.md §7.4) unless a comment says otherwise.
#include <cstdint>
#include <string>
#include <string_view>

#include "core/status.hpp"

namespace shearrev::sim {

/// Tangential contact law.
enum class FrictionModel {
  kNone,          ///< frictionless contacts (normal spring + dashpot only)
  kCoulomb,       ///< |F_t| <= mu F_n
  kCriticalLoad,  ///< CLM: friction only while F_n - F_CL > 0, |F_t| <= mu (F_n - F_CL)
};
/// Lubrication terms kept: squeeze only, or squeeze + shear + pump (LF_DEM's "tangential").
enum class LubricationModel { kNormal, kTangential };
/// How kn and kt are read: in F/a, or in 6 pi eta0 a |gammadot| (LF_DEM's "h" units: the
/// stiffness follows the imposed rate so overlaps stay rate-independent).
enum class StiffnessScaling { kFixed, kRate };
/// Sparse Cholesky back end for the 6N x 6N resistance system (the enumerator values are the
/// bench_sim BM_Factorize arguments; append only).
enum class LinearSolver {
  kCholmodSupernodal,
  kEigenSimplicialLlt,
  kEigenSimplicialLdlt,
  kCholmodSimplicial,
};
/// Fill-reducing ordering of the CHOLMOD back ends (Eigen's back ends always use AMD).
/// METIS/NESDIS are nested dissection (Debian's CHOLMOD is built with METIS). kAuto: AMD below
/// kMetisFromParticles particles, METIS from there on (why: resistance_system.cpp).
enum class FillOrdering { kAmd, kMetis, kNesdis, kAuto };
inline constexpr int kMetisFromParticles = 500;
/// The ordering a run of n particles uses (resolves kAuto).
[[nodiscard]] constexpr FillOrdering effective_ordering(FillOrdering ordering, int n) {
  if (ordering != FillOrdering::kAuto) return ordering;
  return n >= kMetisFromParticles ? FillOrdering::kMetis : FillOrdering::kAmd;
}
/// How the Heun corrector solves its system: a fresh factorisation, or conjugate gradients on
/// the corrector matrix preconditioned by the predictor's factor (same pattern, nearby values),
/// falling back to a factorisation when CG does not converge in `corrector_max_iterations`.
/// kPcgReuse goes further: the predictor too solves by PCG with the factor of an EARLIER step
/// while the last PCG needed at most `refactor_iterations` iterations (steps that measure the
/// stress always refactorise, as the by-source split back-substitutes with the factor). A run
/// restarted from a SimulationState then refactorises at once, so it is not bit-identical to the
/// uninterrupted run (it agrees to the PCG tolerance); kFactorize and kPcg restart exactly.
/// kCgJacobi needs no factor at all between outputs: both Heun solves run conjugate gradients
/// preconditioned with the inverses of the 6x6 diagonal blocks (O(N) per iteration, an
/// iteration count that barely grows with N), warm-started from the previous solve; steps that
/// measure the stress factorise (the by-source split back-substitutes), and a CG that does not
/// converge in `jacobi_max_iterations` falls back to a factorisation. Its cost per step is
/// linear in N; below a few thousand particles kPcgReuse is faster (bench_sim_study scaling).
/// Restarts agree to the CG tolerance, not bit for bit (the warm start is not saved).
enum class CorrectorSolve { kFactorize, kPcg, kPcgReuse, kCgJacobi };
/// Resistance of a touching pair (its "contact dashpot"). kLubrication: the lubrication block at
/// h = 0 (squeeze 1/delta, shear ln(1/delta)), so the resistance is continuous across contact
/// (docs/physics.md §8.1). kLfdem: LF_DEM's model with a positive `contact_relaxation_time` tau
/// (LF_DEM ContactDashpot::setDashpotResistanceCoeffs): the squeeze coefficient is 4 kn tau in
/// place of 1/delta (so the normal relaxation time of a unit pair is tau), the shear
/// coefficients stay ln(1/delta); the resistance then drops by (1/delta)/(4 kn tau) on contact.
enum class ContactDashpot { kLubrication, kLfdem };
/// How the lubrication stress of a non-touching pair is measured (the dynamics is the same):
/// kVirial, (1/V) r (x) F with the centre distance |r| as lever arm (the power conjugate of the
/// integrated forces); kStresslet, the explicit Jeffrey stresslet R_SU (U - U_inf) + R_SE:E_inf
/// as LF_DEM computes it, i.e. the virial times (a_i + a_j)/|r| for the velocity part and its
/// square for the imposed-strain part (tests/sim/stresslet_test.cpp shows the identity).
enum class LubricationStress { kVirial, kStresslet };
/// How the tangential springs of sticking contacts enter a step. kExplicit (LF_DEM's scheme):
/// with their force at the step's start; the step is then bounded by their relaxation time
/// ~ (tangential resistance ~ 2)/(kt abar), about 4e-5 strain at rate-scaled kn = 1e5, through
/// the sliding-velocity limit of dt (measured at N = 60, gammadot = 5: 2830 steps per strain
/// at kn = 1e4, 13080 at 1e5, 2590 at 1e5 with kt = 0.05 kn). kImplicit: with their force at
/// the step's END, linearised — F_t + kt abar dt v_t for the velocities being solved for
/// (pair_forces.hpp tangential_stiffness), i.e. backward Euler for the spring (the theta
/// method with theta = dt_guess/dt >= 1 for both Heun solves, dt_guess = the step bound halved
/// to just above 1.25 x the last step, so the scheme is stable at any kt dt). Sliding and
/// frictionless contacts stay explicit (their tangential force is the cap or zero). The
/// measured stress uses the same end-of-step spring forces as the velocities it is measured
/// with (force balance holds per particle). Measured (N = 60, phi = 0.51, gammadot = 5,
/// kn = 1e5, 3 strain, dev build): 3490 steps per strain instead of 13080 and 21 CPU-s instead
/// of 34; but the matrix then carries kt abar dt ~ 10-100 x the tangential lubrication on
/// every sticking contact and changes as contacts stick and slide, so a stale factor
/// preconditions it badly (20 PCG iterations per solve, kPcgReuse refactorises at nearly every
/// step) and block-Jacobi CG needs 95 iterations instead of 42. At N = 500, where a
/// factorisation costs several steps, that loses the gain: kExplicit stays the default.
enum class TangentialSprings { kExplicit, kImplicit };

[[nodiscard]] std::string_view to_string(FrictionModel model);
[[nodiscard]] std::string_view to_string(LinearSolver solver);
[[nodiscard]] Expected<FrictionModel> parse_friction_model(std::string_view text);
[[nodiscard]] Expected<LinearSolver> parse_linear_solver(std::string_view text);
[[nodiscard]] std::string_view to_string(FillOrdering ordering);
[[nodiscard]] Expected<FillOrdering> parse_ordering(std::string_view text);
[[nodiscard]] std::string_view to_string(CorrectorSolve corrector);
[[nodiscard]] Expected<CorrectorSolve> parse_corrector(std::string_view text);
[[nodiscard]] std::string_view to_string(ContactDashpot dashpot);
[[nodiscard]] Expected<ContactDashpot> parse_dashpot(std::string_view text);
[[nodiscard]] std::string_view to_string(LubricationStress stress);
[[nodiscard]] Expected<LubricationStress> parse_lubrication_stress(std::string_view text);
[[nodiscard]] std::string_view to_string(TangentialSprings springs);
[[nodiscard]] Expected<TangentialSprings> parse_tangential_springs(std::string_view text);

struct SimulationParams {
  // --- system (docs/physics.md §6.2) ---
  int n_particles = 500;            ///< N, number of spheres, in [2, 1e6]
  double volume_fraction = 0.51;    ///< phi, in (0, 0.70)
  double size_ratio = 1.4;          ///< large radius / small radius, in [1, 10]
  double large_volume_share = 0.5;  ///< share of phi carried by the large spheres, in [0, 1]
  std::uint64_t seed = 1;           ///< RNG seed of the initial packing (recorded in provenance)

  // --- contact model (docs/physics.md §6.4) ---
  FrictionModel friction = FrictionModel::kCriticalLoad;
  double friction_coefficient = 1.0;  ///< mu, in [0, 1e3]
  double critical_load = 1.0;         ///< F_CL in force units F (1 when F = F_CL), in [0, 1e6]
  /// kn [F/a, or 6 pi eta0 a gammadot], in (0, 1e9]. Default 5e4 (rate-scaled): the stiffness
  /// study at the seed's point (bench/stiffness_study.sh, data/sim/README.md) gives a largest
  /// overlap of 1.7 % of abar and a read-off eta_H within its standard error of kn = 1e5, at
  /// 68 CPU-s per unit strain at N = 500, 0.1 gammadot0 (1e4: 6.3 %, 36 CPU-s).
  double normal_stiffness = 5.0e4;
  /// Automatic stiffness (LF_DEM's auto_determine_knkt, kept to the pre-shear): when > 0, kn is
  /// adjusted during every `equilibration_strain` towards the stiffness whose largest overlap
  /// (per output, averaged over 0.1 strain) is this fraction of abar, assuming overlap ~ 1/kn;
  /// then frozen for the measured strain (so the measurement has one kn; summary.json
  /// steady[].kn and run.kn record it). 0 = kn fixed; else in (0, 0.2]. The tangential kt
  /// follows kn (kt_ratio).
  double overlap_target = 0.0;
  double tangential_stiffness_ratio = 0.5;  ///< kt/kn, in (0, 10]
  StiffnessScaling stiffness_scaling = StiffnessScaling::kRate;
  ContactDashpot dashpot = ContactDashpot::kLubrication;  ///< see ContactDashpot
  /// tau of ContactDashpot::kLfdem, in (0, 1]: in strain (time x |gammadot|, LF_DEM's "h") with
  /// rate scaling, in 1/gammadot0 with fixed kn; unused with kLubrication.
  double contact_relaxation_time = 1.0e-3;

  // --- repulsion (docs/physics.md §6.5) F_R = F_0 a_red exp(-h/lambda), a_red = a_i a_j/(a_i+a_j)
  // ---
  bool repulsion = false;        ///< add the electrostatic-like repulsion
  double repulsive_force = 1.0;  ///< F_0 in force units F, in (0, 1e6]
  double debye_length = 0.02;    ///< lambda [a], in (0, 1]; the force is cut at 20 lambda

  // --- hydrodynamics (docs/physics.md §6.3) ---
  LubricationModel lubrication = LubricationModel::kTangential;
  double lubrication_regularization = 1.0e-3;  ///< delta [reduced gap], in (0, 0.1]
  double lubrication_cutoff = 0.5;             ///< lubrication acts for reduced gap < this, (0, 1)
  double drag_coefficient = 1.0;  ///< scales the one-body drag (LF_DEM sd_coeff), (0, 1]
  LubricationStress lubrication_stress = LubricationStress::kVirial;  ///< see LubricationStress

  // --- integration (docs/physics.md §6.3, §8.4) ---
  double max_displacement = 2.0e-3;  ///< disp_max [a] per step, in (0, 0.1]
  double dt_max = 1.0e-1;            ///< largest step [1/gammadot0 x |gammadot|, i.e. strain], > 0
  double dt_min = 1.0e-9;            ///< a step below this [strain] is an Error (step collapse)
  TangentialSprings tangential_springs = TangentialSprings::kExplicit;  ///< see the enum
  double verlet_skin = 0.25;  ///< neighbour-list skin [a], in (0, 5] (why: resistance_system.cpp)
  LinearSolver solver = LinearSolver::kCholmodSupernodal;
  FillOrdering ordering = FillOrdering::kAuto;  ///< CHOLMOD fill-reducing ordering
  CorrectorSolve corrector =
      CorrectorSolve::kPcgReuse;        ///< see CorrectorSolve; measured in resistance_system.cpp
  double corrector_tolerance = 1.0e-6;  ///< PCG: relative residual |b - R x|/|b|, in (0, 0.1]
  int corrector_max_iterations = 30;    ///< PCG: iterations before refactorising, in [1, 1000]
  int refactor_iterations = 8;  ///< kPcgReuse: refactorise after a PCG of more iterations, >= 1
  int jacobi_max_iterations = 2000;  ///< kCgJacobi: CG iterations before factorising, [1, 1e5]
  /// Threads for the CG loops (symmetric product, block-Jacobi, dot products; all of kCgJacobi's
  /// solve, the products of kPcg/kPcgReuse — their triangular solves stay serial), by OpenMP
  /// when the build has it (else serial), in [1, 256]. Results then depend on the thread count
  /// at round-off level (reduction order), not on the machine's load.
  int threads = 1;
  double overlap_warning = 0.05;  ///< warn when max overlap/abar exceeds this, in (0, 1)

  [[nodiscard]] Status validate() const;
  /// Radius of the large species [a].
  [[nodiscard]] double large_radius() const { return size_ratio; }
};

}  // namespace shearrev::sim
