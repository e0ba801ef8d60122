// Loading result directories into report sections: reversal (top directory and per input),
// comparison and simulation. The flow results (mastercurve, eta0, onset) are in
// flow_sections.cpp. Everything here only reads files and arranges their numbers.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <system_error>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/dataset.hpp"
#include "io/readers.hpp"
#include "report/report.hpp"
#include "report/section_util.hpp"
#include "results/comparison.hpp"
#include "results/eta_rev_curve.hpp"
#include "results/rates_table.hpp"
#include "results/reversal_run.hpp"
#include "results/schema.hpp"
#include "results/simulation_run.hpp"
#include "results/sweep.hpp"
#include "results/sweep_flow_curve.hpp"

namespace shearrev::report {
namespace fs = std::filesystem;
using nlohmann::json;

namespace detail {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Expected<json> read_json(const fs::path& path) {
  SHEARREV_ASSIGN_OR_RETURN(std::string bytes, read_file_bytes(path));
  try {
    return json::parse(bytes);
  } catch (const json::parse_error& e) {
    return make_error(ErrorCode::kParse, "{}: byte {}: not valid JSON; expected a shearrev result",
                      path.string(), e.byte);
  }
}

double num(const json& j, std::string_view key) {
  if (!j.is_object()) return kNaN;
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number()) return kNaN;
  return it->get<double>();
}

std::string str(const json& j, std::string_view key) {
  if (!j.is_object()) return "";
  const auto it = j.find(key);
  if (it == j.end() || !it->is_string()) return "";
  return it->get<std::string>();
}

const json& obj(const json& j, std::string_view key) {
  static const json empty = json::object();
  if (!j.is_object()) return empty;
  const auto it = j.find(key);
  if (it == j.end() || !it->is_object()) return empty;
  return *it;
}

std::vector<std::string> strings(const json& j, std::string_view key) {
  std::vector<std::string> out;
  if (!j.is_object()) return out;
  const auto it = j.find(key);
  if (it == j.end() || !it->is_array()) return out;
  for (const auto& v : *it) out.push_back(v.is_string() ? v.get<std::string>() : v.dump());
  return out;
}

Status require_file(const fs::path& dir, const std::string& file, const std::string& kind) {
  std::error_code ec;
  if (!fs::is_regular_file(dir / file, ec)) {
    return make_error(ErrorCode::kNotFound,
                      "{}: not a complete {} result: {} is missing; expected the files the "
                      "command writes",
                      dir.string(), kind, file);
  }
  return Status::ok();
}

WithErrors with_errors(const std::vector<double>& y, const std::vector<double>& err) {
  WithErrors w{y, y, y};
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double e = i < err.size() ? err[i] : kNaN;
    w.low[i] = y[i] - e;
    w.high[i] = y[i] + e;
  }
  return w;
}

Series series_with_errors(std::string name, std::vector<double> x, const std::vector<double>& y,
                          const std::vector<double>& err, SeriesStyle style, ErrorStyle errors,
                          int color) {
  WithErrors w = with_errors(y, err);
  Series s;
  s.name = std::move(name);
  s.x = std::move(x);
  s.y = std::move(w.y);
  s.y_low = std::move(w.low);
  s.y_high = std::move(w.high);
  s.style = style;
  s.errors = errors;
  s.color = color;
  return s;
}

Expected<std::vector<Series>> eta_rev_series(const std::vector<results::EtaRevCurve>& curves,
                                             const std::string& path, const std::string& prefix,
                                             int first_color, bool dashed) {
  std::vector<Series> out;
  int color = first_color;
  for (const int sign : {1, -1}) {
    std::vector<double> x, y, e;
    for (const auto& curve : curves) {
      if (curve.rate_sign != sign) continue;
      for (const auto& b : curve.bins) {
        x.push_back(b.strain);
        y.push_back(b.mean);
        e.push_back(b.standard_error);
      }
    }
    if (x.empty()) continue;
    Series s =
        series_with_errors(prefix + (sign > 0 ? ", to positive rate" : ", to negative rate"),
                           std::move(x), y, e, SeriesStyle::kLine, ErrorStyle::kBand, color++);
    s.dashed = dashed;
    out.push_back(std::move(s));
  }
  if (out.empty()) {
    return make_error(ErrorCode::kParse, "{}: no row with rate_sign +1 or -1; expected a curve",
                      path);
  }
  return out;
}

}  // namespace detail

