// The simulator's one pair walk (sim/pair_loop.hpp) against a hand-written walk over the same
// listed pairs: every pair visited exactly once, as near or far by its own distance test, with
// the geometry make_pair_geometry gives; PairReach{} visits exactly the pairs in_history_contact.
#include "sim/pair_loop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace shearrev::sim {
namespace {

struct Packing {
  LeesEdwardsBox box{6.0, 5.0, 7.0};
  std::vector<Vec3> x;
  std::vector<double> a;
  PairList pairs;
};

// 40 spheres of radius 1 or 1.4 placed at random in a sheared box (many overlaps, pairs across
// the Lees–Edwards boundary), every pair listed (an O(N^2) list, so reach decides alone).
Packing random_packing() {
  Packing p;
  p.box.set_strain(0.37);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 40; ++i) {
    p.x.push_back({6.0 * u(rng), 5.0 * u(rng), 7.0 * u(rng)});
    p.a.push_back(i % 3 == 0 ? 1.4 : 1.0);
  }
  for (int i = 0; i < 40; ++i) {
    for (int j = i + 1; j < 40; ++j) {
      p.pairs.first.push_back(i);
      p.pairs.second.push_back(j);
    }
  }
  return p;
}

TEST(PairLoop, VisitsEveryListedPairOnceAsNearOrFarByItsReach) {
  const Packing p = random_packing();
  const PairReach reach{.per_abar = 0.5, .beyond_contact = 0.4};
  std::vector<int> near_count(p.pairs.size(), 0);
  std::vector<int> far_count(p.pairs.size(), 0);
  for_each_pair(
      p.pairs, p.box, p.x, p.a, reach,
      [&](std::size_t k, int i, int j, const PairGeometry& g) {
        ++near_count[k];
        EXPECT_EQ(i, p.pairs.first[k]);
        EXPECT_EQ(j, p.pairs.second[k]);
        const PairGeometry e = make_pair_geometry(p.box.separation(p.x[i], p.x[j]), p.a[i], p.a[j]);
        EXPECT_EQ(g.distance, e.distance);
        EXPECT_EQ(g.gap, e.gap);
        EXPECT_EQ(g.n.x, e.n.x);
        EXPECT_EQ(g.n.z, e.n.z);
      },
      [&](std::size_t k) { ++far_count[k]; });
  int near = 0;
  int far = 0;
  for (std::size_t k = 0; k < p.pairs.size(); ++k) {
    ASSERT_EQ(near_count[k] + far_count[k], 1) << k;
    const int i = p.pairs.first[k];
    const int j = p.pairs.second[k];
    // The reach written out independently: lubrication cutoff in abar, repulsion range in a.
    const double d = norm(p.box.separation(p.x[i], p.x[j]));
    const double abar = 0.5 * (p.a[i] + p.a[j]);
    const bool within = d < abar * 2.5 || d < p.a[i] + p.a[j] + 0.4;
    EXPECT_EQ(near_count[k] == 1, within) << k << " at " << d;
    near += near_count[k];
    far += far_count[k];
  }
  // The packing exercises both branches.
  EXPECT_GT(near, 20);
  EXPECT_GT(far, 200);
}

TEST(PairLoop, ZeroReachVisitsExactlyThePairsInHistoryContact) {
  const Packing p = random_packing();
  std::vector<char> visited(p.pairs.size(), 0);
  for_each_pair(p.pairs, p.box, p.x, p.a, PairReach{},
                [&](std::size_t k, int, int, const PairGeometry& g) {
                  visited[k] = 1;
                  EXPECT_TRUE(in_history_contact(g));
                  EXPECT_LT(g.gap, 1e-12);  // touching, up to round-off
                });
  int touching = 0;
  for (std::size_t k = 0; k < p.pairs.size(); ++k) {
    const int i = p.pairs.first[k];
    const int j = p.pairs.second[k];
    const Vec3 r = p.box.separation(p.x[i], p.x[j]);
    const bool contact = norm(r) < p.a[i] + p.a[j] - 1e-12;
    if (contact) {
      EXPECT_EQ(visited[k], 1) << k;
    }
    touching += visited[k];
  }
  EXPECT_GT(touching, 5);
}

}  // namespace
}  // namespace shearrev::sim
