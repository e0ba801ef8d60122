#pragma once
/// A logarithmic strain grid for eta_rev(gamma) curves: bins [e_j, e_{j+1}) with
/// e_j = min_strain * 10^(j / points_per_decade), covering min_strain .. max_strain.
#include <cstddef>
#include <vector>

namespace shearrev::reversal {

class LogStrainGrid {
 public:
  /// min_strain > 0, max_strain > min_strain, points_per_decade >= 1 (checked by the caller's
  /// options; a violation is a bug).
  LogStrainGrid(double min_strain, double max_strain, int points_per_decade);

  [[nodiscard]] std::size_t size() const { return edges_.size() - 1; }
  [[nodiscard]] double lower_edge(std::size_t bin) const { return edges_[bin]; }
  [[nodiscard]] double upper_edge(std::size_t bin) const { return edges_[bin + 1]; }
  /// Geometric bin centre sqrt(e_j e_{j+1}).
  [[nodiscard]] double centre(std::size_t bin) const;
  /// The bin holding `strain`, or size() when it lies outside the grid. O(log bins).
  [[nodiscard]] std::size_t find(double strain) const;
  /// Like find(), starting from the bin `hint` found for a nearby strain: amortised O(1) along a
  /// nearly monotonic strain sequence.
  [[nodiscard]] std::size_t find_near(double strain, std::size_t hint) const;

 private:
  std::vector<double> edges_;
};

}  // namespace shearrev::reversal
