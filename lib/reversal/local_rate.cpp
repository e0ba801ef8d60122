#include "reversal/local_rate.hpp"

#include <algorithm>
#include <limits>

#include "core/check.hpp"

namespace shearrev::reversal {

LocalRate::LocalRate(std::span<const double> t, std::span<const double> x, std::size_t half_width)
    : t_(t), x_(x), half_width_(std::max<std::size_t>(1, half_width)) {
  SHEARREV_CHECK(t.size() == x.size(), "LocalRate: t and x must have the same length");
}

void LocalRate::add(std::size_t k, double sign) {
  const double dt = t_[k] - t_ref_;
  const double dx = x_[k] - x_ref_;
  st_ += sign * dt;
  sx_ += sign * dx;
  stt_ += sign * dt * dt;
  stx_ += sign * dt * dx;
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

double LocalRate::at(std::size_t i) {
  const std::size_t n = t_.size();
  SHEARREV_CHECK(i < n, "LocalRate::at: index past the end");
  if (!built_ || i < centre_ || i - last_rebuild_ >= kRebaseInterval ||
      i - centre_ > 2 * half_width_) {
    rebuild(i);
  } else {
    while (centre_ < i) {
      ++centre_;
      const std::size_t new_hi = std::min(n, centre_ + half_width_ + 1);
      const std::size_t new_lo = centre_ > half_width_ ? centre_ - half_width_ : 0;
      while (hi_ < new_hi) add(hi_++, +1.0);
      while (lo_ < new_lo) add(lo_++, -1.0);
    }
  }
  const double m = static_cast<double>(hi_ - lo_);
  const double denominator = m * stt_ - st_ * st_;
  if (!(denominator > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  return (m * stx_ - st_ * sx_) / denominator;
}

}  // namespace shearrev::reversal
