#include "report/figure.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "core/atomic_file.hpp"
#include "results/table.hpp"
#include "test_paths.hpp"

namespace shearrev::report {
namespace {
using results::parse_table;
using results::read_table;
namespace fs = std::filesystem;

FigureSpec small_figure() {
  FigureSpec spec;
  spec.title = "η_rev(γ) test #1";
  spec.x = {.label = "strain since reversal γ (–)", .log = true};
  Panel panel;
  panel.y = {.label = "η_rev (–)"};
  Series s{.name = "curve", .x = {0.01, 0.1, 1.0, 10.0}, .y = {2.0, 1.5, 3.0, 4.0}};
  s.y_low = {1.9, 1.4, 2.9, 3.9};
  s.y_high = {2.1, 1.6, 3.1, 4.1};
  s.errors = ErrorStyle::kBand;
  panel.series.push_back(s);
  panel.series.push_back(Series{.name = "points",
                                .x = {0.02, 0.2, 2.0},
                                .y = {2.2, NAN, 3.3},
                                .style = SeriesStyle::kPoints});
  panel.spans.push_back(Span{.x_min = 0.01, .x_max = 0.2, .label = "η_H window"});
  panel.markers.push_back(Marker{.at = 1.5, .label = "η_H", .horizontal = true});
  panel.markers.push_back(Marker{.at = 5.0, .label = "start"});
  spec.panels.push_back(panel);
  spec.caption = "η_C = 1.0 ± 0.1";
  return spec;
}

TEST(WriteFigure, WritesSvgPngAndCsvThatDecode) {
  const fs::path dir = testing::scratch_dir("figure_basic");
  auto files = write_figure(small_figure(), dir, "fig");
  ASSERT_TRUE(files) << files.error().message;
  auto svg = read_file_bytes(files->svg);
  ASSERT_TRUE(svg);
  EXPECT_NE(svg->find("<svg"), std::string::npos);
  auto png = read_file_bytes(files->png);
  ASSERT_TRUE(png);
  ASSERT_GT(png->size(), 8u);
  EXPECT_EQ(png->substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  // Nothing but the three outputs is left in the directory (no temporary).
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 3u);
}

TEST(FigureCsv, HoldsExactlyTheShownNumbersWithKinds) {
  const std::string csv = figure_csv(small_figure());
  auto table = parse_table(csv, "fig.csv");
  ASSERT_TRUE(table) << table.error().message;
  EXPECT_EQ(table->columns, (std::vector<std::string>{"panel", "kind", "series", "x", "x_high", "y",
                                                      "y_low", "y_high"}));
  // 1 span + 2 markers + 4 curve points + 3 points.
  ASSERT_EQ(table->rows.size(), 10u);
  EXPECT_EQ(table->rows[0][1], "xspan");
  EXPECT_EQ(table->rows[0][4], "0.2");
  EXPECT_EQ(table->rows[1][1], "hline");
  EXPECT_EQ(table->rows[2][1], "vline");
  EXPECT_EQ(table->rows[3][1], "line");
  EXPECT_EQ(table->rows[3][6], "1.9");
  // The NaN point of the point series is an empty cell, not "nan".
  EXPECT_EQ(table->rows[8][5], "");
}

TEST(WriteFigure, RejectsMismatchedSeriesLengthsNamingTheSeries) {
  FigureSpec spec = small_figure();
  spec.panels[0].series[1].y.pop_back();
  const fs::path dir = testing::scratch_dir("figure_mismatch");
  auto files = write_figure(spec, dir, "fig");
  ASSERT_FALSE(files);
  EXPECT_NE(files.error().message.find("'points'"), std::string::npos) << files.error().message;
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(WriteFigure, RejectsAFigureWithNoPositiveValueOnALogAxis) {
  FigureSpec spec;
  spec.x = {.label = "x", .log = true};
  Panel panel;
  panel.series.push_back(Series{.name = "s", .x = {-1.0, 0.0}, .y = {1.0, 2.0}});
  spec.panels.push_back(panel);
  const fs::path dir = testing::scratch_dir("figure_log");
  auto files = write_figure(spec, dir, "fig");
  ASSERT_FALSE(files);
  EXPECT_NE(files.error().message.find("no finite point"), std::string::npos);
}

TEST(WriteFigure, ReportsAMissingDirectoryAsAnError) {
  auto files = write_figure(small_figure(), "/nonexistent/shearrev/dir", "fig");
  ASSERT_FALSE(files);
  EXPECT_NE(files.error().message.find("/nonexistent/shearrev/dir"), std::string::npos);
}

TEST(WriteFigure, ReportsAnUnwritableDirectoryAsAnErrorWithoutPrompting) {
  if (::geteuid() == 0) GTEST_SKIP() << "root can write into a read-only directory";
  const fs::path dir = testing::scratch_dir("figure_readonly");
  ::chmod(dir.c_str(), 0555);
  auto files = write_figure(small_figure(), dir, "fig");
  ::chmod(dir.c_str(), 0755);
  ASSERT_FALSE(files);
  EXPECT_NE(files.error().message.find(dir.string()), std::string::npos);
}

TEST(WriteFigure, DrawsStackedPanelsSharingTheXAxis) {
  FigureSpec spec = small_figure();
  Panel residuals;
  residuals.y = {.label = "residual"};
  residuals.height_weight = 0.4;
  residuals.series.push_back(Series{.name = "r",
                                    .x = {0.01, 0.1, 1.0},
                                    .y = {0.1, -0.2, 0.05},
                                    .style = SeriesStyle::kPoints,
                                    .in_legend = false});
  residuals.markers.push_back(Marker{.at = 0.0, .horizontal = true});
  spec.panels.push_back(residuals);
  const fs::path dir = testing::scratch_dir("figure_panels");
  auto files = write_figure(spec, dir, "two");
  ASSERT_TRUE(files) << files.error().message;
  auto table = read_table(files->csv);
  ASSERT_TRUE(table);
  auto panel = table->numbers("panel");
  ASSERT_TRUE(panel);
  EXPECT_EQ(panel->back(), 1.0);
}

TEST(Plplot, OffersTheCairoSvgAndPngDevices) {
  Status s = check_plplot_devices();
  EXPECT_TRUE(s) << s.error().message;
}

}  // namespace
}  // namespace shearrev::report
