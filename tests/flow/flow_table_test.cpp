#include "flow/flow_table.hpp"

#include <gtest/gtest.h>

namespace shearrev::flow {
namespace {

Dataset two_blocks() {
  Dataset d;
  d.path = "sweep.txt";
  Block a;
  a.name = "Step 1 - 25 °C";
  a.channels.push_back({"Shear rate", "1/s", {1.0, 10.0}, 2, true, {}, "", {}});
  a.channels.push_back({"Shear stress", "Pa", {2.0, 20.0}, 2, true, {}, "", {}});
  a.channels.push_back({"Viscosity", "mPa·s", {2000.0, 2000.0}, 2, true, {}, "", {}});
  a.channels.push_back({"Torque", "µN·m", {8.0, 80.0}, 2, true, {}, "", {}});
  Block b = a;
  b.name = "Step 2";
  b.channels.push_back({"Temperature", "°C", {39.9, 40.1}, 2, true, {}, "", {}});
  d.blocks = {a, b};
  return d;
}

TEST(FlowCurvesFromDataset, ConvertsUnitsAndFindsTemperatures) {
  auto table = flow_curves_from_dataset(two_blocks());
  ASSERT_TRUE(table.has_value()) << table.error().message;
  ASSERT_EQ(table->curves.size(), 2u);
  EXPECT_DOUBLE_EQ(table->curves[0].points[0].viscosity_Pa_s, 2.0);
  EXPECT_DOUBLE_EQ(table->curves[0].points[1].torque_N_m, 80e-6);
  EXPECT_DOUBLE_EQ(table->curves[0].temperature_C, 25.0);  // from the block name, with a warning
  EXPECT_FALSE(table->warnings.empty());
  EXPECT_NEAR(table->curves[1].temperature_C, 40.0, 1e-12);  // from the temperature channel
}

TEST(FlowCurvesFromDataset, NamesTheChannelThatIsMissingOrHasAnUnknownUnit) {
  auto missing = flow_curves_from_dataset(two_blocks(), {.stress = "Tau"});
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("'Tau' not found"), std::string::npos);
  EXPECT_NE(missing.error().message.find("Shear rate"), std::string::npos);
  Dataset d = two_blocks();
  d.blocks[0].channels[2].unit = "furlong";
  auto bad_unit = flow_curves_from_dataset(d);
  ASSERT_FALSE(bad_unit.has_value());
  EXPECT_NE(bad_unit.error().message.find("furlong"), std::string::npos);
  EXPECT_NE(bad_unit.error().message.find("Viscosity"), std::string::npos);
}

}  // namespace
}  // namespace shearrev::flow

