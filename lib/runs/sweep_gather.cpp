// The gather of `shearrev sweep` (see sweep_gather.hpp).
#include "runs/sweep_gather.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <utility>

#include "core/atomic_file.hpp"
#include "core/dataset.hpp"
#include "core/version.hpp"
#include "io/readers.hpp"
#include "results/format.hpp"
#include "results/simulation_run.hpp"
#include "results/sweep_flow_curve.hpp"
#include "runs/sweep_runner.hpp"
#include "sim/protocol.hpp"

namespace shearrev::runs {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using results::SweepRunRecord;

// flowcurve.csv's columns after the sweep's keys: the one list in results/sweep_flow_curve.hpp.
constexpr const auto& kTableColumns = results::kSweepFlowCurveColumns;

struct TableRow {
  std::size_t run = 0;
  std::size_t group_rank = 0;
  double stress = 0.0;
  std::vector<std::string> keys;
  sim::SteadyStateResult steady;
};

/// The records of every run of rank `r`, each `status` with `error`.
void mark_rank(const SweepPlan& plan, int r, const std::string& status, const std::string& error,
               std::vector<SweepRunRecord>& records) {
  for (const auto& run : plan.runs) {
    if (run.rank != r) continue;
    SweepRunRecord rec;
    rec.rank = static_cast<std::size_t>(r);
    rec.status = status;
    rec.error = error;
    records[run.index] = rec;
  }
}

/// Reads rank r's report `done` into records (its runs only); false when it is not there yet.
/// A record that does not parse leaves its run missing (reported by the gather).
bool read_rank_report(const SweepPlan& plan, int r, const fs::path& done,
                      std::vector<SweepRunRecord>& records) {
  auto text = read_file_bytes(done);
  if (!text) return false;
  const json j = json::parse(*text, nullptr, false);
  if (!j.is_array()) return true;
  for (std::size_t k = 0; k < j.size(); ++k) {
    auto e = results::parse_sweep_run(j[k], fmt::format("{}[{}]", done.string(), k));
    if (!e) continue;
    for (const auto& run : plan.runs) {
      if (run.name == e->name && run.rank == r) records[run.index] = *e;
    }
  }
  return true;
}

/// The runs of a dead rank r: "missing", or "ok" when already moved into place before it died.
void mark_dead_rank(const SweepPlan& plan, int r, const fs::path& out,
                    std::vector<SweepRunRecord>& records) {
  mark_rank(plan, r, "missing", fmt::format("rank {} died before reporting this run", r), records);
  for (const auto& run : plan.runs) {
    if (run.rank != r || !run.config || !already_done(out / "runs" / run.name, run)) continue;
    records[run.index].status = "ok";
    records[run.index].error.clear();
  }
}

/// The table's rows from the finished runs' summary.json, grouped (grid order) and sorted by
/// stress inside a group; `groups` gets every group in grid order.
Expected<std::vector<TableRow>> table_rows(const SweepPlan& plan,
                                           const std::vector<SweepRunRecord>& records,
                                           const fs::path& out, std::vector<std::string>& groups) {
  std::vector<TableRow> rows;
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
      row.keys.reserve(plan.keys.size());
      for (std::size_t a = 0; a < plan.keys.size(); ++a) {
        row.keys.push_back(plan.keys[a].labels[run.choice[a]]);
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
  return rows;
}

/// flowcurve.h5's Dataset: the numeric keys' values, then the table's columns.
Dataset table_dataset(const SweepPlan& plan, const std::vector<TableRow>& rows) {
  Dataset d;
  d.format = "hdf5";
  d.properties.set("source", "shearrev sweep");
  d.properties.set("config", plan.path);
  Block b;
  b.name = "flowcurve";
  for (std::size_t a = 0; a < plan.keys.size(); ++a) {
    bool numeric = true;
    for (const auto& v : plan.keys[a].values) numeric = numeric && v.is_number();
    if (!numeric) continue;  // string and array keys: in the CSV only
    std::vector<double> col;
    col.reserve(rows.size());
    for (const auto& r : rows) {
      const auto& run = plan.runs[r.run];
      col.push_back(plan.keys[a].values[run.choice[a]].get<double>());
    }
    b.channels.push_back(make_channel(plan.keys[a].key, std::move(col)));
  }
  for (const auto& [column, field] : kTableColumns) {
    std::vector<double> col;
    col.reserve(rows.size());
    for (const auto& r : rows) col.push_back(r.steady.*field);
    b.channels.push_back(make_channel(column, std::move(col)));
  }
  d.blocks.push_back(std::move(b));
  return d;
}

}  // namespace

Heartbeat::Heartbeat(fs::path file, std::chrono::milliseconds interval)
    : file_(std::move(file)), interval_(interval) {
  beat();
  thread_ = std::thread([this] {
    std::unique_lock lock(mutex_);
    while (!stop_) {
      // Sleep the interval in short slices so the destructor returns promptly.
      const auto slices = std::max<std::chrono::milliseconds::rep>(1, interval_.count() / 100);
      for (std::chrono::milliseconds::rep i = 0; i < slices && !stop_; ++i) {
        lock.unlock();
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        lock.lock();
      }
      if (!stop_) beat();
    }
  });
}

Heartbeat::~Heartbeat() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  thread_.join();
}

