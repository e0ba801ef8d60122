#pragma once
/// The gather of `shearrev sweep`: what the processes of a sweep report to the first one, and
/// the files written from every run's record.
///
/// Reports between processes are files on the (shared) output directory, so no collective
/// waits for a process after the start: process R writes DIR/.sweep/<token>/rank-R.done.json
/// (an array of its runs' records, results/sweep.hpp) when done and keeps
/// DIR/.sweep/<token>/rank-R.alive fresh every 2 s meanwhile (Heartbeat); rank 0 waits for
/// every report, and a rank whose heartbeat is older than the timeout is taken as dead (its
/// unreported runs "missing"; a rerun picks them up). Nothing here is MPI's: the app starts the
/// processes and names the launch (<token>).
///
/// Files of DIR, gathered from the run directories on disk (so a serial and a distributed run
/// of the same grid give byte-identical tables):
///   flowcurve.csv       every steady result of every successful run: the swept keys (their
///                       labels), then shear_rate_reduced,stress_reduced,eta_r,eta_r_stderr,
///                       eta_hydro,eta_contact,eta_repulsion,contact_number,
///                       frictional_contact_number,eta_hydro_stderr,eta_contact_stderr,
///                       eta_contact_dashpot,max_overlap (by force type: hydro = all lubrication
///                       incl. the touching pairs' dashpots, contact = springs;
///                       eta_contact_dashpot = that dashpot part of eta_hydro). Rows are grouped
///                       by the swept keys other than shear_rate and shear_rates (grid order)
///                       and sorted by stress_reduced inside a group, so with one group the
///                       file is directly `shearrev onset ... --sim DIR/flowcurve.csv`.
///   curves/<group>.csv  with more than one group: each group's rows alone (onset-ready).
///   flowcurve.h5        the same table as a Dataset (block "flowcurve"; numeric columns).
///   sweep.json          schema shearrev.sweep.v1 (results/sweep.hpp): every run with its key
///                       values, status ok | failed | skipped | missing | interrupted, error,
///                       seed, hash, wall/CPU s, resumed and resumed_from_fraction.
#include <chrono>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/status.hpp"
#include "results/sweep.hpp"
#include "runs/sweep_plan.hpp"

namespace shearrev::runs {

/// Keeps `file` fresh (rewritten atomically with this process's id) from a background thread,
/// from construction to destruction.
class Heartbeat {
 public:
  explicit Heartbeat(std::filesystem::path file,
                     std::chrono::milliseconds interval = std::chrono::seconds(2));
  ~Heartbeat();
  Heartbeat(const Heartbeat&) = delete;
  Heartbeat& operator=(const Heartbeat&) = delete;

 private:
  void beat();
  std::filesystem::path file_;
  std::chrono::milliseconds interval_;
  std::mutex mutex_;
  bool stop_ = false;
  std::thread thread_;
};

/// The record of one of this process's runs: its outcome, or "interrupted" for a run that never
/// started (the sweep was stopped first).
[[nodiscard]] results::SweepRunRecord local_record(
    const std::optional<results::SweepRunRecord>& record, int rank);

/// report_dir/rank-<rank>.done.json: the full records of the runs `mine` (plan indices), from
/// their outcomes `local` (by plan index, as run_sweep_pool returns them).
[[nodiscard]] Status write_rank_report(
    const std::filesystem::path& report_dir, int rank, const SweepPlan& plan,
    const std::vector<std::size_t>& mine,
    const std::vector<std::optional<results::SweepRunRecord>>& local);

struct RankGatherOptions {
  std::filesystem::path report_dir;   ///< DIR/.sweep/<token>, holding rank-0.alive; not empty
  std::filesystem::path out;          ///< DIR (a dead rank's runs already moved into place)
  int ranks = 1;                      ///< processes of the launch; >= 1
  double heartbeat_timeout_s = 60.0;  ///< a rank silent this long [s] is dead; > 0
  /// True once the sweep is being stopped: every rank checkpoints too, so wait stop_grace_s
  /// more for their reports, then list the unreported runs "interrupted".
  std::function<bool()> stop_requested;
  double stop_grace_s = 3.0;                     ///< [s]; >= 0
  std::chrono::milliseconds poll_interval{200};  ///< between looks at the reports; > 0

  [[nodiscard]] Status validate() const;
};

struct RankGatherResult {
  std::vector<std::string> warnings;  ///< one per dead rank
  bool rank_died = false;             ///< a rank was taken as dead
};

/// Rank 0's wait for the reports of ranks 1..ranks-1: fills records[i] of every run of those
/// ranks (PlannedRun::rank) from its report, or "missing" (a dead rank; "ok" when the run had
/// been moved into place) or "interrupted" (stopped before it reported). Returns when every
/// rank reported or was given up.
[[nodiscard]] Expected<RankGatherResult> gather_rank_reports(
    const SweepPlan& plan, const RankGatherOptions& options,
    std::vector<results::SweepRunRecord>& records);

/// Writes flowcurve.csv, curves/ (more than one group) and flowcurve.h5 into `out` from the
/// runs whose record (by plan index) is ok or skipped, read from out/runs/<name>/summary.json;
/// an empty table adds a warning.
[[nodiscard]] Status write_tables(const SweepPlan& plan,
                                  const std::vector<results::SweepRunRecord>& records,
                                  const std::filesystem::path& out,
                                  std::vector<std::string>& warnings);

/// How the sweep ran, for sweep.json.
struct SweepGatherOptions {
  std::size_t ranks = 1;              ///< processes; >= 1
  std::size_t threads_per_rank = 1;   ///< runs in parallel per process; >= 1
  std::vector<std::string> warnings;  ///< so far (dead ranks); the gather adds its own

  [[nodiscard]] Status validate() const;
};

/// The gather: the tables (write_tables) and sweep.json from every run's record (by plan
/// index; the plan's fields added by full_record). Returns what sweep.json holds; its warnings
/// are options.warnings plus "N of M runs failed or are missing" and an empty table's.
[[nodiscard]] Expected<results::SweepSummary> write_sweep_outputs(
    const SweepPlan& plan, const std::vector<results::SweepRunRecord>& records,
    const std::filesystem::path& out, const SweepGatherOptions& options);

}  // namespace shearrev::runs
