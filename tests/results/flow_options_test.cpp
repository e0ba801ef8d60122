// provenance.options of `eta0`, `mastercurve` and `onset` (lib/results/flow_options): every
// field of each struct's one list is in the JSON (the list's length is the object's size, so no
// field is left out or written twice), every field changed from its default reads back equal,
// and a key of the wrong type is a one-line error naming it.
#include "results/flow_options.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

namespace shearrev::results {
namespace {

using nlohmann::json;

// Sets a field to a value that no default has (a different one for each field).
struct Perturb {
  int n = 0;
  template <class T>
  void operator()(std::string_view, T& field) {
    ++n;
    if constexpr (IsOptional<T>::value) {
      typename T::value_type inner{};
      Perturb{n}(std::string_view(), inner);
      field = inner;
    } else if constexpr (std::is_same_v<T, bool>) {
      field = !field;
    } else if constexpr (std::is_same_v<T, double>) {
      field = 1000.5 + n;
    } else if constexpr (std::is_integral_v<T>) {
      field = static_cast<T>(700 + n);
    } else if constexpr (std::is_same_v<T, std::string>) {
      field = "value " + std::to_string(n);
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      field = {1.5 * n, -2.0};
    } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      field = {"a=" + std::to_string(n), "b=2"};
    } else {
      static_assert(std::is_same_v<T, json>);
      field = {{"path", "sim.csv"}, {"sha256", std::to_string(n)}};
    }
  }
};

template <class Options>
void check_every_field_round_trips() {
  Options defaults;
  std::size_t fields = 0;
  Options::visit(defaults, [&fields](std::string_view, const auto&) { ++fields; });
  EXPECT_EQ(options_json(defaults).size(), fields) << "a key written twice or left out";

  Options changed;
  Options::visit(changed, Perturb{});
  const json j = options_json(changed);
  EXPECT_EQ(j.size(), fields);
  auto back = read_options<Options>(j, "summary.json");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(options_json(*back), j);  // every field read back to the value written
  // Every field did change, so the round trip says something about each.
  const json unchanged = options_json(defaults);
  Options::visit(defaults, [&](std::string_view key, const auto&) {
    EXPECT_NE(unchanged.at(std::string(key)), j.at(std::string(key))) << key;
  });
}

TEST(FlowOptions, Eta0ProvenanceHoldsEveryFieldAndReadsItBack) {
  check_every_field_round_trips<Eta0RunOptions>();
}
TEST(FlowOptions, MasterCurveProvenanceHoldsEveryFieldAndReadsItBack) {
  check_every_field_round_trips<MasterCurveRunOptions>();
}
TEST(FlowOptions, OnsetProvenanceHoldsEveryFieldAndReadsItBack) {
  check_every_field_round_trips<OnsetRunOptions>();
}

TEST(FlowOptions, KeepsTheKeyNamesOfTheFilesWrittenBeforeTheLists) {
  const json eta0 = options_json(Eta0RunOptions{});
  for (const char* key :
       {"model", "tref_C", "torque_resolution_N_m", "stress_per_torque_Pa_per_N_m", "T0_fixed_K",
        "T0_prior_K", "T0_prior_sigma_K", "merge_tolerance_K", "plateau", "plateau_method",
        "strict", "temperatures", "block_temperatures"}) {
    EXPECT_TRUE(eta0.contains(key)) << key;
  }
  const json mc = options_json(MasterCurveRunOptions{});
  EXPECT_TRUE(mc["y2"].is_null());
  EXPECT_TRUE(mc["solvent"].is_null());
  EXPECT_EQ(mc["horizontal"], true);
  const json onset = options_json(OnsetRunOptions{});
  EXPECT_TRUE(onset["sim"].is_null());
  EXPECT_EQ(onset["bootstrap_replicas"], 200);
}

TEST(FlowOptions, NamesAKeyOfTheWrongType) {
  json j = options_json(OnsetRunOptions{});
  j["n_starts"] = "five";
  auto bad = read_options<OnsetRunOptions>(j, "out/summary.json");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("out/summary.json: provenance.options.n_starts"),
            std::string::npos)
      << bad.error().message;
  EXPECT_NE(bad.error().message.find("expected a whole number"), std::string::npos)
      << bad.error().message;
}

}  // namespace
}  // namespace shearrev::results
