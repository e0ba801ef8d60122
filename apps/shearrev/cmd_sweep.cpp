// shearrev sweep SWEEP.toml --out DIR [--jobs N] [--no-progress] [--heartbeat-timeout S]
//
// A grid of simulations. SWEEP.toml is a `shearrev simulate` config (data/sim/README.md) plus a
// [sweep] table listing values per [simulation] key:
//     [sweep]
//     phi = [0.50, 0.51]
//     shear_rate = [0.1, 1.0]
//     seed = [1, 2]
// The file without [sweep] must itself be a valid simulate config. The full grid is run, each
// run being that config with its key values set (as `simulate --set key=value` would).
//
// Layout of DIR:
//   runs/<k1=v1,k2=v2,...>/  one simulate output per run (summary.json, virtual_daq.csv, ...)
//                            plus run.json (seed, options_sha256, status, wall and CPU s).
//                            Keys in byte-wise alphabetical order; values as written: integers
//                            in decimal, reals in the shortest form that reads back exactly
//                            ({fmt} "{}": 0.5, 1, 1e-05), true/false, strings verbatim
//                            ([A-Za-z0-9._+-] only), arrays as their elements joined by '_'.
//   flowcurve.csv            every steady result of every successful run: the swept keys, then
//                            shear_rate_reduced,stress_reduced,eta_r,eta_r_stderr,eta_hydro,
//                            eta_contact,eta_repulsion,contact_number,frictional_contact_number,
//                            eta_hydro_stderr,eta_contact_stderr,eta_contact_dashpot,max_overlap
//                            (by force type: hydro = all lubrication incl. the touching pairs'
//                            dashpots, contact = springs; eta_contact_dashpot = that dashpot
//                            part of eta_hydro)
//                            Rows are grouped by the swept keys other than shear_rate and
//                            shear_rates (grid order) and sorted by stress_reduced inside a
//                            group, so with one group the file is directly
//                            `shearrev onset ... --sim DIR/flowcurve.csv`.
//   curves/<group>.csv       with more than one group: each group's rows alone (onset-ready).
//   flowcurve.h5             the same table as a Dataset (block "flowcurve"; numeric columns).
//   sweep.json               schema shearrev.sweep.v1: every run with its key values, status
//                            ok | failed | skipped | missing | interrupted, error, seed, hash,
//                            wall/CPU s, resumed (continued from its checkpoint) and
//                            resumed_from_fraction.
// Grid order: the first key varies slowest, values in the order written.
//
// Restart: a run whose runs/<name>/run.json holds status "ok" and the same options_sha256
// (sha256 of the canonical resolved config, sim_config.hpp) is skipped; others are (re)run.
// Each run is simulated into runs/.<name>.partial and renamed into place only when complete;
// its checkpoints (restart.h5, every checkpoint_interval_s of wall time) stay there, so a run
// that was in flight when the sweep died continues from its last checkpoint on the next launch
// (serial or MPI: the directory, not the process, holds it) and sweep.json says "resumed". A
// checkpoint of another configuration (the grid changed) is discarded.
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
// for a rank after the start: ranks report through files on the (shared) output directory,
// DIR/.sweep/<token>/rank-R.done.json, and keep DIR/.sweep/<token>/rank-R.alive fresh every
// 2 s. Rank 0 runs its share, then waits for every rank's report; a rank whose heartbeat is
// older than --heartbeat-timeout is taken as dead and its unreported runs are listed "missing"
// (a rerun picks them up). OpenMPI 4.1's mpirun by default kills the whole job when one rank
// exits non-zero or without MPI_Finalize; to let the others finish, launch with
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
#include <toml++/toml.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "apps/shearrev/command.hpp"
#include "apps/shearrev/interrupt.hpp"
#include "apps/shearrev/sim_config.hpp"
#include "apps/shearrev/sim_run.hpp"
#include "core/atomic_file.hpp"
#include "core/cpu_clock.hpp"
#include "core/dataset.hpp"
#include "core/sha256.hpp"
#include "core/version.hpp"
#include "io/readers.hpp"
#include "results/format.hpp"
#include "results/simulation_run.hpp"
#include "results/sweep.hpp"

namespace shearrev::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

struct SweepCommandOptions {
  std::string config;
  std::string out;
  int jobs = 0;  ///< parallel runs per process (0 = all cores; 1 under MPI)
  bool no_progress = false;
  double heartbeat_timeout_s = 60.0;  ///< MPI: a rank silent this long [s] is taken as dead
};

