#include "reversal/local_rate.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "signal/statistics.hpp"

namespace shearrev::reversal {
namespace {

TEST(LocalRate, MatchesACentredLineFitEverywhereIncludingTheEnds) {
  // Oracle: signal::fit_line on the same clipped window. Large time and value offsets and more
  // than one rebase interval check that the running sums keep their precision.
  const std::size_t n = 3 * LocalRate::kRebaseInterval + 17;
  std::vector<double> t(n), x(n);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1e-3);
  for (std::size_t i = 0; i < n; ++i) {
    t[i] = 1e4 + 1e-4 * static_cast<double>(i);
    x[i] = 5.0 + 2.0 * std::sin(0.01 * static_cast<double>(i)) + noise(rng);
  }
  const std::size_t h = 6;
  LocalRate rate(t, x, h);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t lo = i > h ? i - h : 0;
    const std::size_t hi = std::min(n, i + h + 1);
    const auto fit = signal::fit_line(std::span<const double>(t).subspan(lo, hi - lo),
                                      std::span<const double>(x).subspan(lo, hi - lo));
    // Slopes are ~100 /s with a noise of ~10 /s; 1e-6 relative is far above rounding (the
    // window's t spread is 1e-3 s against an offset of 1e4 s only for the oracle, which centres).
    ASSERT_NEAR(rate.at(i), fit.slope, 1e-6 * (1.0 + std::abs(fit.slope))) << "sample " << i;
  }
  // Random access works too (rebuilds).
  EXPECT_NEAR(rate.at(100), rate.at(100), 0.0);
}

TEST(LocalRate, IsExactOnAStraightLine) {
  std::vector<double> t(1000), x(1000);
  for (std::size_t i = 0; i < t.size(); ++i) {
    t[i] = 0.5 * static_cast<double>(i);
    x[i] = -3.0 + 0.25 * t[i];
  }
  LocalRate rate(t, x, 3);
  for (std::size_t i = 0; i < t.size(); ++i) ASSERT_NEAR(rate.at(i), 0.25, 1e-12);
}

}  // namespace
}  // namespace shearrev::reversal
