// rates.csv of `shearrev reversal`: read (results/rates_table) and used as flow-curve sources
// (flow/rates_source).
#include "results/rates_table.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "test_paths.hpp"

namespace shearrev::flow {
namespace {
using results::looks_like_rates_table;
using results::parse_rates_table;

const std::string kHeader =
    "input,temperature_C,eta0_Pa_s,shear_rate_1_per_s,n_reversals,eta_inf,eta_inf_stderr,eta_H,"
    "eta_H_stderr,eta_C,eta_C_stderr\n";

TEST(ParseReversalRates, ReadsEveryColumnAndQuotedInputNames) {
  const std::string text = kHeader +
                           "\"/data/run 1, 25C.csv\",25,0.5,2,4,30,0.3,10,0.1,20,0.2\n"
                           "/data/run2.csv,,0.5,5,3,31,,11,0.1,,\n";
  auto t = parse_rates_table(text, "rates.csv");
  ASSERT_TRUE(t) << t.error().message;
  ASSERT_EQ(t->rows.size(), 2u);
  EXPECT_EQ(t->rows[0].input, "/data/run 1, 25C.csv");
  EXPECT_EQ(t->rows[0].line, 2u);
  EXPECT_DOUBLE_EQ(t->rows[0].temperature_C, 25.0);
  EXPECT_DOUBLE_EQ(t->rows[0].eta0_Pa_s, 0.5);
  EXPECT_EQ(t->rows[0].n_reversals, 4u);
  EXPECT_DOUBLE_EQ(t->rows[0].eta_C_stderr, 0.2);
  // Empty cells are "not finite", never a parse error.
  EXPECT_TRUE(std::isnan(t->rows[1].temperature_C));
  EXPECT_TRUE(std::isnan(t->rows[1].eta_inf_stderr));
  EXPECT_TRUE(std::isnan(t->rows[1].eta_C));
  // sigma = eta_inf eta0 gammadot, exactly.
  EXPECT_DOUBLE_EQ(t->rows[0].steady_stress_Pa(), 30.0 * 0.5 * 2.0);
}

TEST(ParseReversalRates, NamesTheLineAndColumnOfABadCell) {
  auto t = parse_rates_table(kHeader + "a,25,1,2,4,abc,0.3,10,0.1,20,0.2\n", "r.csv");
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message.find("r.csv:2"), std::string::npos) << t.error().message;
  EXPECT_NE(t.error().message.find("eta_inf"), std::string::npos) << t.error().message;
  EXPECT_NE(t.error().message.find("abc"), std::string::npos) << t.error().message;
}

TEST(ParseReversalRates, AMissingColumnListsTheColumnsThatAreThere) {
  auto t = parse_rates_table("input,temperature_C,eta0_Pa_s\nx,1,2\n", "r.csv");
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message.find("shear_rate_1_per_s"), std::string::npos);
  EXPECT_NE(t.error().message.find("input, temperature_C, eta0_Pa_s"), std::string::npos)
      << t.error().message;
}

TEST(ParseReversalRates, RejectsRowsWithTheWrongFieldCountAndUnclosedQuotes) {
  EXPECT_FALSE(parse_rates_table(kHeader + "a,25,1\n", "r.csv"));
  auto t = parse_rates_table(kHeader + "\"a,25,1,2,4,30,0.3,10,0.1,20,0.2\n", "r.csv");
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message.find("quoted"), std::string::npos) << t.error().message;
  EXPECT_FALSE(parse_rates_table(kHeader + "a,25,1,2,-1,30,0.3,10,0.1,20,0.2\n", "r.csv"));
}

TEST(LooksLikeReversalRates, TellsARatesHeaderFromAFlowCurveFile) {
  EXPECT_TRUE(looks_like_rates_table(kHeader));
  EXPECT_FALSE(looks_like_rates_table("shear rate [1/s],stress [Pa]\n1,2\n"));
  EXPECT_FALSE(looks_like_rates_table(""));
}

