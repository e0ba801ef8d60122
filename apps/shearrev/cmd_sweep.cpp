// shearrev sweep SWEEP.toml --out DIR [--jobs N] [--no-progress] [--heartbeat-timeout S]
//
// A grid of simulations. SWEEP.toml is a `shearrev simulate` config (data/sim/README.md) plus a
// [sweep] table listing values per [simulation] key:
//     [sweep]
//     phi = [0.50, 0.51]
//     shear_rate = [0.1, 1.0]
//     seed = [1, 2]
// The file without [sweep] must itself be a valid simulate config. The full grid is run, each
// run being that config with its key values set (as `simulate --set key=value` would); the
// grid, the run names and the restart key: lib/runs/sweep_plan.hpp.
//
// Layout of DIR (lib/runs/sweep_gather.hpp, lib/results/sweep.hpp):
//   runs/<k1=v1,k2=v2,...>/  one simulate output per run (summary.json, virtual_daq.csv, ...)
//                            plus run.json (seed, options_sha256, status, wall and CPU s)
//   flowcurve.csv            every steady result of every successful run, grouped by the keys
//                            other than the rates (onset-ready with one group)
//   curves/<group>.csv       with more than one group: each group's rows alone
//   flowcurve.h5             the same table as a Dataset
//   sweep.json               schema shearrev.sweep.v1: every run with its status and times
//
// Restart (lib/runs/sweep_runner.hpp): a run whose run.json holds status "ok" and the same
// options_sha256 is skipped; others are (re)run in runs/.<name>.partial, whose checkpoints let
// a run that was in flight when the sweep died continue on the next launch ("resumed").
// Signals: SIGINT/SIGTERM make every running run write its checkpoint and stop, no new run
// starts, sweep.json lists them "interrupted", one line says how to continue, and the exit
// code is 75; a second signal exits at once. Under mpirun (which forwards SIGTERM to every
// rank) each rank does the same.
// A failed run (invalid value, simulator error) is reported and does not stop the others; the
// exit code is 1 if any run failed or is missing, and the table holds the successful ones.
//
// Parallelism. On one machine: a pool of --jobs threads (default: all cores) runs whole runs
// in parallel (the simulator keeps all state per instance: CHOLMOD common per solver, OpenBLAS
// pinned to one thread by lib/sim; HDF5 is Debian's thread-safe build).
// Under MPI (detected from OMPI_COMM_WORLD_SIZE / PMIX_RANK, so a serial run never touches
// MPI): run i goes to rank i mod K (each rank --jobs threads, default 1). No collective waits
// for a rank after the start: ranks report through files, DIR/.sweep/<token>/rank-R.done.json,
// and keep DIR/.sweep/<token>/rank-R.alive fresh every 2 s (lib/runs/sweep_gather.hpp). Rank 0
// runs its share, then waits for every rank's report; a rank whose heartbeat is older than
// --heartbeat-timeout is taken as dead and its unreported runs are listed "missing" (a rerun
// picks them up). OpenMPI 4.1's mpirun by default kills the whole job when one rank exits
// non-zero or without MPI_Finalize; to let the others finish, launch with
//     mpirun --mca orte_abort_on_non_zero_status 0 --mca orte_allowed_exit_without_sync 1
//            -n K shearrev sweep SWEEP.toml --out DIR      (one command line)
// On a cluster (SLURM), DIR on a filesystem every node sees:
//     #!/bin/bash
//     #SBATCH --ntasks=64 --cpus-per-task=1 --time=12:00:00
//     srun shearrev sweep sweep.toml --out /shared/project/sweep1
// (or `mpirun ...` inside the allocation); resubmitting the same job resumes the sweep.
// Test hook: SHEARREV_SWEEP_TEST_DIE_RANK=R makes rank R exit abruptly (no MPI_Finalize)
// after simulating its first run, before moving it into place.
#include <fmt/format.h>
// The C API only: without these, OpenMPI's mpi.h drags in the deprecated C++ bindings, which
// the app does not link (CMake links MPI::MPI_C).
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "apps/shearrev/interrupt.hpp"
#include "core/atomic_file.hpp"
#include "results/sweep.hpp"
#include "runs/sweep_gather.hpp"
#include "runs/sweep_plan.hpp"
#include "runs/sweep_runner.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;

struct SweepCommandOptions {
  std::string config;
  std::string out;
  int jobs = 0;  ///< parallel runs per process (0 = all cores; 1 under MPI)
  bool no_progress = false;
  double heartbeat_timeout_s = 60.0;  ///< MPI: a rank silent this long [s] is taken as dead
};

