#pragma once
/// The sample times of a trace without storing them when they need not be stored (issue 16).
///
/// A DAQ clock gives uniform times t0 + i dt: a 10^7-sample trace spends 80 MB of fresh memory
/// (its first-touch page faults are the cost on a VM, not the arithmetic) and a pass writing
/// them and every later pass reading them, for numbers one multiply-add away. `SampleTimes`
/// owns either stored samples or a uniform time base; `TimeAxis` is a view of either, taken by
/// every function that reads times (the signal helpers, calibration, the read-off).
/// A uniform axis gives exactly the double that core::sample_times and the earlier stored
/// buffer held: t0_s + static_cast<double>(i) * dt_s (no FMA contraction: the builds do not
/// target FMA), so results are bit-identical either way.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iterator>
#include <limits>
#include <span>
#include <utility>
#include <vector>

#include "core/dataset.hpp"  // TimeBase

namespace shearrev {

class TimeAxis;

/// A random-access iterator over a TimeAxis yielding times by value (for std::lower_bound and
/// friends). Valid while the axis it came from is.
class TimeAxisIterator {
 public:
  using iterator_category = std::random_access_iterator_tag;
  using value_type = double;
  using difference_type = std::ptrdiff_t;
  using pointer = void;
  using reference = double;
  TimeAxisIterator() = default;
  TimeAxisIterator(const TimeAxis* axis, std::size_t i) : axis_(axis), i_(i) {}
  double operator*() const;
  double operator[](difference_type k) const;
  TimeAxisIterator& operator++() { return ++i_, *this; }
  TimeAxisIterator operator++(int) { return TimeAxisIterator(axis_, i_++); }
  TimeAxisIterator& operator--() { return --i_, *this; }
  TimeAxisIterator operator--(int) { return TimeAxisIterator(axis_, i_--); }
  TimeAxisIterator& operator+=(difference_type k) {
    i_ = static_cast<std::size_t>(static_cast<difference_type>(i_) + k);
    return *this;
  }
  TimeAxisIterator& operator-=(difference_type k) { return *this += -k; }
  friend TimeAxisIterator operator+(TimeAxisIterator it, difference_type k) { return it += k; }
  friend TimeAxisIterator operator+(difference_type k, TimeAxisIterator it) { return it += k; }
  friend TimeAxisIterator operator-(TimeAxisIterator it, difference_type k) { return it -= k; }
  friend difference_type operator-(const TimeAxisIterator& a, const TimeAxisIterator& b) {
    return static_cast<difference_type>(a.i_) - static_cast<difference_type>(b.i_);
  }
  friend bool operator==(const TimeAxisIterator& a, const TimeAxisIterator& b) {
    return a.i_ == b.i_;
  }
  friend bool operator<(const TimeAxisIterator& a, const TimeAxisIterator& b) {
    return a.i_ < b.i_;
  }
  friend bool operator>(const TimeAxisIterator& a, const TimeAxisIterator& b) { return b < a; }
  friend bool operator<=(const TimeAxisIterator& a, const TimeAxisIterator& b) { return !(b < a); }
  friend bool operator>=(const TimeAxisIterator& a, const TimeAxisIterator& b) { return !(a < b); }

 private:
  const TimeAxis* axis_ = nullptr;
  std::size_t i_ = 0;
};

/// A read-only view of sample times [s]: stored samples or a uniform time base. Cheap to copy;
/// does not own stored samples (keep their owner alive).
class TimeAxis {
 public:
  TimeAxis() = default;
  // Implicit: every span or vector of times is an axis (the functions that used to take
  // std::span<const double> t take a TimeAxis and their callers are unchanged).
  TimeAxis(std::span<const double> stored)  // NOLINT(google-explicit-constructor)
      : data_(stored.data()), n_(stored.size()) {}
  TimeAxis(const std::vector<double>& stored)  // NOLINT(google-explicit-constructor)
      : TimeAxis(std::span<const double>(stored)) {}
  /// n samples at base.t0_s + i * base.dt_s.
  [[nodiscard]] static TimeAxis uniform(TimeBase base, std::size_t n) {
    TimeAxis a;
    a.uniform_ = true;
    a.t0_ = base.t0_s;
    a.dt_ = base.dt_s;
    a.n_ = n;
    return a;
  }

  [[nodiscard]] double operator[](std::size_t i) const {
    return uniform_ ? t0_ + static_cast<double>(offset_ + i) * dt_ : data_[i];
  }
  [[nodiscard]] std::size_t size() const { return n_; }
  [[nodiscard]] bool empty() const { return n_ == 0; }
  [[nodiscard]] double front() const { return (*this)[0]; }
  [[nodiscard]] double back() const { return (*this)[n_ - 1]; }
  [[nodiscard]] bool is_uniform() const { return uniform_; }
  /// True when every time is finite and each exceeds the one before without looking at them:
  /// a uniform axis with finite ends whose dt exceeds four units in the last place of its
  /// largest |t| (each computed time lies within half a unit of the exact one). False for
  /// stored samples, and for a uniform axis too fine for its offset: check those sample by
  /// sample.
  [[nodiscard]] bool certainly_increasing() const {
    if (!uniform_ || n_ == 0) return false;
    const double largest = std::max(std::abs(front()), std::abs(back()));
    return dt_ > 0.0 && std::isfinite(t0_) && std::isfinite(largest) &&
           dt_ > 4.0 * largest * std::numeric_limits<double>::epsilon();
  }
  /// The time base of a uniform axis (its t0_s is the time of index 0 of the whole axis, not
  /// of a subspan's first sample); meaningless for stored samples.
  [[nodiscard]] TimeBase time_base() const { return TimeBase{t0_, dt_}; }
  /// The stored samples; empty for a uniform axis.
  [[nodiscard]] std::span<const double> stored() const {
    return uniform_ ? std::span<const double>() : std::span<const double>(data_, n_);
  }