/// One swept key: its values as TOML nodes and as directory labels.
struct Axis {
  std::string key;
  toml::array values;  // an owned copy of the TOML array
  std::vector<std::string> labels;
  std::vector<json> json_values;
};

struct PlannedRun {
  std::size_t index = 0;
  std::string name;                    ///< k1=v1,k2=v2,...
  std::string group;                   ///< the part of name without the rate keys
  std::vector<std::size_t> choice;     ///< value index per axis
  json values;                         ///< key -> value
  std::vector<std::string> overrides;  ///< key=label
  std::optional<SimulationConfig> config;
  std::string config_error;  ///< non-empty: the run fails with it
  std::string hash;
  int rank = 0;
};

/// A run's record (lib/results/sweep.hpp: sweep.json's runs[], run.json, the rank reports).
/// Running it fills the outcome (status, error, times, rank, resumed); full_record adds what
/// the plan says (name, dir, values, options hash, seed).
using RunRecord = results::SweepRunRecord;

RunRecord full_record(const PlannedRun& p, RunRecord r) {
  r.name = p.name;
  r.dir = "runs/" + p.name;
  r.values = p.values;
  r.options_sha256 = p.hash;
  r.seed = p.config ? json(p.config->params.seed) : json(nullptr);
  return r;
}

bool is_rate_key(const std::string& key) { return key == "shear_rate" || key == "shear_rates"; }

Expected<std::string> label_of(const toml::node& node, const std::string& where) {
  if (const auto* i = node.as_integer()) return fmt::format("{}", i->get());
  if (const auto* f = node.as_floating_point()) {
    if (!std::isfinite(f->get())) {
      return make_error(ErrorCode::kInvalidArgument, "{}: value must be finite", where);
    }
    return fmt::format("{}", f->get());
  }
  if (const auto* b = node.as_boolean()) return std::string(b->get() ? "true" : "false");
  if (const auto* s = node.as_string()) {
    const std::string& v = s->get();
    const bool safe = !v.empty() && v.find_first_not_of(
                                        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklm"
                                        "nopqrstuvwxyz0123456789._+-") == std::string::npos;
    if (!safe || v == "." || v == "..") {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}: string \"{}\" cannot name a run directory (use letters, digits and "
                        "._+- only)",
                        where, v);
    }
    return v;
  }
  if (const auto* a = node.as_array()) {
    std::string out;
    for (const auto& el : *a) {
      SHEARREV_ASSIGN_OR_RETURN(std::string l, label_of(el, where));
      out += (out.empty() ? "" : "_") + l;
    }
    if (out.empty()) return make_error(ErrorCode::kInvalidArgument, "{}: empty array", where);
    return out;
  }
  return make_error(ErrorCode::kInvalidArgument,
                    "{}: expected a number, boolean, string or array value", where);
}

json json_of(const toml::node& node) {
  if (const auto* i = node.as_integer()) return i->get();
  if (const auto* f = node.as_floating_point()) return f->get();
  if (const auto* b = node.as_boolean()) return b->get();
  if (const auto* s = node.as_string()) return s->get();
  json out = json::array();
  if (const auto* a = node.as_array()) {
    for (const auto& el : *a) out.push_back(json_of(el));
  }
  return out;
}

struct Plan {
  std::string path;
  std::string config_sha256;
  std::vector<Axis> axes;
  std::vector<PlannedRun> runs;
};