namespace {
using namespace detail;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using results::known_schemas;

Status check_schema(const fs::path& file, const json& j) {
  const std::string schema = results::schema_of(j);
  if (schema.empty()) {
    return make_error(ErrorCode::kUnsupported,
                      "{}: no \"{}\" key; expected a shearrev result (one of {})", file.string(),
                      results::kSchemaKey, fmt::join(known_schemas(), ", "));
  }
  for (const auto& k : known_schemas()) {
    if (schema == k) return Status::ok();
  }
  // Same result kind, other version: say so plainly.
  const std::size_t dot = schema.rfind(".v");
  const std::string base = dot == std::string::npos ? schema : schema.substr(0, dot);
  for (const auto& k : known_schemas()) {
    if (k.substr(0, k.rfind(".v")) == base) {
      return make_error(ErrorCode::kUnsupported,
                        "{}: schema '{}' is a version this shearrev does not read; expected '{}' "
                        "(re-run the command that wrote it with this version)",
                        file.string(), schema, k);
    }
  }
  return make_error(ErrorCode::kUnsupported, "{}: schema '{}' is unknown; expected one of {}",
                    file.string(), schema, fmt::join(known_schemas(), ", "));
}

std::string rate_text(double rate) { return fmt::format("{:.4g} 1/s", std::abs(rate)); }

// --- reversal, one input ---------------------------------------------------------------------

FigureEntry eta_rev_figure(const std::string& stem, const results::ReversalSummaryFile& summary,
                           std::vector<Series> curves) {
  const reversal::ReversalSummary& s = summary.summary;
  // The windows the file's options name (defaults for a file without them).
  reversal::ReversalOptions options;
  if (summary.options_json) {
    if (auto o = results::reversal_options_from_json(*summary.options_json)) options = *o;
  }
  const double hydro_min = options.hydro_window_min_strain;
  const double hydro_max = options.hydro_window_max_strain;
  const double steady_fraction = options.steady_fraction;
  // The windows as the read-off used them: the latest window start and the shortest leg over
  // the reversals (so the shaded windows are inside every reversal's windows).
  double window_start = hydro_min;
  double leg_strain = std::numeric_limits<double>::infinity();
  for (const reversal::ReversalRecord& r : summary.reversals) {
    if (std::isfinite(r.window_start_strain)) {
      window_start = std::max(window_start, r.window_start_strain);
    }
    if (std::isfinite(r.leg_strain)) leg_strain = std::min(leg_strain, r.leg_strain);
  }
  FigureEntry f;
  f.name = "eta_rev";
  f.spec.title =
      fmt::format("η_{{rev}}(γ) after reversal: {}, γ̇ = {}", stem, rate_text(s.shear_rate_1_per_s));
  f.spec.x = {.label = "strain since reversal γ (–)", .log = true};
  Panel p;
  p.y = {.label = "relative viscosity η_{rev} (–)"};
  p.series = std::move(curves);
  p.legend_position = LegendPosition::kBottomRight;
  p.spans.push_back(
      Span{.x_min = window_start, .x_max = hydro_max, .label = "η_{H} window", .color = 0});
  if (std::isfinite(leg_strain)) {
    p.spans.push_back(Span{.x_min = (1.0 - steady_fraction) * leg_strain,
                           .x_max = leg_strain,
                           .label = "η_{∞} window",
                           .color = 2});
  }
  const double eta_H = s.eta_H, eta_inf = s.eta_inf;
  p.markers.push_back(Marker{.at = eta_H,
                             .label = "η_{H} = " + format_uncertain(eta_H, s.eta_H_stderr),
                             .horizontal = true});
  p.markers.push_back(Marker{.at = eta_inf,
                             .label = "η_{∞} = " + format_uncertain(eta_inf, s.eta_inf_stderr),
                             .horizontal = true});
  if (std::isfinite(leg_strain) && leg_strain > hydro_max) {
    p.brackets.push_back(Bracket{.x = std::sqrt(hydro_max * (1.0 - steady_fraction) * leg_strain),
                                 .y_low = eta_H,
                                 .y_high = eta_inf,
                                 .label = "η_{C} = " + format_uncertain(s.eta_C, s.eta_C_stderr)});
  }
  f.spec.panels.push_back(std::move(p));
  f.spec.caption = fmt::format("{} reversal(s); band: ± standard error of the binned mean",
                               format_number(static_cast<double>(s.n_reversals)));
  f.caption = fmt::format(
      "η_{{rev}}(γ) of {} (eta_rev.csv) on log strain with the η_{{H}} window [{:.3g}, {:.3g}] and "
      "the "
      "η_{{∞}} window (last {:.0f} % of the leg) shaded, η_{{H}} and η_{{∞}} marked and η_{{C}} = "
      "η_{{∞}} − η_{{H}} "
      "bracketed; bands are ± one standard error.",
      stem, window_start, hydro_max, 100.0 * steady_fraction);
  return f;
}

// The calibrated sigma(t), gamma(t) around the first reversal, masked samples highlighted.
Expected<FigureEntry> trace_figure(const fs::path& h5, const std::string& stem,
                                   const results::ReversalSummaryFile& summary,
                                   std::vector<std::string>& notes) {
  SHEARREV_ASSIGN_OR_RETURN(Dataset d, io::read_any(h5));
  if (d.blocks.empty()) {
    return make_error(ErrorCode::kNotFound, "{}: no data block; expected the calibrated trace",
                      h5.string());
  }
  const Block& b = d.blocks.front();
  SHEARREV_ASSIGN_OR_RETURN(const Channel* stress,
                            require_channel(b, results::kCalibratedStressChannel, h5.string()));
  SHEARREV_ASSIGN_OR_RETURN(const Channel* strain,
                            require_channel(b, results::kCalibratedStrainChannel, h5.string()));
  SHEARREV_ASSIGN_OR_RETURN(std::vector<double> t, sample_times(b, *stress, h5.string()));
  const Channel* masked = b.find_channel(results::kCalibratedMaskedChannel);
  if (masked == nullptr) {
    notes.push_back(h5.string() +
                    " has no 'masked' channel (written by an older shearrev): the trace figure "
                    "shows no masked samples");
  }
  if (t.size() != strain->samples.size() || t.size() != stress->samples.size() ||
      (masked != nullptr && masked->samples.size() != t.size())) {
    return make_error(ErrorCode::kCorrupt, "{}: channels of different lengths; expected one trace",
                      h5.string());
  }
  if (summary.reversals.empty()) {
    return make_error(ErrorCode::kNotFound, "{}: no reversal listed; expected at least one",
                      (h5.parent_path() / "summary.json").string());
  }
  const double t_rev = summary.reversals.front().time_s;
  const std::size_t n = t.size();
  const std::size_t rev =
      static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), t_rev) - t.begin());
  if (!std::isfinite(t_rev) || rev >= n) {
    return make_error(ErrorCode::kNotFound,
                      "{}: reversal time {} s is outside the trace ({} .. {} s)", h5.string(),
                      t_rev, t.front(), t.back());
  }
  const double dt = n > 1 ? (t.back() - t.front()) / static_cast<double>(n - 1) : 1.0;
  // Extent of the masking around the reversal: the run of masked samples through the reversal
  // sample (gaps of up to kGap unmasked samples bridged), not isolated masked samples further on.
  constexpr std::size_t kGap = 3;
  double masked_extent = 0.0;
  if (masked != nullptr) {
    for (std::size_t i = rev, gap = 0; i < n && gap <= kGap; ++i) {
      if (masked->samples[i] != 0.0) {
        masked_extent = std::max(masked_extent, t[i] - t_rev);
        gap = 0;
      } else {
        ++gap;
      }
    }
    for (std::size_t i = rev, gap = 0; i-- > 0 && gap <= kGap;) {
      if (masked->samples[i] != 0.0) {
        masked_extent = std::max(masked_extent, t_rev - t[i]);
        gap = 0;
      } else {
        ++gap;
      }
    }
  }
  const double after = std::max(8.0 * masked_extent, 60.0 * dt);
  const double before = 0.5 * after;
  FigureEntry f;
  f.name = "trace";
  Series s_line{.name = "calibrated stress", .style = SeriesStyle::kLine, .color = 0};
  Series g_line{.name = "calibrated strain", .style = SeriesStyle::kLine, .color = 0};
  Series s_mask{.name = "masked samples", .style = SeriesStyle::kPoints, .color = 3};
  Series g_mask{.name = "masked samples", .style = SeriesStyle::kPoints, .color = 3};
  std::size_t shown = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (t[i] < t_rev - before || t[i] > t_rev + after) continue;
    ++shown;
  }
  const std::size_t stride = std::max<std::size_t>(1, shown / 4000 + 1);
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (t[i] < t_rev - before || t[i] > t_rev + after) continue;
    const double x = t[i] - t_rev;
    const bool is_masked = masked != nullptr && masked->samples[i] != 0.0;
    if (is_masked) {
      s_mask.x.push_back(x);
      s_mask.y.push_back(stress->samples[i]);
      g_mask.x.push_back(x);
      g_mask.y.push_back(strain->samples[i]);
    }
    if (k++ % stride == 0 || is_masked) {
      s_line.x.push_back(x);
      s_line.y.push_back(stress->samples[i]);
      g_line.x.push_back(x);
      g_line.y.push_back(strain->samples[i]);
    }
  }
  f.spec.title =
      fmt::format("calibrated trace around reversal 1 of {} (t_{{rev}} = {:.6g} s)", stem, t_rev);
  f.spec.x = {.label = "time since reversal t − t_{rev} (s)"};
  Panel sp;
  sp.y = {.label = "stress σ (Pa)"};
  sp.legend_position = LegendPosition::kTopRight;
  sp.series.push_back(std::move(s_line));
  if (!s_mask.x.empty()) sp.series.push_back(std::move(s_mask));
  sp.markers.push_back(Marker{.at = 0.0, .label = "reversal"});
  Panel gp;
  gp.y = {.label = "strain γ (–)"};
  gp.series.push_back(std::move(g_line));
  if (!g_mask.x.empty()) gp.series.push_back(std::move(g_mask));
  gp.markers.push_back(Marker{.at = 0.0});
  gp.legend = false;
  f.spec.panels.push_back(std::move(sp));
  f.spec.panels.push_back(std::move(gp));
  f.spec.caption = stride > 1 ? fmt::format("every {}th sample drawn (all masked ones)", stride)
                              : std::string("every sample drawn");
  f.caption = fmt::format(
      "Calibrated stress and strain (calibrated.h5) from {:.3g} s before to {:.3g} s after the "
      "first reversal; red: samples the read-off masked (motor transition, transducer lag, the "
      "reversal sample).",
      before, after);
  return f;
}

