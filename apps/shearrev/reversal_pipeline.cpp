// The shear-reversal read-off of one raw DAQ file, shared by `shearrev reversal` and
// `shearrev compare` (which applies the same read-off to a simulation's virtual DAQ file).
#include "apps/shearrev/reversal_pipeline.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "calibration/calibrate.hpp"
#include "core/atomic_file.hpp"
#include "core/sha256.hpp"
#include "core/version.hpp"
#include "io/readers.hpp"
#include "results/format.hpp"
#include "results/reversal_run.hpp"

namespace shearrev::app {
namespace fs = std::filesystem;
using nlohmann::json;

nlohmann::json number(double v) { return results::json_number(v); }
std::string cell(double v) { return results::csv_cell(v); }

/// Checks, without creating anything, that `dir` could be created or written: the nearest
/// existing ancestor must be a writable directory. The real creation happens after all work.
Status precheck_output_directory(const fs::path& dir) {
  std::error_code ec;
  fs::path probe = dir.empty() ? fs::path(".") : dir;
  while (!fs::exists(probe, ec)) {
    if (!probe.has_parent_path() || probe.parent_path() == probe) {
      probe = ".";
      break;
    }
    probe = probe.parent_path();
  }
  if (!fs::is_directory(probe, ec)) {
    return make_error(ErrorCode::kIo,
                      "{}: cannot write output: '{}' exists and is not a "
                      "directory",
                      dir.string(), probe.string());
  }
  if (::access(probe.c_str(), W_OK | X_OK) != 0) {
    return make_error(ErrorCode::kIo, "{}: cannot write output: directory '{}' is not writable",
                      dir.string(), probe.string());
  }
  return Status::ok();
}

namespace {

/// The first block holding every channel the profile reads; else the error for the first block.
Expected<const Block*> choose_block(const Dataset& dataset,
                                    const std::vector<std::string>& channels,
                                    const std::string& file) {
  for (const Block& block : dataset.blocks) {
    bool all = true;
    for (const auto& name : channels) all = all && block.find_channel(name) != nullptr;
    if (all) return &block;
  }
  if (dataset.blocks.empty()) {
    return make_error(ErrorCode::kNotFound, "{}: the file holds no data block", file);
  }
  for (const auto& name : channels) {
    auto found = require_channel(dataset.blocks.front(), name, file);
    if (!found) return found.error();
  }
  return make_error(ErrorCode::kNotFound, "{}: no block holds all of the profile's channels", file);
}

Dataset calibrated_dataset(calibration::CalibratedTrace&& trace, const InputResult& in) {
  Dataset d;
  d.format = "hdf5";
  d.path = in.path.string();
  Block block;
  block.name = "calibrated";
  block.properties.set("source", in.path.string());
  block.properties.set("source_sha256", in.run.input_sha256);
  block.properties.set("eta0_Pa_s", fmt::format("{:.10g}", in.run.eta0.eta0_Pa_s));
  auto channel = [](std::string name, std::string unit, std::vector<double>&& samples) {
    return make_channel(std::move(name), std::move(samples), std::move(unit));
  };
  block.channels.push_back(channel("time_s", "s", std::move(trace.time_s)));
  block.channels.push_back(channel("stress_Pa", "Pa", std::move(trace.stress_Pa)));
  block.channels.push_back(channel("strain", "1", std::move(trace.strain)));
  block.channels[1].time_channel = "time_s";
  block.channels[2].time_channel = "time_s";
  // 1 where the read-off masked the sample (ReversalResult::sample_masked), for the report's
  // calibrated-trace figure.
  const std::vector<std::uint8_t>& flags = in.run.result.sample_masked;
  block.channels.push_back(channel("masked", "1", std::vector<double>(flags.begin(), flags.end())));
  block.channels.back().time_channel = "time_s";
  d.blocks.push_back(std::move(block));
  return d;
}

}  // namespace

Expected<InputResult> analyse_input(const fs::path& path,
                                    const calibration::InstrumentProfile& profile,
                                    const Eta0Inputs& cli, reversal::ReversalOptions options) {
  InputResult in;
  in.path = path;
  in.stem = path.stem().string();
  const std::string file = path.string();
  const std::vector<std::string> channels = calibration::required_channels(profile);
  SHEARREV_ASSIGN_OR_RETURN(Dataset dataset, io::read_any(path, ReadOptions{.channels = channels}));
  SHEARREV_ASSIGN_OR_RETURN(const Block* block, choose_block(dataset, channels, file));
  const std::string block_name = block->name;
  SHEARREV_ASSIGN_OR_RETURN(calibration::CalibratedTrace trace,
                            calibration::calibrate_block(*block, profile, file));
  Properties properties = dataset.properties;
  for (const auto& [key, value] : block->properties.entries()) properties.set(key, value);
  results::ReversalRun& run = in.run;
  SHEARREV_ASSIGN_OR_RETURN(run.eta0, calibration::resolve_eta0(cli.eta0_Pa_s, cli.temperature_C,
                                                                properties, profile.solvent, file));
  dataset = Dataset{};  // the raw samples are no longer needed
  options.eta0_Pa_s = run.eta0.eta0_Pa_s;
  auto result = reversal::analyze_reversals(trace, options);
  if (!result) return result.error().with_context(file);
  run.result = std::move(*result);
  run.input_path = file;
  SHEARREV_ASSIGN_OR_RETURN(run.input_sha256, sha256_file(path));
  run.profile = results::ProfileRecord::of(profile);
  run.calibration = results::CalibrationRecord::of(trace, block_name, profile.direct);
  run.options = options;
  in.summary = results::reversal_summary_json(run);
  in.curve_csv = results::reversal_curve_csv(run.result);
  in.calibrated = calibrated_dataset(std::move(trace), in);
  return in;
}

std::string rates_csv(const std::vector<InputResult>& inputs) {
  std::vector<const results::ReversalRun*> runs;
  runs.reserve(inputs.size());
  for (const auto& in : inputs) runs.push_back(&in.run);
  return results::rates_csv(runs);
}

Status write_input_result(const InputResult& in, const fs::path& dir) {
  SHEARREV_RETURN_IF_ERROR(ensure_writable_directory(dir));
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(dir / "summary.json", in.summary.dump(2) + "\n"));
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(dir / "eta_rev.csv", in.curve_csv));
  return io::write_hdf5(in.calibrated, dir / "calibrated.h5");
}

}  // namespace shearrev::app