/// Parses SWEEP.toml and expands the grid. Errors here are the command's (nothing written);
/// a run whose own configuration is invalid is kept with config_error set.
Expected<Plan> make_plan(const std::string& path) {
  Plan plan;
  plan.path = path;
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    return make_error(ErrorCode::kParse, "{}:{}:{}: {}", path, e.source().begin.line,
                      e.source().begin.column, std::string(e.description()));
  }
  const toml::table* sweep = root["sweep"].as_table();
  if (sweep == nullptr) {
    return make_error(ErrorCode::kInvalidArgument,
                      "{}: no [sweep] table (expected e.g. [sweep] phi = [0.50, 0.51])", path);
  }
  toml::table base = root;
  base.erase("sweep");
  SHEARREV_ASSIGN_OR_RETURN(const SimulationConfig base_config, config_from_table(base, path));
  for (const auto& [k, v] : *sweep) {
    const std::string key(k.str());
    const auto line = v.source().begin.line;
    const auto column = v.source().begin.column;
    if (!base_config.effective.contains(key)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}:{}:{}: unknown key 'sweep.{}' (expected a [simulation] key, see "
                        "data/sim/README.md)",
                        path, line, column, key);
    }
    const toml::array* values = v.as_array();
    if (values == nullptr || values->empty()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "{}:{}:{}: sweep.{} must be a non-empty array of values", path, line,
                        column, key);
    }
    Axis axis;
    axis.key = key;
    axis.values = *values;
    for (std::size_t i = 0; i < values->size(); ++i) {
      const toml::node& el = *values->get(i);
      const std::string where = fmt::format("{}:{}:{}: sweep.{}[{}]", path, el.source().begin.line,
                                            el.source().begin.column, key, i);
      SHEARREV_ASSIGN_OR_RETURN(std::string label, label_of(el, where));
      if (std::find(axis.labels.begin(), axis.labels.end(), label) != axis.labels.end()) {
        return make_error(ErrorCode::kInvalidArgument, "{}: value {} is listed twice", where,
                          label);
      }
      axis.labels.push_back(std::move(label));
      axis.json_values.push_back(json_of(el));
    }
    plan.axes.push_back(std::move(axis));
  }
  if (plan.axes.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "{}: the [sweep] table lists no key", path);
  }
  std::size_t total = 1;
  for (const auto& a : plan.axes) total *= a.values.size();
  std::vector<std::size_t> choice(plan.axes.size(), 0);
  for (std::size_t index = 0; index < total; ++index) {
    PlannedRun run;
    run.index = index;
    run.choice = choice;
    toml::table t = base;
    if (!t.contains("simulation")) t.insert("simulation", toml::table{});
    toml::table& sim_table = *t["simulation"].as_table();
    for (std::size_t a = 0; a < plan.axes.size(); ++a) {
      const Axis& axis = plan.axes[a];
      const std::string part = axis.key + "=" + axis.labels[choice[a]];
      run.name += (run.name.empty() ? "" : ",") + part;
      if (!is_rate_key(axis.key)) run.group += (run.group.empty() ? "" : ",") + part;
      run.values[axis.key] = axis.json_values[choice[a]];
      run.overrides.push_back(part);
      sim_table.insert_or_assign(axis.key, *axis.values.get(choice[a]));
    }
    auto config = config_from_table(t, path);
    if (config) {
      run.hash = options_sha256(*config);
      run.config = std::move(*config);
    } else {
      run.config_error = config.error().message;
    }
    plan.runs.push_back(std::move(run));
    for (std::size_t a = plan.axes.size(); a-- > 0;) {  // odometer, last key fastest
      if (++choice[a] < plan.axes[a].values.size()) break;
      choice[a] = 0;
    }
  }
  auto hash = sha256_file(path);
  plan.config_sha256 = hash ? *hash : std::string();
  return plan;
}

/// True when runs/<name>/run.json records a finished run of exactly this configuration.
bool already_done(const fs::path& dir, const PlannedRun& run) {
  const auto file = results::read_sweep_run_file(dir);
  return file && file->record.status == "ok" && file->record.options_sha256 == run.hash;
}

/// The directory a run is simulated in until it is complete; it keeps the run's checkpoints.
fs::path partial_dir(const fs::path& runs_dir, const std::string& name) {
  return runs_dir / ("." + name + ".partial");
}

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

struct Context {
  fs::path out;
  int rank = 0;
  int die_rank = -1;
  std::atomic<bool> died_once{false};
};

RunRecord execute_run(const Plan& plan, const PlannedRun& run, Context& ctx,
                      const sim::ProgressCallback& progress) {
  RunRecord rec;
  rec.rank = static_cast<std::size_t>(ctx.rank);
  if (!run.config) {
    rec.status = "failed";
    rec.error = run.config_error;
    return rec;
  }
  const fs::path runs_dir = ctx.out / "runs";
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
                              .stop_requested = interrupt_requested};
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
  if (ctx.rank == ctx.die_rank && !ctx.died_once.exchange(true)) std::_Exit(42);  // test hook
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

/// Progress shared between worker threads and the drawing thread.
struct ProgressBoard {
  std::mutex mutex;
  std::map<std::size_t, double> running;  ///< run index -> fraction
  std::size_t finished = 0, failed = 0;
};

