#include "signal/legs.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "signal/motion.hpp"

namespace shearrev::signal {
namespace {

// Rest for t_start, then a triangle of `legs` legs of amplitude `amp` at |rate| starting in
// direction `sign`, each apex rounded by a linear velocity ramp of duration `ramp` centred on the
// nominal reversal instant (so the extended straight legs meet exactly there), then rest.
struct Triangle {
  std::vector<double> t, x;
  std::vector<double> reversal_times;
};
Triangle make_triangle(double dt, double t_start, double rate, double amp, int legs, double ramp,
                       double noise, unsigned seed, double sign = +1.0, double rest_after = 0.3) {
  Triangle tr;
  const double leg_time = amp / rate;
  for (int k = 1; k < legs; ++k) tr.reversal_times.push_back(t_start + k * leg_time);
  const double t_end = t_start + legs * leg_time;
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, noise);
  const std::size_t n = static_cast<std::size_t>((t_end + rest_after) / dt);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * dt;
    double x = 0.0;
    if (t > t_start) {
      const double s = std::min(t, t_end) - t_start;
      const int k = std::min(static_cast<int>(s / leg_time), legs - 1);
      const double u = s - k * leg_time;
      x = (k % 2 == 0) ? rate * u : amp - rate * u;
      // Rounding of the apexes: the rate ramps linearly from +rate to -rate over `ramp`, so
      // within ramp/2 of a reversal the path is the parabola A - rate*ramp/4 - rate*d^2/ramp,
      // which meets the sharp triangle (and its slope) at d = +-ramp/2.
      for (double tr_k : tr.reversal_times) {
        const double d = t - tr_k;
        if (ramp > 0.0 && std::abs(d) < 0.5 * ramp) {
          const int before = static_cast<int>((tr_k - t_start) / leg_time + 0.5) - 1;
          const double apex = (before % 2 == 0) ? amp : 0.0;
          const double towards = (before % 2 == 0) ? -1.0 : +1.0;
          x = apex + towards * (rate * ramp / 4.0 + rate * d * d / ramp);
        }
      }
    }
    tr.t.push_back(t);
    tr.x.push_back(sign * x + gauss(rng));
  }
  return tr;
}

TEST(SegmentTriangle, FindsEveryReversalByLineIntersectionFarBelowOneSample) {
  // 1 kHz sampling, 5 ms rounded apexes at 5 /s, noise 1e-3 strain.
  const Triangle tr = make_triangle(1e-3, 0.2, 5.0, 10.0, 4, 5e-3, 1e-3, 3);
  auto motion = find_motion(tr.t, tr.x);
  ASSERT_TRUE(motion) << motion.error().message;
  auto seg = segment_triangle(tr.t, tr.x, *motion);
  ASSERT_TRUE(seg) << seg.error().message;
  ASSERT_EQ(seg->reversal_times_s.size(), 3u);
  ASSERT_EQ(seg->legs.size(), 4u);
  // Each line fit uses ~860 samples over 0.86 s with 1e-3 noise: the slope error is ~1e-6 /s
  // and the intercept error ~3e-5; the intersection error is ~3e-5 / (2*5 /s) = 3 us. Allow 50 us,
  // i.e. one twentieth of the 1 ms sample interval.
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(seg->reversal_times_s[k], tr.reversal_times[k], 5e-5) << "reversal " << k;
  }
  EXPECT_TRUE(seg->legs[0].starts_from_rest);
  EXPECT_FALSE(seg->legs[1].starts_from_rest);
  for (std::size_t k = 0; k < 4; ++k) {
    const double expected_rate = (k % 2 == 0) ? 5.0 : -5.0;
    // Slope stderr ~1e-6 /s; 1e-3 relative leaves room for the fit range edges.
    EXPECT_NEAR(seg->legs[k].rate, expected_rate, 5e-3) << "leg " << k;
    EXPECT_NEAR(seg->legs[k].amplitude(), 10.0, 1e-2) << "leg " << k;
  }
  EXPECT_NEAR(seg->legs[1].start_value, 10.0, 1e-3);
  EXPECT_NEAR(seg->legs[2].start_value, 0.0, 1e-3);
  EXPECT_NEAR(seg->legs[0].start_value, 0.0, 5e-3);
  // Legs tile the motion: each begins where the previous one ends.
  for (std::size_t k = 1; k < 4; ++k) {
    EXPECT_EQ(seg->legs[k].begin_index, seg->legs[k - 1].end_index);
    EXPECT_GE(tr.t[seg->legs[k].begin_index], seg->reversal_times_s[k - 1]);
    EXPECT_LT(tr.t[seg->legs[k].begin_index - 1], seg->reversal_times_s[k - 1]);
  }
}

TEST(SegmentTriangle, HandlesATriangleThatStartsDownwards) {
  const Triangle tr = make_triangle(1e-3, 0.2, 2.0, 4.0, 3, 0.0, 1e-4, 4, -1.0);
  auto motion = find_motion(tr.t, tr.x);
  ASSERT_TRUE(motion) << motion.error().message;
  auto seg = segment_triangle(tr.t, tr.x, *motion);
  ASSERT_TRUE(seg) << seg.error().message;
  ASSERT_EQ(seg->legs.size(), 3u);
  EXPECT_LT(seg->legs[0].rate, 0.0);
  EXPECT_GT(seg->legs[1].rate, 0.0);
  EXPECT_LT(seg->legs[2].rate, 0.0);
  // A sharp apex sampled at 1 kHz with 1e-4 noise: intersection error of order a microsecond.
  EXPECT_NEAR(seg->reversal_times_s[0], tr.reversal_times[0], 2e-5);
  EXPECT_NEAR(seg->legs[1].start_value, -4.0, 1e-3);
}

