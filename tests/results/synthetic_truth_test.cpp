// The truth file of `shearrev synth reversal`: its options list reads back what it writes, and
// unknown keys or wrong types are errors naming the key.
#include "results/synthetic_truth.hpp"

#include <gtest/gtest.h>

#include <string>
#include <type_traits>

namespace shearrev::results {
namespace {

reversal::SyntheticReversalOptions every_field_changed() {
  reversal::SyntheticReversalOptions o;
  int k = 0;
  visit_synthetic_options(o, [&k](const char*, auto& field) {
    using T = std::decay_t<decltype(field)>;
    ++k;
    if constexpr (std::is_same_v<T, bool>) {
      field = !field;
    } else if constexpr (std::is_same_v<T, reversal::MotorResponse>) {
      field = reversal::MotorResponse::kFirstOrder;
    } else {
      field = static_cast<T>(field + static_cast<T>(k));
    }
  });
  return o;
}

TEST(SyntheticOptionsJson, ReadsBackEveryFieldItWrites) {
  const reversal::SyntheticReversalOptions o = every_field_changed();
  const nlohmann::json j = synthetic_options_json(o);
  auto back = synthetic_options_from_json(j);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(synthetic_options_json(*back), j);
  std::size_t fields = 0;
  visit_synthetic_options(o, [&fields](const char*, const auto&) { ++fields; });
  EXPECT_EQ(j.size(), fields);
  EXPECT_EQ(j.at("motor_response"), "first_order");
}

TEST(SyntheticOptionsJson, KeepsTheDefaultsOfKeysNotGiven) {
  auto o = synthetic_options_from_json(nlohmann::json{{"legs", 3}});
  ASSERT_TRUE(o) << o.error().message;
  EXPECT_EQ(o->legs, 3);
  EXPECT_EQ(o->shear_rate_1_per_s, reversal::SyntheticReversalOptions{}.shear_rate_1_per_s);
}

TEST(SyntheticOptionsJson, NamesAnUnknownKeyAndAWrongType) {
  auto unknown = synthetic_options_from_json(nlohmann::json{{"legz", 3}});
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("'legz' unknown"), std::string::npos);
  EXPECT_NE(unknown.error().message.find("legs"), std::string::npos);
  auto wrong = synthetic_options_from_json(nlohmann::json{{"legs", "three"}});
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.error().message.find("legs"), std::string::npos);
  auto motor = synthetic_options_from_json(nlohmann::json{{"motor_response", "jet"}});
  ASSERT_FALSE(motor);
  EXPECT_NE(motor.error().message.find("jet"), std::string::npos);
}

}  // namespace
}  // namespace shearrev::results