void Heartbeat::beat() { (void)write_file_atomic(file_, fmt::format("{}\n", ::getpid())); }

SweepRunRecord local_record(const std::optional<SweepRunRecord>& record, int rank) {
  if (record) return *record;
  SweepRunRecord r;
  r.status = "interrupted";
  r.error = "not started: the sweep was interrupted";
  r.rank = static_cast<std::size_t>(rank);
  return r;
}

Status write_rank_report(const fs::path& report_dir, int rank, const SweepPlan& plan,
                         const std::vector<std::size_t>& mine,
                         const std::vector<std::optional<SweepRunRecord>>& local) {
  json records = json::array();
  for (std::size_t i : mine) {
    records.push_back(
        results::sweep_run_json(full_record(plan.runs[i], local_record(local[i], rank))));
  }
  return write_file_atomic(report_dir / fmt::format("rank-{}.done.json", rank),
                           records.dump() + "\n");
}

Status RankGatherOptions::validate() const {
  if (report_dir.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "RankGatherOptions::report_dir is empty");
  }
  if (ranks < 1 || !(heartbeat_timeout_s > 0.0) || !(stop_grace_s >= 0.0) ||
      poll_interval.count() <= 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "RankGatherOptions: ranks = {}, heartbeat_timeout_s = {}, stop_grace_s = "
                      "{}, poll_interval = {} ms (expected ranks >= 1, a timeout > 0 s, a grace "
                      ">= 0 s and an interval > 0)",
                      ranks, heartbeat_timeout_s, stop_grace_s, poll_interval.count());
  }
  return Status::ok();
}

Expected<RankGatherResult> gather_rank_reports(const SweepPlan& plan,
                                               const RankGatherOptions& options,
                                               std::vector<SweepRunRecord>& records) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  if (records.size() != plan.runs.size()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "gather_rank_reports: {} records for {} runs (expected one per run)",
                      records.size(), plan.runs.size());
  }
  RankGatherResult result;
  const fs::path& report_dir = options.report_dir;
  std::vector<bool> reported(static_cast<std::size_t>(options.ranks), false);
  reported[0] = true;
  const fs::path own_alive = report_dir / "rank-0.alive";
  std::error_code start_ec;
  const auto rank0_start = fs::last_write_time(own_alive, start_ec);
  std::optional<std::chrono::steady_clock::time_point> stopped_at;
  const auto grace = std::chrono::duration<double>(options.stop_grace_s);
  for (;;) {
    // Stopped: every rank got the signal too and checkpoints; wait a few seconds for their
    // reports, no longer (mpirun kills the job soon after).
    if (options.stop_requested && options.stop_requested() && !stopped_at) {
      stopped_at = std::chrono::steady_clock::now();
    }
    const bool give_up = stopped_at && std::chrono::steady_clock::now() - *stopped_at > grace;
    bool waiting = false;
    for (int r = 1; r < options.ranks; ++r) {
      if (reported[static_cast<std::size_t>(r)]) continue;
      if (read_rank_report(plan, r, report_dir / fmt::format("rank-{}.done.json", r), records)) {
        reported[static_cast<std::size_t>(r)] = true;
        continue;
      }
      if (give_up) {
        mark_rank(plan, r, "interrupted",
                  fmt::format("rank {} did not report before the sweep stopped", r), records);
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
      if (!ec1 && !ec2 && silent > options.heartbeat_timeout_s) {
        result.warnings.push_back(fmt::format(
            "rank {} stopped reporting (no heartbeat for {:.0f} s): its unfinished runs are "
            "listed as missing; rerun the sweep to run them",
            r, silent));
        mark_dead_rank(plan, r, options.out, records);
        reported[static_cast<std::size_t>(r)] = true;
        result.rank_died = true;
        continue;
      }
      waiting = true;
    }
    if (!waiting) break;
    std::this_thread::sleep_for(options.poll_interval);
  }
  return result;
}

