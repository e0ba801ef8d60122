// Pair force laws: Jeffrey–Onishi reference values, symmetry, momentum conservation, rigid-body
// invariance, and the friction laws (CLM switch at F_CL, cap mu (F_n - F_CL), Coulomb cap).
#include "sim/pair_forces.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <utility>

namespace shearrev::sim {
namespace {

Eigen::Matrix<double, 12, 12> full_matrix(const PairResistance& b) {
  Eigen::Matrix<double, 12, 12> m;
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      m(r, c) = b.r11[r * 6 + c];
      m(r, 6 + c) = b.r12[r * 6 + c];
      m(6 + r, c) = b.r12[c * 6 + r];
      m(6 + r, 6 + c) = b.r22[r * 6 + c];
    }
  }
  return m;
}

PairGeometry geometry_at_gap(double ai, double aj, double reduced_gap, Vec3 direction) {
  const double abar = 0.5 * (ai + aj);
  const double d = abar * (2.0 + reduced_gap);
  const Vec3 n = (1.0 / norm(direction)) * direction;
  return make_pair_geometry(d * n, ai, aj);
}

TEST(LubricationLaw, ReproducesTheJeffreyOnishiTableForEqualSpheres) {
  // docs/physics.md §6.3 table (delta = 1e-3, units of 6 pi eta0 a); printed to 4-5 digits.
  const LubricationLaw lub{};
  const struct {
    double xi, xa11, ya11;
  } table[] = {{0.5, 0.499, 0.1152},
               {0.1, 2.4752, 0.3821},
               {0.01, 22.727, 0.7516},
               {0.001, 125.0, 1.0358},
               {0.0, 250.0, 1.1513}};
  for (const auto& row : table) {
    const auto s = lub.scalars(geometry_at_gap(1.0, 1.0, row.xi, {1, 0, 0}));
    EXPECT_NEAR(s.xa, row.xa11, 5e-4 * row.xa11) << "xi = " << row.xi;
    EXPECT_NEAR(s.ya, row.ya11, 5e-4 * row.ya11) << "xi = " << row.xi;
  }
}

TEST(LubricationLaw, CoefficientFunctionsMatchTheTableForSizeRatio14) {
  // docs/physics.md §6.3, columns lambda = 1.4 and 1/1.4 (6 digits printed).
  EXPECT_NEAR(LubricationLaw::g1_xa(1.4), 0.283565, 1e-6);
  EXPECT_NEAR(LubricationLaw::g1_xa(1 / 1.4), 0.202546, 1e-6);
  EXPECT_NEAR(LubricationLaw::g2_ya(1.4), 0.197685, 1e-6);
  EXPECT_NEAR(LubricationLaw::g2_yb(1.4), -0.2625, 1e-6);
  EXPECT_NEAR(LubricationLaw::g2_yb(1 / 1.4), -0.229167, 1e-6);
  EXPECT_NEAR(LubricationLaw::g2_yc(1.4), 0.233333, 1e-6);
  EXPECT_NEAR(LubricationLaw::g4_yc(1.4), 0.047261, 1e-6);
}

TEST(LubricationLaw, SqueezeForceIsTheClassicalTwoSphereResult) {
  // F = 6 pi eta0 a (1/4) V/(h/a + delta): closing at unit speed along n gives XA * 1.
  const LubricationLaw lub{};
  const auto g = geometry_at_gap(1.0, 1.0, 0.02, {0.3, -0.5, 0.8});
  const auto m = full_matrix(lub.evaluate(g));
  Eigen::Matrix<double, 12, 1> v = Eigen::Matrix<double, 12, 1>::Zero();
  v.segment<3>(6) = -Eigen::Vector3d(g.n.x, g.n.y, g.n.z);  // j approaches i
  const Eigen::Matrix<double, 12, 1> f = -m * v;
  const double expected = 0.25 / (0.02 + 1e-3);
  EXPECT_NEAR(-f.segment<3>(0).dot(Eigen::Vector3d(g.n.x, g.n.y, g.n.z)), expected,
              1e-12 * expected);
}

class PairMatrixProperties : public ::testing::TestWithParam<std::pair<double, double>> {};

