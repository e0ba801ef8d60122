#include "report/figure.hpp"

#include <fmt/format.h>
#include <plplot.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

#include "core/atomic_file.hpp"

namespace shearrev::report {
namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Palette (PLplot cmap0 indices): 0 background, 1 axes/text, 2..11 the ten series colours
// (the colour-blind-friendly "tab10" set), 12 marker grey, 13 span grey, 14 scratch entry for
// translucent fills.
constexpr int kSeriesColors = 10;
constexpr std::array<std::array<int, 3>, kSeriesColors> kTab10 = {{{31, 119, 180},
                                                                   {255, 127, 14},
                                                                   {44, 160, 44},
                                                                   {214, 39, 40},
                                                                   {148, 103, 189},
                                                                   {140, 86, 75},
                                                                   {227, 119, 194},
                                                                   {127, 127, 127},
                                                                   {188, 189, 34},
                                                                   {23, 190, 207}}};
constexpr int kAxisColor = 1;
constexpr int kMarkerColor = 12;
constexpr int kSpanColor = 13;
constexpr int kScratchColor = 14;

bool shown(double v, bool log) { return std::isfinite(v) && (!log || v > 0.0); }
double to_plot(double v, bool log) { return log ? std::log10(v) : v; }

// PLplot text: '#' starts an escape sequence (so a literal one is doubled); "_{...}" becomes
// PLplot's subscript "#d...#u".
std::string escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  bool in_subscript = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '_' && i + 1 < text.size() && text[i + 1] == '{' && !in_subscript) {
      out += "#d";
      in_subscript = true;
      ++i;
    } else if (c == '}' && in_subscript) {
      out += "#u";
      in_subscript = false;
    } else {
      if (c == '#') out += '#';
      out += c;
    }
  }
  if (in_subscript) out += "#u";
  return out;
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v, bool log) {
    if (!shown(v, log)) return;
    const double p = to_plot(v, log);
    lo = std::min(lo, p);
    hi = std::max(hi, p);
  }
  [[nodiscard]] bool valid() const { return lo <= hi; }
};

// Final limits in plot coordinates (log10 for log axes): fixed limits where given, else the
// data range with a small margin; a degenerate range is widened so PLplot accepts it.
std::pair<double, double> limits(const Axis& axis, Range data) {
  const double pad_fraction = 0.04;
  double lo = data.lo, hi = data.hi;
  if (!data.valid()) {
    lo = axis.log ? 0.0 : 0.0;
    hi = 1.0;
  }
  if (hi - lo <= 1e-12 * std::max(1.0, std::abs(hi))) {
    const double half = axis.log ? 0.5 : std::max(0.5 * std::abs(hi), 0.5);
    lo -= half;
    hi += half;
  } else {
    const double pad = pad_fraction * (hi - lo);
    lo -= pad;
    hi += pad;
  }
  if (axis.log && hi - lo < 1.0) {
    // Less than a decade would carry a single labelled tick: widen to the enclosing decades.
    const double mid = 0.5 * (lo + hi);
    lo = std::min(std::floor(data.valid() ? data.lo : lo), mid - 0.5);
    hi = std::max(std::ceil(data.valid() ? data.hi : hi), mid + 0.5);
    if (hi - lo < 1.0) hi = lo + 1.0;
  }
  if (axis.min && shown(*axis.min, axis.log)) lo = to_plot(*axis.min, axis.log);
  if (axis.max && shown(*axis.max, axis.log)) hi = to_plot(*axis.max, axis.log);
  if (!(hi > lo)) hi = lo + 1.0;
  return {lo, hi};
}

void set_palette() {
  plscmap0n(16);
  plscol0a(0, 255, 255, 255, 1.0);
  plscol0a(kAxisColor, 0, 0, 0, 1.0);
  for (int k = 0; k < kSeriesColors; ++k) {
    plscol0a(2 + k, kTab10[static_cast<std::size_t>(k)][0], kTab10[static_cast<std::size_t>(k)][1],
             kTab10[static_cast<std::size_t>(k)][2], 1.0);
  }
  plscol0a(kMarkerColor, 80, 80, 80, 1.0);
  plscol0a(kSpanColor, 200, 200, 200, 1.0);
}

