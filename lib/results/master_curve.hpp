#pragma once
/// The outputs of `shearrev mastercurve` (a contract: the report and lab scripts read them; keys
/// and columns keep their names), written and read back here only:
///   DIR/shifts.csv        temperature_C,log10_aT,log10_aT_stderr,log10_bT,log10_bT_stderr: one
///                         row per state in input order; stderr 0 at the reference
///   DIR/master_curve.csv  the data, shifted; one row per point:
///                           free:    temperature_C,x,y,y2,x_reduced,y_reduced,y2_reduced
///                                    (y2 columns empty without a y2; units as in the file)
///                           physics: temperature_C,stress_Pa,eta_r,eta_r_stderr,
///                                    stress_reduced_Pa,eta_r_reduced,flags (FlowPointFlag bits,
///                                    0 = used; reduced columns empty for flagged points)
///   DIR/shift_law_curve.csv temperature_C,log10_aT_wlf,log10_aT_arrhenius: the fitted laws on
///                         101 evenly spaced temperatures over the measured range (empty cell
///                         where a law is undefined or was not fitted)
///   DIR/summary.json      schema shearrev.mastercurve.v1: mode, tref_C, convention, channels,
///                         wlf {C1, C1_stderr, C2_K, C2_K_stderr, T_ref_C, rms_residual, note},
///                         arrhenius {Ea_over_R_K, Ea_over_R_K_stderr, T_ref_C, rms_residual,
///                         note} (fit values null when the law is not valid), collapse {metric,
///                         before[], after[], physics}, reference {anchor_state, method},
///                         states[] {label, temperature_C, log10_aT, log10_aT_stderr, log10_bT,
///                         log10_bT_stderr, n_points, left_out, eta0_uncertainty}, fit
///                         {reduced_chi2, iterations, converged, log10_noise} or null,
///                         warnings, provenance
/// Convention (Ferry): x_reduced = aT x, y_reduced = y / bT, log10, aT = bT = 1 at T_ref.
/// Numbers that are not finite are written as null and read back as NaN.
#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "flow/collapse.hpp"
#include "flow/flow_curve.hpp"
#include "flow/master_curve.hpp"
#include "results/flow_fields.hpp"

namespace shearrev::results {

inline constexpr const char* kMasterCurveSchema = "shearrev.mastercurve.v1";

/// states[].eta0_uncertainty of the physics-driven curve: the eta0(T) the state was divided by.
struct StateEta0 {
  double eta0_Pa_s = 0.0;        ///< [Pa s]
  double relative_stderr = 0.0;  ///< delta eta0 / eta0 [-]
  std::string method;            ///< where the stderr came from ("none" when unknown)
};

struct MasterCurveState {
  flow::StateShift shift;
  std::vector<LeftOutPoints> left_out;  ///< points left out of the log-log fit
  std::optional<StateEta0> eta0;        ///< physics mode only (else null)
};

/// summary.json "fit": the joint shift fit.
struct ShiftFitStats {
  double reduced_chi2 = 0.0;
  int iterations = 0;
  bool converged = false;
  double log10_noise = 0.0;  ///< the dy used where points had none [decades]
};

/// Everything summary.json holds.
struct MasterCurveSummary {
  bool physics = false;  ///< "mode": "physics" (eta_r against stress) or "free"
  double tref_C = 0.0;   ///< [degC]
  std::string x, y, y2;  ///< "channels" of the free mode ("" y2 = null)
  flow::WlfFit wlf;      ///< T_ref_C is written as the file's
  flow::ArrheniusShiftFit arrhenius;
  std::vector<flow::CollapseQuality> quality_before;     ///< per y channel, unshifted
  std::vector<flow::CollapseQuality> quality_after;      ///< per y channel, shifted
  std::optional<flow::CollapseQuality> physics_quality;  ///< the unshifted eta_r(sigma)
  double physics_log10_noise = 0.0;
  std::optional<std::size_t> anchor_state;  ///< null when no shifts were fitted
  std::string reference_method = "no shifts fitted";
  std::vector<MasterCurveState> states;
  std::optional<ShiftFitStats> fit;  ///< null when no shifts were fitted
  std::vector<std::string> warnings;
  std::optional<FlowProvenance> provenance;  ///< absent in Python's to_dict()

  /// The fit's part of a summary: the shifts, laws, collapse, reference (the method said in
  /// words for `tref_C`) and warnings of `r`.
  [[nodiscard]] static MasterCurveSummary of(const flow::MasterCurveResult& r, double tref_C);
};

/// What the CSV files are made of besides the summary.
struct MasterCurveRun {
  MasterCurveSummary summary;
  std::vector<flow::ShiftState> states;  ///< the shifted data, one per state (both modes)
  /// Physics mode: each state's eta_r(sigma) with its flags (every point, flagged ones too).
  std::vector<flow::RelativeViscosityCurve> relative;
};

[[nodiscard]] nlohmann::json master_curve_summary_json(const MasterCurveSummary& s);
[[nodiscard]] std::string shifts_csv(const MasterCurveSummary& s);
/// master_curve.csv: the free or the physics layout, after `run.summary.physics`.
[[nodiscard]] std::string master_curve_csv(const MasterCurveRun& run);
[[nodiscard]] std::string shift_law_csv(const MasterCurveRun& run);
/// The four files into `dir` (created when missing), each atomically.
[[nodiscard]] Status write_master_curve(const std::filesystem::path& dir,
                                        const MasterCurveRun& run);

/// The summary from its JSON; `file` names it in errors (a missing key keeps its default, a
/// key of the wrong type is a one-line error naming the file and the key).
[[nodiscard]] Expected<MasterCurveSummary> parse_master_curve_summary(const nlohmann::json& j,
                                                                      const std::string& file);
/// DIR/summary.json (schema shearrev.mastercurve.v1).
[[nodiscard]] Expected<MasterCurveSummary> read_master_curve(const std::filesystem::path& dir);

}  // namespace shearrev::results