/// MPI state: only touched when launched by mpirun/srun.
struct MpiSession {
  bool active = false;
  int rank = 0;
  int size = 1;
  std::string token;  ///< names this launch's report directory DIR/.sweep/<token>
};

bool launched_by_mpi() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMIX_RANK") != nullptr;
}

MpiSession start_mpi() {
  MpiSession m;
  m.active = true;
  MPI_Init(nullptr, nullptr);
  MPI_Comm_rank(MPI_COMM_WORLD, &m.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &m.size);
  // The one collective, while every rank is alive: rank 0 names this launch.
  char token[32] = {};
  if (m.rank == 0) {
    std::random_device rd;
    const std::string t = fmt::format("{:08x}{:08x}", rd(), rd());
    std::snprintf(token, sizeof token, "%s", t.c_str());
  }
  MPI_Bcast(token, sizeof token, MPI_CHAR, 0, MPI_COMM_WORLD);
  m.token = token;
  return m;
}

void draw_board(const runs::SweepPoolProgress& board, std::chrono::steady_clock::time_point start) {
  double partial = 0.0;
  for (const auto& [i, f] : board.running) partial += f;
  const double done = static_cast<double>(board.finished) + partial;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double eta = done > 1e-3 ? elapsed * (static_cast<double>(board.total) - done) / done : 0.0;
  std::fprintf(stderr, "\r[sweep] %zu/%zu runs done, %zu running, %zu failed  %.0f s  ETA %.0f s  ",
               board.finished, board.total, board.running.size(), board.failed, elapsed, eta);
  std::fflush(stderr);
}

/// The line of a finished run (a failed one as a warning).
void print_run(const runs::PlannedRun& run, const results::SweepRunRecord& rec, int rank,
               bool tty) {
  if (tty) std::fprintf(stderr, "\r\033[K");
  if (rec.status == "failed") {
    report_warning(fmt::format("run {} failed: {}", run.name, rec.error));
    return;
  }
  std::printf("%s%s: %s%s (%.1f s)\n", rank > 0 ? fmt::format("[rank {}] ", rank).c_str() : "",
              run.name.c_str(), rec.status.c_str(),
              rec.resumed
                  ? fmt::format(", resumed at {:.0f} %", 100.0 * rec.resumed_from_fraction).c_str()
                  : "",
              rec.wall_s);
  std::fflush(stdout);
}

