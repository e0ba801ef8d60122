#include "reversal/local_rate.hpp"

#include <algorithm>
#include <limits>

#include "core/check.hpp"

namespace shearrev::reversal {

LocalRate::LocalRate(TimeAxis t, std::span<const double> x, std::size_t half_width)
    : t_(t), x_(x), half_width_(std::max<std::size_t>(1, half_width)) {
  SHEARREV_CHECK(t.size() == x.size(), "LocalRate: t and x must have the same length");
}

void LocalRate::rebuild(std::size_t centre) {
  const std::size_t n = t_.size();
  centre_ = centre;
  lo_ = centre > half_width_ ? centre - half_width_ : 0;
  hi_ = std::min(n, centre + half_width_ + 1);
  t_ref_ = t_[centre];
  x_ref_ = x_[centre];
  st_ = sx_ = stt_ = stx_ = 0.0;
  for (std::size_t k = lo_; k < hi_; ++k) add(k, +1.0);
  last_rebuild_ = centre;
  built_ = true;
}

}  // namespace shearrev::reversal
