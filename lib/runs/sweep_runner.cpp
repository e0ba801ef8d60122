// Running the runs of a sweep (see sweep_runner.hpp).
#include "runs/sweep_runner.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>
#include <utility>

#include "core/cpu_clock.hpp"
#include "core/version.hpp"
#include "runs/sim_run.hpp"

namespace shearrev::runs {
namespace {
namespace fs = std::filesystem;
using results::SweepRunRecord;

/// Removes leftovers of an interrupted earlier attempt at this run (runs/.<name>.tmp-* of
/// versions before checkpoints, .old-* of a swap that died), keeping runs/.<name>.partial.
void remove_leftovers(const fs::path& runs_dir, const std::string& name) {
  std::error_code ec;
  const std::string prefix = "." + name + ".";
  const fs::path keep = partial_dir(runs_dir, name);
  for (const auto& entry : fs::directory_iterator(runs_dir, ec)) {
    const std::string f = entry.path().filename().string();
    if (f.rfind(prefix, 0) == 0 && entry.path() != keep) fs::remove_all(entry.path(), ec);
  }
}

}  // namespace

Status SweepRunOptions::validate() const {
  if (out.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "SweepRunOptions::out is empty (expected the sweep's output directory)");
  }
  if (rank < 0) {
    return make_error(ErrorCode::kInvalidArgument, "SweepRunOptions::rank = {} (expected >= 0)",
                      rank);
  }
  return Status::ok();
}

Status SweepPoolOptions::validate() const {
  if (jobs < 1) {
    return make_error(ErrorCode::kInvalidArgument, "SweepPoolOptions::jobs = {} (expected >= 1)",
                      jobs);
  }
  if (tick_interval.count() <= 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "SweepPoolOptions::tick_interval = {} ms (expected > 0)",
                      tick_interval.count());
  }
  return Status::ok();
}

bool already_done(const fs::path& run_dir, const PlannedRun& run) {
  const auto file = results::read_sweep_run_file(run_dir);
  return file && file->record.status == "ok" && file->record.options_sha256 == run.hash;
}

fs::path partial_dir(const fs::path& runs_dir, const std::string& name) {
  return runs_dir / ("." + name + ".partial");
}

SweepRunRecord execute_sweep_run(const SweepPlan& plan, const PlannedRun& run,
                                 const SweepRunOptions& options,
                                 const sim::ProgressCallback& progress) {
  SweepRunRecord rec;
  rec.rank = static_cast<std::size_t>(options.rank);
  if (!run.config) {
    rec.status = "failed";
    rec.error = run.config_error;
    return rec;
  }
  const fs::path runs_dir = options.out / "runs";
  const fs::path final_dir = runs_dir / run.name;
  if (already_done(final_dir, run)) {
    rec.status = "skipped";
    return rec;
  }
  remove_leftovers(runs_dir, run.name);
  const fs::path tmp = partial_dir(runs_dir, run.name);
  const auto wall0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_seconds();
  const SimRunProvenance prov{
      .config_path = plan.path, .config_sha256 = plan.config_sha256, .overrides = run.overrides};
  const SimRunControl control{.discard_mismatched_checkpoint = true,
                              .stop_requested = options.stop_requested};
  auto output = run_simulation(*run.config, prov, tmp, progress, control);
  rec.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  rec.cpu_s = thread_cpu_seconds() - cpu0;
  std::error_code ec;
  if (!output && output.error().code == ErrorCode::kCancelled) {
    rec.status = "interrupted";  // its checkpoint stays in runs/.<name>.partial
    rec.error = output.error().message;
    return rec;
  }
  if (!output) {
    fs::remove_all(tmp, ec);
    rec.status = "failed";
    rec.error = output.error().message;
    return rec;
  }
  // Finished before (the sweep died before moving it into place): its outputs are complete.
  if (output->already_finished) {
    rec.wall_s = 0.0;
    rec.cpu_s = 0.0;
  }
  rec.resumed = !output->resumed_from.empty();
  rec.resumed_from_fraction = output->result.resumed_from_fraction;
  if (options.before_move_into_place) options.before_move_into_place(run);
  rec.status = "ok";
  Status s = results::write_sweep_run_file(
      tmp, results::SweepRunFile{.record = full_record(run, rec),
                                 .tool_version = kVersion,
                                 .config = plan.path,
                                 .resolved_config = canonical_config(*run.config)});
  if (s) {
    // Swap the finished directory into place: the old one (a stale run) moves aside first, so
    // runs/<name> is at every moment either the old complete run or the new one.
    const fs::path old = runs_dir / fmt::format(".{}.old-{}", run.name, ::getpid());
    if (fs::exists(final_dir, ec)) fs::rename(final_dir, old, ec);
    if (!ec) fs::rename(tmp, final_dir, ec);
    if (ec) {
      s = make_error(ErrorCode::kIo, "{}: cannot move the finished run into place: {}",
                     final_dir.string(), ec.message());
    }
    fs::remove_all(old, ec);
  }
  if (!s) {
    fs::remove_all(tmp, ec);
    rec.status = "failed";
    rec.error = s.error().message;
  }
  return rec;
}

