// The one CSV reader of the result tables (results/table.hpp).
#include "results/table.hpp"

#include <gtest/gtest.h>

#include <string>

namespace shearrev::results {
namespace {

TEST(ParseTable, ReadsQuotedCellsAndNamesTheLineOfABadNumber) {
  auto t = parse_table("# comment\na,b\n\"x,1\",2\ny,z\n", "t.csv");
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t->rows.size(), 2u);
  EXPECT_EQ(t->rows[0][0], "x,1");
  auto b = t->numbers("b");
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("t.csv:4"), std::string::npos) << b.error().message;
  auto missing = t->numbers("c");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("a, b"), std::string::npos);
}

TEST(ParseTable, RejectsARowWithTheWrongNumberOfCells) {
  auto t = parse_table("a,b\n1,2,3\n", "t.csv");
  ASSERT_FALSE(t);
  EXPECT_NE(t.error().message.find("t.csv:2"), std::string::npos) << t.error().message;
}

TEST(ParseTable, TrimsBlanksAroundUnquotedCellsButKeepsThemInsideQuotes) {
  auto t = parse_table("a, b\n 1 ,\t\" x \"\n", "t.csv");
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t->columns[1], "b");
  EXPECT_EQ(t->rows[0][0], "1");
  EXPECT_EQ(t->rows[0][1], " x ");
  EXPECT_EQ(t->header_line, 1u);
}

}  // namespace
}  // namespace shearrev::results