TEST_P(PairMatrixProperties, IsSymmetricPositiveSemidefiniteAndConservesMomentum) {
  const auto [ai, aj] = GetParam();
  const LubricationLaw lub{};
  for (double xi : {0.0, 1e-3, 0.05, 0.3, 0.49}) {
    const auto g = geometry_at_gap(ai, aj, xi, {0.2, 0.7, -0.4});
    const auto m = full_matrix(lub.evaluate(g));
    EXPECT_LT((m - m.transpose()).norm(), 1e-12 * m.norm());
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> es(m);
    // PSD up to round-off relative to the largest eigenvalue.
    EXPECT_GT(es.eigenvalues().minCoeff(), -1e-10 * es.eigenvalues().maxCoeff()) << xi;
    // Uniform translation produces no force or torque (momentum conservation, F_i = -F_j).
    for (int k = 0; k < 3; ++k) {
      Eigen::Matrix<double, 12, 1> v = Eigen::Matrix<double, 12, 1>::Zero();
      v(k) = 1.0;
      v(6 + k) = 1.0;
      EXPECT_LT((m * v).norm(), 1e-12 * m.norm()) << xi;
    }
    // Any velocity: forces on i and j are opposite.
    Eigen::Matrix<double, 12, 1> v;
    for (int k = 0; k < 12; ++k) v(k) = std::sin(1.0 + 3.0 * k);
    const Eigen::Matrix<double, 12, 1> f = -m * v;
    EXPECT_LT((f.segment<3>(0) + f.segment<3>(6)).norm(), 1e-12 * f.norm()) << xi;
  }
}

TEST_P(PairMatrixProperties, RigidRotationOfATouchingPairProducesNoForceOrTorque) {
  // At contact (|r| = a_i + a_j) the leading-order blocks annihilate rigid rotation exactly;
  // this pins the signs and normalisations of YB and YC for unequal spheres.
  const auto [ai, aj] = GetParam();
  const LubricationLaw lub{};
  const Vec3 n0{0.3, -0.2, 0.9};
  const auto g = geometry_at_gap(ai, aj, 0.0, n0);
  const auto m = full_matrix(lub.evaluate(g));
  const Eigen::Vector3d n(g.n.x, g.n.y, g.n.z);
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d omega = Eigen::Vector3d::Zero();
    omega(k) = 1.0;
    // Rotation about particle i's centre: U_i = 0, U_j = omega x r.
    Eigen::Matrix<double, 12, 1> v = Eigen::Matrix<double, 12, 1>::Zero();
    v.segment<3>(3) = omega;
    v.segment<3>(6) = omega.cross((ai + aj) * n);
    v.segment<3>(9) = omega;
    EXPECT_LT((m * v).norm(), 1e-10 * m.norm()) << "axis " << k;
  }
}

INSTANTIATE_TEST_SUITE_P(SizePairs, PairMatrixProperties,
                         ::testing::Values(std::pair(1.0, 1.0), std::pair(1.0, 1.4),
                                           std::pair(1.4, 1.0), std::pair(1.4, 1.4)));

TEST(LubricationLaw, NormalModelKeepsOnlyTheSqueezeTerm) {
  const LubricationLaw lub{{.tangential = false}};
  const auto s = lub.scalars(geometry_at_gap(1.0, 1.4, 0.01, {1, 0, 0}));
  EXPECT_GT(s.xa, 0.0);
  EXPECT_EQ(s.ya, 0.0);
  EXPECT_EQ(s.yc11, 0.0);
}

TEST(CriticalLoadFriction, IsFrictionlessBelowTheCriticalLoadAndResetsTheHistory) {
  const CriticalLoadFriction law{.mu = 1.0, .critical_load = 1.0};
  const Vec3 n{0, 0, 1};
  Vec3 xi{0.01, 0.02, 0.0};
  EXPECT_FALSE(apply_friction_law(law, 0.999, 100.0, n, xi));
  EXPECT_EQ(xi.x, 0.0);
  EXPECT_EQ(xi.y, 0.0);
  // Exactly at F_CL the excess is zero: still frictionless (friction needs F_n - F_CL > 0).
  xi = {0.01, 0.0, 0.0};
  EXPECT_FALSE(apply_friction_law(law, 1.0, 100.0, n, xi));
  EXPECT_EQ(xi.x, 0.0);
}