Expected<Section> load_reversal_input(const fs::path& dir,
                                      const results::ReversalSummaryFile& summary) {
  SHEARREV_RETURN_IF_ERROR(require_file(dir, "eta_rev.csv", "shearrev reversal"));
  Section sec;
  sec.dir = dir;
  sec.kind = "shearrev.reversal.v1";
  const std::string stem = dir.filename().string();
  sec.title = "Reversal read-off: " + stem;
  const fs::path curve_path = dir / "eta_rev.csv";
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::EtaRevCurve> curve,
                            results::read_eta_rev_curve(curve_path));
  SHEARREV_ASSIGN_OR_RETURN(std::vector<Series> curves,
                            eta_rev_series(curve, curve_path.string(), "η_{rev}", 0, false));
  sec.figures.push_back(eta_rev_figure(stem, summary, std::move(curves)));
  std::error_code ec;
  if (fs::is_regular_file(dir / "calibrated.h5", ec)) {
    SHEARREV_ASSIGN_OR_RETURN(FigureEntry trace,
                              trace_figure(dir / "calibrated.h5", stem, summary, sec.notes));
    sec.figures.push_back(std::move(trace));
  } else {
    sec.notes.emplace_back("no calibrated.h5: the calibrated-trace figure is skipped");
  }
  const reversal::ReversalSummary& s = summary.summary;
  TableView t{.caption = "Result (mean over reversals ± standard error; η relative to η_{0})",
              .header = {"quantity", "value"}};
  t.rows = {{"shear rate |γ̇| (1/s)", format_number(s.shear_rate_1_per_s)},
            {"reversals", format_number(static_cast<double>(s.n_reversals))},
            {"η_{H} (–)", format_uncertain(s.eta_H, s.eta_H_stderr)},
            {"η_{∞} (–)", format_uncertain(s.eta_inf, s.eta_inf_stderr)},
            {"η_{C} (–)", format_uncertain(s.eta_C, s.eta_C_stderr)},
            {"η_{0} (Pa s)", format_number(summary.eta0_Pa_s) + " (" + summary.eta0_source + ")"},
            {"temperature (°C)", format_number(summary.temperature_C.value_or(kNaN))}};
  sec.tables.push_back(std::move(t));
  TableView per{.caption = "Per reversal",
                .header = {"#", "t (s)", "γ̇ (1/s)", "η_{H}", "η_{∞}", "η_{C}", "window start γ",
                           "leg strain", "masked samples"}};
  for (const reversal::ReversalRecord& r : summary.reversals) {
    per.rows.push_back(
        {format_number(static_cast<double>(r.index)), fmt::format("{:.6g}", r.time_s),
         format_number(r.shear_rate_1_per_s), format_uncertain(r.eta_H, r.eta_H_stderr),
         format_uncertain(r.eta_inf, r.eta_inf_stderr), format_uncertain(r.eta_C, r.eta_C_stderr),
         format_number(r.window_start_strain), format_number(r.leg_strain),
         format_number(static_cast<double>(r.diagnostics.masked_samples))});
  }
  sec.tables.push_back(std::move(per));
  sec.warnings = summary.warnings;
  for (std::size_t i = 0; i < summary.inputs.size(); ++i) {
    sec.inputs.emplace_back(summary.inputs[i],
                            i < summary.input_sha256.size() ? summary.input_sha256[i] : "");
  }
  sec.provenance = results::reversal_provenance_json(summary);
  return sec;
}

// --- reversal, top directory (rates.csv) -----------------------------------------------------

