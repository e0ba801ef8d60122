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