void draw_board(ProgressBoard& board, std::size_t total,
                std::chrono::steady_clock::time_point start) {
  std::lock_guard lock(board.mutex);
  double partial = 0.0;
  for (const auto& [i, f] : board.running) partial += f;
  const double done = static_cast<double>(board.finished) + partial;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double eta = done > 1e-3 ? elapsed * (static_cast<double>(total) - done) / done : 0.0;
  std::fprintf(stderr, "\r[sweep] %zu/%zu runs done, %zu running, %zu failed  %.0f s  ETA %.0f s  ",
               board.finished, total, board.running.size(), board.failed, elapsed, eta);
  std::fflush(stderr);
}

/// Runs `mine` (indices into plan.runs) with `jobs` threads; records go to records[index].
void run_local(const Plan& plan, const std::vector<std::size_t>& mine, int jobs, bool tty,
               Context& ctx, std::vector<std::optional<RunRecord>>& records) {
  ProgressBoard board;
  std::atomic<std::size_t> next{0};
  std::mutex print_mutex;
  const auto start = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (;;) {
      if (interrupt_requested()) return;  // no new run after SIGINT/SIGTERM
      const std::size_t k = next.fetch_add(1);
      if (k >= mine.size()) return;
      const PlannedRun& run = plan.runs[mine[k]];
      {
        std::lock_guard lock(board.mutex);
        board.running[run.index] = 0.0;
      }
      sim::ProgressCallback progress = [&board, &run](const sim::Progress& p) {
        std::lock_guard lock(board.mutex);
        board.running[run.index] = p.fraction;
      };
      RunRecord rec = execute_run(plan, run, ctx, progress);
      {
        std::lock_guard lock(board.mutex);
        board.running.erase(run.index);
        ++board.finished;
        if (rec.status == "failed") ++board.failed;
      }
      {
        std::lock_guard lock(print_mutex);
        if (tty) std::fprintf(stderr, "\r\033[K");
        if (rec.status == "failed") {
          report_warning(fmt::format("run {} failed: {}", run.name, rec.error));
        } else {
          std::printf(
              "%s%s: %s%s (%.1f s)\n",
              ctx.rank > 0 ? fmt::format("[rank {}] ", ctx.rank).c_str() : "", run.name.c_str(),
              rec.status.c_str(),
              rec.resumed
                  ? fmt::format(", resumed at {:.0f} %", 100.0 * rec.resumed_from_fraction).c_str()
                  : "",
              rec.wall_s);
          std::fflush(stdout);
        }
      }
      records[run.index] = std::move(rec);
    }
  };
  const int n_threads = std::max(1, std::min<int>(jobs, static_cast<int>(mine.size())));
  std::vector<std::thread> threads;
  for (int t = 0; t < n_threads; ++t) threads.emplace_back(worker);
  if (tty) {
    for (;;) {
      {
        std::lock_guard lock(board.mutex);
        if (board.finished == mine.size()) break;
        if (interrupt_requested() && board.running.empty()) break;  // the rest never starts
      }
      {
        std::lock_guard lock(print_mutex);
        draw_board(board, mine.size(), start);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    std::fprintf(stderr, "\r\033[K");
  }
  for (auto& t : threads) t.join();
}

// The flow-curve table's columns after the sweep's keys, each with the steady field behind it.
using SteadyField = double sim::SteadyStateResult::*;
constexpr std::pair<const char*, SteadyField> kTableColumns[] = {
    {"shear_rate_reduced", &sim::SteadyStateResult::shear_rate},
    {"stress_reduced", &sim::SteadyStateResult::stress_reduced},
    {"eta_r", &sim::SteadyStateResult::eta_r},
    {"eta_r_stderr", &sim::SteadyStateResult::eta_r_stderr},
    {"eta_hydro", &sim::SteadyStateResult::eta_hydro},
    {"eta_contact", &sim::SteadyStateResult::eta_contact},
    {"eta_repulsion", &sim::SteadyStateResult::eta_repulsion},
    {"contact_number", &sim::SteadyStateResult::contact_number},
    {"frictional_contact_number", &sim::SteadyStateResult::frictional_contact_number},
    {"eta_hydro_stderr", &sim::SteadyStateResult::eta_hydro_stderr},
    {"eta_contact_stderr", &sim::SteadyStateResult::eta_contact_stderr},
    {"eta_contact_dashpot", &sim::SteadyStateResult::eta_contact_dashpot},
    {"max_overlap", &sim::SteadyStateResult::max_overlap}};

struct TableRow {
  std::size_t run = 0;
  std::size_t group_rank = 0;
  double stress = 0.0;
  std::vector<std::string> keys;
  sim::SteadyStateResult steady;
};

/// Gathers the flow-curve table from the run directories on disk, so a serial and an MPI run
/// of the same grid give byte-identical tables.
Status write_tables(const Plan& plan, const std::vector<RunRecord>& records, const fs::path& out,
                    std::vector<std::string>& warnings) {
  std::vector<TableRow> rows;
  std::vector<std::string> groups;  // in grid order
  for (const auto& run : plan.runs) {
    if (std::find(groups.begin(), groups.end(), run.group) == groups.end()) {
      groups.push_back(run.group);
    }
    const auto& rec = records[run.index];
    if (rec.status != "ok" && rec.status != "skipped") continue;
    SHEARREV_ASSIGN_OR_RETURN(
        const results::SimulationSummary summary,
        results::read_simulation_summary(out / "runs" / run.name / "summary.json"));
    for (const sim::SteadyStateResult& s : summary.steady) {
      TableRow row;
      row.run = run.index;
      row.group_rank = static_cast<std::size_t>(std::find(groups.begin(), groups.end(), run.group) -
                                                groups.begin());
      for (std::size_t a = 0; a < plan.axes.size(); ++a) {
        row.keys.push_back(plan.axes[a].labels[run.choice[a]]);
      }
      row.steady = s;
      row.stress = s.stress_reduced;
      rows.push_back(std::move(row));
    }
  }
  std::stable_sort(rows.begin(), rows.end(), [](const TableRow& a, const TableRow& b) {
    if (a.group_rank != b.group_rank) return a.group_rank < b.group_rank;
    return a.stress < b.stress;
  });
  std::string header;
  for (const auto& a : plan.axes) header += a.key + ",";
  for (const auto& [column, field] : kTableColumns) header += std::string(column) + ",";
  header.back() = '\n';
  auto line = [](const TableRow& r) {
    std::string l;
    for (const auto& k : r.keys) l += k + ",";
    for (const auto& [column, field] : kTableColumns) l += results::csv_cell(r.steady.*field) + ",";
    l.back() = '\n';
    return l;
  };
  std::string all = header;
  for (const auto& r : rows) all += line(r);
  if (rows.empty()) warnings.push_back("no run produced a steady result: the table is empty");
  // Each curve as its own onset-ready table.
  std::vector<std::pair<fs::path, std::string>> curve_files;
  if (groups.size() > 1) {
    for (std::size_t g = 0; g < groups.size(); ++g) {
      std::string text = header;
      for (const auto& r : rows) {
        if (r.group_rank == g) text += line(r);
      }
      curve_files.emplace_back(out / "curves" / (groups[g] + ".csv"), std::move(text));
    }
  }
  Dataset d;
  d.format = "hdf5";
  d.properties.set("source", "shearrev sweep");
  d.properties.set("config", plan.path);
  Block b;
  b.name = "flowcurve";
  for (std::size_t a = 0; a < plan.axes.size(); ++a) {
    bool numeric = true;
    for (const auto& v : plan.axes[a].json_values) numeric = numeric && v.is_number();
    if (!numeric) continue;  // string and array keys: in the CSV only
    std::vector<double> col;
    for (const auto& r : rows) {
      const auto& run = plan.runs[r.run];
      col.push_back(plan.axes[a].json_values[run.choice[a]].get<double>());
    }
    b.channels.push_back(make_channel(plan.axes[a].key, std::move(col)));
  }
  for (const auto& [column, field] : kTableColumns) {
    std::vector<double> col;
    for (const auto& r : rows) col.push_back(r.steady.*field);
    b.channels.push_back(make_channel(column, std::move(col)));
  }
  d.blocks.push_back(std::move(b));
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(out / "flowcurve.csv", all));
  if (!curve_files.empty()) SHEARREV_RETURN_IF_ERROR(ensure_writable_directory(out / "curves"));
  for (const auto& [p, text] : curve_files) SHEARREV_RETURN_IF_ERROR(write_file_atomic(p, text));
  return write_via_temporary(out / "flowcurve.h5",
                             [&](const fs::path& tmp) { return io::write_hdf5(d, tmp); });
}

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

