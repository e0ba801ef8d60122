#pragma once
/// Pair force laws of the critical-load model, one small evaluator each (docs/physics.md §6.3–6.5).
///
/// Conventions: a pair is (i, j); r = x_j - x_i is the minimum-image separation (box.hpp),
/// n = r/|r| points from i to j. Forces returned are those ON PARTICLE i; particle j feels the
/// opposite force (every law here conserves momentum). Reduced units (units.hpp): resistances
/// in 6 pi eta0 a^k, forces in F, lengths in a.
///
/// The evaluators are chosen once at setup (templates in the pair loop): a disabled law is not
/// evaluated and costs no branch per pair.
#include <algorithm>
#include <array>
#include <cmath>

#include "sim/box.hpp"

namespace shearrev::sim {

/// Geometry of one pair, computed once per pair per force evaluation.
struct PairGeometry {
  Vec3 r;              ///< x_j - x_i [a] (minimum image)
  Vec3 n;              ///< unit vector i -> j
  double distance;     ///< |r| [a]
  double ai, aj;       ///< radii [a]
  double abar;         ///< (a_i + a_j)/2 [a]
  double gap;          ///< surface gap h = |r| - a_i - a_j [a]; < 0 means overlap (contact)
  double reduced_gap;  ///< xi = |r|/abar - 2 = h/abar
};

inline PairGeometry make_pair_geometry(const Vec3& r, double ai, double aj) {
  PairGeometry g;
  g.r = r;
  g.distance = norm(r);
  g.n = (1.0 / g.distance) * r;
  g.ai = ai;
  g.aj = aj;
  g.abar = 0.5 * (ai + aj);
  g.gap = g.distance - ai - aj;
  g.reduced_gap = g.gap / g.abar;
  return g;
}

/// Row-major 6x6 block acting on (U_x, U_y, U_z, Omega_x, Omega_y, Omega_z).
using Block6 = std::array<double, 36>;

/// The 12 x 12 pair resistance in three 6x6 blocks: R11 (i,i), R12 (i,j), R22 (j,j); R21 = R12^T.
struct PairResistance {
  Block6 r11{};
  Block6 r12{};
  Block6 r22{};
};

/// Jeffrey–Onishi leading-order lubrication (Jeffrey & Onishi, JFM 139, 261 (1984); Jeffrey,
/// Phys. Fluids A 4, 16 (1992)), as LF_DEM keeps it (docs/physics.md §6.3): squeeze terms XA scale
/// as 1/(xi + delta), shear/pump terms YA, YB, YC as ln(1/(xi + delta)) (clipped at 0).
///
/// Resistance form (JO eq. 1.6): for the pair, (F_a, T_a) = -sum_b R^{ab} (U_b, Omega_b) with
///   A^{ab} = XA_ab nn + YA_ab (I - nn),   B^{ab}_{ik} = YB_ab eps_{ikl} n_l (torque on a from
///   translation of b),  Btilde^{ab} = (B^{ba})^T,  C^{ab} = YC_ab (I - nn)  (XC neglected).
/// Normalisation in units of 6 pi eta0 (LF_DEM's `calcLubConstants`): A_aa by a_a, A_ab by abar;
/// B_aa by (2/3) a_a^2, B_ab by (a_a + a_b)^2/6; C_aa by (4/3) a_a^3, C_ab by (a_a + a_b)^3/6.
/// With these, A and B annihilate uniform translation exactly and rigid rotation of a touching
/// pair exactly (tested), so the pair force depends only on the relative motion.
/// Checked against LF_DEM's LubricationCoefficients (ryseto/LF_DEM): its cross terms use
/// ro = a_i + a_j (cYB[1] = ro^2/6 (-4/(1+l)^2) g2_YB = -B_11, cYC[1] = ro^3/6 g4_YC), i.e. the
/// (a_i + a_j)^k/6 kept here; docs/physics.md's "abar^2/6" would make a large-large pair 4x (YB) or
/// 8x (YC) too weak relative to LF_DEM. Test: LargeLargeAndMixedPrefactorsFollowLfDemsRoScaling.
struct LubricationLaw {
  struct Params {
    double regularization = 1.0e-3;  ///< delta
    double cutoff = 0.5;             ///< lubrication acts while xi < cutoff
    bool tangential = true;          ///< keep YA, YB, YC (LF_DEM "tangential" model)
    /// Squeeze coefficient of a touching pair (xi < 0) in place of 1/delta, when > 0: LF_DEM's
    /// contact dashpot 4 kn tau (params.hpp ContactDashpot::kLfdem). 0: lubrication at h = 0.
    double contact_squeeze = 0.0;
  };
  Params params;

