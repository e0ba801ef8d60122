// The one CSV reader of the result tables (results/table.hpp).
#include "results/table.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "results/eta_rev_curve.hpp"
#include "results/rates_table.hpp"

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

TEST(ParseTable, NumbersTakeAPlusAndNullAndCountsTakeOnlyWholeNumbers) {
  auto t = parse_table("x,n\n+1.5,3\nNULL,2.5\nNaN,-1\n", "t.csv");
  ASSERT_TRUE(t) << t.error().message;
  auto x = t->numbers("x");
  ASSERT_TRUE(x) << x.error().message;
  EXPECT_DOUBLE_EQ((*x)[0], 1.5);
  EXPECT_TRUE(std::isnan((*x)[1]));
  EXPECT_TRUE(std::isnan((*x)[2]));
  auto n = t->counts("n");
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find("t.csv:3: column 'n' holds '2.5'"), std::string::npos)
      << n.error().message;
  auto ok = parse_table("n\n0\n7\n", "c.csv");
  ASSERT_TRUE(ok);
  auto counts = ok->counts("n");
  ASSERT_TRUE(counts) << counts.error().message;
  EXPECT_EQ((*counts)[1], 7u);
}

TEST(ResultTables, ErrorsStayOneLineWhenAQuotedHeaderOrCellHoldsALineEnd) {
  // fuzz_results finding: a quoted header name "\n" was echoed into the rates.csv error.
  const auto one_line = [](const std::string& message) {
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_EQ(message.find('\r'), std::string::npos) << message;
  };
  auto rates = parse_rates_table("\"\n\"\n", "r.csv");
  ASSERT_FALSE(rates);
  one_line(rates.error().message);
  auto cell = parse_table("a,b\n\"1\n2\",3\n", "t.csv");
  ASSERT_TRUE(cell) << cell.error().message;
  auto numbers = cell->numbers("a");
  ASSERT_FALSE(numbers);
  one_line(numbers.error().message);
  EXPECT_NE(numbers.error().message.find("\\x0a"), std::string::npos) << numbers.error().message;
  auto missing = cell->numbers("a\nb");
  ASSERT_FALSE(missing);
  one_line(missing.error().message);
  auto sign = parse_eta_rev_curve(
      "strain,rate_sign,eta_rev,eta_rev_stderr,count,n_reversals\n1,\"\r\",1,1,1,1\n", "e.csv");
  ASSERT_FALSE(sign);
  one_line(sign.error().message);
}

}  // namespace
}  // namespace shearrev::results
