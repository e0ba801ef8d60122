// Report sections of the flow results: `shearrev mastercurve`, `shearrev eta0` and
// `shearrev onset` directories. Only their files are read, nothing is computed: summary.json
// through lib/results (eta0_fit, master_curve, onset_fit), and master_curve.csv
// and shift_law_curve.csv (mastercurve), model_curve.csv (eta0), fit_curve.csv and
// model_curve.csv (onset) when present; a figure or line whose optional file is absent is
// left out with a note naming the file.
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
#include "results/master_curve.hpp"
#include "results/onset_fit.hpp"
#include "results/table.hpp"

namespace shearrev::report::detail {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

bool file_exists(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// Groups the rows of `table` by the text of `group_column` (in order of first appearance).
std::vector<std::pair<std::string, std::vector<std::size_t>>> group_rows(
    const Table& table, const std::string& group_column) {
  std::vector<std::pair<std::string, std::vector<std::size_t>>> groups;
  const auto k = table.column_index(group_column);
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    const std::string key = k ? table.rows[r][*k] : std::string();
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

std::string first_present(const Table& t, const std::vector<std::string>& names) {
  for (const auto& n : names) {
    if (t.has_column(n)) return n;
  }
  return "";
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
  SHEARREV_RETURN_IF_ERROR(require_file(dir, "shifts.csv", "shearrev mastercurve"));
  Section sec;
  sec.dir = dir;
  sec.kind = "shearrev.mastercurve.v1";
  sec.title = "Master curve: " + dir.filename().string();
  SHEARREV_ASSIGN_OR_RETURN(Table shifts, read_table(dir / "shifts.csv"));
  SHEARREV_ASSIGN_OR_RETURN(auto c, columns(shifts, {"temperature_C", "log10_aT", "log10_aT_stderr",
                                                     "log10_bT", "log10_bT_stderr"}));

  // d) eta_r(sigma) per temperature, raw and shifted, from master_curve.csv.
  if (file_exists(dir / "master_curve.csv")) {
    SHEARREV_ASSIGN_OR_RETURN(Table mc, read_table(dir / "master_curve.csv"));
    const std::string x = first_present(mc, {"x", "stress_Pa", "shear_rate_1_per_s"});
    const std::string y = first_present(mc, {"y", "eta_r", "viscosity_Pa_s"});
    const std::string xr = first_present(mc, {"x_reduced", "stress_reduced_Pa"});
    const std::string yr = first_present(mc, {"y_reduced", "eta_r_reduced"});
    if (x.empty() || y.empty() || xr.empty() || yr.empty()) {
      sec.notes.push_back(fmt::format(
          "{}: columns not recognised (expected x, y, x_reduced, y_reduced): master-curve figure "
          "skipped",
          (dir / "master_curve.csv").string()));
    } else {
      SHEARREV_ASSIGN_OR_RETURN(auto m, columns(mc, {x, y, xr, yr}));
      const std::string group = first_present(mc, {"temperature_C", "state", "label"});
      FigureEntry raw, shifted;
      raw.name = "flow_curves";
      raw.spec.title = "flow curves per temperature";
      raw.spec.x = {.label = x + " (as measured)", .log = true};
      shifted.name = "master_curve";
      shifted.spec.title = "shifted master curve";
      shifted.spec.x = {.label = xr + " (shifted)", .log = true};
      Panel rp, sp;
      rp.y = {.label = y, .log = true};
      sp.y = {.label = yr, .log = true};
      rp.legend_position = LegendPosition::kOutside;
      sp.legend_position = LegendPosition::kOutside;
      int color = 0;
      for (const auto& [key, rows] : group_rows(mc, group)) {
        const std::string name =
            group.empty() ? std::string("data") : (group == "temperature_C" ? key + " °C" : key);
        rp.series.push_back(Series{.name = name,
                                   .x = pick(m[0], rows),
                                   .y = pick(m[1], rows),
                                   .style = SeriesStyle::kLinePoints,
                                   .color = color});
        sp.series.push_back(Series{.name = name,
                                   .x = pick(m[2], rows),
                                   .y = pick(m[3], rows),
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
    }
  } else {
    sec.notes.push_back(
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
  if (file_exists(dir / "shift_law_curve.csv")) {
    SHEARREV_ASSIGN_OR_RETURN(Table laws, read_table(dir / "shift_law_curve.csv"));
    SHEARREV_ASSIGN_OR_RETURN(
        auto l, columns(laws, {"temperature_C", "log10_aT_wlf", "log10_aT_arrhenius"}));
    const std::pair<const char*, int> names[] = {{"WLF fit", 2}, {"Arrhenius fit", 3}};
    for (std::size_t k = 0; k < 2; ++k) {
      const bool any =
          std::any_of(l[k + 1].begin(), l[k + 1].end(), [](double v) { return std::isfinite(v); });
      if (!any) {
        sec.notes.push_back(fmt::format(
            "{}: the {} column is empty (the law is not valid for these shifts): its line is not "
            "drawn",
            (dir / "shift_law_curve.csv").string(),
            k == 0 ? "log10_aT_wlf" : "log10_aT_arrhenius"));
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
    sec.notes.push_back(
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
  SHEARREV_RETURN_IF_ERROR(require_file(dir, "eta0.csv", "shearrev eta0"));
  Section sec;
  sec.dir = dir;
  sec.kind = "shearrev.eta0.v1";
  sec.title = "Solvent viscosity η_{0}(T): " + dir.filename().string();
  SHEARREV_ASSIGN_OR_RETURN(Table t, read_table(dir / "eta0.csv"));
  SHEARREV_ASSIGN_OR_RETURN(auto c, columns(t, {"temperature_C", "eta0_Pa_s", "eta0_Pa_s_stderr"}));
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
  if (file_exists(dir / "model_curve.csv")) {
    SHEARREV_ASSIGN_OR_RETURN(Table mc, read_table(dir / "model_curve.csv"));
    SHEARREV_ASSIGN_OR_RETURN(auto m, columns(mc, {"temperature_C", "eta0_model_Pa_s"}));
    p.series.push_back(Series{.name = model + " fit",
                              .x = m[0],
                              .y = m[1],
                              .style = SeriesStyle::kLine,
                              .color = 1,
                              .dashed = true});
  } else {
    sec.notes.push_back(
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
  SHEARREV_ASSIGN_OR_RETURN(std::vector<double> n_points, t.numbers("n_points"));
  for (std::size_t i = 0; i < c[0].size(); ++i) {
    rows.rows.push_back(
        {format_number(c[0][i]), format_uncertain(c[1][i], c[2][i]), format_number(n_points[i])});
  }
  sec.tables.push_back(std::move(rows));
  common(sec, summary.warnings, summary.provenance);
  return sec;
}

Expected<Section> load_onset(const fs::path& dir, const results::OnsetSummary& summary) {
  SHEARREV_RETURN_IF_ERROR(require_file(dir, "onset.csv", "shearrev onset"));
  Section sec;
  sec.dir = dir;
  sec.kind = "shearrev.onset.v1";
  sec.title = "Onset stress and Wyart–Cates fit: " + dir.filename().string();
  SHEARREV_ASSIGN_OR_RETURN(Table t, read_table(dir / "onset.csv"));
  SHEARREV_ASSIGN_OR_RETURN(auto c,
                            columns(t, {"temperature_C", "sigma_star_Pa", "sigma_star_Pa_stderr",
                                        "onset_stress_Pa", "onset_stress_Pa_stderr"}));
  // f) the WC fit over the data with sigma* marked, and the residuals (fit_curve.csv).
  if (file_exists(dir / "fit_curve.csv")) {
    SHEARREV_ASSIGN_OR_RETURN(Table fc, read_table(dir / "fit_curve.csv"));
    const std::string x = first_present(fc, {"stress_Pa", "sigma_Pa"});
    const std::string y = first_present(fc, {"eta_r", "eta_r_data"});
    const std::string yfit = first_present(fc, {"eta_r_fit", "eta_r_model"});
    const std::string res = first_present(fc, {"residual", "ln_residual", "residual_ln"});
    if (x.empty() || y.empty() || yfit.empty()) {
      sec.notes.push_back(
          fmt::format("{}: columns not recognised (expected stress_Pa, eta_r, "
                      "eta_r_fit): the Wyart–Cates figure is skipped",
                      (dir / "fit_curve.csv").string()));
    } else {
      SHEARREV_ASSIGN_OR_RETURN(auto m, columns(fc, {x, y, yfit}));
      std::vector<double> r;
      if (!res.empty()) {
        SHEARREV_ASSIGN_OR_RETURN(r, fc.numbers(res));
      }
      const std::string group = first_present(fc, {"temperature_C", "state", "label"});
      std::vector<double> err(m[0].size(), std::numeric_limits<double>::quiet_NaN());
      if (fc.has_column("eta_r_stderr")) {
        SHEARREV_ASSIGN_OR_RETURN(err, fc.numbers("eta_r_stderr"));
      }
      // The smooth model line of model_curve.csv (temperature_C,stress_Pa,eta_r_model), per state.
      std::map<std::string, std::vector<std::size_t>> model_rows;
      std::vector<double> model_x, model_y;
      if (file_exists(dir / "model_curve.csv")) {
        SHEARREV_ASSIGN_OR_RETURN(Table mc, read_table(dir / "model_curve.csv"));
        SHEARREV_ASSIGN_OR_RETURN(auto mcols, columns(mc, {"stress_Pa", "eta_r_model"}));
        model_x = std::move(mcols[0]);
        model_y = std::move(mcols[1]);
        for (auto& [key, rows] : group_rows(mc, group)) model_rows[key] = rows;
      }
      FigureEntry f;
      f.name = "wyart_cates";
      f.spec.title = "Wyart–Cates fit over the data";
      f.spec.x = {.label = "stress σ (Pa)", .log = true};
      f.spec.height_px = 700;
      Panel p, rp;
      p.y = {.label = "relative viscosity η_{r} (–)", .log = true};
      p.legend_position = LegendPosition::kOutside;
      rp.y = {.label = res.empty() ? std::string("residual") : res};
      rp.height_weight = 0.4;
      rp.legend = false;
      int color = 0;
      for (const auto& [key, rows] : group_rows(fc, group)) {
        const std::string name = group.empty() ? std::string("data") : key;
        const std::string label = group == "temperature_C" ? name + " °C" : name;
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
    }
  } else {
    sec.notes.push_back("no fit_curve.csv: the Wyart–Cates figure is skipped");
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
