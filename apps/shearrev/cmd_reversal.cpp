// shearrev reversal INPUT... --profile P.toml [--eta0 PA_S | --temperature C] [--rate 1/s]
//                   --out DIR
// The shear-reversal read-off of every input (physics.md §3): calibrate the raw voltages with the
// profile, find the reversals, and decompose eta_rev(gamma) into eta_H, eta_inf and eta_C.
//
// Writes, per input, DIR/<stem>/summary.json, DIR/<stem>/eta_rev.csv and
// DIR/<stem>/calibrated.h5, and DIR/rates.csv with one row per input (the seed's Fig. 2(a)
// table). Everything is read, checked and computed before anything is written; each file is
// written atomically (temporary + rename). With one input a short table goes to stdout.
#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "calibration/calibrate.hpp"
#include "calibration/profile_toml.hpp"
#include "calibration/solvent.hpp"
#include "core/atomic_file.hpp"
#include "core/dataset.hpp"
#include "core/sha256.hpp"
#include "core/version.hpp"
#include "io/readers.hpp"
#include "reversal/analysis.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

struct ReversalCommandOptions {
  std::vector<std::string> inputs;
  std::string profile;
  std::optional<double> eta0_Pa_s;
  std::optional<double> temperature_C;
  std::optional<double> rate_1_per_s;
  std::string out;
  std::vector<double> hydro_window;  // {min, max} when given
  std::optional<double> steady_fraction;
};

/// A number for JSON, or null when it is not finite (JSON has no NaN).
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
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

/// Everything computed for one input, held until all inputs succeeded.
struct InputResult {
  fs::path path;
  std::string stem;
  std::string sha256;
  std::string block_name;
  calibration::Eta0Choice eta0;
  reversal::ReversalResult result;
  json summary;
  std::string curve_csv;
  Dataset calibrated;
};

json options_json(const reversal::ReversalOptions& o) {
  json j;
  j["eta0_Pa_s"] = o.eta0_Pa_s;
  j["nominal_rate_1_per_s"] =
      o.nominal_rate_1_per_s ? json(*o.nominal_rate_1_per_s) : json(nullptr);
  j["hydro_window_strain"] = {o.hydro_window_min_strain, o.hydro_window_max_strain};
  j["steady_fraction"] = o.steady_fraction;
  j["rate_mask_fraction"] = o.rate_mask_fraction;
  j["lag_mask_time_constants"] = o.lag_mask_time_constants;
  j["window_start_warn_strain"] = o.window_start_warn_strain;
  j["min_leg_strain"] = o.min_leg_strain;
  j["grid_min_strain"] = o.grid_min_strain;
  j["grid_points_per_decade"] = o.grid_points_per_decade;
  j["min_blocks"] = o.min_blocks;
  j["rate_window_s"] = o.rate_window_s;
  j["rate_noise_target"] = o.rate_noise_target;
  j["max_rate_window_s"] = o.max_rate_window_s;
  j["legs"] = {{"hysteresis_fraction", o.legs.hysteresis_fraction},
               {"hysteresis_noise_multiple", o.legs.hysteresis_noise_multiple},
               {"fit_near_fraction", o.legs.fit_near_fraction},
               {"fit_far_fraction", o.legs.fit_far_fraction}};
  return j;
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
        {"time_s", number(rec.time_s)},
        {"shear_rate_1_per_s", number(rec.shear_rate_1_per_s)},
        {"eta_H", number(rec.eta_H)},
        {"eta_H_stderr", number(rec.eta_H_stderr)},
        {"eta_inf", number(rec.eta_inf)},
        {"eta_inf_stderr", number(rec.eta_inf_stderr)},
        {"eta_C", number(rec.eta_C)},
        {"eta_C_stderr", number(rec.eta_C_stderr)},
        {"window_start_strain", number(rec.window_start_strain)},
        {"stress_before_Pa", number(rec.stress_before_Pa)},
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
          {"rate_window_s", number(d.rate_window_s)}}},
    });
  }
  j["reversals"] = reversals;
  const auto& s = r.summary;
  j["summary"] = {{"shear_rate_1_per_s", number(s.shear_rate_1_per_s)},
                  {"n_reversals", s.n_reversals},
                  {"eta_H", number(s.eta_H)},
                  {"eta_H_stderr", number(s.eta_H_stderr)},
                  {"eta_inf", number(s.eta_inf)},
                  {"eta_inf_stderr", number(s.eta_inf_stderr)},
                  {"eta_C", number(s.eta_C)},
                  {"eta_C_stderr", number(s.eta_C_stderr)}};
  j["warnings"] = r.warnings;
  j["drift_removed"] = r.drift_removed;
  j["diagnostics"] = {{"masked_samples", r.masked_samples},
                      {"analysed_samples", r.analysed_samples},
                      {"legs", r.legs.size()},
                      {"sample_interval_s", number(r.sample_interval_s)},
                      {"strain_noise_rms", number(r.strain_noise_rms)},
                      {"hysteresis_strain", number(r.hysteresis_strain)},
                      {"antisymmetry_offset_Pa", number(r.antisymmetry_offset_Pa)},
                      {"antisymmetry_offset_stderr_Pa", number(r.antisymmetry_offset_stderr_Pa)}};
  j["calibration"] = {{"block", in.block_name},
                      {"direct", profile.direct},
                      {"drift_removed", trace.drift_removed},
                      {"drift_Pa_per_s", number(trace.drift_Pa_per_s)},
                      {"torque_offset_V", number(trace.torque_offset_V)},
                      {"strain_offset_V", number(trace.strain_offset_V)},
                      {"stress_resolution_Pa", number(trace.stress_resolution_Pa)},
                      {"torque_time_constant_s", number(trace.torque_time_constant_s)},
                      {"stress_per_volt_Pa", number(trace.stress_per_volt_Pa)},
                      {"strain_per_volt", number(trace.strain_per_volt)},
                      {"has_baseline_before", trace.has_baseline_before},
                      {"has_baseline_after", trace.has_baseline_after}};
  j["provenance"] = {{"version", kVersion},
                     {"command", "shearrev reversal"},
                     {"profile", profile.source_path},
                     {"profile_info",
                      {{"name", profile.name},
                       {"valid_from", profile.valid_from},
                       {"version", profile.version},
                       {"derived_from", profile.derived_from}}},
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
    Channel c;
    c.name = std::move(name);
    c.unit = std::move(unit);
    c.count = samples.size();
    c.samples = std::move(samples);
    c.decoded = true;
    return c;
  };
  block.channels.push_back(channel("time_s", "s", std::move(trace.time_s)));
  block.channels.push_back(channel("stress_Pa", "Pa", std::move(trace.stress_Pa)));
  block.channels.push_back(channel("strain", "1", std::move(trace.strain)));
  block.channels[1].time_channel = "time_s";
  block.channels[2].time_channel = "time_s";
  d.blocks.push_back(std::move(block));
  return d;
}