int palette_index(int color) {
  return 2 + ((color % kSeriesColors) + kSeriesColors) % kSeriesColors;
}

void fill_translucent(int palette, double alpha, std::vector<double>& x, std::vector<double>& y) {
  PLINT r = 0, g = 0, b = 0;
  PLFLT a = 1.0;
  plgcol0a(palette, &r, &g, &b, &a);
  plscol0a(kScratchColor, r, g, b, alpha);
  plcol0(kScratchColor);
  plfill(static_cast<PLINT>(x.size()), x.data(), y.data());
}

// Draws runs of consecutive shown points as polylines (a gap at every hidden point).
void draw_polyline(const std::vector<double>& x, const std::vector<double>& y, bool xlog,
                   bool ylog) {
  std::vector<double> px, py;
  auto flush = [&] {
    if (px.size() >= 2) plline(static_cast<PLINT>(px.size()), px.data(), py.data());
    px.clear();
    py.clear();
  };
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (shown(x[i], xlog) && shown(y[i], ylog)) {
      px.push_back(to_plot(x[i], xlog));
      py.push_back(to_plot(y[i], ylog));
    } else {
      flush();
    }
  }
  flush();
}

// The band between y_low and y_high, one polygon per run of shown points.
void draw_band(const Series& s, int palette, bool xlog, bool ylog) {
  std::vector<double> px, lo, hi;
  auto flush = [&] {
    if (px.size() >= 2) {
      std::vector<double> polygon_x(px), polygon_y(lo);
      polygon_x.insert(polygon_x.end(), px.rbegin(), px.rend());
      polygon_y.insert(polygon_y.end(), hi.rbegin(), hi.rend());
      fill_translucent(palette, 0.25, polygon_x, polygon_y);
    }
    px.clear();
    lo.clear();
    hi.clear();
  };
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    if (shown(s.x[i], xlog) && shown(s.y_low[i], ylog) && shown(s.y_high[i], ylog)) {
      px.push_back(to_plot(s.x[i], xlog));
      lo.push_back(to_plot(s.y_low[i], ylog));
      hi.push_back(to_plot(s.y_high[i], ylog));
    } else {
      flush();
    }
  }
  flush();
}

void draw_series(const Series& s, int palette, bool xlog, bool ylog) {
  if (s.errors == ErrorStyle::kBand) draw_band(s, palette, xlog, ylog);
  plcol0(palette);
  pllsty(s.dashed ? 2 : 1);
  if (s.errors == ErrorStyle::kBars) {
    plwidth(1.2);
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!shown(s.x[i], xlog) || !shown(s.y_low[i], ylog) || !shown(s.y_high[i], ylog)) continue;
      PLFLT x = to_plot(s.x[i], xlog), lo = to_plot(s.y_low[i], ylog),
            hi = to_plot(s.y_high[i], ylog);
      plerry(1, &x, &lo, &hi);
    }
  }
  plwidth(2.0);
  if (s.style != SeriesStyle::kPoints) draw_polyline(s.x, s.y, xlog, ylog);
  pllsty(1);
  if (s.style != SeriesStyle::kLine) {
    std::vector<double> px, py;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (shown(s.x[i], xlog) && shown(s.y[i], ylog)) {
        px.push_back(to_plot(s.x[i], xlog));
        py.push_back(to_plot(s.y[i], ylog));
      }
    }
    if (!px.empty()) plstring(static_cast<PLINT>(px.size()), px.data(), py.data(), "•");
  }
}

Range x_range(const FigureSpec& spec) {
  Range r;
  for (const Panel& p : spec.panels) {
    for (const Series& s : p.series) {
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (shown(s.y[i], p.y.log)) r.add(s.x[i], spec.x.log);
      }
    }
    for (const Span& span : p.spans) {
      r.add(span.x_min, spec.x.log);
      r.add(span.x_max, spec.x.log);
    }
    for (const Marker& m : p.markers) {
      if (!m.horizontal) r.add(m.at, spec.x.log);
    }
  }
  return r;
}

