// The simulator's hydrodynamic stress is the virial (1/V) r (x) F_i of the lubrication force it
// integrates (simulation.cpp). docs/physics.md §6.3 writes the stress as the explicit stresslet sum
// S = R_SU (U - U_inf) + R_SE : E_inf with the Jeffrey (1992) families XG, YG, YH, XM, YM.
// This file builds that explicit stresslet independently, straight from the docs/physics.md table
// of g(lambda) and Jeffrey's tensor forms, and shows the two are the same tensor: for any
// non-affine velocities, rotations and imposed shear, and any size pair, they agree to
// round-off once the lever arm is accounted for — the virial's is the centre distance |r|,
// the stresslet's the contact distance a_i + a_j, so the virial is larger by
// |r|/(a_i + a_j) = 1 + h/(a_i + a_j) (squared for the imposed-strain part). For the pairs that
// carry the stress (h << a) that is no difference; at the cutoff h = 0.5 abar it is 25 %
// (56 % for the strain part) of a force that is 1/(xi + delta) ~ 2 there, against ~1000 at
// contact. The virial is kept because it is the power conjugate of the forces integrated:
// the per-step power balance (simulation_test.cpp) holds to round-off with it.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "sim/pair_forces.hpp"

namespace shearrev::sim {
namespace {

using Mat3 = Eigen::Matrix3d;
using V3 = Eigen::Vector3d;

// docs/physics.md §6.3 coefficient functions (the stresslet families; A/B/C live in
// pair_forces.hpp).
double g1_xg(double l) { return 3.0 * l * l / std::pow(1.0 + l, 3); }
double g2_yg(double l) { return 0.1 * l * (4.0 - l + 7.0 * l * l) / std::pow(1.0 + l, 3); }
double g2_yh(double l) { return 0.1 * l * (2.0 - l) / std::pow(1.0 + l, 2); }
double g5_yh(double l) { return 0.05 * l * l * (1.0 + 7.0 * l) / std::pow(1.0 + l, 2); }
double g1_xm(double l) { return 1.2 * l * l / std::pow(1.0 + l, 3); }
double g4_xm(double l) { return 1.2 * l * l * l / std::pow(1.0 + l, 3); }
double g2_ym(double l) { return 0.24 * l * (1.0 - l + 4.0 * l * l) / std::pow(1.0 + l, 3); }
double g5_ym(double l) {
  return 0.06 * l * l * (7.0 - 10.0 * l + 7.0 * l * l) / std::pow(1.0 + l, 3);
}

/// Two-index resistance function X_ab (a, b in {1, 2}) of one family.
struct Family {
  double f11 = 0, f12 = 0, f21 = 0, f22 = 0;
  [[nodiscard]] double at(int a, int b) const {
    return a == 1 ? (b == 1 ? f11 : f12) : (b == 1 ? f21 : f22);
  }
};

/// Explicit Jeffrey stresslets of spheres 1 (radius a1) and 2 (a2), n from 1 to 2, in units of
/// 6 pi eta0 (Jeffrey's 4 pi, 8 pi and 20 pi/3 normalisations become (2/3) a^2, (4/3) a^3,
/// (10/9) a^3 for the self terms and the same with the mean radius (a1 + a2)/2 for the cross
/// terms, i.e. ro^2/6, ro^3/6, 5 ro^3/36 with ro = a1 + a2 — LF_DEM's calcLubConstants).
/// Like LF_DEM, the isotropic parts (the -delta/3 of Jeffrey's traceless forms) are not removed.
Mat3 explicit_pair_stresslet(double a1, double a2, double squeeze, double shear, const V3& n,
                             const V3 u[2], const V3 w[2], const Mat3& e) {
  const double l = a2 / a1;
  const double il = 1.0 / l;
  const double ro = a1 + a2;
  const double lp1 = 1.0 + l;
  Family xg{(2.0 / 3.0) * a1 * a1 * g1_xg(l), ro * ro / 6.0 * (-4.0 / (lp1 * lp1)) * g1_xg(l),
            ro * ro / 6.0 * (4.0 * l * l / (lp1 * lp1)) * g1_xg(il),
            -(2.0 / 3.0) * a2 * a2 * g1_xg(il)};
  Family yg{(2.0 / 3.0) * a1 * a1 * g2_yg(l), ro * ro / 6.0 * (-4.0 / (lp1 * lp1)) * g2_yg(l),
            ro * ro / 6.0 * (4.0 * l * l / (lp1 * lp1)) * g2_yg(il),
            -(2.0 / 3.0) * a2 * a2 * g2_yg(il)};
  const double c3 = ro * ro * ro / 6.0;
  Family yh{(4.0 / 3.0) * a1 * a1 * a1 * g2_yh(l), c3 * (8.0 / std::pow(lp1, 3)) * g5_yh(l),
            c3 * (8.0 * l * l * l / std::pow(lp1, 3)) * g5_yh(il),
            (4.0 / 3.0) * a2 * a2 * a2 * g2_yh(il)};
  const double cm = 5.0 * ro * ro * ro / 36.0;
  Family xm{(10.0 / 9.0) * a1 * a1 * a1 * g1_xm(l), cm * (8.0 / std::pow(lp1, 3)) * g4_xm(l),
            cm * (8.0 / std::pow(lp1, 3)) * g4_xm(l), (10.0 / 9.0) * a2 * a2 * a2 * g1_xm(il)};
  Family ym{(10.0 / 9.0) * a1 * a1 * a1 * g2_ym(l), cm * (8.0 / std::pow(lp1, 3)) * g5_ym(l),
            cm * (8.0 / std::pow(lp1, 3)) * g5_ym(l), (10.0 / 9.0) * a2 * a2 * a2 * g2_ym(il)};

  const Mat3 nn = n * n.transpose();
  const V3 en = e * n;
  const double nen = n.dot(en);
  Mat3 total = Mat3::Zero();
  for (int a = 1; a <= 2; ++a) {
    Mat3 s = Mat3::Zero();
    for (int b = 1; b <= 2; ++b) {
      const V3& ub = u[b - 1];
      const V3& wb = w[b - 1];
      // G~: X^G n_i n_j n_k U_k + Y^G (n_i U_j + n_j U_i - 2 n_i n_j n_k U_k)
      const Mat3 nu = n * ub.transpose();
      s -= xg.at(a, b) * squeeze * n.dot(ub) * nn +
           yg.at(a, b) * shear * (nu + nu.transpose() - 2.0 * n.dot(ub) * nn);
      // H~: Y^H (n_i (Omega x n)_j + n_j (Omega x n)_i)
      const Mat3 nwn = n * wb.cross(n).transpose();
      s -= yh.at(a, b) * shear * (nwn + nwn.transpose());
      // M: (3/2) X^M n_i n_j (n E n) + (1/2) Y^M (2 n_i (E n)_j + 2 n_j (E n)_i - 4 n_i n_j (n E
      // n))
      const Mat3 nen_m = n * en.transpose();
      s += 1.5 * xm.at(a, b) * squeeze * nen * nn +
           0.5 * ym.at(a, b) * shear * (2.0 * (nen_m + nen_m.transpose()) - 4.0 * nen * nn);
    }
    total += s;
  }
  return total;
}

/// The simulator's path: force on i from the pair blocks with j driven by the relative affine
/// velocity E_inf r (simulation.cpp), then sym(r (x) F_i).
Mat3 virial_pair_stress(const LubricationLaw& lub, const PairGeometry& g, const V3 u[2],
                        const V3 w[2], const Mat3& e) {
  const PairResistance rb = lub.evaluate(g);
  const V3 r(g.r.x, g.r.y, g.r.z);
  const V3 er = e * r;
  double wi[6] = {u[0].x(), u[0].y(), u[0].z(), w[0].x(), w[0].y(), w[0].z()};
  double wj[6] = {u[1].x() + er.x(), u[1].y() + er.y(), u[1].z() + er.z(),
                  w[1].x(),          w[1].y(),          w[1].z()};
  V3 f = V3::Zero();
  for (int row = 0; row < 3; ++row) {
    for (int c = 0; c < 6; ++c) f(row) -= rb.r11[row * 6 + c] * wi[c] + rb.r12[row * 6 + c] * wj[c];
  }
  const Mat3 rf = r * f.transpose();
  return 0.5 * (rf + rf.transpose());
}

struct Case {
  double a1, a2;
};
class StressletEquivalence : public ::testing::TestWithParam<Case> {};

TEST_P(StressletEquivalence, VirialOfTheLubricationForceIsTheExplicitJeffreyStressletSum) {
  const Case c = GetParam();
  const LubricationLaw lub{};
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto random_vec = [&] { return V3(gauss(rng), gauss(rng), gauss(rng)); };
  for (double xi : {1e-4, 1e-3, 1e-2, 0.1, 0.4}) {
    for (int trial = 0; trial < 20; ++trial) {
      const V3 dir = random_vec().normalized();
      const double abar = 0.5 * (c.a1 + c.a2);
      const V3 rv = abar * (2.0 + xi) * dir;
      const PairGeometry g = make_pair_geometry({rv.x(), rv.y(), rv.z()}, c.a1, c.a2);
      const V3 u[2] = {random_vec(), random_vec()};
      const V3 w[2] = {random_vec(), random_vec()};
      // Simple shear u = gammadot z e_x (units.hpp): E_xz = E_zx = gammadot/2.
      const double gammadot = gauss(rng);
      Mat3 e = Mat3::Zero();
      e(0, 2) = e(2, 0) = 0.5 * gammadot;
      double squeeze = 0.0;
      double shear = 0.0;
      lub.gap_factors(g.reduced_gap, squeeze, shear);
      const V3 zero[2] = {V3::Zero(), V3::Zero()};
      const Mat3 from_motion =
          explicit_pair_stresslet(c.a1, c.a2, squeeze, shear, dir, u, w, Mat3::Zero());
      const Mat3 from_strain =
          explicit_pair_stresslet(c.a1, c.a2, squeeze, shear, dir, zero, zero, e);
      const Mat3 virial = virial_pair_stress(lub, g, u, w, e);
      // The only difference: the virial's lever arm is |r|, the stresslet's a1 + a2 (once for
      // the particles' motion; twice for the imposed strain, whose relative velocity E r also
      // grows with |r|). Agreement is then exact to round-off, for every family and size pair.
      const double lever = g.distance / (c.a1 + c.a2);
      const Mat3 expected = lever * from_motion + lever * lever * from_strain;
      ASSERT_GT(expected.norm(), 0.0);
      EXPECT_LT((virial - expected).norm(), 1e-12 * expected.norm())
          << "a1 " << c.a1 << " a2 " << c.a2 << " xi " << xi << " trial " << trial;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(SizePairs, StressletEquivalence,
                         ::testing::Values(Case{1.0, 1.0}, Case{1.0, 1.4}, Case{1.4, 1.0},
                                           Case{1.4, 1.4}, Case{1.0, 3.0}));

}  // namespace
}  // namespace shearrev::sim
