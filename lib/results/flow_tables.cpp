#include "results/flow_tables.hpp"

#include "results/csv_rows.hpp"

namespace shearrev::results {
namespace {

// The one column list of each file (names and order are the contract).
template <class R, class F>
void eta0_columns(R& r, F&& f) {
  f("temperature_C", r.temperature_C), f("eta0_Pa_s", r.eta0_Pa_s);
  f("eta0_Pa_s_stderr", r.eta0_Pa_s_stderr), f("n_points", r.n_points);
}
template <class R, class F>
void eta0_model_columns(R& r, F&& f) {
  f("temperature_C", r.temperature_C), f("eta0_model_Pa_s", r.eta0_model_Pa_s);
}
template <class R, class F>
void shift_columns(R& r, F&& f) {
  f("temperature_C", r.temperature_C), f("log10_aT", r.log10_aT);
  f("log10_aT_stderr", r.log10_aT_stderr), f("log10_bT", r.log10_bT);
  f("log10_bT_stderr", r.log10_bT_stderr);
}
template <class R, class F>
void free_master_columns(R& r, F&& f) {
  f("temperature_C", r.temperature_C), f("x", r.x), f("y", r.y), f("y2", r.y2);
  f("x_reduced", r.x_reduced), f("y_reduced", r.y_reduced), f("y2_reduced", r.y2_reduced);
}
template <class R, class F>
void physics_master_columns(R& r, F&& f) {
  f("temperature_C", r.temperature_C), f("stress_Pa", r.stress_Pa), f("eta_r", r.eta_r);
  f("eta_r_stderr", r.eta_r_stderr), f("stress_reduced_Pa", r.stress_reduced_Pa);
  f("eta_r_reduced", r.eta_r_reduced), f("flags", r.flags);
}
template <class R, class F>
void shift_law_columns(R& r, F&& f) {
  f("temperature_C", r.temperature_C), f("log10_aT_wlf", r.log10_aT_wlf);
  f("log10_aT_arrhenius", r.log10_aT_arrhenius);
}
template <class R, class F>
void onset_columns(R& r, F&& f) {
  f("temperature_C", r.temperature_C), f("sigma_star_Pa", r.sigma_star_Pa);
  f("sigma_star_Pa_stderr", r.sigma_star_Pa_stderr), f("onset_stress_Pa", r.onset_stress_Pa);
  f("onset_stress_Pa_stderr", r.onset_stress_Pa_stderr);
}
// Written only when the run matched a simulation.
template <class R, class F>
void onset_simulation_columns(R& r, F&& f) {
  f("sigma0_Pa", r.sigma0_Pa), f("sigma0_Pa_stderr", r.sigma0_Pa_stderr);
  f("critical_load_N", r.critical_load_N), f("critical_load_N_stderr", r.critical_load_N_stderr);
}
template <class R, class F>
void onset_fit_columns(R& r, F&& f) {
  f("temperature_C", r.temperature_C), f("stress_Pa", r.stress_Pa), f("eta_r", r.eta_r);
  f("eta_r_stderr", r.eta_r_stderr), f("eta_r_model", r.eta_r_model);
  f("residual", r.residual), f("flags", r.flags);
}
template <class R, class F>
void onset_model_columns(R& r, F&& f) {
  f("temperature_C", r.temperature_C), f("stress_Pa", r.stress_Pa);
  f("eta_r_model", r.eta_r_model);
}

// The list of each row type (lambdas, so that one name serves const and non-const rows).
#define SHEARREV_COLUMNS(list) [](auto& r, auto&& f) { list(r, f); }

template <class Row, class Columns>
std::string csv_text(const std::vector<Row>& rows, Columns columns) {
  std::string csv = detail::csv_header<Row>(columns);
  for (const Row& r : rows) detail::append_csv_row(csv, r, columns);
  return csv;
}

template <class Row, class Columns>
std::vector<std::string> names_of(Columns columns) {
  std::vector<std::string> out;
  Row probe{};
  columns(probe, [&out](std::string_view name, const auto&) { out.emplace_back(name); });
  return out;
}

}  // namespace

template <>
std::vector<std::string> csv_columns<Eta0Row>() {
  return names_of<Eta0Row>(SHEARREV_COLUMNS(eta0_columns));
}
template <>
std::vector<std::string> csv_columns<Eta0ModelRow>() {
  return names_of<Eta0ModelRow>(SHEARREV_COLUMNS(eta0_model_columns));
}
template <>
std::vector<std::string> csv_columns<ShiftRow>() {
  return names_of<ShiftRow>(SHEARREV_COLUMNS(shift_columns));
}
template <>
std::vector<std::string> csv_columns<FreeMasterCurveRow>() {
  return names_of<FreeMasterCurveRow>(SHEARREV_COLUMNS(free_master_columns));
}
template <>
std::vector<std::string> csv_columns<PhysicsMasterCurveRow>() {
  return names_of<PhysicsMasterCurveRow>(SHEARREV_COLUMNS(physics_master_columns));
}
template <>
std::vector<std::string> csv_columns<ShiftLawRow>() {
  return names_of<ShiftLawRow>(SHEARREV_COLUMNS(shift_law_columns));
}
template <>
std::vector<std::string> csv_columns<OnsetRow>() {
  std::vector<std::string> out = names_of<OnsetRow>(SHEARREV_COLUMNS(onset_columns));
  for (auto& n : names_of<OnsetRow>(SHEARREV_COLUMNS(onset_simulation_columns))) {
    out.push_back(std::move(n));
  }
  return out;
}
template <>
std::vector<std::string> csv_columns<OnsetFitRow>() {
  return names_of<OnsetFitRow>(SHEARREV_COLUMNS(onset_fit_columns));
}
template <>
std::vector<std::string> csv_columns<OnsetModelRow>() {
  return names_of<OnsetModelRow>(SHEARREV_COLUMNS(onset_model_columns));
}

std::string to_csv(const std::vector<Eta0Row>& rows) {
  return csv_text(rows, SHEARREV_COLUMNS(eta0_columns));
}
std::string to_csv(const std::vector<Eta0ModelRow>& rows) {
  return csv_text(rows, SHEARREV_COLUMNS(eta0_model_columns));
}
std::string to_csv(const std::vector<ShiftRow>& rows) {
  return csv_text(rows, SHEARREV_COLUMNS(shift_columns));
}
std::string to_csv(const std::vector<FreeMasterCurveRow>& rows) {
  return csv_text(rows, SHEARREV_COLUMNS(free_master_columns));
}
std::string to_csv(const std::vector<PhysicsMasterCurveRow>& rows) {
  return csv_text(rows, SHEARREV_COLUMNS(physics_master_columns));
}
std::string to_csv(const std::vector<ShiftLawRow>& rows) {
  return csv_text(rows, SHEARREV_COLUMNS(shift_law_columns));
}
std::string to_csv(const std::vector<OnsetRow>& rows, bool with_simulation) {
  const auto base = SHEARREV_COLUMNS(onset_columns);
  const auto sim = SHEARREV_COLUMNS(onset_simulation_columns);
  std::string csv = detail::csv_header<OnsetRow>(base);
  if (with_simulation) {
    csv.pop_back();  // the line end
    csv += "," + detail::csv_header<OnsetRow>(sim);
  }
  for (const OnsetRow& r : rows) {
    detail::append_csv_cells(csv, r, base);
    if (with_simulation) detail::append_csv_cells(csv, r, sim, /*first=*/false);
    csv += '\n';
  }
  return csv;
}
std::string to_csv(const std::vector<OnsetFitRow>& rows) {
  return csv_text(rows, SHEARREV_COLUMNS(onset_fit_columns));
}
std::string to_csv(const std::vector<OnsetModelRow>& rows) {
  return csv_text(rows, SHEARREV_COLUMNS(onset_model_columns));
}

Expected<std::vector<Eta0Row>> read_eta0_table(const std::filesystem::path& dir) {
  return detail::read_csv_file<Eta0Row>(dir / kEta0CsvFile, SHEARREV_COLUMNS(eta0_columns));
}
Expected<std::vector<Eta0ModelRow>> read_eta0_model_curve(const std::filesystem::path& dir) {
  return detail::read_csv_file<Eta0ModelRow>(dir / kModelCurveCsvFile,
                                             SHEARREV_COLUMNS(eta0_model_columns));
}
Expected<std::vector<ShiftRow>> read_shifts(const std::filesystem::path& dir) {
  return detail::read_csv_file<ShiftRow>(dir / kShiftsCsvFile, SHEARREV_COLUMNS(shift_columns));
}
Expected<MasterCurvePoints> read_master_curve_points(const std::filesystem::path& dir) {
  SHEARREV_ASSIGN_OR_RETURN(const Table table, read_table(dir / kMasterCurveCsvFile));
  MasterCurvePoints out;
  const std::vector<std::string> free = csv_columns<FreeMasterCurveRow>();
  out.physics = !table.has_column(free.at(1));  // the free layout's x
  if (out.physics) {
    SHEARREV_RETURN_IF_ERROR(
        detail::read_csv_rows(table, SHEARREV_COLUMNS(physics_master_columns), out.relative));
  } else {
    SHEARREV_RETURN_IF_ERROR(
        detail::read_csv_rows(table, SHEARREV_COLUMNS(free_master_columns), out.free));
  }
  return out;
}
Expected<std::vector<ShiftLawRow>> read_shift_laws(const std::filesystem::path& dir) {
  return detail::read_csv_file<ShiftLawRow>(dir / kShiftLawCsvFile,
                                            SHEARREV_COLUMNS(shift_law_columns));
}
Expected<std::vector<OnsetRow>> read_onset_table(const std::filesystem::path& dir) {
  SHEARREV_ASSIGN_OR_RETURN(const Table table, read_table(dir / kOnsetCsvFile));
  std::vector<OnsetRow> rows;
  SHEARREV_RETURN_IF_ERROR(detail::read_csv_rows(table, SHEARREV_COLUMNS(onset_columns), rows));
  const std::vector<std::string> sim =
      names_of<OnsetRow>(SHEARREV_COLUMNS(onset_simulation_columns));
  if (table.has_column(sim.front())) {
    std::vector<OnsetRow> with_sim;
    SHEARREV_RETURN_IF_ERROR(
        detail::read_csv_rows(table, SHEARREV_COLUMNS(onset_simulation_columns), with_sim));
    for (std::size_t r = 0; r < rows.size(); ++r) {
      rows[r].sigma0_Pa = with_sim[r].sigma0_Pa;
      rows[r].sigma0_Pa_stderr = with_sim[r].sigma0_Pa_stderr;
      rows[r].critical_load_N = with_sim[r].critical_load_N;
      rows[r].critical_load_N_stderr = with_sim[r].critical_load_N_stderr;
    }
  }
  return rows;
}
Expected<std::vector<OnsetFitRow>> read_onset_fit_curve(const std::filesystem::path& dir) {
  return detail::read_csv_file<OnsetFitRow>(dir / kFitCurveCsvFile,
                                            SHEARREV_COLUMNS(onset_fit_columns));
}
Expected<std::vector<OnsetModelRow>> read_onset_model_curve(const std::filesystem::path& dir) {
  return detail::read_csv_file<OnsetModelRow>(dir / kModelCurveCsvFile,
                                              SHEARREV_COLUMNS(onset_model_columns));
}

MasterCurveAxes master_curve_axes(const MasterCurvePoints& points) {
  MasterCurveAxes a;
  const auto fill = [&a](const std::vector<std::string>& names, const auto& rows) {
    a.x.name = names.at(1), a.y.name = names.at(2);
    a.x_reduced.name = names.at(4), a.y_reduced.name = names.at(5);
    for (const auto& r : rows) a.temperature_C.push_back(r.temperature_C);
    return names;
  };
  if (points.physics) {
    fill(csv_columns<PhysicsMasterCurveRow>(), points.relative);
    for (const auto& r : points.relative) {
      a.x.values.push_back(r.stress_Pa), a.y.values.push_back(r.eta_r);
      a.x_reduced.values.push_back(r.stress_reduced_Pa);
      a.y_reduced.values.push_back(r.eta_r_reduced);
    }
  } else {
    fill(csv_columns<FreeMasterCurveRow>(), points.free);
    for (const auto& r : points.free) {
      a.x.values.push_back(r.x), a.y.values.push_back(r.y);
      a.x_reduced.values.push_back(r.x_reduced), a.y_reduced.values.push_back(r.y_reduced);
    }
  }
  return a;
}

}  // namespace shearrev::results