Expected<std::vector<Section>> load_reversal_top(const fs::path& dir) {
  SHEARREV_ASSIGN_OR_RETURN(const results::RatesTable rates,
                            results::read_rates_table(dir / "rates.csv"));
  if (rates.rows.empty()) {
    return make_error(ErrorCode::kNotFound, "{}: no row; expected one row per input",
                      (dir / "rates.csv").string());
  }
  // The figure's series, one vector per quantity, in row order.
  const auto column = [&](double results::RatesRow::*field) {
    std::vector<double> v;
    for (const auto& row : rates.rows) v.push_back(row.*field);
    return v;
  };
  using Row = results::RatesRow;
  const std::vector<double> rate = column(&Row::shear_rate_1_per_s);
  std::vector<Section> out;
  Section top;
  top.dir = dir;
  top.kind = "reversal rates";
  top.title = "Reversal components against rate: " + dir.filename().string();
  FigureEntry f;
  f.name = "components";
  f.spec.title = "η_{∞}, η_{H} and η_{C} against shear rate";
  f.spec.x = {.label = "shear rate |γ̇| (1/s)", .log = true};
  Panel p;
  p.legend_position = LegendPosition::kOutside;
  p.y = {.label = "relative viscosity (–)"};
  p.series.push_back(series_with_errors("η_{∞} (steady)", rate, column(&Row::eta_inf),
                                        column(&Row::eta_inf_stderr), SeriesStyle::kLinePoints,
                                        ErrorStyle::kBars, 0));
  p.series.push_back(series_with_errors("η_{H} (hydrodynamic)", rate, column(&Row::eta_H),
                                        column(&Row::eta_H_stderr), SeriesStyle::kLinePoints,
                                        ErrorStyle::kBars, 1));
  p.series.push_back(series_with_errors("η_{C} (contact)", rate, column(&Row::eta_C),
                                        column(&Row::eta_C_stderr), SeriesStyle::kLinePoints,
                                        ErrorStyle::kBars, 2));
  f.spec.panels.push_back(std::move(p));
  f.spec.caption = "error bars: ± standard error over reversals";
  f.caption =
      "η_{∞}, η_{H} and η_{C} of every input (rates.csv) against its shear rate, with ± one "
      "standard error.";
  top.figures.push_back(std::move(f));
  TableView t{.caption = "rates.csv (η relative to η_{0}; ± standard error over reversals)",
              .header = {"input", "T (°C)", "η_{0} (Pa s)", "|γ̇| (1/s)", "reversals", "η_{∞}",
                         "η_{H}", "η_{C}"}};
  for (const Row& r : rates.rows) {
    t.rows.push_back(
        {r.input, format_number(r.temperature_C), format_number(r.eta0_Pa_s),
         format_number(r.shear_rate_1_per_s), format_number(static_cast<double>(r.n_reversals)),
         format_uncertain(r.eta_inf, r.eta_inf_stderr), format_uncertain(r.eta_H, r.eta_H_stderr),
         format_uncertain(r.eta_C, r.eta_C_stderr)});
  }
  top.tables.push_back(std::move(t));

  // The per-input directories DIR/<stem>/ beside rates.csv, and an overlay of their curves.
  FigureEntry overlay;
  overlay.name = "eta_rev_all";
  overlay.spec.title = "η_{rev}(γ) at every rate";
  overlay.spec.x = {.label = "strain since reversal γ (–)", .log = true};
  Panel op;
  op.legend_position = LegendPosition::kOutside;
  op.y = {.label = "relative viscosity η_{rev} (–)"};
  for (std::size_t i = 0; i < rates.rows.size(); ++i) {
    const std::string& input = rates.rows[i].input;
    const fs::path sub = dir / fs::path(input).stem();
    std::error_code ec;
    if (!fs::is_regular_file(sub / "summary.json", ec)) {
      top.notes.push_back(fmt::format("{}: no {} beside rates.csv; its own section is skipped",
                                      input, (sub / "summary.json").string()));
      continue;
    }
    SHEARREV_ASSIGN_OR_RETURN(json summary_json, read_json(sub / "summary.json"));
    SHEARREV_RETURN_IF_ERROR(check_schema(sub / "summary.json", summary_json));
    SHEARREV_ASSIGN_OR_RETURN(
        const results::ReversalSummaryFile summary,
        results::parse_reversal_summary(summary_json.dump(), (sub / "summary.json").string()));
    SHEARREV_ASSIGN_OR_RETURN(Section s, load_reversal_input(sub, summary));
    const fs::path curve_path = sub / "eta_rev.csv";
    SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::EtaRevCurve> curve,
                              results::read_eta_rev_curve(curve_path));
    SHEARREV_ASSIGN_OR_RETURN(
        std::vector<Series> curves,
        eta_rev_series(curve, curve_path.string(), fmt::format("γ̇ = {}", rate_text(rate[i])),
                       static_cast<int>(i), false));
    for (std::size_t k = 0; k < curves.size(); ++k) {
      curves[k].color = static_cast<int>(i);
      curves[k].dashed = k > 0;
      op.series.push_back(std::move(curves[k]));
    }
    top.inputs.insert(top.inputs.end(), s.inputs.begin(), s.inputs.end());
    out.push_back(std::move(s));
  }
  if (out.size() >= 2) {
    overlay.spec.panels.push_back(std::move(op));
    overlay.spec.caption = "dashed: reversals to negative rate; bands: ± standard error";
    overlay.caption = "η_{rev}(γ) of every input (their eta_rev.csv) on one log-strain axis.";
    top.figures.push_back(std::move(overlay));
  }
  top.provenance = {{"table", (dir / "rates.csv").string()},
                    {"note", "each input's profile, options and version are in its own section"}};
  out.insert(out.begin(), std::move(top));
  return out;
}

// --- comparison --------------------------------------------------------------------------------