Expected<InputResult> analyse_input(const fs::path& path,
                                    const calibration::InstrumentProfile& profile,
                                    const ReversalCommandOptions& cli,
                                    reversal::ReversalOptions options) {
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
    const auto& s = in.result.summary;
    std::string name = in.path.string();
    if (name.find_first_of(",\"\n") != std::string::npos) {
      std::string quoted = "\"";
      for (char c : name) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
      name = quoted + "\"";
    }
    out += fmt::format("{},{},{},{},{},{},{},{},{},{},{}\n", name,
                       in.eta0.temperature_C ? cell(*in.eta0.temperature_C) : std::string(),
                       cell(in.eta0.eta0_Pa_s), cell(s.shear_rate_1_per_s), s.n_reversals,
                       cell(s.eta_inf), cell(s.eta_inf_stderr), cell(s.eta_H), cell(s.eta_H_stderr),
                       cell(s.eta_C), cell(s.eta_C_stderr));
  }
  return out;
}

void print_table(const InputResult& in) {
  const auto& r = in.result;
  fmt::print("{}: eta0 = {:.4g} Pa s ({})\n", in.path.string(), in.eta0.eta0_Pa_s, in.eta0.source);
  fmt::print("{:>4} {:>10} {:>9} {:>18} {:>18} {:>18} {:>8}\n", "rev", "t [s]", "rate [1/s]",
             "eta_H", "eta_inf", "eta_C", "window");
  const auto pm = [](double v, double e) { return fmt::format("{:.4g} +- {:.2g}", v, e); };
  for (const auto& rec : r.reversals) {
    fmt::print("{:>4} {:>10.4f} {:>9.4g} {:>18} {:>18} {:>18} {:>8.3g}\n", rec.index, rec.time_s,
               rec.shear_rate_1_per_s, pm(rec.eta_H, rec.eta_H_stderr),
               pm(rec.eta_inf, rec.eta_inf_stderr), pm(rec.eta_C, rec.eta_C_stderr),
               rec.window_start_strain);
  }
  const auto& s = r.summary;
  fmt::print("{:>4} {:>10} {:>9.4g} {:>18} {:>18} {:>18}\n", "all", "", s.shear_rate_1_per_s,
             pm(s.eta_H, s.eta_H_stderr), pm(s.eta_inf, s.eta_inf_stderr),
             pm(s.eta_C, s.eta_C_stderr));
}