  /// As std::span::subspan: `count` samples from `offset` (to the end by default).
  [[nodiscard]] TimeAxis subspan(std::size_t offset,
                                 std::size_t count = std::dynamic_extent) const {
    TimeAxis a = *this;
    a.n_ = count == std::dynamic_extent ? n_ - offset : count;
    if (uniform_) {
      a.offset_ = offset_ + offset;
    } else {
      a.data_ = data_ + offset;
    }
    return a;
  }
  [[nodiscard]] TimeAxis first(std::size_t count) const { return subspan(0, count); }
  [[nodiscard]] TimeAxis last(std::size_t count) const { return subspan(n_ - count, count); }

  /// Calls f with a callable `at(i)` for this axis' kind, so that a loop over the samples is
  /// compiled once per kind without a branch inside it.
  template <class F>
  decltype(auto) visit(F&& f) const {
    if (uniform_) {
      const double t0 = t0_, dt = dt_;
      const std::size_t off = offset_;
      return std::forward<F>(f)(
          [t0, dt, off](std::size_t i) { return t0 + static_cast<double>(off + i) * dt; });
    }
    const double* p = data_;
    return std::forward<F>(f)([p](std::size_t i) { return p[i]; });
  }

  using iterator = TimeAxisIterator;
  [[nodiscard]] iterator begin() const;
  [[nodiscard]] iterator end() const;

 private:
  const double* data_ = nullptr;  // stored samples (from the view's first sample)
  bool uniform_ = false;
  double t0_ = 0.0, dt_ = 0.0;  // uniform: the time of index 0 of the whole axis, the interval
  std::size_t offset_ = 0;      // uniform: index of the view's first sample in the whole axis
  std::size_t n_ = 0;
};

inline double TimeAxisIterator::operator*() const { return (*axis_)[i_]; }
inline double TimeAxisIterator::operator[](difference_type k) const {
  return (*axis_)[static_cast<std::size_t>(static_cast<difference_type>(i_) + k)];
}
inline TimeAxisIterator TimeAxis::begin() const { return TimeAxisIterator(this, 0); }
inline TimeAxisIterator TimeAxis::end() const { return TimeAxisIterator(this, n_); }

/// Owned sample times [s]: stored samples, or a uniform time base (nothing stored).
class SampleTimes {
 public:
  SampleTimes() = default;
  SampleTimes(std::vector<double> stored)  // NOLINT(google-explicit-constructor)
      : stored_(std::move(stored)), n_(stored_.size()) {}
  [[nodiscard]] static SampleTimes uniform(TimeBase base, std::size_t n) {
    SampleTimes s;
    s.base_ = base;
    s.uniform_ = true;
    s.n_ = n;
    return s;
  }
  [[nodiscard]] TimeAxis axis() const {
    return uniform_ ? TimeAxis::uniform(base_, n_) : TimeAxis(stored_);
  }
  operator TimeAxis() const { return axis(); }  // NOLINT(google-explicit-constructor)

  [[nodiscard]] double operator[](std::size_t i) const {
    return uniform_ ? base_.t0_s + static_cast<double>(i) * base_.dt_s : stored_[i];
  }
  [[nodiscard]] std::size_t size() const { return n_; }
  [[nodiscard]] bool empty() const { return n_ == 0; }
  [[nodiscard]] double front() const { return (*this)[0]; }
  [[nodiscard]] double back() const { return (*this)[n_ - 1]; }
  [[nodiscard]] bool is_uniform() const { return uniform_; }
  [[nodiscard]] TimeBase time_base() const { return base_; }
  /// The stored samples (empty when uniform).
  [[nodiscard]] const std::vector<double>& stored() const { return stored_; }
  /// Every time as a vector (a copy of the stored samples, or the uniform times computed).
  [[nodiscard]] std::vector<double> to_vector() const {
    if (!uniform_) return stored_;
    std::vector<double> t(n_);
    for (std::size_t k = 0; k < n_; ++k) t[k] = (*this)[k];
    return t;
  }
  /// Equal when every time is equal (a uniform base equals the same times stored).
  friend bool operator==(const SampleTimes& a, const SampleTimes& b) { return a.equals(b); }
  friend bool operator==(const SampleTimes& a, const std::vector<double>& b) {
    return a.equals(SampleTimes(b));
  }

  /// Gives up the stored buffer (for reuse of its capacity); the times become empty.
  [[nodiscard]] std::vector<double> release_storage() {
    std::vector<double> v = std::move(stored_);
    *this = SampleTimes();
    return v;
  }

 private:
  [[nodiscard]] bool equals(const SampleTimes& other) const {
    if (n_ != other.n_) return false;
    if (!uniform_ && !other.uniform_) return stored_ == other.stored_;
    for (std::size_t k = 0; k < n_; ++k) {
      if (!((*this)[k] == other[k])) return false;
    }
    return true;
  }

  std::vector<double> stored_;
  TimeBase base_{};
  bool uniform_ = false;
  std::size_t n_ = 0;
};

}  // namespace shearrev
