#pragma once
/// The CSV files of `shearrev eta0`, `mastercurve` and `onset` as typed rows (their layouts are
/// documented in results/eta0_fit.hpp, master_curve.hpp and onset_fit.hpp): one row struct per
/// file and one column list each (flow_tables.cpp) driving both the writer (`to_csv`, the
/// bytes the commands write) and the reader (`read_*`, for the report and lab scripts). A
/// number that is not finite is an empty cell and reads back as NaN. Readers' errors name the
/// file, the line and the column (a missing column: the columns there are).
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace shearrev::results {

namespace detail {
inline constexpr double kNoValue = std::numeric_limits<double>::quiet_NaN();
}  // namespace detail

/// eta0.csv: one row per temperature state.
struct Eta0Row {
  double temperature_C = detail::kNoValue;     ///< [degC]
  double eta0_Pa_s = detail::kNoValue;         ///< the plateau viscosity [Pa s]
  double eta0_Pa_s_stderr = detail::kNoValue;  ///< its standard error [Pa s]
  std::size_t n_points = 0;                    ///< usable points of the state
  bool operator==(const Eta0Row&) const = default;
};

/// eta0's model_curve.csv: the fitted eta0(T) on evenly spaced temperatures.
struct Eta0ModelRow {
  double temperature_C = detail::kNoValue;    ///< [degC]
  double eta0_model_Pa_s = detail::kNoValue;  ///< [Pa s]
  bool operator==(const Eta0ModelRow&) const = default;
};

/// shifts.csv: one row per state, in input order (stderr 0 at the reference).
struct ShiftRow {
  double temperature_C = detail::kNoValue;    ///< [degC]
  double log10_aT = detail::kNoValue;         ///< horizontal shift [decades]
  double log10_aT_stderr = detail::kNoValue;  ///< [decades]
  double log10_bT = detail::kNoValue;         ///< vertical shift [decades]
  double log10_bT_stderr = detail::kNoValue;  ///< [decades]
  bool operator==(const ShiftRow&) const = default;
};

/// master_curve.csv of the free mode: one row per point, units as in the input file (y2 and
/// y2_reduced empty without a y2). x_reduced = aT x, y_reduced = y / bT.
struct FreeMasterCurveRow {
  double temperature_C = detail::kNoValue;  ///< [degC]
  double x = detail::kNoValue;
  double y = detail::kNoValue;
  double y2 = detail::kNoValue;
  double x_reduced = detail::kNoValue;
  double y_reduced = detail::kNoValue;
  double y2_reduced = detail::kNoValue;
  bool operator==(const FreeMasterCurveRow&) const = default;
};

/// master_curve.csv of the physics mode: eta_r against stress, one row per point (the reduced
/// columns empty for flagged points).
struct PhysicsMasterCurveRow {
  double temperature_C = detail::kNoValue;      ///< [degC]
  double stress_Pa = detail::kNoValue;          ///< [Pa]
  double eta_r = detail::kNoValue;              ///< eta / eta0(T) [-]
  double eta_r_stderr = detail::kNoValue;       ///< with the eta0 part in quadrature [-]
  double stress_reduced_Pa = detail::kNoValue;  ///< aT stress [Pa]
  double eta_r_reduced = detail::kNoValue;      ///< eta_r / bT [-]
  std::uint32_t flags = 0;                      ///< flow::FlowPointFlag bits, 0 = used
  bool operator==(const PhysicsMasterCurveRow&) const = default;
};

/// master_curve.csv read back: the rows of its one layout.
struct MasterCurvePoints {
  bool physics = false;                         ///< which layout the file has
  std::vector<FreeMasterCurveRow> free;         ///< the free layout's rows (physics false)
  std::vector<PhysicsMasterCurveRow> relative;  ///< the physics layout's rows (physics true)
};

/// The measured and the shifted x and y of master_curve.csv whichever its layout, each with its
/// column name in the file (free: x, y, x_reduced, y_reduced; physics: stress_Pa, eta_r,
/// stress_reduced_Pa, eta_r_reduced), for drawing.
struct MasterCurveAxes {
  struct Column {
    std::string name;
    std::vector<double> values;
  };
  std::vector<double> temperature_C;  ///< [degC], per row
  Column x, y, x_reduced, y_reduced;
};
[[nodiscard]] MasterCurveAxes master_curve_axes(const MasterCurvePoints& points);

/// shift_law_curve.csv: the fitted laws on evenly spaced temperatures (empty where a law is
/// undefined or was not fitted).
struct ShiftLawRow {
  double temperature_C = detail::kNoValue;       ///< [degC]
  double log10_aT_wlf = detail::kNoValue;        ///< [decades]
  double log10_aT_arrhenius = detail::kNoValue;  ///< [decades]
  bool operator==(const ShiftLawRow&) const = default;
};

/// onset.csv: one row per state; the simulation columns only when the run matched a simulation.
struct OnsetRow {
  double temperature_C = detail::kNoValue;           ///< [degC]
  double sigma_star_Pa = detail::kNoValue;           ///< Wyart-Cates onset stress [Pa]
  double sigma_star_Pa_stderr = detail::kNoValue;    ///< [Pa]
  double onset_stress_Pa = detail::kNoValue;         ///< from the data [Pa]
  double onset_stress_Pa_stderr = detail::kNoValue;  ///< [Pa]
  double sigma0_Pa = detail::kNoValue;               ///< simulation stress scale [Pa]
  double sigma0_Pa_stderr = detail::kNoValue;        ///< [Pa]
  double critical_load_N = detail::kNoValue;         ///< F_CL [N]
  double critical_load_N_stderr = detail::kNoValue;  ///< [N]
  bool operator==(const OnsetRow&) const = default;
};

/// onset's fit_curve.csv: every point of every state with the model and the ln residual.
struct OnsetFitRow {
  double temperature_C = detail::kNoValue;  ///< [degC]
  double stress_Pa = detail::kNoValue;      ///< [Pa]
  double eta_r = detail::kNoValue;          ///< [-]
  double eta_r_stderr = detail::kNoValue;   ///< with the eta0 part in quadrature [-]
  double eta_r_model = detail::kNoValue;    ///< the Wyart-Cates model at stress_Pa [-]
  double residual = detail::kNoValue;       ///< ln eta_r - ln eta_r_model (empty if flagged)
  std::uint32_t flags = 0;                  ///< flow::FlowPointFlag bits, 0 = used
  bool operator==(const OnsetFitRow&) const = default;
};

/// onset's model_curve.csv: the model on log-spaced stresses over each state's usable range.
struct OnsetModelRow {
  double temperature_C = detail::kNoValue;  ///< [degC]
  double stress_Pa = detail::kNoValue;      ///< [Pa]
  double eta_r_model = detail::kNoValue;    ///< [-]
  bool operator==(const OnsetModelRow&) const = default;
};

/// The file names, once.
inline constexpr const char* kEta0CsvFile = "eta0.csv";
inline constexpr const char* kModelCurveCsvFile = "model_curve.csv";
inline constexpr const char* kShiftsCsvFile = "shifts.csv";
inline constexpr const char* kMasterCurveCsvFile = "master_curve.csv";
inline constexpr const char* kShiftLawCsvFile = "shift_law_curve.csv";
inline constexpr const char* kOnsetCsvFile = "onset.csv";
inline constexpr const char* kFitCurveCsvFile = "fit_curve.csv";

/// The column names of a row type's file, in order (for a figure's axis labels).
template <class Row>
[[nodiscard]] std::vector<std::string> csv_columns();

/// The files' text: the header, then one line per row.
[[nodiscard]] std::string to_csv(const std::vector<Eta0Row>& rows);
[[nodiscard]] std::string to_csv(const std::vector<Eta0ModelRow>& rows);
[[nodiscard]] std::string to_csv(const std::vector<ShiftRow>& rows);
[[nodiscard]] std::string to_csv(const std::vector<FreeMasterCurveRow>& rows);
[[nodiscard]] std::string to_csv(const std::vector<PhysicsMasterCurveRow>& rows);
[[nodiscard]] std::string to_csv(const std::vector<ShiftLawRow>& rows);
/// `with_simulation`: the four simulation columns too.
[[nodiscard]] std::string to_csv(const std::vector<OnsetRow>& rows, bool with_simulation);
[[nodiscard]] std::string to_csv(const std::vector<OnsetFitRow>& rows);
[[nodiscard]] std::string to_csv(const std::vector<OnsetModelRow>& rows);

/// DIR/eta0.csv of `shearrev eta0`.
[[nodiscard]] Expected<std::vector<Eta0Row>> read_eta0_table(const std::filesystem::path& dir);
/// DIR/model_curve.csv of `shearrev eta0`.
[[nodiscard]] Expected<std::vector<Eta0ModelRow>> read_eta0_model_curve(
    const std::filesystem::path& dir);
/// DIR/shifts.csv of `shearrev mastercurve`.
[[nodiscard]] Expected<std::vector<ShiftRow>> read_shifts(const std::filesystem::path& dir);
/// DIR/master_curve.csv of `shearrev mastercurve`, either layout (the free one when the file
/// has column x, else the physics one).
[[nodiscard]] Expected<MasterCurvePoints> read_master_curve_points(
    const std::filesystem::path& dir);
/// DIR/shift_law_curve.csv of `shearrev mastercurve`.
[[nodiscard]] Expected<std::vector<ShiftLawRow>> read_shift_laws(const std::filesystem::path& dir);
/// DIR/onset.csv of `shearrev onset` (the simulation fields NaN when the file has no such
/// columns).
[[nodiscard]] Expected<std::vector<OnsetRow>> read_onset_table(const std::filesystem::path& dir);
/// DIR/fit_curve.csv of `shearrev onset`.
[[nodiscard]] Expected<std::vector<OnsetFitRow>> read_onset_fit_curve(
    const std::filesystem::path& dir);
/// DIR/model_curve.csv of `shearrev onset`.
[[nodiscard]] Expected<std::vector<OnsetModelRow>> read_onset_model_curve(
    const std::filesystem::path& dir);

}  // namespace shearrev::results