Status write_tables(const SweepPlan& plan, const std::vector<SweepRunRecord>& records,
                    const fs::path& out, std::vector<std::string>& warnings) {
  std::vector<std::string> groups;  // in grid order
  SHEARREV_ASSIGN_OR_RETURN(const std::vector<TableRow> rows,
                            table_rows(plan, records, out, groups));
  std::string header;
  for (const auto& a : plan.keys) header += a.key + ",";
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
  if (rows.empty()) warnings.emplace_back("no run produced a steady result: the table is empty");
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
  const Dataset d = table_dataset(plan, rows);
  SHEARREV_RETURN_IF_ERROR(write_file_atomic(out / results::kSweepFlowCurveFile, all));
  if (!curve_files.empty()) SHEARREV_RETURN_IF_ERROR(ensure_writable_directory(out / "curves"));
  for (const auto& [p, text] : curve_files) SHEARREV_RETURN_IF_ERROR(write_file_atomic(p, text));
  return write_via_temporary(out / "flowcurve.h5",
                             [&](const fs::path& tmp) { return io::write_hdf5(d, tmp); });
}

Status SweepGatherOptions::validate() const {
  if (ranks < 1 || threads_per_rank < 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "SweepGatherOptions: ranks = {}, threads_per_rank = {} (expected >= 1)",
                      ranks, threads_per_rank);
  }
  return Status::ok();
}

Expected<results::SweepSummary> write_sweep_outputs(const SweepPlan& plan,
                                                    const std::vector<SweepRunRecord>& records,
                                                    const fs::path& out,
                                                    const SweepGatherOptions& options) {
  SHEARREV_RETURN_IF_ERROR(options.validate());
  if (records.size() != plan.runs.size()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "write_sweep_outputs: {} records for {} runs (expected one per run)",
                      records.size(), plan.runs.size());
  }
  results::SweepSummary summary;
  summary.warnings = options.warnings;
  for (const auto& run : plan.runs) summary.runs.push_back(full_record(run, records[run.index]));
  summary.counts = results::SweepCounts::of(summary.runs);
  const results::SweepCounts& n = summary.counts;
  if (n.failed + n.missing > 0) {
    summary.warnings.push_back(fmt::format(
        "{} of {} runs failed or are missing (see sweep.json); the table holds the others",
        n.failed + n.missing, plan.runs.size()));
  }
  SHEARREV_RETURN_IF_ERROR(write_tables(plan, records, out, summary.warnings));
  summary.tool_version = kVersion;
  summary.config = plan.path;
  summary.config_sha256 = plan.config_sha256;
  for (const auto& k : plan.keys) summary.keys.push_back({.key = k.key, .values = k.values});
  summary.ranks = options.ranks;
  summary.threads_per_rank = options.threads_per_rank;
  SHEARREV_RETURN_IF_ERROR(results::write_sweep(out, summary));
  return summary;
}

}  // namespace shearrev::runs