Expected<Section> load_comparison(const fs::path& dir) {
  for (const char* file : {"comparison.csv", "eta_rev_experiment.csv", "eta_rev_simulation.csv"}) {
    SHEARREV_RETURN_IF_ERROR(require_file(dir, file, "shearrev compare"));
  }
  Section sec;
  sec.dir = dir;
  sec.kind = "shearrev.comparison.v1";
  sec.title = "Simulation against experiment: " + dir.filename().string();
  const fs::path exp_path = dir / "eta_rev_experiment.csv";
  const fs::path sim_path = dir / "eta_rev_simulation.csv";
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::EtaRevCurve> exp_curve,
                            results::read_matched_curves(exp_path));
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::EtaRevCurve> sim_curve,
                            results::read_matched_curves(sim_path));
  SHEARREV_ASSIGN_OR_RETURN(std::vector<Series> e,
                            eta_rev_series(exp_curve, exp_path.string(), "experiment", 0, false));
  SHEARREV_ASSIGN_OR_RETURN(std::vector<Series> s,
                            eta_rev_series(sim_curve, sim_path.string(), "simulation", 3, true));
  FigureEntry g;
  g.name = "eta_rev_sim_vs_exp";
  g.spec.title = "simulated and measured η_{rev}(γ)";
  g.spec.x = {.label = "strain since reversal γ (–)", .log = true};
  Panel gp;
  gp.legend_position = LegendPosition::kBottomRight;
  gp.y = {.label = "relative viscosity η_{rev} (–)"};
  for (auto& x : e) gp.series.push_back(std::move(x));
  for (auto& x : s) gp.series.push_back(std::move(x));
  g.spec.panels.push_back(std::move(gp));
  g.spec.caption = "solid: experiment; dashed: simulation; bands: ± standard error";
  g.caption =
      "η_{rev}(γ) of the experiment (eta_rev_experiment.csv) and of the simulation's "
      "virtual DAQ file read off the same way (eta_rev_simulation.csv).";
  sec.figures.push_back(std::move(g));

  SHEARREV_ASSIGN_OR_RETURN(const results::Comparison cmp_typed, results::read_comparison(dir));
  const std::vector<results::MatchedRate>& rates = cmp_typed.rates;
  std::vector<double> rate;
  rate.reserve(rates.size());
  for (const auto& m : rates) rate.push_back(m.experiment.rate_1_per_s);
  // eta_H, eta_inf, eta_C of a side (or of the difference) and their standard errors.
  auto values = [&](auto side, auto value, auto error) {
    std::pair<std::vector<double>, std::vector<double>> v;
    for (const auto& m : rates) {
      v.first.push_back(side(m).*value);
      v.second.push_back(side(m).*error);
    }
    return v;
  };
  const auto exp_side = [](const results::MatchedRate& m) -> const results::ReadoffPoint& {
    return m.experiment;
  };
  const auto sim_side = [](const results::MatchedRate& m) -> const results::ReadoffPoint& {
    return m.simulation;
  };
  using P = results::ReadoffPoint;
  const std::pair<double P::*, double P::*> quantities[] = {{&P::eta_H, &P::eta_H_stderr},
                                                            {&P::eta_inf, &P::eta_inf_stderr},
                                                            {&P::eta_C, &P::eta_C_stderr}};
  FigureEntry h;
  h.name = "components_sim_vs_exp";
  h.spec.title = "η_{H}, η_{∞}, η_{C}: experiment and simulation against rate";
  h.spec.x = {.label = "shear rate |γ̇| (1/s)", .log = true};
  Panel hp;
  hp.legend_position = LegendPosition::kOutside;
  hp.y = {.label = "relative viscosity (–)"};
  const char* labels[] = {"η_{H}", "η_{∞}", "η_{C}"};
  for (int q = 0; q < 3; ++q) {
    const auto [value, error] = quantities[q];
    const auto [ev, ee] = values(exp_side, value, error);
    const auto [sv, se] = values(sim_side, value, error);
    hp.series.push_back(series_with_errors(std::string(labels[q]) + " experiment", rate, ev, ee,
                                           SeriesStyle::kLinePoints, ErrorStyle::kBars, q));
    Series sim = series_with_errors(std::string(labels[q]) + " simulation", rate, sv, se,
                                    SeriesStyle::kLinePoints, ErrorStyle::kBars, q);
    sim.dashed = true;
    hp.series.push_back(std::move(sim));
  }
  h.spec.panels.push_back(std::move(hp));
  h.spec.caption = "solid: experiment; dashed: simulation; error bars: ± standard error";
  h.caption =
      "The read-off components of both sides per rate (comparison.json, as comparison.csv).";
  sec.figures.push_back(std::move(h));

  TableView t{.caption = "comparison.csv (difference = simulation − experiment; ± standard error)",
              .header = {"|γ̇| (1/s)", "σ (Pa)", "σ reduced", "η_{H} exp", "η_{H} sim", "Δη_{H}",
                         "η_{∞} exp", "η_{∞} sim", "Δη_{∞}", "η_{C} exp", "η_{C} sim", "Δη_{C}"}};
  for (const auto& m : rates) {
    const auto& ex = m.experiment;
    const auto& si = m.simulation;
    const auto& d = m.difference;
    t.rows.push_back(
        {format_number(ex.rate_1_per_s), format_number(ex.stress_Pa),
         format_number(m.stress_reduced), format_uncertain(ex.eta_H, ex.eta_H_stderr),
         format_uncertain(si.eta_H, si.eta_H_stderr), format_uncertain(d.eta_H, d.eta_H_stderr),
         format_uncertain(ex.eta_inf, ex.eta_inf_stderr),
         format_uncertain(si.eta_inf, si.eta_inf_stderr),
         format_uncertain(d.eta_inf, d.eta_inf_stderr), format_uncertain(ex.eta_C, ex.eta_C_stderr),
         format_uncertain(si.eta_C, si.eta_C_stderr), format_uncertain(d.eta_C, d.eta_C_stderr)});
  }
  sec.tables.push_back(std::move(t));
  const results::StressScale& scale = cmp_typed.stress_scale;
  TableView st{.caption = "Stress scale mapping the experiment onto the simulation",
               .header = {"quantity", "value"}};
  st.rows = {{"σ0 (Pa)", format_uncertain(scale.sigma0_Pa, scale.sigma0_Pa_stderr)},
             {"critical load F_{CL} (N)", format_number(scale.critical_load_N)},
             {"particle radius a (m)", format_number(scale.radius_m)},
             {"source", scale.source}};
  sec.tables.push_back(std::move(st));
  sec.warnings = cmp_typed.warnings;
  sec.inputs.emplace_back("experiment: " + cmp_typed.experiment_path, "");
  sec.inputs.emplace_back("simulation: " + cmp_typed.simulation_path, "");
  sec.provenance = results::comparison_provenance_json(cmp_typed);
  return sec;
}

// --- simulation ----------------------------------------------------------------------------------

using SimRuns = std::vector<std::pair<fs::path, results::SimulationSummary>>;

