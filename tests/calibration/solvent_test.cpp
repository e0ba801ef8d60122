#include "calibration/solvent.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

namespace shearrev::calibration {
namespace {

using ::testing::HasSubstr;

// The table values of docs/physics.md section 4.2 / 7.3 are printed to 3-4 significant figures, so
// a relative tolerance of 0.5 % (half a unit in the last printed digit of a 3-figure value)
// checks the formula without demanding digits the table does not have.
constexpr double kTableRelTol = 5e-3;

double cheng_mPa_s(double c, double t) {
  auto v = cheng_viscosity(c, t);
  EXPECT_TRUE(v) << v.error().message;
  return v ? 1e3 * *v : std::nan("");
}

TEST(ChengViscosity, ReproducesTheReferenceTable) {
  struct Row {
    double t, water, glycerol, c50, c80, c90;
  };
  const Row rows[] = {
      {0, 1.790, 12100, 14.58, 256.4, 1281},   {10, 1.310, 3817, 9.03, 117.9, 499.7},
      {20, 1.005, 1413.8, 6.00, 60.86, 223.8}, {25, 0.893, 905.7, 5.00, 45.35, 156.4},
      {30, 0.800, 597.9, 4.22, 34.51, 112.1},  {40, 0.655, 282.4, 3.11, 21.12, 61.5},
      {50, 0.548, 146.5, 2.38, 13.77, 36.5}};
  for (const Row& r : rows) {
    SCOPED_TRACE(r.t);
    EXPECT_NEAR(cheng_mPa_s(0.0, r.t), r.water, kTableRelTol * r.water);
    EXPECT_NEAR(cheng_mPa_s(1.0, r.t), r.glycerol, kTableRelTol * r.glycerol);
    EXPECT_NEAR(cheng_mPa_s(0.5, r.t), r.c50, kTableRelTol * r.c50);
    EXPECT_NEAR(cheng_mPa_s(0.8, r.t), r.c80, kTableRelTol * r.c80);
    EXPECT_NEAR(cheng_mPa_s(0.9, r.t), r.c90, kTableRelTol * r.c90);
  }
}

TEST(ChengViscosity, GivesLinsSilicaSolventAcrossTheSweep) {
  // docs/physics.md 4.2: C_m = 0.983 gives 0.98 Pa s at 20 C, 4.36 at 5 C, 0.208 at 40 C.
  EXPECT_NEAR(cheng_mPa_s(0.983, 20.0), 980.0, kTableRelTol * 980.0);
  EXPECT_NEAR(cheng_mPa_s(0.983, 5.0), 4360.0, kTableRelTol * 4360.0);
  EXPECT_NEAR(cheng_mPa_s(0.983, 40.0), 208.0, kTableRelTol * 208.0);
}

TEST(ChengMassFraction, InvertsTheFormula) {
  auto c = cheng_mass_fraction(0.98, 20.0);
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_NEAR(*c, 0.983, 5e-4);  // 0.9830 quoted to 4 decimals in docs/physics.md 7.3
  // Exact inversion: the forward formula at the returned C_m reproduces eta0 to 1e-9.
  auto back = cheng_viscosity(*c, 20.0);
  ASSERT_TRUE(back);
  EXPECT_NEAR(*back, 0.98, 1e-9);
  EXPECT_FALSE(cheng_mass_fraction(2.0, 20.0));   // above pure glycerol (1.414 Pa s)
  EXPECT_FALSE(cheng_mass_fraction(1e-4, 20.0));  // below pure water
}

TEST(ChengViscosity, RejectsOutOfRangeInputs) {
  EXPECT_FALSE(cheng_viscosity(1.1, 20.0));
  EXPECT_FALSE(cheng_viscosity(-0.1, 20.0));
  auto hot = cheng_viscosity(0.5, 120.0);
  ASSERT_FALSE(hot);
  EXPECT_THAT(hot.error().message, HasSubstr("0 to 100 C"));
  EXPECT_FALSE(cheng_viscosity(0.5, -5.0));
}

TEST(SolventViscosity, FollowsTheArrheniusFormulaInKelvin) {
  SolventSpec s{.model = "arrhenius", .eta_ref_Pa_s = 1.78, .T_ref_C = 20.0, .Ea_over_R_K = 3000.0};
  auto at_ref = solvent_viscosity(s, 20.0);
  ASSERT_TRUE(at_ref);
  EXPECT_NEAR(*at_ref, 1.78, 1e-12);
  auto at_40 = solvent_viscosity(s, 40.0);
  ASSERT_TRUE(at_40);
  const double expected = 1.78 * std::exp(3000.0 * (1.0 / 313.15 - 1.0 / 293.15));
  EXPECT_NEAR(*at_40, expected, 1e-12 * expected);
  EXPECT_LT(*at_40, 1.78);  // a positive activation energy thins on heating
}

TEST(SolventViscosity, FollowsTheVftFormulaAndRejectsTemperaturesBelowT0) {
  SolventSpec s{.model = "vft", .A_Pa_s = 1e-4, .B_K = 1000.0, .T0_K = 150.0};
  auto v = solvent_viscosity(s, 25.0);
  ASSERT_TRUE(v);
  const double expected = 1e-4 * std::exp(1000.0 / (298.15 - 150.0));
  EXPECT_NEAR(*v, expected, 1e-12 * expected);
  auto cold = solvent_viscosity(s, -150.0);  // 123.15 K < T0
  ASSERT_FALSE(cold);
  EXPECT_THAT(cold.error().message, HasSubstr("T0_K"));
}

TEST(SolventViscosity, ConstantIgnoresTemperatureAndInvalidSpecsAreErrors) {
  SolventSpec s{.model = "constant", .eta0_Pa_s = 0.5};
  auto v = solvent_viscosity(s, 80.0);
  ASSERT_TRUE(v);
  EXPECT_EQ(*v, 0.5);
  s.eta0_Pa_s = -1.0;
  EXPECT_FALSE(solvent_viscosity(s, 20.0));
  EXPECT_FALSE(solvent_viscosity(SolventSpec{.model = "syrup"}, 20.0));
}

TEST(ResolveEta0, PrefersTheEta0Option) {
  Properties props;
  props.set("temperature_C", "30");
  const SolventSpec cheng{.model = "cheng", .glycerol_mass_fraction = 0.983};
  auto c = resolve_eta0(1.5, 25.0, props, cheng, "run.csv");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->eta0_Pa_s, 1.5);
  EXPECT_EQ(c->source, "--eta0");
  ASSERT_TRUE(c->temperature_C.has_value());
  EXPECT_EQ(*c->temperature_C, 25.0);  // the option beats the metadata
}

TEST(ResolveEta0, ThenTheTemperatureOptionWithTheProfileModel) {
  Properties props;
  props.set("temperature_C", "40");
  const SolventSpec cheng{.model = "cheng", .glycerol_mass_fraction = 0.983};
  auto c = resolve_eta0(std::nullopt, 20.0, props, cheng, "run.csv");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_NEAR(c->eta0_Pa_s, 0.98, kTableRelTol * 0.98);
  EXPECT_EQ(c->source, "cheng at 20.0 C from --temperature");
}

TEST(ResolveEta0, ThenTheFileMetadataTemperature) {
  Properties props;
  props.set("temperature_C", "40,0");  // decimal comma, as some lab PCs write it
  const SolventSpec cheng{.model = "cheng", .glycerol_mass_fraction = 0.983};
  auto c = resolve_eta0(std::nullopt, std::nullopt, props, cheng, "run.csv");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_NEAR(c->eta0_Pa_s, 0.208, kTableRelTol * 0.208);
  EXPECT_EQ(c->source, "cheng at 40.0 C from file metadata");
}

TEST(ResolveEta0, UsesAConstantModelWithoutATemperature) {
  auto c = resolve_eta0(std::nullopt, std::nullopt, Properties{},
                        SolventSpec{.model = "constant", .eta0_Pa_s = 1.78}, "run.csv");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->eta0_Pa_s, 1.78);
  EXPECT_FALSE(c->temperature_C.has_value());
}