Expected<std::vector<std::optional<SweepRunRecord>>> run_sweep_pool(
    const SweepPlan& plan, const std::vector<std::size_t>& indices, const SweepPoolOptions& options,
    const SweepRunOptions& run_options, const SweepPoolCallbacks& callbacks) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  SHEARREV_RETURN_IF_ERROR(run_options.validate());
  for (std::size_t i : indices) {
    if (i >= plan.runs.size()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "run_sweep_pool: run index {} (expected < {}, the plan's runs)", i,
                        plan.runs.size());
    }
  }
  std::vector<std::optional<SweepRunRecord>> records(plan.runs.size());
  const auto stopped = [&] { return run_options.stop_requested && run_options.stop_requested(); };
  SweepPoolProgress board;
  board.total = indices.size();
  std::mutex board_mutex;     // guards board
  std::mutex callback_mutex;  // serialises on_tick and on_run_done
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (;;) {
      if (stopped()) return;  // no new run after a stop request
      const std::size_t k = next.fetch_add(1);
      if (k >= indices.size()) return;
      const PlannedRun& run = plan.runs[indices[k]];
      {
        std::lock_guard lock(board_mutex);
        board.running[run.index] = 0.0;
      }
      const sim::ProgressCallback progress = [&board, &board_mutex, &run](const sim::Progress& p) {
        std::lock_guard lock(board_mutex);
        board.running[run.index] = p.fraction;
      };
      SweepRunRecord rec = execute_sweep_run(plan, run, run_options, progress);
      {
        std::lock_guard lock(board_mutex);
        board.running.erase(run.index);
        ++board.finished;
        if (rec.status == "failed") ++board.failed;
      }
      if (callbacks.on_run_done) {
        std::lock_guard lock(callback_mutex);
        callbacks.on_run_done(run, rec);
      }
      records[run.index] = std::move(rec);
    }
  };
  const int n_threads = std::max(1, std::min<int>(options.jobs, static_cast<int>(indices.size())));
  std::vector<std::thread> threads;
  threads.reserve(static_cast<std::size_t>(n_threads));
  for (int t = 0; t < n_threads; ++t) threads.emplace_back(worker);
  if (callbacks.on_tick) {
    for (;;) {
      SweepPoolProgress snapshot;
      {
        std::lock_guard lock(board_mutex);
        if (board.finished == indices.size()) break;
        if (stopped() && board.running.empty()) break;  // the rest never starts
        snapshot = board;
      }
      {
        std::lock_guard lock(callback_mutex);
        callbacks.on_tick(snapshot);
      }
      std::this_thread::sleep_for(options.tick_interval);
    }
  }
  for (auto& t : threads) t.join();
  return records;
}

}  // namespace shearrev::runs