Section load_simulation(const fs::path& dir, const results::SimulationSummary& summary) {
  Section sec;
  sec.dir = dir;
  sec.kind = results::kSimulationSchema;
  sec.title = "Simulation: " + dir.filename().string();
  if (summary.direct) {
    const sim::ReversalDirect& direct = *summary.direct;
    const sim::ReversalComponents& d = direct.by_type;
    const sim::ReversalComponents& as_contact = direct.by_type_dashpots_as_contact;
    const results::SimReadoff readoff = summary.readoff.value_or(results::SimReadoff{});
    TableView t{.caption = "Reversal: read-off (lib/reversal on virtual_daq.csv) and direct split",
                .header = {"quantity", "read-off", "direct (by force type)"}};
    t.rows = {
        {"η_{H} / hydrodynamic after reversal",
         format_uncertain(readoff.eta_H, readoff.eta_H_stderr),
         format_uncertain(d.hydro_after, d.hydro_after_stderr)},
        {"η_{C} / contact before reversal", format_uncertain(readoff.eta_C, readoff.eta_C_stderr),
         format_uncertain(d.contact_before, d.contact_before_stderr)},
        {"η_{∞} / η_{r} before reversal", format_uncertain(readoff.eta_inf, readoff.eta_inf_stderr),
         format_uncertain(d.total_before, d.total_before_stderr)},
        {"dashpots of touching pairs before / after (in hydrodynamic)", "–",
         format_number(d.contact_dashpot_before) + " / " + format_number(d.contact_dashpot_after)},
        {"hydro after / contact before, dashpots as contact", "–",
         format_number(as_contact.hydro_after) + " / " + format_number(as_contact.contact_before)},
        {"hydrodynamic before reversal", "–", format_number(d.hydro_before)},
        {"contact after reversal", "–", format_number(d.contact_after)},
        {"repulsion before / after", "–",
         format_number(d.repulsion_before) + " / " + format_number(d.repulsion_after)}};
    if (!summary.all_lubrication_known) {
      sec.notes.emplace_back(
          "this summary predates the all-lubrication grouping: the direct column by force type "
          "is not known (the dashpots-as-contact row is)");
    }
    sec.tables.push_back(std::move(t));
    if (!summary.readoff) sec.notes.push_back("the read-off failed: " + summary.readoff_error);
  }
  if (!summary.steady.empty()) {
    TableView t{
        .caption = "Steady states (reduced units)",
        .header = {"shear rate", "stress", "η_{r}", "η_{hydro}", "η_{contact}", "η_{repulsion}"}};
    std::vector<double> rate, eta, err;
    for (const sim::SteadyStateResult& st : summary.steady) {
      t.rows.push_back({format_number(st.shear_rate), format_number(st.stress_reduced),
                        format_uncertain(st.eta_r, st.eta_r_stderr), format_number(st.eta_hydro),
                        format_number(st.eta_contact), format_number(st.eta_repulsion)});
      rate.push_back(st.stress_reduced);
      eta.push_back(st.eta_r);
      err.push_back(st.eta_r_stderr);
    }
    sec.tables.push_back(std::move(t));
    if (rate.size() >= 2) {
      FigureEntry f;
      f.name = "flow_curve";
      f.spec.title = "simulated flow curve";
      f.spec.x = {.label = "reduced stress σ/σ0 (–)", .log = true};
      Panel p;
      p.y = {.label = "relative viscosity η_{r} (–)", .log = true};
      p.series.push_back(series_with_errors("η_{r}", rate, eta, err, SeriesStyle::kLinePoints,
                                            ErrorStyle::kBars, 0));
      p.legend = false;
      f.spec.panels.push_back(std::move(p));
      f.caption = "Steady relative viscosity against reduced stress (summary.json steady[]).";
      sec.figures.push_back(std::move(f));
    }
  }
  const results::SimRunStats& run = summary.run;
  TableView r{.caption = "Run", .header = {"quantity", "value"}};
  r.rows = {{"particles", format_number(run.n_particles)},
            {"strain travelled", format_number(run.strain)},
            {"steps", format_number(static_cast<double>(run.diagnostics.steps))},
            {"wall time (s)", format_number(run.wall_s)},
            {"imposed reduced shear rate", format_number(summary.shear_rate_reduced())}};
  sec.tables.push_back(std::move(r));
  sec.warnings = summary.warnings;
  sec.inputs.emplace_back(summary.provenance.config, summary.provenance.config_sha256);
  sec.provenance = results::simulation_provenance_json(summary);
  return sec;
}

