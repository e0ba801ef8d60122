// shearrev reversal INPUT... --profile P.toml [--eta0 PA_S | --temperature C] [--rate 1/s]
//                   --out DIR
// The shear-reversal read-off of every input (docs/physics.md §3): calibrate the raw voltages with
// the profile, find the reversals, and decompose eta_rev(gamma) into eta_H, eta_inf and eta_C.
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
#include "apps/shearrev/reversal_pipeline.hpp"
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
  std::string rate_normalisation = "measured";
  std::string across_reversal_errors = "spread_or_pooled";
  bool no_lag_correction = false;
  bool no_offset_removal = false;
  std::string calibrated = "compact";
  unsigned threads = 0;  // 0: every core
};

void print_table(const InputResult& in) {
  const auto& r = in.run.result;
  fmt::print("{}: eta0 = {:.4g} Pa s ({})\n", in.path.string(), in.run.eta0.eta0_Pa_s,
             in.run.eta0.source);
  fmt::print("{:>4} {:>10} {:>9} {:>18} {:>18} {:>18} {:>8}\n", "rev", "t [s]", "rate [1/s]",
             "eta_H", "eta_inf", "eta_C", "window");
  const auto pm = [](double v, double e) {
    return std::isfinite(e) ? fmt::format("{:.4g} +- {:.2g}", v, e) : fmt::format("{:.4g}", v);
  };
  for (const auto& rec : r.reversals) {
    fmt::print("{:>4} {:>10.4f} {:>9.4g} {:>18} {:>18} {:>18} {:>8.3g}{}\n", rec.index, rec.time_s,
               rec.shear_rate_1_per_s, pm(rec.eta_H, rec.eta_H_stderr),
               pm(rec.eta_inf, rec.eta_inf_stderr), pm(rec.eta_C, rec.eta_C_stderr),
               rec.window_start_strain, rec.used ? "" : "  (not used)");
  }
  for (const auto& s : r.by_rate) {
    fmt::print("{:>4} {:>10} {:>9.4g} {:>18} {:>18} {:>18}\n", "all", "", s.shear_rate_1_per_s,
               pm(s.eta_H, s.eta_H_stderr), pm(s.eta_inf, s.eta_inf_stderr),
               pm(s.eta_C, s.eta_C_stderr));
  }
}

int run_reversal(const ReversalCommandOptions& cli) {
  reversal::ReversalOptions options;
  options.nominal_rate_1_per_s = cli.rate_1_per_s;
  if (!cli.hydro_window.empty()) {
    options.hydro_window_min_strain = cli.hydro_window[0];
    options.hydro_window_max_strain = cli.hydro_window[1];
  }
  if (cli.steady_fraction) options.steady_fraction = *cli.steady_fraction;
  auto normalisation = reversal::parse_rate_normalisation(cli.rate_normalisation);
  if (!normalisation) {
    return report_error(normalisation.error().with_context("--rate-normalisation"));
  }
  options.rate_normalisation = *normalisation;
  auto across = reversal::parse_across_reversal_errors(cli.across_reversal_errors);
  if (!across) return report_error(across.error().with_context("--across-reversal-errors"));
  options.across_reversal_errors = *across;
  options.lag_correction = !cli.no_lag_correction;
  options.remove_stress_offset = !cli.no_offset_removal;
  auto calibrated = parse_calibrated_output(cli.calibrated);
  if (!calibrated) return report_error(calibrated.error());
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
  if (Status s = check_output_directory(out_dir); !s) return report_error(s.error());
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
    auto in = analyse_input(input, *profile, Eta0Inputs{cli.eta0_Pa_s, cli.temperature_C}, options,
                            *calibrated, cli.threads);
    if (!in) return report_error(in.error());
    results.push_back(std::move(*in));
  }

  // All results are in memory: now write.
  if (Status s = ensure_writable_directory(out_dir); !s) return report_error(s.error());
  for (const auto& in : results) {
    if (Status s = write_input_result(in, out_dir / in.stem); !s) return report_error(s.error());
  }
  if (Status s = write_file_atomic(out_dir / "rates.csv", rates_csv(results)); !s) {
    return report_error(s.error());
  }

  for (const auto& in : results) {
    for (const auto& w : in.run.result.warnings) report_warning(w);
  }
  if (results.size() == 1) {
    print_table(results.front());
  } else {
    for (const auto& in : results) {
      for (const auto& s : in.run.result.by_rate) {
        fmt::print(
            "{}: rate {:.4g} 1/s, eta_H {:.4g} +- {:.2g}, eta_inf {:.4g} +- {:.2g}, eta_C "
            "{:.4g} +- {:.2g}\n",
            in.path.string(), s.shear_rate_1_per_s, s.eta_H, s.eta_H_stderr, s.eta_inf,
            s.eta_inf_stderr, s.eta_C, s.eta_C_stderr);
      }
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
  sub->add_option("--rate-normalisation", options->rate_normalisation,
                  "eta_rev = stress / (rate eta0) with the 'measured' local rate from the strain "
                  "channel (default; right while the motor is still reaching its rate) or the "
                  "'nominal' leg rate (docs/physics.md §3)");
  sub->add_option("--across-reversal-errors", options->across_reversal_errors,
                  "Summary errors across reversals: 'spread_or_pooled' (default: the larger of "
                  "the reversals' spread and their pooled noise-model errors) or 'spread' (the "
                  "spread alone, each reversal's error its scatter; for a simulator's virtual "
                  "DAQ file, which has no instrument noise)");
  sub->add_option("--calibrated", options->calibrated,
                  "What DIR/<stem>/calibrated.h5 holds: 'compact' (default: uniform time base, "
                  "float32 stress and strain where lossless against the ADC step, uint8 mask), "
                  "'full' (float64 with a time channel) or 'none' (not written)");
  sub->add_option("--threads", options->threads,
                  "Threads for reading large text files (0, the default: every core; the numbers "
                  "are the same for every value)")
      ->check(CLI::Range(0u, 1024u));
  sub->add_flag("--no-offset-removal", options->no_offset_removal,
                "Do not subtract the per-cycle stress offset model (its mean is still reported); "
                "for traces without an instrument offset, such as a simulator's virtual DAQ file");
  sub->add_flag("--no-lag-correction", options->no_lag_correction,
                "Do not undo the transducer's first-order lag (profile time_constant_s); mask 5 "
                "time constants after each reversal instead");
  return {sub, [options] { return run_reversal(*options); }};
}

}  // namespace shearrev::app