TEST(ReversalCurves, GroupStatesByTemperatureSortedByRateForEachComponent) {
  const std::string text = kHeader +
                           "a,25,2,5,4,30,0.3,10,0.1,20,0.2\n"
                           "b,40,1,1,4,12,0.3,8,0.1,4,0.2\n"
                           "c,25.2,2,1,4,25,0.3,9,0.1,16,0.2\n";
  auto t = parse_rates_table(text, "rates.csv");
  ASSERT_TRUE(t) << t.error().message;
  auto rel = reversal_relative_curves(*t, ReversalComponent::kContact);
  ASSERT_TRUE(rel) << rel.error().message;
  ASSERT_EQ(rel->size(), 2u);  // 25 and 25.2 C merge (within 0.5 K); 40 C apart
  const auto& s25 = rel->front();
  EXPECT_NEAR(s25.temperature_C, 25.1, 1e-12);
  ASSERT_EQ(s25.size(), 2u);
  // Sorted by rate: row c (rate 1) first. Stress is the steady one: eta_inf eta0 rate.
  EXPECT_DOUBLE_EQ(s25.stress_Pa[0], 25.0 * 2.0 * 1.0);
  EXPECT_DOUBLE_EQ(s25.relative_viscosity[0], 16.0);
  EXPECT_DOUBLE_EQ(s25.relative_viscosity_stderr[1], 0.2);
  EXPECT_EQ(s25.usable_count(), 2u);
  EXPECT_NE(s25.label.find("eta_C"), std::string::npos);

  auto curves = reversal_flow_curves(*t, ReversalComponent::kHydrodynamic);
  ASSERT_TRUE(curves) << curves.error().message;
  ASSERT_EQ(curves->size(), 2u);
  const auto& p = curves->front().points[1];  // row a
  EXPECT_DOUBLE_EQ(p.shear_rate_1_per_s, 5.0);
  EXPECT_DOUBLE_EQ(p.stress_Pa, 30.0 * 2.0 * 5.0);
  EXPECT_DOUBLE_EQ(p.viscosity_Pa_s, 10.0 * 2.0);  // eta_H in Pa s
}

TEST(ReversalCurves, FlagNegativeAndMissingValuesInsteadOfDroppingThem) {
  const std::string text = kHeader +
                           "a,25,1,5,4,30,0.3,10,0.1,-2,0.2\n"
                           "b,25,1,2,4,28,0.3,9,0.1,,\n"
                           "c,25,1,1,4,26,0.3,9,0.1,17,0.2\n";
  auto t = parse_rates_table(text, "rates.csv");
  ASSERT_TRUE(t) << t.error().message;
  auto rel = reversal_relative_curves(*t, ReversalComponent::kContact);
  ASSERT_TRUE(rel) << rel.error().message;
  ASSERT_EQ(rel->size(), 1u);
  const auto& c = rel->front();
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.flags[0], 0u);                              // c, rate 1
  EXPECT_NE(c.flags[1] & kFlagNotFinite, 0u);             // b: empty eta_C
  EXPECT_NE(c.flags[2] & kFlagNonPositiveViscosity, 0u);  // a: eta_C < 0
  EXPECT_EQ(c.usable_count(), 1u);
}

TEST(ReversalCurves, RowsWithoutTemperatureFormOneStateAndAnEmptyTableIsAnError) {
  auto t = parse_rates_table(kHeader + "a,,1,5,4,30,0.3,10,0.1,20,0.2\n", "rates.csv");
  ASSERT_TRUE(t);
  auto rel = reversal_relative_curves(*t, ReversalComponent::kSteady);
  ASSERT_TRUE(rel);
  ASSERT_EQ(rel->size(), 1u);
  EXPECT_TRUE(std::isnan(rel->front().temperature_C));
  auto empty = parse_rates_table(kHeader, "rates.csv");
  ASSERT_TRUE(empty);
  EXPECT_FALSE(reversal_relative_curves(*empty, ReversalComponent::kSteady));
  EXPECT_FALSE(reversal_flow_curves(*empty, ReversalComponent::kSteady));
}

TEST(ParseReversalComponent, AcceptsTheShortAndLongNames) {
  EXPECT_EQ(*parse_reversal_component("inf"), ReversalComponent::kSteady);
  EXPECT_EQ(*parse_reversal_component("H"), ReversalComponent::kHydrodynamic);
  EXPECT_EQ(*parse_reversal_component("contact"), ReversalComponent::kContact);
  EXPECT_FALSE(parse_reversal_component("eta"));
}

// A rates.csv written by `shearrev reversal` itself (tests/fixtures/flow/README.md says how).
TEST(ParseReversalRates, ReadsARatesFileWrittenByTheReversalCommand) {
  const auto path = testing::fixtures_dir() / "flow" / "reversal_rates.csv";
  std::ifstream in(path, std::ios::binary);
  ASSERT_TRUE(in) << path;
  std::stringstream ss;
  ss << in.rdbuf();
  auto t = parse_rates_table(ss.str(), path.string());
  ASSERT_TRUE(t) << t.error().message;
  ASSERT_GE(t->rows.size(), 2u);
  for (const auto& r : t->rows) {
    EXPECT_GT(r.shear_rate_1_per_s, 0.0);
    EXPECT_GT(r.eta_inf, 0.0);
    // eta_C = eta_inf - eta_H (the decomposition), to the rounding of 10 digits.
    EXPECT_NEAR(r.eta_C, r.eta_inf - r.eta_H, 1e-6 * r.eta_inf);
  }
}

}  // namespace
}  // namespace shearrev::flow