TEST(ResolveEta0, SaysExactlyWhatToPassWhenNothingIsKnown) {
  auto none = resolve_eta0(std::nullopt, std::nullopt, Properties{}, std::nullopt, "run.csv");
  ASSERT_FALSE(none);
  EXPECT_THAT(none.error().message, HasSubstr("run.csv"));
  EXPECT_THAT(none.error().message, HasSubstr("--eta0 PA_S"));
  auto no_t = resolve_eta0(std::nullopt, std::nullopt, Properties{},
                           SolventSpec{.model = "cheng", .glycerol_mass_fraction = 0.9}, "run.csv");
  ASSERT_FALSE(no_t);
  EXPECT_THAT(no_t.error().message, HasSubstr("--temperature C"));
  auto no_model = resolve_eta0(std::nullopt, 20.0, Properties{}, std::nullopt, "run.csv");
  ASSERT_FALSE(no_model);
  EXPECT_THAT(no_model.error().message, HasSubstr("[solvent]"));
}

TEST(ResolveEta0, RejectsANonNumericMetadataTemperatureAndABadOption) {
  Properties props;
  props.set("temperature_C", "room");
  auto c = resolve_eta0(std::nullopt, std::nullopt, props,
                        SolventSpec{.model = "cheng", .glycerol_mass_fraction = 0.9}, "run.csv");
  ASSERT_FALSE(c);
  EXPECT_THAT(c.error().message, HasSubstr("temperature_C = \"room\""));
  EXPECT_FALSE(resolve_eta0(-1.0, std::nullopt, Properties{}, std::nullopt, "run.csv"));
  // Out of Cheng's range: the error carries the file and the source of the temperature.
  auto hot = resolve_eta0(std::nullopt, 150.0, Properties{},
                          SolventSpec{.model = "cheng", .glycerol_mass_fraction = 0.9}, "run.csv");
  ASSERT_FALSE(hot);
  EXPECT_THAT(hot.error().message, HasSubstr("run.csv"));
  EXPECT_THAT(hot.error().message, HasSubstr("--temperature"));
}

}  // namespace
}  // namespace shearrev::calibration
