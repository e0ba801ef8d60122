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

namespace shearrev::app {
namespace fs = std::filesystem;
using nlohmann::json;

/// A number for JSON, or null when it is not finite (JSON has no NaN).
nlohmann::json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
/// A number for CSV ("" when not finite), in shortest round-trip-ish form.
std::string cell(double v) { return std::isfinite(v) ? fmt::format("{:.10g}", v) : std::string(); }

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

json options_json(const reversal::ReversalOptions& o) {
  json j;
  j["eta0_Pa_s"] = o.eta0_Pa_s;
  j["nominal_rate_1_per_s"] =
      o.nominal_rate_1_per_s ? json(*o.nominal_rate_1_per_s) : json(nullptr);
  j["hydro_window_strain"] = {o.hydro_window_min_strain, o.hydro_window_max_strain};
  j["steady_fraction"] = o.steady_fraction;
  j["rate_normalisation"] = reversal::rate_normalisation_name(o.rate_normalisation);
  j["rate_mask_fraction"] = o.rate_mask_fraction;
  j["measured_rate_mask_fraction"] = o.measured_rate_mask_fraction;
  j["max_rate_relative_error"] = o.max_rate_relative_error;
  j["lag_correction"] = o.lag_correction;
  j["corrected_lag_mask_time_constants"] = o.corrected_lag_mask_time_constants;
  j["lag_mask_time_constants"] = o.lag_mask_time_constants;
  j["remove_stress_offset"] = o.remove_stress_offset;
  j["rate_group_tolerance"] = o.rate_group_tolerance;
  j["short_leg_fraction"] = o.short_leg_fraction;
  j["window_start_warn_strain"] = o.window_start_warn_strain;
  j["min_leg_strain"] = o.min_leg_strain;
  j["grid_min_strain"] = o.grid_min_strain;
  j["grid_points_per_decade"] = o.grid_points_per_decade;
  j["min_blocks"] = o.min_blocks;
  j["rate_window_s"] = o.rate_window_s;
  j["rate_noise_target"] = o.rate_noise_target;
  j["max_rate_window_s"] = o.max_rate_window_s;
  j["rate_mismatch_warn_fraction"] = o.rate_mismatch_warn_fraction;
  j["steady_drift_warn_fraction"] = o.steady_drift_warn_fraction;
  j["resolution_warn_fraction"] = o.resolution_warn_fraction;
  j["legs"] = {{"hysteresis_fraction", o.legs.hysteresis_fraction},
               {"hysteresis_noise_multiple", o.legs.hysteresis_noise_multiple},
               {"fit_near_fraction", o.legs.fit_near_fraction},
               {"fit_far_fraction", o.legs.fit_far_fraction},
               {"min_fit_samples", o.legs.min_fit_samples}};
  return j;
}

/// The keys of one summary (the file's, or one rate's in summary.by_rate).
json summary_fields(const reversal::ReversalSummary& s) {
  return {{"shear_rate_1_per_s", number(s.shear_rate_1_per_s)},
          {"n_reversals", s.n_reversals},
          {"eta_H", number(s.eta_H)},
          {"eta_H_stderr", number(s.eta_H_stderr)},
          {"eta_H_stderr_statistical", number(s.eta_H_stderr_statistical)},
          {"eta_H_stderr_systematic", number(s.eta_H_stderr_systematic)},
          {"eta_inf", number(s.eta_inf)},
          {"eta_inf_stderr", number(s.eta_inf_stderr)},
          {"eta_inf_stderr_statistical", number(s.eta_inf_stderr_statistical)},
          {"eta_inf_stderr_systematic", number(s.eta_inf_stderr_systematic)},
          {"eta_C", number(s.eta_C)},
          {"eta_C_stderr", number(s.eta_C_stderr)},
          {"eta_C_stderr_statistical", number(s.eta_C_stderr_statistical)},
          {"eta_C_stderr_systematic", number(s.eta_C_stderr_systematic)}};
}

json summary_json(const InputResult& in, const calibration::InstrumentProfile& profile,
                  const calibration::CalibratedTrace& trace, const reversal::ReversalOptions& o) {
  const reversal::ReversalResult& r = in.result;
  json j;
  j["schema"] = "shearrev.reversal.v1";
  j["inputs"] = json::array({{{"path", in.path.string()}, {"sha256", in.sha256}}});
  j["eta0_Pa_s"] = in.eta0.eta0_Pa_s;
  j["temperature_C"] = in.eta0.temperature_C ? number(*in.eta0.temperature_C) : json(nullptr);
  j["eta0_source"] = in.eta0.source;
  json reversals = json::array();
  for (const auto& rec : r.reversals) {
    const auto& d = rec.diagnostics;
    reversals.push_back({
        {"index", rec.index},
        {"used", rec.used},
        {"rate_group", rec.rate_group},
        {"time_s", number(rec.time_s)},
        {"shear_rate_1_per_s", number(rec.shear_rate_1_per_s)},
        {"eta_H", number(rec.eta_H)},
        {"eta_H_stderr", number(rec.eta_H_stderr)},
        {"eta_H_stderr_statistical", number(rec.eta_H_stderr_statistical)},
        {"eta_H_stderr_systematic", number(rec.eta_H_stderr_systematic)},
        {"eta_inf", number(rec.eta_inf)},
        {"eta_inf_stderr", number(rec.eta_inf_stderr)},
        {"eta_inf_stderr_statistical", number(rec.eta_inf_stderr_statistical)},
        {"eta_inf_stderr_systematic", number(rec.eta_inf_stderr_systematic)},
        {"eta_C", number(rec.eta_C)},
        {"eta_C_stderr", number(rec.eta_C_stderr)},
        {"eta_C_stderr_statistical", number(rec.eta_C_stderr_statistical)},
        {"eta_C_stderr_systematic", number(rec.eta_C_stderr_systematic)},
        {"window_start_strain", number(rec.window_start_strain)},
        {"stress_before_Pa", number(rec.stress_before_Pa)},
        {"stress_offset_Pa", number(rec.stress_offset_Pa)},
        {"fitted_rate_1_per_s", number(rec.fitted_rate_1_per_s)},
        {"leg_strain", number(rec.leg_strain)},
        {"diagnostics",
         {{"eta_min", number(d.eta_min)},
          {"eta_min_strain", number(d.eta_min_strain)},
          {"recovery_50_strain", number(d.recovery_50_strain)},
          {"recovery_90_strain", number(d.recovery_90_strain)},
          {"eta_before", number(d.eta_before)},
          {"eta_before_stderr", number(d.eta_before_stderr)},
          {"masked_samples", d.masked_samples},
          {"hydro_samples", d.hydro_samples},
          {"steady_samples", d.steady_samples},
          {"steady_drift_fraction", number(d.steady_drift_fraction)},
          {"rate_window_s", number(d.rate_window_s)},
          {"lag_fit_window_s", number(d.lag_fit_window_s)},
          {"origin_time_s", number(d.origin_time_s)},
          {"origin_strain", number(d.origin_strain)},
          {"hydro_rate_fraction", number(d.hydro_rate_fraction)},
          {"lag_correction", number(d.lag_correction)},
          {"steady_slope", number(d.steady_slope)},
          {"steady_slope_stderr", number(d.steady_slope_stderr)}}},
    });
  }
  j["reversals"] = reversals;
  json summary = summary_fields(r.summary);
  json by_rate = json::array();
  for (const auto& g : r.by_rate) by_rate.push_back(summary_fields(g));
  summary["by_rate"] = by_rate;
  j["summary"] = summary;
  j["warnings"] = r.warnings;
  j["drift_removed"] = r.drift_removed;
  j["diagnostics"] = {{"masked_samples", r.masked_samples},
                      {"analysed_samples", r.analysed_samples},
                      {"legs", r.legs.size()},
                      {"sample_interval_s", number(r.sample_interval_s)},
                      {"strain_noise_rms", number(r.strain_noise_rms)},
                      {"hysteresis_strain", number(r.hysteresis_strain)},
                      {"antisymmetry_offset_Pa", number(r.antisymmetry_offset_Pa)},
                      {"antisymmetry_offset_stderr_Pa", number(r.antisymmetry_offset_stderr_Pa)},
                      {"offset_model", r.offset_model},
                      {"lag_model_residual", number(r.lag_model_residual)},
                      {"lag_model_residual_stderr", number(r.lag_model_residual_stderr)},
                      {"offset_slope_Pa_per_s", number(r.offset_slope_Pa_per_s)}};
  j["calibration"] = {{"block", in.block_name},
                      {"direct", profile.direct},
                      {"drift_removed", trace.drift_removed},
                      {"drift_Pa_per_s", number(trace.drift_Pa_per_s)},
                      {"torque_offset_V", number(trace.torque_offset_V)},
                      {"strain_offset_V", number(trace.strain_offset_V)},
                      {"stress_resolution_Pa", number(trace.stress_resolution_Pa)},
                      {"torque_time_constant_s", number(trace.torque_time_constant_s)},
                      {"torque_time_constant_given", trace.torque_time_constant_known},
                      {"stress_per_volt_Pa", number(trace.stress_per_volt_Pa)},
                      {"strain_per_volt", number(trace.strain_per_volt)},
                      {"has_baseline_before", trace.has_baseline_before},
                      {"has_baseline_after", trace.has_baseline_after}};
  j["provenance"] = {
      {"version", kVersion},
      {"command", "shearrev reversal"},
      {"profile", profile.source_path},
      {"profile_info",
       {{"name", profile.name},
        {"valid_from", profile.valid_from},
        {"version", profile.version},
        {"derived_from", profile.derived_from}}},
      {"rate_normalisation", reversal::rate_normalisation_name(r.rate_normalisation)},
      {"transducer_time_constant_s", number(r.torque_time_constant_s)},
      {"lag_correction_applied", r.lag_corrected},
      {"stress_offset_model", r.offset_model},
      {"options", options_json(o)}};
  return j;
}

std::string curve_csv(const reversal::ReversalResult& r) {
  std::string out = "strain,rate_sign,eta_rev,eta_rev_stderr,count,n_reversals\n";
  for (const auto& curve : r.curves) {
    for (const auto& b : curve.bins) {
      out += fmt::format("{},{},{},{},{},{}\n", cell(b.strain), curve.rate_sign, cell(b.mean),
                         cell(b.standard_error), b.count, b.n_reversals);
    }
  }
  return out;
}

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
  block.properties.set("source_sha256", in.sha256);
  block.properties.set("eta0_Pa_s", fmt::format("{:.10g}", in.eta0.eta0_Pa_s));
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
  const std::vector<std::uint8_t>& flags = in.result.sample_masked;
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
  in.block_name = block->name;
  SHEARREV_ASSIGN_OR_RETURN(calibration::CalibratedTrace trace,
                            calibration::calibrate_block(*block, profile, file));
  Properties properties = dataset.properties;
  for (const auto& [key, value] : block->properties.entries()) properties.set(key, value);
  SHEARREV_ASSIGN_OR_RETURN(in.eta0, calibration::resolve_eta0(cli.eta0_Pa_s, cli.temperature_C,
                                                               properties, profile.solvent, file));
  dataset = Dataset{};  // the raw samples are no longer needed
  options.eta0_Pa_s = in.eta0.eta0_Pa_s;
  auto result = reversal::analyze_reversals(trace, options);
  if (!result) return result.error().with_context(file);
  in.result = std::move(*result);
  SHEARREV_ASSIGN_OR_RETURN(in.sha256, sha256_file(path));
  in.summary = summary_json(in, profile, trace, options);
  in.curve_csv = curve_csv(in.result);
  in.calibrated = calibrated_dataset(std::move(trace), in);
  return in;
}

