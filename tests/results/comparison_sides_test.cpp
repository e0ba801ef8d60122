// compare's work in the library (lib/results/comparison_sides): the options' rules and the
// one-line errors naming what is missing (the whole comparison is run end to end by
// tests/apps/compare_cli_test.cpp).
#include "results/comparison_sides.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/atomic_file.hpp"
#include "test_paths.hpp"

namespace shearrev::results {
namespace {

namespace fs = std::filesystem;

TEST(CompareOptions, NamesTheFieldItsValueAndTheRule) {
  EXPECT_TRUE(CompareOptions{}.validate());
  const auto tolerance = CompareOptions{.match_tolerance = 1.0}.validate();
  ASSERT_FALSE(tolerance);
  EXPECT_NE(tolerance.error().message.find("match_tolerance 1; expected > 1"), std::string::npos)
      << tolerance.error().message;
  const auto radius = CompareOptions{.radius_m = -1e-6}.validate();
  ASSERT_FALSE(radius);
  EXPECT_NE(radius.error().message.find("radius_m"), std::string::npos);
  EXPECT_FALSE(CompareOptions{.critical_load_N = 0.0}.validate());
}

TEST(LoadExperiment, NamesTheDirectoryAndTheMissingRatesTable) {
  const fs::path dir = testing::scratch_dir("comparison_sides");
  auto missing = load_experiment(dir / "absent");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("not a directory"), std::string::npos);
  auto empty = load_experiment(dir);
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.error().message.find(dir.string() + ": not a `shearrev reversal` result"),
            std::string::npos)
      << empty.error().message;
  auto no_run = load_simulation(dir, reversal::ReversalOptions{});
  ASSERT_FALSE(no_run);
  EXPECT_NE(no_run.error().message.find("virtual_daq.csv missing"), std::string::npos)
      << no_run.error().message;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace shearrev::results
