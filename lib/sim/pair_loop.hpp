#pragma once
/// The simulator's one walk over the listed pairs (HOOMD's evaluator pattern): every pass of a
/// step (the resistance assembly with its right-hand side, the contacts' kinematics, the
/// friction caps, the stress) is `for_each_pair` with a visitor that calls the force laws of
/// pair_forces.hpp on the pair's geometry, computed here once per pair and pass.
///
/// The passes stay separate walks because each needs the previous one's result at other
/// positions or velocities: the predictor's velocities before the step's length is known, the
/// step's length before the predicted positions exist (simulation.cpp Simulation::step).
#include <algorithm>
#include <cstddef>
#include <span>
#include <utility>

#include "sim/box.hpp"
#include "sim/neighbor_list.hpp"
#include "sim/pair_forces.hpp"

namespace shearrev::sim {

/// Which listed pairs a pass visits: those with |r| < max(abar (2 + per_abar),
/// a_i + a_j + beyond_contact) [a]. {cutoff, repulsion range} is the reach of the lubrication
/// and repulsion laws; {0, 0} the pairs in_history_contact (below).
struct PairReach {
  double per_abar = 0.0;        ///< reduced-gap reach (the lubrication cutoff), >= 0
  double beyond_contact = 0.0;  ///< reach beyond contact [a] (the repulsion range), >= 0
};

/// The tangential history's contact test, |r|^2 < (a_i + a_j)^2: a pair keeps and integrates
/// its history while it holds (PairReach{} visits exactly these pairs). The force laws' test is
/// g.gap < 0 (h = |r| - a_i - a_j); the two differ for pairs at contact to round-off, which
/// happens often enough to matter for the trajectory: with Coulomb friction (N = 60, 0.9
/// strain) using g.gap < 0 here as well moved eta_r by 1e-6 after 0.05 strain and the smallest
/// step by 0.3 % at the end (chaos, not a bias). Kept as it was so that the trajectories stay
/// those of the earlier code.
inline bool in_history_contact(const PairGeometry& g) {
  const double c = g.ai + g.aj;
  return dot(g.r, g.r) < c * c;
}

/// Calls near(p, i, j, g) for every listed pair p = (i, j) within `reach` at positions x (box
/// strain as set on `box`), with its PairGeometry, and far(p) for the other listed pairs.
template <class Near, class Far>
void for_each_pair(const PairList& pairs, const LeesEdwardsBox& box, std::span<const Vec3> x,
                   std::span<const double> radii, const PairReach& reach, Near&& near, Far&& far) {
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const int i = pairs.first[p];
    const int j = pairs.second[p];
    const Vec3 r = box.separation(x[i], x[j]);
    const double ai = radii[i];
    const double aj = radii[j];
    const double abar = 0.5 * (ai + aj);
    const double d = std::max(abar * (2.0 + reach.per_abar), ai + aj + reach.beyond_contact);
    if (dot(r, r) >= d * d) {
      far(p);
      continue;
    }
    near(p, i, j, make_pair_geometry(r, ai, aj));
  }
}

/// for_each_pair without a far visitor.
template <class Near>
void for_each_pair(const PairList& pairs, const LeesEdwardsBox& box, std::span<const Vec3> x,
                   std::span<const double> radii, const PairReach& reach, Near&& near) {
  for_each_pair(pairs, box, x, radii, reach, std::forward<Near>(near), [](std::size_t) {});
}

}  // namespace shearrev::sim