Range y_range(const Panel& p, bool xlog) {
  Range r;
  for (const Series& s : p.series) {
    for (std::size_t i = 0; i < s.y.size(); ++i) {
      if (!shown(s.x[i], xlog)) continue;
      r.add(s.y[i], p.y.log);
      if (s.errors != ErrorStyle::kNone) {
        r.add(s.y_low[i], p.y.log);
        r.add(s.y_high[i], p.y.log);
      }
    }
  }
  for (const Marker& m : p.markers) {
    if (m.horizontal) r.add(m.at, p.y.log);
  }
  for (const Bracket& b : p.brackets) {
    r.add(b.y_low, p.y.log);
    r.add(b.y_high, p.y.log);
  }
  return r;
}

void draw_legend(const Panel& panel, const std::vector<int>& colors) {
  std::vector<PLINT> opts, text_colors, box_colors, box_patterns, line_colors, line_styles,
      symbol_colors, symbol_numbers;
  std::vector<PLFLT> box_scales, box_widths, line_widths, symbol_scales;
  std::vector<std::string> texts;
  std::vector<std::string> symbols;
  for (std::size_t k = 0; k < panel.series.size(); ++k) {
    const Series& s = panel.series[k];
    if (!s.in_legend || s.name.empty()) continue;
    PLINT opt = 0;
    if (s.style != SeriesStyle::kPoints) opt |= PL_LEGEND_LINE;
    if (s.style != SeriesStyle::kLine) opt |= PL_LEGEND_SYMBOL;
    opts.push_back(opt);
    texts.push_back(escape(s.name));
    text_colors.push_back(kAxisColor);
    box_colors.push_back(colors[k]);
    box_patterns.push_back(0);
    box_scales.push_back(0.8);
    box_widths.push_back(1.0);
    line_colors.push_back(colors[k]);
    line_styles.push_back(s.dashed ? 2 : 1);
    line_widths.push_back(2.0);
    symbol_colors.push_back(colors[k]);
    symbol_scales.push_back(1.0);
    symbol_numbers.push_back(1);
    symbols.push_back("•");  // Hershey filled circle, as plpoin code 17
  }
  for (const Span& span : panel.spans) {
    if (span.label.empty()) continue;
    opts.push_back(PL_LEGEND_COLOR_BOX);
    texts.push_back(escape(span.label));
    text_colors.push_back(kAxisColor);
    box_colors.push_back(span.color < 0 ? kSpanColor : palette_index(span.color));
    box_patterns.push_back(0);
    box_scales.push_back(0.8);
    box_widths.push_back(1.0);
    line_colors.push_back(kAxisColor);
    line_styles.push_back(1);
    line_widths.push_back(1.0);
    symbol_colors.push_back(kAxisColor);
    symbol_scales.push_back(1.0);
    symbol_numbers.push_back(1);
    symbols.push_back("");
  }
  if (opts.empty()) return;
  std::vector<const char*> text_ptrs, symbol_ptrs;
  for (const auto& t : texts) text_ptrs.push_back(t.c_str());
  for (const auto& t : symbols) symbol_ptrs.push_back(t.c_str());
  PLFLT width = 0.0, height = 0.0;
  plscol0a(kScratchColor, 255, 255, 255, 0.85);
  PLINT position = PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE;
  switch (panel.legend_position) {
    case LegendPosition::kTopRight:
      break;
    case LegendPosition::kBottomRight:
      position = PL_POSITION_BOTTOM | PL_POSITION_RIGHT | PL_POSITION_INSIDE;
      break;
    case LegendPosition::kTopLeft:
      position = PL_POSITION_TOP | PL_POSITION_LEFT | PL_POSITION_INSIDE;
      break;
    case LegendPosition::kOutside:
      position = PL_POSITION_RIGHT | PL_POSITION_OUTSIDE;  // beside the plot, centred
      break;
  }
  pllegend(&width, &height, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX, position, 0.01, 0.01,
           0.06, kScratchColor, kAxisColor, 1, 0, 0, static_cast<PLINT>(opts.size()), opts.data(),
           0.8, 0.7, 1.8, 0.0, text_colors.data(), text_ptrs.data(), box_colors.data(),
           box_patterns.data(), box_scales.data(), box_widths.data(), line_colors.data(),
           line_styles.data(), line_widths.data(), symbol_colors.data(), symbol_scales.data(),
           symbol_numbers.data(), symbol_ptrs.data());
}