  // Coefficient functions g(lambda), lambda = a_j / a_i (docs/physics.md §6.3 table).
  static double g1_xa(double l) { return 2.0 * l * l / std::pow(1.0 + l, 3); }
  static double g2_ya(double l) {
    return (4.0 / 15.0) * l * (2.0 + l + 2.0 * l * l) / std::pow(1.0 + l, 3);
  }
  static double g2_yb(double l) { return -0.2 * l * (4.0 + l) / std::pow(1.0 + l, 2); }
  static double g2_yc(double l) { return 0.4 * l / (1.0 + l); }
  static double g4_yc(double l) { return 0.8 * l * l / std::pow(1.0 + l, 4); }

  /// Squeeze factor 1/(xi + delta) and shear factor ln(1/(xi + delta)) (>= 0). A contact
  /// (xi < 0) uses the values at contact, so the contact dashpot equals lubrication at h = 0,
  /// unless params.contact_squeeze replaces its squeeze factor.
  void gap_factors(double reduced_gap, double& squeeze, double& shear) const {
    const double x = std::max(reduced_gap, 0.0) + params.regularization;
    squeeze = 1.0 / x;
    shear = squeeze > 1.0 ? std::log(squeeze) : 0.0;
    if (reduced_gap < 0.0 && params.contact_squeeze > 0.0) squeeze = params.contact_squeeze;
  }

  /// Scalar resistance functions of the pair, in units of 6 pi eta0 a^k.
  struct Scalars {
    double xa = 0.0;                ///< XA11 = -XA12 = XA22
    double ya = 0.0;                ///< YA11 = -YA12 = YA22
    double yb11 = 0.0, yb21 = 0.0;  ///< YB12 = -YB11, YB22 = -YB21
    double yc11 = 0.0, yc12 = 0.0, yc22 = 0.0;
  };
  [[nodiscard]] Scalars scalars(const PairGeometry& g) const {
    double squeeze = 0.0;
    double shear = 0.0;
    gap_factors(g.reduced_gap, squeeze, shear);
    const double l = g.aj / g.ai;
    const double il = 1.0 / l;
    Scalars s;
    s.xa = g.ai * g1_xa(l) * squeeze;
    if (!params.tangential) return s;
    s.ya = g.ai * g2_ya(l) * shear;
    s.yb11 = (2.0 / 3.0) * g.ai * g.ai * g2_yb(l) * shear;
    s.yb21 = (2.0 / 3.0) * g.aj * g.aj * g2_yb(il) * shear;
    s.yc11 = (4.0 / 3.0) * g.ai * g.ai * g.ai * g2_yc(l) * shear;
    s.yc22 = (4.0 / 3.0) * g.aj * g.aj * g.aj * g2_yc(il) * shear;
    const double ro = g.ai + g.aj;
    s.yc12 = ro * ro * ro / 6.0 * g4_yc(l) * shear;
    return s;
  }