int run_reversal(const ReversalCommandOptions& cli) {
  reversal::ReversalOptions options;
  options.nominal_rate_1_per_s = cli.rate_1_per_s;
  if (!cli.hydro_window.empty()) {
    options.hydro_window_min_strain = cli.hydro_window[0];
    options.hydro_window_max_strain = cli.hydro_window[1];
  }
  if (cli.steady_fraction) options.steady_fraction = *cli.steady_fraction;
  // Everything but eta0 can be checked before any file is read.
  {
    reversal::ReversalOptions probe = options;
    probe.eta0_Pa_s = 1.0;
    if (Status s = probe.validate(); !s) return report_error(s.error());
  }
  if (cli.eta0_Pa_s && (!(*cli.eta0_Pa_s > 0.0) || !std::isfinite(*cli.eta0_Pa_s))) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--eta0 {}; expected a solvent viscosity > 0 Pa s",
                                   *cli.eta0_Pa_s));
  }
  const fs::path out_dir = cli.out;
  if (Status s = precheck_output_directory(out_dir); !s) return report_error(s.error());
  auto profile = calibration::load_profile(cli.profile);
  if (!profile) return report_error(profile.error());

  std::map<std::string, std::string> stems;
  for (const auto& input : cli.inputs) {
    const std::string stem = fs::path(input).stem().string();
    if (auto [it, inserted] = stems.emplace(stem, input); !inserted) {
      return report_error(make_error(ErrorCode::kInvalidArgument,
                                     "inputs '{}' and '{}' share the name '{}', so their outputs "
                                     "would collide in {}; rename one",
                                     it->second, input, stem, out_dir.string()));
    }
  }

  std::vector<InputResult> results;
  results.reserve(cli.inputs.size());
  for (const auto& input : cli.inputs) {
    auto in = analyse_input(input, *profile, cli, options);
    if (!in) return report_error(in.error());
    results.push_back(std::move(*in));
  }

  // All results are in memory: now write.
  if (Status s = ensure_writable_directory(out_dir); !s) return report_error(s.error());
  for (const auto& in : results) {
    const fs::path dir = out_dir / in.stem;
    if (Status s = ensure_writable_directory(dir); !s) return report_error(s.error());
    if (Status s = write_file_atomic(dir / "summary.json", in.summary.dump(2) + "\n"); !s) {
      return report_error(s.error());
    }
    if (Status s = write_file_atomic(dir / "eta_rev.csv", in.curve_csv); !s) {
      return report_error(s.error());
    }
    if (Status s = io::write_hdf5(in.calibrated, dir / "calibrated.h5"); !s) {
      return report_error(s.error());
    }
  }
  if (Status s = write_file_atomic(out_dir / "rates.csv", rates_csv(results)); !s) {
    return report_error(s.error());
  }

  for (const auto& in : results) {
    for (const auto& w : in.result.warnings) report_warning(w);
  }
  if (results.size() == 1) {
    print_table(results.front());
  } else {
    for (const auto& in : results) {
      const auto& s = in.result.summary;
      fmt::print(
          "{}: rate {:.4g} 1/s, eta_H {:.4g} +- {:.2g}, eta_inf {:.4g} +- {:.2g}, eta_C "
          "{:.4g} +- {:.2g}\n",
          in.path.string(), s.shear_rate_1_per_s, s.eta_H, s.eta_H_stderr, s.eta_inf,
          s.eta_inf_stderr, s.eta_C, s.eta_C_stderr);
    }
  }
  fmt::print("wrote {}\n", (out_dir / "rates.csv").string());
  return 0;
}

}  // namespace

Command setup_reversal(CLI::App& app) {
  auto options = std::make_shared<ReversalCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "reversal", "Shear-reversal read-off: eta_H, eta_inf and eta_C per reversal and averaged");
  sub->add_option("inputs", options->inputs, "Raw DAQ files (CSV, LVM, TDMS, HDF5)")->required();
  sub->add_option("--profile", options->profile, "Instrument profile (TOML)")->required();
  auto* eta0 = sub->add_option("--eta0", options->eta0_Pa_s, "Solvent viscosity eta0 [Pa s]");
  auto* temperature = sub->add_option(
      "--temperature", options->temperature_C,
      "Sample temperature [degC] for the profile's solvent model (else the file's temperature_C)");
  eta0->excludes(temperature);
  sub->add_option("--rate", options->rate_1_per_s,
                  "Nominal shear-rate magnitude [1/s] (default: each leg's fitted slope)");
  sub->add_option("--out", options->out, "Output directory")->required();
  sub->add_option("--hydro-window", options->hydro_window,
                  "Hydrodynamic window in strain since the reversal: MIN MAX (default 0.01 0.2)")
      ->expected(2);
  sub->add_option("--steady-fraction", options->steady_fraction,
                  "eta_inf over the last FRACTION of each leg's strain (default 0.1)");
  return {sub, [options] { return run_reversal(*options); }};
}

}  // namespace shearrev::app
