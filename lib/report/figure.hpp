#pragma once
/// A small figure model and its renderer: one figure = one or more stacked panels sharing the
/// x axis, each with lin/log axes, line / point / error-bar / band series, vertical and
/// horizontal markers, brackets and shaded x windows, and a legend.
///
/// write_figure(spec, dir, stem) writes three files: stem.svg and stem.png (drawn by PLplot
/// through its cairo driver, devices "svgcairo" and "pngcairo") and stem.csv with exactly the
/// numbers the figure shows, as one tidy table (see figure_csv). The figure module draws what
/// it is given and computes nothing. Measured (perf): about half of a report's CPU time is
/// PNG encoding inside pngcairo (libpng at its defaults); a report of 10 result directories
/// still takes ~0.5 s (bench_report), well inside its 2 s target, so no faster path is kept.
///
/// PLplot is not thread-safe and keeps global state: every render holds one process-wide lock
/// and uses its own plstream. PLplot's own error paths (a missing device, a file it cannot
/// open) would prompt on stdin or call exit(), so they are ruled out before PLplot is called:
/// the devices are looked up with plgDevs, and PLplot only ever writes into a fresh temporary
/// directory that we created. Its remaining messages are captured (plsabort) and returned as
/// an Error instead of printed; a fatal one (plsexit) is turned into an Error as well.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace shearrev::report {

/// Text in figures (titles, labels, legend entries) is UTF-8; "_{...}" is drawn as a subscript
/// (e.g. "η_{H}"), and written as "_..." in the CSV ("η_H"). '#' is escaped for PLplot.
struct Axis {
  /// Label with the unit, e.g. "strain since reversal γ (–)".
  std::string label;
  /// Logarithmic axis (every shown value must be > 0; others are skipped). A log axis spans at
  /// least one full decade so that it carries at least two labelled ticks.
  bool log = false;
  std::optional<double> min;  ///< fixed lower limit in data units; else from the data
  std::optional<double> max;  ///< fixed upper limit in data units; else from the data
};

enum class SeriesStyle {
  kLine,        ///< straight segments between finite points (a gap at every non-finite one)
  kPoints,      ///< a marker per point
  kLinePoints,  ///< both
};

enum class ErrorStyle {
  kNone,  ///< y_low / y_high ignored
  kBars,  ///< vertical error bars from y_low to y_high
  kBand,  ///< a translucent band between y_low and y_high
};

struct Series {
  std::string name;  ///< legend entry and the CSV `series` value
  std::vector<double> x, y;
  /// Absolute lower and upper bounds of the uncertainty (same length as y when ErrorStyle is
  /// not kNone), e.g. y - stderr and y + stderr.
  std::vector<double> y_low, y_high;
  SeriesStyle style = SeriesStyle::kLine;
  ErrorStyle errors = ErrorStyle::kNone;
  int color = -1;         ///< palette index 0..9; -1 = next colour in order
  bool dashed = false;    ///< dashed line (fits, models)
  bool in_legend = true;  ///< false: not listed in the legend
};

/// A vertical line at x (kind "vline" in the CSV) or, with `horizontal`, a horizontal line at y
/// = `at` (kind "hline").
struct Marker {
  double at = 0.0;
  std::string label;  ///< written beside the line
  bool horizontal = false;
  int color = -1;  ///< palette index; -1 = dark grey
};

/// A shaded x interval [x_min, x_max] (kind "xspan" in the CSV), e.g. a strain window.
struct Span {
  double x_min = 0.0, x_max = 0.0;
  std::string label;
  int color = -1;  ///< palette index; -1 = light grey
};

/// A vertical bracket at x from y_low to y_high (kind "bracket" in the CSV), e.g. eta_C as the
/// distance between the eta_H and eta_inf levels.
struct Bracket {
  double x = 0.0, y_low = 0.0, y_high = 0.0;
  std::string label;  ///< written to the right of the bracket
  int color = -1;     ///< palette index; -1 = black
};

enum class LegendPosition {
  kTopRight,     ///< inside the plot
  kBottomRight,  ///< inside the plot
  kTopLeft,      ///< inside the plot
  kOutside,      ///< to the right of the plot (the plot is narrower)
};

struct Panel {
  Axis y;
  std::vector<Series> series;
  std::vector<Marker> markers;
  std::vector<Span> spans;
  std::vector<Bracket> brackets;
  bool legend = true;
  LegendPosition legend_position = LegendPosition::kTopRight;
  double height_weight = 1.0;  ///< relative height among the figure's panels; > 0
};

struct FigureSpec {
  std::string title;  ///< drawn above the first panel
  Axis x;             ///< shared by every panel (its label is drawn under the last one)
  std::vector<Panel> panels;
  int width_px = 900;   ///< page size of both SVG and PNG [px]; 200..4000
  int height_px = 600;  ///< [px]; 150..4000
  /// A note drawn under the plot, e.g. "η_C = η_∞ − η_H = 2.1 ± 0.1".
  std::string caption;

  /// Errors name the panel/series and what is wrong (mismatched lengths, no finite point to
  /// show, a log axis without positive values, a bad size).
  [[nodiscard]] Status validate() const;
};

/// The paths write_figure wrote.
struct FigureFiles {
  std::filesystem::path svg, png, csv;
};

/// The tidy CSV of a figure: header `panel,kind,series,x,x_high,y,y_low,y_high`, then one row
/// per shown value. kind is "line", "points" or "linepoints" for series points (y_low/y_high
/// filled when the series has errors), "vline"/"hline" for markers (x or y = the position;
/// series = the label), "xspan" for shaded windows (x .. x_high; series = the label) and
/// "bracket" for brackets (x, y_low .. y_high; series = the label).
/// Non-finite values are empty cells. Numbers with 10 significant digits.
[[nodiscard]] std::string figure_csv(const FigureSpec& spec);

/// Figure text as written in the CSV and HTML: "_{H}" -> "_H".
[[nodiscard]] std::string plain_text(const std::string& text);

/// Renders `spec` and writes DIR/STEM.svg, DIR/STEM.png and DIR/STEM.csv, each atomically
/// (rendered into a temporary directory inside DIR, then renamed). DIR must exist. Errors: an
/// invalid spec, a missing PLplot device, an unwritable DIR, anything PLplot reports.
[[nodiscard]] Expected<FigureFiles> write_figure(const FigureSpec& spec,
                                                 const std::filesystem::path& dir,
                                                 const std::string& stem);

/// True when PLplot offers both "svgcairo" and "pngcairo"; else write_figure fails, naming the
/// missing device. Looked up once per process.
[[nodiscard]] Status check_plplot_devices();

}  // namespace shearrev::report
