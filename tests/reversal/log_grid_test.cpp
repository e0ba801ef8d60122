#include "reversal/log_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace shearrev::reversal {
namespace {

TEST(LogStrainGrid, HasFiftyGeometricBinsPerDecadeFromTheMinimumToTheMaximum) {
  const LogStrainGrid grid(1e-3, 10.0, 50);
  ASSERT_EQ(grid.size(), 200u);  // four decades
  EXPECT_DOUBLE_EQ(grid.lower_edge(0), 1e-3);
  EXPECT_NEAR(grid.upper_edge(199), 10.0, 1e-12);
  for (std::size_t j = 0; j < grid.size(); ++j) {
    EXPECT_NEAR(std::log10(grid.upper_edge(j) / grid.lower_edge(j)), 0.02, 1e-12);
    EXPECT_NEAR(grid.centre(j), std::sqrt(grid.lower_edge(j) * grid.upper_edge(j)), 1e-15);
  }
}

TEST(LogStrainGrid, CoversAMaximumBetweenDecadesWithOneMoreBin) {
  const LogStrainGrid grid(1e-3, 7.0, 50);
  EXPECT_GE(grid.upper_edge(grid.size() - 1), 7.0);
  EXPECT_LT(grid.lower_edge(grid.size() - 1), 7.0);
}

TEST(LogStrainGrid, FindsTheBinOfAStrainWithOrWithoutAHint) {
  const LogStrainGrid grid(1e-3, 10.0, 50);
  EXPECT_EQ(grid.find(5e-4), grid.size());
  EXPECT_EQ(grid.find(10.5), grid.size());
  EXPECT_EQ(grid.find(1e-3), 0u);
  std::size_t hint = 0;
  for (double g = 1e-3; g < 10.0; g *= 1.003) {
    const std::size_t j = grid.find(g);
    ASSERT_LT(j, grid.size());
    EXPECT_GE(g, grid.lower_edge(j));
    EXPECT_LT(g, grid.upper_edge(j));
    EXPECT_EQ(grid.find_near(g, hint), j);
    hint = j;
  }
  EXPECT_EQ(grid.find_near(5.0, 0), grid.find(5.0));  // far from the hint
}

}  // namespace
}  // namespace shearrev::reversal
