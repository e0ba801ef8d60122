#pragma once
/// The shear-reversal read-off of one raw DAQ file (docs/physics.md §3), shared by `shearrev
/// reversal` and `shearrev compare`: read the profile's channels, calibrate, resolve eta0, analyse,
/// and hold every output in memory so a command writes nothing until all its inputs succeeded.
///
/// Per input the outputs are DIR/<stem>/summary.json (schema shearrev.reversal.v1; its keys are
/// listed, written and read back in lib/results/reversal_run.hpp),
/// DIR/<stem>/eta_rev.csv (strain,rate_sign,eta_rev,eta_rev_stderr,count,n_reversals) and
/// DIR/<stem>/calibrated.h5 (channels time_s, stress_Pa, strain, and masked: 1 where the read-off
/// masked the sample, else 0); across inputs DIR/rates.csv (rates_csv below).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calibration/profile.hpp"
#include "calibration/solvent.hpp"
#include "core/dataset.hpp"
#include "core/status.hpp"
#include "io/readers.hpp"
#include "results/reversal_run.hpp"
#include "reversal/analysis.hpp"

namespace shearrev::app {

/// results::json_number / results::csv_cell, under the names the app files use.
nlohmann::json number(double v);
std::string cell(double v);

/// Checks, without creating anything, that `dir` could be created or written: the nearest
/// existing ancestor must be a writable directory. The real creation happens after all work.
Status precheck_output_directory(const std::filesystem::path& dir);

/// How eta0 [Pa s] is chosen (calibration::resolve_eta0): given, or from a temperature [degC]
/// through the profile's solvent model, else the file's temperature_C metadata.
struct Eta0Inputs {
  std::optional<double> eta0_Pa_s;
  std::optional<double> temperature_C;
};

/// Everything computed for one input, held until all inputs succeeded.
/// What calibrated.h5 holds: compact (the default: a uniform time base instead of a time
/// channel, float32 stress and strain where that loses nothing against their ADC resolution, a
/// uint8 mask), full (float64 and an explicit time channel, as before) or nothing.
enum class CalibratedOutput { kCompact, kFull, kNone };
/// "compact" / "full" / "none"; an error naming the value and the choices otherwise.
[[nodiscard]] Expected<CalibratedOutput> parse_calibrated_output(const std::string& name);

struct InputResult {
  std::filesystem::path path;
  std::string stem;
  results::ReversalRun run;            ///< the read-off and everything its files record
  nlohmann::json summary;              ///< DIR/<stem>/summary.json
  std::string curve_csv;               ///< DIR/<stem>/eta_rev.csv
  Dataset calibrated;                  ///< DIR/<stem>/calibrated.h5 (no block: not written)
  io::Hdf5WriteOptions calibrated_h5;  ///< how it is stored
};

/// Reads, calibrates and analyses one file; errors name the file and place.
[[nodiscard]] Expected<InputResult> analyse_input(
    const std::filesystem::path& path, const calibration::InstrumentProfile& profile,
    const Eta0Inputs& eta0, reversal::ReversalOptions options,
    CalibratedOutput calibrated = CalibratedOutput::kCompact);

/// Writes DIR/summary.json, DIR/eta_rev.csv and DIR/calibrated.h5 (each atomically).
[[nodiscard]] Status write_input_result(const InputResult& in, const std::filesystem::path& dir);

/// DIR/rates.csv: input,temperature_C,eta0_Pa_s,shear_rate_1_per_s,n_reversals,eta_inf,
/// eta_inf_stderr,eta_H,eta_H_stderr,eta_C,eta_C_stderr (one row per input and rate; eta
/// relative; a standard error is an empty cell when it cannot be given, e.g. one reversal).
[[nodiscard]] std::string rates_csv(const std::vector<InputResult>& results);

}  // namespace shearrev::app
