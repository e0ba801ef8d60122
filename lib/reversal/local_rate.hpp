#pragma once
/// The measured rate of a sampled signal as a centred straight-line fit over a sliding window,
/// in O(1) per sample with running sums and no allocation (for masking motor transitions; the
/// read-off never divides by it).
///
/// Running sums of t, x, t^2, t x lose precision when t and x are large against the window, so
/// they are kept relative to a reference point that is reset (and the sums rebuilt exactly from
/// the window) every kRebaseInterval samples: the cost stays O(n + n/kRebase * window).
#include <cstddef>
#include <span>

namespace shearrev::reversal {

class LocalRate {
 public:
  /// `t` strictly increasing [s], `x` the signal (same length); `half_width` samples on each side
  /// of the centre (>= 1). Near the ends the window is cut short (never extrapolated).
  LocalRate(std::span<const double> t, std::span<const double> x, std::size_t half_width);

  /// Least-squares slope of x against t over samples [i - h, i + h] (clipped to the signal)
  /// [x unit / s]. Amortised O(1) when i does not decrease between calls; any i is allowed.
  [[nodiscard]] double at(std::size_t i);

  [[nodiscard]] std::size_t half_width() const { return half_width_; }

  static constexpr std::size_t kRebaseInterval = 4096;

 private:
  void rebuild(std::size_t centre);
  void add(std::size_t k, double sign);

  std::span<const double> t_;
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