std::string rates_csv(const std::vector<InputResult>& results) {
  std::string out =
      "input,temperature_C,eta0_Pa_s,shear_rate_1_per_s,n_reversals,eta_inf,eta_inf_stderr,eta_H,"
      "eta_H_stderr,eta_C,eta_C_stderr\n";
  for (const auto& in : results) {
    std::string name = in.path.string();
    if (name.find_first_of(",\"\n") != std::string::npos) {
      std::string quoted = "\"";
      for (char c : name) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
      name = quoted + "\"";
    }
    // One row per rate present in the file (one row for the usual single-rate file).
    for (const auto& s : in.result.by_rate) {
      out += fmt::format("{},{},{},{},{},{},{},{},{},{},{}\n", name,
                         in.eta0.temperature_C ? cell(*in.eta0.temperature_C) : std::string(),
                         cell(in.eta0.eta0_Pa_s), cell(s.shear_rate_1_per_s), s.n_reversals,
                         cell(s.eta_inf), cell(s.eta_inf_stderr), cell(s.eta_H),
                         cell(s.eta_H_stderr), cell(s.eta_C), cell(s.eta_C_stderr));
    }
  }
  return out;
}

Status write_input_result(const InputResult& in, const fs::path& dir) {
  SHEARREV_RETURN_IF_ERROR(ensure_writable_directory(dir));
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(dir / "summary.json", in.summary.dump(2) + "\n"));
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(dir / "eta_rev.csv", in.curve_csv));
  return io::write_hdf5(in.calibrated, dir / "calibrated.h5");
}

}  // namespace shearrev::app
