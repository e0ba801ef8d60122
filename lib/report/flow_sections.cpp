// Report sections of the flow results: `shearrev mastercurve`, `shearrev eta0` and
// `shearrev onset` directories. Only their files are read, nothing is computed: summary.json
// through lib/results (eta0_fit, master_curve, onset_fit) and every CSV as typed rows
// (results/flow_tables.hpp): shifts.csv, master_curve.csv and shift_law_curve.csv
// (mastercurve), eta0.csv and model_curve.csv (eta0), onset.csv, fit_curve.csv and
// model_curve.csv (onset); a figure or line whose optional file is absent is left out with a
// note naming the file.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "report/report.hpp"
#include "report/section_util.hpp"
#include "results/eta0_fit.hpp"
#include "results/flow_tables.hpp"
#include "results/format.hpp"
#include "results/master_curve.hpp"
#include "results/onset_fit.hpp"

namespace shearrev::report::detail {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

bool file_exists(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// Groups row indices by a temperature column as the file writes it (csv_cell), in order of
// first appearance.
std::vector<std::pair<std::string, std::vector<std::size_t>>> group_by_temperature(
    const std::vector<double>& temperature_C) {
  std::vector<std::pair<std::string, std::vector<std::size_t>>> groups;
  for (std::size_t r = 0; r < temperature_C.size(); ++r) {
    const std::string key = results::csv_cell(temperature_C[r]);
    auto it =
        std::find_if(groups.begin(), groups.end(), [&](const auto& g) { return g.first == key; });
    if (it == groups.end()) {
      groups.push_back({key, {r}});
    } else {
      it->second.push_back(r);
    }
  }
  return groups;
}

std::vector<double> pick(const std::vector<double>& v, const std::vector<std::size_t>& rows) {
  std::vector<double> out;
  out.reserve(rows.size());
  for (std::size_t r : rows) out.push_back(v[r]);
  return out;
}

// One field of every row, as a column.
template <class Row, class T>
std::vector<double> column_of(const std::vector<Row>& rows, T Row::*field) {
  std::vector<double> out;
  out.reserve(rows.size());
  for (const Row& r : rows) out.push_back(static_cast<double>(r.*field));
  return out;
}

// A parameter's stderr as the file holds it: NaN (shown "–") when unknown.
double stderr_or_nan(const fit::FittedParameter& p) {
  return p.has_stderr ? p.stderr_value : std::numeric_limits<double>::quiet_NaN();
}

// In the order the summary.json object lists them (by name), as the table always showed them.
std::vector<fit::FittedParameter> sorted_by_name(std::vector<fit::FittedParameter> params) {
  std::stable_sort(params.begin(), params.end(),
                   [](const auto& a, const auto& b) { return a.name < b.name; });
  return params;
}
std::vector<fit::FittedParameter> sorted_by_file_name(const results::Eta0Summary& s) {
  std::vector<fit::FittedParameter> params = s.fit.parameters;
  std::stable_sort(params.begin(), params.end(), [&](const auto& a, const auto& b) {
    return results::eta0_contract_name(s.fit.model, a.name) <
           results::eta0_contract_name(s.fit.model, b.name);
  });
  return params;
}

void common(Section& sec, const std::vector<std::string>& warnings,
            const std::optional<results::FlowProvenance>& provenance) {
  sec.warnings = warnings;
  if (provenance) {
    sec.inputs = provenance->input_files();
    sec.provenance = results::flow_provenance_json(*provenance);
  } else {
    sec.provenance = json::object();
  }
}

}  // namespace

Expected<Section> load_mastercurve(const fs::path& dir,
                                   const results::MasterCurveSummary& summary) {
  SHEARREV_RETURN_IF_ERROR(require_file(dir, results::kShiftsCsvFile, "shearrev mastercurve"));
  Section sec;
  sec.dir = dir;
  sec.kind = "shearrev.mastercurve.v1";
  sec.title = "Master curve: " + dir.filename().string();
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::ShiftRow> shifts, results::read_shifts(dir));
  using results::ShiftRow;
  const std::vector<std::vector<double>> c = {
      column_of(shifts, &ShiftRow::temperature_C), column_of(shifts, &ShiftRow::log10_aT),
      column_of(shifts, &ShiftRow::log10_aT_stderr), column_of(shifts, &ShiftRow::log10_bT),
      column_of(shifts, &ShiftRow::log10_bT_stderr)};