TEST(CriticalLoadFriction, CapsTheTangentialForceAtMuTimesTheExcessLoad) {
  const CriticalLoadFriction law{.mu = 0.5, .critical_load = 1.0};
  const Vec3 n{0, 0, 1};
  const double kt_abar = 100.0;
  Vec3 xi{0.03, 0.04, 0.0};  // |F_t| = 5 before the cap
  EXPECT_TRUE(apply_friction_law(law, 3.0, kt_abar, n, xi));
  EXPECT_NEAR(kt_abar * norm(xi), 0.5 * (3.0 - 1.0), 1e-12);  // cap mu (F_n - F_CL) = 1
  EXPECT_NEAR(xi.x / xi.y, 0.75, 1e-12);                      // direction kept
  // Below the cap the contact sticks: unchanged.
  Vec3 small{0.001, 0.0, 0.0};
  EXPECT_TRUE(apply_friction_law(law, 3.0, kt_abar, n, small));
  EXPECT_EQ(small.x, 0.001);
}

TEST(CoulombFriction, CapsAtMuTimesTheNormalForceAndProjectsOnTheTangentPlane) {
  const CoulombFriction law{.mu = 1.0};
  const Vec3 n{1, 0, 0};
  Vec3 xi{0.5, 0.1, 0.0};  // normal component must be removed
  EXPECT_TRUE(apply_friction_law(law, 2.0, 10.0, n, xi));
  EXPECT_EQ(xi.x, 0.0);
  EXPECT_NEAR(10.0 * norm(xi), 1.0, 1e-12);  // |F_t| = 1 < mu F_n = 2: sticks at 10*0.1
  Vec3 big{0.0, 1.0, 0.0};
  EXPECT_TRUE(apply_friction_law(law, 2.0, 10.0, n, big));
  EXPECT_NEAR(10.0 * norm(big), 2.0, 1e-12);
}

TEST(RepulsionLaw, DecaysExponentiallyAndIsConstantInContact) {
  const RepulsionLaw rep{{.amplitude = 1.0, .debye_length = 0.02}};
  const auto g = [](double gap) { return make_pair_geometry({2.0 + gap, 0, 0}, 1.0, 1.0); };
  EXPECT_NEAR(rep.evaluate(g(0.0)), 0.5, 1e-15);  // F_0 a_red, a_red = 1/2
  EXPECT_NEAR(rep.evaluate(g(-0.01)), 0.5, 1e-15);
  EXPECT_NEAR(rep.evaluate(g(0.02)), 0.5 * std::exp(-1.0), 1e-15);
  EXPECT_EQ(rep.evaluate(g(0.5)), 0.0);  // beyond 20 lambda
}

TEST(NormalContactLaw, IsKnTimesAbarTimesTheOverlap) {
  const NormalContactLaw spring{{.stiffness = 1e4}};
  const auto g = make_pair_geometry({2.39, 0, 0}, 1.0, 1.4);  // overlap 0.01, abar 1.2
  EXPECT_NEAR(spring.evaluate(g), 1e4 * 1.2 * 0.01, 1e-9);
  EXPECT_EQ(spring.evaluate(make_pair_geometry({2.5, 0, 0}, 1.0, 1.4)), 0.0);
}

}  // namespace
}  // namespace shearrev::sim

namespace shearrev::sim {
namespace {

TEST(LubricationLaw, LargeLargeAndMixedPrefactorsFollowLfDemsRoScaling) {
  // LF_DEM (LubricationCoefficients.cpp) normalises the cross terms with ro = a_i + a_j:
  // XA12 = -(ro/2)(2/(1+l)) g1, YB12 = (ro^2/6)(-4/(1+l)^2) g2_YB, YC12 = (ro^3/6) g4_YC.
  // At equal reduced gap a pair of two large spheres (a = 1.4) is the small pair scaled by
  // a^k: XA, YA by a, YB by a^2, YC by a^3 (NOT by abar^2/6 as docs/physics.md's table reads).
  const LubricationLaw lub{};
  const double a = 1.4;
  const auto small = lub.scalars(geometry_at_gap(1.0, 1.0, 0.01, {1, 0, 0}));
  const auto large = lub.scalars(geometry_at_gap(a, a, 0.01, {1, 0, 0}));
  EXPECT_NEAR(large.xa, a * small.xa, 1e-12 * large.xa);
  EXPECT_NEAR(large.ya, a * small.ya, 1e-12 * large.ya);
  EXPECT_NEAR(large.yb11, a * a * small.yb11, 1e-12 * std::abs(large.yb11));
  EXPECT_NEAR(large.yc11, a * a * a * small.yc11, 1e-12 * large.yc11);
  EXPECT_NEAR(large.yc12, a * a * a * small.yc12, 1e-12 * large.yc12);
  // Mixed pair (1, 1.4), LF_DEM's formulas written out with l = 1.4, ro = 2.4.
  const auto mixed = lub.scalars(geometry_at_gap(1.0, a, 0.01, {0, 0, 1}));
  double squeeze = 0, shear = 0;
  lub.gap_factors(0.01, squeeze, shear);
  const double l = a, ro = 1.0 + a;
  EXPECT_NEAR(mixed.xa, (ro / 2) * (2 / (1 + l)) * LubricationLaw::g1_xa(l) * squeeze, 1e-12);
  EXPECT_NEAR(mixed.yc12, ro * ro * ro / 6 * LubricationLaw::g4_yc(l) * shear, 1e-12);
  EXPECT_NEAR(-mixed.yb11,
              (ro * ro / 6) * (-4 / ((1 + l) * (1 + l))) * LubricationLaw::g2_yb(l) * shear, 1e-12);
}

}  // namespace
}  // namespace shearrev::sim

