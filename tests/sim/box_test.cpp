// Lees–Edwards box and the cell list against the O(N^2) enumeration.
#include "sim/box.hpp"

#include <gtest/gtest.h>

#include <random>

#include "sim/neighbor_list.hpp"

namespace shearrev::sim {
namespace {

TEST(LeesEdwardsBox, SeparationIsInvariantUnderPeriodicImageShifts) {
  LeesEdwardsBox box(10.0, 11.0, 12.0);
  box.set_strain(0.37);
  const Vec3 a{1.0, 2.0, 3.0};
  const Vec3 b{2.5, 1.5, 4.0};
  const Vec3 r0 = box.separation(a, b);
  for (const Vec3 shift : {Vec3{10, 0, 0}, Vec3{0, -11, 0}, Vec3{-20, 22, 0}}) {
    const Vec3 r = box.separation(a, b + shift);
    EXPECT_NEAR(r.x, r0.x, 1e-12);
    EXPECT_NEAR(r.y, r0.y, 1e-12);
    EXPECT_NEAR(r.z, r0.z, 1e-12);
  }
  // The image above is displaced by the LE shift.
  const Vec3 up = box.separation(a, b + Vec3{box.shift(), 0, 12.0});
  EXPECT_NEAR(up.x, r0.x, 1e-12);
  EXPECT_NEAR(up.z, r0.z, 1e-12);
}

TEST(LeesEdwardsBox, SeesThePairAcrossTheShearedBoundary) {
  LeesEdwardsBox box(10.0, 10.0, 10.0);
  box.set_strain(0.25);  // shift 2.5
  // i near the top, j near the bottom: j's upper image sits at x_j + 2.5, z_j + 10.
  const Vec3 i{5.0, 5.0, 9.5};
  const Vec3 j{3.0, 5.0, 0.5};
  const Vec3 r = box.separation(i, j);
  EXPECT_NEAR(r.x, 0.5, 1e-12);
  EXPECT_NEAR(r.z, 1.0, 1e-12);
  const Vec3 back = box.separation(j, i);
  EXPECT_NEAR(back.x, -0.5, 1e-12);
  EXPECT_NEAR(back.z, -1.0, 1e-12);
  // Wrapping j's image back into the box gives the same particle.
  const Vec3 w = box.wrap(Vec3{j.x + 2.5, j.y, j.z + 10.0});
  EXPECT_NEAR(w.x, j.x, 1e-12);
  EXPECT_NEAR(w.z, j.z, 1e-12);
}

TEST(LeesEdwardsBox, ShiftWrapsForNegativeAndLargeStrains) {
  LeesEdwardsBox box(10.0, 10.0, 10.0);
  box.set_strain(-0.25);
  EXPECT_NEAR(box.shift(), 7.5, 1e-12);
  box.set_strain(3.25);
  EXPECT_NEAR(box.shift(), 2.5, 1e-12);
}

class CellListAgainstBruteForce : public ::testing::TestWithParam<double> {};

TEST_P(CellListAgainstBruteForce, ListsExactlyTheSamePairs) {
  const double strain = GetParam();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double l = 22.0;
  LeesEdwardsBox box(l, l * 1.1, l * 0.9);
  box.set_strain(strain);
  std::vector<Vec3> pos(700);
  std::vector<double> radii(700);
  for (std::size_t k = 0; k < pos.size(); ++k) {
    pos[k] = {u(rng) * box.lx(), u(rng) * box.ly(), u(rng) * box.lz()};
    radii[k] = k % 3 == 0 ? 1.4 : 1.0;
  }
  // Some particles just outside the box (unwrapped states must work too).
  pos[0].z = box.lz() + 0.3;
  pos[1].x = -0.2;
  const NeighborCriterion crit{.reach_per_abar = 0.5, .reach_fixed = 0.4};
  PairList fast;
  PairList slow;
  CellList cells;
  cells.build(pos, radii, box, crit, fast);
  enumerate_pairs_brute_force(pos, radii, box, crit, slow);
  ASSERT_GT(slow.size(), 100u);
  EXPECT_EQ(fast.first, slow.first);
  EXPECT_EQ(fast.second, slow.second);
}

INSTANTIATE_TEST_SUITE_P(Strains, CellListAgainstBruteForce,
                         ::testing::Values(0.0, 0.013, 0.25, 0.5, 0.77, 1.0, -0.31, 12.6));

}  // namespace
}  // namespace shearrev::sim