  /// The pair resistance blocks (units of 6 pi eta0).
  [[nodiscard]] PairResistance evaluate(const PairGeometry& g) const {
    const Scalars s = scalars(g);
    PairResistance out;
    const double n[3] = {g.n.x, g.n.y, g.n.z};
    // nx[i][k] = eps_{ikl} n_l  (the matrix of v -> v x n).
    const double nx[3][3] = {{0.0, n[2], -n[1]}, {-n[2], 0.0, n[0]}, {n[1], -n[0], 0.0}};
    for (int i = 0; i < 3; ++i) {
      for (int k = 0; k < 3; ++k) {
        const double nn = n[i] * n[k];
        const double tt = (i == k ? 1.0 : 0.0) - nn;
        const double a = s.xa * nn + s.ya * tt;
        out.r11[i * 6 + k] = a;
        out.r12[i * 6 + k] = -a;
        out.r22[i * 6 + k] = a;
        // B^{ab} (rows Omega_a, cols U_b) = YB_ab nx; Btilde^{ab} = (B^{ba})^T.
        // YB12 = -YB11, YB22 = -YB21.
        out.r11[(3 + i) * 6 + k] = s.yb11 * nx[i][k];
        out.r11[k * 6 + 3 + i] = s.yb11 * nx[i][k];
        out.r22[(3 + i) * 6 + k] = -s.yb21 * nx[i][k];
        out.r22[k * 6 + 3 + i] = -s.yb21 * nx[i][k];
        out.r12[(3 + i) * 6 + k] = -s.yb11 * nx[i][k];  // B^{12}
        out.r12[k * 6 + 3 + i] = s.yb21 * nx[i][k];     // Btilde^{12} = (B^{21})^T
        out.r11[(3 + i) * 6 + 3 + k] = s.yc11 * tt;
        out.r12[(3 + i) * 6 + 3 + k] = s.yc12 * tt;
        out.r22[(3 + i) * 6 + 3 + k] = s.yc22 * tt;
      }
    }
    return out;
  }
};

/// Normal contact spring F_n = kn * abar * overlap (docs/physics.md §6.4), pushing the pair apart.
struct NormalContactLaw {
  struct Params {
    double stiffness = 1.0e4;  ///< kn [F/a] (already rate-scaled by the caller if asked)
  };
  Params params;
  /// Magnitude of the normal spring force (>= 0; 0 when not in contact).
  [[nodiscard]] double evaluate(const PairGeometry& g) const {
    return g.gap < 0.0 ? params.stiffness * g.abar * (-g.gap) : 0.0;
  }
};

/// Tangential laws act on the accumulated tangential displacement xi_t (relative surface
/// displacement of j with respect to i): force on i = +kt * abar * xi_t, capped by the law.
/// `limit` returns the largest supportable |F_t| for a normal spring force fn, or a negative
/// value when the contact must be frictionless (and its history reset).
/// `frictional` is the one test of whether a touching pair counts as frictional (the
/// frictional contact number Z_f).
struct NoFriction {
  static constexpr bool kHasTangential = false;
  [[nodiscard]] double limit(double /*fn*/) const { return -1.0; }
  [[nodiscard]] bool frictional(double /*fn*/) const { return false; }
};
struct CoulombFriction {
  static constexpr bool kHasTangential = true;
  double mu = 1.0;  ///< friction coefficient
  [[nodiscard]] double limit(double fn) const { return mu * fn; }
  [[nodiscard]] bool frictional(double /*fn*/) const { return mu > 0.0; }
};
/// Critical load model (Seto et al. 2013; LF_DEM friction_model 2): friction only while
/// F_n - F_CL > 0, with |F_t| <= mu (F_n - F_CL); below F_CL the tangential history is reset.
struct CriticalLoadFriction {
  static constexpr bool kHasTangential = true;
  double mu = 1.0;             ///< friction coefficient
  double critical_load = 1.0;  ///< F_CL [F]
  [[nodiscard]] double limit(double fn) const {
    const double excess = fn - critical_load;
    return excess > 0.0 ? mu * excess : -1.0;
  }
  [[nodiscard]] bool frictional(double fn) const { return fn > critical_load; }
};

/// Tangential contact spring (docs/physics.md §6.4): force on i = kt abar xi_t for the
/// accumulated tangential displacement xi_t, the torques a_i n x F_t on i and a_j n x F_t on j
/// (the force on j is -F_t, its lever arm -a_j n).
struct TangentialSpringLaw {
  struct Params {
    double stiffness = 5.0e3;  ///< kt [F/a] (already rate-scaled by the caller if asked)
  };
  Params params;
  [[nodiscard]] Vec3 evaluate(const PairGeometry& g, const Vec3& xi_t) const {
    return (params.stiffness * g.abar) * xi_t;
  }
  /// Implicit springs (params.hpp TangentialSprings::kImplicit): the growth over the step of a
  /// sticking contact's force, kt dt abar v_t (tangential_stiffness below is its matrix).
  [[nodiscard]] static Vec3 implicit_growth(const PairGeometry& g, double kt_dt, const Vec3& v_t) {
    return (kt_dt * g.abar) * v_t;
  }
};

/// The contact force of a touching pair, from the normal and tangential spring laws: on i
/// `normal` + `tangential`, on j the opposite.
struct ContactForce {
  double fn = 0.0;  ///< normal spring magnitude [F] (>= 0)
  Vec3 normal;      ///< -fn n [F]
  Vec3 tangential;  ///< F_t on i [F] (zero without friction)
};
template <class Friction>
[[nodiscard]] inline ContactForce contact_force(const NormalContactLaw& normal,
                                                const TangentialSpringLaw& tangential,
                                                const PairGeometry& g, const Vec3& xi_t) {
  ContactForce c;
  c.fn = normal.evaluate(g);
  c.normal = (-c.fn) * g.n;
  if constexpr (Friction::kHasTangential) c.tangential = tangential.evaluate(g, xi_t);
  return c;
}

/// Relative motion of a pair from the non-affine velocities (U', Omega' of i and j) at shear
/// rate gammadot (flow x, gradient z; Omega_inf = (0, gammadot/2, 0)):
/// du = U'_j - U'_i + gammadot r_z e_x (relative velocity of the centres), v = du - w x n with
/// w = a_i (Omega_i + Omega_inf) + a_j (Omega_j + Omega_inf) (relative velocity of the surfaces
/// at the contact point), v_t its tangential part (what the tangential spring integrates).
struct PairKinematics {
  Vec3 du;
  Vec3 v;
  Vec3 v_t;
};
[[nodiscard]] inline PairKinematics pair_kinematics(const PairGeometry& g, const Vec3& ui,
                                                    const Vec3& wi, const Vec3& uj, const Vec3& wj,
                                                    double shear_rate) {
  const Vec3 omega_inf{0.0, 0.5 * shear_rate, 0.0};
  PairKinematics k;
  k.du = uj - ui + Vec3{shear_rate * g.r.z, 0, 0};
  const Vec3 w = g.ai * (wi + omega_inf) + g.aj * (wj + omega_inf);
  k.v = k.du - cross(w, g.n);
  k.v_t = k.v - dot(k.v, g.n) * g.n;
  return k;
}

/// Applies a friction law to a tangential displacement after it was integrated: projects it on
/// the tangent plane, resets it when the law says frictionless, rescales it onto the cap when
/// the contact slides. Returns true when the contact is frictional (|F_t| may be nonzero).
template <class Friction>
inline bool apply_friction_law(const Friction& law, double fn, double kt_abar, const Vec3& n,
                               Vec3& xi_t) {
  xi_t = xi_t - dot(xi_t, n) * n;
  const double cap = law.limit(fn);
  if (cap < 0.0) {
    xi_t = {};
    return false;
  }
  const double ft = kt_abar * norm(xi_t);
  if (ft > cap) xi_t = (cap / ft) * xi_t;
  return true;
}

/// The linearised tangential spring of a sticking contact over a step (implicit springs,
/// params.hpp TangentialSprings::kImplicit): over a step dt the spring force grows by
/// c v_t with c = kt abar dt and v_t = B w the relative surface velocity of the pair,
///   v_t = (I - nn)(U_j - U_i) - (a_i Omega_i + a_j Omega_j) x n,
/// so the generalised force on the pair (force and torque on i, on j) changes by -c B^T B w —
/// the force on i by +c v_t, the torque on i by a_i n x (c v_t), on j the opposite force and
/// a_j n x (c v_t), exactly the spring's laws (pair_forces above, simulation.cpp). Returns
/// c B^T B in the resistance layout (R11, R12, R22 = the (i,i), (i,j), (j,j) 6x6 blocks):
/// symmetric positive semi-definite, zero for uniform translation and for rotations that
/// roll the surfaces without slip. With nx v = v x n:
/// B_i = [-P, -a_i nx], B_j = [P, -a_j nx], P = I - nn, nx^T nx = P, P nx = nx.
[[nodiscard]] inline PairResistance tangential_stiffness(const PairGeometry& g, double c) {
  PairResistance out;
  const double n[3] = {g.n.x, g.n.y, g.n.z};
  const double nx[3][3] = {{0.0, n[2], -n[1]}, {-n[2], 0.0, n[0]}, {n[1], -n[0], 0.0}};
  const double ai = g.ai;
  const double aj = g.aj;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      const double p = (r == k ? 1.0 : 0.0) - n[r] * n[k];
      // Rows u (0..2), omega (3..5); columns the same.
      out.r11[r * 6 + k] = c * p;
      out.r11[r * 6 + 3 + k] = c * ai * nx[r][k];      // (-P)^T (-a_i nx)
      out.r11[(3 + r) * 6 + k] = c * ai * nx[k][r];    // (a_i nx)^T P
      out.r11[(3 + r) * 6 + 3 + k] = c * ai * ai * p;  // a_i^2 nx^T nx
      out.r12[r * 6 + k] = -c * p;                     // (-P)^T P
      out.r12[r * 6 + 3 + k] = c * aj * nx[r][k];      // (-P)^T (-a_j nx)
      out.r12[(3 + r) * 6 + k] = -c * ai * nx[k][r];   // (-a_i nx)^T P
      out.r12[(3 + r) * 6 + 3 + k] = c * ai * aj * p;  // a_i a_j nx^T nx
      out.r22[r * 6 + k] = c * p;
      out.r22[r * 6 + 3 + k] = -c * aj * nx[r][k];    // P^T (-a_j nx)
      out.r22[(3 + r) * 6 + k] = -c * aj * nx[k][r];  // (-a_j nx)^T P
      out.r22[(3 + r) * 6 + 3 + k] = c * aj * aj * p;
    }
  }
  return out;
}

/// Repulsion F_R = F_0 a_red exp(-h/lambda) for h > 0, F_0 a_red at and below contact, with
/// a_red = a_i a_j/(a_i + a_j) (LF_DEM's convention: F_0/2 at contact for unit spheres).
/// Cut at h > 20 lambda (force below 2e-9 F_0 a_red).
struct RepulsionLaw {
  struct Params {
    double amplitude = 1.0;      ///< F_0 [F]
    double debye_length = 0.02;  ///< lambda [a]
  };
  Params params;
  [[nodiscard]] double range() const { return 20.0 * params.debye_length; }
  /// Magnitude of the repulsive force (pushes the pair apart).
  [[nodiscard]] double evaluate(const PairGeometry& g) const {
    const double a_red = g.ai * g.aj / (g.ai + g.aj);
    if (g.gap <= 0.0) return params.amplitude * a_red;
    if (g.gap > range()) return 0.0;
    return params.amplitude * a_red * std::exp(-g.gap / params.debye_length);
  }
};

}  // namespace shearrev::sim