namespace shearrev::sim {
namespace {

TEST(TangentialStiffness, IsTheLinearisedSpringForceOfTheRelativeSurfaceMotion) {
  // Over a step dt the tangential spring (force on i = kt abar xi_t, torque a_i n x F_t, the
  // opposite force and a_j n x F_t on j) grows by c v_t, c = kt abar dt, with v_t the relative
  // surface velocity (U_j - U_i) - (a_i Omega_i + a_j Omega_j) x n projected on the tangent
  // plane (simulation.cpp contact_kinematics, advance_tangential). The block must reproduce that
  // for any motion, and be symmetric with w.K.w = c |v_t|^2 >= 0.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const auto& [ai, aj] : {std::pair{1.0, 1.0}, std::pair{1.0, 1.4}, std::pair{1.4, 1.0}}) {
    for (int trial = 0; trial < 20; ++trial) {
      Vec3 dir{u(rng), u(rng), u(rng)};
      dir = (1.0 / norm(dir)) * dir;
      const PairGeometry g = make_pair_geometry((ai + aj - 0.01) * dir, ai, aj);
      const double c = 3.7;
      const PairResistance k = tangential_stiffness(g, c);
      double wi[6], wj[6];
      for (int q = 0; q < 6; ++q) wi[q] = u(rng), wj[q] = u(rng);
      const Vec3 ui{wi[0], wi[1], wi[2]}, oi{wi[3], wi[4], wi[5]};
      const Vec3 uj{wj[0], wj[1], wj[2]}, oj{wj[3], wj[4], wj[5]};
      Vec3 v = (uj - ui) - cross(ai * oi + aj * oj, g.n);
      v = v - dot(v, g.n) * g.n;
      const Vec3 f = c * v;
      const Vec3 ti = cross(ai * g.n, f);
      const Vec3 tj = cross(aj * g.n, f);
      Eigen::Matrix<double, 12, 1> w;
      for (int q = 0; q < 6; ++q) w(q) = wi[q], w(6 + q) = wj[q];
      const Eigen::Matrix<double, 12, 1> force = -(full_matrix(k) * w);
      double fi[6], fj[6];
      for (int q = 0; q < 6; ++q) fi[q] = force(q), fj[q] = force(6 + q);
      const double expected_i[6] = {f.x, f.y, f.z, ti.x, ti.y, ti.z};
      const double expected_j[6] = {-f.x, -f.y, -f.z, tj.x, tj.y, tj.z};
      for (int q = 0; q < 6; ++q) {
        EXPECT_NEAR(fi[q], expected_i[q], 1e-12) << ai << " " << aj << " " << q;
        EXPECT_NEAR(fj[q], expected_j[q], 1e-12) << ai << " " << aj << " " << q;
      }
      double power = 0.0;  // w.K.w = -(w . force)
      for (int q = 0; q < 6; ++q) power -= wi[q] * fi[q] + wj[q] * fj[q];
      EXPECT_NEAR(power, c * dot(v, v), 1e-12);
      for (int r = 0; r < 6; ++r) {
        for (int q = 0; q < 6; ++q) {
          EXPECT_NEAR(k.r11[r * 6 + q], k.r11[q * 6 + r], 1e-15);
          EXPECT_NEAR(k.r22[r * 6 + q], k.r22[q * 6 + r], 1e-15);
        }
      }
    }
  }
}

}  // namespace
}  // namespace shearrev::sim