namespace shearrev::flow {
namespace {

Block flow_block(std::string name, double eta_Pa_s) {
  Block b;
  b.name = std::move(name);
  b.channels.push_back(make_channel("Shear Rate", {1.0, 10.0}, "1/s"));
  b.channels.push_back(make_channel("Shear Stress", {eta_Pa_s, 10.0 * eta_Pa_s}, "Pa"));
  b.channels.push_back(make_channel("Viscosity", {eta_Pa_s, eta_Pa_s}, "Pa s"));
  return b;
}

TEST(BlockTemperature, ReadsANumberBeforeCInTheNameWithAWarning) {
  Dataset d;
  d.path = "names.txt";
  std::vector<std::string> warnings;
  // A '-' glued to a word is a separator (RheoCompass "Curve-75C"), else a sign (TRIOS).
  EXPECT_EQ(block_temperature_C(d, flow_block("Steady State Viscosity Curve-75C", 1), warnings),
            75.0);
  EXPECT_EQ(block_temperature_C(d, flow_block("Steady State Viscosity Curve-LO80C", 1), warnings),
            80.0);
  EXPECT_EQ(block_temperature_C(d, flow_block("Frequency sweep (-40.0 \u00b0C)", 1), warnings),
            -40.0);
  EXPECT_EQ(block_temperature_C(d, flow_block("run 3 at 25,5 C", 1), warnings), 25.5);
  EXPECT_EQ(block_temperature_C(d, flow_block("Steady State Viscosity Curve", 1), warnings),
            std::nullopt);
  ASSERT_EQ(warnings.size(), 4U);
  EXPECT_NE(warnings[0].find("taken from the block name"), std::string::npos);
  EXPECT_NE(warnings[0].find("Curve-75C"), std::string::npos);
}

TEST(BlockTemperature, PrefersTheChannelThenMetadataOverTheName) {
  Dataset d;
  d.path = "x.txt";
  std::vector<std::string> warnings;
  Block b = flow_block("sweep 30 C", 1);
  b.properties.set("temperature_C", "31");
  EXPECT_EQ(block_temperature_C(d, b, warnings), 31.0);
  b.channels.push_back(make_channel("Temperature", {305.15, 305.15}, "K"));
  EXPECT_NEAR(*block_temperature_C(d, b, warnings), 32.0, 1e-9);  // kelvin converted
  EXPECT_TRUE(warnings.empty());
}

TEST(FlowCurvesFromDataset, SkipsAStateWithoutTemperatureWithAWarningNamingIt) {
  Dataset d;
  d.path = "rc.txt";
  d.blocks = {flow_block("Curve-LO80C", 0.01), flow_block("Steady State Viscosity Curve", 0.05)};
  auto table = flow_curves_from_dataset(d);
  ASSERT_TRUE(table.has_value()) << table.error().message;
  ASSERT_EQ(table->curves.size(), 1U);
  EXPECT_EQ(table->curves[0].temperature_C, 80.0);
  bool named = false;
  for (const auto& w : table->warnings) {
    named = named || (w.find("'Steady State Viscosity Curve'") != std::string::npos &&
                      w.find("skipped") != std::string::npos);
  }
  EXPECT_TRUE(named);
  d.blocks.erase(d.blocks.begin());
  auto none = flow_curves_from_dataset(d);
  ASSERT_FALSE(none.has_value());
  EXPECT_NE(none.error().message.find("rc.txt"), std::string::npos);
}

TEST(FlowCurvesFromDataset, AcceptsChannelsAlreadyInSiAndRejectsAWrongQuantity) {
  Dataset d;
  d.path = "si.csv";
  d.blocks = {flow_block("b", 2.0)};
  d.blocks[0].properties.set("temperature_C", "25");
  auto table = flow_curves_from_dataset(d);
  ASSERT_TRUE(table.has_value()) << table.error().message;
  EXPECT_DOUBLE_EQ(table->curves[0].points[1].viscosity_Pa_s, 2.0);
  d.blocks[0].channels[0].unit = "rad/s";
  auto wrong = flow_curves_from_dataset(d);
  ASSERT_FALSE(wrong.has_value());
  EXPECT_NE(wrong.error().message.find("si.csv: block 'b': channel 'Shear Rate'"),
            std::string::npos);
  EXPECT_NE(
      wrong.error().message.find("'rad/s' measures angular frequency; expected a shear rate unit"),
      std::string::npos);
}

TEST(FlowCurvesFromDataset, StatesOfTwoFilesAtTheSameTemperatureMerge) {
  Dataset a;
  a.path = "a.csv";
  a.blocks = {flow_block("a 25 C", 1.0)};
  Dataset b;
  b.path = "b.csv";
  b.blocks = {flow_block("b", 1.1)};
  b.blocks[0].channels.push_back(make_channel("Temperature", {25.2, 25.4}, "degC"));
  auto ta = flow_curves_from_dataset(a);
  auto tb = flow_curves_from_dataset(b);
  ASSERT_TRUE(ta.has_value() && tb.has_value());
  std::vector<FlowCurve> curves = {ta->curves[0], tb->curves[0]};
  const auto merged = merge_same_temperature(curves);  // 25.0 and 25.3 C: within 0.5 K
  ASSERT_EQ(merged.size(), 1U);
  EXPECT_EQ(merged[0].points.size(), 4U);
}

}  // namespace
}  // namespace shearrev::flow
