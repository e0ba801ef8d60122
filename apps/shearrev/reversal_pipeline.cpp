// The shear-reversal read-off of one raw DAQ file, shared by `shearrev reversal` and
// `shearrev compare` (which applies the same read-off to a simulation's virtual DAQ file).
#include "apps/shearrev/reversal_pipeline.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <future>
#include <optional>
#include <string>
#include <vector>

#include "calibration/calibrate.hpp"
#include "core/atomic_file.hpp"
#include "core/sha256.hpp"
#include "core/version.hpp"
#include "io/readers.hpp"
#include "results/eta_rev_curve.hpp"
#include "results/format.hpp"
#include "results/rates_table.hpp"
#include "results/reversal_run.hpp"

namespace shearrev::app {
namespace fs = std::filesystem;
using nlohmann::json;

nlohmann::json number(double v) { return results::json_number(v); }
std::string cell(double v) { return results::csv_cell(v); }

namespace {

/// The first block holding every channel the profile reads (its time column may be missing
/// where the channels carry a time base; calibration decides); else the error for the first.
Expected<Block*> choose_block(Dataset& dataset, const std::vector<std::string>& channels,
                              const std::string& time_column, const std::string& file) {
  for (Block& block : dataset.blocks) {
    bool all = true;
    for (const auto& name : channels) {
      all = all && (block.find_channel(name) != nullptr || name == time_column);
    }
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

// The calibrated trace as compact as its information allows (CalibratedOutput::kCompact):
//  - the time as a uniform time base (t0_s, dt_s on every channel) when every sample time lies
//    within 1e-3 dt of t0 + i dt (a DAQ clock; times printed with limited precision included),
//    else a float64 time channel;
//  - stress and strain as float32 when float32's spacing at their largest magnitude,
//    2^-24 max|x|, is below 1 % of their resolution (the smallest step seen: the ADC's), so the
//    rounding is lost in the quantisation; else float64 (a simulation's exact samples);
//  - masked as uint8.
// kFull writes every channel as float64 with an explicit time channel (the earlier layout).
Dataset calibrated_dataset(calibration::CalibratedTrace&& trace, const InputResult& in,
                           CalibratedOutput mode, io::Hdf5WriteOptions& h5) {
  Dataset d;
  d.format = "hdf5";
  d.path = in.path.string();
  Block block;
  block.name = "calibrated";
  block.properties.set("source", in.path.string());
  block.properties.set("source_sha256", in.run.input_sha256);
  block.properties.set("eta0_Pa_s", fmt::format("{:.10g}", in.run.eta0.eta0_Pa_s));
  const SampleTimes& t = trace.time_s;
  const std::size_t n = t.size();
  std::optional<TimeBase> uniform;
  if (mode == CalibratedOutput::kCompact && n > 1) {
    if (t.is_uniform()) {
      uniform = t.time_base();  // the file's own time base, exactly
    } else {
      const double dt = (t.back() - t.front()) / static_cast<double>(n - 1);
      bool regular = dt > 0.0;
      for (std::size_t i = 0; regular && i < n; ++i) {
        regular = std::abs(t[i] - (t.front() + static_cast<double>(i) * dt)) <= 1e-3 * dt;
      }
      if (regular) uniform = TimeBase{t.front(), dt};
    }
  }
  const auto compact_enough = [&](const std::vector<double>& x, double resolution) {
    if (mode != CalibratedOutput::kCompact || !(resolution > 0.0)) return false;
    double largest = 0.0;
    for (double v : x) largest = std::max(largest, std::abs(v));
    return std::ldexp(largest, -24) <= 0.01 * resolution;
  };
  h5 = io::Hdf5WriteOptions{};
  if (compact_enough(trace.stress_Pa, trace.stress_resolution_Pa)) {
    h5.float32_channels.emplace_back(results::kCalibratedStressChannel);
  }
  if (compact_enough(trace.strain, trace.strain_resolution))
    h5.float32_channels.emplace_back(results::kCalibratedStrainChannel);
  auto channel = [&](std::string name, std::string unit, std::vector<double>&& samples) {
    Channel c = make_channel(std::move(name), std::move(samples), std::move(unit));
    if (uniform) {
      c.time_base = *uniform;
    } else {
      c.time_channel = results::kCalibratedTimeChannel;
    }
    return c;
  };
  if (!uniform) {
    block.channels.push_back(make_channel(results::kCalibratedTimeChannel, t.to_vector(), "s"));
  }
  block.channels.push_back(
      channel(results::kCalibratedStressChannel, "Pa", std::move(trace.stress_Pa)));
  block.channels.push_back(
      channel(results::kCalibratedStrainChannel, "1", std::move(trace.strain)));
  // 1 where the read-off masked the sample (ReversalResult::sample_masked), for the report's
  // calibrated-trace figure. Compact: written as uint8 straight from the read-off's flags (a
  // float64 copy would be 8 bytes/sample of fresh memory, whose first-touch page faults cost
  // more on this VM kind, ~0.35-0.6 GB/s, than the read-off's pass over them): the channel is
  // declared without samples here and write_input_result hands the writer the flags of
  // `in.run.result`, which travel with this Dataset in the InputResult.
  const std::vector<std::uint8_t>& flags = in.run.result.sample_masked;
  if (mode == CalibratedOutput::kCompact) {
    Channel masked = channel(results::kCalibratedMaskedChannel, "1", {});
    masked.count = flags.size();
    h5.uint8_channels.emplace_back(results::kCalibratedMaskedChannel);
    block.channels.push_back(std::move(masked));
  } else {
    block.channels.push_back(channel(results::kCalibratedMaskedChannel, "1",
                                     std::vector<double>(flags.begin(), flags.end())));
  }
  d.blocks.push_back(std::move(block));
  return d;
}

}  // namespace

Expected<CalibratedOutput> parse_calibrated_output(const std::string& name) {
  if (name == "compact") return CalibratedOutput::kCompact;
  if (name == "full") return CalibratedOutput::kFull;
  if (name == "none") return CalibratedOutput::kNone;
  return make_error(ErrorCode::kInvalidArgument,
                    "--calibrated '{}'; expected 'compact' (float32 where lossless, uint8 mask), "
                    "'full' (float64 with a time channel) or 'none'",
                    name);
}

Expected<InputResult> analyse_input(const fs::path& path,
                                    const calibration::InstrumentProfile& profile,
                                    const Eta0Inputs& cli, reversal::ReversalOptions options,
                                    CalibratedOutput calibrated, unsigned threads) {
  InputResult in;
  in.path = path;
  in.stem = path.stem().string();
  const std::string file = path.string();
  const std::vector<std::string> channels = calibration::required_channels(profile);
  // The input's SHA-256 (provenance) on a second thread while the file is read and analysed:
  // it reads the whole file again (from the page cache) and would otherwise add ~0.1 s per
  // 240 MB to a single-threaded read-off.
  std::future<Expected<std::string>> input_hash =
      std::async(std::launch::async, [path] { return sha256_file(path); });
  SHEARREV_ASSIGN_OR_RETURN(
      Dataset dataset, io::read_any(path, ReadOptions{.channels = channels, .threads = threads}));
  SHEARREV_ASSIGN_OR_RETURN(Block * block,
                            choose_block(dataset, channels, profile.time_column, file));
  const std::string block_name = block->name;
  // Calibrated in the raw channels' own storage: the trace is not held twice.
  SHEARREV_ASSIGN_OR_RETURN(calibration::CalibratedTrace trace,
                            calibration::calibrate_block_consuming(
                                *block, profile, file, calibration::CalibrationOptions{}));
  Properties properties = dataset.properties;
  for (const auto& [key, value] : block->properties.entries()) properties.set(key, value);
  results::ReversalRun& run = in.run;
  SHEARREV_ASSIGN_OR_RETURN(run.eta0, calibration::resolve_eta0(cli.eta0_Pa_s, cli.temperature_C,
                                                                properties, profile.solvent, file));
  dataset = Dataset{};  // the raw samples are no longer needed
  options.eta0_Pa_s = run.eta0.eta0_Pa_s;
  options.threads = threads;
  auto result = reversal::analyze_reversals(trace, options);
  if (!result) return result.error().with_context(file);
  run.result = std::move(*result);
  run.input_path = file;
  SHEARREV_ASSIGN_OR_RETURN(run.input_sha256, input_hash.get());
  run.profile = results::ProfileRecord::of(profile);
  run.calibration = results::CalibrationRecord::of(trace, block_name, profile.direct);
  run.options = options;
  in.summary = results::reversal_summary_json(run);
  in.curve_csv = results::reversal_curve_csv(run.result);
  if (calibrated != CalibratedOutput::kNone) {
    in.calibrated = calibrated_dataset(std::move(trace), in, calibrated, in.calibrated_h5);
  }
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
  if (in.calibrated.blocks.empty()) return Status::ok();  // CalibratedOutput::kNone
  io::Hdf5WriteOptions h5 = in.calibrated_h5;
  for (const Channel& c : in.calibrated.blocks.front().channels) {
    if (c.name == results::kCalibratedMaskedChannel && c.samples.empty() &&
        c.count > 0) {  // compact: from the flags
      h5.uint8_samples.emplace_back(c.name, in.run.result.sample_masked);
    }
  }
  return io::write_hdf5(in.calibrated, dir / "calibrated.h5", h5);
}

}  // namespace shearrev::app
