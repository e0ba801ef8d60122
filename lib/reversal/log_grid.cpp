#include "reversal/log_grid.hpp"

#include <algorithm>
#include <cmath>

#include "core/check.hpp"

namespace shearrev::reversal {

LogStrainGrid::LogStrainGrid(double min_strain, double max_strain, int points_per_decade) {
  SHEARREV_CHECK(min_strain > 0.0 && max_strain > min_strain && points_per_decade >= 1,
                 "LogStrainGrid: invalid range");
  const double decades = std::log10(max_strain / min_strain);
  // The last edge reaches max_strain (a tiny tolerance keeps an exact decade from adding a bin).
  const auto bins =
      static_cast<std::size_t>(std::max(1.0, std::ceil(decades * points_per_decade - 1e-9)));
  edges_.resize(bins + 1);
  for (std::size_t j = 0; j <= bins; ++j) {
    edges_[j] = min_strain * std::pow(10.0, static_cast<double>(j) / points_per_decade);
  }
}

double LogStrainGrid::centre(std::size_t bin) const {
  return std::sqrt(edges_[bin] * edges_[bin + 1]);
}

std::size_t LogStrainGrid::find(double strain) const {
  if (!(strain >= edges_.front()) || !(strain < edges_.back())) return size();
  return static_cast<std::size_t>(std::upper_bound(edges_.begin(), edges_.end(), strain) -
                                  edges_.begin()) -
         1;
}

std::size_t LogStrainGrid::find_near(double strain, std::size_t hint) const {
  if (!(strain >= edges_.front()) || !(strain < edges_.back())) return size();
  std::size_t j = std::min(hint, size() - 1);
  // A few steps either way, else a binary search (a jump far from the hint).
  for (int steps = 0; steps < 8; ++steps) {
    if (strain < edges_[j]) {
      --j;
    } else if (strain >= edges_[j + 1]) {
      ++j;
    } else {
      return j;
    }
  }
  return find(strain);
}

}  // namespace shearrev::reversal
