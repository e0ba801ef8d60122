#pragma once
/// Pair enumeration: a cell list aware of the Lees–Edwards shift, and the O(N^2) reference
/// enumeration that tests use as its oracle.
///
/// A pair (i, j), i < j, is listed when its minimum-image distance satisfies
///   r < abar * (2 + reach_per_abar) + reach_fixed,        abar = (a_i + a_j)/2,
/// which covers the lubrication range (reduced gap < cutoff) plus a Verlet skin (reach_fixed).
#include <cstdint>
#include <span>
#include <vector>

#include "sim/box.hpp"

namespace shearrev::sim {

struct NeighborCriterion {
  double reach_per_abar = 0.5;  ///< reduced-gap reach (the lubrication cutoff), >= 0
  double reach_fixed = 0.4;     ///< extra absolute reach [a] (skin, repulsion range), >= 0
  [[nodiscard]] double cutoff(double ai, double aj) const {
    return 0.5 * (ai + aj) * (2.0 + reach_per_abar) + reach_fixed;
  }
};

/// Pairs in lexicographic order (i ascending, then j ascending), i < j.
struct PairList {
  std::vector<std::int32_t> first;
  std::vector<std::int32_t> second;
  [[nodiscard]] std::size_t size() const { return first.size(); }
  void clear() {
    first.clear();
    second.clear();
  }
};

/// Reusable cell-list builder (keeps its buffers between rebuilds: no allocation in steady
/// state).
class CellList {
 public:
  /// Lists every pair within the criterion. Positions may lie outside the primary box.
  void build(std::span<const Vec3> positions, std::span<const double> radii,
             const LeesEdwardsBox& box, const NeighborCriterion& criterion, PairList& out);

 private:
  std::vector<Vec3> wrapped_;
  std::vector<std::int32_t> cell_of_;
  std::vector<std::int32_t> cell_start_;
  std::vector<std::int32_t> cell_particles_;
  std::vector<std::int32_t> scratch_;
};

/// O(N^2) reference: the same pairs as CellList::build (the test oracle).
void enumerate_pairs_brute_force(std::span<const Vec3> positions, std::span<const double> radii,
                                 const LeesEdwardsBox& box, const NeighborCriterion& criterion,
                                 PairList& out);

}  // namespace shearrev::sim