void draw_panel(const FigureSpec& spec, const Panel& panel, std::pair<double, double> xl,
                double vp_bottom, double vp_top, bool last, int* next_color) {
  constexpr double kLeft = 0.11;
  bool outside = false;
  for (const Panel& p : spec.panels) {
    outside = outside || (p.legend && p.legend_position == LegendPosition::kOutside);
  }
  const double kRight = outside ? 0.64 : 0.97;
  const auto yl = limits(panel.y, y_range(panel, spec.x.log));
  plvpor(kLeft, kRight, vp_bottom, vp_top);
  plwind(xl.first, xl.second, yl.first, yl.second);
  const double yspan = yl.second - yl.first;

  for (const Span& span : panel.spans) {
    if (!shown(span.x_min, spec.x.log) || !shown(span.x_max, spec.x.log)) continue;
    const double a = std::max(to_plot(span.x_min, spec.x.log), xl.first);
    const double b = std::min(to_plot(span.x_max, spec.x.log), xl.second);
    if (!(b > a)) continue;
    std::vector<double> px = {a, b, b, a}, py = {yl.first, yl.first, yl.second, yl.second};
    fill_translucent(span.color < 0 ? kSpanColor : palette_index(span.color), 0.35, px, py);
  }
  std::vector<int> colors;
  for (const Series& s : panel.series) {
    const int color = s.color >= 0 ? s.color : (*next_color)++;
    colors.push_back(palette_index(color));
    draw_series(s, colors.back(), spec.x.log, panel.y.log);
  }
  plschr(0.0, 0.75);
  for (const Marker& m : panel.markers) {
    plcol0(m.color < 0 ? kMarkerColor : palette_index(m.color));
    pllsty(2);
    plwidth(1.5);
    if (m.horizontal) {
      if (!shown(m.at, panel.y.log)) continue;
      const double y = to_plot(m.at, panel.y.log);
      std::array<double, 2> px = {xl.first, xl.second}, py = {y, y};
      plline(2, px.data(), py.data());
      if (!m.label.empty()) {
        // Above the line, or below it when the line is near the top of the panel.
        const double offset = y > yl.second - 0.08 * yspan ? -0.045 * yspan : 0.015 * yspan;
        plptex(xl.first + 0.01 * (xl.second - xl.first), y + offset, 1.0, 0.0, 0.0,
               escape(m.label).c_str());
      }
    } else {
      if (!shown(m.at, spec.x.log)) continue;
      const double x = to_plot(m.at, spec.x.log);
      std::array<double, 2> px = {x, x}, py = {yl.first, yl.second};
      plline(2, px.data(), py.data());
      if (!m.label.empty()) {
        plptex(x - 0.006 * (xl.second - xl.first), yl.second - 0.03 * yspan, 0.0, 1.0, 1.0,
               escape(m.label).c_str());
      }
    }
  }
  pllsty(1);
  for (const Bracket& b : panel.brackets) {
    if (!shown(b.x, spec.x.log) || !shown(b.y_low, panel.y.log) || !shown(b.y_high, panel.y.log))
      continue;
    plcol0(b.color < 0 ? kAxisColor : palette_index(b.color));
    plwidth(2.0);
    const double x = to_plot(b.x, spec.x.log);
    const double tick = 0.008 * (xl.second - xl.first);
    const double lo = to_plot(b.y_low, panel.y.log), hi = to_plot(b.y_high, panel.y.log);
    std::array<double, 4> px = {x - tick, x, x, x - tick}, py = {lo, lo, hi, hi};
    plline(4, px.data(), py.data());
    if (!b.label.empty()) {
      plptex(x + 0.6 * tick, 0.5 * (lo + hi), 1.0, 0.0, 0.0, escape(b.label).c_str());
    }
  }
  plwidth(1.0);
  plschr(0.0, 0.9);
  plcol0(kAxisColor);
  const std::string xopt = std::string("bcst") + (last ? "n" : "") + (spec.x.log ? "l" : "");
  const std::string yopt = std::string("bcnstv") + (panel.y.log ? "l" : "");
  plbox(xopt.c_str(), 0.0, 0, yopt.c_str(), 0.0, 0);
  plmtex("l", 5.0, 0.5, 0.5, escape(panel.y.label).c_str());
  if (last) plmtex("b", 2.8, 0.5, 0.5, escape(spec.x.label).c_str());
  if (last && !spec.caption.empty()) {
    plschr(0.0, 0.8);
    plmtex("b", 4.6, 0.0, 0.0, escape(spec.caption).c_str());
  }
  plschr(0.0, 0.9);
  if (panel.legend) draw_legend(panel, colors);
}