  // d) eta_r(sigma) per temperature, raw and shifted, from master_curve.csv.
  if (file_exists(dir / results::kMasterCurveCsvFile)) {
    SHEARREV_ASSIGN_OR_RETURN(const results::MasterCurvePoints points,
                              results::read_master_curve_points(dir));
    const results::MasterCurveAxes axes = results::master_curve_axes(points);
    FigureEntry raw, shifted;
    raw.name = "flow_curves";
    raw.spec.title = "flow curves per temperature";
    raw.spec.x = {.label = axes.x.name + " (as measured)", .log = true};
    shifted.name = "master_curve";
    shifted.spec.title = "shifted master curve";
    shifted.spec.x = {.label = axes.x_reduced.name + " (shifted)", .log = true};
    Panel rp, sp;
    rp.y = {.label = axes.y.name, .log = true};
    sp.y = {.label = axes.y_reduced.name, .log = true};
    rp.legend_position = LegendPosition::kOutside;
    sp.legend_position = LegendPosition::kOutside;
    int color = 0;
    for (const auto& [key, rows] : group_by_temperature(axes.temperature_C)) {
      const std::string name = key + " °C";
      rp.series.push_back(Series{.name = name,
                                 .x = pick(axes.x.values, rows),
                                 .y = pick(axes.y.values, rows),
                                 .style = SeriesStyle::kLinePoints,
                                 .color = color});
      sp.series.push_back(Series{.name = name,
                                 .x = pick(axes.x_reduced.values, rows),
                                 .y = pick(axes.y_reduced.values, rows),
                                 .style = SeriesStyle::kPoints,
                                 .color = color});
      ++color;
    }
    raw.spec.panels.push_back(std::move(rp));
    shifted.spec.panels.push_back(std::move(sp));
    raw.caption = "The flow curves of every temperature state as measured (master_curve.csv).";
    shifted.caption = fmt::format(
        "The same points shifted onto the reference temperature {} °C (master_curve.csv).",
        format_number(summary.tref_C));
    sec.figures.push_back(std::move(raw));
    sec.figures.push_back(std::move(shifted));
  } else {
    sec.notes.emplace_back(
        "no master_curve.csv: the per-temperature and master-curve figures are "
        "skipped");
  }

