#pragma once
/// The result files of `shearrev reversal` (a contract: keys and columns keep their names):
///   DIR/<stem>/summary.json  schema shearrev.reversal.v1: inputs (path, sha256), eta0_Pa_s,
///       temperature_C, eta0_source, reversals[] (index, used, rate_group, time_s,
///       shear_rate_1_per_s, eta_H / eta_inf / eta_C with _stderr, _stderr_statistical and
///       _stderr_systematic, window_start_strain, stress_before_Pa, stress_offset_Pa,
///       fitted_rate_1_per_s, leg_strain, diagnostics{...}), summary (the same value keys, and
///       by_rate: one summary per rate present; its own values null when several rates are
///       present), warnings, drift_removed, diagnostics, calibration, provenance (version,
///       command, profile, profile_info, rate_normalisation, transducer_time_constant_s,
///       lag_correction_applied, stress_offset_model, options: every ReversalOptions field).
///   DIR/<stem>/eta_rev.csv   results/eta_rev_curve.hpp
///   DIR/rates.csv            one row per input and rate: results/rates_table.hpp
///   DIR/<stem>/calibrated.h5 (written by the caller through io: time_s, stress_Pa, strain,
///       masked)
/// Every number goes through results/format.hpp (null / empty when not finite).
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calibration/calibrated_trace.hpp"
#include "calibration/profile.hpp"
#include "calibration/solvent.hpp"
#include "core/status.hpp"
#include "reversal/analysis.hpp"

namespace shearrev::results {

inline constexpr const char* kReversalSchema = "shearrev.reversal.v1";

/// The channels of DIR/<stem>/calibrated.h5 (written by the app through io, read by the report).
inline constexpr const char* kCalibratedTimeChannel = "time_s";       ///< [s]
inline constexpr const char* kCalibratedStressChannel = "stress_Pa";  ///< [Pa]
inline constexpr const char* kCalibratedStrainChannel = "strain";     ///< [-]
inline constexpr const char* kCalibratedMaskedChannel = "masked";     ///< 1 = masked sample

/// What calibration did, as summary.json reports it (the trace's scalars, not its samples).
struct CalibrationRecord {
  std::string block;  ///< data block analysed
  bool direct = false;
  bool drift_removed = false;
  double drift_Pa_per_s = 0.0;          ///< [Pa/s]
  double torque_offset_V = 0.0;         ///< [V] (or [Pa], direct form)
  double strain_offset_V = 0.0;         ///< [V] (or strain, direct form)
  double stress_resolution_Pa = 0.0;    ///< [Pa]
  double torque_time_constant_s = 0.0;  ///< [s]
  bool torque_time_constant_given = true;
  double stress_per_volt_Pa = 0.0;  ///< [Pa/V]
  double strain_per_volt = 0.0;     ///< [1/V]
  bool has_baseline_before = false;
  bool has_baseline_after = false;

  [[nodiscard]] static CalibrationRecord of(const calibration::CalibratedTrace& trace,
                                            std::string block, bool direct);
};

/// The instrument profile, as provenance reports it.
struct ProfileRecord {
  std::string path;  ///< the profile file (empty for an embedded profile)
  std::string name;
  std::string valid_from;
  int version = 1;
  std::string derived_from;

  [[nodiscard]] static ProfileRecord of(const calibration::InstrumentProfile& profile);
};

/// One analysed input: everything summary.json and eta_rev.csv hold.
struct ReversalRun {
  std::string input_path;
  std::string input_sha256;
  calibration::Eta0Choice eta0;
  ProfileRecord profile;
  CalibrationRecord calibration;
  reversal::ReversalOptions options;
  reversal::ReversalResult result;
};

/// summary.json of one input.
[[nodiscard]] nlohmann::json reversal_summary_json(const ReversalRun& run);

/// provenance.options: every ReversalOptions field (ReversalOptions::visit), the leg options
/// nested under "legs", and "hydro_window_strain" = [min, max] as earlier files wrote it.
[[nodiscard]] nlohmann::json reversal_options_json(const reversal::ReversalOptions& options);
/// The inverse: options read back from provenance.options (fields missing from an older file
/// keep their defaults). Error naming the key when a value has the wrong type or name.
[[nodiscard]] Expected<reversal::ReversalOptions> reversal_options_from_json(
    const nlohmann::json& options);

/// The per-rate read-off of a summary.json, read back (typed; for compare and report).
struct ReversalSummaryFile {
  std::string path;
  double eta0_Pa_s = 0.0;
  std::optional<double> temperature_C;
  std::vector<std::string> inputs;
  std::vector<std::string> input_sha256;  ///< beside `inputs` ("" when the file has none)
  std::string eta0_source;
  /// The file's own summary (its values not a number when several rates are present).
  reversal::ReversalSummary summary;
  /// summary.by_rate, or the summary itself for a file from before by_rate existed.
  std::vector<reversal::ReversalSummary> by_rate;
  std::vector<reversal::ReversalRecord> reversals;  ///< reversals[], every key of the writer's
  std::vector<std::string> warnings;
  std::optional<nlohmann::json> options_json;             ///< provenance.options as written
  nlohmann::json provenance = nlohmann::json::object();   ///< as written, for display
  nlohmann::json calibration = nlohmann::json::object();  ///< as written, for display
};
/// Its provenance with "calibration" and "eta0_source" inside, for display.
[[nodiscard]] nlohmann::json reversal_provenance_json(const ReversalSummaryFile& f);
/// Reads DIR/<stem>/summary.json; errors name the file and the key.
[[nodiscard]] Expected<ReversalSummaryFile> read_reversal_summary(const std::string& path);
/// The same from the file's bytes (`path` names it in errors). Never throws, whatever the bytes.
[[nodiscard]] Expected<ReversalSummaryFile> parse_reversal_summary(std::string_view text,
                                                                   const std::string& path);

}  // namespace shearrev::results
