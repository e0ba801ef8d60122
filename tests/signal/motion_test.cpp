#include "signal/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "signal/statistics.hpp"

namespace shearrev::signal {
namespace {

// A resting signal, a ramp at `rate` from t_start, a triangle of amplitude `amp`, then rest.
struct Trace {
  std::vector<double> t, x;
};
Trace rest_triangle_rest(double dt, double t_start, double rate, double amp, int legs,
                         double rest_after, double noise, unsigned seed) {
  Trace tr;
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, noise);
  const double leg_time = amp / rate;
  const double t_end = t_start + legs * leg_time;
  for (double t = 0.0; t < t_end + rest_after; t += dt) {
    double x = 0.0;
    if (t > t_start && t < t_end) {
      const double s = t - t_start;
      const int k = static_cast<int>(s / leg_time);
      const double u = s - k * leg_time;
      x = (k % 2 == 0) ? rate * u : amp - rate * u;
    } else if (t >= t_end) {
      x = (legs % 2 == 1) ? amp : 0.0;
    }
    tr.t.push_back(t);
    tr.x.push_back(x + gauss(rng));
  }
  return tr;
}

TEST(FindMotion, LocatesTheStartAndStopInstantsByIntersectingLines) {
  const Trace tr = rest_triangle_rest(1e-3, 0.5, 2.0, 10.0, 3, 0.5, 1e-3, 1);
  auto w = find_motion(tr.t, tr.x);
  ASSERT_TRUE(w) << w.error().message;
  // Line intersection with 5000 samples per leg and noise 1e-3 resolves the instant far below
  // one sample (1 ms); allow 2 ms.
  EXPECT_NEAR(w->start_time_s, 0.5, 2e-3);
  EXPECT_NEAR(w->end_time_s, 0.5 + 15.0, 2e-3);
  EXPECT_TRUE(w->baseline_before);
  EXPECT_TRUE(w->baseline_after);
  EXPECT_NEAR(w->resting_value_before, 0.0, 1e-3);
  EXPECT_NEAR(w->resting_value_after, 10.0, 1e-3);
  EXPECT_NEAR(w->noise_rms, 1e-3, 2e-4);
}

TEST(FindMotion, ReportsNoBaselineWhenMotionRunsToTheEnd) {
  const Trace tr = rest_triangle_rest(1e-3, 0.3, 1.0, 5.0, 2, 0.0, 1e-4, 2);
  auto w = find_motion(tr.t, tr.x);
  ASSERT_TRUE(w) << w.error().message;
  EXPECT_TRUE(w->baseline_before);
  EXPECT_FALSE(w->baseline_after);
  // The motion runs to the last sample (the median of the last 50 ms was taken as a resting
  // level before, and the motion cut ~25 ms short of the end where the leg passed it).
  EXPECT_EQ(w->end_index, tr.t.size());
  EXPECT_EQ(w->end_time_s, tr.t.back());
}

TEST(FindMotion, ATraceThatStartsAndEndsMovingHasItsMotionRunToBothEnds) {
  // A simulator's virtual DAQ file: noise-free, sparse (0.05 strain per sample), no rest.
  std::vector<double> t, x;
  for (int i = 1; i <= 180; ++i) {
    const double s = 0.05 * i;  // strain travelled
    t.push_back(2.0 * s);
    x.push_back(s <= 3.0 ? s : (s <= 6.0 ? 6.0 - s : s - 6.0));
  }
  auto w = find_motion(t, x);
  ASSERT_TRUE(w) << w.error().message;
  EXPECT_EQ(w->start_index, 0u);
  EXPECT_EQ(w->end_index, t.size());
  EXPECT_EQ(w->start_time_s, t.front());
  EXPECT_EQ(w->end_time_s, t.back());
  EXPECT_FALSE(w->baseline_before);
  EXPECT_FALSE(w->baseline_after);
  // A short rest before the ramp is still a rest: its flat samples are not a rise.
  std::vector<double> t2{0.0, 0.01, 0.02, 0.03}, x2{0.0, 0.0, 0.0, 0.0};
  for (double v : t) t2.push_back(0.03 + v), x2.push_back(0.0);
  for (std::size_t i = 4; i < t2.size(); ++i) x2[i] = x[i - 4];
  auto w2 = find_motion(t2, x2);
  ASSERT_TRUE(w2) << w2.error().message;
  EXPECT_GT(w2->start_index, 0u);
}

TEST(FindMotion, FailsClearlyOnASignalThatNeverMoves) {
  std::vector<double> t(1000), x(1000, 1.0);
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = 1e-3 * static_cast<double>(i);
  auto w = find_motion(t, x);
  ASSERT_FALSE(w);
  EXPECT_NE(w.error().message.find("no motion"), std::string::npos);
}

TEST(BlockAverage, StandardErrorGrowsForCorrelatedNoise) {
  // AR(1) noise with correlation 0.9 has an integrated autocorrelation time of 19 samples, so
  // the true standard error is sqrt(19) = 4.4 times the naive one.
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x(1 << 16);
  double v = 0.0;
  for (double& s : x) {
    v = 0.9 * v + g(rng);
    s = v;
  }
  const BlockAverage b = block_average(x);
  EXPECT_GT(b.standard_error / b.naive_stderr, 3.3);
  EXPECT_LT(b.standard_error / b.naive_stderr, 5.5);
}

TEST(FitLine, RecoversSlopeAndInterceptWithLargeTimeOffsets) {
  std::vector<double> t, y;
  for (int i = 0; i < 100; ++i) {
    t.push_back(1e6 + 0.01 * i);
    y.push_back(3.0 - 2.0 * t.back());
  }
  const LinearFit f = fit_line(t, y);
  ASSERT_TRUE(f.valid);
  EXPECT_NEAR(f.slope, -2.0, 1e-9);
  EXPECT_NEAR(f.intercept, 3.0, 1e-3);
}

}  // namespace
}  // namespace shearrev::signal