/// Keeps DIR/.sweep/<token>/rank-R.alive fresh from a background thread.
class Heartbeat {
 public:
  explicit Heartbeat(fs::path file) : file_(std::move(file)) {
    beat();
    thread_ = std::thread([this] {
      std::unique_lock lock(mutex_);
      while (!stop_) {
        cv_wait(lock);
        if (!stop_) beat();
      }
    });
  }
  ~Heartbeat() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    thread_.join();
  }
  Heartbeat(const Heartbeat&) = delete;
  Heartbeat& operator=(const Heartbeat&) = delete;

 private:
  void cv_wait(std::unique_lock<std::mutex>& lock) {
    // Sleep 2 s in short slices so the destructor returns promptly.
    for (int i = 0; i < 20 && !stop_; ++i) {
      lock.unlock();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      lock.lock();
    }
  }
  void beat() { (void)write_file_atomic(file_, fmt::format("{}\n", ::getpid())); }
  fs::path file_;
  std::mutex mutex_;
  bool stop_ = false;
  std::thread thread_;
};

/// The record of a run of this process; a run that never started (the sweep was interrupted
/// first) is "interrupted" too.
RunRecord local_record(const std::optional<RunRecord>& record, int rank) {
  if (record) return *record;
  RunRecord r;
  r.status = "interrupted";
  r.error = "not started: the sweep was interrupted";
  r.rank = static_cast<std::size_t>(rank);
  return r;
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
  auto planned = make_plan(opt.config);
  if (!planned) return finish(mpi.rank == 0 ? report_error(planned.error()) : 1);
  Plan& plan = *planned;
  const fs::path out(opt.out);
  if (Status s = ensure_writable_directory(out / "runs"); !s) {
    return finish(report_error(s.error()));
  }
  Context ctx;
  ctx.out = out;
  ctx.rank = mpi.rank;
  if (const char* die = std::getenv("SHEARREV_SWEEP_TEST_DIE_RANK")) ctx.die_rank = std::atoi(die);

  std::vector<std::size_t> mine;
  for (auto& run : plan.runs) {
    run.rank = static_cast<int>(run.index % static_cast<std::size_t>(mpi.size));
    if (run.rank == mpi.rank) mine.push_back(run.index);
  }
  int jobs = opt.jobs;
  if (jobs == 0) {
    jobs = mpi.active ? 1 : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  }
  const bool tty = !opt.no_progress && ::isatty(2) != 0 && mpi.rank == 0;
  std::vector<std::optional<RunRecord>> local(plan.runs.size());

  std::optional<Heartbeat> heartbeat;
  const fs::path report_dir = out / ".sweep" / mpi.token;
  if (mpi.active) {
    if (Status s = ensure_writable_directory(report_dir); !s)
      return finish(report_error(s.error()));
    heartbeat.emplace(report_dir / fmt::format("rank-{}.alive", mpi.rank));
  }
  run_local(plan, mine, jobs, tty, ctx, local);

  if (mpi.active && mpi.rank != 0) {
    json mine_json = json::array();
    for (std::size_t i : mine) {
      mine_json.push_back(
          results::sweep_run_json(full_record(plan.runs[i], local_record(local[i], mpi.rank))));
    }
    heartbeat.reset();
    (void)write_file_atomic(report_dir / fmt::format("rank-{}.done.json", mpi.rank),
                            mine_json.dump() + "\n");
    return finish(0);  // rank 0 reports failures; a non-zero exit here would abort the job
  }

  // Rank 0 (or the serial process) gathers.
  std::vector<RunRecord> records(plan.runs.size());
  for (std::size_t i : mine) records[i] = local_record(local[i], mpi.rank);
  std::vector<std::string> warnings;
  if (mpi.active) {
    std::vector<bool> reported(static_cast<std::size_t>(mpi.size), false);
    reported[0] = true;
    const fs::path own_alive = report_dir / "rank-0.alive";
    std::error_code start_ec;
    const auto rank0_start = fs::last_write_time(own_alive, start_ec);
    std::optional<std::chrono::steady_clock::time_point> interrupted_at;
    for (;;) {
      // Interrupted: every rank got the signal too (mpirun forwards SIGTERM) and checkpoints;
      // wait a few seconds for their reports, no longer (mpirun kills the job soon after).
      if (interrupt_requested() && !interrupted_at)
        interrupted_at = std::chrono::steady_clock::now();
      const bool give_up = interrupted_at && std::chrono::steady_clock::now() - *interrupted_at >
                                                 std::chrono::seconds(3);
      bool waiting = false;
      for (int r = 1; r < mpi.size; ++r) {
        if (reported[static_cast<std::size_t>(r)]) continue;
        const fs::path done = report_dir / fmt::format("rank-{}.done.json", r);
        if (auto text = read_file_bytes(done)) {
          const json j = json::parse(*text, nullptr, false);
          if (j.is_array()) {
            for (std::size_t k = 0; k < j.size(); ++k) {
              // A record that does not parse leaves its run missing (reported below).
              auto e = results::parse_sweep_run(j[k], fmt::format("{}[{}]", done.string(), k));
              if (!e) continue;
              for (const auto& run : plan.runs) {
                if (run.name == e->name && run.rank == r) records[run.index] = *e;
              }
            }
          }
          reported[static_cast<std::size_t>(r)] = true;
          continue;
        }
        if (give_up) {
          for (const auto& run : plan.runs) {
            if (run.rank != r) continue;
            RunRecord rec;
            rec.rank = static_cast<std::size_t>(r);
            rec.status = "interrupted";
            rec.error = fmt::format("rank {} did not report before the sweep stopped", r);
            records[run.index] = rec;
          }
          reported[static_cast<std::size_t>(r)] = true;
          continue;
        }
        // Compare heartbeat mtimes on the same filesystem (no clock skew between nodes).
        std::error_code ec1, ec2;
        const auto now = fs::last_write_time(own_alive, ec1);
        auto last = fs::last_write_time(report_dir / fmt::format("rank-{}.alive", r), ec2);
        if (ec2) last = rank0_start;  // no heartbeat at all: count from rank 0's start
        ec2.clear();
        const double silent = std::chrono::duration<double>(now - last).count();
        if (!ec1 && !ec2 && silent > opt.heartbeat_timeout_s) {
          warnings.push_back(fmt::format(
              "rank {} stopped reporting (no heartbeat for {:.0f} s): its unfinished runs are "
              "listed as missing; rerun the sweep to run them",
              r, silent));
          for (const auto& run : plan.runs) {
            if (run.rank != r) continue;
            RunRecord rec;
            rec.rank = static_cast<std::size_t>(r);
            if (run.config && already_done(out / "runs" / run.name, run)) {
              rec.status = "ok";  // finished and moved into place before the rank died
            } else {
              rec.status = "missing";
              rec.error = fmt::format("rank {} died before reporting this run", r);
            }
            records[run.index] = rec;
          }
          reported[static_cast<std::size_t>(r)] = true;
          rank_died = true;
          continue;
        }
        waiting = true;
      }
      if (!waiting) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    heartbeat.reset();
    std::error_code ec;
    fs::remove_all(report_dir, ec);
    fs::remove(out / ".sweep", ec);  // only if empty (another launch may share it)
  }

  results::SweepSummary summary;
  for (const auto& run : plan.runs) summary.runs.push_back(full_record(run, records[run.index]));
  summary.counts = results::SweepCounts::of(summary.runs);
  const results::SweepCounts& n = summary.counts;
  if (n.failed + n.missing > 0) {
    warnings.push_back(fmt::format(
        "{} of {} runs failed or are missing (see sweep.json); the table holds the others",
        n.failed + n.missing, plan.runs.size()));
  }
  Status table = write_tables(plan, records, out, warnings);
  if (!table) return finish(report_error(table.error()));
  summary.tool_version = kVersion;
  summary.config = plan.path;
  summary.config_sha256 = plan.config_sha256;
  for (const auto& a : plan.axes) summary.keys.push_back({.key = a.key, .values = a.json_values});
  summary.ranks = static_cast<std::size_t>(mpi.size);
  summary.threads_per_rank = static_cast<std::size_t>(jobs);
  summary.warnings = warnings;
  if (Status s = results::write_sweep(out, summary); !s) return finish(report_error(s.error()));
  if (n.interrupted > 0) {
    std::fflush(stdout);
    std::fprintf(stderr,
                 "shearrev: sweep interrupted by %s: %zu runs stopped at their checkpoints "
                 "(runs/.<name>.partial/restart.h5); run the same command again to continue\n",
                 interrupt_signal() == SIGTERM ? "SIGTERM" : "SIGINT", n.interrupted);
    return finish(kInterruptedExitCode);
  }
  for (const auto& w : warnings) report_warning(w);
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