  // e) shift factors against T with the WLF / Arrhenius fits.
  FigureEntry f;
  f.name = "shift_factors";
  f.spec.title = "shift factors against temperature";
  f.spec.x = {.label = "temperature T (°C)"};
  Panel p;
  p.y = {.label = "log10 shift factor (–)"};
  p.series.push_back(series_with_errors("log10 a_{T}", c[0], c[1], c[2], SeriesStyle::kPoints,
                                        ErrorStyle::kBars, 0));
  bool vertical = false;
  for (double v : c[3]) vertical = vertical || (std::isfinite(v) && v != 0.0);
  if (vertical) {
    p.series.push_back(series_with_errors("log10 b_{T}", c[0], c[3], c[4], SeriesStyle::kPoints,
                                          ErrorStyle::kBars, 1));
  }
  // The fitted laws exactly as `shearrev mastercurve` tabulated them in shift_law_curve.csv
  // (temperature_C,log10_aT_wlf,log10_aT_arrhenius; an empty cell where a law is undefined or
  // not fitted, drawn as a gap). Nothing is evaluated here.
  if (file_exists(dir / results::kShiftLawCsvFile)) {
    SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::ShiftLawRow> laws,
                              results::read_shift_laws(dir));
    using results::ShiftLawRow;
    const std::vector<std::vector<double>> l = {column_of(laws, &ShiftLawRow::temperature_C),
                                                column_of(laws, &ShiftLawRow::log10_aT_wlf),
                                                column_of(laws, &ShiftLawRow::log10_aT_arrhenius)};
    const std::vector<std::string> law_columns = results::csv_columns<ShiftLawRow>();
    const std::pair<const char*, int> names[] = {{"WLF fit", 2}, {"Arrhenius fit", 3}};
    for (std::size_t k = 0; k < 2; ++k) {
      const bool any =
          std::any_of(l[k + 1].begin(), l[k + 1].end(), [](double v) { return std::isfinite(v); });
      if (!any) {
        sec.notes.push_back(fmt::format(
            "{}: the {} column is empty (the law is not valid for these shifts): its line is not "
            "drawn",
            (dir / results::kShiftLawCsvFile).string(), law_columns[k + 1]));
        continue;
      }
      p.series.push_back(Series{.name = names[k].first,
                                .x = l[0],
                                .y = l[k + 1],
                                .style = SeriesStyle::kLine,
                                .color = names[k].second,
                                .dashed = true});
    }
  } else {
    sec.notes.emplace_back(
        "no shift_law_curve.csv (written by `shearrev mastercurve`): the WLF and Arrhenius "
        "lines are not drawn");
  }
  p.markers.push_back(Marker{.at = summary.tref_C, .label = "T_{ref}"});
  f.spec.panels.push_back(std::move(p));
  f.caption =
      "log10 a_{T} (and b_{T}) of every state (shifts.csv) with ± standard errors, and the "
      "fitted WLF and Arrhenius laws as tabulated in shift_law_curve.csv.";
  sec.figures.push_back(std::move(f));

  TableView t{.caption = "shifts.csv (± standard error)",
              .header = {"T (°C)", "log10 a_{T}", "log10 b_{T}"}};
  for (std::size_t i = 0; i < c[0].size(); ++i) {
    t.rows.push_back({format_number(c[0][i]), format_uncertain(c[1][i], c[2][i]),
                      format_uncertain(c[3][i], c[4][i])});
  }
  sec.tables.push_back(std::move(t));
  // A law that is not valid has its values written as null: shown as "–".
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const auto valid = [&](bool ok, double v) { return ok ? v : kNaN; };
  const flow::WlfFit& w = summary.wlf;
  const flow::ArrheniusShiftFit& a = summary.arrhenius;
  TableView fits{.caption = "Fits of the shift factors", .header = {"model", "parameters", "note"}};
  fits.rows.push_back(
      {"WLF",
       "C1 = " + format_uncertain(valid(w.valid, w.C1), valid(w.valid, w.C1_stderr)) + ", C2 = " +
           format_uncertain(valid(w.valid, w.C2_K), valid(w.valid, w.C2_K_stderr)) + " K",
       w.note});
  fits.rows.push_back(
      {"Arrhenius",
       "E_{a}/R = " +
           format_uncertain(valid(a.valid, a.Ea_over_R_K), valid(a.valid, a.Ea_over_R_K_stderr)) +
           " K",
       a.note});
  sec.tables.push_back(std::move(fits));
  common(sec, summary.warnings, summary.provenance);
  return sec;
}