int run_sweep(const SweepCommandOptions& opt) {
  if (!(opt.heartbeat_timeout_s > 0.0) || opt.jobs < 0) {
    return report_error(make_error(ErrorCode::kInvalidArgument,
                                   "--jobs must be >= 0 and --heartbeat-timeout > 0 s"));
  }
  MpiSession mpi;
  if (launched_by_mpi()) mpi = start_mpi();
  install_interrupt_handlers();
  bool rank_died = false;
  const auto finish = [&](int code) {
    if (mpi.active && rank_died) {
      // MPI_Finalize is collective in OpenMPI 4.1 (a PMIx fence) and waits for the dead rank
      // forever; every output is already written, so leave without it (mpirun accepts that
      // with orte_allowed_exit_without_sync, the documented launch line).
      std::fflush(stdout);
      std::fflush(stderr);
      std::_Exit(code);
    }
    if (mpi.active) MPI_Finalize();
    return code;
  };
  auto planned = runs::make_sweep_plan(opt.config);
  if (!planned) return finish(mpi.rank == 0 ? report_error(planned.error()) : 1);
  runs::SweepPlan& plan = *planned;
  const fs::path out(opt.out);
  if (Status s = ensure_writable_directory(out / "runs"); !s) {
    return finish(report_error(s.error()));
  }
  runs::SweepRunOptions run_options{
      .out = out, .rank = mpi.rank, .stop_requested = interrupt_requested};
  if (const char* die = std::getenv("SHEARREV_SWEEP_TEST_DIE_RANK")) {
    if (std::atoi(die) == mpi.rank) {
      run_options.before_move_into_place =
          [died = std::make_shared<std::atomic<bool>>(false)](const runs::PlannedRun&) {
            if (!died->exchange(true)) std::_Exit(42);  // test hook
          };
    }
  }
  const std::vector<std::size_t> mine = runs::assign_ranks(plan, mpi.size, mpi.rank);
  int jobs = opt.jobs;
  if (jobs == 0) {
    jobs = mpi.active ? 1 : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  }
  const bool tty = !opt.no_progress && ::isatty(2) != 0 && mpi.rank == 0;

  std::optional<runs::Heartbeat> heartbeat;
  const fs::path report_dir = out / ".sweep" / mpi.token;
  if (mpi.active) {
    if (Status s = ensure_writable_directory(report_dir); !s) {
      return finish(report_error(s.error()));
    }
    heartbeat.emplace(report_dir / fmt::format("rank-{}.alive", mpi.rank));
  }
  const auto start = std::chrono::steady_clock::now();
  runs::SweepPoolCallbacks callbacks{
      .on_run_done = [&](const runs::PlannedRun& run, const results::SweepRunRecord& rec) {
        print_run(run, rec, mpi.rank, tty);
      }};
  if (tty) callbacks.on_tick = [start](const runs::SweepPoolProgress& p) { draw_board(p, start); };
  auto pool = runs::run_sweep_pool(plan, mine, {.jobs = jobs}, run_options, callbacks);
  if (tty) std::fprintf(stderr, "\r\033[K");
  if (!pool) return finish(report_error(pool.error()));
  const auto& local = *pool;

  if (mpi.active && mpi.rank != 0) {
    heartbeat.reset();
    (void)runs::write_rank_report(report_dir, mpi.rank, plan, mine, local);
    return finish(0);  // rank 0 reports failures; a non-zero exit here would abort the job
  }

  // Rank 0 (or the serial process) gathers.
  std::vector<results::SweepRunRecord> records(plan.runs.size());
  for (std::size_t i : mine) records[i] = runs::local_record(local[i], mpi.rank);
  runs::SweepGatherOptions gather{.ranks = static_cast<std::size_t>(mpi.size),
                                  .threads_per_rank = static_cast<std::size_t>(jobs)};
  if (mpi.active) {
    auto ranks = runs::gather_rank_reports(plan,
                                           {.report_dir = report_dir,
                                            .out = out,
                                            .ranks = mpi.size,
                                            .heartbeat_timeout_s = opt.heartbeat_timeout_s,
                                            .stop_requested = interrupt_requested},
                                           records);
    if (!ranks) return finish(report_error(ranks.error()));
    rank_died = ranks->rank_died;
    gather.warnings = std::move(ranks->warnings);
    heartbeat.reset();
    std::error_code ec;
    fs::remove_all(report_dir, ec);
    fs::remove(out / ".sweep", ec);  // only if empty (another launch may share it)
  }

  auto summary = runs::write_sweep_outputs(plan, records, out, gather);
  if (!summary) return finish(report_error(summary.error()));
  const results::SweepCounts& n = summary->counts;
  if (n.interrupted > 0) {
    std::fflush(stdout);
    std::fprintf(stderr,
                 "shearrev: sweep interrupted by %s: %zu runs stopped at their checkpoints "
                 "(runs/.<name>.partial/restart.h5); run the same command again to continue\n",
                 interrupt_signal() == SIGTERM ? "SIGTERM" : "SIGINT", n.interrupted);
    return finish(kInterruptedExitCode);
  }
  for (const auto& w : summary->warnings) report_warning(w);
  std::printf("sweep: %zu runs (%zu ok, %zu skipped, %zu failed, %zu missing; %zu resumed) -> %s\n",
              plan.runs.size(), n.ok, n.skipped, n.failed, n.missing, n.resumed,
              (out / "flowcurve.csv").string().c_str());
  return finish(n.failed + n.missing > 0 ? 1 : 0);
}

}  // namespace

Command setup_sweep(CLI::App& app) {
  auto options = std::make_shared<SweepCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "sweep", "Run a grid of simulations (all cores, or spread over MPI ranks under mpirun)");
  sub->add_option("config", options->config, "Simulate config (TOML) with a [sweep] table")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--out", options->out, "Output directory (shared by all ranks)")->required();
  sub->add_option("--jobs", options->jobs,
                  "Runs in parallel per process (default: all cores; 1 per MPI rank)");
  sub->add_option("--heartbeat-timeout", options->heartbeat_timeout_s,
                  "MPI: seconds without a heartbeat after which rank 0 takes a rank as dead "
                  "(default 60)");
  sub->add_flag("--no-progress", options->no_progress, "Never draw the progress line");
  return {sub, [options] { return run_sweep(*options); }};
}

}  // namespace shearrev::app
