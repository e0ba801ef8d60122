#pragma once
/// The measured rate of a sampled signal as a centred straight-line fit over a sliding window,
/// in O(1) per sample with running sums and no allocation (for masking motor transitions; the
/// read-off never divides by it).
///
/// Running sums of t, x, t^2, t x lose precision when t and x are large against the window, so
/// they are kept relative to a reference point that is reset (and the sums rebuilt exactly from
/// the window) every kRebaseInterval samples: the cost stays O(n + n/kRebase * window).
#include <algorithm>
#include <cstddef>
#include <limits>
#include <span>

#include "core/check.hpp"
#include "core/time_axis.hpp"

namespace shearrev::reversal {

class LocalRate {
 public:
  /// `t` strictly increasing [s], `x` the signal (same length); `half_width` samples on each side
  /// of the centre (>= 1). Near the ends the window is cut short (never extrapolated).
  LocalRate(TimeAxis t, std::span<const double> x, std::size_t half_width);

  /// Least-squares slope of x against t over samples [i - h, i + h] (clipped to the signal)
  /// [x unit / s]. Amortised O(1) when i does not decrease between calls; any i is allowed.
  /// Inline: the read-off calls it twice per sample, and the call cost as much as the update.
  [[nodiscard]] double at(std::size_t i) {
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

  [[nodiscard]] std::size_t half_width() const { return half_width_; }

  static constexpr std::size_t kRebaseInterval = 4096;

 private:
  void rebuild(std::size_t centre);
  void add(std::size_t k, double sign) {
    const double dt = t_[k] - t_ref_;
    const double dx = x_[k] - x_ref_;
    st_ += sign * dt;
    sx_ += sign * dx;
    stt_ += sign * dt * dt;
    stx_ += sign * dt * dx;
  }

  TimeAxis t_;
  std::span<const double> x_;
  std::size_t half_width_;
  std::size_t centre_ = 0;
  std::size_t lo_ = 0;  // window [lo_, hi_)
  std::size_t hi_ = 0;
  std::size_t last_rebuild_ = 0;
  bool built_ = false;
  double t_ref_ = 0.0, x_ref_ = 0.0;
  double st_ = 0.0, sx_ = 0.0, stt_ = 0.0, stx_ = 0.0;
};

}  // namespace shearrev::reversal