void draw(const FigureSpec& spec) {
  set_palette();
  pladv(0);
  if (!spec.title.empty()) {
    // Centred on the page (not on a plot narrowed by an outside legend).
    plvpor(0.0, 1.0, 0.0, 1.0);
    plwind(0.0, 1.0, 0.0, 1.0);
    plschr(0.0, 1.0);
    plcol0(kAxisColor);
    plptex(0.5, 0.955, 1.0, 0.0, 0.5, escape(spec.title).c_str());
  }
  const auto xl = limits(spec.x, x_range(spec));
  const double top = spec.title.empty() ? 0.95 : 0.91;
  const double bottom = spec.caption.empty() ? 0.11 : 0.15;
  const double gap = 0.025;
  double total = 0.0;
  for (const Panel& p : spec.panels) total += p.height_weight;
  const double usable = top - bottom - gap * static_cast<double>(spec.panels.size() - 1);
  double y_top = top;
  int next_color = 0;
  for (std::size_t k = 0; k < spec.panels.size(); ++k) {
    const double h = usable * spec.panels[k].height_weight / total;
    draw_panel(spec, spec.panels[k], xl, y_top - h, y_top, k + 1 == spec.panels.size(),
               &next_color);
    y_top -= h + gap;
  }
}

// PLplot message capture. plabort() messages (recoverable) go to plsabort's handler; plexit()
// (fatal) calls plsexit's handler and then exit() unless the handler leaves: it throws, the
// render catches it. Both are guarded by the render lock.
std::mutex& plplot_mutex() {
  static std::mutex m;
  return m;
}
std::string& captured_messages() {
  static std::string s;
  return s;
}
struct PlplotFatal {
  std::string message;
};
void on_abort(PLCHAR_VECTOR message) {
  std::string& out = captured_messages();
  if (!out.empty()) out += "; ";
  out += message != nullptr ? message : "(no message)";
}
int on_exit(PLCHAR_VECTOR message) {
  throw PlplotFatal{message != nullptr ? message : "(no message)"};
}

// Renders with one device into a fresh stream. `setup` selects the device and its output (a
// file inside our own temporary directory, or a memory buffer) before plinit; `what` names the
// output in errors. Caller holds the lock.
template <typename Setup>
Status render_stream(const FigureSpec& spec, const char* device, const std::string& what,
                     Setup&& setup) {
  captured_messages().clear();
  PLINT previous = 0;
  plgstrm(&previous);
  PLINT stream = 0;
  plmkstrm(&stream);
  if (stream < 0) {
    plsstrm(previous);
    return make_error(ErrorCode::kIo, "{}: PLplot has no free plot stream", what);
  }
  try {
    plsdev(device);
    setup();
    plscolbg(255, 255, 255);
    plinit();
    draw(spec);
    plend1();
  } catch (const PlplotFatal& fatal) {
    // The stream is left as PLplot left it; a new stream is used for the next figure.
    plsstrm(previous);
    return make_error(ErrorCode::kIo, "{}: PLplot ({}) failed: {}", what, device, fatal.message);
  }
  plsstrm(previous);
  if (!captured_messages().empty()) {
    return make_error(ErrorCode::kIo, "{}: PLplot ({}) reported: {}", what, device,
                      captured_messages());
  }
  return Status::ok();
}