// Fig. 3(c) of the seed across simulation directories: read-off against direct components.
// Groupings of the direct split (summary.json reversal.direct): since issue 13 `direct` counts
// every rate-proportional resistance (the touching pairs' dashpots included) as hydrodynamic and
// the springs as contact, and `by_type_dashpots_as_contact` moves the dashpots into contact.
// Older summaries (no by_type_dashpots_as_contact) had the dashpots in `direct`'s contact and
// the all-lubrication split in `by_type_all_lubrication`; both are read into the same series.
std::optional<Section> simulation_group(const SimRuns& sims) {
  std::vector<double> rate, rH, rHe, rC, rCe, lH, lHe, lC, lCe, cH, cHe, cC, cCe;
  bool all_lub = true;  // every run has the all-lubrication grouping
  for (const auto& [dir, summary] : sims) {
    if (!summary.direct) continue;
    const results::SimReadoff ro = summary.readoff.value_or(results::SimReadoff{});
    const sim::ReversalComponents& lub = summary.direct->by_type;
    const sim::ReversalComponents& con = summary.direct->by_type_dashpots_as_contact;
    all_lub = all_lub && summary.all_lubrication_known;
    rate.push_back(summary.shear_rate_reduced());
    rH.push_back(ro.eta_H);
    rHe.push_back(ro.eta_H_stderr);
    rC.push_back(ro.eta_C);
    rCe.push_back(ro.eta_C_stderr);
    lH.push_back(lub.hydro_after);
    lHe.push_back(lub.hydro_after_stderr);
    lC.push_back(lub.contact_before);
    lCe.push_back(lub.contact_before_stderr);
    cH.push_back(con.hydro_after);
    cHe.push_back(con.hydro_after_stderr);
    cC.push_back(con.contact_before);
    cCe.push_back(con.contact_before_stderr);
  }
  if (rate.empty()) return std::nullopt;
  Section sec;
  sec.kind = "simulation read-off vs direct";
  sec.title = fmt::format("Simulated read-off against direct components ({} run(s))", rate.size());
  FigureEntry f;
  f.name = "readoff_vs_direct";
  f.spec.title = "read-off and direct simulated components against rate";
  f.spec.x = {.label = "reduced shear rate γ̇/γ̇_{0} (–)", .log = true};
  Panel p;
  p.legend_position = LegendPosition::kOutside;
  p.y = {.label = "relative viscosity (–)"};
  p.series.push_back(series_with_errors("η_{H} read-off", rate, rH, rHe, SeriesStyle::kPoints,
                                        ErrorStyle::kBars, 0));
  p.series.push_back(series_with_errors("η_{C} read-off", rate, rC, rCe, SeriesStyle::kPoints,
                                        ErrorStyle::kBars, 3));
  if (all_lub) {
    p.series.push_back(series_with_errors("hydro after: all lubrication (default)", rate, lH, lHe,
                                          SeriesStyle::kLinePoints, ErrorStyle::kBars, 0));
    p.series.push_back(series_with_errors("contact before: springs (default)", rate, lC, lCe,
                                          SeriesStyle::kLinePoints, ErrorStyle::kBars, 3));
  }
  {  // every layout has the dashpots-as-contact grouping
    Series dh = series_with_errors("hydro after: dashpots as contact", rate, cH, cHe,
                                   SeriesStyle::kLinePoints, ErrorStyle::kBars, 1);
    dh.dashed = true;
    p.series.push_back(std::move(dh));
    Series dc = series_with_errors("contact before: springs + dashpots", rate, cC, cCe,
                                   SeriesStyle::kLinePoints, ErrorStyle::kBars, 4);
    dc.dashed = true;
    p.series.push_back(std::move(dc));
  }
  f.spec.panels.push_back(std::move(p));
  f.spec.caption =
      "points: read-off of the virtual DAQ trace; solid: direct by force type, "
      "hydrodynamic = all lubrication; dashed: the touching pairs' dashpots as "
      "contact";
  f.caption =
      "The seed's Fig. 3(c): η_{H} and η_{C} read off each simulation's virtual DAQ trace "
      "against the hydrodynamic part after the reversal and the contact part before it, as the "
      "simulator splits them directly; by force type the hydrodynamic part is every "
      "rate-proportional resistance (the touching pairs' dashpots included) and contact the "
      "springs (solid; summaries since issue 13 call it `direct`), or the dashpots counted as "
      "contact (dashed; `direct` before issue 13).";
  sec.figures.push_back(std::move(f));
  TableView t{.caption = "Per run (direct by force type)",
              .header = {"run", "rate", "η_{H} read-off", "hydro after (all lubrication)",
                         "hydro after (dashpots as contact)", "η_{C} read-off",
                         "contact before (springs)", "contact before (springs + dashpots)"}};
  std::size_t k = 0;
  for (const auto& [dir, summary] : sims) {
    if (!summary.direct) continue;
    t.rows.push_back({dir.string(), format_number(rate[k]), format_uncertain(rH[k], rHe[k]),
                      format_uncertain(lH[k], lHe[k]), format_uncertain(cH[k], cHe[k]),
                      format_uncertain(rC[k], rCe[k]), format_uncertain(lC[k], lCe[k]),
                      format_uncertain(cC[k], cCe[k])});
    ++k;
  }
  sec.tables.push_back(std::move(t));
  sec.provenance = {{"note", "each run's provenance is in its own section or its run directory"}};
  return sec;
}

// A `shearrev sweep` output directory: sweep.json (shearrev.sweep.v1) and flowcurve.csv. The
// flow curve by force type (relative viscosities with their block-averaged standard errors)
// against reduced stress, one colour per curve (the swept keys other than the rate); the runs'
// summaries are returned in `runs` for the read-off-vs-direct figure.
Expected<Section> load_sweep(const fs::path& dir, const results::SweepSummary& sweep,
                             SimRuns& runs) {
  SHEARREV_RETURN_IF_ERROR(require_file(dir, results::kSweepFlowCurveFile, "sweep"));
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::SweepFlowCurveRow> table,
                            results::read_sweep_flow_curve(dir));
  Section sec;
  sec.dir = dir;
  sec.kind = "shearrev.sweep.v1";
  sec.title = "Sweep: " + dir.filename().string();
  const auto column = [&table](double sim::SteadyStateResult::*field) {
    std::vector<double> out;
    out.reserve(table.size());
    for (const auto& r : table) out.push_back(r.steady.*field);
    return out;
  };
  using sim::SteadyStateResult;
  const std::vector<std::vector<double>> cols = {
      column(&SteadyStateResult::stress_reduced), column(&SteadyStateResult::eta_r),
      column(&SteadyStateResult::eta_r_stderr),   column(&SteadyStateResult::eta_hydro),
      column(&SteadyStateResult::eta_contact),    column(&SteadyStateResult::eta_repulsion),
      column(&SteadyStateResult::shear_rate)};
  const std::size_t n = table.size();
  const std::vector<double> hydro_err = column(&SteadyStateResult::eta_hydro_stderr);
  const std::vector<double> contact_err = column(&SteadyStateResult::eta_contact_stderr);
  // Curves: the swept keys other than the rate.
  std::vector<std::string> group_of(n);
  std::vector<std::string> groups;
  for (std::size_t r = 0; r < n; ++r) {
    const std::string g = results::sweep_curve_name(table[r]);
    group_of[r] = g;
    if (std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
  }
  FigureEntry f;
  f.name = "sweep_flow_curve";
  f.spec.title = "simulated flow curve by force type";
  f.spec.x = {.label = "reduced stress σa^{2}/F (–)", .log = true};
  Panel p;
  p.legend_position = LegendPosition::kOutside;
  p.y = {.label = "relative viscosity (–)", .log = true};
  int color = 0;
  for (const auto& g : groups) {
    std::vector<double> x, eta, eta_e, h, h_e, c, c_e;
    for (std::size_t r = 0; r < n; ++r) {
      if (group_of[r] != g) continue;
      x.push_back(cols[0][r]);
      eta.push_back(cols[1][r]);
      eta_e.push_back(cols[2][r]);
      h.push_back(cols[3][r]);
      h_e.push_back(hydro_err[r]);
      c.push_back(cols[4][r]);
      c_e.push_back(contact_err[r]);
    }
    const std::string suffix = g.empty() ? "" : " (" + g + ")";
    p.series.push_back(series_with_errors("η_{r}" + suffix, x, eta, eta_e, SeriesStyle::kLinePoints,
                                          ErrorStyle::kBars, color));
    Series hs = series_with_errors("hydrodynamic" + suffix, x, h, h_e, SeriesStyle::kLinePoints,
                                   ErrorStyle::kBars, color);
    hs.dashed = true;
    p.series.push_back(std::move(hs));
    p.series.push_back(series_with_errors("contact" + suffix, x, c, c_e, SeriesStyle::kPoints,
                                          ErrorStyle::kBars, color));
    color = (color + 1) % 10;
  }
  f.spec.panels.push_back(std::move(p));
  f.spec.caption =
      "solid: η_{r}; dashed: hydrodynamic (all lubrication, dashpots included); points: contact "
      "(springs); bars: block-averaged standard errors";
  f.caption =
      "The sweep's flowcurve.csv: steady relative viscosity and its parts by force type "
      "against reduced stress.";
  sec.figures.push_back(std::move(f));
  TableView t{
      .caption = "flowcurve.csv (reduced units)",
      .header = {"curve", "rate", "stress", "η_{r}", "η_{hydro}", "η_{contact}", "η_{repulsion}"}};
  for (std::size_t r = 0; r < n; ++r) {
    t.rows.push_back({group_of[r], format_number(cols[6][r]), format_number(cols[0][r]),
                      format_uncertain(cols[1][r], cols[2][r]),
                      format_uncertain(cols[3][r], hydro_err[r]),
                      format_uncertain(cols[4][r], contact_err[r]), format_number(cols[5][r])});
  }
  sec.tables.push_back(std::move(t));
  // The runs (their summaries feed the read-off-vs-direct figure); failed ones are warnings.
  for (const results::SweepRunRecord& run : sweep.runs) {
    if (!run.finished()) {
      sec.warnings.push_back(fmt::format("run {} is {}: {}", run.name, run.status, run.error));
      continue;
    }
    const fs::path summary = dir / "runs" / run.name / "summary.json";
    std::error_code ec;
    if (run.name.empty() || !fs::is_regular_file(summary, ec)) {
      sec.notes.push_back(fmt::format("run {}: no {} (not drawn)", run.name, summary.string()));
      continue;
    }
    SHEARREV_ASSIGN_OR_RETURN(results::SimulationSummary s,
                              results::read_simulation_summary(summary));
    runs.emplace_back(dir / "runs" / run.name, std::move(s));
  }
  for (const auto& w : sweep.warnings) sec.warnings.push_back(w);
  sec.inputs.emplace_back(sweep.config, sweep.config_sha256);
  const json summary = results::sweep_json(sweep);
  sec.provenance = {{"tool_version", sweep.tool_version},
                    {"config", sweep.config},
                    {"keys", summary.at("keys")},
                    {"counts", summary.at("counts")},
                    {"runs", "each run's options are in DIR/runs/<name>/summary.json"}};
  return sec;
}

}  // namespace