Expected<Section> load_eta0(const fs::path& dir, const results::Eta0Summary& summary) {
  const std::string model(fit::eta0_model_name(summary.fit.model));
  SHEARREV_RETURN_IF_ERROR(require_file(dir, results::kEta0CsvFile, "shearrev eta0"));
  Section sec;
  sec.dir = dir;
  sec.kind = "shearrev.eta0.v1";
  sec.title = "Solvent viscosity η_{0}(T): " + dir.filename().string();
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::Eta0Row> t, results::read_eta0_table(dir));
  using results::Eta0Row;
  const std::vector<std::vector<double>> c = {column_of(t, &Eta0Row::temperature_C),
                                              column_of(t, &Eta0Row::eta0_Pa_s),
                                              column_of(t, &Eta0Row::eta0_Pa_s_stderr)};
  FigureEntry f;
  f.name = "eta0";
  f.spec.title = "solvent viscosity against temperature, model " + model;
  f.spec.x = {.label = "temperature T (°C)"};
  Panel p;
  p.y = {.label = "η_{0} (Pa s)", .log = true};
  p.series.push_back(
      series_with_errors("plateaus", c[0], c[1], c[2], SeriesStyle::kPoints, ErrorStyle::kBars, 0));
  // The fitted model exactly as `shearrev eta0` tabulated it (model_curve.csv:
  // temperature_C,eta0_model_Pa_s over the measured range); nothing is evaluated here.
  if (file_exists(dir / results::kModelCurveCsvFile)) {
    SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::Eta0ModelRow> mc,
                              results::read_eta0_model_curve(dir));
    p.series.push_back(Series{.name = model + " fit",
                              .x = column_of(mc, &results::Eta0ModelRow::temperature_C),
                              .y = column_of(mc, &results::Eta0ModelRow::eta0_model_Pa_s),
                              .style = SeriesStyle::kLine,
                              .color = 1,
                              .dashed = true});
  } else {
    sec.notes.emplace_back(
        "no model_curve.csv (written by `shearrev eta0`): the fitted model line is not drawn");
  }
  f.spec.panels.push_back(std::move(p));
  f.caption =
      "The plateau viscosity of every temperature state (eta0.csv) with ± standard "
      "errors, and the fitted model as tabulated in model_curve.csv.";
  sec.figures.push_back(std::move(f));
  TableView params{.caption = "Model " + model + " (± standard error)",
                   .header = {"parameter", "value", "unit", "fixed"}};
  for (const fit::FittedParameter& par : sorted_by_file_name(summary)) {
    params.rows.push_back({results::eta0_contract_name(summary.fit.model, par.name),
                           format_uncertain(par.value, stderr_or_nan(par)), par.unit,
                           par.fixed ? "yes" : "no"});
  }
  params.rows.push_back({"rms ln residual", format_number(summary.fit.rms_ln_residual), "", ""});
  sec.tables.push_back(std::move(params));
  TableView rows{.caption = "eta0.csv", .header = {"T (°C)", "η_{0} (Pa s)", "points"}};
  const std::vector<double> n_points = column_of(t, &Eta0Row::n_points);
  for (std::size_t i = 0; i < c[0].size(); ++i) {
    rows.rows.push_back(
        {format_number(c[0][i]), format_uncertain(c[1][i], c[2][i]), format_number(n_points[i])});
  }
  sec.tables.push_back(std::move(rows));
  common(sec, summary.warnings, summary.provenance);
  return sec;
}