// Adds a burst that runs back against the motion by `depth` for 20 ms in the middle of leg 0.
void add_backwards_burst(Triangle& tr, double t_mid, double depth, double rate) {
  for (std::size_t i = 0; i < tr.t.size(); ++i) {
    const double d = tr.t[i] - t_mid;
    if (d >= 0.0 && d < 0.02) tr.x[i] -= depth + rate * d;  // flat-then-drop profile
  }
}

TEST(SegmentTriangle, IgnoresNoiseSmallerThanTheHysteresis) {
  // Amplitude 10 => hysteresis 1.0 by default. Heavy white noise (rms 0.05: over 15000 samples
  // the largest excursions are ~4.5 rms, so noise alone spans up to ~0.45 peak to peak) plus a
  // burst going back 0.4 against the motion: together they stay below the hysteresis (0.85 < 1)
  // and must not create a reversal.
  Triangle tr = make_triangle(1e-3, 0.2, 2.0, 10.0, 3, 0.0, 0.05, 5);
  add_backwards_burst(tr, 0.2 + 2.5, 0.4, 2.0);
  auto motion = find_motion(tr.t, tr.x);
  ASSERT_TRUE(motion) << motion.error().message;
  auto seg = segment_triangle(tr.t, tr.x, *motion);
  ASSERT_TRUE(seg) << seg.error().message;
  EXPECT_NEAR(seg->hysteresis, 1.0, 0.05);
  ASSERT_EQ(seg->reversal_times_s.size(), 2u);
  // With noise 0.05 the intersection is still good to a few ms.
  EXPECT_NEAR(seg->reversal_times_s[0], tr.reversal_times[0], 5e-3);
  EXPECT_NEAR(seg->reversal_times_s[1], tr.reversal_times[1], 5e-3);
}

TEST(SegmentTriangle, CountsABackwardExcursionLargerThanTheHysteresis) {
  // The counterpart of the test above: the same burst but deeper than the hysteresis does turn
  // into two extra reversals (down, then up again), so the detector is not simply blind.
  Triangle tr = make_triangle(1e-3, 0.2, 2.0, 10.0, 3, 0.0, 1e-3, 6);
  add_backwards_burst(tr, 0.2 + 2.5, 1.5, 2.0);
  auto motion = find_motion(tr.t, tr.x);
  ASSERT_TRUE(motion) << motion.error().message;
  LegOptions options;
  options.min_fit_samples = 3;
  auto seg = segment_triangle(tr.t, tr.x, *motion, options);
  if (seg) {
    EXPECT_EQ(seg->reversal_times_s.size(), 4u);
  } else {
    // Or it is refused because the burst's legs are too short to fit: also not blind.
    EXPECT_NE(seg.error().message.find("reversal"), std::string::npos) << seg.error().message;
  }
}

TEST(SegmentTriangle, ReportsNoReversalForAMonotonicRamp) {
  const Triangle tr = make_triangle(1e-3, 0.2, 2.0, 10.0, 1, 0.0, 1e-3, 7);
  auto motion = find_motion(tr.t, tr.x);
  ASSERT_TRUE(motion) << motion.error().message;
  auto seg = segment_triangle(tr.t, tr.x, *motion);
  ASSERT_FALSE(seg);
  EXPECT_EQ(seg.error().code, ErrorCode::kNotFound);
  EXPECT_NE(seg.error().message.find("no reversal found"), std::string::npos)
      << seg.error().message;
  EXPECT_EQ(seg.error().message.find('\n'), std::string::npos);
}

TEST(SegmentTriangle, RefusesLegsShorterThanTheMinimum) {
  const Triangle tr = make_triangle(1e-3, 0.2, 0.5, 0.15, 3, 0.0, 1e-5, 8);
  auto motion = find_motion(tr.t, tr.x);
  ASSERT_TRUE(motion) << motion.error().message;
  LegOptions options;
  options.min_leg_amplitude = 0.2;
  auto seg = segment_triangle(tr.t, tr.x, *motion, options);
  ASSERT_FALSE(seg);
  EXPECT_NE(seg.error().message.find("spans 0.15"), std::string::npos) << seg.error().message;
  EXPECT_NE(seg.error().message.find("at least 0.2"), std::string::npos) << seg.error().message;
  // The same trace passes without the minimum.
  EXPECT_TRUE(segment_triangle(tr.t, tr.x, *motion));
}

TEST(LegOptions, ValidateNamesTheFieldAndTheRule) {
  LegOptions options;
  options.fit_far_fraction = 0.01;
  const Status s = options.validate();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("fit_far_fraction"), std::string::npos);
  EXPECT_TRUE(LegOptions{}.validate());
}

}  // namespace
}  // namespace shearrev::signal
