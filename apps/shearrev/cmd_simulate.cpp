// shearrev simulate CONFIG.toml --out DIR [--set key=value ...] [--restart FILE.h5] [--fresh]
// Runs the embedded critical-load-model simulator (lib/sim; docs/physics.md §6) with a TOML options
// file and writes, atomically, into DIR:
//   summary.json     schema "shearrev.simulation.v1": steady results, reversal read-off and
//                    direct split, run figures, provenance, virtual DAQ description
//   samples.csv      every output sample (strain, eta_r and every stress part, N1, N2, ...)
//   virtual_daq.csv  time_s, strain, stress_Pa (+ direct split) in SI for the chosen a, eta0, F
//   flowcurve.csv    sweeps: shear_rate_reduced,stress_reduced,eta_r,eta_r_stderr,eta_hydro,
//                    eta_contact,eta_repulsion
//   initial.h5       the starting configuration
//   restart.h5       the checkpoint: the configuration now (positions, radii, box strain,
//                    contact history, neighbour-list and factor bookkeeping, from which
//                    `--restart` continues exactly) plus the run's progress and samples
// Every key is documented in data/sim/README.md with its default.
//
// Long runs survive faults: restart.h5 is rewritten atomically every checkpoint_interval_s of
// wall time ([simulation] key, default 600 s, 0 = only at the end). Running the same command
// again on a DIR holding a checkpoint of the same configuration continues the run and ends
// with the numbers of an uninterrupted run; a DIR holding a finished run is left alone (exit
// 0); --fresh starts over. SIGINT/SIGTERM write a checkpoint, print one line and exit with
// code 75; a second signal exits at once.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "apps/shearrev/interrupt.hpp"
#include "core/sha256.hpp"
#include "runs/sim_config.hpp"
#include "runs/sim_run.hpp"
#include "sim/protocol.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;

struct SimulateCommandOptions {
  std::string config;
  std::string out;
  std::vector<std::string> overrides;
  std::string restart;
  bool fresh = false;
  bool no_progress = false;
};

void draw_progress(const sim::Progress& p, std::chrono::steady_clock::time_point start) {
  const int width = 30;
  const int filled = static_cast<int>(std::lround(p.fraction * width));
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double eta = p.fraction > 1e-6 ? elapsed * (1.0 - p.fraction) / p.fraction : 0.0;
  std::fprintf(stderr, "\r[%s%s] %5.1f%%  strain %.3g  steps %llu  eta_r %.4g  ETA %.0f s  ",
               std::string(static_cast<std::size_t>(filled), '#').c_str(),
               std::string(static_cast<std::size_t>(width - filled), '.').c_str(),
               100.0 * p.fraction, p.strain_travelled, static_cast<unsigned long long>(p.steps),
               p.eta_r, eta);
  std::fflush(stderr);
}
int run_simulate(const SimulateCommandOptions& opt) {
  auto config = runs::load_config(opt.config, opt.overrides);
  if (!config) return report_error(config.error());
  runs::SimulationConfig& c = *config;
  if (!opt.restart.empty()) c.restart = opt.restart;
  auto hash = sha256_file(opt.config);
  const runs::SimRunProvenance provenance{.config_path = opt.config,
                                          .config_sha256 = hash ? *hash : std::string(),
                                          .overrides = opt.overrides};
  const bool tty = !opt.no_progress && ::isatty(2) != 0;
  const auto start = std::chrono::steady_clock::now();
  sim::ProgressCallback progress;
  if (tty) progress = [start](const sim::Progress& p) { draw_progress(p, start); };
  install_interrupt_handlers();
  const runs::SimRunControl control{.fresh = opt.fresh, .stop_requested = interrupt_requested};
  auto output = runs::run_simulation(c, provenance, fs::path(opt.out), progress, control);
  if (tty) std::fprintf(stderr, "\n");
  if (!output && output.error().code == ErrorCode::kCancelled) {
    const std::string line = fmt::format(
        "shearrev: interrupted by {}: {}; checkpoint written to {}; run the same command again "
        "to continue\n",
        interrupt_signal() == SIGTERM ? "SIGTERM" : "SIGINT", output.error().message,
        (fs::path(opt.out) / "restart.h5").string());
    std::fputs(line.c_str(), stderr);
    return kInterruptedExitCode;
  }
  if (!output) return report_error(output.error());
  if (output->already_finished) {
    std::printf(
        "%s holds a finished run of this configuration (summary.json): nothing to do "
        "(--fresh runs it again)\n",
        opt.out.c_str());
    return 0;
  }
  if (!output->resumed_from.empty()) {
    std::printf("continued from the checkpoint %s (%.1f %% done)\n", output->resumed_from.c_str(),
                100.0 * output->result.resumed_from_fraction);
  }
  for (const auto& w : output->warnings) report_warning(w);
  for (const auto& line : output->report_lines) std::printf("%s\n", line.c_str());
  std::printf("%s\n", output->result.brief_report().c_str());
  return 0;
}

}  // namespace

Command setup_simulate(CLI::App& app) {
  auto options = std::make_shared<SimulateCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "simulate", "Run the critical-load-model simulator (steady, reversal or rate sweep)");
  sub->add_option("config", options->config, "TOML options file (keys: data/sim/README.md)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--out", options->out, "Output directory")->required();
  sub->add_option("--set", options->overrides,
                  "Override a key: --set phi=0.55 --set friction=none (repeatable)");
  sub->add_option("--restart", options->restart,
                  "Start from the configuration in a restart.h5 of an earlier run (an unfinished "
                  "checkpoint of this configuration: continue that run)");
  sub->add_flag("--fresh", options->fresh,
                "Start over: ignore (and replace) a checkpoint or finished run in --out");
  sub->add_flag("--no-progress", options->no_progress, "Never draw the progress bar");
  return {sub, [options] { return run_simulate(*options); }};
}

}  // namespace shearrev::app