Expected<Section> load_onset(const fs::path& dir, const results::OnsetSummary& summary) {
  SHEARREV_RETURN_IF_ERROR(require_file(dir, results::kOnsetCsvFile, "shearrev onset"));
  Section sec;
  sec.dir = dir;
  sec.kind = "shearrev.onset.v1";
  sec.title = "Onset stress and Wyart–Cates fit: " + dir.filename().string();
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::OnsetRow> t, results::read_onset_table(dir));
  using results::OnsetRow;
  const std::vector<std::vector<double>> c = {
      column_of(t, &OnsetRow::temperature_C), column_of(t, &OnsetRow::sigma_star_Pa),
      column_of(t, &OnsetRow::sigma_star_Pa_stderr), column_of(t, &OnsetRow::onset_stress_Pa),
      column_of(t, &OnsetRow::onset_stress_Pa_stderr)};
  // f) the WC fit over the data with sigma* marked, and the residuals (fit_curve.csv).
  if (file_exists(dir / results::kFitCurveCsvFile)) {
    SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::OnsetFitRow> fc,
                              results::read_onset_fit_curve(dir));
    using results::OnsetFitRow;
    const std::vector<std::vector<double>> m = {column_of(fc, &OnsetFitRow::stress_Pa),
                                                column_of(fc, &OnsetFitRow::eta_r),
                                                column_of(fc, &OnsetFitRow::eta_r_model)};
    const std::vector<double> r = column_of(fc, &OnsetFitRow::residual);
    const std::vector<double> err = column_of(fc, &OnsetFitRow::eta_r_stderr);
    // The smooth model line of model_curve.csv (temperature_C,stress_Pa,eta_r_model), per state.
    std::map<std::string, std::vector<std::size_t>> model_rows;
    std::vector<double> model_x, model_y;
    if (file_exists(dir / results::kModelCurveCsvFile)) {
      SHEARREV_ASSIGN_OR_RETURN(const std::vector<results::OnsetModelRow> mc,
                                results::read_onset_model_curve(dir));
      model_x = column_of(mc, &results::OnsetModelRow::stress_Pa);
      model_y = column_of(mc, &results::OnsetModelRow::eta_r_model);
      for (auto& [key, rows] :
           group_by_temperature(column_of(mc, &results::OnsetModelRow::temperature_C))) {
        model_rows[key] = rows;
      }
    }
    FigureEntry f;
    f.name = "wyart_cates";
    f.spec.title = "Wyart–Cates fit over the data";
    f.spec.x = {.label = "stress σ (Pa)", .log = true};
    f.spec.height_px = 700;
    Panel p, rp;
    p.y = {.label = "relative viscosity η_{r} (–)", .log = true};
    p.legend_position = LegendPosition::kOutside;
    rp.y = {.label = results::csv_columns<OnsetFitRow>().at(5)};  // the residual column
    rp.height_weight = 0.4;
    rp.legend = false;
    int color = 0;
    for (const auto& [key, rows] :
         group_by_temperature(column_of(fc, &OnsetFitRow::temperature_C))) {
      const std::string& name = key;
      const std::string label = name + " °C";
      p.series.push_back(series_with_errors(label + " data", pick(m[0], rows), pick(m[1], rows),
                                            pick(err, rows), SeriesStyle::kPoints,
                                            ErrorStyle::kBars, color));
      auto model = model_rows.find(key);
      if (model != model_rows.end()) {
        p.series.push_back(Series{.name = label + " Wyart–Cates fit",
                                  .x = pick(model_x, model->second),
                                  .y = pick(model_y, model->second),
                                  .style = SeriesStyle::kLine,
                                  .color = color,
                                  .dashed = true});
      } else {
        p.series.push_back(Series{.name = label + " Wyart–Cates fit",
                                  .x = pick(m[0], rows),
                                  .y = pick(m[2], rows),
                                  .style = SeriesStyle::kLine,
                                  .color = color,
                                  .dashed = true});
      }
      if (!r.empty()) {
        rp.series.push_back(Series{.name = name,
                                   .x = pick(m[0], rows),
                                   .y = pick(r, rows),
                                   .style = SeriesStyle::kPoints,
                                   .color = color});
      }
      ++color;
    }
    for (std::size_t i = 0; i < c[0].size(); ++i) {
      p.markers.push_back(Marker{.at = c[1][i], .label = "σ* " + format_number(c[0][i]) + " °C"});
    }
    rp.markers.push_back(Marker{.at = 0.0, .horizontal = true});
    f.spec.panels.push_back(std::move(p));
    if (!rp.series.empty()) f.spec.panels.push_back(std::move(rp));
    f.caption =
        "η_{r}(σ) with ± standard errors and the Wyart–Cates fit (fit_curve.csv, "
        "model_curve.csv), the fitted onset stress σ* marked per state (onset.csv), and "
        "the residuals ln η_{r} − ln η_{r,model} below.";
    sec.figures.push_back(std::move(f));
  } else {
    sec.notes.emplace_back("no fit_curve.csv: the Wyart–Cates figure is skipped");
  }
  TableView rows{.caption = "onset.csv (± standard error)",
                 .header = {"T (°C)", "σ* fit (Pa)", "onset stress from data (Pa)"}};
  for (std::size_t i = 0; i < c[0].size(); ++i) {
    rows.rows.push_back({format_number(c[0][i]), format_uncertain(c[1][i], c[2][i]),
                         format_uncertain(c[3][i], c[4][i])});
  }
  sec.tables.push_back(std::move(rows));
  if (!summary.states.empty()) {
    TableView p{.caption = "Wyart–Cates parameters per state",
                .header = {"state", "parameter", "value"}};
    for (const results::OnsetState& s : summary.states) {
      for (const fit::FittedParameter& par : sorted_by_name(s.wyart_cates.parameters)) {
        p.rows.push_back({s.label, par.name, format_uncertain(par.value, stderr_or_nan(par))});
      }
      for (const auto& w : s.wyart_cates.warnings) sec.warnings.push_back(s.label + ": " + w);
    }
    sec.tables.push_back(std::move(p));
  }
  std::vector<std::string> state_warnings = std::move(sec.warnings);
  common(sec, summary.warnings, summary.provenance);
  sec.warnings.insert(sec.warnings.end(), state_warnings.begin(), state_warnings.end());
  return sec;
}

}  // namespace shearrev::report::detail