// Renders with a file device ("svgcairo", "pngcairo") into `file`. Caller holds the lock.
Status render_one(const FigureSpec& spec, const char* device, const fs::path& file) {
  SHEARREV_RETURN_IF_ERROR(render_stream(spec, device, file.string(), [&] {
    plsfnam(file.c_str());
    plspage(0.0, 0.0, spec.width_px, spec.height_px, 0, 0);
  }));
  std::error_code ec;
  if (!fs::exists(file, ec) || fs::file_size(file, ec) == 0) {
    return make_error(ErrorCode::kIo, "{}: PLplot ({}) wrote no output", file.string(), device);
  }
  return Status::ok();
}

std::string csv_cell(double v) { return std::isfinite(v) ? fmt::format("{:.10g}", v) : ""; }

std::string csv_text(const std::string& text) {
  const std::string s = plain_text(text);
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

}  // namespace

std::string plain_text(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  bool in_subscript = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (!in_subscript && text[i] == '_' && i + 1 < text.size() && text[i + 1] == '{') {
      out += '_';
      in_subscript = true;
      ++i;
    } else if (in_subscript && text[i] == '}') {
      in_subscript = false;
    } else {
      out += text[i];
    }
  }
  return out;
}

Status FigureSpec::validate() const {
  if (width_px < 200 || width_px > 4000 || height_px < 150 || height_px > 4000) {
    return make_error(ErrorCode::kInvalidArgument,
                      "figure '{}': size {}x{} px; expected width 200..4000 and height 150..4000",
                      title, width_px, height_px);
  }
  if (panels.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "figure '{}': no panel; expected at least one",
                      title);
  }
  bool any_point = false;
  for (std::size_t p = 0; p < panels.size(); ++p) {
    const Panel& panel = panels[p];
    if (!(panel.height_weight > 0.0) || !std::isfinite(panel.height_weight)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "figure '{}', panel {}: height_weight {}; expected a finite value > 0",
                        title, p, panel.height_weight);
    }
    for (const Series& s : panel.series) {
      if (s.x.size() != s.y.size()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "figure '{}', panel {}, series '{}': {} x values but {} y values", title,
                          p, s.name, s.x.size(), s.y.size());
      }
      if (s.errors != ErrorStyle::kNone &&
          (s.y_low.size() != s.y.size() || s.y_high.size() != s.y.size())) {
        return make_error(ErrorCode::kInvalidArgument,
                          "figure '{}', panel {}, series '{}': {} y values but {} lower and {} "
                          "upper error bounds",
                          title, p, s.name, s.y.size(), s.y_low.size(), s.y_high.size());
      }
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        any_point = any_point || (shown(s.x[i], x.log) && shown(s.y[i], panel.y.log));
      }
    }
  }
  if (!any_point) {
    return make_error(ErrorCode::kInvalidArgument,
                      "figure '{}': no finite point to show{}; expected data", title,
                      x.log ? " (log axes need values > 0)" : "");
  }
  return Status::ok();
}

std::string figure_csv(const FigureSpec& spec) {
  std::string out = "panel,kind,series,x,x_high,y,y_low,y_high\n";
  for (std::size_t p = 0; p < spec.panels.size(); ++p) {
    const Panel& panel = spec.panels[p];
    for (const Span& span : panel.spans) {
      out += fmt::format("{},xspan,{},{},{},,,\n", p, csv_text(span.label), csv_cell(span.x_min),
                         csv_cell(span.x_max));
    }
    for (const Marker& m : panel.markers) {
      if (m.horizontal) {
        out += fmt::format("{},hline,{},,,{},,\n", p, csv_text(m.label), csv_cell(m.at));
      } else {
        out += fmt::format("{},vline,{},{},,,,\n", p, csv_text(m.label), csv_cell(m.at));
      }
    }
    for (const Bracket& b : panel.brackets) {
      out += fmt::format("{},bracket,{},{},,,{},{}\n", p, csv_text(b.label), csv_cell(b.x),
                         csv_cell(b.y_low), csv_cell(b.y_high));
    }
    for (const Series& s : panel.series) {
      const char* kind = s.style == SeriesStyle::kLine     ? "line"
                         : s.style == SeriesStyle::kPoints ? "points"
                                                           : "linepoints";
      const bool errors = s.errors != ErrorStyle::kNone;
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        out += fmt::format("{},{},{},{},,{},{},{}\n", p, kind, csv_text(s.name), csv_cell(s.x[i]),
                           csv_cell(s.y[i]), errors ? csv_cell(s.y_low[i]) : "",
                           errors ? csv_cell(s.y_high[i]) : "");
      }
    }
  }
  return out;
}