Expected<std::vector<Section>> load_results(const std::vector<fs::path>& dirs) {
  if (dirs.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "no result directory given; expected at least one");
  }
  std::vector<Section> out;
  SimRuns sims;
  for (const fs::path& dir : dirs) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) {
      return make_error(ErrorCode::kNotFound, "{}: not a directory; expected a result directory",
                        dir.string());
    }
    std::optional<fs::path> json_file;
    for (const char* name : {"comparison.json", "summary.json", "sweep.json"}) {
      if (fs::is_regular_file(dir / name, ec)) {
        json_file = dir / name;
        break;
      }
    }
    if (!json_file) {
      if (fs::is_regular_file(dir / "rates.csv", ec)) {
        SHEARREV_ASSIGN_OR_RETURN(std::vector<Section> secs, load_reversal_top(dir));
        for (auto& s : secs) out.push_back(std::move(s));
        continue;
      }
      return make_error(ErrorCode::kNotFound,
                        "{}: not a shearrev result directory: no summary.json, comparison.json, "
                        "sweep.json or rates.csv in it",
                        dir.string());
    }
    SHEARREV_ASSIGN_OR_RETURN(json j, read_json(*json_file));
    SHEARREV_RETURN_IF_ERROR(check_schema(*json_file, j));
    const std::string schema = results::schema_of(j);
    if (json_file->filename() == "sweep.json" && schema != results::kSweepSchema) {
      return make_error(ErrorCode::kUnsupported, "{}: schema '{}'; expected {}",
                        json_file->string(), schema, results::kSweepSchema);
    }
    if (json_file->filename() == "comparison.json" && schema != results::kComparisonSchema) {
      return make_error(ErrorCode::kUnsupported, "{}: schema '{}'; expected shearrev.comparison.v1",
                        json_file->string(), schema);
    }
    Expected<Section> sec = make_error(ErrorCode::kUnsupported, "unreachable");
    if (schema == results::kReversalSchema) {
      SHEARREV_ASSIGN_OR_RETURN(const results::ReversalSummaryFile summary,
                                results::parse_reversal_summary(j.dump(), json_file->string()));
      sec = load_reversal_input(dir, summary);
    } else if (schema == results::kComparisonSchema) {
      sec = load_comparison(dir);
    } else if (schema == results::kSimulationSchema) {
      SHEARREV_ASSIGN_OR_RETURN(results::SimulationSummary summary,
                                results::parse_simulation_summary(j, json_file->string()));
      sec = load_simulation(dir, summary);
      sims.emplace_back(dir, std::move(summary));
    } else if (schema == results::kMasterCurveSchema) {
      SHEARREV_ASSIGN_OR_RETURN(const results::MasterCurveSummary summary,
                                results::parse_master_curve_summary(j, json_file->string()));
      sec = load_mastercurve(dir, summary);
    } else if (schema == results::kEta0Schema) {
      SHEARREV_ASSIGN_OR_RETURN(const results::Eta0Summary summary,
                                results::parse_eta0_summary(j, json_file->string()));
      sec = load_eta0(dir, summary);
    } else if (schema == results::kOnsetSchema) {
      SHEARREV_ASSIGN_OR_RETURN(const results::OnsetSummary summary,
                                results::parse_onset_summary(j, json_file->string()));
      sec = load_onset(dir, summary);
    } else if (schema == results::kSweepSchema) {
      SHEARREV_ASSIGN_OR_RETURN(const results::SweepSummary sweep,
                                results::parse_sweep(j, json_file->string()));
      sec = load_sweep(dir, sweep, sims);
    }
    if (!sec) return sec.error();
    out.push_back(std::move(*sec));
  }
  if (auto group = simulation_group(sims)) out.push_back(std::move(*group));
  return out;
}

}  // namespace shearrev::report
