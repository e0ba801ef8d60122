#include "core/time_axis.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "core/dataset.hpp"

namespace shearrev {
namespace {

// The times sample_times stores for a uniform base: the axis must give these bits.
std::vector<double> stored_times(TimeBase base, std::size_t n) {
  Block b;
  b.name = "b";
  Channel c = make_channel("x", std::vector<double>(n, 0.0), "V");
  c.time_base = base;
  b.channels.push_back(c);
  auto t = sample_times(b, b.channels.front(), "f");
  EXPECT_TRUE(t) << t.error().message;
  return t ? *t : std::vector<double>{};
}

TEST(TimeAxis, AUniformAxisGivesTheBitsSampleTimesStoresAtEveryIndexAndInEverySubspan) {
  const TimeBase base{.t0_s = 12.345678901, .dt_s = 1.0 / 10000.0};
  const std::size_t n = 100003;
  const std::vector<double> stored = stored_times(base, n);
  const TimeAxis uniform = TimeAxis::uniform(base, n);
  const TimeAxis view = stored;
  ASSERT_EQ(uniform.size(), n);
  EXPECT_TRUE(uniform.is_uniform());
  EXPECT_FALSE(view.is_uniform());
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(uniform[i], stored[i]) << i;
  // A subspan of a subspan keeps the whole axis' index, so t0 + (offset + i) dt is unchanged.
  const TimeAxis inner = uniform.subspan(777, 5000).subspan(33, 100);
  const TimeAxis inner_view = view.subspan(777, 5000).subspan(33, 100);
  ASSERT_EQ(inner.size(), 100u);
  for (std::size_t i = 0; i < inner.size(); ++i) {
    EXPECT_EQ(inner[i], stored[777 + 33 + i]);
    EXPECT_EQ(inner_view[i], stored[777 + 33 + i]);
  }
  EXPECT_EQ(uniform.first(10).back(), stored[9]);
  EXPECT_EQ(uniform.last(10).front(), stored[n - 10]);
  EXPECT_TRUE(uniform.stored().empty());
  EXPECT_EQ(view.stored().data(), stored.data());
}

TEST(TimeAxis, LowerAndUpperBoundFindTheSameIndexOnAUniformAxisAsOnItsStoredTimes) {
  const TimeBase base{.t0_s = -0.5, .dt_s = 1e-3};
  const std::size_t n = 4097;
  const std::vector<double> stored = stored_times(base, n);
  const TimeAxis uniform = TimeAxis::uniform(base, n);
  for (double probe : {-1.0, -0.5, -0.4995, 0.0, 0.0005, 1.234, 3.596, 3.6, 10.0}) {
    const auto lo = std::lower_bound(uniform.begin(), uniform.end(), probe) - uniform.begin();
    const auto up = std::upper_bound(uniform.begin(), uniform.end(), probe) - uniform.begin();
    EXPECT_EQ(lo, std::lower_bound(stored.begin(), stored.end(), probe) - stored.begin()) << probe;
    EXPECT_EQ(up, std::upper_bound(stored.begin(), stored.end(), probe) - stored.begin()) << probe;
  }
}

TEST(TimeAxis, IsCertainlyIncreasingOnlyWhenItsIntervalIsWellAboveTheRoundingOfItsTimes) {
  EXPECT_TRUE(TimeAxis::uniform({.t0_s = 0.0, .dt_s = 1e-4}, 10000000).certainly_increasing());
  EXPECT_TRUE(TimeAxis::uniform({.t0_s = 1.7e9, .dt_s = 1e-3}, 1000).certainly_increasing());
  // A Unix-epoch clock at 1 ns: an ulp of 1.7e9 s is 2.4e-7 s, so computed times repeat.
  const TimeAxis fine = TimeAxis::uniform({.t0_s = 1.7e9, .dt_s = 1e-9}, 1000);
  EXPECT_FALSE(fine.certainly_increasing());
  bool repeats = false;
  for (std::size_t i = 1; i < fine.size(); ++i) repeats = repeats || !(fine[i] > fine[i - 1]);
  EXPECT_TRUE(repeats);  // so the per-sample check it asks for is needed
  const std::vector<double> stored{0.0, 1.0, 2.0};
  EXPECT_FALSE(TimeAxis(stored).certainly_increasing());  // stored times are always checked
  EXPECT_FALSE(TimeAxis::uniform({.t0_s = 0.0, .dt_s = 1e-3}, 0).certainly_increasing());
}

TEST(SampleTimes, HoldsAUniformBaseWithoutStoringItAndGivesItsTimesOnRequest) {
  const TimeBase base{.t0_s = 2.0, .dt_s = 0.25};
  const SampleTimes uniform = SampleTimes::uniform(base, 5);
  EXPECT_TRUE(uniform.is_uniform());
  EXPECT_TRUE(uniform.stored().empty());
  EXPECT_EQ(uniform.size(), 5u);
  EXPECT_EQ(uniform.to_vector(), (std::vector<double>{2.0, 2.25, 2.5, 2.75, 3.0}));
  EXPECT_EQ(uniform.axis()[3], 2.75);
  SampleTimes stored = std::vector<double>{1.0, 2.0, 4.0};
  EXPECT_FALSE(stored.is_uniform());
  EXPECT_EQ(stored.back(), 4.0);
  EXPECT_EQ(stored.axis().stored().size(), 3u);
  const std::vector<double> buffer = stored.release_storage();
  EXPECT_EQ(buffer.size(), 3u);
  EXPECT_TRUE(stored.empty());
}

}  // namespace
}  // namespace shearrev