Status check_plplot_devices() {
  std::lock_guard lock(plplot_mutex());
  // The device list of a process does not change: looked up once (every figure asks).
  static const Status found = [] {
    // plgDevs fills caller-provided arrays of at most *p_ndev entries.
    int count = 256;
    std::vector<PLCHAR_VECTOR> menu(static_cast<std::size_t>(count), nullptr);
    std::vector<PLCHAR_VECTOR> names(static_cast<std::size_t>(count), nullptr);
    PLCHAR_VECTOR* menu_ptr = menu.data();
    PLCHAR_VECTOR* names_ptr = names.data();
    plgDevs(&menu_ptr, &names_ptr, &count);
    for (const char* wanted : {"svgcairo", "pngcairo"}) {
      bool present = false;
      for (int k = 0; k < count; ++k) {
        present = present || (names[static_cast<std::size_t>(k)] != nullptr &&
                              std::string(names[static_cast<std::size_t>(k)]) == wanted);
      }
      if (!present) {
        return Status(make_error(ErrorCode::kUnsupported,
                                 "PLplot has no '{}' device (install Debian's plplot-driver-cairo)",
                                 wanted));
      }
    }
    return Status::ok();
  }();
  return found;
}

Expected<FigureFiles> write_figure(const FigureSpec& spec, const fs::path& dir,
                                   const std::string& stem) {
  SHEARREV_RETURN_IF_ERROR(spec.validate());
  if (stem.empty() || stem.find('/') != std::string::npos || stem.front() == '.') {
    return make_error(ErrorCode::kInvalidArgument,
                      "figure '{}': file stem '{}'; expected a plain file name", spec.title, stem);
  }
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return make_error(ErrorCode::kIo, "{}: cannot write figure '{}': not a directory", dir.string(),
                      stem);
  }
  SHEARREV_RETURN_IF_ERROR(check_plplot_devices());
  static std::atomic<unsigned> counter{0};
  const fs::path temp = dir / fmt::format(".{}.tmp-{}-{}", stem, ::getpid(), counter++);
  if (!fs::create_directory(temp, ec) || ec) {
    return make_error(ErrorCode::kIo, "{}: cannot create a temporary directory: {}", temp.string(),
                      ec ? ec.message() : "it already exists");
  }
  FigureFiles files{dir / (stem + ".svg"), dir / (stem + ".png"), dir / (stem + ".csv")};
  auto cleanup = [&] { fs::remove_all(temp, ec); };
  {
    std::lock_guard lock(plplot_mutex());
    plsabort(on_abort);
    plsexit(on_exit);
    Status svg = render_one(spec, "svgcairo", temp / (stem + ".svg"));
    Status png = svg ? render_one(spec, "pngcairo", temp / (stem + ".png")) : svg;
    plsabort(nullptr);
    plsexit(nullptr);
    if (!png) {
      cleanup();
      return png.error();
    }
  }
  Status csv = write_file_atomic(temp / (stem + ".csv"), figure_csv(spec));
  if (!csv) {
    cleanup();
    return csv.error();
  }
  for (const char* ext : {".svg", ".png", ".csv"}) {
    fs::rename(temp / (stem + ext), dir / (stem + ext), ec);
    if (ec) {
      cleanup();
      return make_error(ErrorCode::kIo, "{}: cannot move the figure into place: {}",
                        (dir / (stem + ext)).string(), ec.message());
    }
  }
  cleanup();
  return files;
}

}  // namespace shearrev::report
