#pragma once
/// Running the runs of a sweep plan on this process: one planned run into DIR/runs/<name>
/// (execute_sweep_run), and a pool of threads running many (run_sweep_pool).
///
/// A run whose DIR/runs/<name>/run.json holds status "ok" and the run's options_sha256 is
/// skipped. Others are simulated into DIR/runs/.<name>.partial and renamed into place only when
/// complete; its checkpoints (restart.h5) stay there, so a run that was in flight when the sweep
/// died continues from its last checkpoint on the next launch (the directory, not the process,
/// holds it); a checkpoint of another configuration is discarded. Leftovers of older attempts
/// (runs/.<name>.tmp-*, .old-*) are removed. Nothing here prints: the pool reports progress and
/// every finished run through callbacks.
#include <chrono>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "results/sweep.hpp"
#include "runs/sweep_plan.hpp"
#include "sim/protocol.hpp"

namespace shearrev::runs {

/// How execute_sweep_run runs a planned run.
struct SweepRunOptions {
  std::filesystem::path out;  ///< the sweep's output directory (DIR); must not be empty
  int rank = 0;               ///< recorded in each run's record (0 without MPI); >= 0
  /// Polled by the simulator between steps: true writes the run's checkpoint and stops it
  /// (status "interrupted"); the pool starts no new run.
  std::function<bool()> stop_requested;
  /// Called after a run simulated successfully, before it is moved into place (a test hook of
  /// the app: a rank that dies at that moment).
  std::function<void(const PlannedRun&)> before_move_into_place;

  [[nodiscard]] Status validate() const;
};

/// True when run_dir/run.json records a finished run of exactly this configuration.
[[nodiscard]] bool already_done(const std::filesystem::path& run_dir, const PlannedRun& run);

/// runs_dir/.<name>.partial: where a run is simulated until it is complete (its checkpoints).
[[nodiscard]] std::filesystem::path partial_dir(const std::filesystem::path& runs_dir,
                                                const std::string& name);

/// Runs one planned run (see above) and returns its outcome (status ok | skipped | failed |
/// interrupted, error, wall and CPU seconds, rank, resumed); full_record adds the plan's
/// fields. Failures are the record's, never thrown.
[[nodiscard]] results::SweepRunRecord execute_sweep_run(const SweepPlan& plan,
                                                        const PlannedRun& run,
                                                        const SweepRunOptions& options,
                                                        const sim::ProgressCallback& progress);

struct SweepPoolOptions {
  int jobs = 1;  ///< threads running whole runs in parallel; >= 1
  /// How often on_tick is called while runs are in flight [ms]; > 0.
  std::chrono::milliseconds tick_interval{250};

  [[nodiscard]] Status validate() const;
};

/// The pool's state, as on_tick sees it.
struct SweepPoolProgress {
  std::size_t total = 0;                  ///< runs given to the pool
  std::size_t finished = 0;               ///< of those, ended (any status)
  std::size_t failed = 0;                 ///< of those, status "failed"
  std::map<std::size_t, double> running;  ///< plan index -> fraction done [0, 1]
};

struct SweepPoolCallbacks {
  /// From the calling thread, every tick_interval while runs are in flight (not called when
  /// empty: the pool then only waits).
  std::function<void(const SweepPoolProgress&)> on_tick;
  /// From a worker thread when a run ended, with its outcome. Calls of on_tick and on_run_done
  /// never overlap.
  std::function<void(const PlannedRun&, const results::SweepRunRecord&)> on_run_done;
};

/// Runs plan.runs[i] for every i of `indices` on options.jobs threads (at most one per run),
/// each once; returns the outcomes by plan index (nullopt: not in `indices`, or never started
/// because stop_requested fired first). Invalid options: an error, nothing run.
[[nodiscard]] Expected<std::vector<std::optional<results::SweepRunRecord>>> run_sweep_pool(
    const SweepPlan& plan, const std::vector<std::size_t>& indices, const SweepPoolOptions& options,
    const SweepRunOptions& run_options, const SweepPoolCallbacks& callbacks = {});

}  // namespace shearrev::runs
