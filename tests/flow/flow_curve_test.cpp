#include "flow/flow_curve.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "flow/synthetic.hpp"

namespace shearrev::flow {
namespace {

FlowCurve three_points() {
  const std::vector<double> stress = {1e-3, -0.5, 10.0};
  const std::vector<double> rate = {1.0, 1.0, 2.0};
  auto c = make_flow_curve("25 C", 25.0, stress, rate);
  EXPECT_TRUE(c.has_value());
  return *c;
}

TEST(FlagPoints, FlagsSubResolutionAndNegativeStressButKeepsEveryPoint) {
  const FlowCurve curve = three_points();
  // 1e-3 Pa / 2.445e5 Pa per N m = 4e-9 N m < 1e-7 N m resolution; 10 Pa -> 4e-5 N m is fine.
  auto flagged = flag_points(curve, {.stress_per_torque_Pa_per_N_m = 2.445e5});
  ASSERT_TRUE(flagged.has_value()) << flagged.error().message;
  ASSERT_EQ(flagged->curve.points.size(), 3u);
  EXPECT_EQ(flagged->curve.points[0].flags, kFlagBelowTorqueResolution);
  EXPECT_TRUE(flagged->curve.points[1].flags & kFlagNonPositiveStress);
  EXPECT_TRUE(flagged->curve.points[1].flags & kFlagNonPositiveViscosity);
  EXPECT_TRUE(flagged->curve.points[2].usable());
  EXPECT_EQ(flagged->summary.n_usable, 1u);
  EXPECT_EQ(flagged->summary.n_below_torque_resolution, 1u);
  EXPECT_FALSE(flagged->summary.warnings.empty());
  EXPECT_EQ(curve.points[0].flags, 0u) << "the input is not modified";
}

TEST(FlagPoints, UsesMeasuredTorqueWhenKnownAndHonoursUserExclusions) {
  FlowCurve curve = three_points();
  curve.points[2].torque_N_m = 5e-8;  // below resolution although the stress is large
  auto flagged = flag_points(curve, {.excluded_points = {0}});
  ASSERT_TRUE(flagged.has_value());
  EXPECT_EQ(flagged->curve.points[0].flags, kFlagUserExcluded);
  EXPECT_EQ(flagged->curve.points[2].flags, kFlagBelowTorqueResolution);
}

TEST(FlagPoints, RejectsAnExcludedIndexBeyondTheCurve) {
  auto flagged = flag_points(three_points(), {.excluded_points = {7}});
  ASSERT_FALSE(flagged.has_value());
  EXPECT_NE(flagged.error().message.find("excluded point 7"), std::string::npos);
}

TEST(MakeFlowCurve, RejectsColumnsOfDifferentLengths) {
  const std::vector<double> s = {1.0, 2.0}, r = {1.0};
  auto c = make_flow_curve("x", 20.0, s, r);
  ASSERT_FALSE(c.has_value());
  EXPECT_NE(c.error().message.find("shear rate"), std::string::npos);
}

TEST(RelativeViscosity, DividesByEta0AndKeepsFlags) {
  auto flagged = flag_points(three_points(), {.stress_per_torque_Pa_per_N_m = 2.445e5});
  ASSERT_TRUE(flagged.has_value());
  auto rel = relative_viscosity(flagged->curve, 0.5);
  ASSERT_TRUE(rel.has_value());
  EXPECT_DOUBLE_EQ(rel->relative_viscosity[2], 5.0 / 0.5);
  EXPECT_EQ(rel->flags[0], kFlagBelowTorqueResolution);
  EXPECT_EQ(rel->usable_count(), 1u);
}

TEST(RelativeViscosity, RejectsANonPositiveEta0AndPassesOnModelErrors) {
  EXPECT_FALSE(relative_viscosity(three_points(), 0.0).has_value());
  auto rel = relative_viscosity(three_points(), [](double) -> Expected<double> {
    return make_error(ErrorCode::kInvalidArgument, "no model");
  });
  ASSERT_FALSE(rel.has_value());
  EXPECT_NE(rel.error().message.find("25 C"), std::string::npos);
}

TEST(MergeSameTemperature, MergesStatesWithinHalfAKelvin) {
  FlowCurve a = three_points(), b = three_points(), c = three_points();
  b.temperature_C = 25.3;
  c.temperature_C = 40.0;
  const std::vector<FlowCurve> in = {a, b, c};
  const auto merged = merge_same_temperature(in, 0.5);
  ASSERT_EQ(merged.size(), 2u);
  EXPECT_EQ(merged[0].points.size(), 6u);
  EXPECT_NEAR(merged[0].temperature_C, 25.15, 1e-12);
}

TEST(SyntheticNewtonian, ProducesSubResolutionPointsAtLowRates) {
  auto curve = synthetic_newtonian_curve({.eta0_Pa_s = 0.01, .min_rate_1_per_s = 1e-3});
  ASSERT_TRUE(curve.has_value());
  auto flagged = flag_points(*curve);
  ASSERT_TRUE(flagged.has_value());
  // torque = eta0 rate / 2.445e5: below 1e-7 N m for rates < 2.4 1/s -> many flagged points.
  EXPECT_GT(flagged->summary.n_below_torque_resolution, 5u);
  EXPECT_GT(flagged->summary.n_usable, 5u);
}

}  // namespace
}  // namespace shearrev::flow
